// Tests of fitting/fit_samples.h: the absolute noise floor (and so the log offset ε) when the
// samples state no uncertainty, and the weights it gives noise-level values.
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/fitting/fit_samples.h>
#include <brdfkit/fitting/synthetic_samples.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>

namespace brdfkit {
namespace {

std::vector<size_t> all_of(const SampleSet& set) {
    std::vector<size_t> all(set.samples.size());
    std::iota(all.begin(), all.end(), size_t(0));
    return all;
}

TEST(FitSamples, NoiseFloorFromNegativeValuesWhenUncertaintyIsUnknown) {
    // f = 1e-4/π ≈ 3e-5 1/sr under an absolute noise of b = 1e-3: about half the values come out
    // negative. With u removed (as in the Cornell files) the floor must come from those values.
    const LambertBrdf dark({1e-4, 1e-4, 1e-4});
    SyntheticSampleOptions so;
    so.count = 6000;
    so.noise = {0.02, 1e-3};
    so.seed = 3;
    auto set = synthesize_samples(dark, so);
    ASSERT_TRUE(set) << set.error().message;
    for (Sample& s : set->samples)
        for (double& u : s.u) u = std::numeric_limits<double>::quiet_NaN();
    const std::vector<size_t> all = all_of(*set);
    const std::vector<double> floor = absolute_noise_floor(*set, all);
    ASSERT_EQ(floor.size(), 3u);
    for (double b : floor) {
        // ~3000 negatives: the RMS has a relative standard error of 1/sqrt(2·3000) = 1.3 %; the
        // true value 0.03 b above 0 biases it low by ~2.4 %. 6 % is 3 standard errors + bias.
        EXPECT_NEAR(b / 1e-3, 1.0, 0.06);
    }
    EXPECT_EQ(log_offsets(*set, all), floor);
    // Noise-level values now weigh little: σ_y = sqrt((0.05 f)² + b²)/(f + ε) ≈ 1 at f ≈ 0,
    // against the bare default 0.05 without the floor.
    LogResidualOptions lro;
    lro.absolute_floor = floor;
    const FitSamples with = prepare_fit_samples(*set, all, floor, lro);
    const FitSamples without = prepare_fit_samples(*set, all, floor);
    double w_with = 0, w_without = 0;
    for (size_t i = 0; i < with.size(); ++i) {
        w_with += with.weight_at(i, 0);
        w_without += without.weight_at(i, 0);
    }
    EXPECT_LT(w_with / double(with.size()), 2.0);
    EXPECT_NEAR(w_without / double(without.size()), 20.0, 1e-9);
}

TEST(FitSamples, StatedUncertaintiesGiveTheFloorAndFewNegativesFallBack) {
    const LambertBrdf grey({0.5, 0.5, 0.5});
    SyntheticSampleOptions so;
    so.count = 2000;
    so.noise = {0.02, 1e-3};
    auto set = synthesize_samples(grey, so);
    ASSERT_TRUE(set);
    const std::vector<size_t> all = all_of(*set);
    // With u stated: the 5th percentile of u = sqrt((0.02 f)² + b²) at f = 0.5/π.
    const double u = std::hypot(0.02 * 0.5 / std::numbers::pi, 1e-3);
    for (double b : absolute_noise_floor(*set, all)) EXPECT_NEAR(b, u, 1e-9);
    // Without u and with no negative value: 1e-3 × the median |f|.
    for (Sample& s : set->samples)
        for (double& x : s.u) x = std::numeric_limits<double>::quiet_NaN();
    for (double b : absolute_noise_floor(*set, all)) EXPECT_NEAR(b, 1e-3 * 0.5 / std::numbers::pi, 2e-5);
}

}  // namespace
}  // namespace brdfkit
