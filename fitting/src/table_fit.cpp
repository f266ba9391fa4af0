// table_fit.cpp — stage 2: log f per node and band with Ceres (table_fit.h).
#include <brdfkit/fitting/table_fit.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/fitting/table_metrics.h>

#include "ceres_util.h"
#include "table_fit_costs.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <unordered_set>

namespace brdfkit {
namespace {

constexpr Logger kLog("fitting");
constexpr double kMinF = 1e-9, kMaxF = 1e7;
constexpr int64_t kMaxFitNodes = int64_t(1) << 21;  // unknowns per band (keys of the dedupe set)

// Node → unknown: nodes on σ = 0 and on ϑ = 0 share one unknown across φ (docs/design.md: an
// isotropic f cannot depend on φ there). Representative node: the one with iφ = 0.
struct Unknowns {
    std::vector<int> of_node;          // unknown index per node
    std::vector<int64_t> rep_node;     // representative node per unknown
};

Unknowns tie_nodes(const TableGrid& g) {
    Unknowns u;
    u.of_node.assign(size_t(g.node_count()), -1);
    for (int is = 0; is < g.sigma.count; ++is)
        for (int iv = 0; iv < g.vartheta.count; ++iv)
            for (int ip = 0; ip < g.phi.count; ++ip) {
                const int64_t n = g.node_id(is, iv, ip);
                const int64_t rep = (is == 0 || iv == 0) ? g.node_id(is, iv, 0) : n;
                if (u.of_node[size_t(rep)] < 0) {
                    u.of_node[size_t(rep)] = int(u.rep_node.size());
                    u.rep_node.push_back(rep);
                }
                u.of_node[size_t(n)] = u.of_node[size_t(rep)];
            }
    return u;
}

SpecularCoordsd node_coords(const TableGrid& g, int64_t n) {
    const int ip = int(n % g.phi.count);
    const int iv = int((n / g.phi.count) % g.vartheta.count);
    const int is = int(n / (int64_t(g.phi.count) * g.vartheta.count));
    return {g.sigma.node(is), g.vartheta.node(iv), g.phi.node(ip)};
}

// Distinct unknowns of a set of weighted nodes, their weights summed.
struct Merged {
    int n = 0;
    int id[internal::LogInterpCost::kMaxBlocks];
    double a[internal::LogInterpCost::kMaxBlocks], b[internal::LogInterpCost::kMaxBlocks];
    void add(int unknown, double wa, double wb) {
        for (int k = 0; k < n; ++k)
            if (id[k] == unknown) {
                a[k] += wa;
                b[k] += wb;
                return;
            }
        BRDFKIT_CHECK(n < internal::LogInterpCost::kMaxBlocks);
        id[n] = unknown;
        a[n] = wa;
        b[n] = wb;
        ++n;
    }
};

// What every band shares: the tied unknowns, the corners of every sample, the data density, the
// smoothness stencils and the reciprocity pairs — built once.
struct Structure {
    Unknowns unknowns;
    std::vector<Merged> sample_corners;  // per training sample
    std::vector<double> density;         // per unknown: Σ of the samples' interpolation weights
    struct Triple { int a, b, c; double weight; };
    std::vector<Triple> second_differences;
    struct Pair { int a, b; double weight; };
    std::vector<Pair> boundary_differences;
    std::vector<Merged> reciprocity;     // a: the node, b: its reciprocal's corners
    std::vector<SpecularCoordsd> unknown_coords;
};

// λ after the sparse-data scaling of TableFitOptions::smoothness_reference_samples.
double effective_smoothness(const TableFitOptions& o, size_t samples) {
    if (!(o.smoothness_reference_samples > 0)) return o.smoothness;
    return o.smoothness * std::min(1.0, double(samples) / o.smoothness_reference_samples);
}

Structure build_structure(const FitSamples& s, const TableFitOptions& o) {
    const TableGrid& g = o.grid;
    Structure st;
    st.unknowns = tie_nodes(g);
    const size_t nu = st.unknowns.rep_node.size();
    st.density.assign(nu, 0.0);
    st.unknown_coords.resize(nu);
    for (size_t k = 0; k < nu; ++k) st.unknown_coords[k] = node_coords(g, st.unknowns.rep_node[k]);

    st.sample_corners.resize(s.size());
    std::vector<double> own(nu, 0.0);
    for (size_t i = 0; i < s.size(); ++i) {
        const TableCorners c = g.corners(s.coords[i]);
        Merged m;
        for (int k = 0; k < 8; ++k) {
            if (c.weight[size_t(k)] == 0) continue;
            const int id = st.unknowns.of_node[size_t(c.node[size_t(k)])];
            m.add(id, c.weight[size_t(k)], 0);
            own[size_t(id)] += c.weight[size_t(k)];
        }
        st.sample_corners[i] = m;
    }
    // "Has data" judged over the node's neighbourhood (±1 node on every axis, reflecting at φ's
    // ends, clamped elsewhere), not the node alone: with more nodes than samples (the accurate
    // grid) most nodes between the samples of a plan carry no interpolation weight of their own,
    // yet the smoothness term ties them to samples one cell away; pulling them to the prior
    // there put the prior's missing colour travel back between the samples.
    for (size_t k = 0; k < nu; ++k) {
        const int64_t rep = st.unknowns.rep_node[k];
        const int ip = int(rep % g.phi.count), iv = int((rep / g.phi.count) % g.vartheta.count),
                  is = int(rep / (int64_t(g.phi.count) * g.vartheta.count));
        double d = 0;
        for (int ds = -1; ds <= 1; ++ds)
            for (int dv = -1; dv <= 1; ++dv)
                for (int dp = -1; dp <= 1; ++dp) {
                    const int js = std::clamp(is + ds, 0, g.sigma.count - 1);
                    const int jv = std::clamp(iv + dv, 0, g.vartheta.count - 1);
                    int jp = ip + dp;
                    if (jp < 0) jp = 1;
                    if (jp > g.phi.count - 1) jp = g.phi.count - 2;
                    d += own[size_t(st.unknowns.of_node[size_t(g.node_id(js, jv, jp))])];
                }
        st.density[k] = d;
    }

    // Second differences in u along each axis, deduplicated in unknown space (tied rows would
    // otherwise repeat the same stencil Nφ times).
    const int n[3] = {g.sigma.count, g.vartheta.count, g.phi.count};
    const double du[3] = {1.0 / (n[0] - 1), 1.0 / (n[1] - 1), 1.0 / (n[2] - 1)};
    const double cell = du[0] * du[1] * du[2];
    std::unordered_set<uint64_t> seen;
    auto key = [](int a, int b, int c) { return (uint64_t(a) << 42) | (uint64_t(b) << 21) | uint64_t(c); };
    for (int axis = 0; axis < 3; ++axis) {
        const double lambda = effective_smoothness(o, s.size()) * o.smoothness_axis[axis];
        if (!(lambda > 0)) continue;
        const double w = std::sqrt(lambda * cell) / (du[axis] * du[axis]);
        for (int is = 0; is < n[0]; ++is)
            for (int iv = 0; iv < n[1]; ++iv)
                for (int ip = 0; ip < n[2]; ++ip) {
                    int idx[3] = {is, iv, ip};
                    auto unknown_at = [&](int offset) {
                        int j[3] = {idx[0], idx[1], idx[2]};
                        j[axis] += offset;
                        return st.unknowns.of_node[size_t(g.node_id(j[0], j[1], j[2]))];
                    };
                    const int i = idx[axis];
                    if (i > 0 && i < n[axis] - 1) {
                        const int a = unknown_at(-1), b = unknown_at(0), c = unknown_at(1);
                        if (a == b || b == c || a == c) continue;
                        if (!seen.insert(key(a, b, c)).second) continue;
                        st.second_differences.push_back({a, b, c, w});
                    } else if (axis == 2) {
                        // Reflecting ends of φ: the ghost node mirrors the neighbour, so the
                        // second difference is 2(x₁ − x₀); half-cell weight at the boundary.
                        const int a = unknown_at(0), b = unknown_at(i == 0 ? 1 : -1);
                        if (a == b) continue;
                        if (!seen.insert(key(a, b, a)).second) continue;
                        st.boundary_differences.push_back({a, b, 2 * w * std::sqrt(0.5)});
                    }
                }
    }

    if (o.reciprocity_sigma > 0) {
        const double cos_max = std::cos(85 * kPi / 180);
        for (size_t k = 0; k < nu; ++k) {
            const SpecularCoordsd c = st.unknown_coords[k];
            if (c.vartheta <= 0) continue;
            const DirectionPair<double> d = from_specular(c);
            if (d.wo.z < cos_max || d.wi.z < cos_max) continue;
            SpecularCoordsd rc = to_specular(d.wo, d.wi);
            const TableCorners cr = g.corners(rc);
            Merged m;
            m.add(int(k), 1, 0);
            for (int j = 0; j < 8; ++j)
                if (cr.weight[size_t(j)] > 0) m.add(st.unknowns.of_node[size_t(cr.node[size_t(j)])], 0, cr.weight[size_t(j)]);
            if (m.n < 2) continue;  // the reciprocal geometry is the node itself
            st.reciprocity.push_back(m);
        }
    }
    return st;
}

TableBandReport solve_band(const FitSamples& s, const AnalyticPrior& prior, const TableFitOptions& o,
                           const Structure& st, int band, int ceres_threads, std::vector<double>& x,
                           const ProgressCallback& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    const size_t nu = st.unknowns.rep_node.size();
    const double eps = s.eps[size_t(band)];
    const double lo = std::log(kMinF), hi = std::log(kMaxF);
    TableBandReport rep;
    rep.band = size_t(band) < o.band_names.size() ? o.band_names[size_t(band)] : "b" + std::to_string(band);

    // Prior at every unknown, and the starting point.
    std::vector<double> prior_log(nu);
    std::vector<double> pv(size_t(prior.bands()));
    x.assign(nu, 0.0);
    for (size_t k = 0; k < nu; ++k) {
        prior.eval(st.unknown_coords[k], std::span<double>(pv));
        prior_log[k] = std::clamp(std::log(std::max(pv[size_t(band)], kMinF)), lo, hi);
        x[k] = prior_log[k];
    }

    // Cost objects are built once and shared by every pass (the problems do not own them).
    std::vector<std::unique_ptr<internal::LogInterpCost>> data_costs;
    std::vector<std::unique_ptr<ceres::CostFunction>> other_costs;
    std::vector<std::vector<double*>> data_blocks, other_blocks;
    std::vector<double> data_scale;  // each data residual's 1/σ_eff before any re-weighting
    data_costs.reserve(s.size());
    for (size_t i = 0; i < s.size(); ++i) {
        const Merged& m = st.sample_corners[i];
        // σ_eff² = σ_y² + model_sigma²: optionally no sample is trusted beyond what a trilinear
        // table on this grid can represent. Off by default: 0.02 raised the held-out error of the
        // pearl-colorshift fit (1.49 → 1.63× the noise floor) by under-weighting bright samples.
        const double w = s.weight_at(i, band);
        const double w_eff = 1 / std::sqrt(1 / (w * w) + o.model_sigma * o.model_sigma);
        data_scale.push_back(w_eff);
        data_costs.push_back(std::make_unique<internal::LogInterpCost>(m.n, m.a, nullptr, eps, 1.0, s.y_at(i, band), w_eff));
        std::vector<double*> b;
        for (int k = 0; k < m.n; ++k) b.push_back(&x[size_t(m.id[k])]);
        data_blocks.push_back(std::move(b));
    }
    auto add_other = [&](std::unique_ptr<ceres::CostFunction> c, std::vector<double*> b) {
        other_costs.push_back(std::move(c));
        other_blocks.push_back(std::move(b));
    };
    // Smoothness of the departure from the prior (x − log prior) when asked: the prior's lobes
    // have curvatures in u of 10²–10³ near the mirror direction that a penalty on x itself would
    // flatten, while the departure (colour travel, layer effects the prior cannot express) is
    // smooth. Off by default: where the prior is poor (grazing incidence, σ beyond the data) the
    // departure extrapolates linearly and the table's albedo grows past 1 (measured, docs/fitting.md).
    const double rel = o.smooth_relative_to_prior ? 1.0 : 0.0;
    auto pl = [&](int k) { return rel * prior_log[size_t(k)]; };
    for (const Structure::Triple& t : st.second_differences)
        add_other(std::make_unique<internal::SecondDifferenceCost>(t.weight, pl(t.a) - 2 * pl(t.b) + pl(t.c)),
                  {&x[size_t(t.a)], &x[size_t(t.b)], &x[size_t(t.c)]});
    for (const Structure::Pair& p : st.boundary_differences)
        add_other(std::make_unique<internal::DifferenceCost>(p.weight, pl(p.b) - pl(p.a)), {&x[size_t(p.a)], &x[size_t(p.b)]});
    const double inv_data = 1 / (o.prior_sigma_data * o.prior_sigma_data);
    const double inv_empty = 1 / (o.prior_sigma_empty * o.prior_sigma_empty);
    for (size_t k = 0; k < nu; ++k) {
        const double inv_s2 = inv_data + (inv_empty - inv_data) / (1 + 4 * st.density[k]);
        add_other(std::make_unique<internal::PriorCost>(std::sqrt(inv_s2), prior_log[k]), {&x[k]});
    }
    if (o.reciprocity_sigma > 0)
        for (const Merged& m : st.reciprocity) {
            std::vector<double*> b;
            for (int k = 0; k < m.n; ++k) b.push_back(&x[size_t(m.id[k])]);
            add_other(std::make_unique<internal::LogInterpCost>(m.n, m.a, m.b, 0.0, 0.0, 0.0, 1 / o.reciprocity_sigma), b);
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
    struct Pass { RobustLoss loss; int iterations; bool reweight; };
    std::vector<Pass> passes;
    if (o.loss == RobustLoss::Cauchy) {
        passes.push_back({RobustLoss::None, o.max_iterations, false});
        for (int k = 0; k < o.irls_rounds; ++k) passes.push_back({RobustLoss::None, std::max(3, o.max_iterations / 2), true});
    } else {
        passes.push_back({o.loss, o.max_iterations, false});
    }
    int total_iterations = 0;
    for (const Pass& p : passes) total_iterations += p.iterations;
    int iterations_before = 0;
    bool first = true;
    ceres::Solver::Summary summary;
    for (const Pass& pass : passes) {
        if (pass.reweight) {
            const double a2 = o.loss_scale * o.loss_scale;
            for (size_t i = 0; i < data_costs.size(); ++i) {
                internal::LogInterpCost& c = *data_costs[i];
                c.set_scale(data_scale[i]);
                std::vector<const double*> px;
                for (double* b : data_blocks[i]) px.push_back(b);
                double r = 0;
                if (!c.Evaluate(px.data(), &r, nullptr)) continue;
                c.set_scale(data_scale[i] / std::sqrt(1 + r * r / a2));
            }
        }
        ceres::Problem::Options po;
        po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
        po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
        po.disable_all_safety_checks = true;  // every block's unknowns are distinct by construction (Merged)
        ceres::Problem problem(po);
        std::unique_ptr<ceres::LossFunction> loss = internal::make_loss(pass.loss, o.loss_scale);
        for (size_t i = 0; i < data_costs.size(); ++i) problem.AddResidualBlock(data_costs[i].get(), loss.get(), data_blocks[i]);
        for (size_t i = 0; i < other_costs.size(); ++i) problem.AddResidualBlock(other_costs[i].get(), nullptr, other_blocks[i]);
        for (size_t k = 0; k < nu; ++k) {
            problem.SetParameterLowerBound(&x[k], 0, lo);
            problem.SetParameterUpperBound(&x[k], 0, hi);
        }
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
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    kLog.info(str("stage 2 band ", rep.band, ": ", rep.iterations, " iterations, cost ", rep.initial_cost, " -> ",
                  rep.final_cost, " (", rep.termination, "), ", rep.seconds, " s"));
    return rep;
}

}  // namespace

nlohmann::json TableBandReport::to_json() const {
    return {{"band", band},       {"iterations", iterations}, {"initial_cost", initial_cost},
            {"final_cost", final_cost}, {"termination", termination}, {"seconds", seconds},
            {"residuals", residuals}, {"unknowns", parameters}};
}

nlohmann::json TableFitReport::to_json() const {
    nlohmann::json b = nlohmann::json::array();
    for (const TableBandReport& r : bands) b.push_back(r.to_json());
    return {{"nodes", nodes}, {"unknowns_per_band", unknowns_per_band}, {"reciprocity_terms", reciprocity_terms},
            {"smoothness", smoothness},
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

    const Structure st = build_structure(s, o);
    const int nb = s.bands;
    const int threads = std::max(1, o.threads);
    // Bands in parallel; leftover threads go to Ceres within a band. Up to threads + 1 bands run
    // at once (3 RGB bands on 2 cores): the OS shares the cores among them, so the wall time is
    // the total work / cores instead of two bands back to back on one core.
    const int parallel_bands = nb <= threads + 1 ? nb : threads;
    const int ceres_threads = std::max(1, threads / parallel_bands);
    std::mutex progress_mutex;
    ProgressCallback locked;
    if (o.progress)
        locked = [&](const Progress& p) {
            std::lock_guard<std::mutex> lock(progress_mutex);
            o.progress(p);
        };
    std::vector<std::vector<double>> x(static_cast<size_t>(nb));
    std::vector<TableBandReport> reps(static_cast<size_t>(nb));
    // Plain threads pulling band indices, not a TBB arena: TBB caps its workers at the hardware
    // concurrency and would run the third RGB band after the other two.
    std::atomic<int> next_band{0};
    auto worker = [&] {
        for (int b = next_band++; b < nb; b = next_band++)
            reps[size_t(b)] = solve_band(s, prior, o, st, b, ceres_threads, x[size_t(b)], locked);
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
        report->smoothness = effective_smoothness(o, s.size());
        report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    return values;
}

}  // namespace brdfkit
