// `brdfkit info` on every kind of file brdfkit writes (docs/formats.md): each file is made by
// running the real binary, then described as text and as JSON; anything else is one error line
// naming the file, exit 1.
#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;

// The scene of docs/formats.md#scene-files: 32x24 pixels, 8 spp, a fraction of a second.
constexpr const char* kTinyScene = R"({
  "camera": {"position": [0, -4, 1], "target": [0, 0, 0.5], "vfov_deg": 30, "resolution": [32, 24]},
  "materials": {"grey": {"type": "table", "file": "grey.bkt"},
                "floor": {"type": "lambert", "albedo": 0.2}},
  "objects": [
    {"type": "sphere", "center": [0, 0, 0.5], "radius": 0.5, "material": "grey"},
    {"type": "plane", "center": [0, 0, 0], "size": [10, 10], "material": "floor"}
  ],
  "environment": {"uniform": [0.5, 0.6, 0.8]},
  "lights": [{"type": "directional", "elevation_deg": 40, "azimuth_deg": -30,
              "irradiance": 3, "angular_radius_deg": 0.265}],
  "render": {"spp": 8, "seed": 1}
})";

class InfoCli : public ::testing::Test {
  protected:
    // Runs `brdfkit ARGS` and expects success.
    RunResult run_ok(const std::string& args) {
        RunResult r = test::run_cli(dir_, args);
        EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.err;
        return r;
    }
    // `info FILE` as text, which must name the kind, and `info FILE --json`, parsed.
    nlohmann::json info(const std::filesystem::path& file, const std::string& kind_text) {
        const RunResult text = run_ok("info " + quoted(file));
        EXPECT_NE(text.out.find("kind: " + kind_text), std::string::npos) << text.out;
        const RunResult json = run_ok("info --json " + quoted(file));
        const nlohmann::json j = nlohmann::json::parse(json.out, nullptr, false);
        EXPECT_TRUE(j.is_object()) << json.out;
        EXPECT_EQ(j.value("file", std::string()), file.string());
        text_ = text.out;
        return j;
    }
    // The tiny scene beside its table, in the test folder.
    std::filesystem::path tiny_scene() {
        run_ok("convert analytic:lambert-grey " + quoted(dir_ / "grey.bkt") + " --grid 2x2x2");
        test::write_bytes(dir_ / "tiny_scene.json", kTinyScene);
        return dir_ / "tiny_scene.json";
    }
    std::filesystem::path multiangle_session() {
        run_ok("plan --kind multiangle --out " + quoted(dir_ / "ma.csv"));
        run_ok("capture --device sim --sim-material analytic:metallic-blue --sim-cooled --plan " + quoted(dir_ / "ma.csv") +
               " --out " + quoted(dir_ / "s1"));
        return dir_ / "s1";
    }

    test::TempDir dir_;
    std::string text_;  // the text output of the last info()
};

TEST_F(InfoCli, DescribesAPlan) {
    run_ok("plan --kind uniform --n-sigma 4 --n-vartheta 5 --n-phi 3 --out " + quoted(dir_ / "plan.csv"));
    const nlohmann::json j = info(dir_ / "plan.csv", "brdfkit measurement plan");
    EXPECT_EQ(j["plan_kind"], "uniform");
    const int positions = j["positions"].get<int>(), unreachable = j["unreachable"].get<int>();
    EXPECT_GT(positions, 10);
    EXPECT_GE(unreachable, 1) << "the retro-reflection geometry sigma = vartheta = 0";
    EXPECT_NEAR(j["coverage_percent"].get<double>(), 100.0 * positions / (positions + unreachable), 0.01);
    EXPECT_NE(j["gonio"].get<std::string>().find("GONIO-SIM-4"), std::string::npos);
    EXPECT_GE(j["motor_time_s"]["ordered"].get<double>(), j["motor_time_s"]["lower_bound"].get<double>());
    EXPECT_LE(j["motor_time_s"]["ordered"].get<double>(), j["motor_time_s"]["given_order"].get<double>());
    ASSERT_EQ(j["unreachable_geometries"].size(), size_t(unreachable));
    EXPECT_EQ(j["unreachable_geometries"][0]["label"], "u-s0-v0-p0");
    EXPECT_NE(text_.find("positions: " + std::to_string(positions)), std::string::npos) << text_;
}

TEST_F(InfoCli, DescribesACaptureSessionAndWhatIsMissing) {
    const std::filesystem::path session = multiangle_session();
    nlohmann::json j = info(session, "brdfkit capture session");
    EXPECT_EQ(j["plan"]["positions"], 11);
    EXPECT_EQ(j["rows"]["planned"], 11);
    EXPECT_EQ(j["rows"]["journaled"], 11);
    EXPECT_EQ(j["rows"]["complete"], true);
    EXPECT_EQ(j["status"], "complete");
    EXPECT_EQ(j["measured"]["sim_material"], "analytic:metallic-blue");
    EXPECT_GE(j["calibration_epochs"].size(), 1u);
    EXPECT_EQ(j["calibration_epochs"][0]["start_row"], 0);
    EXPECT_EQ(j["journal"]["rows"], 11);
    EXPECT_NE(text_.find("journaled: 11"), std::string::npos) << text_;
    EXPECT_EQ(info(session / "session.json", "brdfkit capture session")["rows"], j["rows"]) << "session.json = its folder";

    // A run cut off after 8 rows, mid-way through the 9th: 8 of 11 journaled, the torn row named.
    std::string journal = test::read_bytes(session / "capture.samples.csv");
    size_t cut = 0;
    for (int newlines = 0; newlines < 2 + 8; ++newlines) cut = journal.find('\n', cut) + 1;
    test::write_bytes(session / "capture.samples.csv", journal.substr(0, cut) + "8,15,0,3");
    j = info(session, "brdfkit capture session");
    EXPECT_EQ(j["rows"]["journaled"], 8);
    EXPECT_EQ(j["rows"]["complete"], false);
    EXPECT_TRUE(j["journal"].contains("torn_last_row_dropped")) << j.dump(1);
}

TEST_F(InfoCli, DescribesASceneWithTheHashItsRenderRecords) {
    const std::filesystem::path scene = tiny_scene();
    const nlohmann::json j = info(scene, "brdfkit scene file");
    EXPECT_EQ(j["camera"]["resolution"], nlohmann::json({32, 24}));
    EXPECT_NEAR(j["camera"]["vfov_deg"].get<double>(), 30, 1e-9);
    EXPECT_EQ(j["materials"]["grey"], "table grey.bkt");
    EXPECT_EQ(j["objects"].size(), 2u);
    EXPECT_EQ(j["objects"][0]["type"], "sphere");
    EXPECT_EQ(j["environment"]["uniform"], nlohmann::json({0.5, 0.6, 0.8}));
    ASSERT_EQ(j["lights"].size(), 1u);
    EXPECT_NEAR(j["lights"][0]["angular_radius_deg"].get<double>(), 0.265, 1e-9);
    EXPECT_EQ(j["render"]["spp"], 8);
    const std::string hash = j["scene_hash"];
    EXPECT_EQ(hash.size(), 16u);

    run_ok("render " + quoted(scene) + " --out " + quoted(dir_ / "tiny.exr"));
    const nlohmann::json exr = info(dir_ / "tiny.exr", "HDR image");
    EXPECT_EQ(exr["render"]["scene_hash"], hash);
}

TEST_F(InfoCli, DescribesALightsFile) {
    const std::filesystem::path hdri = test::shared_data("hdri/syferfontein_18d_clear_1k.hdr");
    run_ok("hdri extract " + quoted(hdri) + " --out-hdri " + quoted(dir_ / "clipped.exr") + " --out-lights " +
           quoted(dir_ / "lights.json") + " --sun-ratio model");
    const nlohmann::json j = info(dir_ / "lights.json", "brdfkit lights file");
    EXPECT_EQ(j["source_file"], "syferfontein_18d_clear_1k.hdr");
    ASSERT_EQ(j["light_count"], 1);
    const nlohmann::json& sun = j["lights"][0];
    // docs/formats.md#lights-files: the sun at 18.36° elevation, azimuth −35.87°, E_sun:E_sky 7.23.
    EXPECT_NEAR(sun["elevation_deg"].get<double>(), 18.357, 0.01);
    EXPECT_NEAR(sun["azimuth_deg"].get<double>(), -35.87, 0.01);
    EXPECT_EQ(sun["irradiance"].size(), 3u);
    EXPECT_GT(sun["illuminance_lux"].get<double>(), 1000);
    EXPECT_NEAR(j["sun_correction"]["found_ratio"].get<double>(), 7.23, 0.01);
    EXPECT_EQ(j["sun_correction"]["applied"], false);
    EXPECT_EQ(j["sky"]["class"], "clear");
}

TEST_F(InfoCli, DescribesAFilmCheckpoint) {
    const std::filesystem::path scene = tiny_scene();
    run_ok("render " + quoted(scene) + " --out " + quoted(dir_ / "tiny.exr") + " --checkpoint " + quoted(dir_ / "ck"));
    const nlohmann::json scene_facts = info(scene, "brdfkit scene file");
    const nlohmann::json j = info(dir_ / "ck" / "film-rank0-of-1.bkfilm", "brdfkit film checkpoint");
    EXPECT_EQ(j["scene_hash"], scene_facts["scene_hash"]);
    EXPECT_EQ(j["seed"], 1);
    EXPECT_EQ(j["width"], 32);
    EXPECT_EQ(j["height"], 24);
    EXPECT_EQ(j["share"], "0 of 1");
    EXPECT_EQ(j["stored_pixels"], 32 * 24);
    EXPECT_EQ(j["spp_done"], 8);
    EXPECT_EQ(j["shadow_catcher"], false);
    EXPECT_EQ(j["settings_hash"].get<std::string>().size(), 16u);
    ASSERT_EQ(j["mean_radiance"].size(), 3u);
    EXPECT_GT(j["mean_radiance"][2].get<double>(), 0);
}

TEST_F(InfoCli, DescribesABatchManifestAndNamesItsBadLine) {
    test::write_bytes(dir_ / "fits.txt",
                      "# INPUT PRESET OUTPUT\n"
                      "s2 fast tables/blue.bkt\n"
                      "\"my paint.samples.csv\" balanced \"tables/my paint.bkt\" bands=input   # a comment\n");
    const nlohmann::json j = info(dir_ / "fits.txt", "batch fit manifest");
    EXPECT_EQ(j["entries"], 2);
    EXPECT_EQ(j["presets"]["fast"], 1);
    EXPECT_EQ(j["presets"]["balanced"], 1);
    EXPECT_EQ(j["outputs_present"], 0);
    EXPECT_EQ(j["entry_list"][1]["input"], "my paint.samples.csv");
    EXPECT_EQ(j["entry_list"][1]["bands"], "input");
    EXPECT_EQ(j["entry_list"][1]["line"], 3);

    test::write_bytes(dir_ / "bad.txt", "s2 fast blue.bkt\ns3 quick red.bkt\n");
    const RunResult bad = test::run_cli(dir_, "info " + quoted(dir_ / "bad.txt"));
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("bad.txt:2:"), std::string::npos) << bad.err;
}

TEST_F(InfoCli, DescribesGeometryListsAndEvalOutput) {
    test::write_bytes(dir_ / "geo.csv", "theta_i,phi_i,theta_o,phi_o\n45,0,45,180\n45,0,30,180\n");
    nlohmann::json j = info(dir_ / "geo.csv", "geometry list");
    EXPECT_EQ(j["rows"], 2);
    EXPECT_EQ(j["ranges"]["theta_o"], nlohmann::json({30.0, 45.0}));
    run_ok("eval analytic:pearl-colorshift --geometries " + quoted(dir_ / "geo.csv") + " --out " + quoted(dir_ / "f.csv"));
    j = info(dir_ / "f.csv", "evaluated geometry list");
    EXPECT_EQ(j["bands"], nlohmann::json({"r", "g", "b"}));
    EXPECT_NEAR(j["ranges"]["r"][1].get<double>(), 20.031, 0.001) << "the README's eval example";
}

TEST_F(InfoCli, DescribesAReportFolderAndAPng) {
    const std::filesystem::path scene = tiny_scene();
    run_ok("render " + quoted(scene) + " --out " + quoted(dir_ / "tiny.exr") + " --png " + quoted(dir_ / "tiny.png") +
           " --report " + quoted(dir_ / "report"));
    nlohmann::json j = info(dir_ / "report", "brdfkit report folder");
    const nlohmann::json& files = j["files"];
    EXPECT_NE(std::find(files.begin(), files.end(), "index.html"), files.end()) << files;
    EXPECT_EQ(j["numbers_file"], "render_report.json");
    EXPECT_EQ(j["numbers"]["spp"], 8);
    j = info(dir_ / "tiny.png", "PNG image");
    EXPECT_EQ(j["width"], 32);
    EXPECT_EQ(j["height"], 24);
    EXPECT_GT(j["luminance"]["mean"].get<double>(), 0);
}

// Anything info does not know: one line on stderr naming the file, exit 1, nothing on stdout.
TEST_F(InfoCli, UnknownFilesAreOneLineNamingTheFile) {
    test::write_bytes(dir_ / "notes.txt", "shopping list\nmilk\n");
    test::write_bytes(dir_ / "other.json", "{\"answer\": 42}\n");
    std::filesystem::create_directory(dir_ / "empty folder");
    for (const char* name : {"notes.txt", "other.json", "empty folder", "missing.bkt"}) {
        SCOPED_TRACE(name);
        const RunResult r = test::run_cli(dir_, "info " + quoted(dir_ / name));
        EXPECT_EQ(r.exit_code, 1);
        EXPECT_TRUE(r.out.empty()) << r.out;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
        EXPECT_EQ(r.err.rfind("brdfkit: error: ", 0), 0u) << r.err;
        EXPECT_NE(r.err.find((dir_ / name).string()), std::string::npos) << r.err;
    }
}

}  // namespace
}  // namespace brdfkit
