// brdfkit hdri analyze / extract: reports, files, exit codes and messages, on a shared real HDRI.
#include <brdfkit/data_formats/hdr_image.h>

#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;

std::string syferfontein() { return quoted(test::shared_data("hdri/syferfontein_18d_clear_1k.hdr")); }

TEST(HdriCli, AnalyzeTextJsonAndOverlay) {
    test::TempDir dir;
    RunResult t = test::run_cli(dir, "hdri analyze " + syferfontein() + " --view-fov 60x45 --view-res 2000x1500");
    ASSERT_EQ(t.exit_code, 0) << t.err;
    std::printf("%s", t.out.c_str());
    EXPECT_NE(t.out.find("dynamic range"), std::string::npos);
    EXPECT_NE(t.out.find("verdict: "), std::string::npos);
    EXPECT_NE(t.out.find("12000x6000"), std::string::npos);
    RunResult j = test::run_cli(dir, "hdri analyze " + syferfontein() + " --json --overlay " + quoted(dir / "o.png"));
    ASSERT_EQ(j.exit_code, 0) << j.err;
    const nlohmann::json r = nlohmann::json::parse(j.out);
    EXPECT_TRUE(r["has_sun"].get<bool>());
    EXPECT_NEAR(r["sun"]["u_deg"].get<double>(), 216, 1.0);
    EXPECT_NEAR(r["sun"]["elevation_deg"].get<double>(), 18.5, 1.0);
    EXPECT_EQ(r["segments"].size(), 16u);
    EXPECT_EQ(r["nits_scale"], 179);
    EXPECT_EQ(test::read_bytes(dir / "o.png").substr(1, 3), "PNG");
}

TEST(HdriCli, ExtractWritesClippedMapAndLights) {
    test::TempDir dir;
    RunResult r = test::run_cli(dir, "hdri extract " + syferfontein() + " --out-hdri " + quoted(dir / "clipped.exr") +
                                         " --out-lights " + quoted(dir / "lights.json") + " --sun-ratio fixed:4 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json out = nlohmann::json::parse(r.out);
    EXPECT_EQ(out["sun_correction"]["ratio_spec"], "fixed:4");
    const nlohmann::json lights = nlohmann::json::parse(test::read_bytes(dir / "lights.json"));
    ASSERT_GE(lights["lights"].size(), 1u);
    EXPECT_EQ(lights["lights"][0]["type"], "directional");
    EXPECT_GE(lights["lights"][0]["angular_radius_deg"].get<double>(), 0.265);
    EXPECT_EQ(lights["sources"].size(), lights["lights"].size());
    auto clipped = read_exr(dir / "clipped.exr");
    ASSERT_TRUE(clipped) << clipped.error().to_string();
    auto original = read_rgbe(test::shared_data("hdri/syferfontein_18d_clear_1k.hdr"));
    ASSERT_TRUE(original);
    EXPECT_EQ(clipped->width, original->width);
    // The sun's pixels were lowered: the clipped map's peak is far below the original's.
    EXPECT_LT(luminance_stats(*clipped).max, 0.01 * luminance_stats(*original).max);
    // Text mode and the model (the default).
    RunResult m = test::run_cli(dir, "hdri extract " + syferfontein() + " --out-hdri " + quoted(dir / "c.hdr") +
                                         " --out-lights " + quoted(dir / "l.json"));
    ASSERT_EQ(m.exit_code, 0) << m.err;
    EXPECT_NE(m.out.find("sun correction (model)"), std::string::npos) << m.out;
    std::printf("%s", m.out.c_str());
}

TEST(HdriCli, ErrorsAndUsage) {
    test::TempDir dir;
    EXPECT_EQ(test::run_cli(dir, "hdri").exit_code, 2);
    EXPECT_EQ(test::run_cli(dir, "hdri analyze").exit_code, 2);
    EXPECT_EQ(test::run_cli(dir, "hdri analyze " + syferfontein() + " --view-fov 60x45").exit_code, 2) << "needs --view-res";
    EXPECT_EQ(test::run_cli(dir, "hdri analyze " + syferfontein() + " --view-fov 60 --view-res 2000x1500").exit_code, 2);
    EXPECT_EQ(test::run_cli(dir, "hdri analyze " + syferfontein() + " --peak-factor 0.5").exit_code, 2);
    EXPECT_EQ(test::run_cli(dir, "hdri extract " + syferfontein() + " --out-hdri x.exr").exit_code, 2);
    RunResult ratio = test::run_cli(dir, "hdri extract " + syferfontein() + " --out-hdri " + quoted(dir / "x.exr") +
                                             " --out-lights " + quoted(dir / "x.json") + " --sun-ratio fixed:zero");
    EXPECT_EQ(ratio.exit_code, 2);
    EXPECT_NE(ratio.err.find("fixed:zero"), std::string::npos) << ratio.err;
    RunResult missing = test::run_cli(dir, "hdri analyze " + quoted(dir / "nope.hdr"));
    EXPECT_EQ(missing.exit_code, 1);
    EXPECT_NE(missing.err.find("nope.hdr"), std::string::npos) << missing.err;
    test::write_bytes(dir / "junk.hdr", "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X");
    RunResult junk = test::run_cli(dir, "hdri analyze " + quoted(dir / "junk.hdr"));
    EXPECT_EQ(junk.exit_code, 1);
    EXPECT_NE(junk.err.find("junk.hdr"), std::string::npos) << junk.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.exr"));
}

}  // namespace
}  // namespace brdfkit
