// fit_validation.h (internal to fitting/) — the metrics fit_brdf reports for a fitted model
// against the held-out samples and, when known, the ground truth: log-RMSE, the errors above
// the noise floor, ΔE00 at the multi-angle geometries and against the held-out samples. Shared
// by the table, its stage-1 prior and the single-lobe baseline, so all are judged on the same
// values.
#pragma once
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/fitting/fit.h>
#include <brdfkit/fitting/fit_samples.h>
#include <brdfkit/fitting/table_metrics.h>

#include <functional>
#include <optional>
#include <span>
#include <vector>

namespace brdfkit::internal {

// A model's value per band at the geometry of sample i of `s`, into `out` (one per band).
using SamplePredictor = std::function<void(const FitSamples& s, size_t i, std::span<double> out)>;
// A model's value per band at `c`, into `out`.
using CoordsPredictor = std::function<void(const SpecularCoordsd& c, std::span<double> out)>;

// The table interpolated at a sample's (σ, ϑ, φ), widened to double.
SamplePredictor table_predictor(const BrdfTable& table);
// An analytic model at a sample's directions.
SamplePredictor analytic_predictor(const AnalyticPrior& model);
// The ground truth (RGB) at a sample's directions.
SamplePredictor truth_predictor(const AnalyticBrdf& truth);

// Log-RMSE of log_compress(model, ε_b) against the samples' y: pooled over bands, per band, and
// pooled with weights cos θo.
struct LogRmse {
    double pooled = 0, cosine_weighted = 0;
    std::vector<double> per_band;
};

// The metrics over the held-out values clearly above the band's noise floor (f > 3 ε_b): below
// it log(max(f, 0) + ε) is mostly noise whatever the model does, and a relative error of a value
// near zero means nothing.
struct AboveFloor {
    double log_rmse = 0, fraction = 0;  // fraction: the share of held-out values above the floor
    RelativeError heldout, truth;       // against the held-out samples, against the ground truth
};

struct DeltaE00 {
    double median = 0, p95 = 0;
};

class FitValidation {
  public:
    // `set`: the fitted sample set (after band reduction), whose raw f the held-out samples
    // index; `truth`: the ground truth, or null when it is unknown or the bands are not r, g, b.
    FitValidation(const SampleSet& set, const FitSamples& held_out, std::vector<double> eps,
                  const AnalyticBrdf* truth, std::optional<BandColor> color);

    const FitSamples& held_out() const { return held_out_; }
    const AnalyticBrdf* truth() const { return truth_; }
    const BandColor* color() const { return color_ ? &*color_ : nullptr; }

    LogRmse log_rmse(const FitSamples& s, const SamplePredictor& predict) const;
    AboveFloor above_floor(const SamplePredictor& predict) const;
    // The largest ΔE00 at the six multi-angle geometries against the truth; each geometry's
    // colours into `out` when given. Needs truth() and color().
    double multi_angle_max_delta_e00(const CoordsPredictor& at, std::vector<MultiAngleColor>* out) const;
    // ΔE00 of the model against the held-out samples themselves. Needs color().
    DeltaE00 heldout_delta_e00(const SamplePredictor& predict) const;

  private:
    const SampleSet& set_;
    const FitSamples& held_out_;
    std::vector<double> eps_;
    const AnalyticBrdf* truth_;
    std::optional<BandColor> color_;
};

}  // namespace brdfkit::internal
