#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>

#include <gtest/gtest.h>

#include "test_util.h"

#include <cmath>
#include <iostream>
#include <numbers>
#include <random>

namespace brdfkit {
namespace {


Vec3d random_hemisphere(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double z = u(rng);
    const double phi = 2 * kPi * u(rng);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    return {r * std::cos(phi), r * std::sin(phi), z};
}

double angle_diff(double a, double b) {
    double d = std::fmod(std::abs(a - b), 2 * kPi);
    return std::min(d, 2 * kPi - d);
}

// Direction → coords → direction, and coords → direction → coords, over 10^6 random pairs.
TEST(SpecularCoords, RoundTripsMillionRandomPairsDouble) {
    std::mt19937_64 rng(20261213);
    double max_dir_err = 0, max_coord_err = 0;
    for (int k = 0; k < 1'000'000; ++k) {
        const Vec3d wi = random_hemisphere(rng), wo = random_hemisphere(rng);
        const SpecularCoordsd c = to_specular(wi, wo);
        const double phi_i = std::atan2(wi.y, wi.x);
        const DirectionPair<double> back = from_specular(c, phi_i);
        max_dir_err = std::max({max_dir_err, angle_between(wi, back.wi), angle_between(wo, back.wo)});
        const SpecularCoordsd c2 = to_specular(back.wi, back.wo);
        max_coord_err = std::max({max_coord_err, std::abs(c2.sigma - c.sigma),
                                  std::abs(c2.vartheta - c.vartheta),
                                  angle_diff(c2.phi, c.phi) * std::sin(c.vartheta)});
    }
    std::cout << "double round trip over 1e6 pairs: max direction error " << max_dir_err
              << " rad, max coordinate error " << max_coord_err << " rad\n";
    test::record_measurement("max_direction_error_rad", max_dir_err);
    test::record_measurement("max_coordinate_error_rad", max_coord_err);
    EXPECT_LE(max_dir_err, 1e-9);
    EXPECT_LE(max_coord_err, 1e-9);
}

// Float version: same code path, float tolerances (a few ulp of the sines and cosines).
TEST(SpecularCoords, RoundTripsRandomPairsFloat) {
    std::mt19937_64 rng(7);
    float max_err = 0;
    for (int k = 0; k < 100'000; ++k) {
        const Vec3f wi(random_hemisphere(rng)), wo(random_hemisphere(rng));
        const SpecularCoordsf c = to_specular(wi, wo);
        const DirectionPair<float> back = from_specular(c, std::atan2(wi.y, wi.x));
        max_err = std::max({max_err, angle_between(wi, back.wi), angle_between(wo, back.wo)});
    }
    std::cout << "float round trip over 1e5 pairs: max direction error " << max_err << " rad\n";
    test::record_measurement("max_direction_error_rad", max_err);
    EXPECT_LE(max_err, 2e-6f);
}

// The largest coordinate error of the extreme cases of one test, recorded for docs/accuracy.md.
struct ExtremeCases {
    double max_error = 0;
    int cases = 0;
    ~ExtremeCases() {
        test::record_measurement("max_round_trip_error_rad", max_error);
        test::record_count("cases", unsigned(cases));
    }
};

void expect_round_trip(const SpecularCoordsd& c, ExtremeCases& record, double phi_i = 0.3) {
    const DirectionPair<double> d = from_specular(c, phi_i);
    ASSERT_NEAR(length(d.wi), 1.0, 1e-15);
    ASSERT_NEAR(length(d.wo), 1.0, 1e-15);
    const SpecularCoordsd back = to_specular(d.wi, d.wo);
    EXPECT_NEAR(back.sigma, c.sigma, 1e-9) << c.to_string();
    EXPECT_NEAR(back.vartheta, c.vartheta, 1e-9) << c.to_string();
    // φ is ill-conditioned as ϑ → 0 and ϑ → π; the arc it sweeps, sin ϑ·Δφ, is not.
    const double phi_arc = angle_diff(back.phi, c.phi) * std::sin(c.vartheta);
    EXPECT_LE(phi_arc, 1e-9) << c.to_string();
    EXPECT_TRUE(std::isfinite(back.sigma) && std::isfinite(back.vartheta) && std::isfinite(back.phi));
    // A NaN must not vanish from the maximum (std::max would drop it).
    const double err = std::max({std::abs(back.sigma - c.sigma), std::abs(back.vartheta - c.vartheta), phi_arc});
    record.max_error = std::isnan(err) ? err : std::max(record.max_error, err);
    ++record.cases;
}

TEST(SpecularCoords, ExtremeTinySigma) {
    ExtremeCases record;
    for (double sigma : {1e-300, 1e-12, 1e-9, 9e-8})
        for (double phi : {0.0, 1.0, -2.5, kPi})
            expect_round_trip({sigma, 0.4, phi}, record);
    // Exactly σ = 0: ωi = n carries no azimuth, so φ is measured from φi = 0 (the convention).
    for (double phi : {0.0, 1.0, -2.5, kPi}) expect_round_trip({0.0, 0.4, phi}, record, 0.0);
    // At σ = 0 the mapping needs no azimuth of its own: ωi = n gives φi = 0.
    const SpecularCoordsd c = to_specular(Vec3d{0, 0, 1}, normalize(Vec3d{0.3, 0.1, 1}));
    EXPECT_EQ(c.sigma, 0.0);
    EXPECT_NEAR(c.phi, std::atan2(0.1, 0.3), 1e-15);
}

TEST(SpecularCoords, ExtremeTinyVartheta) {
    ExtremeCases record;
    for (double vartheta : {0.0, 1e-300, 1e-12, 1e-9, 9e-8})
        for (double sigma : {1e-8, 0.3, 1.2, kPi / 2 - 1e-7})
            expect_round_trip({sigma, vartheta, 1.1}, record);
    // Exactly the mirror direction: ϑ = 0 and φ reported as 0.
    const Vec3d wi = normalize(Vec3d{0.2, -0.4, 0.8});
    const SpecularCoordsd c = to_specular(wi, Vec3d{-wi.x, -wi.y, wi.z});
    EXPECT_EQ(c.vartheta, 0.0);
    EXPECT_EQ(c.phi, 0.0);
}

TEST(SpecularCoords, ExtremeVarthetaNearPi) {
    ExtremeCases record;
    for (double eps : {1e-7, 1e-9, 1e-12})
        for (double sigma : {0.2, 1.0})
            expect_round_trip({sigma, kPi - eps, 2.0}, record);
    // ωo = −r (below the horizon, but the mapping must stay finite).
    const Vec3d wi = normalize(Vec3d{0.5, 0.0, 0.5});
    const SpecularCoordsd c = to_specular(wi, Vec3d{wi.x, wi.y, -wi.z});
    EXPECT_NEAR(c.vartheta, kPi, 1e-15);
}

TEST(SpecularCoords, ExtremeGrazingView) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0, 1);
    double max_dir_err = 0, max_cos_err = 0;
    for (int k = 0; k < 1000; ++k) {
        const double theta_o = kPi / 2 - 1e-6 * u(rng);
        const Vec3d wo = spherical_direction(theta_o, 2 * kPi * u(rng));
        const Vec3d wi = spherical_direction(kPi / 2 * u(rng), 2 * kPi * u(rng));
        const SpecularCoordsd c = to_specular(wi, wo);
        const DirectionPair<double> back = from_specular(c, std::atan2(wi.y, wi.x));
        EXPECT_LE(angle_between(back.wo, wo), 1e-12);
        EXPECT_NEAR(cos_theta_o(c), wo.z, 1e-14);
        max_dir_err = std::max(max_dir_err, angle_between(back.wo, wo));
        max_cos_err = std::max(max_cos_err, std::abs(cos_theta_o(c) - wo.z));
    }
    test::record_measurement("max_direction_error_rad", max_dir_err);
    test::record_measurement("max_cos_theta_o_error", max_cos_err);
}

TEST(SpecularCoords, ExtremeNormalIncidenceAndView) {
    const Vec3d n{0, 0, 1};
    const SpecularCoordsd c = to_specular(n, n);
    EXPECT_EQ(c.sigma, 0.0);
    EXPECT_EQ(c.vartheta, 0.0);
    EXPECT_EQ(c.phi, 0.0);
    const DirectionPair<double> d = from_specular(c);
    EXPECT_EQ(d.wi, n);
    EXPECT_EQ(d.wo, n);
}

// cos θo = cos ϑ cos σ + sin ϑ sin σ cos φ, against the vectors themselves.
TEST(SpecularCoords, VisibilityFormulaMatchesVectors) {
    std::mt19937_64 rng(11);
    double max_err = 0;
    for (int k = 0; k < 100'000; ++k) {
        const Vec3d wi = random_hemisphere(rng);
        const Vec3d wo = normalize(Vec3d{std::normal_distribution<double>()(rng),
                                         std::normal_distribution<double>()(rng),
                                         std::normal_distribution<double>()(rng)});
        max_err = std::max(max_err, std::abs(cos_theta_o(to_specular(wi, wo)) - wo.z));
    }
    test::record_measurement("max_abs_error", max_err);
    EXPECT_LE(max_err, 1e-14);
}

// φ = 0 tilts from the mirror direction toward the normal, φ = π toward grazing.
TEST(SpecularCoords, PhiZeroTiltsTowardNormal) {
    const SpecularCoordsd toward{0.8, 0.1, 0.0}, away{0.8, 0.1, kPi};
    EXPECT_GT(from_specular(toward).wo.z, std::cos(0.8));
    EXPECT_LT(from_specular(away).wo.z, std::cos(0.8));
}

// Swapping ωi and ωo keeps ϑ and maps σ to θo.
TEST(SpecularCoords, ReciprocityKeepsVarthetaAndMapsSigmaToThetaO) {
    std::mt19937_64 rng(5);
    double max_err = 0;
    for (int k = 0; k < 100'000; ++k) {
        const Vec3d wi = random_hemisphere(rng), wo = random_hemisphere(rng);
        const SpecularCoordsd a = to_specular(wi, wo), b = to_specular(wo, wi);
        ASSERT_NEAR(a.vartheta, b.vartheta, 1e-12);
        ASSERT_NEAR(b.sigma, spherical_theta(wo), 1e-12);
        ASSERT_NEAR(cos_theta_o(b), wi.z, 1e-12);
        max_err = std::max({max_err, std::abs(a.vartheta - b.vartheta), std::abs(b.sigma - spherical_theta(wo)),
                            std::abs(cos_theta_o(b) - wi.z)});
    }
    test::record_measurement("max_abs_error", max_err);
}

TEST(SpecularCoords, FoldPhiIntoZeroPi) {
    EXPECT_DOUBLE_EQ(fold_phi(-1.0), 1.0);
    EXPECT_DOUBLE_EQ(fold_phi(kPi), kPi);
    EXPECT_NEAR(fold_phi(1.5 * kPi), 0.5 * kPi, 1e-15);
    EXPECT_NEAR(fold_phi(-1.5 * kPi), 0.5 * kPi, 1e-15);
}

// 45as15 looks 15° from the specular direction toward the normal: θo = 30°, on the mirror side;
// 45as110 ends up on the light's side at θo = 65°; 45as-15 at θo = 60° on the mirror side.
TEST(SpecularCoords, AspecularGeometriesOfTheMultiAngleSet) {
    const double deg = kPi / 180;
    auto view = [&](double as) { return from_specular(aspecular_coords(45 * deg, as * deg)).wo; };
    EXPECT_NEAR(spherical_theta(view(15)), 30 * deg, 1e-12);
    EXPECT_LT(view(15).x, 0);
    EXPECT_NEAR(spherical_theta(view(110)), 65 * deg, 1e-12);
    EXPECT_GT(view(110).x, 0);
    EXPECT_NEAR(spherical_theta(view(-15)), 60 * deg, 1e-12);
    EXPECT_LT(view(-15).x, 0);
    EXPECT_NEAR(std::abs(view(45).y), 0, 1e-15);
}

TEST(HalfDiffCoords, RoundTripsRandomPairs) {
    std::mt19937_64 rng(13);
    double max_err = 0;
    for (int k = 0; k < 100'000; ++k) {
        const Vec3d wi = random_hemisphere(rng), wo = random_hemisphere(rng);
        const HalfDiffCoords<double> hd = to_half_diff(wi, wo);
        const Vec3d h = normalize(wi + wo);
        const DirectionPair<double> back = from_half_diff(hd, std::atan2(h.y, h.x));
        max_err = std::max({max_err, angle_between(back.wi, wi), angle_between(back.wo, wo)});
        ASSERT_LE(hd.theta_h, kPi / 2 + 1e-15);
        ASSERT_LE(hd.theta_d, kPi / 2 + 1e-15);
    }
    EXPECT_LE(max_err, 1e-9);
}

}  // namespace
}  // namespace brdfkit
