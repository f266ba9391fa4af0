// gonio_usb_test.cpp — the gonio driver (gonio.h) over the real libusb transport, with the gonio
// simulator (gonio_sim.h) answering through umockdev; and a small measurement with gonio and
// camera together on one virtual bench. Faults: stall, timeout with the abort-and-drain
// sequence, unplug and replug (re-enumerate by VID:PID and serial, re-home, verify).
#include "umockdev_bench.h"

#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/acquisition/device_ids.h>
#include <brdfkit/acquisition/gonio.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/acquisition/transport.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace brdfkit::test {
namespace {

// USBTMC class requests (docs/gonio.md#usbtmc-framing).
constexpr uint8_t kInitiateAbortBulkOut = 1, kCheckAbortBulkOutStatus = 2, kInitiateAbortBulkIn = 3,
                  kCheckAbortBulkInStatus = 4;

DirectionPair<double> geometry_deg(double theta_i_deg, double theta_o_deg, double phi_o_deg) {
    const double ti = theta_i_deg * kRadPerDeg, to = theta_o_deg * kRadPerDeg, po = phi_o_deg * kRadPerDeg;
    return {Vec3<double>(std::sin(ti), 0.0, std::cos(ti)),
            Vec3<double>(std::sin(to) * std::cos(po), std::sin(to) * std::sin(po), std::cos(to))};
}

GonioPose pose_deg(double light, double detector, double tilt, double rotation) {
    return {light * kRadPerDeg, detector * kRadPerDeg, tilt * kRadPerDeg, rotation * kRadPerDeg};
}

double max_axis_error(const GonioPose& a, const GonioPose& b) {
    double e = 0;
    for (GonioAxis axis : kGonioAxes) e = std::max(e, std::abs(a[axis] - b[axis]));
    return e;
}

class UmockdevGonio : public ::testing::Test {
  protected:
    void SetUp() override {
        if (const std::string why = umockdev_unavailable_reason(); !why.empty()) GTEST_SKIP() << why;
        bench_ = std::make_unique<UmockdevBench>();
        clock_ = std::make_shared<VirtualClock>();
        sim_ = std::make_shared<GonioSimulator>(clock_, "GONIO-0001", 7);
        id_ = bench_->add_device(sim_, 3);
    }
    void TearDown() override { bench_.reset(); }

    // Enumerates by VID:PID, checks the serial is there, opens it through libusb.
    Result<Gonio> open_gonio() {
        auto found = enumerate_usb_devices(kGonioVendorId, kGonioProductId);
        if (!found) return found.error();
        bool seen = false;
        for (const UsbDeviceInfo& info : *found) seen |= info.serial == "GONIO-0001";
        if (!seen) return unexpected(ErrorCode::NotFound, "GONIO-0001 not enumerated");
        auto transport = open_usb_transport({kGonioVendorId, kGonioProductId, "GONIO-0001", {0}});
        if (!transport) return transport.error();
        GonioOptions options;
        // Real-time waits under umockdev: 1 s per transfer is ample for a socket round trip and
        // keeps the timeout tests short. Motion waits come from the move times (virtual).
        options.timeouts = {100, 30000, 1000};
        return Gonio::open(std::move(*transport), options);
    }

    std::unique_ptr<UmockdevBench> bench_;
    std::shared_ptr<VirtualClock> clock_;
    std::shared_ptr<GonioSimulator> sim_;
    int id_ = -1;
};

TEST_F(UmockdevGonio, IdentifiesHomesAndMoves) {
    auto gonio = open_gonio();
    ASSERT_TRUE(gonio.has_value()) << gonio.error().to_string();
    EXPECT_EQ(gonio->describe(), "usb 1-3 1209:b0a1 serial GONIO-0001");
    EXPECT_GE(bench_->stats(id_).clear_halts, 2) << "bulk OUT and IN are reset at open";
    auto id = gonio->identify();
    ASSERT_TRUE(id.has_value()) << id.error().to_string();
    EXPECT_EQ(id->serial, "GONIO-0001");
    EXPECT_EQ(id->manufacturer, "brdfkit");
    std::printf("gonio: %s\n", id->to_string().c_str());

    auto homed = gonio->homed();
    ASSERT_TRUE(homed.has_value());
    EXPECT_FALSE(*homed) << "homing is required after power-up";
    const double t0 = clock_->now_s();
    ASSERT_TRUE(gonio->home());
    std::printf("homing took %.2f s of virtual time\n", clock_->now_s() - t0);

    const GonioPose poses[] = {pose_deg(45, -30, 10, 0), pose_deg(60, 0, -20, 30), pose_deg(15, -75, 0, -45)};
    for (const GonioPose& target : poses) {
        const double start = clock_->now_s();
        const GonioPose before = sim_->true_pose();
        ASSERT_TRUE(gonio->move_to(target)) << target.to_string();
        const double elapsed = clock_->now_s() - start;
        auto pos = gonio->position();
        ASSERT_TRUE(pos.has_value()) << pos.error().to_string();
        EXPECT_LT(max_axis_error(*pos, target), 0.011 * kRadPerDeg) << pos->to_string();
        EXPECT_LT(max_axis_error(sim_->true_pose(), target), 1e-9);
        // The wait covers at least the slowest axis's trapezoidal move (virtual time).
        double slowest = 0;
        const GonioSimOptions& o = sim_->options();
        const AxisDynamics dyn[] = {o.arm, o.arm, o.tilt, o.rotation};
        for (GonioAxis axis : kGonioAxes)
            slowest = std::max(slowest, trapezoidal_move_time(target[axis] - before[axis], dyn[static_cast<int>(axis)]));
        EXPECT_GE(elapsed, slowest - 1e-6);
        std::printf("move to %s: %.3f s virtual (slowest axis %.3f s)\n", target.to_string().c_str(), elapsed, slowest);
    }
    // Refusals travel back through libusb with the device's own error queue.
    auto refused = gonio->move_to(pose_deg(10, 8, 0, 0));  // 2° apart, inside the 5° zone
    ASSERT_FALSE(refused.has_value());
    EXPECT_EQ(refused.error().code, ErrorCode::InvalidArgument);
    std::printf("refused: %s\n", refused.error().message.c_str());
}

TEST_F(UmockdevGonio, StallIsClearedAndTheQueryRetried) {
    auto gonio = open_gonio();
    ASSERT_TRUE(gonio.has_value()) << gonio.error().to_string();
    const int halts = bench_->stats(id_).clear_halts;
    sim_->set_faults({{SimFault::StallIn, 0, {0}}});
    auto id = gonio->identify();
    ASSERT_TRUE(id.has_value()) << id.error().to_string();
    EXPECT_EQ(id->serial, "GONIO-0001");
    EXPECT_EQ(sim_->faults().fired(SimFault::StallIn), 1);
    EXPECT_EQ(bench_->stats(id_).clear_halts, halts + 1) << "one USBDEVFS_CLEAR_HALT for the stall";
}

TEST_F(UmockdevGonio, TimedOutReadIsAbortedAndDrained) {
    auto gonio = open_gonio();
    ASSERT_TRUE(gonio.has_value()) << gonio.error().to_string();
    ASSERT_TRUE(gonio->identify());
    sim_->clear_transfer_log();
    const int discarded = bench_->stats(id_).discarded;
    // Opportunity 0 is the query's DEV_DEP_MSG_OUT, 1 its REQUEST_DEV_DEP_MSG_IN: the device
    // accepts the request and never answers it.
    sim_->set_faults({{SimFault::Silent, 0, {1}}});
    auto r = gonio->query("*IDN?");
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, ErrorCode::Timeout);
    EXPECT_NE(r.error().message.find("usb 1-3 1209:b0a1 serial GONIO-0001"), std::string::npos) << r.error().message;
    std::printf("timeout: %s\n", r.error().message.c_str());
    EXPECT_GE(bench_->stats(id_).discarded, discarded + 1) << "libusb's real timeout discarded the URB";

    // The recovery the kernel driver does: INITIATE_ABORT_BULK_IN, a drain read on bulk-IN,
    // then CHECK_ABORT_BULK_IN_STATUS — in that order, as the device saw it.
    const std::vector<UsbTransferRecord> log = sim_->transfer_log();
    int initiate = -1, drain = -1, check = -1;
    for (int i = 0; i < static_cast<int>(log.size()); ++i) {
        const UsbTransferRecord& t = log[static_cast<size_t>(i)];
        if (t.kind == UsbTransferRecord::Kind::Control && t.request == kInitiateAbortBulkIn && initiate < 0) initiate = i;
        if (t.kind == UsbTransferRecord::Kind::BulkIn && initiate >= 0 && drain < 0) drain = i;
        if (t.kind == UsbTransferRecord::Kind::Control && t.request == kCheckAbortBulkInStatus && drain >= 0) check = i;
    }
    EXPECT_GE(initiate, 0);
    EXPECT_GT(drain, initiate);
    EXPECT_GT(check, drain);

    // The pipe is in step again: the next query gets its own answer.
    auto id = gonio->identify();
    ASSERT_TRUE(id.has_value()) << id.error().to_string();
    EXPECT_EQ(id->serial, "GONIO-0001");
    EXPECT_TRUE(sim_->protocol_violations().empty());
}

TEST_F(UmockdevGonio, NakedWriteIsAbortedOnBulkOut) {
    auto gonio = open_gonio();
    ASSERT_TRUE(gonio.has_value()) << gonio.error().to_string();
    sim_->clear_transfer_log();
    sim_->set_faults({{SimFault::Silent, 0, {0}}});  // the command itself is NAKed
    auto r = gonio->write("*CLS");
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, ErrorCode::Timeout) << r.error().to_string();
    bool initiate = false, check = false, clear = false;
    for (const UsbTransferRecord& t : sim_->transfer_log()) {
        initiate |= t.kind == UsbTransferRecord::Kind::Control && t.request == kInitiateAbortBulkOut;
        check |= t.kind == UsbTransferRecord::Kind::Control && t.request == kCheckAbortBulkOutStatus;
        clear |= t.kind == UsbTransferRecord::Kind::ClearHalt && t.endpoint == 0x01;
    }
    EXPECT_TRUE(initiate);
    EXPECT_TRUE(check);
    EXPECT_TRUE(clear);
    auto id = gonio->identify();
    ASSERT_TRUE(id.has_value()) << id.error().to_string();
}

TEST_F(UmockdevGonio, UnplugThenReplugRehomesAndVerifies) {
    auto gonio = open_gonio();
    ASSERT_TRUE(gonio.has_value()) << gonio.error().to_string();
    ASSERT_TRUE(gonio->home());
    const GonioPose target = pose_deg(50, -10, 15, 20);
    ASSERT_TRUE(gonio->move_to(target));

    // Unplugged mid-transfer: the next bulk-IN finds the device gone.
    sim_->set_faults({{SimFault::Unplug, 0, {0}}});
    auto r = gonio->position();
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, ErrorCode::NotConnected) << r.error().to_string();
    EXPECT_FALSE(gonio->connected());
    EXPECT_EQ(gonio->identify().error().code, ErrorCode::NotConnected) << "a dead handle is never reused";
    EXPECT_FALSE(bench_->plugged(id_));
    gonio->close();
    bench_->unplug(id_);
    auto gone = enumerate_usb_devices(kGonioVendorId, kGonioProductId);
    ASSERT_TRUE(gone.has_value());
    EXPECT_TRUE(gone->empty());

    sim_->set_faults({});
    sim_->replug();
    bench_->replug(id_);
    auto again = open_gonio();  // re-enumerated by VID:PID and serial
    ASSERT_TRUE(again.has_value()) << again.error().to_string();
    auto homed = again->homed();
    ASSERT_TRUE(homed.has_value());
    EXPECT_FALSE(*homed) << "a power-cycled controller must be re-homed";
    auto refused = again->move_to(target);
    ASSERT_FALSE(refused.has_value());
    EXPECT_EQ(refused.error().code, ErrorCode::InvalidArgument);
    std::printf("before re-homing: %s\n", refused.error().message.c_str());
    ASSERT_TRUE(again->home());
    ASSERT_TRUE(again->move_to(target));
    auto pos = again->position();
    ASSERT_TRUE(pos.has_value());
    EXPECT_LT(max_axis_error(*pos, target), 0.011 * kRadPerDeg) << pos->to_string();
}

// A few measurement positions, gonio and camera both over libusb: the camera simulator images
// the spot for the geometry the gonio simulator's arms really are at.
TEST_F(UmockdevGonio, MeasuresAFewPositionsWithTheCamera) {
    auto cam_sim = CameraSimulator::create(clock_, "CAM-0001", 11, "analytic:ggx-glossy", sim_);
    ASSERT_TRUE(cam_sim.has_value()) << cam_sim.error().to_string();
    const int cam_id = bench_->add_device(*cam_sim, 4);
    auto gonio = open_gonio();
    ASSERT_TRUE(gonio.has_value()) << gonio.error().to_string();
    auto cam_transport = open_usb_transport({kCameraVendorId, kCameraProductId, "CAM-0001", {0, 2}});
    ASSERT_TRUE(cam_transport.has_value()) << cam_transport.error().to_string();
    CameraOptions cam_options;
    cam_options.control_timeouts = {500, 30000, 5000};
    auto camera = Camera::open(std::move(*cam_transport), cam_options);
    ASSERT_TRUE(camera.has_value()) << camera.error().to_string();
    ASSERT_TRUE(camera->set_roi({64, 48, 288, 216}));
    ASSERT_TRUE(camera->set_exposure_us(2000));
    ASSERT_TRUE(gonio->home());
    ASSERT_TRUE(gonio->set_shutter(true));

    struct Sample {
        double theta_i, theta_o, phi_o;
    };
    const Sample samples[] = {{30, 30, 180}, {30, 45, 180}, {45, 45, 90}};
    std::vector<double> means, rates;
    for (const Sample& s : samples) {
        const DirectionPair<double> dirs = geometry_deg(s.theta_i, s.theta_o, s.phi_o);
        auto reached = gonio->move_to_geometry(dirs);
        ASSERT_TRUE(reached.has_value()) << reached.error().to_string();
        auto geometry = sim_->sample_geometry();
        ASSERT_TRUE(geometry.has_value()) << "arms at rest and homed";
        Frame frame;
        ASSERT_TRUE(camera->grab(frame));
        double sum = 0;
        for (uint16_t p : frame.pixels) sum += p;
        means.push_back(sum / static_cast<double>(frame.pixels.size()));
        rates.push_back((*cam_sim)->spot_photon_rate(*geometry, 0));
        std::printf("θi %.0f° θo %.0f° φo %.0f°: pose %s, frame mean %.1f DN, photon rate %.3g /s\n", s.theta_i,
                    s.theta_o, s.phi_o, reached->to_string().c_str(), means.back(), rates.back());
    }
    // Brighter geometries (by the simulator's radiometry) give brighter frames.
    for (size_t i = 0; i < means.size(); ++i)
        for (size_t j = 0; j < means.size(); ++j) {
            if (rates[i] > 2 * rates[j]) {
                EXPECT_GT(means[i], means[j]) << i << " vs " << j;
            }
        }
    EXPECT_GT(means[0], means[2]);
    EXPECT_EQ(camera->stats().frames, 3);
    EXPECT_EQ(bench_->stats(cam_id).discarded, 0) << "no transfer timed out";
}

}  // namespace
}  // namespace brdfkit::test
