// The Aravis camera backend against Aravis' fake GigE Vision camera on 127.0.0.1 (camera_aravis.h):
// enumeration, features and their limits through brdfkit's SFNC XML, frames against the sensor
// model, and captures through real GVCP/GVSP that agree with the in-process bench, survive the
// camera stopping mid-stream and a frame arriving late, and journal no sample twice.
// Every test here binds the GVCP port: CTest runs them one at a time (RESOURCE_LOCK, tests/CMakeLists.txt).
#include <brdfkit/acquisition/camera_aravis.h>
#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/acquisition/sim_instruments.h>
#include <brdfkit/data_formats/sample_set.h>

#include "aravis_loopback.h"
#include "capture_fixtures.h"
#include "sample_compare.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

namespace brdfkit {
namespace {

std::shared_ptr<CameraSimulator> sensor(uint64_t seed = 5) {
    auto clock = std::make_shared<VirtualClock>();
    auto cam = CameraSimulator::create(clock, "GV-0001", seed, "analytic:metallic-blue");
    EXPECT_TRUE(cam) << cam.error().to_string();
    return *cam;
}

TEST(AravisGv, ListsTheFakeCameraAndRespectsItsDeclaredLimits) {
    BRDFKIT_REQUIRE_LOOPBACK();
    auto sim = sensor();
    auto fake = AravisFakeGvCamera::start(sim, "GV-0001");
    ASSERT_TRUE(fake) << fake.error().to_string();
    bool listed = false;
    for (const AravisDeviceInfo& d : list_aravis_cameras()) {
        std::printf("aravis sees: %s\n", d.to_string().c_str());
        if (d.serial == "GV-0001") {
            listed = true;
            EXPECT_EQ(d.vendor, "brdfkit");
            EXPECT_EQ(d.model, "GV-SIM-1");
            EXPECT_EQ(d.protocol, "GigEVision");
            EXPECT_EQ(d.address, "127.0.0.1");
        }
    }
    EXPECT_TRUE(listed);

    auto cam = open_aravis_camera((*fake)->device_id());
    ASSERT_TRUE(cam) << cam.error().to_string();
    CameraDevice& c = **cam;
    EXPECT_EQ(c.identify().manufacturer, "brdfkit");
    EXPECT_EQ(c.identify().serial, "GV-0001");
    EXPECT_EQ(c.identify().sensor_width, sim->sensor().width);
    EXPECT_EQ(c.identify().sensor_height, sim->sensor().height);

    // The camera keeps whole microseconds: what is recorded is what it reports.
    ASSERT_TRUE(c.set_exposure_us(1234.6));
    EXPECT_EQ(c.exposure_us().value(), 1235);
    // Beyond the declared maximum (60 s): refused before anything is written, naming the feature.
    auto too_long = c.set_exposure_us(1e9);
    ASSERT_FALSE(too_long);
    EXPECT_EQ(too_long.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(too_long.error().message.find("ExposureTime"), std::string::npos) << too_long.error().message;
    EXPECT_NE(too_long.error().message.find("GV-0001"), std::string::npos) << too_long.error().message;
    EXPECT_EQ(c.exposure_us().value(), 1235) << "the refused value was not written";
    // Width on the camera's increment of 8.
    auto odd = c.set_roi({61, 64, 0, 0});
    ASSERT_FALSE(odd);
    EXPECT_NE(odd.error().message.find("increment"), std::string::npos) << odd.error().message;
    auto off = c.set_roi({64, 64, sim->sensor().width - 32, 0});
    ASSERT_FALSE(off);
    EXPECT_EQ(off.error().code, ErrorCode::InvalidArgument);
    auto gain = c.set_gain_db(40);
    ASSERT_FALSE(gain);
    EXPECT_NE(gain.error().message.find("Gain"), std::string::npos) << gain.error().message;
    auto t = c.temperature_c();
    ASSERT_TRUE(t) << t.error().to_string();
    EXPECT_NEAR(*t, sim->sensor().ambient_temperature_c, 0.5);
}

TEST(AravisGv, OpeningACameraThatIsNotThereNamesIt) {
    auto cam = open_aravis_camera("no-such-camera");
    ASSERT_FALSE(cam);
    EXPECT_EQ(cam.error().code, ErrorCode::NotFound) << cam.error().to_string();
    EXPECT_NE(cam.error().message.find("aravis:no-such-camera"), std::string::npos) << cam.error().message;
}

// A flat field through Aravis: the mean code is the EMVA 1288 model's, K·(QE·photons + dark) +
// black offset, within 4 standard errors of the mean of the window's pixels.
TEST(AravisGv, FlatFieldFramesMatchTheSensorModel) {
    BRDFKIT_REQUIRE_LOOPBACK();
    auto sim = sensor(9);
    const SensorModel& sm = sim->sensor();
    const double photons_per_s = 2.0e6;
    sim->set_flat_field(photons_per_s);
    auto fake = AravisFakeGvCamera::start(sim, "GV-0002");
    ASSERT_TRUE(fake) << fake.error().to_string();
    auto cam = open_aravis_camera((*fake)->device_id());
    ASSERT_TRUE(cam) << cam.error().to_string();
    CameraDevice& c = **cam;
    ASSERT_TRUE(c.set_pixel_format(PixelFormat::Mono12));
    ASSERT_TRUE(c.set_roi({64, 64, 288, 208}));
    ASSERT_TRUE(c.set_filter(ColorFilter::Clear));
    for (double exposure_us : {1000.0, 4000.0}) {
        ASSERT_TRUE(c.set_exposure_us(exposure_us));
        Frame f;
        ASSERT_TRUE(c.grab(f)) << "grab";
        ASSERT_EQ(f.width * f.height, 64 * 64);
        double sum = 0, sum2 = 0;
        for (uint16_t p : f.pixels) {
            sum += p;
            sum2 += double(p) * p;
        }
        const double n = double(f.pixels.size()), mean = sum / n, var = sum2 / n - mean * mean;
        const double k = sm.system_gain_at(0);
        const double electrons = sm.quantum_efficiency[0] * photons_per_s * exposure_us * 1e-6;
        const double expected = k * (electrons + sm.dark_current_at(sm.ambient_temperature_c) * exposure_us * 1e-6) +
                                sm.black_offset_dn;
        // Temporal noise K²(σ_e² + σ_read²) + quantisation, plus PRNU across the window.
        const double sigma = std::sqrt(k * k * (electrons + sm.read_noise_e * sm.read_noise_e + sm.dsnu_e * sm.dsnu_e) +
                                       std::pow(k * electrons * sm.prnu, 2) + 1.0 / 12);
        std::printf("exposure %.0f us: mean %.2f DN (model %.2f, sigma of the mean %.3f), pixel sd %.2f (model %.2f)\n",
                    exposure_us, mean, expected, sigma / std::sqrt(n), std::sqrt(var), sigma);
        EXPECT_NEAR(mean, expected, 4 * sigma / std::sqrt(n) + 0.5);
        EXPECT_NEAR(std::sqrt(var), sigma, 0.15 * sigma);
        EXPECT_EQ(f.exposure_us, exposure_us);
    }
    Frame m8;
    ASSERT_TRUE(c.set_pixel_format(PixelFormat::Mono8));
    ASSERT_TRUE(c.grab(m8));
    EXPECT_EQ(m8.pixel_format, PixelFormat::Mono8);
    EXPECT_LT(*std::max_element(m8.pixels.begin(), m8.pixels.end()), 256);
}

using test::expect_each_index_once;
using test::read_journal;
using test::uniform_plan;
using Agreement = test::UncertaintyAgreement;

MeasurementPlan small_plan() { return uniform_plan(4, 4, 3); }

// The bench with its sensor cooled (no dark drift), the camera in process or through Aravis.
std::unique_ptr<SimInstruments> bench(bool through_aravis, uint64_t seed = 11,
                                      const std::string& material = "analytic:metallic-blue") {
    return test::sim_bench(material, seed, /*cooled=*/true, through_aravis);
}

// Runs `plan` on both benches and compares their journals; both must be complete, every row once.
Agreement capture_both(const MeasurementPlan& plan, std::unique_ptr<SimInstruments> in_process,
                       std::unique_ptr<SimInstruments> through_aravis) {
    test::TempDir dir;
    CaptureOptions o;
    o.session = dir / "u3v";
    auto a = run_capture(*in_process, plan, o);
    EXPECT_TRUE(a) << a.error().to_string();
    o.session = dir / "aravis";
    auto b = run_capture(*through_aravis, plan, o);
    EXPECT_TRUE(b) << b.error().to_string();
    if (!a || !b) return {};
    EXPECT_TRUE(b->complete);
    const SampleSet sa = read_journal(dir / "u3v"), sb = read_journal(dir / "aravis");
    EXPECT_EQ(sa.samples.size(), plan.positions.size());
    expect_each_index_once(sb, plan.positions.size());
    return test::agreement_within_uncertainty(sa, sb);
}

// The demo's plan (12 × 16 × 10 uniform, its paint and seed) through Aravis' fake GV camera and
// through the in-process U3V bench. The runs key the sensor's noise alike, so the difference is
// what the transports do differently (a frame retaken after a glitch draws new noise); the bound
// is the sensor noise: |z| < 3 for 99 % of the values, z = Δf / sqrt(u_a² + u_b²) with the
// journal's own standard uncertainties.
TEST(AravisGvSlow, DemoPlanCaptureAgreesWithTheInProcessBench) {
    BRDFKIT_REQUIRE_LOOPBACK();
    const Agreement g = capture_both(uniform_plan(12, 16, 10), bench(false, 1, "analytic:pearl-colorshift"),
                                     bench(true, 1, "analytic:pearl-colorshift"));
    test::record_measurement("rms_z", g.rms_z);
    test::record_measurement("max_relative_difference", g.max_relative);
    ASSERT_GT(g.values, 3000);
    EXPECT_LE(g.beyond_3, g.values / 100);
    EXPECT_LT(g.rms_z, 1.25);
}

// With independent noise (seeds 11 and 12: other fixed-pattern maps, other frames) the same
// comparison tests the stated uncertainties themselves: z must scatter as a unit normal does
// (rms in [0.8, 1.25], |z| ≥ 3 for at most 1 % + 1). Measured: 687 values, rms z 1.016, 3 beyond.
TEST(AravisGv, IndependentCapturesAgreeWithinTheirStatedUncertainties) {
    BRDFKIT_REQUIRE_LOOPBACK();
    const Agreement g = capture_both(uniform_plan(8, 10, 6), bench(false, 11), bench(true, 12));
    test::record_measurement("rms_z", g.rms_z);
    ASSERT_GT(g.values, 600);
    EXPECT_GE(g.rms_z, 0.8);
    EXPECT_LE(g.rms_z, 1.25);
    EXPECT_LE(g.beyond_3, g.values / 100 + 1);
}

// The camera stops answering mid-run (its GVCP/GVSP thread ends): the grab times out, the
// control channel is found dead, the runner re-opens the camera (a new fake on the same address,
// as a power-cycled camera comes back) and finishes: every plan row once.
TEST(AravisGv, CameraStoppedMidStreamRecoversWithEveryRowOnce) {
    BRDFKIT_REQUIRE_LOOPBACK();
    test::TempDir dir;
    const MeasurementPlan plan = small_plan();
    auto b = bench(true);
    std::atomic<bool> done{false}, stopped{false};
    std::thread killer([&] {
        while (!done) {
            AravisFakeGvCamera* fake = b->fake_gv_camera();
            if (fake && fake->frames_served() > 200) {
                fake->stop();
                stopped = true;
                return;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
    });
    CaptureOptions o;
    o.session = dir / "s";
    CaptureSummary summary;
    auto r = run_capture(*b, plan, o, &summary);
    done = true;
    killer.join();
    ASSERT_TRUE(stopped) << "the capture ended before the fault";
    ASSERT_TRUE(r) << r.error().to_string();
    EXPECT_TRUE(r->complete);
    std::printf("%s\n", summary.to_string().c_str());
    EXPECT_GE(summary.reconnects, 1);
    expect_each_index_once(read_journal(o.session), plan.positions.size());
}

// One frame leaves 1.5 s late: the grab times out and triggers again; the late frame, begun
// before the second trigger, is dropped rather than taken as its answer.
TEST(AravisGv, LateFrameIsRetakenNotTakenTwice) {
    BRDFKIT_REQUIRE_LOOPBACK();
    auto sim = sensor(3);
    sim->set_flat_field(1e6);
    auto fake = AravisFakeGvCamera::start(sim, "GV-0003");
    ASSERT_TRUE(fake) << fake.error().to_string();
    AravisCameraOptions options;
    options.stream_margin_ms = 300;
    auto cam = open_aravis_camera((*fake)->device_id(), options);
    ASSERT_TRUE(cam) << cam.error().to_string();
    CameraDevice& c = **cam;
    ASSERT_TRUE(c.set_roi({64, 64, 0, 0}));
    ASSERT_TRUE(c.set_exposure_us(1000));
    Frame f;
    ASSERT_TRUE(c.grab(f));
    (*fake)->delay_next_frame_ms(1500);
    ASSERT_TRUE(c.grab(f)) << "the retry delivers";
    ASSERT_TRUE(c.grab(f)) << "the next grab is not answered by the late frame";
    std::printf("%s\n", c.stats().to_string().c_str());
    EXPECT_GE(c.stats().control_retries, 1);
    EXPECT_EQ(c.stats().frames, 3);
}

}  // namespace
}  // namespace brdfkit
