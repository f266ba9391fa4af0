// Tests of fitting/table_fit.h and table_metrics.h: the residuals' Jacobians, φ-constant
// singular lines, albedo integration, and stability.
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/fitting/analytic_fit.h>
#include <brdfkit/fitting/synthetic_samples.h>
#include <brdfkit/fitting/table_fit.h>
#include <brdfkit/fitting/table_metrics.h>

#include <gtest/gtest.h>

#include <numbers>
#include <numeric>
#include <random>

namespace brdfkit {
namespace {


TEST(TableFitCosts, HandWrittenJacobiansPassGradientChecker) {
    // Forward numeric differences are good to ~1e-5 relative; a wrong derivative is off by O(1).
    std::string log;
    EXPECT_TRUE(internal::gradient_check_table_costs(200, 5, 1e-4, &log)) << log;
}

TEST(TableMetrics, AlbedoOfTabulatedLambertIsItsAlbedo) {
    auto lambert = make_analytic_brdf("lambert-grey");
    auto grid = parse_table_grid("balanced");
    auto table = tabulate_function([&](const Vec3d& wi, const Vec3d& wo) { return (*lambert)->eval(wi, wo); }, *grid);
    ASSERT_TRUE(table);
    // The horizon cut through cells is resolved by the 8×8 subdivision to ~1e-3.
    for (double s : {0.0, 0.5, 1.0, 1.4})
        EXPECT_NEAR(table_directional_albedo(*table, s, 1, 8), 0.5, 3e-3) << "sigma " << s;
    // Without the cosine: ∫ (0.5/π) dω over the visible hemisphere = 1.
    EXPECT_NEAR(table_directional_albedo(*table, 0.3, 0, 8, false), 1.0, 5e-3);
    const ReciprocityError rec = table_reciprocity_error(*table, 2000);
    EXPECT_LT(rec.max, 1e-5);
}

TEST(TableMetrics, EnergyBoundScalesOnlyTheSlicesAboveOne) {
    // A Lambert table whose albedo is 1.3 at σ ≥ 60° and 0.5 below: the projection must bring
    // every checked incidence to ≤ 1 and leave the energy-conserving incidences untouched.
    auto grid = parse_table_grid("16x48x8");
    ASSERT_TRUE(grid);
    std::vector<float> v(size_t(grid->node_count()));
    const int64_t slice = int64_t(grid->vartheta.count) * grid->phi.count;
    for (int is = 0; is < grid->sigma.count; ++is)
        for (int64_t n = 0; n < slice; ++n)
            v[size_t(is * slice + n)] = float((grid->sigma.node(is) >= 60 * kPi / 180 ? 1.3 : 0.5) / kPi);
    const std::vector<float> before = v;
    const std::vector<TableBand> band{{"y", 0}};
    const EnergyBound e = enforce_energy_bound(*grid, band, v, 1.0);
    auto table = BrdfTable::create(*grid, band, v);
    ASSERT_TRUE(table);
    EXPECT_LE(table_max_albedo(*table).albedo, 1.0);
    EXPECT_GT(e.slices, 0);
    EXPECT_NEAR(e.min_factor, 1 / 1.3, 0.02);
    EXPECT_GE(e.from_sigma_deg, 50.0);  // the bracketing slice of the first σ above 1 at most
    // Slices well below the step keep their values exactly.
    for (int64_t n = 0; n < 8 * slice; ++n) EXPECT_EQ(v[size_t(n)], before[size_t(n)]);
    // Nothing to do for an energy-conserving table.
    std::vector<float> ok(size_t(grid->node_count()), float(0.5 / kPi));
    EXPECT_EQ(enforce_energy_bound(*grid, band, ok, 1.0).slices, 0);
}

FitSamples samples_of(const SampleSet& set) {
    std::vector<size_t> all(set.samples.size());
    std::iota(all.begin(), all.end(), size_t(0));
    return prepare_fit_samples(set, all, log_offsets(set, all));
}

TEST(TableFit, SingularLinesAreConstantInPhiAndValuesFinitePositive) {
    auto truth = make_analytic_brdf("metallic-blue");
    SyntheticSampleOptions so;
    so.count = 3000;
    auto set = synthesize_samples(**truth, so);
    ASSERT_TRUE(set);
    const FitSamples fs = samples_of(*set);
    AnalyticFitOptions ao;
    ao.max_lobes = 2;
    auto prior = fit_analytic_prior(fs, ao);
    ASSERT_TRUE(prior);
    TableFitOptions to;
    to.grid = *parse_table_grid("fast");
    to.max_iterations = 6;
    TableFitReport rep;
    auto values = fit_table_values(fs, *prior, to, &rep);
    ASSERT_TRUE(values) << values.error().message;
    auto table = BrdfTable::create(to.grid, rgb_bands(), *values);
    ASSERT_TRUE(table) << table.error().message;  // create() refuses NaN, Inf and negative values
    const TableGrid& g = to.grid;
    for (int b = 0; b < 3; ++b) {
        for (int iv = 0; iv < g.vartheta.count; ++iv)
            for (int ip = 1; ip < g.phi.count; ++ip) EXPECT_EQ(table->at(0, iv, ip, b), table->at(0, iv, 0, b));
        for (int is = 0; is < g.sigma.count; ++is)
            for (int ip = 1; ip < g.phi.count; ++ip) EXPECT_EQ(table->at(is, 0, ip, b), table->at(is, 0, 0, b));
    }
    EXPECT_EQ(rep.bands.size(), 3u);
    EXPECT_LT(rep.unknowns_per_band, rep.nodes);
    for (const TableBandReport& b : rep.bands) EXPECT_LT(b.final_cost, b.initial_cost);
}

TEST(TableFit, RejectsMismatchedPriorAndTinyGrids) {
    FitSamples fs;
    fs.bands = 3;
    AnalyticPrior prior;
    prior.diffuse = {0.5};
    TableFitOptions to;
    EXPECT_FALSE(fit_table_values(fs, prior, to));
    prior.diffuse = {0.5, 0.5, 0.5};
    to.grid.phi.count = 2;
    auto r = fit_table_values(fs, prior, to);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("3 nodes"), std::string::npos);
}

// One band (g) of a layered paint, sampled sparsely, with the prior fitted to it.
struct SparseBand {
    FitSamples samples;
    AnalyticPrior prior;
};

SparseBand sparse_band(int count, double relative_noise, uint64_t seed) {
    auto truth = make_analytic_brdf("metallic-blue");
    SyntheticSampleOptions so;
    so.count = count;
    so.noise.relative = relative_noise;
    so.seed = seed;
    auto set = synthesize_samples(**truth, so);
    EXPECT_TRUE(set);
    SparseBand b{samples_of(*set), {}};
    AnalyticFitOptions ao;
    ao.max_lobes = 1;
    auto prior = fit_analytic_prior(b.samples, ao);
    EXPECT_TRUE(prior);
    b.prior = *prior;
    return b;
}

// log-RMSE of band 1 of `values` against the truth at 3000 fresh geometries drawn like the
// samples (the distribution a held-out row comes from), offset `eps`, over the values above
// 3 eps: the values the fit report and the cross-validation judge a table by (below, the
// samples are mostly noise and the table is whatever the prior and the smoothness make it —
// smoothing the departure from the prior, the smallest λ did best there and the largest above).
double truth_log_rmse(const AnalyticBrdf& truth, const TableGrid& g, const std::vector<float>& values, double eps) {
    auto table = BrdfTable::create(g, rgb_bands(), values);
    EXPECT_TRUE(table);
    SyntheticSampleOptions so;
    so.count = 3000;
    so.noise.relative = 0;
    so.noise.floor_per_sr = 0;
    so.seed = 12345;
    auto fresh = synthesize_samples(truth, so);
    EXPECT_TRUE(fresh);
    const FitSamples s = samples_of(*fresh);
    double sum = 0;
    int counted = 0;
    for (size_t i = 0; i < s.size(); ++i) {
        const double f_true = truth.eval(s.wi[i], s.wo[i]).g;
        if (!(f_true > 3 * eps)) continue;
        const double r = std::log(double(table->eval(s.coords[i], 1)) + eps) - std::log(f_true + eps);
        sum += r * r;
        ++counted;
    }
    return std::sqrt(sum / std::max(1, counted));
}

TEST(TableFitSmoothness, CrossValidationPicksAFactorNearTheBestAgainstTheTruth) {
    // What cross-validation is for: among the candidate factors, the one it picks (from the
    // samples alone) must be about as good against the truth, where the samples come from, as
    // the best one (known only here).
    // Two noise levels, so the answer is not one fixed factor.
    auto truth = make_analytic_brdf("metallic-blue");
    const std::vector<double> factors = {1.0 / 27, 1.0 / 9, 1.0 / 3, 1, 3, 9, 27};
    for (const double noise : {0.02, 0.3}) {
        const SparseBand b = sparse_band(1500, noise, 7);
        TableFitOptions to;
        to.grid = *parse_table_grid("fast");
        to.max_iterations = 6;
        to.smoothness_search.folds = 3;
        to.smoothness_search.band = 1;
        to.smoothness_search.factors = factors;
        TableFitReport rep;
        auto searched = fit_table_values(b.samples, b.prior, to, &rep);
        ASSERT_TRUE(searched);
        const SmoothnessChoice& c = rep.smoothness_choice;
        ASSERT_TRUE(c.searched) << c.reason;
        EXPECT_EQ(c.costs.size(), factors.size());
        EXPECT_EQ(c.folds, 3);
        EXPECT_EQ(c.band, 1);
        const double chosen_error = truth_log_rmse(**truth, to.grid, *searched, b.samples.eps[1]);
        double best_error = 1e300, best_factor = 0;
        for (const double f : factors) {
            TableFitOptions fixed = to;
            fixed.smoothness_search.folds = 0;
            fixed.smoothness = to.smoothness * f;
            auto values = fit_table_values(b.samples, b.prior, fixed);
            ASSERT_TRUE(values);
            const double e = truth_log_rmse(**truth, to.grid, *values, b.samples.eps[1]);
            if (e < best_error) best_error = e, best_factor = f;
        }
        EXPECT_LE(chosen_error, 1.1 * best_error) << "noise " << noise << ": chosen factor " << c.factor << " (error "
                                                  << chosen_error << "), best " << best_factor << " (" << best_error << ")";
    }
}

TEST(TableFitSmoothness, TooFewSamplesForTheFoldsMeansNoSearch) {
    const SparseBand b = sparse_band(40, 0.02, 3);
    TableFitOptions to;
    to.grid = *parse_table_grid("fast");
    to.max_iterations = 3;
    to.smoothness_search.folds = 5;
    TableFitReport rep;
    ASSERT_TRUE(fit_table_values(b.samples, b.prior, to, &rep));
    EXPECT_FALSE(rep.smoothness_choice.searched);
    EXPECT_NE(rep.smoothness_choice.reason.find("too few"), std::string::npos) << rep.smoothness_choice.reason;
    EXPECT_EQ(rep.smoothness_choice.factor, 1.0);
}

// Training log-RMSE of band 1 of a fitted table at the training samples.
double training_log_rmse(const FitSamples& s, const TableGrid& g, const std::vector<float>& values) {
    auto table = BrdfTable::create(g, rgb_bands(), values);
    EXPECT_TRUE(table);
    double sum = 0;
    for (size_t i = 0; i < s.size(); ++i) {
        const double r = std::log(double(table->eval(s.coords[i], 1)) + s.eps[1]) - s.y_at(i, 1);
        sum += r * r;
    }
    return std::sqrt(sum / double(s.size()));
}

TEST(TableFit, AFinerGridFitsSparseDataAtLeastAsCloselyAsACoarseOne) {
    // 600 samples, far fewer than the finer grid's 23 552 nodes: with the prior's pull counted
    // per node (not per volume) and "near the data" judged in nodes, the finer grid pulled more
    // of itself to the prior and fitted its own training samples worse than the coarse grid.
    const SparseBand b = sparse_band(600, 0.02, 11);
    double rmse[2] = {0, 0};
    const char* grids[2] = {"16x48x8", "23x64x16"};
    for (int k = 0; k < 2; ++k) {
        TableFitOptions to;
        to.grid = *parse_table_grid(grids[k]);
        to.max_iterations = 10;
        auto values = fit_table_values(b.samples, b.prior, to);
        ASSERT_TRUE(values) << values.error().message;
        rmse[k] = training_log_rmse(b.samples, to.grid, *values);
    }
    EXPECT_LE(rmse[1], rmse[0] * 1.02) << grids[0] << ": " << rmse[0] << ", " << grids[1] << ": " << rmse[1];
}

}  // namespace
}  // namespace brdfkit
