#include <brdfkit/render/distribution.h>

#include <brdfkit/core/check.h>

#include <algorithm>
#include <cmath>

namespace brdfkit {

Distribution1D::Distribution1D(std::span<const double> weights) {
    const size_t n = weights.size();
    pmf_.assign(n, 0.0);
    threshold_.assign(n, 1.0);
    alias_.resize(n);
    double sum = 0;
    for (size_t i = 0; i < n; ++i) {
        BRDFKIT_CHECK_MSG(std::isfinite(weights[i]) && weights[i] >= 0, "weight " << i << " = " << weights[i]);
        sum += weights[i];
    }
    total_ = sum;
    if (n == 0) return;
    for (size_t i = 0; i < n; ++i) pmf_[i] = sum > 0 ? weights[i] / sum : 1.0 / double(n);
    // Vose: scaled probabilities n·p split into under-full and over-full items; each under-full
    // item is topped up by one over-full item, its alias.
    std::vector<double> scaled(n);
    std::vector<int> small, large;
    for (size_t i = 0; i < n; ++i) {
        alias_[i] = int(i);
        scaled[i] = pmf_[i] * double(n);
        (scaled[i] < 1 ? small : large).push_back(int(i));
    }
    while (!small.empty() && !large.empty()) {
        const int s = small.back(), l = large.back();
        small.pop_back();
        threshold_[size_t(s)] = scaled[size_t(s)];
        alias_[size_t(s)] = l;
        scaled[size_t(l)] = (scaled[size_t(l)] + scaled[size_t(s)]) - 1;
        if (scaled[size_t(l)] < 1) {
            large.pop_back();
            small.push_back(l);
        }
    }
    // Leftovers are full up to rounding.
    for (int i : large) threshold_[size_t(i)] = 1;
    for (int i : small) threshold_[size_t(i)] = pmf_[size_t(i)] > 0 ? 1 : 0;
    // An item with probability 0 must never be kept: its threshold is 0 and its alias has mass.
    for (size_t i = 0; i < n; ++i)
        if (pmf_[i] == 0) threshold_[i] = 0;
}

Distribution1D::Pick Distribution1D::sample(double u) const {
    BRDFKIT_CHECK(!empty());
    return alias_sample(*this, pmf_.size(), u);
}

}  // namespace brdfkit
