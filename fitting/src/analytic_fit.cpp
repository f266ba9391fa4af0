// analytic_fit.cpp — stage 1: Lambert + k GGX lobes with Fresnel, fitted in log space with Ceres
// (analytic_fit.h).
#include <brdfkit/fitting/analytic_fit.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/statistics.h>

#include "ceres_util.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <sstream>

namespace brdfkit {
namespace {

constexpr Logger kLog("fitting");
constexpr double kMinCos = 1e-4;
constexpr double kMinAlpha = 1e-4, kMaxAlpha = 1.0;
constexpr double kMinEta = 1.01, kMaxEta = 10.0;
constexpr double kMaxKs = 200.0;

// The per-sample geometry the model needs; fixed during the fit, so computed once in double.
struct LobeGeometry {
    double cos_i = 1, cos_o = 1;   // n·ωi, n·ωo, clamped to ≥ kMinCos
    double cos2_h = 1, sin2_h = 0; // of the half vector's angle from n
    double cos_d = 1;              // ωi·h, the Fresnel angle
};

LobeGeometry lobe_geometry(const Vec3d& wi, const Vec3d& wo) {
    LobeGeometry g;
    g.cos_i = std::max(wi.z, kMinCos);
    g.cos_o = std::max(wo.z, kMinCos);
    Vec3d sum = wi + wo;
    const double len = length(sum);
    const Vec3d h = len > 0 ? sum / len : Vec3d{0, 0, 1};
    // Below the horizon (stage 2's extrapolation nodes) the half vector can tip under the
    // surface; mirror it up, which keeps D finite and continuous across the horizon.
    g.cos2_h = h.z * h.z;
    g.sin2_h = h.x * h.x + h.y * h.y;
    g.cos_d = std::clamp(std::abs(dot(wi, h)), 0.0, 1.0);
    return g;
}

// Templated copies of core's ggx_distribution / ggx_visibility / fresnel_dielectric (which are
// double-only): Ceres differentiates these on Jets. tests/fitting/analytic_fit_test.cpp checks
// them against core's to 1e-12.
template <typename T>
T ggx_d(const T& alpha, const LobeGeometry& g) {
    const T a2 = alpha * alpha;
    const T d = a2 * g.cos2_h + g.sin2_h;
    return a2 / (kPi * d * d);
}

template <typename T>
T ggx_v(const T& alpha, const LobeGeometry& g) {
    using std::sqrt;
    const T a2 = alpha * alpha;
    return 0.5 / (g.cos_o * sqrt(a2 + (1.0 - a2) * (g.cos_i * g.cos_i)) +
                  g.cos_i * sqrt(a2 + (1.0 - a2) * (g.cos_o * g.cos_o)));
}

template <typename T>
T fresnel_term(const T& eta, double c, FresnelModel model) {
    using std::sqrt;
    if (model == FresnelModel::Schlick) {
        const T r = (eta - 1.0) / (eta + 1.0);
        const T f0 = r * r;
        const double m = 1 - c;
        return f0 + (1.0 - f0) * (m * m * m * m * m);
    }
    // Exact unpolarised dielectric, light arriving from the thinner medium (η > 1: no TIR).
    const T g = sqrt(eta * eta - 1.0 + c * c);
    const T a = (g - c) / (g + c);
    const T b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    return 0.5 * a * a * (1.0 + b * b);
}

template <typename T>
T model_value(const T* shape, const T* coef, int lobes, const LobeGeometry& g, FresnelModel fm) {
    T f = coef[0] / kPi;
    for (int j = 0; j < lobes; ++j)
        f += coef[1 + j] * fresnel_term(shape[2 * j + 1], g.cos_d, fm) * ggx_d(shape[2 * j], g) * ggx_v(shape[2 * j], g);
    return f;
}

template <int K>
struct PriorResidual {
    LobeGeometry g;
    double y, w, eps;
    FresnelModel fresnel_model;

    template <typename T>
    bool operator()(const T* shape, const T* coef, T* r) const {
        using std::log;
        r[0] = w * (log(model_value(shape, coef, K, g, fresnel_model) + eps) - y);
        return true;
    }
    static ceres::CostFunction* create(const PriorResidual& p) {
        return new ceres::AutoDiffCostFunction<PriorResidual, 1, 2 * K, K + 1>(new PriorResidual(p));
    }
};

ceres::CostFunction* make_cost(int k, const LobeGeometry& g, double y, double w, double eps, FresnelModel fm) {
    switch (k) {
        case 1: return PriorResidual<1>::create({g, y, w, eps, fm});
        case 2: return PriorResidual<2>::create({g, y, w, eps, fm});
        case 3: return PriorResidual<3>::create({g, y, w, eps, fm});
    }
    BRDFKIT_CHECK_MSG(false, "lobe count " << k);
    return nullptr;
}

// Parameters of one candidate: shape = [α1, η1, α2, η2, ...], coef[b] = [kd, ks1, ks2, ...].
struct Params {
    int k = 0;
    std::vector<double> shape;
    std::vector<std::vector<double>> coef;
    double cost = INFINITY;
};

struct Solved {
    Params params;
    int iterations = 0;
    std::string termination;
};

Solved solve(const FitSamples& s, std::span<const size_t> idx, const std::vector<LobeGeometry>& geo, Params p,
             const AnalyticFitOptions& o) {
    internal::quiet_ceres_logging();
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    std::unique_ptr<ceres::LossFunction> loss = internal::make_loss(o.loss, o.loss_scale);
    const int nb = s.bands;
    for (size_t i : idx)
        for (int b = 0; b < nb; ++b)
            problem.AddResidualBlock(make_cost(p.k, geo[i], s.y_at(i, b), s.weight_at(i, b), s.eps[size_t(b)], o.fresnel),
                                     loss.get(), p.shape.data(), p.coef[size_t(b)].data());
    if (problem.NumResidualBlocks() == 0) return {p, 0, "no residuals"};
    for (int j = 0; j < p.k; ++j) {
        problem.SetParameterLowerBound(p.shape.data(), 2 * j, kMinAlpha);
        problem.SetParameterUpperBound(p.shape.data(), 2 * j, kMaxAlpha);
        problem.SetParameterLowerBound(p.shape.data(), 2 * j + 1, kMinEta);
        problem.SetParameterUpperBound(p.shape.data(), 2 * j + 1, kMaxEta);
    }
    for (int b = 0; b < nb; ++b) {
        double* c = p.coef[size_t(b)].data();
        problem.SetParameterLowerBound(c, 0, 0);
        problem.SetParameterUpperBound(c, 0, 1);
        for (int j = 0; j < p.k; ++j) {
            problem.SetParameterLowerBound(c, 1 + j, 0);
            problem.SetParameterUpperBound(c, 1 + j, kMaxKs);
        }
    }
    ceres::Solver::Options so;
    // A dozen parameters: dense is right here (the "never dense" rule is about the table).
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = o.max_iterations;
    so.num_threads = std::max(1, o.threads);
    so.logging_type = ceres::SILENT;
    so.function_tolerance = 1e-8;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    p.cost = summary.final_cost;
    return {p, int(summary.iterations.size()), internal::termination_name(summary)};
}

double rms_error(const FitSamples& s, std::span<const size_t> idx, const std::vector<LobeGeometry>& geo,
                 const Params& p, FresnelModel fm) {
    double sum = 0;
    size_t n = 0;
    for (size_t i : idx)
        for (int b = 0; b < s.bands; ++b) {
            const double f = model_value(p.shape.data(), p.coef[size_t(b)].data(), p.k, geo[i], fm);
            const double r = std::log(f + s.eps[size_t(b)]) - s.y_at(i, b);
            sum += r * r;
            ++n;
        }
    return n ? std::sqrt(sum / double(n)) : 0;
}

// ks for a new lobe so its peak (D = 1/(πα²), V ≈ 1/4, F ≈ F(0) ≈ 0.04) reaches `peak` 1/sr.
double ks_for_peak(double peak, double alpha) {
    return std::clamp(peak * kPi * alpha * alpha * 4 / 0.04, 1e-3, kMaxKs);
}

}  // namespace

void AnalyticPrior::eval(const Vec3d& wi, const Vec3d& wo, std::span<double> out) const {
    BRDFKIT_CHECK(int(out.size()) == bands());
    const LobeGeometry g = lobe_geometry(wi, wo);
    for (int b = 0; b < bands(); ++b) {
        double f = diffuse[size_t(b)] / kPi;
        for (const AnalyticLobe& l : lobes)
            f += l.weight[size_t(b)] * fresnel_term(l.eta, g.cos_d, fresnel) * ggx_d(l.alpha, g) * ggx_v(l.alpha, g);
        out[size_t(b)] = f;
    }
}

void AnalyticPrior::eval(const SpecularCoordsd& c, std::span<double> out) const {
    const DirectionPair<double> d = from_specular(c);
    eval(d.wi, d.wo, out);
}

nlohmann::json AnalyticPrior::to_json() const {
    nlohmann::json lj = nlohmann::json::array();
    for (const AnalyticLobe& l : lobes) lj.push_back({{"alpha", l.alpha}, {"eta", l.eta}, {"ks", l.weight}});
    return {{"model", "lambert+ggx"},
            {"fresnel", fresnel == FresnelModel::Schlick ? "schlick" : "dielectric"},
            {"kd", diffuse},
            {"lobes", lj}};
}

std::string AnalyticPrior::to_string() const { return "AnalyticPrior" + to_json().dump(); }

nlohmann::json AnalyticFitReport::to_json() const {
    return {{"lobes", lobes},
            {"validation_log_rmse_by_lobes", validation_log_rmse},
            {"final_cost", final_cost},
            {"iterations", iterations},
            {"termination", termination},
            {"seconds", seconds}};
}

Result<AnalyticPrior> fit_analytic_prior(const FitSamples& s, const AnalyticFitOptions& o, AnalyticFitReport* report) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!(o.min_lobes >= 1 && o.min_lobes <= o.max_lobes && o.max_lobes <= 3))
        return unexpected(ErrorCode::InvalidArgument, "analytic fit: need 1 <= min_lobes <= max_lobes <= 3");
    if (!(o.validation_fraction > 0 && o.validation_fraction <= 0.5))
        return unexpected(ErrorCode::InvalidArgument, "analytic fit: validation_fraction must be in (0, 0.5]");
    if (s.bands < 1) return unexpected(ErrorCode::InvalidArgument, "analytic fit: the samples have no bands");
    if (s.size() < 10)
        return unexpected(ErrorCode::InvalidArgument,
                          "analytic fit: " + std::to_string(s.size()) + " training samples; at least 10 are needed");
    const int nb = s.bands;
    std::vector<LobeGeometry> geo(s.size());
    for (size_t i = 0; i < s.size(); ++i) geo[i] = lobe_geometry(s.wi[i], s.wo[i]);

    // Deterministic subsample and validation split.
    std::vector<size_t> order(s.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::mt19937_64 rng(o.seed ^ 0x5ca1ab1eULL);
    std::shuffle(order.begin(), order.end(), rng);
    if (order.size() > o.max_samples) order.resize(o.max_samples);
    const size_t n_val = std::max<size_t>(1, size_t(o.validation_fraction * double(order.size())));
    const std::span<const size_t> val(order.data(), n_val);
    const std::span<const size_t> train(order.data() + n_val, order.size() - n_val);
    const std::span<const size_t> all(order);

    // Starting values from the data: kd from the dark end, lobe peaks from the bright end.
    std::vector<double> f_low(static_cast<size_t>(nb)), f_high(static_cast<size_t>(nb)), f_max(static_cast<size_t>(nb));
    for (int b = 0; b < nb; ++b) {
        std::vector<double> f;
        for (size_t i : order) f.push_back(std::exp(s.y_at(i, b)) - s.eps[size_t(b)]);
        f_low[size_t(b)] = quantile(f, 0.2);
        f_high[size_t(b)] = quantile(f, 0.75);
        f_max[size_t(b)] = quantile(f, 1.0);
    }
    auto add_lobe = [&](Params p, double alpha, bool narrowest) {
        p.k += 1;
        p.shape.push_back(alpha);
        p.shape.push_back(1.5);
        for (int b = 0; b < nb; ++b)
            p.coef[size_t(b)].push_back(ks_for_peak(narrowest ? f_max[size_t(b)] : f_high[size_t(b)], alpha));
        return p;
    };
    Params base;
    base.coef.resize(static_cast<size_t>(nb));
    for (int b = 0; b < nb; ++b) base.coef[size_t(b)] = {std::clamp(kPi * f_low[size_t(b)], 1e-3, 0.9)};

    AnalyticFitReport rep;
    std::vector<Params> best_by_k;
    Params best_k1;
    // k = 1: several starting widths (the log cost has local minima between a narrow lobe that
    // explains the peak and a wide one that explains the flanks).
    for (double a : {0.02, 0.1, 0.3}) {
        Solved r = solve(s, train, geo, add_lobe(base, a, true), o);
        rep.iterations += r.iterations;
        if (r.params.cost < best_k1.cost) best_k1 = r.params;
    }
    best_by_k.push_back(best_k1);
    for (int k = 2; k <= o.max_lobes; ++k) {
        Params best;
        for (double a : {0.01, 0.1, 0.4}) {
            Solved r = solve(s, train, geo, add_lobe(best_by_k.back(), a, a < best_by_k.back().shape[0]), o);
            rep.iterations += r.iterations;
            if (r.params.cost < best.cost) best = r.params;
        }
        best_by_k.push_back(best);
    }
    // The smallest k within 1 % of the best validation error: extra lobes must earn their place.
    double best_val = INFINITY;
    for (int k = o.min_lobes; k <= o.max_lobes; ++k) {
        const double e = rms_error(s, val, geo, best_by_k[size_t(k - 1)], o.fresnel);
        rep.validation_log_rmse.push_back(e);
        best_val = std::min(best_val, e);
    }
    int chosen = o.max_lobes;
    for (int k = o.min_lobes; k <= o.max_lobes; ++k)
        if (rep.validation_log_rmse[size_t(k - o.min_lobes)] <= 1.01 * best_val) {
            chosen = k;
            break;
        }
    // Final solve on training + validation, warm-started.
    Solved fin = solve(s, all, geo, best_by_k[size_t(chosen - 1)], o);
    rep.iterations += fin.iterations;
    rep.lobes = chosen;
    rep.final_cost = fin.params.cost;
    rep.termination = fin.termination;
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    AnalyticPrior prior;
    prior.fresnel = o.fresnel;
    for (int b = 0; b < nb; ++b) prior.diffuse.push_back(fin.params.coef[size_t(b)][0]);
    for (int j = 0; j < chosen; ++j) {
        AnalyticLobe l;
        l.alpha = fin.params.shape[size_t(2 * j)];
        l.eta = fin.params.shape[size_t(2 * j + 1)];
        for (int b = 0; b < nb; ++b) l.weight.push_back(fin.params.coef[size_t(b)][size_t(1 + j)]);
        prior.lobes.push_back(std::move(l));
    }
    kLog.info(str("stage 1: ", chosen, " lobe(s), validation log-RMSE ", rep.validation_log_rmse[size_t(chosen - o.min_lobes)],
                  ", ", rep.iterations, " iterations, ", rep.seconds, " s"));
    if (report) *report = rep;
    return prior;
}

}  // namespace brdfkit
