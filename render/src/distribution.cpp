#include <brdfkit/render/distribution.h>

#include <brdfkit/core/check.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace brdfkit {

Distribution1D::Distribution1D(std::span<const double> weights) {
    const size_t n = weights.size();
    threshold_.resize(n);
    alias_.resize(n);
    total_ = build_alias_table(
        n, [&](size_t i) { return weights[i]; }, [&](size_t i) -> double& { return threshold_[i]; },
        [&](size_t i, uint32_t a) { alias_[i] = int(a); });
    pmf_.resize(n);
    for (size_t i = 0; i < n; ++i) pmf_[i] = total_ > 0 ? weights[i] / total_ : 1.0 / double(n);
}

void alias_table_bad_weight(size_t i, double w) {
    BRDFKIT_CHECK_MSG(false, "alias table: weight " << i << " = " << w << " (weights must be finite and >= 0)");
    std::abort();
}

void alias_table_too_large(size_t n) {
    BRDFKIT_CHECK_MSG(false, "alias table: " << n << " items, more than 32-bit indices can address");
    std::abort();
}

Distribution1D::Pick Distribution1D::sample(double u) const {
    BRDFKIT_CHECK(!empty());
    return alias_sample(*this, pmf_.size(), u);
}

}  // namespace brdfkit
