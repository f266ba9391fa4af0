// fit.cpp — the fit pipeline, presets and the report (fit.h).
#include <brdfkit/fitting/fit.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/statistics.h>
#include <brdfkit/fitting/fit_samples.h>
#include <brdfkit/fitting/table_metrics.h>

#include "fit_validation.h"

#include <Eigen/Dense>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>

namespace brdfkit {
namespace {

constexpr Logger kLog("fitting");
constexpr size_t kMinSamples = 20;

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

Result<void> check_samples(const SampleSet& set) {
    const size_t nb = set.bands.size();
    if (nb == 0) return unexpected(ErrorCode::InvalidArgument, "fit: the sample set has no bands");
    for (const Sample& s : set.samples) {
        if (s.f.size() != nb || s.u.size() != nb)
            return unexpected(ErrorCode::InvalidArgument, "fit: sample " + std::to_string(s.index) + " has " +
                                                              std::to_string(s.f.size()) + " values for " +
                                                              std::to_string(nb) + " bands");
    }
    return {};
}

// Samples the fit can use: finite values and angles, both directions above the horizon, not
// saturated.
std::vector<size_t> usable_samples(const SampleSet& set, std::vector<std::string>& warnings) {
    std::vector<size_t> out;
    size_t saturated = 0, bad = 0;
    for (size_t i = 0; i < set.samples.size(); ++i) {
        const Sample& s = set.samples[i];
        if (s.saturated) {
            ++saturated;
            continue;
        }
        bool ok = std::isfinite(s.theta_i_deg) && std::isfinite(s.theta_o_deg) && s.theta_i_deg >= 0 &&
                  s.theta_i_deg < 90 && s.theta_o_deg >= 0 && s.theta_o_deg < 90;
        for (double f : s.f) ok = ok && std::isfinite(f);
        if (ok) out.push_back(i);
        else ++bad;
    }
    if (saturated) warnings.push_back(std::to_string(saturated) + " saturated samples were not used");
    if (bad) warnings.push_back(std::to_string(bad) + " samples at or below the horizon or with non-finite values were not used");
    return out;
}

// Geometry coverage: warn when the set cannot determine an isotropic BRDF.
void coverage_warnings(const FitSamples& s, std::vector<std::string>& warnings) {
    double max_out_of_plane = 0, max_sigma = 0, min_sigma = kPi;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < s.size(); ++i) {
        const SpecularCoordsd& c = s.coords[i];
        max_out_of_plane = std::max(max_out_of_plane, std::abs(std::sin(c.vartheta) * std::sin(c.phi)));
        max_sigma = std::max(max_sigma, c.sigma);
        min_sigma = std::min(min_sigma, c.sigma);
        const Eigen::Vector3d p(c.sigma / (kPi / 2), std::sqrt(c.vartheta / kPi), c.phi / kPi);
        mean += p;
        second += p * p.transpose();
    }
    const double n = double(s.size());
    mean /= n;
    const Eigen::Matrix3d cov = second / n - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    const Eigen::Vector3d ev = eig.eigenvalues();  // ascending
    if (max_out_of_plane < 1e-3) {
        warnings.push_back("near-degenerate sample set: every sample lies in the plane of incidence (largest "
                           "out-of-plane angle " + std::to_string(std::asin(std::min(1.0, max_out_of_plane)) / kRadPerDeg) +
                           " deg); away from that plane the table is the analytic prior's extrapolation");
    } else if (ev[2] > 0 && ev[0] < 1e-6 * ev[2]) {
        warnings.push_back("near-degenerate sample set: the samples lie on one surface in (sigma, vartheta, phi) "
                           "(covariance eigenvalues " + std::to_string(ev[0]) + " vs " + std::to_string(ev[2]) +
                           "); the table off it is the analytic prior's extrapolation");
    }
    if (max_sigma - min_sigma < 1 * kRadPerDeg)
        warnings.push_back("every sample has the same incidence angle (sigma " + std::to_string(min_sigma / kRadPerDeg) +
                           " deg); other incidences are the prior's extrapolation");
    if (max_sigma < 75 * kRadPerDeg)
        warnings.push_back("no samples beyond sigma = " + std::to_string(max_sigma / kRadPerDeg) +
                           " deg: the table there is the analytic prior's extrapolation");
}

nlohmann::json lab_json(const Lab& l) { return {l.l, l.a, l.b}; }

}  // namespace

Result<FitBands> parse_fit_bands(std::string_view name) {
    if (name == "input") return FitBands::Input;
    if (name == "rgb") return FitBands::Rgb;
    if (name == "xyz") return FitBands::Xyz;
    return unexpected(ErrorCode::InvalidArgument, "bands '" + std::string(name) + "' is not one of rgb, xyz, input");
}

Result<FitOptions> fit_options_for_preset(std::string_view preset) {
    FitOptions o;
    o.preset = std::string(preset);
    if (!(preset == "fast" || preset == "balanced" || preset == "accurate"))
        return unexpected(ErrorCode::InvalidArgument, "fit preset '" + std::string(preset) +
                                                          "' is not one of fast, balanced, accurate");
    // Grids. The trilinear table's own error on the pearl-colorshift plan (the truth sampled at
    // the nodes, against the noisy samples; noise alone 0.0287) is set by ϑ, the axis of the
    // clearcoat peak, far more than by σ or φ (docs/fitting.md, "Choosing the grids"):
    //   45×32×16 0.0641 · 90×32×16 0.0639 · 45×32×32 0.0628 · 45×64×16 0.0335 · 23×64×16 0.0341
    //   16×48×8 0.0557 · 45×96×24 0.0298 · 45×128×32 0.0291
    // so the presets trade σ and φ nodes for ϑ nodes; they are data_formats' named grids
    // (parse_table_grid), the same for `convert` and `fit`.
    // Stage 1 is only the prior (pulled toward where no data are), so 1000 samples and 40
    // iterations per start fix its dozen parameters; with 4000 it was 6 of the 10 s of a
    // balanced fit, with 1000 1.6 s, and the table's held-out error did not change (0.0398 vs
    // 0.0401 on the pearl-colorshift plan).
    o.analytic.max_samples = 1000;
    o.analytic.max_iterations = 40;
    // The smoothness is chosen by cross-validation in every preset (table_fit.h,
    // SmoothnessSearch): 3 folds, 5 for accurate (its folds are fitted on the balanced grid).
    o.table.smoothness_search.folds = 3;
    if (preset == "fast") {
        o.table.grid = *parse_table_grid("fast");
        o.analytic.max_lobes = 2;
        o.table.max_iterations = 10;
    } else if (preset == "balanced") {
        o.table.grid = *parse_table_grid("balanced");
        o.table.max_iterations = 20;
    } else {
        o.table.grid = *parse_table_grid("accurate");
        o.analytic.max_samples = 2000;
        o.table.max_iterations = 25;
        o.table.smoothness_search.folds = 5;
    }
    return o;
}

double peak_memory_mb() {
    struct rusage ru {};
    if (getrusage(RUSAGE_SELF, &ru) != 0) return 0;
    return double(ru.ru_maxrss) / 1024.0;  // Linux: KiB
}

nlohmann::json RelativeError::to_json() const {
    return {{"median", median}, {"p95", p95}, {"values", values}, {"threshold", "reference f > 3 x log offset"}};
}

nlohmann::json SingleLobeReport::to_json() const {
    if (!fitted) return nullptr;
    return {{"model", model},
            {"heldout_log_rmse", heldout_log_rmse_all},
            {"heldout_log_rmse_above_floor", heldout_log_rmse_above_floor},
            {"heldout_relative_error", heldout_relative.to_json()},
            {"truth_relative_error", truth_relative.values ? truth_relative.to_json() : nlohmann::json(nullptr)},
            {"multi_angle_max_dE00", multi_angle_max_delta_e00},
            {"heldout_dE00", {{"median", heldout_delta_e00_median}, {"p95", heldout_delta_e00_p95}}},
            {"seconds", seconds}};
}

nlohmann::json FitReport::to_json() const {
    nlohmann::json ma = nlohmann::json::array();
    for (const MultiAngleColor& m : multi_angle)
        ma.push_back({{"geometry", m.geometry}, {"lab_table", lab_json(m.table)}, {"lab_reference", lab_json(m.reference)},
                      {"dE00", m.delta_e00}});
    nlohmann::json j = {
        {"preset", preset},
        {"grid", grid},
        {"bands", bands},
        {"samples", {{"total", samples}, {"training", training}, {"held_out", held_out}}},
        {"log_offsets_per_sr", eps},
        {"heldout_log_rmse", {{"per_band", heldout_log_rmse}, {"all", heldout_log_rmse_all},
                              {"cosine_weighted", heldout_log_rmse_cosine_weighted}}},
        {"heldout_log_rmse_above_floor", {{"value", heldout_log_rmse_above_floor},
                                          {"fraction_of_values", heldout_above_floor_fraction},
                                          {"threshold", "f > 3 x log offset"}}},
        {"prior_heldout_log_rmse", prior_heldout_log_rmse_all},
        {"training_log_rmse", training_log_rmse_all},
        {"multi_angle", {{"reference", multi_angle.empty() ? "none (no ground truth)" : "ground truth"},
                         {"colour", observer_note},
                         {"geometries", ma},
                         {"max_dE00", multi_angle_max_delta_e00}}},
        {"heldout_dE00", {{"median", heldout_delta_e00_median}, {"p95", heldout_delta_e00_p95}}},
        {"heldout_relative_error", heldout_relative.to_json()},
        {"truth_relative_error", truth_relative.values ? truth_relative.to_json() : nlohmann::json(nullptr)},
        {"noise_relative_error", noise_relative.values ? noise_relative.to_json() : nlohmann::json(nullptr)},
        {"single_lobe_baseline", single_lobe.to_json()},
        {"reciprocity_relative_error", {{"median", reciprocity.median}, {"p95", reciprocity.p95}, {"max", reciprocity.max}}},
        {"max_directional_albedo", {{"albedo", max_albedo.albedo}, {"sigma_deg", max_albedo.sigma_deg},
                                    {"band", max_albedo.band < int(bands.size()) ? bands[size_t(max_albedo.band)] : ""}}},
        {"seconds", {{"stage1", seconds_stage1}, {"stage2", seconds_stage2}, {"validation", seconds_validation},
                     {"total", seconds_total}}},
        {"peak_memory_mb", peak_memory_mb},
        {"energy_bound", {{"slices_scaled", energy_clamped_slices}, {"min_factor", energy_clamp_min_factor}}},
        {"warnings", warnings},
        {"stage1", stage1.to_json()},
        {"stage2", stage2.to_json()},
        {"prior", prior}};
    if (!noise_floor_log_rmse.empty())
        j["noise_floor_log_rmse"] = {{"per_band", noise_floor_log_rmse}, {"all", noise_floor_log_rmse_all},
                                     {"ratio", noise_floor_log_rmse_all > 0 ? heldout_log_rmse_all / noise_floor_log_rmse_all : 0}};
    return j;
}

namespace {

using internal::FitValidation;

// The sample set the fit works on: `input` itself, or its band reduction, kept in `reduced`.
Result<const SampleSet*> samples_in_fit_bands(const SampleSet& input, FitBands bands, SampleSet& reduced) {
    if (bands == FitBands::Input) return &input;
    auto r = reduce_bands(input, bands == FitBands::Rgb ? BandReduction::Rgb : BandReduction::Xyz);
    if (!r) return r.error();
    reduced = std::move(*r);
    return &reduced;
}

// The positions of the training and the held-out samples in the fitted set, each ascending.
struct HeldOutSplit {
    std::vector<size_t> training, held_out;
};

// A seeded shuffle of the usable samples, the first `fraction` of them held out: never touched
// by either stage.
HeldOutSplit split_held_out(std::vector<size_t> usable, double fraction, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::shuffle(usable.begin(), usable.end(), rng);
    const size_t n_held_out = size_t(fraction * double(usable.size()));
    HeldOutSplit split;
    split.held_out.assign(usable.begin(), usable.begin() + std::ptrdiff_t(n_held_out));
    split.training.assign(usable.begin() + std::ptrdiff_t(n_held_out), usable.end());
    std::sort(split.held_out.begin(), split.held_out.end());
    std::sort(split.training.begin(), split.training.end());
    return split;
}

std::vector<TableBand> table_bands_of(const SampleSet& set) {
    std::vector<TableBand> bands;
    for (const Band& b : set.bands) bands.push_back({b.name, b.center_nm});
    return bands;
}

// Stage 1: the analytic prior, with the fit's seed and threads.
Result<AnalyticPrior> fit_stage1(const FitSamples& training, const FitOptions& o, FitReport& report) {
    const auto start = Clock::now();
    AnalyticFitOptions options = o.analytic;
    options.seed = o.seed;
    options.threads = o.threads;
    auto prior = fit_analytic_prior(training, options, &report.stage1);
    if (!prior) return prior.error();
    report.prior = prior->to_json();
    report.seconds_stage1 = seconds_since(start);
    return prior;
}

// Stage 2: the node values of the table, then the energy bound on them.
Result<std::vector<float>> fit_stage2(const FitSamples& training, const AnalyticPrior& prior,
                                      const std::vector<TableBand>& bands, const FitOptions& o, FitReport& report) {
    const auto start = Clock::now();
    TableFitOptions options = o.table;
    options.threads = o.threads;
    options.progress = o.progress;
    options.band_names = report.bands;
    options.smoothness_search.seed = o.seed;
    auto values = fit_table_values(training, prior, options, &report.stage2);
    if (!values) return values.error();
    if (o.max_albedo > 0) {
        const EnergyBound bound = enforce_energy_bound(options.grid, bands, *values, o.max_albedo);
        report.energy_clamped_slices = bound.slices;
        report.energy_clamp_min_factor = bound.min_factor;
        if (bound.slices > 0)
            report.warnings.push_back("energy bound: " + std::to_string(bound.slices) + " (sigma slice, band) pairs from sigma " +
                                      std::to_string(bound.from_sigma_deg) + " deg scaled down (strongest factor " +
                                      std::to_string(bound.min_factor) + ") so the directional albedo stays <= " +
                                      std::to_string(o.max_albedo));
    }
    report.seconds_stage2 = seconds_since(start);
    return values;
}

// The noise's own share: the ground truth against the same noisy held-out samples.
void validate_truth(const FitValidation& v, FitReport& report) {
    const internal::SamplePredictor truth = internal::truth_predictor(*v.truth());
    const internal::LogRmse noise = v.log_rmse(v.held_out(), truth);
    report.noise_floor_log_rmse_all = noise.pooled;
    report.noise_floor_log_rmse = noise.per_band;
    report.noise_relative = v.above_floor(truth).heldout;
}

// The report's held-out metrics of the table and its prior, and the table's own checks
// (reciprocity, albedo), with the warnings they call for.
void validate_table(const FitValidation& v, const BrdfTable& table, const AnalyticPrior& prior,
                    const FitSamples& training, bool truth_given, FitReport& report) {
    const internal::SamplePredictor table_at = internal::table_predictor(table);
    const internal::LogRmse held_out = v.log_rmse(v.held_out(), table_at);
    report.heldout_log_rmse_all = held_out.pooled;
    report.heldout_log_rmse = held_out.per_band;
    report.heldout_log_rmse_cosine_weighted = held_out.cosine_weighted;
    report.training_log_rmse_all = v.log_rmse(training, table_at).pooled;
    const internal::AboveFloor above = v.above_floor(table_at);
    report.heldout_log_rmse_above_floor = above.log_rmse;
    report.heldout_above_floor_fraction = above.fraction;
    report.heldout_relative = above.heldout;
    report.truth_relative = above.truth;
    report.prior_heldout_log_rmse_all = v.log_rmse(v.held_out(), internal::analytic_predictor(prior)).pooled;
    if (v.truth())
        validate_truth(v, report);
    else if (truth_given)
        report.warnings.push_back("a ground truth was given but the bands are not r,g,b: no noise floor or multi-angle dE00");
    if (const BandColor* color = v.color()) {
        report.observer_note = color->observer_note();
        std::vector<float> values(size_t(table.band_count()));
        const internal::CoordsPredictor table_at_coords = [&](const SpecularCoordsd& c, std::span<double> out) {
            table.eval(c, std::span<float>(values));
            for (size_t b = 0; b < values.size(); ++b) out[b] = values[b];
        };
        if (v.truth()) report.multi_angle_max_delta_e00 = v.multi_angle_max_delta_e00(table_at_coords, &report.multi_angle);
        const internal::DeltaE00 delta_e = v.heldout_delta_e00(table_at);
        report.heldout_delta_e00_median = delta_e.median;
        report.heldout_delta_e00_p95 = delta_e.p95;
    }
    if (v.held_out().size() > 0 && report.heldout_log_rmse_all > report.prior_heldout_log_rmse_all)
        report.warnings.push_back("the table's held-out error (" + std::to_string(report.heldout_log_rmse_all) +
                                  ") is above its analytic prior's (" + std::to_string(report.prior_heldout_log_rmse_all) +
                                  "): features narrower than a grid cell (a near-delta lobe?); try a finer preset");
    report.reciprocity = table_reciprocity_error(table);
    report.max_albedo = table_max_albedo(table);
    if (report.max_albedo.albedo > 1)
        report.warnings.push_back("the table's directional albedo reaches " + std::to_string(report.max_albedo.albedo) +
                                  " at sigma " + std::to_string(report.max_albedo.sigma_deg) +
                                  " deg (> 1: not energy conserving)");
}

// The best Lambert + one GGX lobe stage 1 can find on the training samples — what a fitter of
// single analytic lobes (libbsdf) produces: both Fresnel models tried, the lower training cost
// kept.
Result<AnalyticPrior> fit_single_lobe(const FitSamples& training, const FitOptions& o) {
    AnalyticFitOptions options = o.analytic;
    options.min_lobes = options.max_lobes = 1;
    options.seed = o.seed;
    options.threads = o.threads;
    options.max_samples = std::max<size_t>(options.max_samples, 5000);
    options.max_iterations = std::max(options.max_iterations, 100);
    std::optional<AnalyticPrior> best;
    AnalyticFitReport best_report;
    for (FresnelModel fresnel : {FresnelModel::Dielectric, FresnelModel::Schlick}) {
        options.fresnel = fresnel;
        AnalyticFitReport report;
        auto candidate = fit_analytic_prior(training, options, &report);
        if (!candidate) return candidate.error();
        if (!best || report.final_cost < best_report.final_cost) {
            best = std::move(*candidate);
            best_report = report;
        }
    }
    return std::move(*best);
}

// The single-lobe baseline judged on the same held-out values as the table.
SingleLobeReport validate_single_lobe(const FitValidation& v, const AnalyticPrior& single) {
    SingleLobeReport report;
    report.fitted = true;
    report.model = single.to_json();
    const internal::SamplePredictor single_at = internal::analytic_predictor(single);
    report.heldout_log_rmse_all = v.log_rmse(v.held_out(), single_at).pooled;
    const internal::AboveFloor above = v.above_floor(single_at);
    report.heldout_log_rmse_above_floor = above.log_rmse;
    report.heldout_relative = above.heldout;
    report.truth_relative = above.truth;
    if (v.color()) {
        if (v.truth())
            report.multi_angle_max_delta_e00 = v.multi_angle_max_delta_e00(
                [&](const SpecularCoordsd& c, std::span<double> out) { single.eval(c, out); }, nullptr);
        const internal::DeltaE00 delta_e = v.heldout_delta_e00(single_at);
        report.heldout_delta_e00_median = delta_e.median;
        report.heldout_delta_e00_p95 = delta_e.p95;
    }
    return report;
}

// The header of the fitted table: the caller's provenance, the input's metadata and the report.
nlohmann::json table_metadata(const FitOptions& o, const SampleSet& set, const FitReport& report) {
    nlohmann::json meta = o.provenance.is_object() ? o.provenance : nlohmann::json::object();
    meta["software"] = "brdfkit fit";
    meta["input_metadata"] = set.metadata;
    meta["fit_report"] = report.to_json();
    meta["values"] = "log f per node fitted by Ceres (stage 2, docs/fitting.md), trilinear in f";
    return meta;
}

}  // namespace

Result<FitResult> fit_brdf(const SampleSet& input, const FitOptions& o) {
    const auto start = Clock::now();
    if (!(o.holdout_fraction >= 0 && o.holdout_fraction <= 0.9))
        return unexpected(ErrorCode::InvalidArgument, "fit: holdout fraction must be in [0, 0.9]");
    BRDFKIT_TRY(check_samples(input));
    SampleSet reduced;
    auto fitted_set = samples_in_fit_bands(input, o.bands, reduced);
    if (!fitted_set) return fitted_set.error();
    const SampleSet& set = **fitted_set;

    FitReport report;
    report.preset = o.preset;
    report.grid = o.table.grid.to_string();
    for (const Band& b : set.bands) report.bands.push_back(b.name);
    std::vector<size_t> usable = usable_samples(set, report.warnings);
    report.samples = int64_t(set.samples.size());
    if (usable.size() < kMinSamples)
        return unexpected(ErrorCode::InvalidArgument, "fit: " + std::to_string(usable.size()) +
                                                          " usable samples; at least 20 are needed");
    HeldOutSplit split = split_held_out(std::move(usable), o.holdout_fraction, o.seed);
    report.training = int64_t(split.training.size());
    report.held_out = int64_t(split.held_out.size());

    const std::vector<double> eps = log_offsets(set, split.training);
    report.eps = eps;
    LogResidualOptions residuals;
    residuals.absolute_floor = eps;
    const FitSamples training = prepare_fit_samples(set, split.training, eps, residuals);
    const FitSamples held_out = prepare_fit_samples(set, split.held_out, eps, residuals);
    coverage_warnings(training, report.warnings);
    for (const std::string& w : report.warnings) kLog.warning("fit: " + w);

    auto prior = fit_stage1(training, o, report);
    if (!prior) return prior.error();
    const std::vector<TableBand> table_bands = table_bands_of(set);
    auto values = fit_stage2(training, *prior, table_bands, o, report);
    if (!values) return values.error();

    const auto validation_start = Clock::now();
    auto table = BrdfTable::create(o.table.grid, table_bands, *values);
    if (!table) return table.error();
    const bool rgb = set.bands.size() == 3 && report.bands[0] == "r" && report.bands[1] == "g" && report.bands[2] == "b";
    auto color = BandColor::create(table->bands());
    const FitValidation validation(set, held_out, eps, rgb ? o.ground_truth : nullptr,
                                   color ? std::optional<BandColor>(std::move(*color)) : std::nullopt);
    validate_table(validation, *table, *prior, training, o.ground_truth != nullptr, report);
    report.seconds_validation = seconds_since(validation_start);
    report.seconds_total = seconds_since(start);
    report.peak_memory_mb = peak_memory_mb();
    kLog.info(str("fit ", report.preset, " ", report.grid, ": held-out log-RMSE ", report.heldout_log_rmse_all,
                  report.noise_floor_log_rmse.empty() ? "" : str(" (noise floor ", report.noise_floor_log_rmse_all, ")"),
                  ", ", report.seconds_total, " s"));

    // The single-lobe baseline, after the fit's own timing so that stays comparable.
    std::optional<AnalyticPrior> single;
    if (o.single_lobe_baseline) {
        const auto baseline_start = Clock::now();
        auto fitted = fit_single_lobe(training, o);
        if (!fitted) return fitted.error();
        single = std::move(*fitted);
        report.single_lobe = validate_single_lobe(validation, *single);
        report.single_lobe.seconds = seconds_since(baseline_start);
        kLog.info(str("single-lobe baseline: held-out relative error median ", report.single_lobe.heldout_relative.median,
                      " p95 ", report.single_lobe.heldout_relative.p95, " (table ", report.heldout_relative.median, " / ",
                      report.heldout_relative.p95, ")"));
    }

    auto fitted_table = BrdfTable::create(o.table.grid, table_bands, std::move(*values), table_metadata(o, set, report));
    if (!fitted_table) return fitted_table.error();
    return FitResult{std::move(*fitted_table), std::move(*prior), std::move(report), std::move(split.held_out),
                     std::move(single)};
}

}  // namespace brdfkit
