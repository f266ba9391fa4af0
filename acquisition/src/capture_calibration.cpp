// capture_calibration.cpp — the capture's calibration epochs (capture.h, "Calibration";
// radiometry.h has the arithmetic): the black level, the clipping level, base exposures, the
// photon-transfer noise model and the white reference rates; reference re-checks on resume and
// after a reconnect; dark frames per exposure and the per-geometry dark check.
#include "capture_run.h"

#include <brdfkit/core/log.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace brdfkit::internal {

namespace {

constexpr Logger kLog("capture");

}  // namespace

Result<void> CaptureRun::measure_darks(int step) {
    BRDFKIT_TRY(set_window(o_.window_px));
    BRDFKIT_TRY(shutter(false));
    std::vector<std::vector<uint16_t>> frames(size_t(std::max(o_.dark_frames, 1)));
    for (size_t i = 0; i < frames.size(); ++i)
        BRDFKIT_TRY(grab_clean(
            step, key_of({kKeyDark, uint64_t(cal_.epoch), uint64_t(step), i, uint64_t(s_.dark_refreshes)}), frames[i]));
    auto m = average_dark(frames, exposure_of(step));
    if (!m) return m.error();
    cal_.darks[step] = std::move(*m);
    return {};
}

Result<const DarkMap*> CaptureRun::dark(int step) {
    if (!cal_.darks.count(step)) {
        const bool was_open = shutter_.value_or(false);
        BRDFKIT_TRY(measure_darks(step));
        if (was_open) BRDFKIT_TRY(shutter(true));
    }
    return &cal_.darks.at(step);
}

Result<MergedSignal> CaptureRun::white_signal(size_t band, uint64_t key_kind, uint64_t key_extra) {
    BRDFKIT_TRY(use_filter(band));
    const int step = cal_.white[band].base_step;
    auto d = dark(step);
    if (!d) return d.error();
    BRDFKIT_TRY(shutter(true));
    std::vector<std::vector<uint16_t>> frames(size_t(std::max(o_.white_frames, 1)));
    std::vector<BracketFrame> bf;
    for (size_t i = 0; i < frames.size(); ++i) {
        BRDFKIT_TRY(grab(step, key_of({key_kind, uint64_t(cal_.epoch), band, i, key_extra}), frames[i]));
        bf.push_back({exposure_of(step), frames[i], *d});
    }
    MergeLimits limits{cal_.saturated_code, 0};
    auto m = merge_brackets(bf, cal_.noise, limits, cal_.black_dn);
    if (!m) return m.error();
    if (m->saturated)
        return unexpected(ErrorCode::Calibration,
                          camera_->describe() + ": the white reference saturates at its base exposure");
    return m;
}

Result<void> CaptureRun::calibrate(int64_t row) {
    BRDFKIT_TRY(start_epoch(row));
    // Black level and dark noise at the shortest exposure.
    BRDFKIT_TRY(measure_darks(0));
    cal_.black_dn = cal_.darks[0].window_mean_dn();
    auto band0_rate = measure_clipping_level();
    if (!band0_rate) return band0_rate.error();
    BRDFKIT_TRY(choose_base_exposures(*band0_rate));
    BRDFKIT_TRY(measure_photon_transfer());
    BRDFKIT_TRY(measure_white_rates());
    BRDFKIT_TRY(check_black_held());
    return record_epoch(row);
}

Result<void> CaptureRun::move_to_white_tile() {
    BRDFKIT_TRY(use_slot(SampleSlot::WhiteReference));
    auto reached = gonio_->move_to(white_pose_);
    if (!reached) return reached.error();
    return set_window(o_.window_px);
}

Result<void> CaptureRun::start_epoch(int64_t row) {
    Calibration c;
    c.epoch = epoch_of(row);
    c.start_row = row;
    c.white.resize(bands_.size());
    cal_ = std::move(c);
    have_cal_ = false;
    BRDFKIT_TRY(move_to_white_tile());
    return use_filter(0);
}

// Ramps the exposure on the white tile until two successive frames are pinned at the same code
// (a single full-scale frame may be a glitch). The band's rate then comes from the longest ramp
// frame without a saturated pixel.
Result<double> CaptureRun::measure_clipping_level() {
    BRDFKIT_TRY(shutter(true));
    std::vector<uint16_t> codes;
    struct RampFrame {
        int step;
        double mean_signal, max_code;
    };
    std::vector<RampFrame> ramp;
    double pinned_code = -1;
    int pinned_steps = 0;
    for (int step = 0; step < kExposureSteps && pinned_steps < 2; ++step) {
        BRDFKIT_TRY(grab(step, key_of({kKeyRamp, uint64_t(cal_.epoch), uint64_t(step)}), codes));
        const auto [lo, hi] = std::minmax_element(codes.begin(), codes.end());
        const double mean = mean_code(codes);
        if (*hi - *lo <= 2 && mean > cal_.black_dn + 100) {
            pinned_steps = pinned_steps > 0 && std::abs(mean - pinned_code) <= 2 ? pinned_steps + 1 : 1;
            pinned_code = mean;
            continue;
        }
        pinned_steps = 0;
        ramp.push_back({step, mean - cal_.black_dn, double(*hi)});
    }
    if (pinned_steps < 2)
        return unexpected(ErrorCode::Calibration,
                          camera_->describe() +
                              ": the white reference does not reach saturation (lamp off? sample changer?)");
    cal_.clip_code = pinned_code;
    cal_.saturated_code = cal_.black_dn + kSaturationMargin * (cal_.clip_code - cal_.black_dn);
    double best_rate = 0;
    for (const RampFrame& f : ramp)
        if (f.max_code < cal_.saturated_code && f.mean_signal > 0)
            best_rate = f.mean_signal / (exposure_of(f.step) * 1e-6);
    if (!(best_rate > 0))
        return unexpected(ErrorCode::Calibration,
                          camera_->describe() + ": the white reference gives no signal below saturation");
    return best_rate;
}

// Base exposure per band: the longest ladder step with the white tile at ≤ 70 % of the range.
// Band 0's rate is known from the ramp; the others are probed once at band 0's base exposure.
Result<void> CaptureRun::choose_base_exposures(double band0_rate) {
    const double range = cal_.usable_range();
    auto base_for = [&](double rate) {
        int best = 0;
        for (int step = 0; step < kExposureSteps; ++step)
            if (rate * ladder_exposure_us(step) * 1e-6 <= kBaseWhiteFill * range) best = step;
        return best;
    };
    cal_.white[0].base_step = base_for(band0_rate);
    std::vector<uint16_t> codes;
    for (size_t b = 1; b < bands_.size(); ++b) {
        BRDFKIT_TRY(use_filter(b));
        BRDFKIT_TRY(grab_clean(cal_.white[0].base_step, key_of({kKeyProbe, uint64_t(cal_.epoch), b}), codes));
        double rate = (mean_code(codes) - cal_.black_dn) / (exposure_of(cal_.white[0].base_step) * 1e-6);
        if (*std::max_element(codes.begin(), codes.end()) >= cal_.saturated_code) rate = band0_rate * 4;
        cal_.white[b].base_step = base_for(std::max(rate, 1.0));
    }
    return {};
}

// Photon transfer on a larger window of the white tile (band 0): frame pairs at four exposures
// below the base, and a dark pair.
Result<void> CaptureRun::measure_photon_transfer() {
    BRDFKIT_TRY(use_filter(0));
    BRDFKIT_TRY(set_window(o_.noise_window_px));
    std::vector<PhotonTransferPoint> points;
    std::vector<uint16_t> a, b2;
    BRDFKIT_TRY(shutter(false));
    const int base0 = cal_.white[0].base_step;
    BRDFKIT_TRY(grab_clean(base0, key_of({kKeyPtc, uint64_t(cal_.epoch), 100}), a));
    BRDFKIT_TRY(grab_clean(base0, key_of({kKeyPtc, uint64_t(cal_.epoch), 101}), b2));
    auto dark_point = photon_transfer_point(a, b2, {});
    if (!dark_point) return dark_point.error();
    double wide_black = dark_point->mean_signal_dn;
    dark_point->mean_signal_dn = 0;
    points.push_back(*dark_point);
    BRDFKIT_TRY(shutter(true));
    for (int k = 0; k < 4 && base0 - k >= 0; ++k) {
        const int step = base0 - k;
        BRDFKIT_TRY(grab_clean(step, key_of({kKeyPtc, uint64_t(cal_.epoch), uint64_t(2 * k)}), a));
        BRDFKIT_TRY(grab_clean(step, key_of({kKeyPtc, uint64_t(cal_.epoch), uint64_t(2 * k + 1)}), b2));
        auto p = photon_transfer_point(a, b2, {});
        if (!p) return p.error();
        p->mean_signal_dn -= wide_black;
        points.push_back(*p);
    }
    auto noise = fit_photon_transfer(points);
    if (!noise) return unexpected(noise.error().code, camera_->describe() + ": " + noise.error().message);
    cal_.noise = *noise;
    return set_window(o_.window_px);
}

// White reference rate per band at its base exposure.
Result<void> CaptureRun::measure_white_rates() {
    for (size_t band = 0; band < bands_.size(); ++band) {
        auto w = white_signal(band, kKeyWhite, 0);
        if (!w) return w.error();
        cal_.white[band].rate = w->rate_dn_per_s;
        cal_.white[band].u_rate = w->u_rate;
    }
    return {};
}

// The black level once more: a drift during the calibration would bias every white rate, and so
// every BRDF of the epoch, by the darks subtracted: the runner re-homes and calibrates again.
Result<void> CaptureRun::check_black_held() {
    BRDFKIT_TRY(shutter(false));
    std::vector<uint16_t> codes;
    BRDFKIT_TRY(grab_clean(0, key_of({kKeyCalibrationDark, uint64_t(cal_.epoch)}), codes));
    if (black_moved(codes))
        return unexpected(ErrorCode::Calibration, camera_->describe() + ": the black level moved by " +
                                                      std::to_string(black_shift(codes)) +
                                                      " DN during the calibration");
    return shutter(true);
}

// The epoch is in force: recorded in session.json and the log, and the sample back in the beam.
Result<void> CaptureRun::record_epoch(int64_t row) {
    have_cal_ = true;
    need_recheck_ = false;
    ++s_.epochs;
    json e = {{"epoch", cal_.epoch}, {"start_row", row}, {"t_s", inst_.now_s() - t0_ + session_t_offset_},
              {"black_dn", cal_.black_dn}, {"clip_code", cal_.clip_code},
              {"gain_dn_per_e", cal_.noise.gain_dn_per_e}, {"dark_variance_dn2", cal_.noise.dark_variance_dn2}};
    for (size_t band = 0; band < bands_.size(); ++band)
        e["white_" + bands_[band].name] = {{"base_exposure_us", exposure_of(cal_.white[band].base_step)},
                                           {"rate_dn_per_s", cal_.white[band].rate}};
    session_["epochs"].push_back(e);
    std::ostringstream msg;
    msg << "calibration epoch " << cal_.epoch << " at row " << row << ": black " << cal_.black_dn << " DN, clip "
        << cal_.clip_code << " DN, K " << cal_.noise.gain_dn_per_e << " DN/e-, dark sigma "
        << std::sqrt(cal_.noise.dark_variance_dn2) << " DN";
    kLog.info(msg.str());
    BRDFKIT_TRY(use_slot(SampleSlot::Sample));
    return save_session();
}

Result<bool> CaptureRun::recheck(int64_t row) {
    ++s_.rechecks;
    BRDFKIT_TRY(move_to_white_tile());
    BRDFKIT_TRY(shutter(false));
    std::vector<std::vector<uint16_t>> frames(size_t(std::max(o_.dark_frames, 1)));
    for (size_t i = 0; i < frames.size(); ++i)
        BRDFKIT_TRY(grab_clean(0, key_of({kKeyCheck, uint64_t(s_.rechecks), 1000 + i}), frames[i]));
    auto black = average_dark(frames, exposure_of(0));
    if (!black) return black.error();
    const double black_shift = black->window_mean_dn() - cal_.black_dn;
    bool ok = std::abs(black_shift) <= 0.5;
    double worst = 0;
    for (size_t band = 0; band < bands_.size() && ok; ++band) {
        auto w = white_signal(band, kKeyCheck, uint64_t(s_.rechecks));
        if (!w) return w.error();
        const double rel = w->rate_dn_per_s / cal_.white[band].rate - 1;
        worst = std::max(worst, std::abs(rel));
        ok = ok && std::abs(rel) <= o_.recheck_tolerance;
    }
    BRDFKIT_TRY(use_slot(SampleSlot::Sample));
    std::ostringstream msg;
    msg << "references re-checked at row " << row << ": black level moved " << black_shift
        << " DN, white reference by " << worst * 100 << " %";
    if (ok) {
        kLog.info(msg.str() + "; the stored calibration stays in force");
    } else {
        kLog.warning(msg.str() + "; a new calibration epoch starts");
    }
    need_recheck_ = false;
    return ok;
}

double CaptureRun::black_shift(const std::vector<uint16_t>& codes) const {
    return mean_code(codes) - cal_.darks.at(0).window_mean_dn();
}

bool CaptureRun::black_moved(const std::vector<uint16_t>& codes) const {
    const double sigma = std::sqrt(cal_.noise.dark_variance_dn2 / double(codes.size()) * (1 + 1.0 / o_.dark_frames));
    return std::abs(black_shift(codes)) > std::max(6 * sigma, 0.5);
}

// Returns whether the black level had moved (and the dark frames were retaken). `check` 0 is the
// check before a geometry's exposures, 1, 2, … the checks after them.
Result<bool> CaptureRun::monitor_dark(int64_t row, uint64_t check) {
    BRDFKIT_TRY(shutter(false));
    std::vector<uint16_t> codes;
    const uint64_t key = check == 0 ? key_of({kKeyMonitor, uint64_t(row), uint64_t(s_.retries)})
                                    : key_of({kKeyMonitor, uint64_t(row), uint64_t(s_.retries), check});
    BRDFKIT_TRY(grab_clean(0, key, codes));
    const double shift = black_shift(codes);
    if (black_moved(codes)) {
        ++s_.dark_refreshes;
        kLog.warning("row " + std::to_string(row) + ": the black level moved by " + std::to_string(shift) +
                     " DN; taking new dark frames");
        std::vector<int> steps;
        for (const auto& [step, map] : cal_.darks) steps.push_back(step);
        for (int step : steps) BRDFKIT_TRY(measure_darks(step));
        cal_.black_dn = cal_.darks.at(0).window_mean_dn();
        cal_.saturated_code = cal_.black_dn + kSaturationMargin * (cal_.clip_code - cal_.black_dn);
        BRDFKIT_TRY(save_session());
        BRDFKIT_TRY(shutter(true));
        return true;
    }
    BRDFKIT_TRY(shutter(true));
    return false;
}

}  // namespace brdfkit::internal
