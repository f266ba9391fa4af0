// distribution.h — a discrete distribution over n weighted items, sampled in O(1) by Walker's
// alias method (Vose's construction, numerically stable), for the environment map's pixels
// (a 1k map has 0.5 M of them: a CDF's binary search would miss the cache ~10 times per
// sample) and the tabulated BRDF's cells.
#pragma once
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

  private:
    std::vector<double> pmf_;
    std::vector<double> threshold_;  // keep item i if the fractional part of u·n is below this
    std::vector<int> alias_;         // otherwise take alias_[i]
    double total_ = 0;
};

}  // namespace brdfkit
