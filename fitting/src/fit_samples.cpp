// fit_samples.cpp — log-compressed samples for the fits (fit_samples.h).
#include <brdfkit/fitting/fit_samples.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/statistics.h>

#include <algorithm>
#include <cmath>

namespace brdfkit {
namespace {

constexpr size_t kMinNegativeValues = 5;  // fewer do not estimate a spread

}  // namespace

const char* to_string(RobustLoss loss) {
    switch (loss) {
        case RobustLoss::None: return "none";
        case RobustLoss::Huber: return "huber";
        case RobustLoss::Cauchy: return "cauchy";
    }
    return "?";
}

Result<RobustLoss> parse_robust_loss(std::string_view name) {
    for (RobustLoss l : {RobustLoss::None, RobustLoss::Huber, RobustLoss::Cauchy})
        if (name == to_string(l)) return l;
    return unexpected(ErrorCode::InvalidArgument,
                      "robust loss '" + std::string(name) + "' is not one of none, huber, cauchy");
}

double log_compress(double f, double eps) { return std::log(std::max(f, 0.0) + eps); }

std::vector<double> absolute_noise_floor(const SampleSet& set, std::span<const size_t> indices) {
    const size_t nb = set.bands.size();
    std::vector<double> floor(nb, 0.0);
    for (size_t b = 0; b < nb; ++b) {
        std::vector<double> u, f;
        double neg_sq = 0, fmax = 0;
        size_t neg = 0;
        for (size_t i : indices) {
            const Sample& s = set.samples[i];
            if (std::isfinite(s.u[b]) && s.u[b] > 0) u.push_back(s.u[b]);
            f.push_back(std::abs(s.f[b]));
            fmax = std::max(fmax, std::abs(s.f[b]));
            if (s.f[b] < 0) {
                neg_sq += s.f[b] * s.f[b];
                ++neg;
            }
        }
        double e = 0;
        if (2 * u.size() >= indices.size() && !u.empty()) {
            e = quantile(u, 0.05);
        } else if (neg >= kMinNegativeValues) {
            // A value that came out negative is a near-zero true value plus noise: for a true
            // value 0 the negative half of N(0, b²) has RMS b, and a true value above 0 only
            // makes negatives rarer and smaller, so this underestimates b rather than over.
            e = std::sqrt(neg_sq / double(neg));
        } else {
            e = 1e-3 * quantile(f, 0.5);
        }
        floor[b] = std::max({e, 1e-6 * fmax, 1e-12});
    }
    return floor;
}

std::vector<double> log_offsets(const SampleSet& set, std::span<const size_t> indices) {
    return absolute_noise_floor(set, indices);
}

FitSamples prepare_fit_samples(const SampleSet& set, std::span<const size_t> indices,
                               std::span<const double> eps, const LogResidualOptions& options) {
    const int nb = int(set.bands.size());
    BRDFKIT_CHECK(int(eps.size()) == nb);
    FitSamples out;
    out.bands = nb;
    out.eps.assign(eps.begin(), eps.end());
    out.coords.reserve(indices.size());
    out.wi.reserve(indices.size());
    out.wo.reserve(indices.size());
    out.y.reserve(indices.size() * size_t(nb));
    out.weight.reserve(indices.size() * size_t(nb));
    for (size_t i : indices) {
        const Sample& s = set.samples[i];
        const Vec3d wi = spherical_direction(s.theta_i_deg * kRadPerDeg, s.phi_i_deg * kRadPerDeg);
        const Vec3d wo = spherical_direction(s.theta_o_deg * kRadPerDeg, s.phi_o_deg * kRadPerDeg);
        SpecularCoordsd c = to_specular(wi, wo);
        c.phi = fold_phi(c.phi);
        out.coords.push_back(c);
        out.wi.push_back(wi);
        out.wo.push_back(wo);
        out.source_index.push_back(i);
        for (int b = 0; b < nb; ++b) {
            const double f = s.f[size_t(b)], u = s.u[size_t(b)];
            out.y.push_back(log_compress(f, eps[size_t(b)]));
            double sigma_y = options.default_relative_uncertainty;
            if (std::isfinite(u) && u >= 0) {
                sigma_y = u / (std::max(f, 0.0) + eps[size_t(b)]);
            } else if (size_t(b) < options.absolute_floor.size()) {
                // Unknown u: the default relative uncertainty with the band's absolute floor
                // in quadrature, u = sqrt((r f)² + floor²), so noise-level values weigh little.
                const double uf = std::hypot(options.default_relative_uncertainty * std::max(f, 0.0),
                                             options.absolute_floor[size_t(b)]);
                sigma_y = uf / (std::max(f, 0.0) + eps[size_t(b)]);
            }
            sigma_y = std::clamp(sigma_y, options.min_relative_uncertainty, 10.0);
            out.weight.push_back(1 / sigma_y);
        }
    }
    return out;
}

}  // namespace brdfkit
