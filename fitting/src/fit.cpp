// fit.cpp — the fit pipeline, presets and the report (fit.h).
#include <brdfkit/fitting/fit.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/statistics.h>
#include <brdfkit/fitting/fit_samples.h>
#include <brdfkit/fitting/table_metrics.h>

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

double pooled_rmse(const std::vector<double>& sum_sq, const std::vector<size_t>& count) {
    double s = 0;
    size_t n = 0;
    for (size_t b = 0; b < sum_sq.size(); ++b) {
        s += sum_sq[b];
        n += count[b];
    }
    return n ? std::sqrt(s / double(n)) : 0;
}

nlohmann::json lab_json(const Lab& l) { return {l.l, l.a, l.b}; }

RelativeError relative_error_of(std::vector<double> e) {
    RelativeError r;
    r.values = int64_t(e.size());
    r.median = quantile(e, 0.5);
    r.p95 = quantile(std::move(e), 0.95);
    return r;
}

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
    // so the fitted presets trade σ and φ nodes for ϑ nodes at about the same node counts as
    // data_formats' named grids (square ϑ warp as there; the format stores any size and warp).
    auto grid = [](int ns, int nv, int np) {
        TableGrid g = table_grid_preset_balanced();
        g.sigma.count = ns;
        g.vartheta.count = nv;
        g.phi.count = np;
        return g;
    };
    // Stage 1 is only the prior (pulled toward where no data are), so 1000 samples and 40
    // iterations per start fix its dozen parameters; with 4000 it was 6 of the 10 s of a
    // balanced fit, with 1000 1.6 s, and the table's held-out error did not change (0.0398 vs
    // 0.0401 on the pearl-colorshift plan).
    o.analytic.max_samples = 1000;
    o.analytic.max_iterations = 40;
    if (preset == "fast") {
        o.table.grid = grid(16, 48, 8);
        o.analytic.max_lobes = 2;
        o.table.max_iterations = 10;
    } else if (preset == "balanced") {
        o.table.grid = grid(23, 64, 16);
        o.table.max_iterations = 20;
    } else {
        o.table.grid = grid(45, 96, 24);
        o.analytic.max_samples = 2000;
        o.table.max_iterations = 25;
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

Result<FitResult> fit_brdf(const SampleSet& input, const FitOptions& o) {
    const auto t_start = Clock::now();
    if (!(o.holdout_fraction >= 0 && o.holdout_fraction <= 0.9))
        return unexpected(ErrorCode::InvalidArgument, "fit: holdout fraction must be in [0, 0.9]");
    BRDFKIT_TRY(check_samples(input));
    SampleSet reduced;
    const SampleSet* set = &input;
    if (o.bands != FitBands::Input) {
        auto r = reduce_bands(input, o.bands == FitBands::Rgb ? BandReduction::Rgb : BandReduction::Xyz);
        if (!r) return r.error();
        reduced = std::move(*r);
        set = &reduced;
    }
    FitReport rep;
    rep.preset = o.preset;
    rep.grid = o.table.grid.to_string();
    for (const Band& b : set->bands) rep.bands.push_back(b.name);
    std::vector<size_t> usable = usable_samples(*set, rep.warnings);
    rep.samples = int64_t(set->samples.size());
    if (usable.size() < kMinSamples)
        return unexpected(ErrorCode::InvalidArgument, "fit: " + std::to_string(usable.size()) +
                                                          " usable samples; at least 20 are needed");
    // Held-out split, seeded; never touched by either stage.
    std::mt19937_64 rng(o.seed);
    std::shuffle(usable.begin(), usable.end(), rng);
    const size_t n_hold = size_t(o.holdout_fraction * double(usable.size()));
    std::vector<size_t> hold(usable.begin(), usable.begin() + std::ptrdiff_t(n_hold));
    std::vector<size_t> train(usable.begin() + std::ptrdiff_t(n_hold), usable.end());
    std::sort(hold.begin(), hold.end());
    std::sort(train.begin(), train.end());
    rep.training = int64_t(train.size());
    rep.held_out = int64_t(hold.size());

    const std::vector<double> eps = log_offsets(*set, train);
    rep.eps = eps;
    LogResidualOptions lro;
    lro.absolute_floor = eps;
    const FitSamples tr = prepare_fit_samples(*set, train, eps, lro);
    const FitSamples ho = prepare_fit_samples(*set, hold, eps, lro);
    coverage_warnings(tr, rep.warnings);
    for (const std::string& w : rep.warnings) kLog.warning("fit: " + w);

    // Stage 1.
    auto t = Clock::now();
    AnalyticFitOptions ao = o.analytic;
    ao.seed = o.seed;
    ao.threads = o.threads;
    auto prior = fit_analytic_prior(tr, ao, &rep.stage1);
    if (!prior) return prior.error();
    rep.prior = prior->to_json();
    rep.seconds_stage1 = seconds_since(t);

    // Stage 2.
    t = Clock::now();
    std::vector<std::string> band_names = rep.bands;
    std::vector<TableBand> tbands;
    for (const Band& b : set->bands) tbands.push_back({b.name, b.center_nm});
    TableFitOptions to = o.table;
    to.threads = o.threads;
    to.progress = o.progress;
    to.band_names = band_names;
    auto values = fit_table_values(tr, *prior, to, &rep.stage2);
    if (!values) return values.error();
    if (o.max_albedo > 0) {
        const EnergyBound ec = enforce_energy_bound(to.grid, tbands, *values, o.max_albedo);
        rep.energy_clamped_slices = ec.slices;
        rep.energy_clamp_min_factor = ec.min_factor;
        if (ec.slices > 0)
            rep.warnings.push_back("energy bound: " + std::to_string(ec.slices) + " (sigma slice, band) pairs from sigma " +
                                   std::to_string(ec.from_sigma_deg) + " deg scaled down (strongest factor " +
                                   std::to_string(ec.min_factor) + ") so the directional albedo stays <= " +
                                   std::to_string(o.max_albedo));
    }
    rep.seconds_stage2 = seconds_since(t);

    // Validation.
    t = Clock::now();
    auto table0 = BrdfTable::create(to.grid, tbands, *values);
    if (!table0) return table0.error();
    const BrdfTable& table = *table0;
    const int nb = int(set->bands.size());
    std::vector<float> tv(static_cast<size_t>(nb));
    std::vector<double> pv(static_cast<size_t>(nb));
    auto rmse_over = [&](const FitSamples& s, auto&& predict, std::vector<double>* per_band, double* cos_weighted) {
        std::vector<double> sum(size_t(nb), 0.0);
        std::vector<size_t> cnt(size_t(nb), 0);
        double cw_sum = 0, cw_w = 0;
        for (size_t i = 0; i < s.size(); ++i) {
            predict(i);
            for (int b = 0; b < nb; ++b) {
                const double r = log_compress(pv[size_t(b)], eps[size_t(b)]) - s.y_at(i, b);
                sum[size_t(b)] += r * r;
                ++cnt[size_t(b)];
                cw_sum += s.wo[i].z * r * r;
                cw_w += s.wo[i].z;
            }
        }
        if (per_band) {
            per_band->clear();
            for (int b = 0; b < nb; ++b) per_band->push_back(cnt[size_t(b)] ? std::sqrt(sum[size_t(b)] / double(cnt[size_t(b)])) : 0);
        }
        if (cos_weighted) *cos_weighted = cw_w > 0 ? std::sqrt(cw_sum / cw_w) : 0;
        return pooled_rmse(sum, cnt);
    };
    auto table_at = [&](const FitSamples& s) {
        return [&](size_t i) {
            table.eval(s.coords[i], std::span<float>(tv));
            for (int b = 0; b < nb; ++b) pv[size_t(b)] = tv[size_t(b)];
        };
    };
    rep.heldout_log_rmse_all = rmse_over(ho, table_at(ho), &rep.heldout_log_rmse, &rep.heldout_log_rmse_cosine_weighted);
    rep.training_log_rmse_all = rmse_over(tr, table_at(tr), nullptr, nullptr);
    // Metrics over the held-out values clearly above the band's noise floor (f > 3 ε_b): below
    // it log(max(f, 0) + ε) is mostly noise whatever the model does, and a relative error of a
    // value near zero means nothing. `predict(i)` fills pv for held-out sample i. Shared by the
    // table and the single-lobe baseline, so both are judged on the same values.
    struct AboveFloor {
        double log_rmse = 0, fraction = 0;
        RelativeError heldout, truth;
    };
    const bool rgb = nb == 3 && rep.bands[0] == "r" && rep.bands[1] == "g" && rep.bands[2] == "b";
    const bool truth_known = o.ground_truth != nullptr && rgb;
    auto above_floor = [&](auto&& predict) {
        AboveFloor a;
        double sum = 0;
        size_t all = 0;
        std::vector<double> rel, rel_truth;
        for (size_t i = 0; i < ho.size(); ++i) {
            predict(i);
            const Sample& smp = set->samples[ho.source_index[i]];
            double tf[3] = {0, 0, 0};
            if (truth_known) {
                const Rgb f = o.ground_truth->eval(ho.wi[i], ho.wo[i]);
                tf[0] = f.r, tf[1] = f.g, tf[2] = f.b;
            }
            for (int b = 0; b < nb; ++b) {
                ++all;
                const double e = eps[size_t(b)], m = pv[size_t(b)];
                if (truth_known && tf[b] > 3 * e) rel_truth.push_back(std::abs(m - tf[b]) / tf[b]);
                const double f = smp.f[size_t(b)];
                if (!(f > 3 * e)) continue;
                const double r = log_compress(m, e) - ho.y_at(i, b);
                sum += r * r;
                rel.push_back(std::abs(m - f) / f);
            }
        }
        a.log_rmse = rel.empty() ? 0 : std::sqrt(sum / double(rel.size()));
        a.fraction = all ? double(rel.size()) / double(all) : 0;
        a.heldout = relative_error_of(std::move(rel));
        a.truth = relative_error_of(std::move(rel_truth));
        return a;
    };
    {
        const AboveFloor a = above_floor(table_at(ho));
        rep.heldout_log_rmse_above_floor = a.log_rmse;
        rep.heldout_above_floor_fraction = a.fraction;
        rep.heldout_relative = a.heldout;
        rep.truth_relative = a.truth;
    }
    rep.prior_heldout_log_rmse_all = rmse_over(ho, [&](size_t i) { prior->eval(ho.wi[i], ho.wo[i], std::span<double>(pv)); },
                                               nullptr, nullptr);
    if (truth_known) {
        rep.noise_floor_log_rmse_all = rmse_over(ho, [&](size_t i) {
            const Rgb f = o.ground_truth->eval(ho.wi[i], ho.wo[i]);
            pv = {f.r, f.g, f.b};
        }, &rep.noise_floor_log_rmse, nullptr);
        rep.noise_relative = above_floor([&](size_t i) {
            const Rgb f = o.ground_truth->eval(ho.wi[i], ho.wo[i]);
            pv = {f.r, f.g, f.b};
        }).heldout;
    } else if (o.ground_truth) {
        rep.warnings.push_back("a ground truth was given but the bands are not r,g,b: no noise floor or multi-angle dE00");
    }
    auto color = BandColor::create(table.bands());
    // ΔE00 at the multi-angle geometries against the truth (`at(coords)` fills pv) and against
    // the held-out samples (`predict(i)` fills pv).
    auto multi_angle = [&](auto&& at, std::vector<MultiAngleColor>* out) {
        double worst = 0;
        for (const MultiAngleGeometry& g : multi_angle_geometries()) {
            const DirectionPair<double> d = from_specular(g.coords);
            const Rgb f = o.ground_truth->eval(d.wi, d.wo);
            const double fr[3] = {f.r, f.g, f.b};
            at(g.coords);
            MultiAngleColor m{g.name, color->lab(std::span<const double>(pv)), color->lab(std::span<const double>(fr, 3)), 0};
            m.delta_e00 = ciede2000(m.table, m.reference);
            worst = std::max(worst, m.delta_e00);
            if (out) out->push_back(m);
        }
        return worst;
    };
    auto heldout_delta_e = [&](auto&& predict, double* median, double* p95) {
        std::vector<double> de;
        for (size_t i = 0; i < ho.size(); ++i) {
            predict(i);
            const Sample& s = set->samples[ho.source_index[i]];
            de.push_back(ciede2000(color->lab(std::span<const double>(pv)), color->lab(std::span<const double>(s.f))));
        }
        *median = quantile(de, 0.5);
        *p95 = quantile(std::move(de), 0.95);
    };
    auto table_at_coords = [&](const SpecularCoordsd& c) {
        table.eval(c, std::span<float>(tv));
        for (int b = 0; b < nb; ++b) pv[size_t(b)] = tv[size_t(b)];
    };
    if (color) {
        rep.observer_note = color->observer_note();
        if (truth_known) rep.multi_angle_max_delta_e00 = multi_angle(table_at_coords, &rep.multi_angle);
        heldout_delta_e(table_at(ho), &rep.heldout_delta_e00_median, &rep.heldout_delta_e00_p95);
    }
    if (ho.size() > 0 && rep.heldout_log_rmse_all > rep.prior_heldout_log_rmse_all)
        rep.warnings.push_back("the table's held-out error (" + std::to_string(rep.heldout_log_rmse_all) +
                               ") is above its analytic prior's (" + std::to_string(rep.prior_heldout_log_rmse_all) +
                               "): features narrower than a grid cell (a near-delta lobe?); try a finer preset");
    rep.reciprocity = table_reciprocity_error(table);
    rep.max_albedo = table_max_albedo(table);
    if (rep.max_albedo.albedo > 1)
        rep.warnings.push_back("the table's directional albedo reaches " + std::to_string(rep.max_albedo.albedo) +
                               " at sigma " + std::to_string(rep.max_albedo.sigma_deg) + " deg (> 1: not energy conserving)");
    rep.seconds_validation = seconds_since(t);
    rep.seconds_total = seconds_since(t_start);
    rep.peak_memory_mb = peak_memory_mb();
    kLog.info(str("fit ", rep.preset, " ", rep.grid, ": held-out log-RMSE ", rep.heldout_log_rmse_all,
                  rep.noise_floor_log_rmse.empty() ? "" : str(" (noise floor ", rep.noise_floor_log_rmse_all, ")"),
                  ", ", rep.seconds_total, " s"));

    // The single-lobe baseline, after the fit's own timing so that stays comparable: the best
    // Lambert + one GGX lobe stage 1 can find on the same training samples — what a fitter of
    // single analytic lobes (libbsdf) produces — judged on the same held-out values.
    std::optional<AnalyticPrior> single;
    if (o.single_lobe_baseline) {
        const auto tb = Clock::now();
        AnalyticFitOptions bo = o.analytic;
        bo.min_lobes = bo.max_lobes = 1;
        bo.seed = o.seed;
        bo.threads = o.threads;
        bo.max_samples = std::max<size_t>(bo.max_samples, 5000);
        bo.max_iterations = std::max(bo.max_iterations, 100);
        AnalyticFitReport br;
        for (FresnelModel fm : {FresnelModel::Dielectric, FresnelModel::Schlick}) {
            bo.fresnel = fm;
            AnalyticFitReport r;
            auto p = fit_analytic_prior(tr, bo, &r);
            if (!p) return p.error();
            if (!single || r.final_cost < br.final_cost) {
                single = std::move(*p);
                br = r;
            }
        }
        SingleLobeReport& sl = rep.single_lobe;
        sl.fitted = true;
        sl.model = single->to_json();
        auto single_at = [&](size_t i) { single->eval(ho.wi[i], ho.wo[i], std::span<double>(pv)); };
        sl.heldout_log_rmse_all = rmse_over(ho, single_at, nullptr, nullptr);
        const AboveFloor a = above_floor(single_at);
        sl.heldout_log_rmse_above_floor = a.log_rmse;
        sl.heldout_relative = a.heldout;
        sl.truth_relative = a.truth;
        if (color) {
            if (truth_known)
                sl.multi_angle_max_delta_e00 =
                    multi_angle([&](const SpecularCoordsd& c) { single->eval(c, std::span<double>(pv)); }, nullptr);
            heldout_delta_e(single_at, &sl.heldout_delta_e00_median, &sl.heldout_delta_e00_p95);
        }
        sl.seconds = seconds_since(tb);
        kLog.info(str("single-lobe baseline: held-out relative error median ", sl.heldout_relative.median, " p95 ",
                      sl.heldout_relative.p95, " (table ", rep.heldout_relative.median, " / ", rep.heldout_relative.p95, ")"));
    }

    nlohmann::json meta = o.provenance.is_object() ? o.provenance : nlohmann::json::object();
    meta["software"] = "brdfkit fit";
    meta["input_metadata"] = set->metadata;
    meta["fit_report"] = rep.to_json();
    meta["values"] = "log f per node fitted by Ceres (stage 2, docs/fitting.md), trilinear in f";
    auto out = BrdfTable::create(to.grid, tbands, std::move(*values), std::move(meta));
    if (!out) return out.error();
    return FitResult{std::move(*out), std::move(*prior), std::move(rep), std::move(hold), std::move(single)};
}

}  // namespace brdfkit
