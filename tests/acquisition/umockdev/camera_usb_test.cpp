// camera_usb_test.cpp — the camera driver (camera.h) over the real libusb transport, with the
// camera simulator (camera_sim.h) answering through umockdev: bootstrap, settings, frames, and
// the faults stall, timeout, unplug and replug as the capture runner will meet them.
#include "umockdev_bench.h"

#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/acquisition/device_ids.h>
#include <brdfkit/acquisition/transport.h>
#include <brdfkit/core/angles.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace brdfkit::test {
namespace {


DirectionPair<double> geometry_deg(double theta_i_deg, double theta_o_deg, double phi_o_deg) {
    const double ti = theta_i_deg * kPi / 180, to = theta_o_deg * kPi / 180, po = phi_o_deg * kPi / 180;
    return {Vec3<double>(std::sin(ti), 0.0, std::cos(ti)),
            Vec3<double>(std::sin(to) * std::cos(po), std::sin(to) * std::sin(po), std::cos(to))};
}

double mean(const std::vector<uint16_t>& v) {
    double s = 0;
    for (uint16_t x : v) s += x;
    return v.empty() ? 0 : s / static_cast<double>(v.size());
}

class UmockdevCamera : public ::testing::Test {
  protected:
    void SetUp() override {
        if (const std::string why = umockdev_unavailable_reason(); !why.empty()) GTEST_SKIP() << why;
        bench_ = std::make_unique<UmockdevBench>();
        clock_ = std::make_shared<VirtualClock>();
        auto sim = CameraSimulator::create(clock_, "CAM-0001", 11, "analytic:ggx-glossy");
        ASSERT_TRUE(sim.has_value()) << sim.error().to_string();
        sim_ = *sim;
        id_ = bench_->add_device(sim_, 4);
    }
    void TearDown() override { bench_.reset(); }

    // Enumerates by VID:PID and serial and opens the driver on the real libusb transport.
    Result<Camera> open_camera() {
        auto found = enumerate_usb_devices(kCameraVendorId, kCameraProductId);
        if (!found) return found.error();
        bool seen = false;
        for (const UsbDeviceInfo& info : *found) seen |= info.serial == "CAM-0001";
        if (!seen) return unexpected(ErrorCode::NotFound, "CAM-0001 not enumerated");
        UsbDeviceSelector sel{kCameraVendorId, kCameraProductId, "CAM-0001", {0, 2}};
        auto transport = open_usb_transport(sel);
        if (!transport) return transport.error();
        CameraOptions options;
        // Real time under umockdev: every transfer is a socket round trip on a loaded 2-core
        // machine (and slower under ASan), so the acknowledgement floor is well above the
        // device's 50 ms MaxDeviceResponseTime.
        options.control_timeouts = {500, 30000, 5000};
        return Camera::open(std::move(*transport), options);
    }

    // The settings a capture applies, and applies again after a replug.
    static void apply_settings(Camera& camera) {
        ASSERT_TRUE(camera.set_pixel_format(PixelFormat::Mono12));
        ASSERT_TRUE(camera.set_roi({64, 48, 288, 216}));
        ASSERT_TRUE(camera.set_exposure_us(2000));
        ASSERT_TRUE(camera.set_gain_db(0));
    }

    std::unique_ptr<UmockdevBench> bench_;
    std::shared_ptr<VirtualClock> clock_;
    std::shared_ptr<CameraSimulator> sim_;
    int id_ = -1;
};

TEST_F(UmockdevCamera, BootstrapsSetsAndStreamsFrames) {
    auto camera = open_camera();
    ASSERT_TRUE(camera.has_value()) << camera.error().to_string();
    EXPECT_EQ(camera->describe(), "usb 1-4 1209:b0a2 serial CAM-0001");
    EXPECT_EQ(camera->identify().serial, "CAM-0001");
    std::printf("camera: %s\n", camera->identify().to_string().c_str());
    apply_settings(*camera);
    auto roi = camera->roi();
    ASSERT_TRUE(roi.has_value());
    EXPECT_EQ(roi->to_string(), "64x48+288+216");

    // Specular and off-specular geometries of a glossy GGX sample: the specular frame is far
    // brighter, as the simulator's own radiometry says.
    sim_->set_fixed_geometry(geometry_deg(30, 30, 180));
    auto specular = camera->acquire(2);
    ASSERT_TRUE(specular.has_value()) << specular.error().to_string();
    ASSERT_EQ(specular->size(), 2u);
    sim_->set_fixed_geometry(geometry_deg(30, 60, 90));
    auto off = camera->acquire(1);
    ASSERT_TRUE(off.has_value()) << off.error().to_string();
    const Frame& f0 = (*specular)[0];
    EXPECT_EQ(f0.width, 64);
    EXPECT_EQ(f0.height, 48);
    EXPECT_EQ(f0.pixels.size(), 64u * 48u);
    EXPECT_EQ((*specular)[1].block_id, f0.block_id + 1);
    EXPECT_DOUBLE_EQ(f0.exposure_us, 2000);
    const double m_spec = mean(f0.pixels), m_off = mean((*off)[0].pixels);
    const double rate_spec = sim_->spot_photon_rate(geometry_deg(30, 30, 180), 0);
    const double rate_off = sim_->spot_photon_rate(geometry_deg(30, 60, 90), 0);
    std::printf("frame means over libusb: specular %.1f DN, off-specular %.1f DN (photon rates %.3g, %.3g /s)\n",
                m_spec, m_off, rate_spec, rate_off);
    ASSERT_GT(rate_spec, rate_off);
    EXPECT_GT(m_spec, m_off);
    EXPECT_EQ(camera->stats().frames, 3);
    EXPECT_EQ(camera->stats().partial_frames, 0);
}

TEST_F(UmockdevCamera, StreamStallIsReportedAndTheNextFrameIsWhole) {
    auto camera = open_camera();
    ASSERT_TRUE(camera.has_value()) << camera.error().to_string();
    apply_settings(*camera);
    const int halts_before = bench_->stats(id_).clear_halts;
    sim_->set_stream_faults(FaultInjector({{SimFault::StallIn, 0, {0}}}, 3));
    Frame frame;
    auto r = camera->grab(frame);
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, ErrorCode::Transfer) << r.error().to_string();
    std::printf("stream stall: %s\n", r.error().message.c_str());
    EXPECT_EQ(sim_->stream_faults_fired(SimFault::StallIn), 1);
    // The driver resynchronised the stream with a real USBDEVFS_CLEAR_HALT.
    EXPECT_GT(bench_->stats(id_).clear_halts, halts_before);
    auto again = camera->grab(frame);
    ASSERT_TRUE(again.has_value()) << again.error().to_string();
    EXPECT_EQ(frame.pixels.size(), 64u * 48u);
}

TEST_F(UmockdevCamera, SilentCommandTimesOutAndIsResent) {
    auto camera = open_camera();
    ASSERT_TRUE(camera.has_value()) << camera.error().to_string();
    const int discarded_before = bench_->stats(id_).discarded;
    sim_->set_faults(FaultInjector({{SimFault::Silent, 0, {0}}}, 5));
    // The first attempt is swallowed: libusb's real timeout fires, the URB is discarded, the
    // driver resends the command (same request id) and the second attempt is answered.
    ASSERT_TRUE(camera->set_exposure_us(1500)) << "the resend should succeed";
    auto e = camera->exposure_us();
    ASSERT_TRUE(e.has_value()) << e.error().to_string();
    EXPECT_DOUBLE_EQ(*e, 1500);
    EXPECT_EQ(sim_->control_faults_fired(SimFault::Silent), 1);
    EXPECT_GE(camera->stats().control_retries, 1);
    EXPECT_GE(bench_->stats(id_).discarded, discarded_before + 1);
}

TEST_F(UmockdevCamera, UnplugThenReplugReopensAndReappliesSettings) {
    auto camera = open_camera();
    ASSERT_TRUE(camera.has_value()) << camera.error().to_string();
    apply_settings(*camera);
    Frame frame;
    ASSERT_TRUE(camera->grab(frame));
    const uint64_t last_block = frame.block_id;

    sim_->unplug();
    bench_->unplug(id_);
    auto lost = camera->grab(frame);
    ASSERT_FALSE(lost.has_value());
    EXPECT_EQ(lost.error().code, ErrorCode::NotConnected) << lost.error().to_string();
    EXPECT_EQ(camera->set_exposure_us(1000).error().code, ErrorCode::NotConnected);
    camera->close();

    sim_->replug();  // power cycle: registers at defaults, stream endpoint halted
    bench_->replug(id_);
    auto again = open_camera();  // re-enumerate by VID:PID and serial; open clears the halt
    ASSERT_TRUE(again.has_value()) << again.error().to_string();
    auto exposure = again->exposure_us();
    ASSERT_TRUE(exposure.has_value());
    EXPECT_NE(*exposure, 2000) << "a power-cycled camera forgets its settings";
    apply_settings(*again);
    EXPECT_DOUBLE_EQ(*again->exposure_us(), 2000);
    EXPECT_EQ(again->roi()->to_string(), "64x48+288+216");
    ASSERT_TRUE(again->grab(frame)) << "the stream works after the replug";
    EXPECT_EQ(frame.width, 64);
    EXPECT_LE(frame.block_id, last_block) << "block ids restart after a power cycle";
}

TEST_F(UmockdevCamera, UnplugMidFrameIsNotConnected) {
    auto camera = open_camera();
    ASSERT_TRUE(camera.has_value()) << camera.error().to_string();
    apply_settings(*camera);
    sim_->set_stream_faults(FaultInjector({{SimFault::Unplug, 0, {0}}}, 9));
    Frame frame;
    auto r = camera->grab(frame);
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, ErrorCode::NotConnected) << r.error().to_string();
    EXPECT_FALSE(bench_->plugged(id_));
    bench_->unplug(id_);  // the kernel would now drop the device from sysfs
    auto gone = enumerate_usb_devices(kCameraVendorId, kCameraProductId);
    ASSERT_TRUE(gone.has_value());
    EXPECT_TRUE(gone->empty());
}

}  // namespace
}  // namespace brdfkit::test
