// microfacet.cpp — GGX distribution, height-correlated Smith visibility and the exact dielectric
// Fresnel term shared by the analytic BRDFs (analytic_brdf.h).
#include <brdfkit/core/analytic_brdf.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace brdfkit {

double ggx_distribution(const Vec3d& h, double alpha) {
    if (!(h.z > 0)) return 0;
    const double a2 = alpha * alpha;
    // α² cos²θh + sin²θh with sin²θh from the tangential components: at the peak (h = n) this is
    // exactly α², so D(n) = 1/(π α²) without the cancellation of (α² − 1) cos²θh + 1.
    const double sin2 = h.x * h.x + h.y * h.y;
    const double denom = a2 * h.z * h.z + sin2;
    return a2 / (std::numbers::pi * denom * denom);
}

double ggx_visibility(double cos_theta_i, double cos_theta_o, double alpha) {
    // The clamp keeps V finite for z down to the smallest denormal; it changes nothing above
    // 1e-12 (≈ 1e-12 rad from the horizon).
    constexpr double kMinCos = 1e-12;
    const double ci = std::clamp(cos_theta_i, kMinCos, 1.0);
    const double co = std::clamp(cos_theta_o, kMinCos, 1.0);
    const double a2 = alpha * alpha;
    const double lambda_i = std::sqrt(a2 + (1 - a2) * ci * ci);
    const double lambda_o = std::sqrt(a2 + (1 - a2) * co * co);
    // Written so that swapping ci and co only swaps the two addends: bit-exact reciprocity.
    return 0.5 / (co * lambda_i + ci * lambda_o);
}

double fresnel_dielectric(double cos_theta_i, double eta) {
    if (std::isinf(eta)) return 1.0;
    const double ci = std::min(std::abs(cos_theta_i), 1.0);
    const double sin2_t = (1 - ci * ci) / (eta * eta);  // Snell: sin θt = sin θi / η
    if (sin2_t >= 1) return 1.0;                        // total internal reflection
    const double ct = std::sqrt(1 - sin2_t);
    // ci + η·ct > 0 here: ci = 0 would need sin2_t = 1/η² < 1, i.e. η > 1 and then ct > 0.
    const double rs = (ci - eta * ct) / (ci + eta * ct);
    const double rp = (eta * ci - ct) / (eta * ci + ct);
    return 0.5 * (rs * rs + rp * rp);
}

}  // namespace brdfkit
