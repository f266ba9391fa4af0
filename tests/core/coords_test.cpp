#include <brdfkit/core/coords.h>

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

namespace brdfkit {
namespace {

constexpr double kPi = std::numbers::pi;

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
    RecordProperty("max_direction_error_rad", std::to_string(max_dir_err));
    RecordProperty("max_coordinate_error_rad", std::to_string(max_coord_err));
    EXPECT_LE(max_dir_err, 1e-9);
    EXPECT_LE(max_coord_err, 1e-9);
}

}  // namespace
}  // namespace brdfkit
