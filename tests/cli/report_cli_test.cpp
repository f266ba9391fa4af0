// report_cli_test.cpp — `--report DIR` on the commands, as a user runs them: capture, hdri
// analyze, hdri extract and render each write DIR/index.html with their section of the lab
// report and DIR/<command>_report.json with the numbers, offline and without machine paths
// (report_checks.h); `--report R.json` writes the JSON alone; a folder that cannot be made
// fails at once with exit 1, naming it, before the command does its work; and one command's
// report opens in headless Chromium (skipped where Chromium is missing).
#include "cli_run.h"
#include "report_checks.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;

std::string syferfontein() { return quoted(test::shared_data("hdri/syferfontein_18d_clear_1k.hdr")); }

bool has_anchor(const std::string& html, const std::string& id) {
    return html.find("id=\"" + id + "\"") != std::string::npos;
}

nlohmann::json read_json(const std::filesystem::path& file) {
    EXPECT_TRUE(std::filesystem::is_regular_file(file)) << file;
    return nlohmann::json::parse(test::read_bytes(file), nullptr, false);
}

TEST(ReportCli, CaptureWritesItsSection) {
    test::TempDir dir;
    ASSERT_EQ(test::run_cli(dir, "plan --n-sigma 3 --n-vartheta 4 --n-phi 2 --out " + quoted(dir / "plan.csv")).exit_code, 0);
    const std::filesystem::path rep = dir / "capture-report";
    RunResult r = test::run_cli(dir, "capture --device sim --plan " + quoted(dir / "plan.csv") + " --out " +
                                         quoted(dir / "s") + " --report " + quoted(rep));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("wrote " + (rep / "index.html").string()), std::string::npos) << r.out;
    const std::string html = test::read_offline_report(rep);
    EXPECT_TRUE(has_anchor(html, "capture"));
    EXPECT_TRUE(has_anchor(html, "samples-rejected-or-flagged"));
    EXPECT_FALSE(has_anchor(html, "fit")) << "the capture's part alone";
    EXPECT_NE(html.find("σ, mirror direction from the normal [deg]"), std::string::npos) << "coverage plot with its unit";
    EXPECT_NE(html.find("Motor time:"), std::string::npos);
    const nlohmann::json j = read_json(rep / "capture_report.json");
    ASSERT_FALSE(j.is_discarded());
    std::printf("capture report: %d positions, %d unreachable, %d samples, motor %.1f s (lower bound %.1f s)\n",
                j["positions"].get<int>(), j["unreachable"].get<int>(), j["samples"].get<int>(),
                j["motor_time_s"].get<double>(), j["motor_time_lower_bound_s"].get<double>());
    EXPECT_TRUE(j["complete"].get<bool>());
    EXPECT_GT(j["samples"].get<int>(), 5);
    EXPECT_EQ(j["measured"].get<int>(), j["planned"].get<int>());
    EXPECT_GE(j["motor_time_s"].get<double>(), j["motor_time_lower_bound_s"].get<double>());
    // R.json: the numbers alone, no folder.
    RunResult js = test::run_cli(dir, "capture --device sim --plan " + quoted(dir / "plan.csv") + " --out " +
                                          quoted(dir / "s2") + " --report " + quoted(dir / "cap.json"));
    ASSERT_EQ(js.exit_code, 0) << js.err;
    EXPECT_EQ(read_json(dir / "cap.json")["samples"], j["samples"]) << "the same bench, seed and plan";
    EXPECT_FALSE(std::filesystem::is_directory(dir / "cap.json"));
}

// The plan's part alone: counts, motor times, the planned geometries' coverage and every
// unreachable geometry with its reason, the same numbers in plan_report.json.
TEST(ReportCli, PlanWritesItsSection) {
    test::TempDir dir;
    const std::filesystem::path rep = dir / "plan-report";
    RunResult r = test::run_cli(dir, "plan --out " + quoted(dir / "plan.csv") + " --report " + quoted(rep));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("wrote " + (rep / "index.html").string()), std::string::npos) << r.out;
    const std::string html = test::read_offline_report(rep);
    EXPECT_TRUE(has_anchor(html, "plan"));
    EXPECT_TRUE(has_anchor(html, "unreachable-geometries"));
    EXPECT_FALSE(has_anchor(html, "capture")) << "the plan's part alone";
    EXPECT_NE(html.find("σ of the planned geometries"), std::string::npos);
    EXPECT_NE(html.find("ϑ, aspecular angle [deg]"), std::string::npos) << "coverage plot with its unit";
    const nlohmann::json j = read_json(rep / "plan_report.json");
    ASSERT_FALSE(j.is_discarded());
    EXPECT_EQ(j["positions"], 479);  // the default uniform plan, as `brdfkit plan` prints it
    EXPECT_EQ(j["unreachable"], 8);
    EXPECT_GE(j["motor_time_s"].get<double>(), j["motor_time_lower_bound_s"].get<double>());
    // Every unreachable geometry is listed with the kinematics' reason.
    size_t listed = 0;
    for (size_t at = html.find("<td>not reachable"); at != std::string::npos; at = html.find("<td>not reachable", at + 1))
        ++listed;
    EXPECT_GE(listed, 1u);
    // The first geometry the command prints as "unreachable LABEL: reason" is in the table.
    const size_t line = r.out.find("\nunreachable ");
    ASSERT_NE(line, std::string::npos) << r.out;
    const size_t label_at = line + std::string("\nunreachable ").size();
    const std::string label = r.out.substr(label_at, r.out.find(':', label_at) - label_at);
    EXPECT_NE(html.find("<td>" + label + "</td>"), std::string::npos) << label;
}

// The generated sky's part: its HDRI analysis, which must find what the sky was made with —
// its CIE type and its true E_sun : E_sky.
TEST(ReportCli, SkyWritesTheAnalysisOfTheSkyItMade) {
    test::TempDir dir;
    const std::filesystem::path rep = dir / "sky-report";
    RunResult r = test::run_cli(dir, "sky --type 12 --sun-elevation 35 --sun-azimuth 200 --width 512 --out " +
                                         quoted(dir / "clear.exr") + " --report " + quoted(rep));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("wrote " + (rep / "index.html").string()), std::string::npos) << r.out;
    const std::string html = test::read_offline_report(rep);
    EXPECT_TRUE(has_anchor(html, "hdri-analysis"));
    EXPECT_NE(html.find("Its true E_sun : E_sky is"), std::string::npos);
    EXPECT_TRUE(std::filesystem::is_regular_file(rep / "sky_overlay.png"));
    const nlohmann::json j = read_json(rep / "sky_report.json");
    ASSERT_FALSE(j.is_discarded());
    const double truth = j["sun_to_sky_ratio"].get<double>(), found = j["analysis"]["found_ratio"].get<double>();
    std::printf("sky report: true E_sun:E_sky %.4f, found %.4f, best CIE type %d\n", truth, found,
                j["analysis"]["sky"]["best_type"].get<int>());
    EXPECT_NEAR(found / truth, 1.0, 0.02);
    EXPECT_EQ(j["analysis"]["sky"]["best_type"], 12);
    // --json keeps stdout for the JSON alone.
    RunResult js = test::run_cli(dir, "sky --type 12 --sun-elevation 35 --sun-azimuth 200 --width 64 --out " +
                                          quoted(dir / "small.exr") + " --json --report " + quoted(dir / "sky.json"));
    ASSERT_EQ(js.exit_code, 0) << js.err;
    EXPECT_FALSE(nlohmann::json::parse(js.out, nullptr, false).is_discarded()) << js.out;
    EXPECT_TRUE(read_json(dir / "sky.json").contains("analysis"));
}

TEST(ReportCli, HdriAnalyzeWritesItsSectionWithPlotsAndOpensInChromium) {
    test::TempDir dir;
    const std::filesystem::path rep = dir / "hdri-report";
    RunResult r = test::run_cli(dir, "hdri analyze " + syferfontein() + " --report " + quoted(rep));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string html = test::read_offline_report(rep);
    EXPECT_TRUE(has_anchor(html, "hdri-analysis"));
    EXPECT_TRUE(has_anchor(html, "maps-compared"));
    const std::vector<std::string> images = test::image_sources(html);
    ASSERT_EQ(images.size(), 1u);
    EXPECT_EQ(images[0], "hdri_overlay.png");
    EXPECT_EQ(test::read_bytes(rep / "hdri_overlay.png").substr(1, 3), "PNG");
    // The three plots, their axes with units, and a dot per quantity.
    for (const char* text : {"E_sun : E_sky per map", "Luminance range per map", "Dynamic range per map",
                             "luminance [cd/m²]", "E_sun : E_sky (horizontal illuminances) [–]", "1 cd/m² floor",
                             "daylight model target", "max needed for the sky class"})
        EXPECT_NE(html.find(text), std::string::npos) << text;
    EXPECT_NE(html.find("<title>syferfontein_18d_clear_1k.hdr</title>"), std::string::npos) << "the map's category label";
    const nlohmann::json j = read_json(rep / "hdri_report.json");
    ASSERT_FALSE(j.is_discarded());
    EXPECT_EQ(j["file"], "syferfontein_18d_clear_1k.hdr");
    std::printf("hdri analyze report: dynamic range %.3g, E_sun:E_sky %.3f\n", j["dynamic_range"].get<double>(),
                j["found_ratio"].get<double>());
    EXPECT_GT(j["found_ratio"].get<double>(), 1);
    // The page's numbers are the JSON's: the found ratio appears in the table, to 4 digits
    // (%.4g is format_number's form for a value in [1e-4, 1e6)).
    char found[32];
    std::snprintf(found, sizeof found, "%.4g", j["found_ratio"].get<double>());
    EXPECT_NE(html.find(std::string("<td class=\"num\">") + found + "</td>"), std::string::npos) << found;

    if (!test::find_chromium()) GTEST_SKIP() << "chromium is not installed: the report was checked as text only";
    test::check_in_chromium(rep, dir.path());
}

TEST(ReportCli, HdriExtractReportsTheCorrection) {
    test::TempDir dir;
    const std::filesystem::path rep = dir / "extract-report";
    // syferfontein's sun already exceeds the IES clear-day ratio (≈ 7 vs ≈ 2): a fixed target of
    // 20 makes the correction raise it, so the report has before and after.
    RunResult r = test::run_cli(dir, "hdri extract " + syferfontein() + " --out-hdri " + quoted(dir / "c.exr") +
                                         " --out-lights " + quoted(dir / "l.json") + " --sun-ratio fixed:20 --report " +
                                         quoted(rep));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string html = test::read_offline_report(rep);
    EXPECT_TRUE(has_anchor(html, "hdri-analysis"));
    EXPECT_NE(html.find("sun scaled by"), std::string::npos);
    EXPECT_NE(html.find("E_sun : E_sky after correction"), std::string::npos);
    EXPECT_NE(html.find("Sun correction: fixed:20."), std::string::npos);
    EXPECT_EQ(test::image_sources(html), std::vector<std::string>{"hdri_overlay.png"});
    const nlohmann::json j = read_json(rep / "hdri_report.json");
    ASSERT_FALSE(j.is_discarded());
    const nlohmann::json& c = j["sun_correction"];
    std::printf("hdri extract report: found %.3f, target %.3f, factor %.3f\n", c["found_ratio"].get<double>(),
                c["target_ratio"].get<double>(), c["factor"].get<double>());
    EXPECT_TRUE(c["applied"].get<bool>());
    EXPECT_NEAR(c["found_ratio"].get<double>() * c["factor"].get<double>(), 20, 20 * 1e-9);
    EXPECT_TRUE(j.contains("analysis") && j["analysis"].contains("dynamic_range"));
    EXPECT_FALSE(j["lights"].empty());
}

TEST(ReportCli, RenderWritesItsSectionWithTheCatcher) {
    test::TempDir dir;
    test::write_bytes(dir / "scene.json", R"({
      "camera": {"position": [0, -4, 1.5], "target": [0, 0, 0.5], "hfov_deg": 40, "resolution": [48, 32]},
      "materials": {"paint": {"type": "analytic", "preset": "pearl-colorshift"}},
      "objects": [{"type": "sphere", "center": [0, 0, 0.6], "radius": 0.6, "material": "paint"}],
      "environment": {"hdri": ")" + test::shared_data("hdri/syferfontein_18d_clear_1k.hdr").string() + R"("},
      "shadow_catcher": {"height": 0, "size": 30},
      "render": {"spp": 4, "seed": 3}
    })");
    const std::filesystem::path rep = dir / "render-report";
    RunResult r = test::run_cli(dir, "render " + quoted(dir / "scene.json") + " --out " + quoted(dir / "img.exr") +
                                         " --threads 1 --report " + quoted(rep));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string html = test::read_offline_report(rep);
    EXPECT_TRUE(has_anchor(html, "renders"));
    EXPECT_EQ(test::image_sources(html), (std::vector<std::string>{"render.png", "shadow_factor.png"}));
    EXPECT_NE(html.find("catcher: umbra median shadow factor"), std::string::npos);
    EXPECT_NE(html.find("scene.json"), std::string::npos) << "the scene is named (by file name only)";
    const nlohmann::json j = read_json(rep / "render_report.json");
    ASSERT_FALSE(j.is_discarded());
    EXPECT_EQ(j["spp"], 4);
    EXPECT_EQ(j["width"], 48);
    ASSERT_TRUE(j.contains("catcher"));
    const double fraction = j["catcher"]["sky_only_fraction"].get<double>();
    std::printf("render report: %.2f s, sky-only fraction %.3f, umbra median %.3f over %d px\n", j["seconds"].get<double>(),
                fraction, j["catcher"]["umbra_median_shadow_factor"].get<double>(), j["catcher"]["umbra_pixels"].get<int>());
    EXPECT_EQ(fraction, 1) << "no directional light in this scene: all of the catcher's light is the map's";
    EXPECT_GT(j["catcher"]["umbra_pixels"].get<int>(), 0) << "the sphere's shadow (the map's own sun casts it)";
    // --json still prints the statistics alone on stdout (the report line goes to stderr).
    RunResult js = test::run_cli(dir, "render " + quoted(dir / "scene.json") + " --out " + quoted(dir / "img2.exr") +
                                          " --threads 1 --json --report " + quoted(dir / "r.json"));
    ASSERT_EQ(js.exit_code, 0) << js.err;
    EXPECT_FALSE(nlohmann::json::parse(js.out, nullptr, false).is_discarded()) << js.out;
    EXPECT_EQ(read_json(dir / "r.json")["spp"], 4);
}

TEST(ReportCli, AFolderThatCannotBeMadeFailsAtOnceNamingIt) {
    test::TempDir dir;
    test::write_bytes(dir / "a-file", "not a folder\n");
    const std::filesystem::path bad = dir / "a-file" / "report";  // under a regular file: even root cannot
    ASSERT_EQ(test::run_cli(dir, "plan --n-sigma 3 --n-vartheta 3 --n-phi 2 --out " + quoted(dir / "plan.csv")).exit_code, 0);
    test::write_bytes(dir / "scene.json", R"({"environment": {"hdri": ")" +
                                              test::shared_data("hdri/syferfontein_18d_clear_1k.hdr").string() +
                                              R"("}, "render": {"spp": 1}})");
    const std::vector<std::string> commands = {
        "plan --out " + quoted(dir / "plan2.csv"),
        "sky --type 12 --sun-elevation 35 --sun-azimuth 200 --width 64 --out " + quoted(dir / "sky.exr"),
        "capture --device sim --plan " + quoted(dir / "plan.csv") + " --out " + quoted(dir / "session"),
        "hdri analyze " + syferfontein(),
        "hdri extract " + syferfontein() + " --out-hdri " + quoted(dir / "c.exr") + " --out-lights " + quoted(dir / "l.json"),
        "render " + quoted(dir / "scene.json") + " --out " + quoted(dir / "img.exr"),
    };
    for (const std::string& c : commands) {
        RunResult r = test::run_cli(dir, c + " --report " + quoted(bad));
        EXPECT_EQ(r.exit_code, 1) << c << "\n" << r.err;
        EXPECT_NE(r.err.find(bad.string()), std::string::npos) << c << ": the message names the folder: " << r.err;
        EXPECT_NE(r.err.find("cannot create the report folder"), std::string::npos) << r.err;
    }
    std::printf("e.g. %s", test::run_cli(dir, commands[3] + " --report " + quoted(bad)).err.c_str());
    // A folder that exists but takes no files (even root cannot create one in /proc/self): the
    // probe file finds it.
    RunResult ro = test::run_cli(dir, "hdri analyze " + syferfontein() + " --report /proc/self");
    EXPECT_EQ(ro.exit_code, 1) << ro.err;
    EXPECT_NE(ro.err.find("/proc/self: the report folder is not writable"), std::string::npos) << ro.err;
    // Checked before the work: no session, no clipped map, no render.
    EXPECT_FALSE(std::filesystem::exists(dir / "session"));
    EXPECT_FALSE(std::filesystem::exists(dir / "c.exr"));
    EXPECT_FALSE(std::filesystem::exists(dir / "img.exr"));
}

}  // namespace
}  // namespace brdfkit
