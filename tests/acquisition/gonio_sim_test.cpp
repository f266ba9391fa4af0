// The gonio simulator as a machine: trapezoidal move times on the virtual clock, homing, travel
// limits, the arm-separation zone, the SCPI error queue, mechanical faults, the geometry it
// reports to the camera — all driven through the real driver.
#include <brdfkit/acquisition/gonio.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/acquisition/transport_sim.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <optional>

namespace brdfkit {
namespace {

struct Bench {
    std::shared_ptr<VirtualClock> clock = std::make_shared<VirtualClock>();
    std::shared_ptr<GonioSimulator> sim;
    std::optional<Gonio> gonio;

    explicit Bench(GonioSimOptions so = {}, uint64_t seed = 11) {
        sim = std::make_shared<GonioSimulator>(clock, "GONIO-0042", seed, so);
        GonioOptions go;
        go.sleep_ms = [c = clock](int ms) { c->advance_by(ms * 1e-3); };
        auto t = open_simulated_transport(sim);
        EXPECT_TRUE(t);
        auto g = Gonio::open(std::move(*t), go);
        EXPECT_TRUE(g);
        gonio.emplace(std::move(*g));
    }
    Gonio& g() { return *gonio; }
    std::vector<ScpiError> errors() {
        auto e = g().errors();
        EXPECT_TRUE(e);
        return e ? *e : std::vector<ScpiError>{};
    }
};

double triangular(double d, double a) { return 2 * std::sqrt(d / a); }
double trapezoidal(double d, double v, double a) { return d / v + v / a; }

TEST(GonioSim, MoveTimesMatchTrapezoidalProfile) {
    Bench b;
    ASSERT_TRUE(b.g().home());
    const GonioSimOptions& o = b.sim->options();
    struct Case {
        const char* axis;
        double from_deg, to_deg;
        AxisDynamics dyn;
        bool triangular;
    };
    // Arms: 30°/s, 60°/s² → the cruise speed needs 15° of travel; tilt 20°/s, 40°/s² → 10°;
    // rotation 45°/s, 90°/s² → 22.5°.
    const Case cases[] = {
        {"LIGH", 20, 30, o.arm, true},       {"LIGH", 30, 90, o.arm, false},
        {"DET", -20, -40, o.arm, false},     {"DET", -40, -39, o.arm, true},
        {"TILT", 0, 7.5, o.tilt, true},      {"TILT", 7.5, -80, o.tilt, false},
        {"ROT", 0, 22.4, o.rotation, true},  {"ROT", 22.4, -170, o.rotation, false},
    };
    for (const Case& c : cases) {
        const double d = std::abs(c.to_deg - c.from_deg) * kRadPerDeg;
        const double v = c.dyn.max_velocity, a = c.dyn.acceleration;
        ASSERT_EQ(d < v * v / a, c.triangular) << c.axis;
        const double expected = c.triangular ? triangular(d, a) : trapezoidal(d, v, a);
        const double t0 = b.clock->now_s();
        char cmd[64];
        std::snprintf(cmd, sizeof cmd, "%s:POS %.17g", c.axis, c.to_deg);
        ASSERT_TRUE(b.g().write(cmd));
        ASSERT_TRUE(b.g().wait_complete(30000));
        const double measured = b.clock->now_s() - t0;
        std::printf("[ move ] %-4s %8.3f° → %8.3f°  %s  T = %.9f s (formula %.9f s)\n", c.axis, c.from_deg, c.to_deg,
                    c.triangular ? "triangular " : "trapezoidal", measured, expected);
        EXPECT_NEAR(measured, expected, 1e-9) << c.axis;
        EXPECT_NEAR(trapezoidal_move_time(d, c.dyn), expected, 1e-12);
        EXPECT_TRUE(b.errors().empty());
    }
    // Continuity at the boundary between the two cases.
    const double dc = o.arm.max_velocity * o.arm.max_velocity / o.arm.acceleration;
    EXPECT_NEAR(triangular(dc, o.arm.acceleration), trapezoidal(dc, o.arm.max_velocity, o.arm.acceleration), 1e-12);
}

TEST(GonioSim, ProfileMidpointAndBusy) {
    Bench b;
    ASSERT_TRUE(b.g().home());
    ASSERT_TRUE(b.g().set_shutter(true));
    const double t0 = b.clock->now_s();
    ASSERT_TRUE(b.g().write("LIGH:POS 80"));
    const double T = trapezoidal_move_time(60 * kRadPerDeg, b.sim->options().arm);
    EXPECT_EQ(b.sim->sample_geometry(), std::nullopt);  // moving: the camera cannot measure
    b.clock->advance_to(t0 + T / 2);
    auto busy = b.g().busy();
    ASSERT_TRUE(busy);
    EXPECT_TRUE(*busy);
    auto p = b.g().position();
    ASSERT_TRUE(p) << p.error().to_string();
    EXPECT_NEAR(p->light, 50 * kRadPerDeg, 1e-9);  // symmetric profile: half way at T/2
    b.clock->advance_to(t0 + T);
    busy = b.g().busy();
    ASSERT_TRUE(busy);
    EXPECT_FALSE(*busy);
    EXPECT_TRUE(b.sim->sample_geometry().has_value());
}

TEST(GonioSim, ShutterAndSampleChanger) {
    Bench b;
    ASSERT_TRUE(b.g().home());
    // Closed at power-up: no lit spot for the camera, although the arms are at rest.
    auto open = b.g().shutter_open();
    ASSERT_TRUE(open);
    EXPECT_FALSE(*open);
    EXPECT_EQ(b.sim->sample_geometry(), std::nullopt);
    ASSERT_TRUE(b.g().set_shutter(true));
    EXPECT_TRUE(b.sim->sample_geometry().has_value());
    EXPECT_EQ(b.sim->target(), SampleSlot::Sample);

    // The changer takes slot_change_s, during which nothing is imaged and BUSY? says so.
    const double t0 = b.clock->now_s();
    ASSERT_TRUE(b.g().write("SAMP:SLOT REF"));
    EXPECT_EQ(b.sim->sample_geometry(), std::nullopt);
    auto busy = b.g().busy();
    ASSERT_TRUE(busy);
    EXPECT_TRUE(*busy);
    ASSERT_TRUE(b.g().wait_complete(5000));
    EXPECT_NEAR(b.clock->now_s() - t0, b.sim->options().slot_change_s, 0.01);
    EXPECT_EQ(b.sim->target(), SampleSlot::WhiteReference);
    auto slot = b.g().slot();
    ASSERT_TRUE(slot);
    EXPECT_EQ(*slot, SampleSlot::WhiteReference);
    ASSERT_TRUE(b.g().select_slot(SampleSlot::Sample));
    EXPECT_EQ(b.sim->target(), SampleSlot::Sample);

    // Bad arguments are SCPI errors, not crashes; a power cycle closes the shutter.
    ASSERT_TRUE(b.g().write("SOUR:SHUT HALF"));
    auto errs = b.g().errors();
    ASSERT_TRUE(errs);
    ASSERT_EQ(errs->size(), 1u);
    EXPECT_EQ((*errs)[0].code, -224);
    b.sim->unplug();
    b.sim->replug();
    EXPECT_FALSE(b.sim->shutter_open());
}

TEST(GonioSim, HomingRequiredAfterPowerUp) {
    Bench b;
    EXPECT_EQ(b.sim->sample_geometry(), std::nullopt);
    auto p = b.g().position();
    ASSERT_FALSE(p);
    EXPECT_NE(p.error().message.find("not homed"), std::string::npos);
    ASSERT_TRUE(b.g().write("LIGH:POS 30"));
    auto e = b.errors();
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0].code, 101);
    EXPECT_NE(e[0].message.find("not homed"), std::string::npos);
    const GonioPose before = b.sim->true_pose();
    const double t0 = b.clock->now_s();
    ASSERT_TRUE(b.g().home());
    // Homing runs every axis to its switch: the slowest one sets the time.
    double expected = 0;
    const GonioSimOptions& o = b.sim->options();
    const AxisDynamics dyn[4] = {o.arm, o.arm, o.tilt, o.rotation};
    for (GonioAxis a : kGonioAxes)
        expected = std::max(expected, trapezoidal_move_time(o.home[a] - before[a], dyn[int(a)]) + o.homing_search_s);
    EXPECT_NEAR(b.clock->now_s() - t0, expected, 1e-9);
    auto q = b.g().position();
    ASSERT_TRUE(q);
    for (GonioAxis a : kGonioAxes) EXPECT_NEAR((*q)[a], o.home[a], 1e-12);
    EXPECT_TRUE(b.sim->homed());
}

TEST(GonioSim, PowerUpPoseDeterministicForSeed) {
    auto clock = std::make_shared<VirtualClock>();
    GonioSimulator a(clock, "A", 5), b(clock, "B", 5), c(clock, "C", 6);
    EXPECT_EQ(a.true_pose().light, b.true_pose().light);
    EXPECT_EQ(a.true_pose().rotation, b.true_pose().rotation);
    EXPECT_NE(a.true_pose().light, c.true_pose().light);
    EXPECT_GE(GonioKinematics::arm_separation(a.true_pose()), 5 * kRadPerDeg);
}

TEST(GonioSim, TravelLimitRefusedAndErrorQueueSaysWhy) {
    Bench b;
    ASSERT_TRUE(b.g().home());
    auto m = b.g().move_to(GonioPose{100 * kRadPerDeg, -20 * kRadPerDeg, 0, 0});
    ASSERT_FALSE(m);
    EXPECT_EQ(m.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(m.error().message.find("102,\"Target beyond travel limit;LIGHT 100.000 deg outside [-95.000, 95.000]"),
              std::string::npos)
        << m.error().message;
    EXPECT_FALSE(b.sim->busy());
    EXPECT_NEAR(b.sim->true_pose().light, 20 * kRadPerDeg, 1e-12);  // nothing moved

    // The error queue itself, command by command.
    ASSERT_TRUE(b.g().write("TILT:POS -91"));
    ASSERT_TRUE(b.g().write("ROT:POS 1e9"));
    ASSERT_TRUE(b.g().write("ROT:POS abc"));
    ASSERT_TRUE(b.g().write("ROT:POS"));
    ASSERT_TRUE(b.g().write("FOO"));
    ASSERT_TRUE(b.g().write("STOP 1"));
    auto e = b.errors();
    ASSERT_EQ(e.size(), 6u);
    EXPECT_EQ(e[0].code, 102);
    EXPECT_NE(e[0].message.find("TILT -91.000 deg outside [-90.000, 90.000]"), std::string::npos);
    EXPECT_EQ(e[1].code, -222);
    EXPECT_EQ(e[2].code, -104);
    EXPECT_EQ(e[3].code, -109);
    EXPECT_EQ(e[4].code, -113);
    EXPECT_EQ(e[5].code, -108);
    auto empty = b.g().query("SYST:ERR?");
    ASSERT_TRUE(empty);
    EXPECT_EQ(*empty, "0,\"No error\"");
    // Long form and short form are the same command; headers are case-insensitive.
    auto lf = b.g().query("system:error:next?");
    ASSERT_TRUE(lf);
    EXPECT_EQ(*lf, "0,\"No error\"");
    // A full queue ends in -350.
    for (int i = 0; i < 20; ++i) ASSERT_TRUE(b.g().write("NOPE"));
    e = b.errors();
    ASSERT_EQ(e.size(), 16u);
    EXPECT_EQ(e.back().code, -350);
}

TEST(GonioSim, ArmSeparationZoneRefused) {
    Bench b;
    ASSERT_TRUE(b.g().home());  // light 20°, detector -20°
    ASSERT_TRUE(b.g().write("DET:POS 17"));
    auto e = b.errors();
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0].code, 103);
    EXPECT_NE(e[0].message.find("would reach 3.000 deg, minimum 5.000"), std::string::npos) << e[0].message;
    // The arms cannot pass each other either.
    ASSERT_TRUE(b.g().write("DET:POS 40"));
    e = b.errors();
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0].code, 103);

    auto m = b.g().move_to(GonioPose{10 * kRadPerDeg, 8 * kRadPerDeg, 0, 0});
    ASSERT_FALSE(m);
    EXPECT_EQ(m.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(m.error().message.find("103,\"Arm separation violated"), std::string::npos) << m.error().message;
    auto p = b.g().position();
    ASSERT_TRUE(p);
    EXPECT_GE(GonioKinematics::arm_separation(*p), 5 * kRadPerDeg);

    // A sample-frame geometry inside the zone is refused before anything is sent.
    b.sim->clear_transfer_log();
    const Vec3d wi = spherical_direction(40 * kRadPerDeg, 0.0);
    const Vec3d wo = spherical_direction(43 * kRadPerDeg, 0.0);
    auto g = b.g().move_to_geometry({wi, wo});
    ASSERT_FALSE(g);
    EXPECT_EQ(g.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(g.error().message.find("arm-separation zone"), std::string::npos) << g.error().message;
    for (const auto& r : b.sim->transfer_log()) {
        const std::string s(r.data.begin(), r.data.end());
        EXPECT_EQ(s.find(":POS "), std::string::npos) << "a move was sent";
    }

    // Moving both arms across each other's old places in the right order is fine.
    ASSERT_TRUE(b.g().move_to(GonioPose{-30 * kRadPerDeg, -60 * kRadPerDeg, 0, 0}));
    ASSERT_TRUE(b.g().move_to(GonioPose{60 * kRadPerDeg, 50 * kRadPerDeg, 0, 0}));
}

TEST(GonioSim, LimitSwitchFaultReported) {
    Bench b;
    ASSERT_TRUE(b.g().home());
    b.sim->set_faults(*parse_fault_rules("limit-hit@0"));
    auto m = b.g().move_to(GonioPose{60 * kRadPerDeg, -20 * kRadPerDeg, 0, 0});
    ASSERT_FALSE(m);
    EXPECT_EQ(m.error().code, ErrorCode::MechanicalFault);
    EXPECT_NE(m.error().message.find("104,\"Limit switch hit;LIGHT stopped at"), std::string::npos) << m.error().message;
    EXPECT_FALSE(b.sim->homed());
    ASSERT_TRUE(b.g().home());
    ASSERT_TRUE(b.g().move_to(GonioPose{60 * kRadPerDeg, -20 * kRadPerDeg, 0, 0}));
}

TEST(GonioSim, LostStepsDetectedByPositionCheck) {
    Bench b;
    ASSERT_TRUE(b.g().home());
    b.sim->set_faults(*parse_fault_rules("lost-steps@0"));
    auto m = b.g().move_to(GonioPose{20 * kRadPerDeg, -20 * kRadPerDeg, 10 * kRadPerDeg, 0});
    ASSERT_FALSE(m);
    EXPECT_EQ(m.error().code, ErrorCode::MechanicalFault);
    EXPECT_NE(m.error().message.find("lost steps: tilt at"), std::string::npos) << m.error().message;
    const double off = std::abs(b.sim->true_pose().tilt - 10 * kRadPerDeg) / kRadPerDeg;
    EXPECT_GE(off, 0.05);
    EXPECT_LE(off, 0.5);
}

TEST(GonioSim, MoveToGeometryReachesIt) {
    Bench b;
    ASSERT_TRUE(b.g().home());
    ASSERT_TRUE(b.g().set_shutter(true));
    // Exact: the simulator's own forward kinematics sees the requested pair.
    const SpecularCoords<double> c{45 * kRadPerDeg, 30 * kRadPerDeg, 60 * kRadPerDeg};
    const DirectionPair<double> want = from_specular(c, 0.7);
    auto pose = b.g().move_to_geometry(want, AzimuthMode::Exact);
    ASSERT_TRUE(pose) << pose.error().to_string();
    auto seen = b.sim->sample_geometry();
    ASSERT_TRUE(seen);
    EXPECT_LT(length(seen->wi - want.wi), 1e-9);
    EXPECT_LT(length(seen->wo - want.wo), 1e-9);

    // Isotropic: the rotation stays; θi, θo and Δφ are what was asked.
    const double rot = b.sim->true_pose().rotation;
    const DirectionPair<double> want2 = from_specular(SpecularCoords<double>{70 * kRadPerDeg, 60 * kRadPerDeg, 1.5});
    auto pose2 = b.g().move_to_geometry(want2, AzimuthMode::Isotropic);
    ASSERT_TRUE(pose2) << pose2.error().to_string();
    EXPECT_EQ(b.sim->true_pose().rotation, rot);
    seen = b.sim->sample_geometry();
    ASSERT_TRUE(seen);
    EXPECT_NEAR(seen->wi.z, want2.wi.z, 1e-9);
    EXPECT_NEAR(seen->wo.z, want2.wo.z, 1e-9);
    EXPECT_NEAR(dot(seen->wi, seen->wo), dot(want2.wi, want2.wo), 1e-9);
}

TEST(GonioSim, ResetStopsMotionKeepsHoming) {
    Bench b;
    ASSERT_TRUE(b.g().home());
    ASSERT_TRUE(b.g().write("ROT:POS 170"));
    b.clock->advance_by(0.5);
    ASSERT_TRUE(b.g().reset());
    EXPECT_FALSE(b.sim->busy());
    EXPECT_TRUE(b.sim->homed());
    const double stopped = b.sim->true_pose().rotation;
    EXPECT_GT(stopped, 0);
    EXPECT_LT(stopped, 170 * kRadPerDeg);
}

}  // namespace
}  // namespace brdfkit
