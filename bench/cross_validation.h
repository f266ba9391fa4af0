// cross_validation.h — the k-fold protocol and the error metric of bench/fit_cv_bench.cpp
// (docs/accuracy.md, "Real paints: k-fold cross-validation against naive interpolation"),
// header-only (bench/ is not a library) so tests/fitting/cross_validation_test.cpp checks them.
//
// Folds: the groups of rows (rows that measure the same geometry of the isotropic space, e.g. the
// ±Δφ mirror pairs of the ALTA retro file, form one group and are held out together — otherwise
// a held-out row's twin would be in training and predicting it would test repeatability, not
// interpolation) shuffled by a seeded Fisher–Yates (std::mt19937_64, whose output the standard
// fixes, with our own index draw — std::shuffle's and uniform_int_distribution's algorithms are
// the library's choice, so the same seed would give other folds with another standard library),
// then group k of the shuffled order goes to fold k mod K: every row is held out exactly once,
// and fold sizes differ by at most the largest group.
//
// Metric: the fit report's convention (RelativeError in fitting/fit.h): the relative error
// |f_model − f| / f over the held-out values with f > 3 ε_b, ε_b the band's absolute noise floor
// (absolute_noise_floor in fitting/fit_samples.h) — below it the reference is mostly noise and a
// relative error means nothing — pooled over bands. Summarised by the median and the 90th
// percentile (ranks ⌊q·n⌋, core/statistics.h, as the report's) and the median of the signed
// error (f_model − f) / f, the bias; the same restricted to ϑ > 20°, the smooth region away
// from the specular peak.
#pragma once
#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/statistics.h>
#include <brdfkit/data_formats/sample_set.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <random>
#include <span>
#include <utility>
#include <vector>

namespace brdfkit::bench {

// Above this ϑ (the angle from the mirror direction) a paint is its smooth diffuse base.
inline constexpr double kSmoothVarthetaDeg = 20;

// The fold (0 … folds − 1) of each row, from the group of each row (ids 0 … G − 1, every id
// used), seeded as the header says.
inline std::vector<int> assign_folds(const std::vector<int>& group_of_row, int folds, uint64_t seed) {
    BRDFKIT_CHECK(folds >= 2);
    const int groups = group_of_row.empty() ? 0 : *std::max_element(group_of_row.begin(), group_of_row.end()) + 1;
    std::vector<int> order(static_cast<size_t>(groups));
    for (int g = 0; g < groups; ++g) order[size_t(g)] = g;
    std::mt19937_64 rng(seed);
    for (size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[size_t(rng() % i)]);
    std::vector<int> fold_of_group(static_cast<size_t>(groups));
    for (size_t k = 0; k < order.size(); ++k) fold_of_group[size_t(order[k])] = int(k % size_t(folds));
    std::vector<int> fold(group_of_row.size());
    for (size_t r = 0; r < fold.size(); ++r) fold[r] = fold_of_group[size_t(group_of_row[r])];
    return fold;
}

// Every row its own group: the folds when no geometry repeats.
inline std::vector<int> singleton_groups(size_t rows) {
    std::vector<int> g(rows);
    for (size_t r = 0; r < rows; ++r) g[r] = int(r);
    return g;
}

// The positions (into the list the folds were assigned to) held out in fold `k` and the rest.
struct FoldRows {
    std::vector<size_t> training, held_out;
};

inline FoldRows fold_rows(const std::vector<int>& fold_of, int k) {
    FoldRows r;
    for (size_t i = 0; i < fold_of.size(); ++i) (fold_of[i] == k ? r.held_out : r.training).push_back(i);
    return r;
}

struct ErrorSummary {
    int64_t values = 0;  // (sample, band) values that entered
    double median = 0, p90 = 0, signed_median = 0;
};

inline ErrorSummary summarise(std::vector<double> relative, std::vector<double> signed_relative) {
    ErrorSummary s;
    s.values = int64_t(relative.size());
    s.median = quantile(relative, 0.5);
    s.p90 = quantile(std::move(relative), 0.9);
    s.signed_median = quantile(std::move(signed_relative), 0.5);
    return s;
}

// The pooled errors of one model: add() every evaluated sample, then all(), smooth() or
// between() for a range of ϑ (where the error comes from).
class RelativeErrors {
  public:
    // `floor`: ε_b per band (1/sr).
    explicit RelativeErrors(std::vector<double> floor) : floor_(std::move(floor)) {}

    // The model's values `model` (one per band) at a sample with measured values `f`, at angle
    // `vartheta_deg` from the mirror direction. Values with f ≤ 3 ε_b are skipped.
    void add(std::span<const double> model, std::span<const double> f, double vartheta_deg) {
        BRDFKIT_CHECK(model.size() == floor_.size() && f.size() == floor_.size());
        for (size_t b = 0; b < floor_.size(); ++b) {
            if (!(f[b] > 3 * floor_[b])) continue;
            signed_.push_back((model[b] - f[b]) / f[b]);
            vartheta_deg_.push_back(vartheta_deg);
        }
    }

    // The values at min_deg < ϑ ≤ max_deg.
    ErrorSummary between(double min_deg, double max_deg) const {
        std::vector<double> relative, signed_relative;
        for (size_t i = 0; i < signed_.size(); ++i) {
            if (!(vartheta_deg_[i] > min_deg && vartheta_deg_[i] <= max_deg)) continue;
            relative.push_back(std::abs(signed_[i]));
            signed_relative.push_back(signed_[i]);
        }
        return summarise(std::move(relative), std::move(signed_relative));
    }
    ErrorSummary all() const { return between(-1, 180); }
    ErrorSummary smooth() const { return between(kSmoothVarthetaDeg, 180); }

  private:
    std::vector<double> floor_;
    std::vector<double> signed_, vartheta_deg_;  // per value that entered
};

}  // namespace brdfkit::bench
