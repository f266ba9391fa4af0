// fit_samples.h — samples prepared for a fit: geometry in (σ, ϑ, φ) and as directions, and each
// value in the log-compressed form both fit stages and the validation share.
//
// Log compression: BRDF values span 5+ decades (a clearcoat peak of 1e4 1/sr beside a dark
// pigment at 1e-3), so residuals are differences of y = log(max(f, 0) + ε_b), with ε_b > 0 a
// per-band offset near the absolute noise floor. The offset keeps the log finite for the zero and
// negative values that dark-subtracted measurements produce and stops the fit from chasing noise
// in values far below the floor. A sample's weight is 1/σ_y with σ_y = u/(max(f, 0) + ε_b), the
// first-order uncertainty of y (the relative uncertainty u/f where f ≫ ε_b), clamped to
// [min_relative_uncertainty, 10]; samples with unknown u (NaN) get default_relative_uncertainty.
#pragma once
#include <brdfkit/core/coords.h>
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/sample_set.h>

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

// The robust loss applied to data residuals (in units of σ_y), against gross outliers.
// Huber(s): quadratic up to s, linear beyond; Cauchy(s): s²·log(1 + (r/s)²), whose influence
// falls off beyond s, so a ×10 outlier (≈ 2.3 in y, ~100 σ_y) barely pulls. None: plain least
// squares (to show what outliers do).
enum class RobustLoss { None, Huber, Cauchy };
const char* to_string(RobustLoss loss);
// "none", "huber", "cauchy". Errors: InvalidArgument listing the valid names.
[[nodiscard]] Result<RobustLoss> parse_robust_loss(std::string_view name);

struct LogResidualOptions {
    double default_relative_uncertainty = 0.05;  // σ_y when a sample's u is unknown
    double min_relative_uncertainty = 0.005;     // no sample is trusted beyond this
    // Absolute noise floor per band (1/sr, absolute_noise_floor()); when given, a sample with
    // unknown u gets u = sqrt((default_relative_uncertainty·f)² + floor²) instead of the bare
    // relative default, so values at the noise level do not weigh like bright ones.
    std::vector<double> absolute_floor;
};

struct FitSamples {
    int bands = 0;
    std::vector<SpecularCoordsd> coords;  // φ folded into [0, π] (isotropy)
    std::vector<Vec3d> wi, wo;            // unit directions, local frame, z ≥ 0
    std::vector<double> y;                // size()·bands: log(max(f, 0) + ε_b)
    std::vector<double> weight;           // size()·bands: 1/σ_y
    std::vector<double> eps;              // ε_b per band, 1/sr
    std::vector<size_t> source_index;     // position of each sample in the input SampleSet

    size_t size() const { return coords.size(); }
    double y_at(size_t i, int b) const { return y[i * size_t(bands) + size_t(b)]; }
    double weight_at(size_t i, int b) const { return weight[i * size_t(bands) + size_t(b)]; }
};

// The absolute noise floor b_b per band (1/sr) of the samples at `indices`: the 5th percentile of
// the known uncertainties (the b of u = sqrt((a f)² + b²)) when at least half the samples state
// u; else, from the data themselves, the RMS of the band's negative values when there are at
// least 5 (dark-subtracted measurements of near-zero values scatter around 0 with spread b;
// the Cornell paints carry no u); else 1e-3 × the median |f|. Never below 1e-6 × max |f| or
// 1e-12 1/sr.
std::vector<double> absolute_noise_floor(const SampleSet& set, std::span<const size_t> indices);

// ε_b per band: the absolute noise floor above.
std::vector<double> log_offsets(const SampleSet& set, std::span<const size_t> indices);

// The samples at `indices` of `set`, with offsets `eps` (one per band). Directions are rebuilt
// from θ/φ in degrees (the primary columns) and (σ, ϑ, φ) recomputed from them with coords.h.
FitSamples prepare_fit_samples(const SampleSet& set, std::span<const size_t> indices,
                               std::span<const double> eps, const LogResidualOptions& options = {});

// log(max(f, 0) + eps): the compressed value residuals compare.
double log_compress(double f, double eps);

}  // namespace brdfkit
