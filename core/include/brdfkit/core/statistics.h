// statistics.h — the order statistics every module's reports use, once.
#pragma once
#include <algorithm>
#include <cstddef>
#include <vector>

namespace brdfkit {

// The q-quantile of `v` (q in [0, 1]) as the element of rank ⌊q·n⌋, clamped to the last: no
// interpolation, so the result is always one of the values. 0 when `v` is empty. Takes `v` by
// value because nth_element reorders it.
template <class T>
T quantile(std::vector<T> v, double q) {
    if (v.empty()) return T(0);
    const size_t k = std::min(v.size() - 1, size_t(q * double(v.size())));
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    return v[k];
}

// The upper median: the element of rank ⌊n/2⌋ (for an even count the larger middle value).
template <class T>
T upper_median(std::vector<T> v) {
    return quantile(std::move(v), 0.5);
}

}  // namespace brdfkit
