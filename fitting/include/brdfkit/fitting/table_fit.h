// table_fit.h — stage 2 of the fit (docs/fitting.md): the table itself.
//
// Unknowns: x = log f at every node of a data_formats TableGrid, per band; bands are independent
// problems, solved in parallel (TBB), each with Ceres (Levenberg–Marquardt). Residuals:
//  * data: w·(log(Σ_k w_k e^{x_k} + ε_b) − y) for each training sample — the prediction is the
//    table's own trilinear interpolation of f (TableGrid::corners, the weights of
//    BrdfTable::eval), so the fitted nodes are right for the table that is written, not for some
//    other interpolant; under the robust loss. The Jacobian is written by hand (the number of distinct nodes varies
//    where nodes are tied) and checked against numeric differentiation with ceres::GradientChecker.
//  * smoothness: second differences of x along each axis in the axis's warped variable u (node
//    spacing 1/(n−1); ϑ = π u²), scaled so that the sum approximates λ·∫ (∂²x/∂u²)² du over the
//    unit cube: weight sqrt(λ·ΔuσΔuϑΔuφ)/Δu². The same λ therefore means the same continuous
//    regulariser on every grid size. Why u and not the angle: the square warp is chosen so that
//    clearcoat lobes are smooth in u; a penalty on ∂²/∂ϑ² would flatten the 1°-wide peak the
//    warp exists to resolve. At φ = 0 and φ = π the mirror symmetry f(φ) = f(−φ) gives ∂x/∂φ = 0,
//    used as a reflecting boundary (ghost node x₋₁ = x₁).
//  * prior: (x − log prior)/s_n, with s_n = prior_sigma_data where a node's neighbourhood carries
//    data (d_n, the samples' interpolation weight summed over the node and its 26 neighbours,
//    ≥ 1) rising smoothly to prior_sigma_empty where it carries none:
//    1/s_n² = 1/s_data² + (1/s_empty² − 1/s_data²)/(1 + 4 d_n).
//  * singular lines: on σ = 0 and on ϑ = 0 all φ nodes share one unknown, so the table is
//    exactly constant in φ there.
//  * reciprocity (optional, reciprocity_sigma > 0): for each node inside the domain with ϑ > 0 and
//    θo ≤ 85°, (x_node − log f_table(reciprocal geometry))/reciprocity_sigma, the reciprocal
//    geometry being (ωo, ωi) mapped back to (σ', ϑ, φ').
// Linear solver: SPARSE_NORMAL_CHOLESKY (SuiteSparse) or CGNR with a Jacobi preconditioner;
// never a dense one. Values are bounded to f ∈ [1e-9, 1e7] 1/sr (x bounds), so the table has no
// negative, NaN or infinite values by construction.
#pragma once
#include <brdfkit/core/progress.h>
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/fitting/analytic_fit.h>
#include <brdfkit/fitting/fit_samples.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace brdfkit {

enum class TableLinearSolver { SparseCholesky, Cgnr };

// The smoothness chosen by the data (docs/fitting.md, "Regularisation chosen by the data"):
// K-fold cross-validation on the training samples. For each factor, one band is fitted K times
// with λ·factor on K − 1 folds and scored on the fold left out by a robust mean relative error
// (mean of log(1 + (Δlog f / 0.1)²) over its values above 3 ε: what the fit report judges a
// table by); the factor with the lowest score, refined by a parabola in log factor, multiplies λ
// for the real fit. Why cross-validation and not a fixed λ per preset: on real paints a fixed λ made
// the finer presets fit worse, and the right amount depends on the sample count, their spread
// and their noise, which only the data know.
struct SmoothnessSearch {
    int folds = 0;                                        // < 2: no search, λ as given
    std::vector<double> factors = {1.0 / 9, 1.0 / 3, 1, 3, 9};  // candidate multipliers of λ
    size_t max_samples = 3000;   // at most this many training samples (a seeded subset) take part
    // Each fold's fit is cheaper than the real one (a score, not a table): at most this many
    // Levenberg–Marquardt iterations per pass and CG iterations per step, one re-weighting round.
    int max_iterations = 6;
    int max_linear_iterations = 80;
    // A best score at an end of `factors` extends them outward (×1/3 or ×3 per step, the
    // outermost ratio) up to this many times.
    int max_extensions = 3;
    uint64_t seed = 1;           // the folds' shuffle
    int band = -1;               // the band searched; -1: the middle one (g of RGB, Y of XYZ)
};

struct SmoothnessChoice {
    bool searched = false;
    std::string reason;                  // why there was no search, when there was none
    int band = 0, folds = 0;
    size_t samples = 0;                  // training samples that took part
    std::vector<double> factors, costs;  // each factor's cross-validated cost
    double factor = 1;                   // the multiplier of λ chosen
    double seconds = 0;
    nlohmann::json to_json() const;
};

struct TableFitOptions {
    TableGrid grid = table_grid_preset_balanced();
    // Smoothness λ and its multipliers for σ, ϑ, φ. Measured on the pearl-colorshift plan of
    // docs/fitting.md: λ = 1 on every axis held the clearcoat peak down (the log of a lobe has
    // curvatures of 10²–10³ in u near ϑ = 0) and left 3.5× the noise floor; ϑ needs ~15× less
    // than σ and φ, which carry the information between the samples of a measurement plan.
    double smoothness = 3.0;                      // λ
    double smoothness_axis[3] = {3.0, 0.2, 3.0};  // multipliers of λ for σ, ϑ, φ
    // Sparse data: below this many training samples λ is scaled by N/smoothness_reference_samples
    // (0 disables), so the smoothness weighs the same per sample as at the ~10⁴ samples λ was
    // tuned on. Why: the data term grows with N and the smoothness does not, so a fixed λ smooths
    // a sparse set much harder. Measured (docs/fitting.md, "Sparse data"): pearl-colorshift,
    // 1000 random samples, held-out ratio 2.79 → 1.64 (fast), 3.01 → 2.32 (balanced); 5000:
    // 1.43 → 1.30, 1.41 → 1.31; the 1439-sample Cornell Mystique: held-out relative error
    // median 20 % → 12 % (fast), the hue path ΔE00 14.4 → 9.7 at σ = 40°.
    double smoothness_reference_samples = 10000;
    // Pull toward the prior: s where a node's neighbourhood carries no data, rising to
    // prior_sigma_data (≈ no pull) where it does. A pull of 3 log units at data nodes (the old
    // default) still dragged low-signal grazing regions toward a prior that is off there by
    // e-folds: 92 of 147 units of held-out squared error came from ϑ > 88° (docs/fitting.md).
    // s is the pull at λ = 3; its weight 1/s² scales with the λ in use (after the sparse-data
    // scaling and the search's factor), so the departure decays beyond the data over the same
    // angle whatever λ is chosen.
    double prior_sigma_empty = 1.0;
    double prior_sigma_data = 30.0;
    double reciprocity_sigma = 0.5;               // log units; 0 disables the reciprocity term
    RobustLoss loss = RobustLoss::Cauchy;
    // In σ_y units. Wider than stage 1's 2: a trilinear table misses the data near the mirror
    // peak by 2–4 σ systematically, and rejecting those samples costs accuracy (pearl-colorshift,
    // balanced: held-out 1.51× the noise floor at 2, 1.43× at 4, 1.41× at 5; the α = 0.005
    // clearcoat loses 2.4 % of its energy at σ = 50° at 4, 1.95 % at 5), while a ×10 outlier,
    // ~100 σ away, keeps only an influence ψ(r) = r/(1 + r²/a²) ≈ a²/r (outlier test, fast:
    // 0.31 % median table change at 5 with two IRLS rounds, 2.3 % with one).
    double loss_scale = 5;
    int irls_rounds = 2;                          // Cauchy: re-weighted solves after the plain one
                                                  // (one left 1.8 % of the outliers' pull)
    // Smoothness on x − log prior instead of x: the table departs smoothly from the prior's
    // shape between the samples instead of flattening its lobes (docs/fitting.md, "Smoothing the
    // departure from the prior"). Measured, 2 of 10 folds: garnet red balanced held-out median
    // 2.12 → 1.70 %; a 479-position simulated capture, fast: held-out log-RMSE 0.142 → 0.061.
    bool smooth_relative_to_prior = true;
    double model_sigma = 0;                       // log units, added in quadrature to every σ_y
    int max_iterations = 20;                      // Levenberg–Marquardt iterations per band
    TableLinearSolver solver = TableLinearSolver::Cgnr;
    int max_linear_iterations = 300;              // CGNR only
    double function_tolerance = 1e-6;
    int threads = 2;
    ProgressCallback progress;                    // per solver iteration; called under a lock
    std::vector<std::string> band_names;          // for progress and the report; default b0, b1, ...
    SmoothnessSearch smoothness_search;           // off unless folds ≥ 2 (the presets turn it on)
};

struct TableBandReport {
    std::string band;
    int iterations = 0;
    double initial_cost = 0, final_cost = 0;
    std::string termination;
    double seconds = 0;
    int64_t residuals = 0, parameters = 0;
    nlohmann::json to_json() const;
};

struct TableFitReport {
    std::vector<TableBandReport> bands;
    int64_t nodes = 0, unknowns_per_band = 0;
    int64_t reciprocity_terms = 0;
    double smoothness = 0;  // the λ used (after the sparse-data scaling and the search's factor)
    SmoothnessChoice smoothness_choice;
    double seconds = 0;
    nlohmann::json to_json() const;
};

// Node values (1/sr) in BrdfTable order [σ][ϑ][φ][band], ready for BrdfTable::create.
// Errors: InvalidArgument (options out of range, prior/sample band counts disagree, a grid
// beyond data_formats' caps).
[[nodiscard]] Result<std::vector<float>> fit_table_values(const FitSamples& train, const AnalyticPrior& prior,
                                                          const TableFitOptions& options,
                                                          TableFitReport* report = nullptr);

namespace internal {
// For tests: runs ceres::GradientChecker on the hand-written stage-2 residuals (data and
// reciprocity terms with 1–9 unknowns, second and first differences, prior) at `trials` random
// points; false with the checker's log in `log` on the first mismatch beyond `tolerance`.
bool gradient_check_table_costs(int trials, uint64_t seed, double tolerance, std::string* log);
}  // namespace internal

}  // namespace brdfkit
