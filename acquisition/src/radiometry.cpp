#include <brdfkit/acquisition/radiometry.h>
#include <brdfkit/core/angles.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace brdfkit {

double ladder_exposure_us(int step) {
    step = std::clamp(step, 0, kExposureSteps - 1);
    return 10.0 * std::pow(4.0, step);
}

int ladder_step(double exposure_us) {
    if (!(exposure_us > 10)) return 0;
    const int step = int(std::lround(std::log(exposure_us / 10.0) / std::log(4.0)));
    return std::clamp(step, 0, kExposureSteps - 1);
}

double mean_code(std::span<const uint16_t> codes) {
    if (codes.empty()) return 0;
    double sum = 0;
    for (uint16_t v : codes) sum += v;
    return sum / double(codes.size());
}

double NoiseModel::variance_dn2(double signal_dn) const {
    return dark_variance_dn2 + gain_dn_per_e * std::max(signal_dn, 0.0);
}

Result<PhotonTransferPoint> photon_transfer_point(std::span<const uint16_t> a, std::span<const uint16_t> b,
                                                  std::span<const double> dark_mean_dn) {
    if (a.size() != b.size() || (!dark_mean_dn.empty() && dark_mean_dn.size() != a.size()))
        return unexpected(ErrorCode::InvalidArgument, "photon transfer: frames of different sizes");
    if (a.size() < 16) return unexpected(ErrorCode::InvalidArgument, "photon transfer: fewer than 16 pixels");
    const double n = double(a.size());
    double sum = 0, diff_sum = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        const double dark = dark_mean_dn.empty() ? 0.0 : dark_mean_dn[i];
        sum += 0.5 * (double(a[i]) + double(b[i])) - dark;
        diff_sum += double(a[i]) - double(b[i]);
    }
    const double diff_mean = diff_sum / n;
    double ss = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        const double d = double(a[i]) - double(b[i]) - diff_mean;
        ss += d * d;
    }
    return PhotonTransferPoint{sum / n, ss / (n - 1) / 2, int64_t(a.size())};
}

Result<NoiseModel> fit_photon_transfer(std::span<const PhotonTransferPoint> points) {
    if (points.size() < 3)
        return unexpected(ErrorCode::InvalidArgument, "photon transfer fit needs at least 3 points, got " +
                                                          std::to_string(points.size()));
    // Weighted least squares in two unknowns; a variance estimate from n pixels has variance
    // 2σ⁴/(n−1), so each point weighs (n−1)/(2σ⁴). Iterate once with the fitted line's σ² (the
    // measured one would favour points that happened to come out low).
    NoiseModel model;
    for (int pass = 0; pass < 2; ++pass) {
        double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
        for (const PhotonTransferPoint& p : points) {
            const double sigma2 = pass == 0 ? std::max(p.variance_dn2, 1e-6)
                                            : std::max(model.variance_dn2(p.mean_signal_dn), 1e-6);
            const double w = double(std::max<int64_t>(p.pixels - 1, 1)) / (2 * sigma2 * sigma2);
            sw += w;
            sx += w * p.mean_signal_dn;
            sy += w * p.variance_dn2;
            sxx += w * p.mean_signal_dn * p.mean_signal_dn;
            sxy += w * p.mean_signal_dn * p.variance_dn2;
        }
        const double det = sw * sxx - sx * sx;
        if (!(std::abs(det) > 0))
            return unexpected(ErrorCode::InvalidArgument, "photon transfer fit: the points do not span a signal range");
        model.gain_dn_per_e = (sw * sxy - sx * sy) / det;
        model.dark_variance_dn2 = std::max((sy - model.gain_dn_per_e * sx) / sw, 1.0 / 12);
    }
    if (!(model.gain_dn_per_e > 0) || !std::isfinite(model.gain_dn_per_e))
        return unexpected(ErrorCode::InvalidArgument,
                          "photon transfer fit: non-positive system gain (" + std::to_string(model.gain_dn_per_e) +
                              " DN/e-); was the target lit?");
    return model;
}

double DarkMap::window_mean_dn() const {
    if (mean_dn.empty()) return 0;
    double s = 0;
    for (double v : mean_dn) s += v;
    return s / double(mean_dn.size());
}

Result<DarkMap> average_dark(const std::vector<std::vector<uint16_t>>& frames, double exposure_us) {
    if (frames.empty()) return unexpected(ErrorCode::InvalidArgument, "dark map: no frames");
    DarkMap map;
    map.exposure_us = exposure_us;
    map.frames = int(frames.size());
    map.mean_dn.assign(frames[0].size(), 0.0);
    for (const auto& f : frames) {
        if (f.size() != map.mean_dn.size())
            return unexpected(ErrorCode::InvalidArgument, "dark map: frames of different sizes");
        for (size_t i = 0; i < f.size(); ++i) map.mean_dn[i] += f[i];
    }
    for (double& v : map.mean_dn) v /= double(frames.size());
    return map;
}

Result<MergedSignal> merge_brackets(std::span<const BracketFrame> frames, const NoiseModel& noise,
                                    const MergeLimits& limits, double black_dn) {
    if (frames.empty()) return unexpected(ErrorCode::InvalidArgument, "bracket merge: no frames");
    const size_t n = frames[0].codes.size();
    if (n == 0) return unexpected(ErrorCode::InvalidArgument, "bracket merge: empty frames");
    struct FrameInfo {
        double t_s, weight_per_t2, mean_signal;
        bool keep;
    };
    std::vector<FrameInfo> info;
    double brightest_mean = -1e300;
    for (const BracketFrame& fr : frames) {
        if (!fr.dark) return unexpected(ErrorCode::InvalidArgument, "bracket merge: a frame has no dark map");
        if (fr.codes.size() != n || fr.dark->mean_dn.size() != n)
            return unexpected(ErrorCode::InvalidArgument, "bracket merge: frame and dark sizes disagree");
        if (!(fr.exposure_us > 0)) return unexpected(ErrorCode::InvalidArgument, "bracket merge: exposure must be > 0");
        double sum = 0;
        int64_t unsat = 0;
        for (size_t i = 0; i < n; ++i) {
            if (fr.codes[i] >= limits.saturated_code) continue;
            sum += double(fr.codes[i]) - fr.dark->mean_dn[i];
            ++unsat;
        }
        const double mean = unsat > 0 ? sum / double(unsat) : 0;
        const double var = noise.variance_dn2(mean) + noise.dark_variance_dn2 / std::max(fr.dark->frames, 1);
        const double t = fr.exposure_us * 1e-6;
        info.push_back({t, 1.0 / var, mean, true});
        if (unsat > 0) brightest_mean = std::max(brightest_mean, mean);
    }
    // Near-black frames are dropped when a frame with enough signal exists.
    if (brightest_mean >= limits.min_signal_dn)
        for (FrameInfo& fi : info) fi.keep = fi.mean_signal >= limits.min_signal_dn;

    MergedSignal out;
    double sum_rate = 0, sum_var = 0;
    int64_t pixels = 0;
    std::vector<char> used(frames.size(), 0);
    for (size_t i = 0; i < n; ++i) {
        double sw = 0, swr = 0;
        size_t shortest = 0;
        for (size_t j = 0; j < frames.size(); ++j) {
            if (frames[j].exposure_us < frames[shortest].exposure_us) shortest = j;
            if (!info[j].keep || frames[j].codes[i] >= limits.saturated_code) continue;
            const double s = double(frames[j].codes[i]) - frames[j].dark->mean_dn[i];
            const double w = info[j].t_s * info[j].t_s * info[j].weight_per_t2;
            sw += w;
            swr += w * s / info[j].t_s;
            used[j] = 1;
        }
        if (sw > 0) {
            sum_rate += swr / sw;
            sum_var += 1 / sw;
        } else {
            // Saturated everywhere: the clipped code of the shortest exposure is a lower bound.
            out.saturated = true;
            const BracketFrame& fr = frames[shortest];
            sum_rate += (double(fr.codes[i]) - fr.dark->mean_dn[i]) / (fr.exposure_us * 1e-6);
            sum_var += noise.variance_dn2(limits.saturated_code - black_dn) / std::pow(fr.exposure_us * 1e-6, 2);
        }
        ++pixels;
    }
    out.rate_dn_per_s = sum_rate / double(pixels);
    out.u_rate = std::sqrt(sum_var) / double(pixels);
    for (size_t j = 0; j < frames.size(); ++j) {
        if (!used[j]) continue;
        ++out.frames_used;
        if (frames[j].exposure_us > out.exposure_us) {
            out.exposure_us = frames[j].exposure_us;
            double peak = 0;
            for (size_t i = 0; i < n; ++i)
                if (frames[j].codes[i] < limits.saturated_code)
                    peak = std::max(peak, double(frames[j].codes[i]) - frames[j].dark->mean_dn[i]);
            out.peak_fill = peak / std::max(limits.saturated_code - black_dn, 1.0);
        }
    }
    if (out.frames_used == 0) out.exposure_us = frames[0].exposure_us;
    return out;
}

BrdfValue absolute_brdf(double rate, double u_rate, double white_rate, double u_white_rate, double white_reflectance,
                        double cos_theta_white, double cos_theta_i) {
    BrdfValue v;
    const double scale = white_reflectance / kPi * cos_theta_white / cos_theta_i / white_rate;
    v.f = rate * scale;
    const double rel_white = u_white_rate / white_rate;
    v.u = std::sqrt(std::pow(u_rate * scale, 2) + std::pow(v.f * rel_white, 2));
    return v;
}

}  // namespace brdfkit
