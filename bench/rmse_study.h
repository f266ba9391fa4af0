// rmse_study.h — noise against samples and time for the render benchmarks (header-only; bench/
// is not a library). Noise is the relative RMSE against a converged reference of the same
// configuration: the RMS over pixels and channels of (image − reference), divided by the
// reference's mean. Monte Carlo noise falls as c / sqrt(spp), and the reference's own noise
// (c² / reference_spp, independent seeds) adds in quadrature, so the fitted c is
//   c² = mean over the points of  err² / (1/spp + 1/reference_spp),
// the fit of daylight_bench; render_bench's --rmse-study uses relative_rmse and
// interpolate_seconds_at. cpu_seconds() is the cost both benches time renders in.
#pragma once
#include <brdfkit/data_formats/hdr_image.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <optional>
#include <vector>

namespace brdfkit::bench {

// CPU seconds of this process (all threads): unlike wall time, hardly affected by the other
// work on a shared machine.
inline double cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Relative RMSE of `a` against `ref` over the pixels whose mask entry is non-zero (all pixels
// when `mask` is empty); both images the same size and channel count. 0 when the reference's
// mean over the region is not positive (nothing to compare) — callers check the mask size.
inline double relative_rmse(const HdrImage& a, const HdrImage& ref, const std::vector<uint8_t>& mask = {}) {
    double s = 0, m = 0, n = 0;
    const size_t channels = size_t(ref.channels);
    for (size_t p = 0; p < ref.pixel_count(); ++p) {
        if (!mask.empty() && !mask[p]) continue;
        for (size_t c = 0; c < channels; ++c) {
            const size_t i = p * channels + c;
            const double d = double(a.pixels[i]) - double(ref.pixels[i]);
            s += d * d;
            m += ref.pixels[i];
            n += 1;
        }
    }
    if (n == 0 || m <= 0) return 0;
    return std::sqrt(s / n) / (m / n);
}

struct RmsePoint {
    int spp = 0;
    double seconds = 0;   // the render's cost (CPU seconds in daylight_bench)
    double rel_rmse = 0;  // against the reference
};

struct RmseFit {
    double c = 0;                // rel_rmse = c / sqrt(spp) (reference noise removed)
    double seconds_per_spp = 0;  // mean over the points
    double spp_at(double target) const { return (c / target) * (c / target); }
    double seconds_at(double target) const { return spp_at(target) * seconds_per_spp; }
};

inline RmseFit fit_inverse_sqrt(const std::vector<RmsePoint>& points, int reference_spp) {
    RmseFit f;
    if (points.empty()) return f;
    double c2 = 0;
    for (const RmsePoint& p : points) {
        c2 += p.rel_rmse * p.rel_rmse / (1.0 / p.spp + 1.0 / reference_spp);
        f.seconds_per_spp += p.seconds / p.spp;
    }
    f.c = std::sqrt(c2 / double(points.size()));
    f.seconds_per_spp /= double(points.size());
    return f;
}

// The cost at which the measured curve crosses `target`, by log-log interpolation between the
// two points that bracket it, each point's error first freed of the reference's share
// (fit.c² / reference_spp). nullopt when no pair of points brackets the target (the fit's
// seconds_at is then an extrapolation).
inline std::optional<double> interpolate_seconds_at(const std::vector<RmsePoint>& points, const RmseFit& fit,
                                                    int reference_spp, double target) {
    auto own = [&](const RmsePoint& p) {
        const double e2 = p.rel_rmse * p.rel_rmse - fit.c * fit.c / reference_spp;
        return std::sqrt(std::max(e2, 1e-30));
    };
    for (size_t i = 1; i < points.size(); ++i) {
        const double e0 = own(points[i - 1]), e1 = own(points[i]);
        if (e0 >= target && e1 <= target && e0 > e1) {
            const double t = std::log(e0 / target) / std::log(e0 / e1);
            return std::exp(std::log(points[i - 1].seconds) + t * std::log(points[i].seconds / points[i - 1].seconds));
        }
    }
    return std::nullopt;
}

}  // namespace brdfkit::bench
