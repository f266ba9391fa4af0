// Measurement planner: the multi-angle set, the uniform grid (singular lines, domain,
// unreachable geometries), ordering vs given order vs the MST lower bound, the move-time model,
// plan file round trip and rejection of malformed files.
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/core/angles.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <tuple>

#include <unistd.h>

namespace brdfkit {
namespace {


double angle_between(const Vec3d& a, const Vec3d& b) { return 2 * std::atan2(length(a - b), length(a + b)); }

std::filesystem::path temp_file(const std::string& name) {
    return std::filesystem::temp_directory_path() / ("brdfkit_plan_test_" + std::to_string(::getpid()) + "_" + name);
}

TEST(Plan, MultiAngleSetHasElevenReachablePositions) {
    const GonioKinematics k;
    PlanOptions o;
    o.kind = PlanKind::MultiAngle;
    auto plan = make_plan(o, k, default_plan_motion());
    ASSERT_TRUE(plan) << plan.error().to_string();
    EXPECT_EQ(plan->kind, "multiangle");
    EXPECT_TRUE(plan->unreachable.empty());
    ASSERT_EQ(plan->positions.size(), 11u);
    const std::map<std::string, std::pair<double, double>> want = {
        {"45as-15", {45, -15}}, {"45as15", {45, 15}}, {"45as25", {45, 25}}, {"45as45", {45, 45}},
        {"45as75", {45, 75}},   {"45as110", {45, 110}}, {"15as-45", {15, -45}}, {"15as-15", {15, -15}},
        {"15as15", {15, 15}},   {"15as45", {15, 45}},   {"15as80", {15, 80}}};
    std::set<std::string> seen;
    for (const PlannedGeometry& p : plan->positions) {
        ASSERT_TRUE(want.count(p.label)) << p.label;
        seen.insert(p.label);
        const auto [inc, as] = want.at(p.label);
        // What the pose really produces: incidence angle, aspecular angle from the mirror direction.
        const SpecularCoordsd c = to_specular(p.dirs.wi, p.dirs.wo);
        EXPECT_NEAR(c.sigma, inc * kRadPerDeg, 1e-9) << p.label;
        EXPECT_NEAR(c.vartheta, std::abs(as) * kRadPerDeg, 1e-9) << p.label;
        // In the plane of incidence; positive aspecular toward the normal/light (φ = 0), negative
        // toward grazing (φ = π): compare θo with the from_specular construction.
        const DirectionPair<double> ref = from_specular(aspecular_coords(inc * kRadPerDeg, as * kRadPerDeg));
        EXPECT_NEAR(std::sin(c.phi), 0, 1e-9) << p.label;
        EXPECT_NEAR(std::cos(c.phi), as >= 0 ? 1 : -1, 1e-9) << p.label;
        EXPECT_NEAR(p.dirs.wo.z, ref.wo.z, 1e-9) << p.label;
        EXPECT_NEAR(dot(p.dirs.wi, p.dirs.wo), dot(ref.wi, ref.wo), 1e-9) << p.label;
        // 45as45 sees along the normal; 45as110 is 65° from the normal on the light's side.
        if (p.label == "45as45") {
            EXPECT_NEAR(p.dirs.wo.z, 1, 1e-9);
        }
        if (p.label == "45as110") {
            EXPECT_NEAR(std::acos(p.dirs.wo.z), 65 * kRadPerDeg, 1e-7);
        }
        EXPECT_TRUE(k.check_pose(p.pose));
    }
    EXPECT_EQ(seen.size(), 11u);
    EXPECT_LE(plan->motor_time_s, plan->motor_time_given_order_s + 1e-9);
    EXPECT_GE(plan->motor_time_s, plan->motor_time_lower_bound_s - 1e-9);
}

TEST(Plan, MoveTimeIsSymmetricAndZeroForIdenticalPoses) {
    const PlanMotion m = default_plan_motion();
    const GonioPose a{0.3, -0.2, 0.1, 0.5}, b{-0.4, -0.9, 0.6, -1.0};
    EXPECT_EQ(move_time_s(a, a, m), 0.0);
    EXPECT_DOUBLE_EQ(move_time_s(a, b, m), move_time_s(b, a, m));
    // Max over axes: the rotation alone moving 1.5 rad at 45°/s, 90°/s² takes d/v + v/a.
    const GonioPose c{a.light, a.detector, a.tilt, a.rotation + 1.5};
    const double v = 45 * kRadPerDeg, acc = 90 * kRadPerDeg;
    EXPECT_NEAR(move_time_s(a, c, m), 1.5 / v + v / acc, 1e-12);
    EXPECT_GE(move_time_s(a, b, m), trapezoidal_move_time(0.7, m.axes[0]));
}

class UniformPlan : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        auto p = make_plan(PlanOptions{}, GonioKinematics{}, default_plan_motion());
        ASSERT_TRUE(p) << p.error().to_string();
        plan_ = new MeasurementPlan(std::move(*p));
    }
    static void TearDownTestSuite() { delete plan_; }
    static MeasurementPlan* plan_;
};
MeasurementPlan* UniformPlan::plan_ = nullptr;

TEST_F(UniformPlan, NoDuplicatesAllInDomain) {
    const MeasurementPlan& plan = *plan_;
    EXPECT_EQ(plan.kind, "uniform");
    ASSERT_GT(plan.positions.size(), 100u);
    std::set<std::tuple<long, long, long>> keys;
    int on_singular = 0;
    const double cos_max = std::cos(85 * kRadPerDeg);
    auto check_unique = [&](const SpecularCoordsd& c, const std::string& label) {
        const bool singular = c.sigma < 1e-12 || c.vartheta < 1e-12;
        const double phi = singular ? 0.0 : c.phi;  // φ does not matter on the singular lines
        const auto key = std::make_tuple(std::lround(c.sigma * 1e9), std::lround(c.vartheta * 1e9), std::lround(phi * 1e9));
        EXPECT_TRUE(keys.insert(key).second) << "duplicate geometry " << label << " " << c.to_string();
        return singular;
    };
    for (const PlannedGeometry& p : plan.positions) {
        if (check_unique(p.coords, p.label)) ++on_singular;
        EXPECT_GT(cos_theta_o(p.coords), cos_max) << p.label;
        EXPECT_GT(p.dirs.wo.z, cos_max - 1e-12) << p.label;
        EXPECT_LE(p.coords.sigma, 85 * kRadPerDeg + 1e-12);
        // The pose reproduces the requested geometry (isotropic: up to φ → −φ).
        const SpecularCoordsd c = to_specular(p.dirs.wi, p.dirs.wo);
        EXPECT_NEAR(c.sigma, p.coords.sigma, 1e-9) << p.label;
        EXPECT_NEAR(c.vartheta, p.coords.vartheta, 1e-9) << p.label;
        if (std::sin(c.sigma) * std::sin(c.vartheta) > 1e-6) {
            EXPECT_NEAR(fold_phi(c.phi), p.coords.phi, 1e-7) << p.label;
        }
    }
    for (const UnreachableGeometry& u : plan.unreachable) check_unique(u.coords, u.label);
    // σ = 0 row: 12 ϑ nodes, 1 φ each (in domain: ϑ < 85°); ϑ = 0 column: 9 more σ nodes.
    EXPECT_GT(on_singular, 9);
    EXPECT_LT(on_singular, 10 + 12);
}

TEST_F(UniformPlan, UnreachableOnlyNearRetroReflection) {
    const MeasurementPlan& plan = *plan_;
    ASSERT_FALSE(plan.unreachable.empty());
    const double min_sep = GonioKinematics{}.config().min_arm_separation;
    for (const UnreachableGeometry& u : plan.unreachable) {
        EXPECT_FALSE(u.reason.empty()) << u.label;
        const DirectionPair<double> d = from_specular(u.coords);
        EXPECT_LT(angle_between(d.wi, d.wo), min_sep + 1e-9) << u.label << ": " << u.reason;
    }
    // And every reachable one is outside the separation zone.
    for (const PlannedGeometry& p : plan.positions)
        EXPECT_GE(angle_between(p.dirs.wi, p.dirs.wo), min_sep - 1e-9) << p.label;
    std::printf("[plan] uniform 10x12x8: %zu positions, %zu unreachable (coverage %.4f); first reason: %s\n",
                plan.positions.size(), plan.unreachable.size(), plan.coverage(), plan.unreachable[0].reason.c_str());
}

TEST_F(UniformPlan, OrderedTimeBetweenBoundAndGivenOrder) {
    const MeasurementPlan& plan = *plan_;
    double sum = 0;
    GonioPose prev = default_plan_motion().home;
    for (const PlannedGeometry& p : plan.positions) {
        EXPECT_NEAR(p.move_s, move_time_s(prev, p.pose, default_plan_motion()), 1e-12);
        sum += p.move_s;
        prev = p.pose;
    }
    EXPECT_NEAR(sum, plan.motor_time_s, 1e-6);
    EXPECT_LE(plan.motor_time_s, plan.motor_time_given_order_s);
    EXPECT_GE(plan.motor_time_s, plan.motor_time_lower_bound_s);
    EXPECT_GT(plan.motor_time_lower_bound_s, 0);
    // The ordering must actually help on a raster-ordered grid.
    EXPECT_LT(plan.motor_time_s, 0.9 * plan.motor_time_given_order_s);
    std::printf("[plan] uniform motor time: given order %.1f s, ordered %.1f s, MST lower bound %.1f s "
                "(ordered/bound %.3f)\n",
                plan.motor_time_given_order_s, plan.motor_time_s, plan.motor_time_lower_bound_s,
                plan.motor_time_s / plan.motor_time_lower_bound_s);
}

TEST(Plan, LowerBoundIsExactForPointsOnALine) {
    // Rotation-only moves along a line with home at one end: the MST is the sorted path itself,
    // so the bound equals the optimal motor time exactly (checks Prim, including the home node).
    PlanMotion m = default_plan_motion();
    m.home = GonioPose{0.3, -0.3, 0, 0};
    std::vector<GonioPose> poses;
    for (int i : {5, 1, 4, 2, 3}) poses.push_back({0.3, -0.3, 0, 0.2 * i});
    double path = 0;
    for (int i = 1; i <= 5; ++i) path += move_time_s({0.3, -0.3, 0, 0.2 * (i - 1)}, {0.3, -0.3, 0, 0.2 * i}, m);
    EXPECT_NEAR(motor_time_lower_bound_s(poses, m), path, 1e-12);
}

TEST(Plan, MirrorDenseStaysNearTheMirror) {
    PlanOptions o;
    o.kind = PlanKind::MirrorDense;
    o.n_sigma = 5, o.n_vartheta = 6, o.n_phi = 4;
    auto plan = make_plan(o, GonioKinematics{}, default_plan_motion());
    ASSERT_TRUE(plan) << plan.error().to_string();
    ASSERT_FALSE(plan->positions.empty());
    for (const auto& p : plan->positions) EXPECT_LE(p.coords.vartheta, 10 * kRadPerDeg + 1e-12);
    // σ = 0 with ϑ ≤ 10° is inside the 5° separation cone only for ϑ < 5°: those are reported.
    for (const auto& u : plan->unreachable) EXPECT_FALSE(u.reason.empty());
    // Grid before the domain cut: σ = 0 → 6 ϑ nodes (one φ); each of 4 σ > 0 rows → ϑ = 0 once +
    // 5 ϑ nodes × 4 φ. Only σ = 85° with φ toward grazing can leave the domain (θo up to 95°).
    const size_t total = plan->positions.size() + plan->unreachable.size();
    EXPECT_LE(total, size_t(6 + 4 * 21));
    EXPECT_GE(total, size_t(6 + 3 * 21));
}

TEST(Plan, RejectsBadOptionsAndLabels) {
    PlanOptions o;
    o.n_vartheta = 1;
    EXPECT_FALSE(make_plan(o, GonioKinematics{}, default_plan_motion()));
    o = {};
    o.n_sigma = 100000;
    EXPECT_FALSE(make_plan(o, GonioKinematics{}, default_plan_motion()));
    auto bad = plan_from_geometries({{aspecular_coords(0.5, 0.2), "a,b"}}, GonioKinematics{}, default_plan_motion(), {});
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().message.find("a,b"), std::string::npos);
    EXPECT_TRUE(parse_plan_kind("mirror-dense"));
    EXPECT_FALSE(parse_plan_kind("spiral"));
}

TEST(Plan, WriteReadRoundTrip) {
    PlanOptions o;
    o.n_sigma = 4, o.n_vartheta = 5, o.n_phi = 3;
    const GonioKinematics k;
    const PlanMotion m = default_plan_motion();
    auto plan = make_plan(o, k, m);
    ASSERT_TRUE(plan) << plan.error().to_string();
    ASSERT_FALSE(plan->unreachable.empty());
    const auto file = temp_file("roundtrip.csv");
    ASSERT_TRUE(write_plan(*plan, file));
    auto back = read_plan(file, k, m);
    std::filesystem::remove(file);
    ASSERT_TRUE(back) << back.error().to_string();
    EXPECT_EQ(back->kind, plan->kind);
    ASSERT_EQ(back->positions.size(), plan->positions.size());
    ASSERT_EQ(back->unreachable.size(), plan->unreachable.size());
    for (size_t i = 0; i < plan->positions.size(); ++i) {
        const auto& a = plan->positions[i];
        const auto& b = back->positions[i];
        EXPECT_EQ(a.label, b.label);
        for (GonioAxis ax : kGonioAxes) EXPECT_NEAR(a.pose[ax], b.pose[ax], 1e-10);
        EXPECT_NEAR(a.coords.vartheta, b.coords.vartheta, 1e-10);
        EXPECT_NEAR(a.move_s, b.move_s, 1e-9);
        EXPECT_LT(length(a.dirs.wo - b.dirs.wo), 1e-10);
    }
    for (size_t i = 0; i < plan->unreachable.size(); ++i) {
        EXPECT_EQ(back->unreachable[i].label, plan->unreachable[i].label);
        EXPECT_EQ(back->unreachable[i].reason, plan->unreachable[i].reason);
    }
    EXPECT_NEAR(back->motor_time_s, plan->motor_time_s, 1e-6);
    EXPECT_NEAR(back->motor_time_given_order_s, plan->motor_time_given_order_s, 1e-9);
    EXPECT_NEAR(back->motor_time_lower_bound_s, plan->motor_time_lower_bound_s, 1e-6);
}

TEST(Plan, MalformedFilesRejectedWithFileAndLine) {
    PlanOptions o;
    o.kind = PlanKind::MultiAngle;
    const GonioKinematics k;
    const PlanMotion m = default_plan_motion();
    auto plan = make_plan(o, k, m);
    ASSERT_TRUE(plan);
    const std::string good = serialize_plan(*plan);
    ASSERT_TRUE(parse_plan(good, "good.csv", k, m));
    auto line_start = [&](int line) {  // 1-based
        size_t p = 0;
        for (int i = 1; i < line; ++i) p = good.find('\n', p) + 1;
        return p;
    };
    struct Case {
        std::string text;
        std::string expect;  // substring of the message
    };
    std::vector<Case> cases;
    cases.push_back({"", "line 1"});
    cases.push_back({"hello\n", "line 1"});
    { std::string t = good; t.replace(line_start(1), 17, "# brdfkit-plan v9"); cases.push_back({t, "line 1"}); }
    { std::string t = good; t.insert(line_start(4), "x"); cases.push_back({t, "line 4"}); }  // bad index or number
    {  // a number garbled in row 3 (line 5): replace its light column
        std::string t = good;
        const size_t s = line_start(5);
        const size_t e = t.find('\n', s);
        std::string row = t.substr(s, e - s);
        size_t c = 0;
        for (int i = 0; i < 9; ++i) c = row.find(',', c) + 1;  // start of column 9 (light)
        row.replace(c, row.find(',', c) - c, "1e400");
        t.replace(s, e - s, row);
        cases.push_back({t, "line 5"});
    }
    {  // a pose that no longer matches its directions (tilt changed) in row 6 (line 8)
        std::string t = good;
        const size_t s = line_start(8);
        const size_t e = t.find('\n', s);
        std::string row = t.substr(s, e - s);
        size_t c = 0;
        for (int i = 0; i < 11; ++i) c = row.find(',', c) + 1;  // column 11 (tilt)
        row.replace(c, row.find(',', c) - c, "12.5");
        t.replace(s, e - s, row);
        cases.push_back({t, "line 8"});
    }
    { std::string t = good.substr(0, line_start(7)); cases.push_back({t, "header announces"}); }  // truncated
    { std::string t = good; t.insert(line_start(6), "6,x,1,2,3\n"); cases.push_back({t, "line 6"}); }
    for (const Case& c : cases) {
        const auto file = temp_file("bad.csv");
        {
            std::ofstream f(file, std::ios::binary);
            f << c.text;
        }
        auto r = read_plan(file, k, m);
        std::filesystem::remove(file);
        ASSERT_FALSE(r) << "accepted: " << c.text.substr(0, 200);
        EXPECT_EQ(r.error().code, ErrorCode::Malformed) << r.error().to_string();
        EXPECT_NE(r.error().message.find(file.string()), std::string::npos) << r.error().message;
        EXPECT_NE(r.error().message.find(c.expect), std::string::npos) << r.error().message;
    }
    EXPECT_FALSE(read_plan(temp_file("does_not_exist.csv"), k, m));
}

}  // namespace
}  // namespace brdfkit
