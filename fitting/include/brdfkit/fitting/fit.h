// fit.h — the whole fit: samples → held-out split → stage 1 analytic prior → stage 2 table →
// validation, with the presets `fast`, `balanced`, `accurate` (docs/fitting.md). The result is
// a BrdfTable whose header ("provenance") carries the input's metadata, the options and the fit
// report, plus the report itself.
//
// Held-out validation: a seeded fraction of the samples is set aside before anything is fitted
// and used only for the report: log-RMSE per band (the metric of fit_samples.h), the same for the
// stage-1 prior alone, the noise floor (the ground truth against the same noisy held-out samples,
// when the truth is known — simulations), CIEDE2000 at the six multi-angle geometries (against
// the ground truth when known), ΔE00 against the held-out samples themselves (colour bands), the
// table's reciprocity error and maximum directional albedo, wall time per stage and the process's
// peak resident memory (getrusage).
//
// A fit that does not converge is a result (its report says so), not an error. Degenerate inputs
// (every sample in the plane of incidence, one incidence angle, no samples beyond some σ) give
// warnings in the report and the log; the table there is the prior's extrapolation.
#pragma once
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/progress.h>
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/fitting/analytic_fit.h>
#include <brdfkit/fitting/table_fit.h>
#include <brdfkit/fitting/table_metrics.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

// Which bands the table holds: the input's own (e.g. 31 spectral bands), or a reduction first
// (sample_set.h's reduce_bands: spectral → XYZ 2° → linear Rec.709).
enum class FitBands { Input, Rgb, Xyz };
// "input", "rgb", "xyz". Errors: InvalidArgument listing the valid names.
[[nodiscard]] Result<FitBands> parse_fit_bands(std::string_view name);

struct FitOptions {
    std::string preset = "balanced";  // recorded in the report; fit_options_for_preset fills the rest
    FitBands bands = FitBands::Input;
    double holdout_fraction = 0.1;    // [0, 0.9]; 0 disables held-out validation
    uint64_t seed = 1;                // held-out split and stage-1 validation split
    AnalyticFitOptions analytic;      // stage 1
    TableFitOptions table;            // stage 2 (grid, smoothness, solver effort)
    // Energy bound: σ slices whose directional albedo exceeds this are scaled down to it after
    // stage 2 (enforce_energy_bound in table_metrics.h explains why); 0 disables it.
    double max_albedo = 1.0;
    const AnalyticBrdf* ground_truth = nullptr;  // simulations: the true BRDF (RGB bands only)
    // Also fit the single-lobe baseline (FitReport::single_lobe) on the same training samples and
    // validate it on the same held-out ones: the comparison docs/fitting.md ("Targets") sets as the bar.
    bool single_lobe_baseline = false;
    ProgressCallback progress;                   // per solver iteration
    int threads = 2;
    nlohmann::json provenance = nlohmann::json::object();  // copied into the table header
};

// The options of a named preset (fast: 16×48×8, ≤ 2 lobes, 10 iterations; balanced: 23×64×16,
// ≤ 3 lobes, 20 iterations; accurate: 45×96×24, 3 lobes, 25 iterations; all with the square ϑ
// warp — fit.cpp and docs/fitting.md give the measurements behind the sizes; in every preset the
// smoothness is chosen by cross-validation, 3 folds, 5 for accurate: table_fit.h SmoothnessSearch).
// Errors: InvalidArgument naming the valid presets.
[[nodiscard]] Result<FitOptions> fit_options_for_preset(std::string_view preset);

struct MultiAngleColor {
    std::string geometry;  // "45as15"
    Lab table, reference;
    double delta_e00 = 0;
};

// Relative error |f_model − f_ref| / f_ref of the held-out values with f_ref > 3 ε_b (below that
// the reference is mostly noise and a relative error means nothing), pooled over bands.
struct RelativeError {
    double median = 0, p95 = 0;
    int64_t values = 0;  // how many (sample, band) values entered
    nlohmann::json to_json() const;
};

// The libbsdf-like peer baseline: the best fit of Lambert + exactly one GGX lobe with Fresnel
// (stage 1's machinery restricted to k = 1: multi-start in α, both Fresnel models tried, the one
// with the lower training cost kept, up to 5000 training samples and 100 iterations per start),
// validated on the fit's held-out samples with the table's metrics.
struct SingleLobeReport {
    bool fitted = false;
    double heldout_log_rmse_all = 0, heldout_log_rmse_above_floor = 0;
    RelativeError heldout_relative;  // against the held-out samples
    RelativeError truth_relative;    // against the ground truth at the held-out geometries
    double multi_angle_max_delta_e00 = 0;  // against the ground truth
    double heldout_delta_e00_median = 0, heldout_delta_e00_p95 = 0;
    double seconds = 0;
    nlohmann::json model;  // AnalyticPrior::to_json
    nlohmann::json to_json() const;
};

struct FitReport {
    std::string preset, grid, observer_note;
    std::vector<std::string> bands;
    int64_t samples = 0, training = 0, held_out = 0;
    std::vector<double> eps;                        // log offsets per band (1/sr): the absolute noise
                                                    // floor (fit_samples.h absolute_noise_floor)
    std::vector<double> heldout_log_rmse;           // per band
    double heldout_log_rmse_all = 0;                // pooled over bands
    double heldout_log_rmse_cosine_weighted = 0;    // pooled, weights cos θo
    double heldout_log_rmse_above_floor = 0;        // pooled over held-out values f > 3 ε_b
    double heldout_above_floor_fraction = 0;        // the share of held-out values above it
    double prior_heldout_log_rmse_all = 0;          // stage 1 alone, pooled
    std::vector<double> noise_floor_log_rmse;       // per band; empty without a ground truth
    double noise_floor_log_rmse_all = 0;
    double training_log_rmse_all = 0;
    std::vector<MultiAngleColor> multi_angle;       // against the ground truth; empty without one
    double multi_angle_max_delta_e00 = 0;
    double heldout_delta_e00_median = 0, heldout_delta_e00_p95 = 0;  // table vs held-out samples
    RelativeError heldout_relative;                 // table vs held-out samples (f > 3 ε)
    RelativeError truth_relative;                   // table vs ground truth at held-out geometries
    RelativeError noise_relative;                   // ground truth vs held-out samples: the noise's
                                                    // own share (what no model can go below)
    SingleLobeReport single_lobe;                   // when FitOptions::single_lobe_baseline
    ReciprocityError reciprocity;
    AlbedoMax max_albedo;
    double seconds_stage1 = 0, seconds_stage2 = 0, seconds_validation = 0, seconds_total = 0;
    double peak_memory_mb = 0;  // the process's peak RSS so far (getrusage), not the fit's alone
    int energy_clamped_slices = 0;         // (σ node, band) pairs scaled by the energy bound
    double energy_clamp_min_factor = 1;    // the strongest such scaling
    std::vector<std::string> warnings;
    AnalyticFitReport stage1;
    TableFitReport stage2;
    nlohmann::json prior;  // AnalyticPrior::to_json

    nlohmann::json to_json() const;
};

struct FitResult {
    BrdfTable table;
    AnalyticPrior prior;
    FitReport report;
    std::vector<size_t> heldout_indices;     // positions in the fitted sample set (after band
                                             // reduction, which keeps the order), ascending
    std::optional<AnalyticPrior> single_lobe;  // when FitOptions::single_lobe_baseline
};

// Errors: InvalidArgument (empty set, fewer than 20 usable samples, bad options, a sample with
// another band count), those of reduce_bands for FitBands::Rgb/Xyz, and of BrdfTable::create.
[[nodiscard]] Result<FitResult> fit_brdf(const SampleSet& samples, const FitOptions& options);

// Process peak resident set size in MiB (getrusage ru_maxrss).
double peak_memory_mb();

}  // namespace brdfkit
