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

// The two ways build_alias_table() can be misused (caller bugs: they abort with the numbers).
[[noreturn]] void alias_table_bad_weight(size_t i, double w);
[[noreturn]] void alias_table_too_large(size_t n);

// Vose's construction of an alias table over n items, for Distribution1D and for tables that
// keep their buckets interleaved with their own data (the environment map, whose 8k map has
// 33 M of them: every full-size temporary costs 0.25 GB per 8 bytes a pixel). weight(i) gives
// item i's weight (finite, >= 0; read twice per item, so it may be computed); threshold(i) is a
// double& to bucket i's threshold, which holds the scaled probability n·p while the table is
// built; set_alias(i, a) stores bucket i's alias. Items of weight 0 get threshold 0 (never
// kept); when the weights sum to 0 every item has probability 1/n. Scratch: one array of n
// 32-bit indices (the under- and over-full stacks grow toward each other in it; together they
// never hold more than n). Returns the sum of the weights.
template <class Weight, class Threshold, class SetAlias>
double build_alias_table(size_t n, Weight&& weight, Threshold&& threshold, SetAlias&& set_alias) {
    double sum = 0;
    for (size_t i = 0; i < n; ++i) {
        const double w = weight(i);
        if (!(std::isfinite(w) && w >= 0)) alias_table_bad_weight(i, w);
        sum += w;
    }
    if (n == 0) return sum;
    if (n > size_t(UINT32_MAX)) alias_table_too_large(n);
    auto pmf = [&](size_t i) { return sum > 0 ? weight(i) / sum : 1.0 / double(n); };
    std::vector<uint32_t> stacks(n);
    size_t small = 0, large = 0;  // stacks[0, small) under-full, stacks[n − large, n) over-full
    for (size_t i = 0; i < n; ++i) {
        set_alias(i, uint32_t(i));
        const double scaled = pmf(i) * double(n);
        threshold(i) = scaled;
        if (scaled < 1)
            stacks[small++] = uint32_t(i);
        else
            stacks[n - ++large] = uint32_t(i);
    }
    // Each under-full item keeps its scaled probability as its threshold and is topped up by
    // one over-full item, its alias, which loses what it gave.
    while (small > 0 && large > 0) {
        const uint32_t s = stacks[--small], l = stacks[n - large];
        set_alias(s, l);
        double& t = threshold(l);
        t = (t + threshold(s)) - 1;
        if (t < 1) {
            --large;
            stacks[small++] = l;
        }
    }
    // Leftovers are full up to rounding. An item of probability 0 is never kept: it starts
    // under-full with threshold n·0 = 0, which nothing changes (only over-full items are), and
    // if it is left over it stays 0 here.
    for (size_t k = n - large; k < n; ++k) threshold(stacks[k]) = 1;
    for (size_t k = 0; k < small; ++k) threshold(stacks[k]) = pmf(stacks[k]) > 0 ? 1 : 0;
    return sum;
}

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
