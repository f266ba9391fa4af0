// json_cli_test.cpp — `--json` of convert, eval, plan, capture and demo: standard output is one
// JSON document (nothing else on it) naming the files written, with the counts and the numbers
// the text prints; the files it names exist.
#include "cli_run.h"
#include "test_util.h"

#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/sample_set.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <string>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;
namespace fs = std::filesystem;

// Runs `brdfkit ARGS` and parses its standard output as one JSON document (a failed parse
// throws, which fails the test with the output in the message).
nlohmann::json run_json(const test::TempDir& dir, const std::string& args) {
    const RunResult r = test::run_cli(dir, args);
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << "not one JSON document: " << r.out;
    return j.is_discarded() ? nlohmann::json::object() : j;
}

TEST(JsonCli, Convert) {
    test::TempDir dir;
    const nlohmann::json table = run_json(dir, "convert analytic:metallic-blue " + quoted(dir / "p.bkt") + " --grid fast --json");
    EXPECT_EQ(table["conversion"], "table");
    EXPECT_EQ(table["out"], (dir / "p.bkt").string());
    EXPECT_EQ(table["grid"]["sigma"], 16);
    EXPECT_EQ(table["nodes"], 16 * 48 * 8);
    EXPECT_EQ(table["bands"], nlohmann::json::array({"r", "g", "b"}));
    auto written = read_brdf_table(dir / "p.bkt");
    ASSERT_TRUE(written) << written.error().message;
    EXPECT_EQ(table["table"], written->to_string());

    const nlohmann::json merl = run_json(dir, "convert " + quoted(dir / "p.bkt") + " " + quoted(dir / "p.binary") + " --json");
    EXPECT_EQ(merl["conversion"], "merl");
    EXPECT_EQ(merl["merl_positions"], "center");
    EXPECT_TRUE(fs::is_regular_file(dir / "p.binary"));

    const nlohmann::json image = run_json(dir, "convert " + quoted(test::shared_data("hdri/syferfontein_18d_clear_1k.hdr")) +
                                                   " " + quoted(dir / "h.exr") + " --exr-compression PIZ --json");
    EXPECT_EQ(image["conversion"], "image");
    EXPECT_EQ(image["format"], "exr");
    EXPECT_EQ(image["exr_compression"], "piz");
    EXPECT_EQ(image["width"], 1024);
    EXPECT_EQ(image["height"], 512);
}

TEST(JsonCli, Eval) {
    test::TempDir dir;
    test::write_bytes(dir / "g.csv", "theta_i,phi_i,theta_o,phi_o\n45,0,45,180\n45,0,30,180\n\n30,0,60,90\n");
    const nlohmann::json j = run_json(dir, "eval analytic:pearl-colorshift --geometries " + quoted(dir / "g.csv") +
                                               " --out " + quoted(dir / "out.csv") + " --json");
    EXPECT_EQ(j["geometries"], 3);
    EXPECT_EQ(j["bands"], nlohmann::json::array({"r", "g", "b"}));
    EXPECT_EQ(j["out"], (dir / "out.csv").string());
    EXPECT_NE(j["source"].get<std::string>().find("pearl-colorshift"), std::string::npos);
    const std::string csv = test::read_bytes(dir / "out.csv");
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4) << "the header and the 3 rows (the empty line skipped): " << csv;
}

TEST(JsonCli, Plan) {
    test::TempDir dir;
    const nlohmann::json j = run_json(dir, "plan --n-sigma 3 --n-vartheta 3 --n-phi 2 --out " + quoted(dir / "p.csv") +
                                               " --report " + quoted(dir / "rep") + " --json");
    EXPECT_EQ(j["plan_kind"], "uniform");
    EXPECT_GT(j["positions"].get<int>(), 0) << j.dump();
    ASSERT_EQ(j["unreachable_geometries"].size(), j["unreachable"].get<size_t>());
    for (const nlohmann::json& u : j["unreachable_geometries"]) EXPECT_FALSE(u["reason"].get<std::string>().empty());
    EXPECT_GE(j["motor_time_s"].get<double>(), j["motor_time_lower_bound_s"].get<double>());
    EXPECT_EQ(j["out"], (dir / "p.csv").string());
    EXPECT_EQ(j["report"], (dir / "rep" / "index.html").string());
    EXPECT_TRUE(fs::is_regular_file(dir / "rep" / "index.html"));
}

TEST(JsonCli, Capture) {
    test::TempDir dir;
    ASSERT_EQ(test::run_cli(dir, "plan --n-sigma 3 --n-vartheta 3 --n-phi 2 --out " + quoted(dir / "p.csv")).exit_code, 0);
    const nlohmann::json j = run_json(dir, "capture --device sim --plan " + quoted(dir / "p.csv") + " --out " +
                                               quoted(dir / "s") + " --json");
    EXPECT_EQ(j["session"], (dir / "s").string());
    EXPECT_EQ(j["device"], "sim");
    EXPECT_EQ(j["clock"], "simulated");
    EXPECT_TRUE(j["complete"].get<bool>());
    EXPECT_EQ(j["measured"], j["planned"]);
    EXPECT_EQ(j["positions"], j["planned"]);
    EXPECT_GT(j["duration_s"].get<double>(), j["motor_s"].get<double>()) << "exposures and calibration take time too";
    EXPECT_TRUE(j["faults"].is_object());
    auto samples = read_sample_set(j["journal"].get<std::string>());
    ASSERT_TRUE(samples) << samples.error().message;
    EXPECT_EQ(int64_t(samples->samples.size()), j["measured"].get<int64_t>());
}

TEST(JsonCli, DemoQuick) {
    test::TempDir dir;
    const fs::path out = dir / "demo";
    const nlohmann::json j = run_json(dir, "demo --quick --json --out " + quoted(out));
    EXPECT_TRUE(j["errors"].empty()) << j["errors"].dump();
    EXPECT_EQ(j["report"], fs::absolute(out / "index.html").string());
    const nlohmann::json& files = j["files"];
    for (const char* key : {"plan", "session", "journal", "table", "report_html", "report_json"})
        EXPECT_TRUE(fs::exists(files[key].get<std::string>())) << key << ": " << files[key];
    EXPECT_EQ(files["overlays"].size(), 2u);
    EXPECT_EQ(files["renders"].size(), 5u) << "4 renders and the difference";
    EXPECT_EQ(j["renders"], 5);
    for (const nlohmann::json& f : files["renders"]) EXPECT_TRUE(fs::is_regular_file(f.get<std::string>())) << f;
    EXPECT_GT(j["capture"]["samples"].get<int>(), 0);
    EXPECT_EQ(j["fit"]["preset"], "fast");
    ASSERT_EQ(j["hdri"].size(), 2u);
    EXPECT_TRUE(j["hdri"][1]["correction_applied"].get<bool>()) << "the clipped sky's sun is raised";
    // The same numbers as report.json.
    const nlohmann::json report = nlohmann::json::parse(test::read_bytes(out / "report.json"));
    EXPECT_EQ(j["fit"]["heldout_log_rmse_all"], report["fit_summary"]["heldout_log_rmse_all"]);
    EXPECT_EQ(j["hdri"][1]["correction"]["factor"], report["hdri"][1]["factor"]);
    EXPECT_GT(j["seconds"].get<double>(), 0);
    EXPECT_FALSE(j["stages"].empty());
}

}  // namespace
}  // namespace brdfkit
