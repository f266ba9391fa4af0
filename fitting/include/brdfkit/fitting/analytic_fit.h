// analytic_fit.h — stage 1 of the fit (docs/fitting.md): a small analytic model fitted to the samples
// with Ceres, the prior that stage 2's table is pulled toward where data are absent.
//
// Model, per band b (f in 1/sr, no cosine):
//   f_b(ωi, ωo) = kd_b/π + Σ_j ks_jb · F(ωi·h; η_j) · D(h; α_j) · V(ωi, ωo; α_j),  h = (ωi+ωo)/|ωi+ωo|
// with core's GGX D and height-correlated Smith V (analytic_brdf.h), and F either the exact
// unpolarised dielectric Fresnel (default) or Schlick's approximation with the same F(0). The
// lobe shapes (α_j, η_j) are shared by all bands; kd_b and ks_jb carry colour. k = 1..3 lobes,
// chosen by the error on a validation split of the training samples (not the held-out set).
//
// Residuals: w·(log(f_model + ε_b) − y) as fit_samples.h defines them, under the chosen robust
// loss. Bounds (Ceres parameter bounds): kd ∈ [0, 1] (an albedo), ks ∈ [0, 200] (ks·F is the lobe's
// reflectance scale; 1/F(0) ≈ 25 turns a dielectric Fresnel into a near-white metal), α ∈ [1e-4, 1]
// (core's kMinGgxAlpha..kMaxGgxAlpha), η ∈ [1.01, 10]. Derivatives by Ceres' AutoDiffCostFunction.
#pragma once
#include <brdfkit/core/coords.h>
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/fitting/fit_samples.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace brdfkit {

enum class FresnelModel { Dielectric, Schlick };

struct AnalyticLobe {
    double alpha = 0.1;          // GGX α
    double eta = 1.5;            // relative index of the Fresnel term
    std::vector<double> weight;  // ks per band
};

struct AnalyticPrior {
    FresnelModel fresnel = FresnelModel::Dielectric;
    std::vector<double> diffuse;  // kd per band (albedo of the Lambert term)
    std::vector<AnalyticLobe> lobes;

    int bands() const { return int(diffuse.size()); }
    // f of every band (1/sr) into `out`. Directions must be unit vectors; a cosine below 1e-4 is
    // evaluated as 1e-4, so the prior extends smoothly (and finitely) to and past the horizon —
    // stage 2 asks it for values at table nodes outside the reflection domain.
    void eval(const Vec3d& wi, const Vec3d& wo, std::span<double> out) const;
    // The same at (σ, ϑ, φ) (φi = 0).
    void eval(const SpecularCoordsd& c, std::span<double> out) const;
    nlohmann::json to_json() const;
    std::string to_string() const;
};

struct AnalyticFitOptions {
    int min_lobes = 1, max_lobes = 3;  // 1 ≤ min ≤ max ≤ 3
    FresnelModel fresnel = FresnelModel::Dielectric;
    RobustLoss loss = RobustLoss::Cauchy;
    double loss_scale = 2;             // in units of σ_y
    int max_iterations = 50;           // per Ceres solve
    double validation_fraction = 0.2;  // of the training samples, for choosing k; (0, 0.5]
    uint64_t seed = 1;                 // validation split
    int threads = 2;
    size_t max_samples = 4000;         // larger sets are subsampled (deterministically) for stage 1:
                                       // a dozen parameters are fixed long before that
};

struct AnalyticFitReport {
    int lobes = 0;                          // the chosen k
    std::vector<double> validation_log_rmse;  // per k tried (index k − min_lobes), pooled over bands
    double final_cost = 0;                  // Ceres cost of the final solve
    int iterations = 0;                     // summed over every solve
    std::string termination;                // of the final solve
    double seconds = 0;

    nlohmann::json to_json() const;
};

// Errors: InvalidArgument (options out of range, fewer than 10 samples, no bands).
[[nodiscard]] Result<AnalyticPrior> fit_analytic_prior(const FitSamples& samples,
                                                       const AnalyticFitOptions& options,
                                                       AnalyticFitReport* report = nullptr);

}  // namespace brdfkit
