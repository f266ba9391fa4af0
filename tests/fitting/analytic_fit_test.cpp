// Tests of fitting/analytic_fit.h: the model equals core's reference BRDFs, and a fit recovers
// known parameters.
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/fitting/analytic_fit.h>
#include <brdfkit/fitting/synthetic_samples.h>

#include <gtest/gtest.h>

#include <numeric>
#include <random>

namespace brdfkit {
namespace {

// Lambert + one GGX lobe from core, the ground truth the prior's model must reproduce.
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

TEST(AnalyticPrior, EqualsCoreLambertPlusGgxWithExactFresnel) {
    const Rgb kd{0.2, 0.4, 0.6};
    const GgxParams gp{0.07, 1.6, {0.9, 0.8, 0.7}};
    const LambertPlusGgx truth(kd, gp);
    AnalyticPrior prior;
    prior.diffuse = {kd.r, kd.g, kd.b};
    prior.lobes = {AnalyticLobe{gp.alpha, gp.eta, {gp.tint.r, gp.tint.g, gp.tint.b}}};
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0, 1);
    for (int n = 0; n < 2000; ++n) {
        const Vec3d wi = spherical_direction(std::acos(0.02 + 0.98 * u(rng)), 6.28 * u(rng));
        const Vec3d wo = spherical_direction(std::acos(0.02 + 0.98 * u(rng)), 6.28 * u(rng));
        const Rgb t = truth.eval(wi, wo);
        double p[3];
        prior.eval(wi, wo, std::span<double>(p, 3));
        EXPECT_NEAR(p[0], t.r, 1e-10 * t.r);
        EXPECT_NEAR(p[1], t.g, 1e-10 * t.g);
        EXPECT_NEAR(p[2], t.b, 1e-10 * t.b);
    }
}

TEST(AnalyticPrior, FiniteAndPositiveBelowTheHorizon) {
    AnalyticPrior prior;
    prior.diffuse = {0.1};
    prior.lobes = {AnalyticLobe{0.01, 1.5, {1.0}}};
    for (double vt : {0.5, 1.5, 2.5, 3.1})
        for (double s : {0.0, 0.7, 1.5707963}) {
            double v;
            prior.eval(SpecularCoordsd{s, vt, 3.0}, std::span<double>(&v, 1));
            EXPECT_TRUE(std::isfinite(v) && v > 0) << v;
        }
}

TEST(AnalyticFit, RecoversKnownParameters) {
    const LambertPlusGgx truth({0.3, 0.15, 0.05}, GgxParams{0.15, 1.5, {1, 1, 1}});
    SyntheticSampleOptions so;
    so.count = 3000;
    so.noise = {0.01, 1e-4};
    auto set = synthesize_samples(truth, so);
    ASSERT_TRUE(set);
    std::vector<size_t> all(set->samples.size());
    std::iota(all.begin(), all.end(), size_t(0));
    const FitSamples fs = prepare_fit_samples(*set, all, log_offsets(*set, all));
    AnalyticFitOptions o;
    o.max_lobes = 2;
    AnalyticFitReport rep;
    auto prior = fit_analytic_prior(fs, o, &rep);
    ASSERT_TRUE(prior) << prior.error().message;
    std::printf("recovered: %s (k chosen %d, validation %s)\n", prior->to_string().c_str(), rep.lobes,
                nlohmann::json(rep.validation_log_rmse).dump().c_str());
    EXPECT_EQ(rep.lobes, 1) << "a one-lobe truth must not need two lobes";
    ASSERT_GE(prior->lobes.size(), 1u);
    // 1 % noise on 9000 values: the parameters are determined to well under 1 %; 2 % bounds.
    EXPECT_NEAR(prior->lobes[0].alpha, 0.15, 0.003);
    EXPECT_NEAR(prior->diffuse[0], 0.3, 0.006);
    EXPECT_NEAR(prior->diffuse[1], 0.15, 0.003);
    EXPECT_NEAR(prior->diffuse[2], 0.05, 0.001);
    // F·ks: η and ks trade off only weakly (F's angular shape fixes η); check the product at normal incidence.
    const double eta = prior->lobes[0].eta, f0 = std::pow((eta - 1) / (eta + 1), 2);
    EXPECT_NEAR(prior->lobes[0].weight[0] * f0, 0.04, 0.002);
}

TEST(AnalyticFit, RejectsTooFewSamplesAndBadOptions) {
    FitSamples empty;
    empty.bands = 1;
    auto r = fit_analytic_prior(empty, {});
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("at least 10"), std::string::npos);
    AnalyticFitOptions o;
    o.max_lobes = 4;
    EXPECT_FALSE(fit_analytic_prior(empty, o));
}

}  // namespace
}  // namespace brdfkit
