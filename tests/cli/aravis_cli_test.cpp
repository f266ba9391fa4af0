// `capture --camera` and `devices` with GenICam cameras through Aravis, as a user runs them: the
// simulated bench's camera behind Aravis' fake GigE Vision camera, the listing of a GigE camera on
// the network (a fake one this test serves), and the errors of a camera that is not there.
// Tests named *AravisGv* bind the GVCP port and run one at a time (tests/CMakeLists.txt).
#include <brdfkit/acquisition/camera_aravis.h>
#include <brdfkit/data_formats/sample_set.h>

#include "aravis_loopback.h"
#include "cli_run.h"
#include "sample_compare.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace brdfkit {
namespace {

using test::quoted;
using test::run_cli;

TEST(CaptureCliAravisGv, SimulatedBenchThroughTheFakeCamera) {
    BRDFKIT_REQUIRE_LOOPBACK();
    test::TempDir dir;
    ASSERT_EQ(run_cli(dir, "plan --kind uniform --n-sigma 4 --n-vartheta 4 --n-phi 3 --out " + quoted(dir / "plan.csv"))
                  .exit_code,
              0);
    test::RunResult r = run_cli(dir, "capture --device sim --camera aravis --plan " + quoted(dir / "plan.csv") +
                                         " --out " + quoted(dir / "s") + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_TRUE(j["complete"].get<bool>()) << r.out;
    auto set = read_sample_set(dir / "s" / "capture.samples.csv");
    ASSERT_TRUE(set) << set.error().to_string();
    test::expect_each_index_once(*set, 16);
    // The session records the camera as Aravis identified it.
    const std::string session = test::read_bytes(dir / "s" / "session.json");
    EXPECT_NE(session.find("GV-SIM-1"), std::string::npos) << session;
}

TEST(DevicesCliAravisGv, ListsAGigECameraOnTheNetwork) {
    BRDFKIT_REQUIRE_LOOPBACK();
    test::TempDir dir;
    auto clock = std::make_shared<VirtualClock>();
    auto sensor = CameraSimulator::create(clock, "GV-0042", 1, "analytic:lambert-grey");
    ASSERT_TRUE(sensor) << sensor.error().to_string();
    auto fake = AravisFakeGvCamera::start(*sensor, "GV-0042");
    ASSERT_TRUE(fake) << fake.error().to_string();
    test::RunResult r = run_cli(dir, "devices --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    bool listed = false;
    for (const nlohmann::json& d : nlohmann::json::parse(r.out))
        if (d.value("identity", "") == "brdfkit GV-SIM-1 serial GV-0042") {
            listed = true;
            EXPECT_EQ(d["protocol"], "GigEVision");
            EXPECT_EQ(d["address"], "127.0.0.1");
            EXPECT_EQ(d["device"], "aravis:brdfkit-GV-SIM-1-GV-0042");
        }
    EXPECT_TRUE(listed) << r.out;
    test::RunResult text = run_cli(dir, "devices");
    EXPECT_NE(text.out.find("aravis:brdfkit-GV-SIM-1-GV-0042"), std::string::npos) << text.out;
}

TEST(CaptureCli, AravisCameraThatIsNotThereOrMisnamed) {
    test::TempDir dir;
    ASSERT_EQ(run_cli(dir, "plan --kind uniform --n-sigma 3 --n-vartheta 3 --n-phi 2 --out " + quoted(dir / "plan.csv"))
                  .exit_code,
              0);
    test::RunResult absent = run_cli(dir, "capture --device usb --camera aravis:no-such-camera --plan " +
                                              quoted(dir / "plan.csv") + " --out " + quoted(dir / "a"));
    // No gonio on this machine's USB: the capture stops before any camera, naming what it missed.
    EXPECT_EQ(absent.exit_code, 1);
    EXPECT_NE(absent.err.find("1209:b0a1"), std::string::npos) << absent.err;
    test::RunResult bad = run_cli(dir, "capture --device sim --camera webcam --plan " + quoted(dir / "plan.csv") +
                                           " --out " + quoted(dir / "b"));
    EXPECT_EQ(bad.exit_code, 2);
    EXPECT_NE(bad.err.find("aravis:<device id>"), std::string::npos) << bad.err;
    test::RunResult sim_id = run_cli(dir, "capture --device sim --camera aravis:127.0.0.1 --plan " +
                                              quoted(dir / "plan.csv") + " --out " + quoted(dir / "c"));
    EXPECT_EQ(sim_id.exit_code, 1);
    EXPECT_NE(sim_id.err.find("--device usb"), std::string::npos) << sim_id.err;
}

}  // namespace
}  // namespace brdfkit
