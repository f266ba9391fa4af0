// stats.h (internal to fitting/) — the order statistic the fit's reports use.
#pragma once
#include <algorithm>
#include <cstddef>
#include <vector>

namespace brdfkit::internal {

// The q-quantile of `v` as the element of rank ⌊q·n⌋ (the upper median for q = 0.5); 0 when
// `v` is empty. Takes `v` by value: nth_element reorders it.
inline double quantile(std::vector<double> v, double q) {
    if (v.empty()) return 0;
    const size_t k = std::min(v.size() - 1, size_t(q * double(v.size())));
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    return v[k];
}

}  // namespace brdfkit::internal
