// Tests of fitting/fit.h end to end: simulated captures with known truth, degenerate and extreme
// inputs, outliers, and the real Cornell paints. Tests named *Slow* carry the heavy must-show
// numbers of docs/fitting.md (ctest label slow).
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/fitting/fit_samples.h>
#include <brdfkit/fitting/fit.h>
#include <brdfkit/fitting/synthetic_samples.h>
#include <brdfkit/fitting/table_metrics.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace brdfkit {
namespace {


#if defined(__SANITIZE_ADDRESS__)
constexpr int kScale = 4;  // sanitizer builds: a quarter of the samples
#else
constexpr int kScale = 1;
#endif

// Lambert + one GGX lobe (core models), for extremes the presets do not reach.
class LambertPlusGgx final : public AnalyticBrdf {
  public:
    LambertPlusGgx(Rgb kd, GgxParams ggx) : lambert_(kd), ggx_(ggx) {}
    Rgb eval(const Vec3d& wi, const Vec3d& wo) const override {
        const Rgb a = lambert_.eval(wi, wo), b = ggx_.eval(wi, wo);
        return {a.r + b.r, a.g + b.g, a.b + b.b};
    }
    std::string name() const override { return "lambert+ggx"; }
    std::string to_string() const override { return lambert_.to_string() + " + " + ggx_.to_string(); }

  private:
    LambertBrdf lambert_;
    GgxBrdf ggx_;
};

struct FitRun {
    FitResult fit;
    SampleSet samples;
};

FitRun run_fit(const AnalyticBrdf& truth, SyntheticSampleOptions so, const std::string& preset,
            RobustLoss loss = RobustLoss::Cauchy) {
    auto set = synthesize_samples(truth, so);
    EXPECT_TRUE(set) << set.error().message;
    auto o = fit_options_for_preset(preset);
    EXPECT_TRUE(o);
    o->ground_truth = &truth;
    o->analytic.loss = loss;
    o->table.loss = loss;
    auto r = fit_brdf(*set, *o);
    EXPECT_TRUE(r) << r.error().message;
    return {std::move(*r), std::move(*set)};
}

void print_report(const char* what, const FitReport& r) {
    std::printf("%s [%s %s]: held-out log-RMSE %.4f (noise floor %.4f, ratio %.2f; prior %.4f), max dE00 %.2f, "
                "max albedo %.3f, reciprocity median %.3g p95 %.3g, %.1f s (stage 1 %.1f, stage 2 %.1f), %.0f MiB\n",
                what, r.preset.c_str(), r.grid.c_str(), r.heldout_log_rmse_all, r.noise_floor_log_rmse_all,
                r.noise_floor_log_rmse_all > 0 ? r.heldout_log_rmse_all / r.noise_floor_log_rmse_all : 0,
                r.prior_heldout_log_rmse_all, r.multi_angle_max_delta_e00, r.max_albedo.albedo, r.reciprocity.median,
                r.reciprocity.p95, r.seconds_total, r.seconds_stage1, r.seconds_stage2, r.peak_memory_mb);
    for (const MultiAngleColor& m : r.multi_angle) std::printf("  %s dE00 %.2f\n", m.geometry.c_str(), m.delta_e00);
    for (const std::string& w : r.warnings) std::printf("  warning: %s\n", w.c_str());
}

bool all_finite_positive(const BrdfTable& t) {
    for (float v : t.values())
        if (!(std::isfinite(v) && v > 0)) return false;
    return true;
}

bool has_warning(const FitReport& r, const std::string& text) {
    return std::any_of(r.warnings.begin(), r.warnings.end(), [&](const std::string& w) { return w.find(text) != std::string::npos; });
}

TEST(Fit, FastPresetEndToEndBeatsThePriorAndCarriesItsReport) {
    auto truth = make_analytic_brdf("metallic-blue");
    SyntheticSampleOptions so;
    so.count = 4000;  // not scaled under sanitizers: fewer samples make the table lose to its prior
    FitRun run = run_fit(**truth, so, "fast");
    const FitReport& r = run.fit.report;
    print_report("metallic-blue 4k", r);
    EXPECT_TRUE(all_finite_positive(run.fit.table));
    EXPECT_EQ(r.held_out, int64_t(0.1 * double(so.count)));
    EXPECT_LT(r.heldout_log_rmse_all, r.prior_heldout_log_rmse_all) << "the table must improve on its prior";
    EXPECT_GT(r.noise_floor_log_rmse_all, 0);
    EXPECT_EQ(r.multi_angle.size(), 6u);
    EXPECT_LT(r.reciprocity.median, 0.05);
    EXPECT_LE(r.max_albedo.albedo, 1.05);
    // The header carries the report; the table survives a write/read round trip.
    test::TempDir dir;
    ASSERT_TRUE(write_brdf_table(run.fit.table, dir / "t.bkt"));
    auto back = read_brdf_table(dir / "t.bkt");
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_NEAR(back->metadata()["fit_report"]["heldout_log_rmse"]["all"].get<double>(), r.heldout_log_rmse_all, 1e-12);
    EXPECT_EQ(back->metadata()["fit_report"]["preset"], "fast");
}

// The peer comparison (docs/fitting.md): "the closest public peer (libbsdf) fits single analytic lobes
// only; on a layered paint its best fit is off by 47 % median (77 % at p95) ... a tabulated fit
// must be an order of magnitude better". The baseline is our own stage 1 restricted to one lobe
// (FitOptions::single_lobe_baseline), on the same training samples, judged on the same held-out
// values: relative error of f where the reference is above 3 ε.
void print_peer(const char* what, const FitReport& r) {
    const SingleLobeReport& b = r.single_lobe;
    std::printf("%s [%s %s]: relative error vs held-out samples (%lld values) table median %.2f %% p95 %.2f %%, "
                "single lobe %.1f %% / %.1f %% (x%.1f / x%.1f; the noise alone %.2f %% / %.2f %%); vs truth table %.2f %% / "
                "%.2f %%, single lobe %.1f %% / %.1f %% (x%.1f / x%.1f); max dE00 table %.2f, single lobe %.2f; baseline "
                "fit %.1f s\n",
                what, r.preset.c_str(), r.grid.c_str(), (long long)r.heldout_relative.values, 100 * r.heldout_relative.median,
                100 * r.heldout_relative.p95, 100 * b.heldout_relative.median, 100 * b.heldout_relative.p95,
                b.heldout_relative.median / r.heldout_relative.median, b.heldout_relative.p95 / r.heldout_relative.p95,
                100 * r.noise_relative.median, 100 * r.noise_relative.p95, 100 * r.truth_relative.median,
                100 * r.truth_relative.p95, 100 * b.truth_relative.median, 100 * b.truth_relative.p95,
                b.truth_relative.median / r.truth_relative.median, b.truth_relative.p95 / r.truth_relative.p95,
                r.multi_angle_max_delta_e00, b.multi_angle_max_delta_e00, b.seconds);
    std::printf("  single lobe: %s\n", b.model.dump().c_str());
}

FitRun run_peer_comparison(SyntheticSampleOptions so, const std::string& preset) {
    auto truth = make_analytic_brdf("pearl-colorshift");
    auto set = synthesize_samples(**truth, so);
    EXPECT_TRUE(set) << set.error().message;
    auto o = fit_options_for_preset(preset);
    o->ground_truth = truth->get();
    o->single_lobe_baseline = true;
    auto r = fit_brdf(*set, *o);
    EXPECT_TRUE(r) << r.error().message;
    return {std::move(*r), std::move(*set)};
}

TEST(Fit, TableIsAnOrderOfMagnitudeBetterThanTheBestSingleLobe) {
    // Cheap version: 5000 random samples (realistic 2 % noise), fast preset.
    SyntheticSampleOptions so;
    so.count = 5000;
    so.max_sigma_deg = 70;
    so.max_theta_o_deg = 80;
    FitRun run = run_peer_comparison(so, "fast");
    const FitReport& r = run.fit.report;
    print_peer("pearl-colorshift 5k random", r);
    ASSERT_TRUE(r.single_lobe.fitted);
    ASSERT_TRUE(run.fit.single_lobe.has_value());
    EXPECT_EQ(run.fit.single_lobe->lobes.size(), 1u);
    EXPECT_EQ(run.fit.heldout_indices.size(), size_t(r.held_out));
    EXPECT_GT(r.heldout_relative.values, 1000);
    // Against the truth at the held-out geometries (the models' own error): an order of magnitude,
    // median and p95. Against the noisy held-out samples the table's median is bounded below by
    // the noise itself (2 % relative: a median |noise| of ~1.4 %, printed as "the noise alone"),
    // so there the median gap can only be the baseline's error over the noise's; the p95 is not
    // noise-limited and must show the order of magnitude too.
    // This cheap version (4500 training samples, fast grid) measured 9.8× at the median (0.97 %
    // vs 9.5 %) and 92× at p95, so the median is asserted at 8×; FitSlow.LayeredPaintTableVsSingleLobePeer
    // asserts the full 10× on the 16.5k-sample plan.
    EXPECT_GE(r.single_lobe.truth_relative.median, 8 * r.truth_relative.median);
    EXPECT_GE(r.single_lobe.truth_relative.p95, 10 * r.truth_relative.p95);
    EXPECT_GE(r.single_lobe.heldout_relative.p95, 10 * r.heldout_relative.p95);
    EXPECT_LE(r.heldout_relative.median, 2 * r.noise_relative.median);
    EXPECT_GE(r.single_lobe.heldout_relative.median, 3 * r.heldout_relative.median);
    // The colour: the single lobe has one colour per term, so the colour travel is lost.
    EXPECT_GT(r.single_lobe.multi_angle_max_delta_e00, 10 * r.multi_angle_max_delta_e00);
    // The report carries the baseline.
    const nlohmann::json j = r.to_json();
    EXPECT_NEAR(j["single_lobe_baseline"]["heldout_relative_error"]["median"].get<double>(),
                r.single_lobe.heldout_relative.median, 1e-12);
}

TEST(Fit, AllSamplesInThePlaneOfIncidenceWarn) {
    auto truth = make_analytic_brdf("solid-red");
    SyntheticSampleOptions so;
    so.count = 1500;
    so.in_plane_only = true;
    FitRun run = run_fit(**truth, so, "fast");
    EXPECT_TRUE(has_warning(run.fit.report, "plane of incidence")) << run.fit.report.to_json()["warnings"].dump();
    EXPECT_TRUE(all_finite_positive(run.fit.table));
    // Off the plane the prior (an isotropic model) extrapolates: within a factor 2 of the truth at
    // φ = 90°, ϑ = 20°, σ = 30°.
    const SpecularCoordsd c{30 * kRadPerDeg, 20 * kRadPerDeg, 90 * kRadPerDeg};
    const DirectionPair<double> d = from_specular(c);
    EXPECT_NEAR(std::log(run.fit.table.eval(c, 0) / (*truth)->eval(d.wi, d.wo).r), 0, std::log(2.0));
}

TEST(Fit, NoSamplesBeyondSigma60ExtrapolatesWithoutNanOrNegatives) {
    auto truth = make_analytic_brdf("metallic-silver");
    SyntheticSampleOptions so;
    so.count = 3000 / kScale;
    so.max_sigma_deg = 60;
    FitRun run = run_fit(**truth, so, "fast");
    EXPECT_TRUE(all_finite_positive(run.fit.table));
    EXPECT_TRUE(has_warning(run.fit.report, "no samples beyond sigma"));
    // The prior's extrapolation to σ = 75°: log error against the truth over the diffuse-ish
    // region (ϑ 20–60°, φ = 0) printed and bounded (a factor 2).
    double worst = 0;
    for (double vt = 20; vt <= 60; vt += 10) {
        const SpecularCoordsd c{75 * kRadPerDeg, vt * kRadPerDeg, 0};
        const DirectionPair<double> d = from_specular(c);
        worst = std::max(worst, std::abs(std::log(run.fit.table.eval(c, 1) / (*truth)->eval(d.wi, d.wo).g)));
    }
    std::printf("sigma <= 60 deg samples: |log error| at sigma 75 deg up to %.3f\n", worst);
    EXPECT_LT(worst, std::log(2.0));
}

TEST(Fit, GrazingSamplesAt89DegreesAndValuesFrom1em3To1e5) {
    // α = 0.001 with F ≡ 1: a peak of 1/(π α²)/4 ≈ 8e4 1/sr over a 0.003 albedo (1e-3 1/sr).
    const LambertPlusGgx truth({0.003, 0.003, 0.003}, GgxParams{0.001, INFINITY, {1, 1, 1}});
    SyntheticSampleOptions so;
    so.count = 3000 / kScale;
    so.max_sigma_deg = 89;
    so.max_theta_o_deg = 89;
    so.noise = {0.02, 1e-4};
    FitRun run = run_fit(truth, so, "fast");
    double fmax = 0, fmin = INFINITY;
    for (const Sample& s : run.samples.samples) {
        fmax = std::max(fmax, s.f[0]);
        fmin = std::min(fmin, std::abs(s.f[0]));
    }
    std::printf("values %.3g .. %.3g 1/sr\n", fmin, fmax);
    EXPECT_GT(fmax, 1e3);
    EXPECT_TRUE(all_finite_positive(run.fit.table));
    EXPECT_TRUE(std::isfinite(run.fit.report.heldout_log_rmse_all));
    // The fast grid cannot hold a 0.06°-wide lobe: the report must say so rather than pass
    // silently.
    EXPECT_TRUE(has_warning(run.fit.report, "narrower than a grid cell"));
    print_report("grazing 89 deg, 1e-3..1e5", run.fit.report);
}

TEST(Fit, RejectsTooFewSamplesAndBadPresets) {
    auto truth = make_analytic_brdf("lambert-grey");
    SyntheticSampleOptions so;
    so.count = 10;
    auto set = synthesize_samples(**truth, so);
    auto r = fit_brdf(*set, *fit_options_for_preset("fast"));
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("at least 20"), std::string::npos);
    auto p = fit_options_for_preset("ultra");
    ASSERT_FALSE(p);
    EXPECT_NE(p.error().message.find("balanced"), std::string::npos);
    EXPECT_FALSE(parse_fit_bands("cmyk"));
}

// The grid itself limits a fit: the truth sampled at the nodes and interpolated by the table,
// against the noisy samples of the pearl-colorshift plan. The presets' grids must leave room
// under the targets (1.5× / 1.25× the noise floor); the old 45×32×16 balanced grid did not.
TEST(FitGrids, PresetGridsRepresentTheLayeredPaintUnderTheTargets) {
    auto truth = make_analytic_brdf("pearl-colorshift");
    SyntheticSampleOptions so;
    so.layout = SampleLayout::Uniform;
    so.n_sigma = 20;
    so.n_vartheta = 40;
    so.n_phi = 32 / kScale;
    so.max_sigma_deg = 70;
    so.max_theta_o_deg = 80;
    auto set = synthesize_samples(**truth, so);
    ASSERT_TRUE(set);
    std::vector<size_t> all(set->samples.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = i;
    const std::vector<double> eps = log_offsets(*set, all);
    const FitSamples fs = prepare_fit_samples(*set, all, eps);
    auto floor_of = [&](const TableGrid& g, double* noise) {
        // Linear in f: the interpolation fitted tables use (fit.cpp), whose grids this judges.
        auto t = tabulate_function([&](const Vec3d& wi, const Vec3d& wo) { return (*truth)->eval(wi, wo); }, g, {}, {},
                                   TableInterpolation::Linear);
        EXPECT_TRUE(t);
        double s = 0, sn = 0;
        float v[3];
        for (size_t i = 0; i < fs.size(); ++i) {
            t->eval(fs.coords[i], std::span<float>(v, 3));
            const Rgb f = (*truth)->eval(fs.wi[i], fs.wo[i]);
            const double tv[3] = {f.r, f.g, f.b};
            for (int b = 0; b < 3; ++b) {
                const double r = log_compress(v[b], eps[size_t(b)]) - fs.y_at(i, b);
                const double rn = log_compress(tv[b], eps[size_t(b)]) - fs.y_at(i, b);
                s += r * r;
                sn += rn * rn;
            }
        }
        *noise = std::sqrt(sn / double(3 * fs.size()));
        return std::sqrt(s / double(3 * fs.size()));
    };
    double noise = 0;
    const double old_balanced = floor_of(*parse_table_grid("45x32x16"), &noise);
    std::printf("tabulated truth vs %zu noisy samples (noise alone %.4f): 45x32x16 %.4f", fs.size(), noise, old_balanced);
    double ratio[3] = {0, 0, 0};
    int k = 0;
    for (const char* preset : {"fast", "balanced", "accurate"}) {
        const TableGrid g = fit_options_for_preset(preset)->table.grid;
        ratio[k] = floor_of(g, &noise) / noise;
        std::printf(", %s %s %.4f", preset, g.to_string().c_str(), ratio[k] * noise);
        ++k;
    }
    std::printf("\n");
    EXPECT_GT(old_balanced / noise, 1.5);  // why the balanced grid changed
    EXPECT_LT(ratio[0], 2.5);
    EXPECT_LT(ratio[1], 1.25);  // leaves the fit room under 1.5×
    EXPECT_LT(ratio[2], 1.1);   // and under 1.25×
}

// ---- must-show numbers (slow) ---------------------------------------------------------------

// Process CPU time (user + system, every thread) in seconds. The time targets of docs/fitting.md are
// wall times on this 2-core machine; asserting CPU time ≤ 2 × the target keeps the assertion
// meaningful when other jobs share the cores (wall time is printed beside it).
double process_cpu_seconds() {
    struct rusage ru {};
    getrusage(RUSAGE_SELF, &ru);
    return double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

// The uniform plan of docs/fitting.md: σ ≤ 70°, θo ≤ 80°, lattice in (σ, √(ϑ/π), φ).
SyntheticSampleOptions uniform_plan(int n_sigma, int n_vartheta, int n_phi) {
    SyntheticSampleOptions so;
    so.layout = SampleLayout::Uniform;
    so.n_sigma = n_sigma;
    so.n_vartheta = n_vartheta;
    so.n_phi = n_phi / kScale;
    so.max_sigma_deg = 70;
    so.max_theta_o_deg = 80;
    return so;
}

// docs/fitting.md's targets for a simulated layered-paint capture, asserted: held-out log-RMSE ≤
// `ratio` × the noise floor, ΔE00 ≤ 1 at every multi-angle geometry, max albedo ≤ 1, and the
// time (as process CPU time ≤ 2 cores × `wall_target_s`).
void check_layered_paint(const std::string& preset, SyntheticSampleOptions so, double ratio, double wall_target_s) {
    auto truth = make_analytic_brdf("pearl-colorshift");
    const double cpu0 = process_cpu_seconds();
    FitRun run = run_fit(**truth, so, preset);
    const double cpu = process_cpu_seconds() - cpu0;
    const FitReport& r = run.fit.report;
    print_report("pearl-colorshift uniform plan", r);
    std::printf("  %lld samples, CPU %.1f s (target: wall %.0f s on 2 cores)\n", (long long)r.samples, cpu, wall_target_s);
    EXPECT_TRUE(all_finite_positive(run.fit.table));
    EXPECT_LE(r.heldout_log_rmse_all / r.noise_floor_log_rmse_all, ratio);
    EXPECT_LE(r.multi_angle_max_delta_e00, 1.0);
    EXPECT_LE(r.max_albedo.albedo, 1.0);
#if !defined(__SANITIZE_ADDRESS__)
    EXPECT_LE(cpu, 2 * wall_target_s);
#endif
}

TEST(FitSlow, LayeredPaintSimulatedCapture) {
    if (!std::getenv("BRDFKIT_HEAVY_TESTS"))
        GTEST_SKIP() << "a heavy fit (minutes on 2 cores): run with BRDFKIT_HEAVY_TESTS=1 (docs/fitting.md)";
    // 20 × 40 × 32 lattice: 16.5k visible samples (the target's ~20k).
    check_layered_paint("balanced", uniform_plan(20, 40, 32), 1.5, 10);
}

TEST(FitSlow, LayeredPaintAccurate100kSamples) {
    if (!std::getenv("BRDFKIT_HEAVY_TESTS"))
        GTEST_SKIP() << "a heavy fit (minutes on 2 cores): run with BRDFKIT_HEAVY_TESTS=1 (docs/fitting.md)";
    // 40 × 70 × 56 lattice: 101k visible samples.
    check_layered_paint("accurate", uniform_plan(40, 70, 56), 1.25, 120);
}

TEST(FitSlow, LayeredPaintTableVsSingleLobePeer) {
    if (!std::getenv("BRDFKIT_HEAVY_TESTS"))
        GTEST_SKIP() << "a heavy fit (minutes on 2 cores): run with BRDFKIT_HEAVY_TESTS=1 (docs/fitting.md)";
    // The plan of FitSlow.LayeredPaintSimulatedCapture (16.5k samples), balanced.
    FitRun run = run_peer_comparison(uniform_plan(20, 40, 32), "balanced");
    const FitReport& r = run.fit.report;
    print_peer("pearl-colorshift uniform plan", r);
    ASSERT_TRUE(r.single_lobe.fitted);
    // The target: an order of magnitude better than a single lobe, median and p95, on the same
    // held-out geometries against the truth, and at p95 against the noisy samples too (their
    // median is noise-limited: see Fit.TableIsAnOrderOfMagnitudeBetterThanTheBestSingleLobe); in
    // absolute terms an order of magnitude better than the peer's published 47 % / 77 %.
    EXPECT_GE(r.single_lobe.truth_relative.median, 10 * r.truth_relative.median);
    EXPECT_GE(r.single_lobe.truth_relative.p95, 10 * r.truth_relative.p95);
    EXPECT_GE(r.single_lobe.heldout_relative.p95, 10 * r.heldout_relative.p95);
    EXPECT_LE(r.heldout_relative.median, 2 * r.noise_relative.median);
    EXPECT_LE(r.truth_relative.median, 0.047);
    EXPECT_LE(r.truth_relative.p95, 0.077);
    EXPECT_GT(r.single_lobe.multi_angle_max_delta_e00, 10 * r.multi_angle_max_delta_e00);
}

TEST(FitSlow, OutliersWithAndWithoutRobustLoss) {
    if (!std::getenv("BRDFKIT_HEAVY_TESTS"))
        GTEST_SKIP() << "a heavy fit (minutes on 2 cores): run with BRDFKIT_HEAVY_TESTS=1 (docs/fitting.md)";
    auto truth = make_analytic_brdf("metallic-blue");
    SyntheticSampleOptions so;
    so.count = 8000 / kScale;
    FitRun clean = run_fit(**truth, so, "fast");
    so.outlier_fraction = 0.05;
    FitRun robust = run_fit(**truth, so, "fast", RobustLoss::Cauchy);
    FitRun plain = run_fit(**truth, so, "fast", RobustLoss::None);
    auto median_change = [&](const BrdfTable& t) {
        std::vector<double> d;
        const TableGrid& g = t.grid();
        for (int is = 0; is < g.sigma.count; ++is)
            for (int iv = 0; iv < g.vartheta.count; ++iv)
                for (int ip = 0; ip < g.phi.count; ++ip) {
                    const SpecularCoordsd c{g.sigma.node(is), g.vartheta.node(iv), g.phi.node(ip)};
                    if (cos_theta_o(c) < 0.1 || c.sigma > 80 * kRadPerDeg) continue;
                    for (int b = 0; b < 3; ++b)
                        d.push_back(std::abs(t.at(is, iv, ip, b) / clean.fit.table.at(is, iv, ip, b) - 1));
                }
        std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(d.size() / 2), d.end());
        return d[d.size() / 2];
    };
    const double with_loss = median_change(robust.fit.table), without = median_change(plain.fit.table);
    std::printf("5%% outliers (x10 / x0.1): median change of the table %.3f %% with Cauchy, %.3f %% without; "
                "held-out log-RMSE %.4f / %.4f (clean %.4f)\n",
                100 * with_loss, 100 * without, robust.fit.report.heldout_log_rmse_all,
                plain.fit.report.heldout_log_rmse_all, clean.fit.report.heldout_log_rmse_all);
    EXPECT_LT(with_loss, 0.01);
    EXPECT_GT(without, with_loss);
}

TEST(FitSlow, ClearcoatRoughness0005KeepsItsEnergy) {
    if (!std::getenv("BRDFKIT_HEAVY_TESTS"))
        GTEST_SKIP() << "a heavy fit (minutes on 2 cores): run with BRDFKIT_HEAVY_TESTS=1 (docs/fitting.md)";
    LayeredPaintParams p;
    p.coat_alpha = 0.005;
    p.base_color = {0.05, 0.05, 0.06};
    const LayeredPaintBrdf truth(p, "clearcoat-0.005");
    SyntheticSampleOptions so;
    so.count = 20000 / kScale;
    so.max_sigma_deg = 70;
    FitRun run = run_fit(truth, so, "balanced");
    for (double s_deg : {10.0, 30.0, 50.0}) {
        const double table = table_directional_albedo(run.fit.table, s_deg * kRadPerDeg, 1, 16);
        const double exact = directional_albedo(truth, s_deg * kRadPerDeg, 1e-5).g;
        std::printf("clearcoat alpha 0.005, sigma %.0f deg: albedo table %.4f, truth %.4f (%.2f %%)\n", s_deg, table,
                    exact, 100 * (table / exact - 1));
        // Target 2 %: measured −0.9 %, −1.0 %, −1.95 % at σ = 10°, 30°, 50° with `balanced`
        // (its 64 square-warped ϑ nodes put 4 nodes inside the lobe's first degree).
        EXPECT_NEAR(table / exact, 1, 0.02);
    }
}

// Tabulation must not add energy where the data are (docs/fitting.md, "Energy toward grazing"):
// simulated captures of metallic-blue on plans of about 600 and 2400 samples (uniform lattices
// like `brdfkit plan --kind uniform`'s and `--n-sigma 20 --n-vartheta 24`, up to σ = 80°), each
// preset's directional albedo at θi = 0…75° against the truth's. The target, at most 1 % above
// the truth up to 75°, holds on the sparse plan and up to 50° on the dense one; beyond, the
// dense plan's fast table is up to 6.7 % high at 75° (balanced 2.8 %): the truth's albedo
// climbs convexly toward grazing (0.26, 0.33, 0.44 at 70°, 75°, 80°) and the table interpolates
// it linearly between σ nodes 6° (fast) and 4.1° (balanced) apart. Asserted: the target where it
// holds, and today's level beyond with a 25 % margin.
TEST(FitSlow, SparsePlansKeepTheAlbedoNearTheTruth) {
    if (!std::getenv("BRDFKIT_HEAVY_TESTS"))
        GTEST_SKIP() << "a heavy fit (minutes on 2 cores): run with BRDFKIT_HEAVY_TESTS=1 (docs/fitting.md)";
    auto truth = make_analytic_brdf("metallic-blue");
    ASSERT_TRUE(truth);
    struct Case {
        int n_sigma, n_vartheta;
        const char* preset;
        double bound_to_75;
    };
    for (const Case& c : {Case{10, 12, "fast", 0.01}, Case{10, 12, "balanced", 0.01}, Case{20, 24, "fast", 0.084},
                          Case{20, 24, "balanced", 0.035}}) {
        SyntheticSampleOptions so = uniform_plan(c.n_sigma, c.n_vartheta, 8 * kScale);
        so.max_sigma_deg = 80;
        so.noise.relative = 0.002;
        FitRun run = run_fit(**truth, so, c.preset);
        double worst_to_50 = -1, worst_to_75 = -1, worst_deg = 0;
        for (int deg = 0; deg <= 75; deg += 5) {
            const double exact = directional_albedo(**truth, deg * kRadPerDeg, 1e-5).g;
            const double excess = table_directional_albedo(run.fit.table, deg * kRadPerDeg, 1, 16) / exact - 1;
            if (deg <= 50) worst_to_50 = std::max(worst_to_50, excess);
            if (excess > worst_to_75) worst_to_75 = excess, worst_deg = deg;
        }
        std::printf("metallic-blue %dx%dx8 lattice (%lld samples), %s: albedo at most %+.2f %% of the truth's up to "
                    "50 deg, %+.2f %% up to 75 deg (at %.0f deg)\n",
                    c.n_sigma, c.n_vartheta, (long long)run.fit.report.samples, c.preset, 100 * worst_to_50,
                    100 * worst_to_75, worst_deg);
        EXPECT_LE(worst_to_50, 0.01) << c.preset << " " << c.n_sigma << "x" << c.n_vartheta;
        EXPECT_LE(worst_to_75, c.bound_to_75) << c.preset << " " << c.n_sigma << "x" << c.n_vartheta;
    }
}

// The Cornell files carry no uncertainties: ε is the band's noise floor estimated from its
// negative values (fit_samples.h), and the bound is on the held-out log-RMSE over the values
// above 3 ε (below it log(max(f, 0) + ε) is noise whatever the table does). `above_floor_bound`
// comes from the measured numbers in docs/accuracy.md, with ~20 % headroom.
void fit_cornell(const char* file, double above_floor_bound) {
    if (!std::getenv("BRDFKIT_HEAVY_TESTS"))
        GTEST_SKIP() << "a heavy fit (minutes on 2 cores): run with BRDFKIT_HEAVY_TESTS=1 (docs/fitting.md)";
    auto set = read_cornell_brdf(test::shared_data(std::string("brdf/") + file));
    ASSERT_TRUE(set) << set.error().message;
    for (const char* preset : {"fast", "balanced", "accurate"}) {
        auto o = fit_options_for_preset(preset);
        o->bands = FitBands::Rgb;
        auto r = fit_brdf(*set, *o);
        ASSERT_TRUE(r) << r.error().message;
        const FitReport& rep = r->report;
        std::printf("%s %s: held-out log-RMSE %.4f, above the noise floor %.4f (%.0f %% of values; prior %.4f, "
                    "training %.4f), held-out dE00 median %.2f p95 %.2f, max albedo %.3f, %.1f s, eps %.3g %.3g %.3g\n",
                    file, preset, rep.heldout_log_rmse_all, rep.heldout_log_rmse_above_floor,
                    100 * rep.heldout_above_floor_fraction, rep.prior_heldout_log_rmse_all, rep.training_log_rmse_all,
                    rep.heldout_delta_e00_median, rep.heldout_delta_e00_p95, rep.max_albedo.albedo, rep.seconds_total,
                    rep.eps[0], rep.eps[1], rep.eps[2]);
        EXPECT_TRUE(all_finite_positive(r->table));
        EXPECT_LT(rep.heldout_log_rmse_all, rep.prior_heldout_log_rmse_all);
        EXPECT_LE(rep.heldout_log_rmse_above_floor, above_floor_bound) << preset;
        EXPECT_LE(rep.max_albedo.albedo, 1.0);
    }
}

// Measured 0.130 / 0.147 / 0.179 (fast / balanced / accurate; 0.171 / 0.181 / 0.209 before the
// sparse-data smoothness scaling); 90 % of the values above 3 ε.
TEST(FitSlow, CornellGarnetRed) { fit_cornell("cornell_garnet_red.brdf", 0.25); }
// A dark lacquer: 19 % of the values above 3 ε; measured 0.73 / 1.02 / 1.26 — far from the
// simulated-capture accuracy (docs/accuracy.md), so only a regression bound. It was 0.64 / 0.79 /
// 1.05 before the sparse-data smoothness scaling (table_fit.h), which traded this metric for
// colour (held-out ΔE00 median 4.5 / 5.2 / 3.9 → 3.3 / 3.9 / 3.4, p95 22 → 9.8 for fast), the
// log-RMSE over all values (0.69 → 0.55 fast) and the hue travel (hue_travel_test.cpp): the less
// smoothed table dips between the sparse samples, which a log metric on bright values punishes.
TEST(FitSlow, CornellMystique) { fit_cornell("cornell_mystique.brdf", 1.5); }

}  // namespace
}  // namespace brdfkit
