// naive_interpolation.h — the naive baseline of docs/accuracy.md ("Real paints: k-fold
// cross-validation against naive interpolation"), header-only (bench/ is not a library): no fit
// at all, the measured values themselves interpolated by inverse distance over the 4 nearest
// training samples in a direction space that respects isotropy. Bench code, not a product
// feature: it is the yardstick a fitted table has to beat on held-out rows (bench/fit_cv_bench.cpp,
// tests/fitting/naive_interpolation_test.cpp).
//
// Direction space. An isotropic BRDF depends on (θi, θo, |φo − φi|) only, so each geometry is
// first rotated to φi = 0 and its azimuth difference folded, Δφ = |φo − φi| mod 2π mapped into
// [0, π]; then
//     ωi = (sin θi, 0, cos θi),  ωo = (sin θo cos Δφ, sin θo sin Δφ, cos θo),
// a point of R⁶, and the distance of two geometries is d² = |ωi − ωi'|² + |ωo − ωo'|². (At
// θi = 0 the file's φi is arbitrary and so is the canonical ωo's azimuth; none of the files the
// bench reads measures at normal incidence.)
//
// Interpolation, per band with the same weights: the 4 nearest training samples by brute force
// (the files hold 90–7400 rows: on the largest a query is ~6600 6-D distances, ~15 µs, and a
// whole fold, held-out and training rows, 0.12 s — no k-d tree needed), weights 1/d. A query
// within kSameGeometryDistance of a training sample returns that sample's values (the mean of
// those there, up to 4, if several share the geometry), so the baseline's training error is 0 by
// construction where no geometry repeats and, where one does, the scatter of the repeats — the
// file's repeatability. Values are interpolated as measured, negative ones included
// (dark-subtracted data): no log, no clamp — the baseline is deliberately naive.
#pragma once
#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/sample_set.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>
#include <vector>

namespace brdfkit::bench {

// A geometry in the isotropic direction space above: both directions, φi rotated to 0.
struct IsotropicGeometry {
    Vec3d wi, wo;
};

// |φo − φi| folded into [0, π] (radians in, radians out): the azimuth difference an isotropic
// BRDF sees, the same for φo − φi = ±Δ and for Δ + 2πn.
inline double folded_azimuth_difference(double phi_i, double phi_o) {
    const double d = std::fmod(std::abs(phi_o - phi_i), 2 * kPi);
    return d > kPi ? 2 * kPi - d : d;
}

// The sample's geometry (its primary columns θi, φi, θo, φo in degrees) in the isotropic space.
inline IsotropicGeometry isotropic_geometry(const Sample& s) {
    const double theta_i = s.theta_i_deg * kRadPerDeg, theta_o = s.theta_o_deg * kRadPerDeg;
    const double delta_phi = folded_azimuth_difference(s.phi_i_deg * kRadPerDeg, s.phi_o_deg * kRadPerDeg);
    return {{std::sin(theta_i), 0.0, std::cos(theta_i)},
            {std::sin(theta_o) * std::cos(delta_phi), std::sin(theta_o) * std::sin(delta_phi), std::cos(theta_o)}};
}

// d² = |ωi − ωi'|² + |ωo − ωo'|².
inline double squared_distance(const IsotropicGeometry& a, const IsotropicGeometry& b) {
    return length_squared(a.wi - b.wi) + length_squared(a.wo - b.wo);
}

// Closer than this (in the 6-D space, ≈ radians) is the same geometry: well above the rounding
// of sin/cos of the same angles (the ALTA retro file's ±Δφ pairs agree to ~1e-15), far below the
// files' angular steps (≥ 0.1°).
inline constexpr double kSameGeometryDistance = 1e-9;

// Whether two geometries `distance_sq` apart (squared, as squared_distance) are one.
inline bool same_geometry(double distance_sq) { return distance_sq <= kSameGeometryDistance * kSameGeometryDistance; }

// A group id per geometry (0, 1, …, in order of first appearance): geometries within
// kSameGeometryDistance of an earlier one share its group. Brute force, O(n²): ~30 M distances
// for the largest file here, a fraction of a second.
inline std::vector<int> same_geometry_groups(const std::vector<IsotropicGeometry>& points) {
    std::vector<int> group(points.size(), -1);
    int groups = 0;
    for (size_t i = 0; i < points.size(); ++i) {
        for (size_t j = 0; j < i && group[i] < 0; ++j)
            if (same_geometry(squared_distance(points[i], points[j]))) group[i] = group[j];
        if (group[i] < 0) group[i] = groups++;
    }
    return group;
}

class NaiveInterpolation {
  public:
    static constexpr int kNeighbours = 4;

    // The samples of `set` at `training` (positions in set.samples) are the data; at least one.
    NaiveInterpolation(const SampleSet& set, std::span<const size_t> training) : bands_(int(set.bands.size())) {
        BRDFKIT_CHECK(!training.empty());
        points_.reserve(training.size());
        values_.reserve(training.size() * size_t(bands_));
        for (size_t i : training) {
            const Sample& s = set.samples[i];
            BRDFKIT_CHECK(int(s.f.size()) == bands_);
            points_.push_back(isotropic_geometry(s));
            values_.insert(values_.end(), s.f.begin(), s.f.end());
        }
    }

    int bands() const { return bands_; }
    size_t size() const { return points_.size(); }

    // The interpolated value per band at `at` into `out` (one per band).
    void eval(const IsotropicGeometry& at, std::span<double> out) const {
        BRDFKIT_CHECK(int(out.size()) == bands_);
        const Neighbours n = nearest(at);
        std::fill(out.begin(), out.end(), 0.0);
        std::array<double, kNeighbours> w{};
        double w_sum = 0;
        const bool exact = same_geometry(n.distance_sq[0]);
        for (int k = 0; k < n.count; ++k) {
            if (exact) w[size_t(k)] = same_geometry(n.distance_sq[size_t(k)]) ? 1.0 : 0.0;
            else w[size_t(k)] = 1 / std::sqrt(n.distance_sq[size_t(k)]);
            w_sum += w[size_t(k)];
        }
        for (int k = 0; k < n.count; ++k) {
            const double* f = &values_[n.index[size_t(k)] * size_t(bands_)];
            for (int b = 0; b < bands_; ++b) out[size_t(b)] += w[size_t(k)] / w_sum * f[b];
        }
    }
    void eval(const Sample& at, std::span<double> out) const { eval(isotropic_geometry(at), out); }

  private:
    // The kNeighbours nearest training points, nearest first (fewer when there are fewer).
    struct Neighbours {
        std::array<double, kNeighbours> distance_sq{};
        std::array<size_t, kNeighbours> index{};
        int count = 0;
    };

    Neighbours nearest(const IsotropicGeometry& at) const {
        Neighbours n;
        n.distance_sq.fill(std::numeric_limits<double>::infinity());
        for (size_t i = 0; i < points_.size(); ++i) {
            const double d = squared_distance(at, points_[i]);
            if (d >= n.distance_sq[kNeighbours - 1]) continue;
            // Insertion into the short sorted list.
            int k = kNeighbours - 1;
            for (; k > 0 && n.distance_sq[size_t(k - 1)] > d; --k) {
                n.distance_sq[size_t(k)] = n.distance_sq[size_t(k - 1)];
                n.index[size_t(k)] = n.index[size_t(k - 1)];
            }
            n.distance_sq[size_t(k)] = d;
            n.index[size_t(k)] = i;
        }
        n.count = int(std::min<size_t>(kNeighbours, points_.size()));
        return n;
    }

    int bands_ = 0;
    std::vector<IsotropicGeometry> points_;
    std::vector<double> values_;  // size() × bands_, sample-major
};

}  // namespace brdfkit::bench
