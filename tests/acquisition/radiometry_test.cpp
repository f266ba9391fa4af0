// The radiometric arithmetic on synthetic frames from a known linear sensor: photon transfer
// recovers the gain and the dark noise, the bracket merge is unbiased with the right variance and
// ignores saturated pixels, and the white-reference ratio gives the absolute BRDF.
#include <brdfkit/acquisition/radiometry.h>

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace brdfkit {
namespace {

// A linear sensor: K DN/e⁻, read noise σ_r e⁻, black offset, clip at `clip` DN.
struct SyntheticSensor {
    double k = 0.36, read_e = 2.0, black = 64, clip = 3844;
    std::mt19937_64 rng{42};

    std::vector<uint16_t> frame(size_t n, double electrons_mean) {
        std::vector<uint16_t> out(n);
        std::normal_distribution<double> read(0, read_e);
        for (auto& v : out) {
            double e = electrons_mean > 0 ? double(std::poisson_distribution<int64_t>(electrons_mean)(rng)) : 0;
            e += read(rng);
            const double dn = std::floor(k * e + 0.5) + black;
            v = uint16_t(std::clamp(dn, 0.0, clip));
        }
        return out;
    }
};

TEST(Radiometry, ExposureLadderIsWholeMicroseconds) {
    EXPECT_EQ(ladder_exposure_us(0), 10);
    EXPECT_EQ(ladder_exposure_us(5), 10240);
    EXPECT_EQ(ladder_exposure_us(kExposureSteps - 1), 10485760);
    for (int s = 0; s < kExposureSteps; ++s) EXPECT_EQ(ladder_step(ladder_exposure_us(s)), s);
    EXPECT_EQ(ladder_step(1e12), kExposureSteps - 1);
    EXPECT_EQ(ladder_step(-5), 0);
}

TEST(Radiometry, PhotonTransferRecoversGainAndDarkNoise) {
    SyntheticSensor sensor;
    std::vector<PhotonTransferPoint> points;
    for (double electrons : {0.0, 500.0, 1500.0, 4000.0, 8000.0}) {
        auto a = sensor.frame(128 * 128, electrons), b = sensor.frame(128 * 128, electrons);
        auto p = photon_transfer_point(a, b, {});
        ASSERT_TRUE(p.has_value());
        p->mean_signal_dn -= sensor.black;
        points.push_back(*p);
    }
    auto model = fit_photon_transfer(points);
    ASSERT_TRUE(model.has_value()) << model.error().to_string();
    EXPECT_NEAR(model->gain_dn_per_e, sensor.k, 0.005 * sensor.k);
    // σ²_0 = (K σ_r)² + 1/12 (quantisation).
    const double expected = std::pow(sensor.k * sensor.read_e, 2) + 1.0 / 12;
    EXPECT_NEAR(model->dark_variance_dn2, expected, 0.05 * expected);

    // Without light there is no slope to fit.
    std::vector<PhotonTransferPoint> dark(3, PhotonTransferPoint{0, 0.6, 1000});
    EXPECT_FALSE(fit_photon_transfer(dark).has_value());
    EXPECT_FALSE(fit_photon_transfer(std::span(points).first(2)).has_value());
}

TEST(Radiometry, BracketMergeIsUnbiasedAndSkipsSaturatedPixels) {
    SyntheticSensor sensor;
    const size_t n = 256;
    const NoiseModel noise{sensor.k, std::pow(sensor.k * sensor.read_e, 2) + 1.0 / 12};
    DarkMap dark;
    dark.frames = 8;
    dark.mean_dn.assign(n, sensor.black);
    const MergeLimits limits{sensor.black + 0.9 * (sensor.clip - sensor.black), 20};

    // A rate that fills 10 % at 1 ms, 38 % at 4 ms and clips at 16 ms: the merge must use the two
    // unclipped exposures and land on the truth within its own uncertainty.
    const double rate_e = 1.0e6;  // e⁻/s
    std::vector<double> z;
    for (int trial = 0; trial < 400; ++trial) {
        dark.exposure_us = 1000;
        auto f1 = sensor.frame(n, rate_e * 1e-3), f2 = sensor.frame(n, rate_e * 4e-3), f3 = sensor.frame(n, rate_e * 16e-3);
        const BracketFrame frames[] = {{1000, f1, &dark}, {4000, f2, &dark}, {16000, f3, &dark}};
        auto m = merge_brackets(frames, noise, limits, sensor.black);
        ASSERT_TRUE(m.has_value());
        EXPECT_FALSE(m->saturated);
        EXPECT_EQ(m->frames_used, 2) << "the clipped 16 ms frame is out";
        EXPECT_EQ(m->exposure_us, 4000);
        z.push_back((m->rate_dn_per_s - sensor.k * rate_e) / m->u_rate);
    }
    double mean = 0, var = 0;
    for (double v : z) mean += v / double(z.size());
    for (double v : z) var += (v - mean) * (v - mean) / double(z.size() - 1);
    EXPECT_NEAR(mean, 0, 0.2) << "unbiased";
    EXPECT_NEAR(std::sqrt(var), 1, 0.12) << "u is the standard deviation";

    // Everything clipped: a lower bound, flagged.
    auto clipped = sensor.frame(n, 1e6);
    const BracketFrame only[] = {{1000, clipped, &dark}};
    auto m = merge_brackets(only, noise, limits, sensor.black);
    ASSERT_TRUE(m.has_value());
    EXPECT_TRUE(m->saturated);

    // Malformed input is an error, not a crash.
    const BracketFrame no_dark[] = {{1000, clipped, nullptr}};
    EXPECT_FALSE(merge_brackets(no_dark, noise, limits, sensor.black).has_value());
    EXPECT_FALSE(merge_brackets({}, noise, limits, sensor.black).has_value());
}

TEST(Radiometry, WhiteReferenceRatioGivesTheAbsoluteBrdf) {
    // A Lambertian sample of albedo 0.5 seen like the white tile (0.99) at the same incidence.
    const double cos_i = std::cos(0.3);
    const BrdfValue v = absolute_brdf(0.5 / 0.99 * 1000.0, 1.0, 1000.0, 0.5, 0.99, cos_i, cos_i);
    EXPECT_NEAR(v.f, 0.5 / std::numbers::pi, 1e-12);
    EXPECT_NEAR(v.u / v.f, std::hypot(1.0 / (0.5 / 0.99 * 1000.0), 0.5 / 1000.0), 1e-12);
    // The incidence correction: at 60° the same radiance means twice the BRDF.
    const BrdfValue tilted = absolute_brdf(1000.0, 0, 1000.0, 0, 0.99, 1.0, 0.5);
    EXPECT_NEAR(tilted.f, 2 * 0.99 / std::numbers::pi, 1e-12);
}

}  // namespace
}  // namespace brdfkit
