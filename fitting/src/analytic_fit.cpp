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

Result<void> check_options(const FitSamples& s, const AnalyticFitOptions& o) {
    if (!(o.min_lobes >= 1 && o.min_lobes <= o.max_lobes && o.max_lobes <= 3))
        return unexpected(ErrorCode::InvalidArgument, "analytic fit: need 1 <= min_lobes <= max_lobes <= 3");
    if (!(o.validation_fraction > 0 && o.validation_fraction <= 0.5))
        return unexpected(ErrorCode::InvalidArgument, "analytic fit: validation_fraction must be in (0, 0.5]");
    if (s.bands < 1) return unexpected(ErrorCode::InvalidArgument, "analytic fit: the samples have no bands");
    if (s.size() < 10)
        return unexpected(ErrorCode::InvalidArgument,
                          "analytic fit: " + std::to_string(s.size()) + " training samples; at least 10 are needed");
    return {};
}

// A deterministic subsample of at most max_samples, its first validation_fraction set aside
// for choosing the lobe count.
struct Subsample {
    std::vector<size_t> order;  // validation samples first, then training
    size_t validation = 0;

    std::span<const size_t> validation_part() const { return {order.data(), validation}; }
    std::span<const size_t> training_part() const { return {order.data() + validation, order.size() - validation}; }
    std::span<const size_t> all() const { return order; }
};

Subsample subsample(const FitSamples& s, const AnalyticFitOptions& o) {
    Subsample sub;
    sub.order.resize(s.size());
    std::iota(sub.order.begin(), sub.order.end(), size_t(0));
    std::mt19937_64 rng(o.seed ^ 0x5ca1ab1eULL);
    std::shuffle(sub.order.begin(), sub.order.end(), rng);
    if (sub.order.size() > o.max_samples) sub.order.resize(o.max_samples);
    sub.validation = std::max<size_t>(1, size_t(o.validation_fraction * double(sub.order.size())));
    return sub;
}

// Starting values from the data, per band: kd from the dark end (the 20th percentile of f),
// lobe peaks from the bright end (the 75th percentile, or the maximum for the narrowest lobe).
struct StartingLevels {
    std::vector<double> low, high, max;
};

StartingLevels starting_levels(const FitSamples& s, std::span<const size_t> order) {
    const size_t nb = size_t(s.bands);
    StartingLevels levels{std::vector<double>(nb), std::vector<double>(nb), std::vector<double>(nb)};
    for (size_t b = 0; b < nb; ++b) {
        std::vector<double> f;
        for (size_t i : order) f.push_back(std::exp(s.y_at(i, int(b))) - s.eps[b]);
        levels.low[b] = quantile(f, 0.2);
        levels.high[b] = quantile(f, 0.75);
        levels.max[b] = quantile(f, 1.0);
    }
    return levels;
}

// Lambert alone, kd = π × the dark level.
Params lambert_start(const StartingLevels& levels) {
    Params base;
    base.coef.resize(levels.low.size());
    for (size_t b = 0; b < levels.low.size(); ++b) base.coef[b] = {std::clamp(kPi * levels.low[b], 1e-3, 0.9)};
    return base;
}

// `p` with one more lobe of width `alpha`, η 1.5, its peak at the bright level (the maximum
// for the narrowest lobe).
Params with_lobe(Params p, double alpha, bool narrowest, const StartingLevels& levels) {
    p.k += 1;
    p.shape.push_back(alpha);
    p.shape.push_back(1.5);
    for (size_t b = 0; b < p.coef.size(); ++b)
        p.coef[b].push_back(ks_for_peak(narrowest ? levels.max[b] : levels.high[b], alpha));
    return p;
}

// The best fit on the training part for each lobe count 1..max_lobes, each count started from
// the best of the one before plus a lobe at several widths (the log cost has local minima
// between a narrow lobe that explains the peak and a wide one that explains the flanks).
std::vector<Params> best_by_lobe_count(const FitSamples& s, const Subsample& sub, const std::vector<LobeGeometry>& geo,
                                       const StartingLevels& levels, const AnalyticFitOptions& o, int& iterations) {
    std::vector<Params> best_by_k;
    const Params base = lambert_start(levels);
    Params best_k1;
    for (double a : {0.02, 0.1, 0.3}) {
        Solved r = solve(s, sub.training_part(), geo, with_lobe(base, a, true, levels), o);
        iterations += r.iterations;
        if (r.params.cost < best_k1.cost) best_k1 = r.params;
    }
    best_by_k.push_back(best_k1);
    for (int k = 2; k <= o.max_lobes; ++k) {
        Params best;
        for (double a : {0.01, 0.1, 0.4}) {
            const Params& fewer = best_by_k.back();
            Solved r = solve(s, sub.training_part(), geo, with_lobe(fewer, a, a < fewer.shape[0], levels), o);
            iterations += r.iterations;
            if (r.params.cost < best.cost) best = r.params;
        }
        best_by_k.push_back(best);
    }
    return best_by_k;
}

// The smallest k within 1 % of the best validation error: extra lobes must earn their place.
// Each tried k's validation error into `validation_log_rmse`.
int choose_lobe_count(const FitSamples& s, const Subsample& sub, const std::vector<LobeGeometry>& geo,
                      const std::vector<Params>& best_by_k, const AnalyticFitOptions& o,
                      std::vector<double>& validation_log_rmse) {
    double best_val = INFINITY;
    for (int k = o.min_lobes; k <= o.max_lobes; ++k) {
        const double e = rms_error(s, sub.validation_part(), geo, best_by_k[size_t(k - 1)], o.fresnel);
        validation_log_rmse.push_back(e);
        best_val = std::min(best_val, e);
    }
    for (int k = o.min_lobes; k <= o.max_lobes; ++k)
        if (validation_log_rmse[size_t(k - o.min_lobes)] <= 1.01 * best_val) return k;
    return o.max_lobes;
}

AnalyticPrior prior_of(const Params& p, int lobes, FresnelModel fresnel) {
    AnalyticPrior prior;
    prior.fresnel = fresnel;
    for (const std::vector<double>& coef : p.coef) prior.diffuse.push_back(coef[0]);
    for (int j = 0; j < lobes; ++j) {
        AnalyticLobe l;
        l.alpha = p.shape[size_t(2 * j)];
        l.eta = p.shape[size_t(2 * j + 1)];
        for (const std::vector<double>& coef : p.coef) l.weight.push_back(coef[size_t(1 + j)]);
        prior.lobes.push_back(std::move(l));
    }
    return prior;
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
    BRDFKIT_TRY(check_options(s, o));
    std::vector<LobeGeometry> geo(s.size());
    for (size_t i = 0; i < s.size(); ++i) geo[i] = lobe_geometry(s.wi[i], s.wo[i]);
    const Subsample sub = subsample(s, o);
    const StartingLevels levels = starting_levels(s, sub.all());

    AnalyticFitReport rep;
    const std::vector<Params> best_by_k = best_by_lobe_count(s, sub, geo, levels, o, rep.iterations);
    const int chosen = choose_lobe_count(s, sub, geo, best_by_k, o, rep.validation_log_rmse);
    // Final solve on training + validation, warm-started.
    Solved fin = solve(s, sub.all(), geo, best_by_k[size_t(chosen - 1)], o);
    rep.iterations += fin.iterations;
    rep.lobes = chosen;
    rep.final_cost = fin.params.cost;
    rep.termination = fin.termination;
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    kLog.info(str("stage 1: ", chosen, " lobe(s), validation log-RMSE ", rep.validation_log_rmse[size_t(chosen - o.min_lobes)],
                  ", ", rep.iterations, " iterations, ", rep.seconds, " s"));
    if (report) *report = rep;
    return prior_of(fin.params, chosen, o.fresnel);
}

}  // namespace brdfkit
