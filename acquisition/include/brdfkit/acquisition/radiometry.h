// radiometry.h — from raw camera codes to absolute BRDF values with uncertainties: dark frames,
// the photon-transfer noise model, the linear HDR merge of exposure brackets, and the white
// reference ratio (docs/capture.md, docs/camera.md). Pure functions on pixel arrays; the capture runner
// (capture.h) decides which frames to take.
//
// Conventions: codes are Mono12 DN (black offset included); a "signal" is code − dark mean, DN;
// a "rate" is signal / exposure time, DN/s. Every frame handed to these functions covers the same
// analysis window (the same sensor pixels), so the fixed-pattern response (PRNU) cancels in the
// ratio of a sample to the white reference.
//
// Noise model (EMVA 1288, linear sensor): the temporal variance of one pixel's code is
//     σ²_y = K · μ_signal + σ²_0,
// K the system gain (DN per electron) and σ²_0 the dark temporal variance (read noise, dark shot
// noise and the 1/12 DN² of quantisation). Both come from a photon-transfer fit: pairs of frames
// of a uniform target at several exposures; the variance of a pair's difference over 2 removes
// every fixed pattern (DSNU, PRNU).
//
// Approximations, named: the dark mean of a pixel is taken from `frames` dark frames at the same
// exposure (its noise, σ²_0 / frames, enters each sample's variance, its correlation between
// frames of one bracket is neglected); the frame-level signal (window mean) sets a frame's weight,
// so a pixel's own noise never biases its weight; the white reference's calibration uncertainty
// (Spectralon: < 1 % absolute) is a systematic common to a whole session and is not in u — the
// session file states it.
#pragma once
#include <brdfkit/core/result.h>

#include <cstdint>
#include <span>
#include <vector>

namespace brdfkit {

// Exposure ladder: 10 µs · 4^step, step 0..kExposureSteps − 1 (10 µs … 10.49 s). Whole
// microseconds, so the camera register holds them exactly; a factor 4 between steps keeps a
// bracket short and its neighbours' signal ranges overlapping.
inline constexpr int kExposureSteps = 11;
double ladder_exposure_us(int step);
// The step whose exposure is closest (in log) to `exposure_us`, clamped to the ladder.
int ladder_step(double exposure_us);

// The mean code of a frame (or of an analysis window), DN.
double mean_code(std::span<const uint16_t> codes);

struct NoiseModel {
    double gain_dn_per_e = 0;      // K
    double dark_variance_dn2 = 0;  // σ²_0
    // Temporal variance of one pixel's code at `signal_dn` above dark, DN².
    double variance_dn2(double signal_dn) const;
};

struct PhotonTransferPoint {
    double mean_signal_dn = 0;  // window mean of (code − dark), DN
    double variance_dn2 = 0;    // temporal variance per pixel, DN²
    int64_t pixels = 0;
};

// One photon-transfer point from two frames of the same uniform scene: mean signal over the
// pixels (against `dark_mean_dn`, or 0 when empty) and var(a − b) / 2. Errors: InvalidArgument for
// frames of different sizes or too few pixels (< 16).
[[nodiscard]] Result<PhotonTransferPoint> photon_transfer_point(std::span<const uint16_t> a,
                                                                std::span<const uint16_t> b,
                                                                std::span<const double> dark_mean_dn);
// Weighted least-squares line σ² = K μ + σ²_0 through the points (weights: the inverse variance of
// a variance estimate, 2σ⁴/(n−1)). Errors: InvalidArgument with fewer than 3 points or a
// non-positive K (the scene was not lit, or the points do not span a range of signals).
[[nodiscard]] Result<NoiseModel> fit_photon_transfer(std::span<const PhotonTransferPoint> points);

// The per-pixel mean of dark frames at one exposure.
struct DarkMap {
    double exposure_us = 0;
    int frames = 0;
    std::vector<double> mean_dn;  // per pixel of the analysis window
    double window_mean_dn() const;
};
// Errors: InvalidArgument for no frames or frames of different sizes.
[[nodiscard]] Result<DarkMap> average_dark(const std::vector<std::vector<uint16_t>>& frames, double exposure_us);

// One exposure of a bracket: its codes (the analysis window) and the dark map for its exposure.
struct BracketFrame {
    double exposure_us = 0;
    std::span<const uint16_t> codes;
    const DarkMap* dark = nullptr;
};

struct MergeLimits {
    // A code at or above this is treated as saturated (a margin below the calibrated clipping
    // level, so a pixel whose mean sits just under full well, and clips on some frames, is out).
    double saturated_code = 4095;
    // Frames whose window mean signal is below this many DN add little and are left out when a
    // brighter frame exists (near-black exclusion; decided per frame, so no pixel's own noise
    // decides whether it is kept).
    double min_signal_dn = 20;
};

struct MergedSignal {
    double rate_dn_per_s = 0;  // window mean of the merged per-pixel rates
    double u_rate = 0;         // its standard uncertainty
    bool saturated = false;    // some pixel was saturated in every frame (the rate is then a lower bound)
    int frames_used = 0;
    double exposure_us = 0;    // the longest exposure that contributed
    double peak_fill = 0;      // brightest pixel signal of that exposure / (saturated_code − black)
};

// Linear HDR merge with inverse-variance weights: for each pixel, over the frames where its code
// is below limits.saturated_code, rate = Σ w_j s_j/t_j ÷ Σ w_j with w_j = t_j² / (σ²_y(m_j) +
// σ²_0/N_dark), m_j the frame's window mean signal; u²(rate) = 1/Σ w_j. The window value is the
// mean over pixels, u² = Σ u_p² / N². Errors: InvalidArgument for no frames, a frame without its
// dark map, or sizes that disagree.
[[nodiscard]] Result<MergedSignal> merge_brackets(std::span<const BracketFrame> frames, const NoiseModel& noise,
                                                  const MergeLimits& limits, double black_dn);

struct BrdfValue {
    double f = 0;  // 1/sr
    double u = 0;  // standard uncertainty, 1/sr
};

// Absolute BRDF from the white reference (docs/capture.md, "Brackets, merge, absolute BRDF"):
//     f = (S / S_ref) · (ρ_ref / π) · (cos θ_ref / cos θi),
// S, S_ref rates of the same band and window, u from both rates' uncertainties (independent).
BrdfValue absolute_brdf(double rate, double u_rate, double white_rate, double u_white_rate, double white_reflectance,
                        double cos_theta_white, double cos_theta_i);

}  // namespace brdfkit
