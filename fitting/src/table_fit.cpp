// table_fit.cpp — stage 2: log f per node and band with Ceres (table_fit.h).
#include <brdfkit/fitting/table_fit.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/fitting/table_metrics.h>

#include "ceres_util.h"
#include "table_fit_costs.h"
#include "table_fit_cv.h"
#include "table_fit_structure.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

namespace brdfkit {
namespace {

constexpr Logger kLog("fitting");
constexpr double kMinF = 1e-9, kMaxF = 1e7;
constexpr int64_t kMaxFitNodes = int64_t(1) << 21;  // unknowns per band (keys of the dedupe set)

using internal::Merged;
using internal::Structure;

// The smoothness of the departure (smooth_relative_to_prior) is taken against the log prior with
// each direction held within kSmoothingMaxZenithDeg of the normal. Beyond it the prior's GGX
// visibility 1/(4 cos θi cos θo) spikes toward the horizon and flips past it (at the nodes with
// ωo below the horizon), and a departure smooth against that spike followed it: unheld, the
// table's albedo at σ = 85° reached 55 on the 479-position capture of docs/fitting.md and the
// energy bound scaled six σ slices by down to 0.02. Held at 80°, 85°, 87° (this constant changed,
// that capture refitted with the fast preset, before the pull scaled with λ): held-out log-RMSE
// 0.104, 0.077, 0.061, the energy bound idle, scaling 9 slices by ≥ 0.68, 6 by ≥ 0.77.
constexpr double kSmoothingMaxZenithDeg = 87;

Vec3d held_above(Vec3d w, double min_z) {
    if (w.z >= min_z) return w;
    const double r = std::hypot(w.x, w.y);
    if (!(r > 0)) return {std::sqrt(1 - min_z * min_z), 0, min_z};
    const double s = std::sqrt(1 - min_z * min_z) / r;
    return {w.x * s, w.y * s, min_z};
}

// log prior, clamped to the value bounds, at every unknown of `band`: the pull's target and the
// starting point, or, `held` within kSmoothingMaxZenithDeg, the smoothness's reference.
std::vector<double> prior_log_at_unknowns(const AnalyticPrior& prior, const Structure& st, int band, bool held) {
    const double lo = std::log(kMinF), hi = std::log(kMaxF);
    const double min_z = std::cos(kSmoothingMaxZenithDeg * kPi / 180);
    std::vector<double> prior_log(st.unknowns.rep_node.size());
    std::vector<double> values(size_t(prior.bands()));
    for (size_t k = 0; k < prior_log.size(); ++k) {
        if (held) {
            const DirectionPair<double> d = from_specular(st.unknown_coords[k]);
            prior.eval(held_above(d.wi, min_z), held_above(d.wo, min_z), std::span<double>(values));
        } else {
            prior.eval(st.unknown_coords[k], std::span<double>(values));
        }
        prior_log[k] = std::clamp(std::log(std::max(values[size_t(band)], kMinF)), lo, hi);
    }
    return prior_log;
}

// The residual blocks of one band over the unknowns `x`. Cost objects are built once and
// shared by every pass (the problems do not own them).
struct BandCosts {
    std::vector<std::unique_ptr<internal::LogInterpCost>> data;
    std::vector<std::vector<double*>> data_blocks;
    std::vector<double> data_scale;  // each data residual's 1/σ_eff before any re-weighting
    std::vector<std::unique_ptr<ceres::CostFunction>> other;  // smoothness, prior, reciprocity
    std::vector<std::vector<double*>> other_blocks;

    void add_other(std::unique_ptr<ceres::CostFunction> cost, std::vector<double*> blocks) {
        other.push_back(std::move(cost));
        other_blocks.push_back(std::move(blocks));
    }
};

std::vector<double*> blocks_of(const Merged& m, std::vector<double>& x) {
    std::vector<double*> blocks;
    for (int k = 0; k < m.n; ++k) blocks.push_back(&x[size_t(m.id[k])]);
    return blocks;
}

void add_data_costs(const FitSamples& s, const TableFitOptions& o, const Structure& st, int band,
                    std::vector<double>& x, BandCosts& costs) {
    const double eps = s.eps[size_t(band)];
    costs.data.reserve(s.size());
    for (size_t i = 0; i < s.size(); ++i) {
        const Merged& m = st.sample_corners[i];
        // σ_eff² = σ_y² + model_sigma²: optionally no sample is trusted beyond what a trilinear
        // table on this grid can represent. Off by default: 0.02 raised the held-out error of the
        // pearl-colorshift fit (1.49 → 1.63× the noise floor) by under-weighting bright samples.
        const double w = s.weight_at(i, band);
        const double w_eff = 1 / std::sqrt(1 / (w * w) + o.model_sigma * o.model_sigma);
        costs.data_scale.push_back(w_eff);
        costs.data.push_back(std::make_unique<internal::LogInterpCost>(m.n, m.a, nullptr, eps, 1.0, s.y_at(i, band), w_eff));
        costs.data_blocks.push_back(blocks_of(m, x));
    }
}

void add_regularisation_costs(const TableFitOptions& o, const Structure& st, const std::vector<double>& prior_log,
                              const std::vector<double>& smoothing_ref, double pull_scale, std::vector<double>& x,
                              BandCosts& costs) {
    // Smoothness of the departure from the prior, x − log prior (smooth_relative_to_prior, the
    // default): the prior's lobes have curvatures in u of 10²–10³ near the mirror direction that a
    // penalty on x itself flattens — and flattens harder the finer the grid resolves them, so on
    // real paints the finer presets fitted worse — while the departure (colour travel, layer
    // effects the prior cannot express) is smooth. The reference is held above the horizon
    // (prior_log_at_unknowns, held) so that the departure does not follow the prior's grazing spike.
    auto pl = [&](int k) { return smoothing_ref[size_t(k)]; };
    for (const Structure::Triple& t : st.second_differences)
        costs.add_other(std::make_unique<internal::SecondDifferenceCost>(t.weight, pl(t.a) - 2 * pl(t.b) + pl(t.c)),
                        {&x[size_t(t.a)], &x[size_t(t.b)], &x[size_t(t.c)]});
    for (const Structure::Pair& p : st.boundary_differences)
        costs.add_other(std::make_unique<internal::DifferenceCost>(p.weight, pl(p.b) - pl(p.a)),
                        {&x[size_t(p.a)], &x[size_t(p.b)]});
    const double inv_data = 1 / (o.prior_sigma_data * o.prior_sigma_data);
    const double inv_empty = pull_scale / (o.prior_sigma_empty * o.prior_sigma_empty);
    for (size_t k = 0; k < prior_log.size(); ++k) {
        const double inv_s2 = inv_data + (inv_empty - inv_data) / (1 + 4 * st.density[k]);
        costs.add_other(std::make_unique<internal::PriorCost>(std::sqrt(inv_s2 * st.cell_weight), prior_log[k]),
                        {&x[k]});
    }
    if (o.reciprocity_sigma > 0)
        for (const Merged& m : st.reciprocity)
            costs.add_other(
                std::make_unique<internal::LogInterpCost>(m.n, m.a, m.b, 0.0, 0.0, 0.0, std::sqrt(st.cell_weight) / o.reciprocity_sigma),
                blocks_of(m, x));
}

// Passes. Cauchy is done by iteratively re-weighted least squares: a plain least-squares
// solve first (it converges in a handful of Gauss–Newton steps; Ceres' Cauchy loss started
// from the prior, or even from a Huber solve, stalled at 20 iterations with 2–3× the
// held-out error — it treats every sample the table cannot yet follow as an outlier), then
// `irls_rounds` solves with each data residual scaled by sqrt(ρ'(r²)) = 1/sqrt(1 + (r/a)²)
// of its residual at the previous solution (a = loss_scale). With a = 5, a ×10 outlier at
// 2 % noise sits at |r| ≈ 2.3/0.02 ≈ 115 and its residual is scaled by 0.043, so it pulls
// like a 0.2 σ inlier; inliers (|r| ≲ 1.5) keep ≥ 95 %. The second round starts from a
// table the outliers no longer pull (one round left a 2.3 % median change in the outlier
// test, two 0.31 %). Huber uses Ceres' loss directly (convex: it converges from anywhere).
struct Pass {
    RobustLoss loss;
    int iterations;
    bool reweight;
};

std::vector<Pass> solve_passes(const TableFitOptions& o) {
    std::vector<Pass> passes;
    if (o.loss == RobustLoss::Cauchy) {
        passes.push_back({RobustLoss::None, o.max_iterations, false});
        for (int k = 0; k < o.irls_rounds; ++k) passes.push_back({RobustLoss::None, std::max(3, o.max_iterations / 2), true});
    } else {
        passes.push_back({o.loss, o.max_iterations, false});
    }
    return passes;
}

// Scales each data residual by 1/sqrt(1 + (r/a)²) of its residual at the current x.
void reweight_data_costs(BandCosts& costs, double loss_scale) {
    const double a2 = loss_scale * loss_scale;
    for (size_t i = 0; i < costs.data.size(); ++i) {
        internal::LogInterpCost& c = *costs.data[i];
        c.set_scale(costs.data_scale[i]);
        std::vector<const double*> px;
        for (double* b : costs.data_blocks[i]) px.push_back(b);
        double r = 0;
        if (!c.Evaluate(px.data(), &r, nullptr)) continue;
        c.set_scale(costs.data_scale[i] / std::sqrt(1 + r * r / a2));
    }
}

ceres::Solver::Options solver_options(const TableFitOptions& o, const Pass& pass, int ceres_threads) {
    ceres::Solver::Options so;
    so.minimizer_type = ceres::TRUST_REGION;
    so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    if (o.solver == TableLinearSolver::SparseCholesky) {
        so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
        so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
    } else {
        so.linear_solver_type = ceres::CGNR;
        so.preconditioner_type = ceres::JACOBI;
        so.max_linear_solver_iterations = o.max_linear_iterations;
    }
    so.max_num_iterations = pass.iterations;
    so.function_tolerance = o.function_tolerance;
    so.num_threads = std::max(1, ceres_threads);
    so.logging_type = ceres::SILENT;
    return so;
}

// One pass's problem over the shared cost objects, x bounded to f ∈ [kMinF, kMaxF].
void add_residual_blocks(ceres::Problem& problem, const BandCosts& costs, ceres::LossFunction* loss,
                         std::vector<double>& x) {
    for (size_t i = 0; i < costs.data.size(); ++i) problem.AddResidualBlock(costs.data[i].get(), loss, costs.data_blocks[i]);
    for (size_t i = 0; i < costs.other.size(); ++i)
        problem.AddResidualBlock(costs.other[i].get(), nullptr, costs.other_blocks[i]);
    const double lo = std::log(kMinF), hi = std::log(kMaxF);
    for (double& unknown : x) {
        problem.SetParameterLowerBound(&unknown, 0, lo);
        problem.SetParameterUpperBound(&unknown, 0, hi);
    }
}

// The passes of one band from x as it is; the report's iterations, costs and termination.
void run_passes(const TableFitOptions& o, BandCosts& costs, int ceres_threads, std::vector<double>& x,
                const ProgressCallback& progress, TableBandReport& rep) {
    const std::vector<Pass> passes = solve_passes(o);
    int total_iterations = 0;
    for (const Pass& p : passes) total_iterations += p.iterations;
    int iterations_before = 0;
    bool first = true;
    ceres::Solver::Summary summary;
    for (const Pass& pass : passes) {
        if (pass.reweight) reweight_data_costs(costs, o.loss_scale);
        ceres::Problem::Options po;
        po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
        po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
        po.disable_all_safety_checks = true;  // every block's unknowns are distinct by construction (Merged)
        ceres::Problem problem(po);
        std::unique_ptr<ceres::LossFunction> loss = internal::make_loss(pass.loss, o.loss_scale);
        add_residual_blocks(problem, costs, loss.get(), x);
        ceres::Solver::Options so = solver_options(o, pass, ceres_threads);
        ProgressCallback shifted;
        if (progress)
            shifted = [&](const Progress& p) { progress(Progress{p.stage, iterations_before + p.done, total_iterations}); };
        internal::ProgressIterationCallback cb(shifted, "fitting table band " + rep.band, total_iterations);
        so.callbacks.push_back(&cb);
        internal::quiet_ceres_logging();
        ceres::Solve(so, &problem, &summary);
        if (kLog.enabled(LogLevel::Debug)) kLog.debug(summary.FullReport());
        if (first) rep.initial_cost = summary.initial_cost;
        first = false;
        iterations_before += int(summary.iterations.size()) - 1;
        rep.residuals = problem.NumResidualBlocks();
        rep.parameters = problem.NumParameterBlocks();
    }
    rep.iterations = iterations_before;
    rep.final_cost = summary.final_cost;
    rep.termination = internal::termination_name(summary);
}

}  // namespace

namespace internal {

// x = log f at every unknown of `band`, from the prior.
TableBandReport solve_band(const FitSamples& s, const AnalyticPrior& prior, const TableFitOptions& o,
                           const Structure& st, int band, int ceres_threads, std::vector<double>& x,
                           const ProgressCallback& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    TableBandReport rep;
    rep.band = size_t(band) < o.band_names.size() ? o.band_names[size_t(band)] : "b" + std::to_string(band);
    const std::vector<double> prior_log = prior_log_at_unknowns(prior, st, band, false);
    x = prior_log;
    BandCosts costs;
    add_data_costs(s, o, st, band, x, costs);
    const std::vector<double> smoothing_ref =
        o.smooth_relative_to_prior ? prior_log_at_unknowns(prior, st, band, true) : std::vector<double>(prior_log.size(), 0.0);
    // The pull where there are no data scales with λ, so that the length over which the
    // departure from the prior decays beyond the data (≈ (λ/w)^¼ in cells, for a 4th-order
    // smoothness against a pull w) is the same whatever λ the search chose: with the pull fixed, a
    // λ chosen 27× larger would let the departure run on 27^¼ ≈ 2.3× further (docs/fitting.md).
    // Without smoothness nothing spreads the data and the pull is left as set.
    const double lambda = internal::effective_smoothness(o, s.size());
    const double pull_scale = lambda > 0 ? lambda / TableFitOptions{}.smoothness : 1.0;
    add_regularisation_costs(o, st, prior_log, smoothing_ref, pull_scale, x, costs);
    run_passes(o, costs, ceres_threads, x, progress, rep);
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    kLog.info(str("stage 2 band ", rep.band, ": ", rep.iterations, " iterations, cost ", rep.initial_cost, " -> ",
                  rep.final_cost, " (", rep.termination, "), ", rep.seconds, " s"));
    return rep;
}

}  // namespace internal

nlohmann::json TableBandReport::to_json() const {
    return {{"band", band},       {"iterations", iterations}, {"initial_cost", initial_cost},
            {"final_cost", final_cost}, {"termination", termination}, {"seconds", seconds},
            {"residuals", residuals}, {"unknowns", parameters}};
}

nlohmann::json TableFitReport::to_json() const {
    nlohmann::json b = nlohmann::json::array();
    for (const TableBandReport& r : bands) b.push_back(r.to_json());
    return {{"nodes", nodes}, {"unknowns_per_band", unknowns_per_band}, {"reciprocity_terms", reciprocity_terms},
            {"smoothness", smoothness}, {"smoothness_choice", smoothness_choice.to_json()},
            {"seconds", seconds}, {"bands", b}};
}

Result<std::vector<float>> fit_table_values(const FitSamples& s, const AnalyticPrior& prior, const TableFitOptions& o,
                                            TableFitReport* report) {
    const auto t0 = std::chrono::steady_clock::now();
    const TableGrid& g = o.grid;
    auto bad = [](const std::string& m) { return unexpected(ErrorCode::InvalidArgument, "table fit: " + m); };
    if (g.sigma.count < 3 || g.vartheta.count < 3 || g.phi.count < 3) return bad("each axis needs at least 3 nodes");
    if (g.node_count() > kMaxFitNodes)
        return bad("grid " + g.to_string() + " has more than 2^21 nodes per band; fit a smaller grid");
    if (prior.bands() != s.bands) return bad("the prior has " + std::to_string(prior.bands()) + " bands, the samples " +
                                             std::to_string(s.bands));
    if (!(o.smoothness >= 0) || !(o.prior_sigma_data > 0) || !(o.prior_sigma_empty > 0) || !(o.reciprocity_sigma >= 0))
        return bad("smoothness must be >= 0, prior sigmas > 0, reciprocity_sigma >= 0");
    if (!(o.smoothness_reference_samples >= 0)) return bad("smoothness_reference_samples must be >= 0");
    if (o.max_iterations < 1) return bad("max_iterations must be >= 1");

    std::mutex progress_mutex;
    ProgressCallback locked;
    if (o.progress)
        locked = [&](const Progress& p) {
            std::lock_guard<std::mutex> lock(progress_mutex);
            o.progress(p);
        };
    TableFitOptions searched = o;
    searched.progress = locked;
    const SmoothnessChoice choice = internal::choose_smoothness(s, prior, searched);
    TableFitOptions chosen = o;
    chosen.smoothness = o.smoothness * choice.factor;

    const Structure st = internal::build_structure(s, chosen);
    const int nb = s.bands;
    const int threads = std::max(1, o.threads);
    // Bands in parallel; leftover threads go to Ceres within a band. Up to threads + 1 bands run
    // at once (3 RGB bands on 2 cores): the OS shares the cores among them, so the wall time is
    // the total work / cores instead of two bands back to back on one core.
    const int parallel_bands = nb <= threads + 1 ? nb : threads;
    const int ceres_threads = std::max(1, threads / parallel_bands);
    std::vector<std::vector<double>> x(static_cast<size_t>(nb));
    std::vector<TableBandReport> reps(static_cast<size_t>(nb));
    // Plain threads pulling band indices, not a TBB arena: TBB caps its workers at the hardware
    // concurrency and would run the third RGB band after the other two.
    std::atomic<int> next_band{0};
    auto worker = [&] {
        for (int b = next_band++; b < nb; b = next_band++)
            reps[size_t(b)] = internal::solve_band(s, prior, chosen, st, b, ceres_threads, x[size_t(b)], locked);
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < parallel_bands; ++t) pool.emplace_back(worker);
    worker();
    for (std::thread& t : pool) t.join();

    std::vector<float> values(size_t(g.node_count()) * size_t(nb));
    for (int64_t n = 0; n < g.node_count(); ++n) {
        const int k = st.unknowns.of_node[size_t(n)];
        for (int b = 0; b < nb; ++b) {
            const double v = std::exp(x[size_t(b)][size_t(k)]);
            values[size_t(n) * size_t(nb) + size_t(b)] = float(std::clamp(v, kMinF, kMaxF));
        }
    }
    if (report) {
        report->bands = reps;
        report->nodes = g.node_count();
        report->unknowns_per_band = int64_t(st.unknowns.rep_node.size());
        report->reciprocity_terms = int64_t(st.reciprocity.size());
        report->smoothness = internal::effective_smoothness(chosen, s.size());
        report->smoothness_choice = choice;
        report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    return values;
}

}  // namespace brdfkit
