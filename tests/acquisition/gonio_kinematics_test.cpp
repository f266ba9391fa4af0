// Gonio geometry: forward/inverse kinematics round trips, coverage of the isotropic domain,
// the arm-separation zone, travel limits, the trapezoidal profile maths.
#include <brdfkit/acquisition/gonio_kinematics.h>
#include <brdfkit/core/angles.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

namespace brdfkit {
namespace {


Vec3d random_hemisphere(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0, 1);
    const double z = 1e-6 + (1 - 1e-6) * u(rng);  // uniform in solid angle, strictly above the horizon
    const double phi = 2 * kPi * u(rng);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    return {r * std::cos(phi), r * std::sin(phi), z};
}

double max_diff(const DirectionPair<double>& a, const DirectionPair<double>& b) {
    return std::max(length(a.wi - b.wi), length(a.wo - b.wo));
}

TEST(GonioKinematics, ForwardAtRestIsInPlaneMirror) {
    const GonioKinematics k;
    for (double a_deg : {0.0, 10.0, 45.0, 80.0}) {
        const double a = a_deg * kRadPerDeg;
        const auto d = k.forward(GonioPose{a, -a, 0, 0});
        EXPECT_NEAR(d.wi.x, std::sin(a), 1e-15);
        EXPECT_NEAR(d.wi.y, 0, 1e-15);
        EXPECT_NEAR(d.wi.z, std::cos(a), 1e-15);
        EXPECT_NEAR(d.wo.x, -std::sin(a), 1e-15);
        EXPECT_NEAR(d.wo.z, std::cos(a), 1e-15);
    }
    // Tilt lifts the normal out of the arm plane: cos θ = cos τ cos α.
    const auto d = k.forward(GonioPose{30 * kRadPerDeg, -50 * kRadPerDeg, 40 * kRadPerDeg, 1.0});
    EXPECT_NEAR(d.wi.z, std::cos(40 * kRadPerDeg) * std::cos(30 * kRadPerDeg), 1e-15);
    EXPECT_NEAR(d.wo.z, std::cos(40 * kRadPerDeg) * std::cos(50 * kRadPerDeg), 1e-15);
}

TEST(GonioKinematics, ArmSeparationIsAngleBetweenDirections) {
    const GonioKinematics k;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0, 1);
    for (int i = 0; i < 2000; ++i) {
        GonioPose p;
        p.detector = (-89 + 170 * u(rng)) * kRadPerDeg;
        p.light = p.detector + (5 + u(rng) * (89 - p.detector / kRadPerDeg - 5)) * kRadPerDeg;
        p.tilt = (-90 + 180 * u(rng)) * kRadPerDeg;
        p.rotation = (-185 + 370 * u(rng)) * kRadPerDeg;
        const auto d = k.forward(p);
        EXPECT_NEAR(angle_between(d.wi, d.wo), p.light - p.detector, 1e-12);
    }
}

TEST(GonioKinematics, RoundTripRandomReachablePairs) {
    const GonioKinematics k;
    std::mt19937_64 rng(20240601);
    std::uniform_real_distribution<double> u(0, 1);
    double worst = 0, worst_iso = 0;
    int n = 0;
    while (n < 20000) {
        const DirectionPair<double> want{random_hemisphere(rng), random_hemisphere(rng)};
        if (angle_between(want.wi, want.wo) < k.config().min_arm_separation) continue;
        ++n;
        GonioPose current;
        current.rotation = (-180 + 360 * u(rng)) * kRadPerDeg;
        auto pose = k.inverse(want, current, AzimuthMode::Exact);
        ASSERT_TRUE(pose) << pose.error().to_string();
        ASSERT_TRUE(k.check_pose(*pose));
        const auto got = k.forward(*pose);
        worst = std::max(worst, max_diff(got, want));
        // Nearest equivalent rotation inside the travel: the turn the other way is either
        // longer or beyond the limit.
        const double delta = pose->rotation - current.rotation;
        const double other = pose->rotation - std::copysign(2 * kPi, delta);
        EXPECT_TRUE(std::abs(delta) <= kPi + 1e-12 || !k.config().rotation.contains(other))
            << pose->rotation << " from " << current.rotation;

        // Isotropic: rotation untouched; θi, θo and Δφ (via ωi·ωo) preserved.
        auto iso = k.inverse(want, current, AzimuthMode::Isotropic);
        ASSERT_TRUE(iso);
        EXPECT_EQ(iso->rotation, current.rotation);
        const auto gi = k.forward(*iso);
        worst_iso = std::max({worst_iso, std::abs(gi.wi.z - want.wi.z), std::abs(gi.wo.z - want.wo.z),
                              std::abs(dot(gi.wi, gi.wo) - dot(want.wi, want.wo))});
    }
    std::printf("[ kinematics ] %d random pairs: max |forward(inverse(w)) - w| = %.3g (exact), %.3g (isotropic)\n",
                n, worst, worst_iso);
    EXPECT_LT(worst, 1e-9);
    EXPECT_LT(worst_iso, 1e-9);
}

TEST(GonioKinematics, WholeIsotropicDomainOutsideZoneReachable) {
    const GonioKinematics k;
    std::vector<double> thetas;
    for (double t = 0; t < 89; t += 2.5) thetas.push_back(t);
    for (double t : {89.0, 89.9, 89.999, 90 - 1e-6}) thetas.push_back(t);
    int reachable = 0, zone = 0;
    double worst = 0;
    for (double ti : thetas)
        for (double to : thetas)
            for (double dphi = 0; dphi <= 180 + 1e-9; dphi += 5) {
                const DirectionPair<double> want{spherical_direction(ti * kRadPerDeg, 0.0),
                                                 spherical_direction(to * kRadPerDeg, dphi * kRadPerDeg)};
                const double gamma = angle_between(want.wi, want.wo);
                // Exactly on the 5° boundary (θi 15°, θo 20°, Δφ 0 ...) either answer is right.
                if (std::abs(gamma - k.config().min_arm_separation) < 1e-12) continue;
                auto pose = k.inverse(want, GonioPose{}, AzimuthMode::Exact);
                if (gamma < k.config().min_arm_separation) {
                    ++zone;
                    ASSERT_FALSE(pose);
                    EXPECT_NE(pose.error().message.find("arm-separation zone"), std::string::npos);
                    continue;
                }
                ASSERT_TRUE(pose) << "θi " << ti << " θo " << to << " Δφ " << dphi << ": " << pose.error().message;
                ++reachable;
                worst = std::max(worst, max_diff(k.forward(*pose), want));
            }
    std::printf("[ kinematics ] domain grid: %d geometries reachable, %d inside the 5° zone, max error %.3g\n",
                reachable, zone, worst);
    EXPECT_LT(worst, 1e-9);
    EXPECT_GT(reachable, 30000);
}

TEST(GonioKinematics, SeparationZoneBoundary) {
    const GonioKinematics k;
    const double sep = k.config().min_arm_separation;
    const Vec3d wi = spherical_direction(30 * kRadPerDeg, 0.3);
    // ωo at an angle just inside / just outside the zone from ωi, rotated about an axis ⟂ ωi.
    const Vec3d axis = normalize(cross(wi, Vec3d{0, 0, 1}));
    auto rotate = [&](double angle) {
        return wi * std::cos(angle) + cross(axis, wi) * std::sin(angle) + axis * (dot(axis, wi) * (1 - std::cos(angle)));
    };
    auto inside = k.inverse({wi, rotate(sep - 1e-6)});
    ASSERT_FALSE(inside);
    EXPECT_EQ(inside.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(inside.error().message.find("5.000° minimum"), std::string::npos) << inside.error().message;
    auto outside = k.inverse({wi, rotate(sep + 1e-6)});
    ASSERT_TRUE(outside) << outside.error().to_string();
    EXPECT_NEAR(GonioKinematics::arm_separation(*outside), sep + 1e-6, 1e-9);
    // Retro-reflection itself.
    EXPECT_FALSE(k.inverse({wi, wi}));
}

TEST(GonioKinematics, RefusesBadDirections) {
    const GonioKinematics k;
    const Vec3d up{0, 0, 1};
    const Vec3d ok = spherical_direction(40 * kRadPerDeg, 0.0);
    auto below = k.inverse({Vec3d{0.6, 0, -0.8}, up});
    ASSERT_FALSE(below);
    EXPECT_NE(below.error().message.find("below the sample's horizon"), std::string::npos);
    auto horizon = k.inverse({ok, Vec3d{1, 0, 0}});
    ASSERT_FALSE(horizon);
    auto nonunit = k.inverse({Vec3d{0, 0, 2}, ok});
    ASSERT_FALSE(nonunit);
    EXPECT_NE(nonunit.error().message.find("not a unit vector"), std::string::npos);
    auto nan = k.inverse({Vec3d{NAN, 0, 1}, ok});
    ASSERT_FALSE(nan);
    EXPECT_NE(nan.error().message.find("not finite"), std::string::npos);
}

TEST(GonioKinematics, CheckPoseNamesAxisAndRange) {
    const GonioKinematics k;
    auto r = k.check_pose(GonioPose{96 * kRadPerDeg, 0, 0, 0});
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("light arm at 96.000° is outside its travel [-95.000°, 95.000°]"),
              std::string::npos)
        << r.error().message;
    r = k.check_pose(GonioPose{0, 0, 0, 190 * kRadPerDeg});
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("rotation at 190.000° is outside"), std::string::npos) << r.error().message;
    r = k.check_pose(GonioPose{10 * kRadPerDeg, 7 * kRadPerDeg, 0, 0});
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("arm separation 3.000°"), std::string::npos) << r.error().message;
    EXPECT_TRUE(k.check_pose(GonioPose{10 * kRadPerDeg, 5 * kRadPerDeg, 0, 0}));
    EXPECT_FALSE(k.check_pose(GonioPose{0, 0, NAN, 0}));
}

TEST(GonioKinematics, TrapezoidalProfile) {
    const AxisDynamics dyn{30 * kRadPerDeg, 60 * kRadPerDeg};
    const double dc = dyn.max_velocity * dyn.max_velocity / dyn.acceleration;  // 15°
    EXPECT_EQ(trapezoidal_move_time(0, dyn), 0);
    EXPECT_NEAR(trapezoidal_move_time(dc, dyn), 2 * std::sqrt(dc / dyn.acceleration), 1e-12);
    EXPECT_NEAR(trapezoidal_move_time(-90 * kRadPerDeg, dyn), 3.5, 1e-12);  // 90/30 + 30/60
    EXPECT_NEAR(trapezoidal_move_time(5 * kRadPerDeg, dyn), 2 * std::sqrt(5.0 / 60), 1e-12);
    for (double d_deg : {1.0, 15.0, 40.0, 180.0}) {
        const double d = d_deg * kRadPerDeg;
        const double T = trapezoidal_move_time(d, dyn);
        EXPECT_NEAR(trapezoidal_travelled(d, dyn, T / 2), d / 2, 1e-12);
        EXPECT_EQ(trapezoidal_travelled(d, dyn, T), d);
        EXPECT_EQ(trapezoidal_travelled(d, dyn, -1), 0);
        double prev = 0, max_v = 0;
        for (int i = 1; i <= 1000; ++i) {
            const double t = T * i / 1000;
            const double s = trapezoidal_travelled(d, dyn, t);
            EXPECT_GE(s, prev - 1e-15);
            max_v = std::max(max_v, (s - prev) / (T / 1000));
            prev = s;
        }
        EXPECT_LE(max_v, dyn.max_velocity * (1 + 1e-9));
    }
}

}  // namespace
}  // namespace brdfkit
