// distribution.h — a discrete distribution over n weighted items, sampled in O(1) by Walker's
// alias method (Vose's construction, numerically stable), for the environment map's pixels
// (a 1k map has 0.5 M of them: a CDF's binary search would miss the cache ~10 times per
// sample) and the tabulated BRDF's cells.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

namespace brdfkit {

class Distribution1D {
  public:
    Distribution1D() = default;
    // Weights must be finite and >= 0 (aborts otherwise: a caller bug). When they sum to 0 the
    // distribution is uniform over all items (and total() reports 0).
    explicit Distribution1D(std::span<const double> weights);

    int size() const { return int(pmf_.size()); }
    bool empty() const { return pmf_.empty(); }
    // Sum of the weights given to the constructor.
    double total() const { return total_; }
    // Probability of item i.
    double probability(int i) const { return pmf_[size_t(i)]; }

    struct Pick {
        int index = 0;
        double probability = 0;
        double remapped = 0;  // a fresh uniform in [0, 1) derived from u (for reuse)
    };
    // u in [0, 1). Items of probability 0 are never picked.
    Pick sample(double u) const;

    // The alias table itself, for callers that store it interleaved with their own per-item
    // data (the environment map) and sample it with alias_sample().
    double threshold(int i) const { return threshold_[size_t(i)]; }
    int alias(int i) const { return alias_[size_t(i)]; }

  private:
    std::vector<double> pmf_;
    std::vector<double> threshold_;  // keep item i if the fractional part of u·n is below this
    std::vector<int> alias_;         // otherwise take alias_[i]
    double total_ = 0;
};

// Walker's alias method on any table `t` of n buckets with t.threshold(i), t.alias(i) and
// t.probability(i) (Distribution1D, or a copy interleaved with other data): bucket ⌊u·n⌋
// keeps its own item when the fraction of u·n is below its threshold, else gives its alias.
// Returns the item and a fresh uniform remapped from the fraction.
template <class Table>
Distribution1D::Pick alias_sample(const Table& t, size_t n, double u) {
    const double x = u * double(n);
    const size_t i = std::min(size_t(x), n - 1);
    const double frac = std::clamp(x - double(i), 0.0, std::nextafter(1.0, 0.0));
    const double th = t.threshold(int(i));
    int k;
    double r;
    if (frac < th) {
        k = int(i);
        r = frac / th;
    } else {
        k = t.alias(int(i));
        r = (frac - th) / (1 - th);
    }
    double p = t.probability(k);
    if (p <= 0) {
        // Only reachable through rounding at a threshold of exactly 1 − ε: fall back to the
        // item itself or its alias, whichever has mass.
        k = t.probability(int(i)) > 0 ? int(i) : t.alias(int(i));
        p = t.probability(k);
    }
    return {k, p, std::clamp(r, 0.0, std::nextafter(1.0, 0.0))};
}

}  // namespace brdfkit
