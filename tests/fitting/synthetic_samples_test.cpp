// Tests of fitting/synthetic_samples.h: the noise model's statistics, determinism, geometry.
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/fitting/synthetic_samples.h>

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace brdfkit {
namespace {


Vec3d wi_of(const Sample& s) { return spherical_direction(s.theta_i_deg * kRadPerDeg, s.phi_i_deg * kRadPerDeg); }
Vec3d wo_of(const Sample& s) { return spherical_direction(s.theta_o_deg * kRadPerDeg, s.phi_o_deg * kRadPerDeg); }

TEST(SyntheticSamples, NoiseIsUnbiasedWithTheStatedUncertainty) {
    auto truth = make_analytic_brdf("metallic-blue");
    ASSERT_TRUE(truth);
    SyntheticSampleOptions o;
    o.count = 20000;
    o.noise = {0.03, 2e-3};
    auto set = synthesize_samples(**truth, o);
    ASSERT_TRUE(set) << set.error().message;
    ASSERT_EQ(set->samples.size(), 20000u);
    double sum = 0, sum2 = 0;
    int64_t n = 0;
    for (const Sample& s : set->samples) {
        const Rgb f = (*truth)->eval(wi_of(s), wo_of(s));
        const double v[3] = {f.r, f.g, f.b};
        for (int b = 0; b < 3; ++b) {
            EXPECT_NEAR(s.u[size_t(b)], std::hypot(0.03 * v[b], 2e-3), 1e-12 * (1 + v[b]));
            const double z = (s.f[size_t(b)] - v[b]) / s.u[size_t(b)];
            sum += z;
            sum2 += z * z;
            ++n;
        }
    }
    const double mean = sum / double(n), var = sum2 / double(n) - mean * mean;
    // 60000 standard normal deviates: mean within 4 standard errors (4/sqrt(n) = 0.016), variance
    // within 4·sqrt(2/n) = 0.023 of 1.
    EXPECT_NEAR(mean, 0, 4 / std::sqrt(double(n)));
    EXPECT_NEAR(var, 1, 4 * std::sqrt(2 / double(n)));
}

TEST(SyntheticSamples, GeometryIsConsistentAndInsideTheCone) {
    auto truth = make_analytic_brdf("ggx-glossy");
    SyntheticSampleOptions o;
    o.count = 2000;
    o.max_sigma_deg = 60;
    o.max_theta_o_deg = 75;
    auto set = synthesize_samples(**truth, o);
    ASSERT_TRUE(set);
    for (const Sample& s : set->samples) {
        EXPECT_LE(s.sigma_deg, 60 + 1e-9);
        EXPECT_LE(s.theta_o_deg, 75 + 1e-9);
        EXPECT_NEAR(s.theta_i_deg, s.sigma_deg, 1e-9);  // σ = θi
        const SpecularCoordsd c = to_specular(wi_of(s), wo_of(s));
        EXPECT_NEAR(c.vartheta / kRadPerDeg, s.vartheta_deg, 1e-9);
    }
    EXPECT_TRUE(validate_sample_set(*set));
}

TEST(SyntheticSamples, SameSeedSameSetAndUniformLatticeSize) {
    auto truth = make_analytic_brdf("solid-red");
    SyntheticSampleOptions o;
    o.count = 300;
    o.seed = 42;
    auto a = synthesize_samples(**truth, o), b = synthesize_samples(**truth, o);
    ASSERT_TRUE(a && b);
    ASSERT_EQ(a->samples.size(), b->samples.size());
    for (size_t i = 0; i < a->samples.size(); ++i) EXPECT_EQ(a->samples[i].f, b->samples[i].f);
    o.seed = 43;
    auto c = synthesize_samples(**truth, o);
    EXPECT_NE(a->samples[0].f, c->samples[0].f);

    o.layout = SampleLayout::Uniform;
    o.n_sigma = 4;
    o.n_vartheta = 5;
    o.n_phi = 6;
    o.max_theta_o_deg = 90;
    auto u = synthesize_samples(**truth, o);
    ASSERT_TRUE(u);
    EXPECT_GT(u->samples.size(), 60u);  // most of the 120 lattice points are visible
    EXPECT_LE(u->samples.size(), 120u);
}

TEST(SyntheticSamples, OutliersAreScaledByTheFactorAndListed) {
    auto truth = make_analytic_brdf("lambert-grey");
    SyntheticSampleOptions o;
    o.count = 4000;
    o.noise = {0, 0};
    auto clean = synthesize_samples(**truth, o);
    o.outlier_fraction = 0.05;
    auto dirty = synthesize_samples(**truth, o);
    ASSERT_TRUE(clean && dirty);
    const auto& list = dirty->metadata["synthetic"]["outliers"];
    // Binomial(4000, 0.05): 200 ± 14; 5 standard deviations.
    EXPECT_NEAR(double(list.size()), 200, 70);
    for (const auto& idx : list) {
        const size_t i = idx.get<size_t>();
        const double ratio = dirty->samples[i].f[0] / clean->samples[i].f[0];
        EXPECT_TRUE(std::abs(ratio - 10) < 1e-9 || std::abs(ratio - 0.1) < 1e-12) << ratio;
    }
}

TEST(SyntheticSamples, RejectsBadOptions) {
    auto truth = make_analytic_brdf("lambert-grey");
    SyntheticSampleOptions o;
    o.max_sigma_deg = 95;
    auto r = synthesize_samples(**truth, o);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("max_sigma_deg"), std::string::npos);
    o = {};
    o.count = 20'000'000;
    r = synthesize_samples(**truth, o);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::LimitExceeded);
    o = {};
    o.outlier_fraction = 1.5;
    EXPECT_FALSE(synthesize_samples(**truth, o));
}

}  // namespace
}  // namespace brdfkit
