// Runs the brdfkit binary as a user would and checks exit codes, messages and written files.
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/data_formats/sample_set.h>

#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <sstream>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;

RunResult run(const test::TempDir& dir, const std::string& args) { return test::run_cli(dir, args); }

TEST(Cli, UsageErrorsExitWithTwo) {
    test::TempDir dir;
    EXPECT_EQ(run(dir, "").exit_code, 2);
    EXPECT_EQ(run(dir, "no-such-command").exit_code, 2);
    EXPECT_EQ(run(dir, "info").exit_code, 2);
    EXPECT_EQ(run(dir, "convert in.bkt out.binary --merl-positions middle").exit_code, 2);
    EXPECT_EQ(run(dir, "--help").exit_code, 0);
}

TEST(Cli, RuntimeErrorsExitWithOneAndNameTheFile) {
    test::TempDir dir;
    RunResult missing = run(dir, "info " + quoted(dir / "missing.bkt"));
    EXPECT_EQ(missing.exit_code, 1);
    EXPECT_NE(missing.err.find("missing.bkt"), std::string::npos) << missing.err;
    EXPECT_EQ(std::count(missing.err.begin(), missing.err.end(), '\n'), 1) << "one line: " << missing.err;

    test::write_bytes(dir / "garbage.bkt", "\x89" "BKT\r\n\x1a\nthis is not a table");
    RunResult garbage = run(dir, "info " + quoted(dir / "garbage.bkt"));
    EXPECT_EQ(garbage.exit_code, 1);
    EXPECT_NE(garbage.err.find("garbage.bkt"), std::string::npos) << garbage.err;

    test::write_bytes(dir / "bad.hdr", "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1000000000 +X 1000000000\n");
    RunResult huge = run(dir, "info " + quoted(dir / "bad.hdr"));
    EXPECT_EQ(huge.exit_code, 1);
    EXPECT_NE(huge.err.find("bad.hdr"), std::string::npos) << huge.err;

    RunResult unknown = run(dir, "eval analytic:no-such-paint --geometries " + quoted(dir / "g.csv"));
    EXPECT_EQ(unknown.exit_code, 1);
    EXPECT_NE(unknown.err.find("pearl-colorshift"), std::string::npos) << "lists the valid names: " << unknown.err;
}

TEST(Cli, InfoDescribesARealHdriAsJson) {
    test::TempDir dir;
    RunResult r = run(dir, "info --json " + quoted(test::shared_data("hdri/syferfontein_18d_clear_1k.hdr")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["width"], 1024);
    EXPECT_EQ(j["height"], 512);
    EXPECT_NEAR(j["luminance"]["max"].get<double>(), 134650, 1000);
    EXPECT_NEAR(j["equirect"]["brightest_pixel_elevation_deg"].get<double>(), 18.5, 0.5);
    EXPECT_GT(j["dynamic_range"]["log10"].get<double>(), 6);
}

TEST(Cli, ConvertsAnalyticPaintToMerlToTableAndEvaluates) {
    test::TempDir dir;
    ASSERT_EQ(run(dir, "convert analytic:metallic-blue " + quoted(dir / "paint.binary")).exit_code, 0);
    RunResult to_table = run(dir, "convert " + quoted(dir / "paint.binary") + " " + quoted(dir / "paint.bkt") +
                                      " --grid fast");
    ASSERT_EQ(to_table.exit_code, 0) << to_table.err;
    auto table = read_brdf_table(dir / "paint.bkt");
    ASSERT_TRUE(table) << table.error().message;
    EXPECT_EQ(table->grid().node_count(), 16 * 48 * 8);
    EXPECT_EQ(table->metadata()["merl_positions"], "center");

    test::write_bytes(dir / "g.csv", "name,theta_i,phi_i,theta_o,phi_o\nspec,45,0,45,180\ndiffuse,30,0,60,90\n");
    RunResult eval = run(dir, "eval analytic:metallic-blue --geometries " + quoted(dir / "g.csv") + " --out " +
                                  quoted(dir / "out.csv"));
    ASSERT_EQ(eval.exit_code, 0) << eval.err;
    const std::string out = test::read_bytes(dir / "out.csv");
    EXPECT_EQ(out.substr(0, out.find('\n')), "name,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi,r,g,b");
    EXPECT_NE(out.find("spec,45,0,45,180,45,0,"), std::string::npos) << out;

    RunResult table_eval = run(dir, "eval " + quoted(dir / "paint.bkt") + " --geometries " + quoted(dir / "g.csv"));
    ASSERT_EQ(table_eval.exit_code, 0) << table_eval.err;
    EXPECT_NE(table_eval.out.find("diffuse,30,0,60,90,"), std::string::npos) << table_eval.out;

    test::write_bytes(dir / "bad.csv", "theta_i,phi_i,theta_o\n1,2,3\n");
    RunResult bad = run(dir, "eval analytic:metallic-blue --geometries " + quoted(dir / "bad.csv"));
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("phi_o"), std::string::npos) << bad.err;
}

// convert writes tables interpolated in log(f + c) (version 2) unless asked for f (version 1);
// info and --json say which, and the two agree at the nodes.
TEST(Cli, ConvertWritesLogTablesUnlessAskedForLinear) {
    test::TempDir dir;
    RunResult log = run(dir, "convert analytic:metallic-blue " + quoted(dir / "log.bkt") + " --grid fast --json");
    ASSERT_EQ(log.exit_code, 0) << log.err;
    EXPECT_EQ(nlohmann::json::parse(log.out)["interpolation"], "trilinear in log(f + log_offset), node index");
    ASSERT_EQ(run(dir, "convert analytic:metallic-blue " + quoted(dir / "lin.bkt") + " --grid fast --interpolation linear")
                  .exit_code,
              0);
    const std::string bytes = test::read_bytes(dir / "log.bkt");
    ASSERT_GT(bytes.size(), 12u);
    EXPECT_EQ(bytes[8], 2) << "format version";
    EXPECT_EQ(test::read_bytes(dir / "lin.bkt")[8], 1);
    auto a = read_brdf_table(dir / "log.bkt"), b = read_brdf_table(dir / "lin.bkt");
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->interpolation(), TableInterpolation::Log);
    EXPECT_EQ(b->interpolation(), TableInterpolation::Linear);
    const SpecularCoordsd node{a->grid().sigma.node(5), a->grid().vartheta.node(7), a->grid().phi.node(3)};
    EXPECT_NEAR(a->eval(node, 1), b->eval(node, 1), 1e-3 * b->eval(node, 1));
    RunResult info = run(dir, "info --json " + quoted(dir / "log.bkt"));
    ASSERT_EQ(info.exit_code, 0) << info.err;
    EXPECT_EQ(nlohmann::json::parse(info.out)["kind"], "brdfkit BRDF table (.bkt v2)");
    EXPECT_EQ(run(dir, "convert analytic:metallic-blue x.bkt --interpolation cubic").exit_code, 2);
}

TEST(Cli, ConvertsMeasuredDataAndImages) {
    test::TempDir dir;
    RunResult r = run(dir, "convert " + quoted(test::shared_data("brdf/cornell_garnet_red.brdf")) + " " +
                               quoted(dir / "garnet.samples.csv") + " --bands rgb");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto set = read_sample_set(dir / "garnet.samples.csv");
    ASSERT_TRUE(set) << set.error().message;
    EXPECT_EQ(set->samples.size(), 1439u);
    ASSERT_EQ(set->bands.size(), 3u);
    EXPECT_EQ(set->bands[0].name, "r");

    RunResult exr = run(dir, "convert " + quoted(test::shared_data("hdri/venice_sunset_1k.hdr")) + " " +
                                 quoted(dir / "venice.exr") + " --exr-pixel float");
    ASSERT_EQ(exr.exit_code, 0) << exr.err;
    auto a = read_hdr_image(test::shared_data("hdri/venice_sunset_1k.hdr"));
    auto b = read_hdr_image(dir / "venice.exr");
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->pixels, b->pixels);

    RunResult cannot = run(dir, "convert " + quoted(dir / "venice.exr") + " " + quoted(dir / "x.bkt"));
    EXPECT_EQ(cannot.exit_code, 1);
    EXPECT_NE(cannot.err.find("cannot convert"), std::string::npos) << cannot.err;
}

TEST(Cli, DevicesListsTheSimulatedInstruments) {
    test::TempDir dir;
    RunResult sim = run(dir, "devices --sim");
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
    EXPECT_NE(sim.out.find("gonioreflectometer"), std::string::npos) << sim.out;
    EXPECT_NE(sim.out.find("GONIO-0001"), std::string::npos) << sim.out;
    EXPECT_NE(sim.out.find("CAM-0001"), std::string::npos) << sim.out;
    RunResult json = run(dir, "devices --sim --json");
    ASSERT_EQ(json.exit_code, 0) << json.err;
    const nlohmann::json j = nlohmann::json::parse(json.out);
    ASSERT_EQ(j.size(), 2u);
    EXPECT_EQ(j[0]["kind"], "gonioreflectometer");
    EXPECT_EQ(j[1]["kind"], "camera");
    // This machine has no such USB devices: the plain listing says so and still succeeds.
    RunResult usb = run(dir, "devices");
    if (usb.exit_code == 0 && usb.out.find("no gonioreflectometer") == std::string::npos)
        GTEST_SKIP() << "real instruments are connected: " << usb.out;
    EXPECT_EQ(usb.exit_code, 0) << usb.err;
    EXPECT_NE(usb.out.find("1209:b0a1"), std::string::npos) << usb.out;
}

TEST(Cli, PlanWritesAnOrderedPlanAndReportsUnreachable) {
    test::TempDir dir;
    RunResult ma = run(dir, "plan --kind multiangle --out " + quoted(dir / "ma.csv"));
    ASSERT_EQ(ma.exit_code, 0) << ma.err;
    EXPECT_NE(ma.out.find("11 positions, 0 unreachable"), std::string::npos) << ma.out;
    EXPECT_NE(test::read_bytes(dir / "ma.csv").find("45as110"), std::string::npos);
    RunResult uniform = run(dir, "plan --out " + quoted(dir / "u.csv"));
    ASSERT_EQ(uniform.exit_code, 0) << uniform.err;
    EXPECT_NE(uniform.out.find("unreachable u-"), std::string::npos) << "retro-reflection is reported: " << uniform.out;
    RunResult again = run(dir, "plan --kind file --from " + quoted(dir / "ma.csv") + " --out " + quoted(dir / "ma2.csv"));
    EXPECT_EQ(again.exit_code, 0) << again.err;
    test::write_bytes(dir / "bad.csv", "not a plan\n");
    RunResult bad = run(dir, "plan --kind file --from " + quoted(dir / "bad.csv") + " --out " + quoted(dir / "x.csv"));
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("bad.csv"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace brdfkit
