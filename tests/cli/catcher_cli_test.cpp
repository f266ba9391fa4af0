// The double frame from the command line: a backplate made with brdfkit itself (the HDRI
// rendered through a known camera), `brdfkit backplate align` recovering that camera, and a
// render of a sphere on the shadow catcher in front of the aligned backplate with --shadow-out.
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/hdr_image.h>

#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <numbers>
#include <string>

namespace brdfkit {
namespace {

using test::quoted;


std::filesystem::path hdri() { return test::shared_data("hdri/syferfontein_18d_clear_1k.hdr"); }

// The HDRI alone seen from (0, 0, 1.6) toward yaw 25°, pitch 3°, 60° wide: a backplate.
void make_plate(const test::TempDir& dir) {
    const double yaw = 25 * kRadPerDeg, pitch = 3 * kRadPerDeg;
    const std::string target = "[" + std::to_string(std::cos(pitch) * std::cos(yaw)) + ", " +
                               std::to_string(std::cos(pitch) * std::sin(yaw)) + ", " +
                               std::to_string(1.6 + std::sin(pitch)) + "]";
    test::write_bytes(dir / "plate_scene.json", R"({
      "camera": {"position": [0, 0, 1.6], "target": )" + target + R"(, "hfov_deg": 60, "resolution": [1200, 800]},
      "environment": {"hdri": ")" + hdri().string() + R"("},
      "render": {"spp": 2, "seed": 9}
    })");
    auto r = test::run_cli(dir, "render " + quoted(dir / "plate_scene.json") + " --out " + quoted(dir / "plate.exr"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
}

TEST(CatcherCli, AlignRecoversTheBackplateCamera) {
    test::TempDir dir;
    make_plate(dir);
    auto r = test::run_cli(dir, "backplate align " + quoted(hdri()) + " " + quoted(dir / "plate.exr") +
                                    " --hfov 60 --json --check " + quoted(dir / "check.png"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_NEAR(j["backplate"]["yaw_deg"].get<double>(), 25, 0.5);
    EXPECT_NEAR(j["backplate"]["pitch_deg"].get<double>(), 3, 0.5);
    EXPECT_NEAR(j["backplate"]["roll_deg"].get<double>(), 0, 0.5);
    EXPECT_GE(j["inliers"].get<int>(), 12);
    EXPECT_EQ(test::read_bytes(dir / "check.png").substr(1, 3), "PNG");

    auto usage = test::run_cli(dir, "backplate align " + quoted(hdri()) + " " + quoted(dir / "plate.exr"));
    EXPECT_EQ(usage.exit_code, 2);  // --hfov is required
    auto missing = test::run_cli(dir, "backplate align " + quoted(hdri()) + " " + quoted(dir / "nope.png") + " --hfov 60");
    EXPECT_EQ(missing.exit_code, 1);
    EXPECT_NE(missing.err.find("nope.png"), std::string::npos) << missing.err;
}

TEST(CatcherCli, SphereOnTheCatcherInFrontOfTheAlignedBackplate) {
    test::TempDir dir;
    make_plate(dir);
    test::write_bytes(dir / "scene.json", R"({
      "camera": {"position": [0, 0, 1.6], "target": [1, 0, 1.6], "hfov_deg": 60, "resolution": [192, 128]},
      "materials": {"paint": {"type": "analytic", "preset": "pearl-colorshift"}},
      "objects": [{"type": "sphere", "center": [6.5, 3.0, 0.5], "radius": 0.5, "material": "paint"}],
      "environment": {"hdri": ")" + hdri().string() + R"("},
      "shadow_catcher": {"height": 0, "size": 30},
      "backplate": {"file": "plate.exr", "hfov_deg": 60, "align": true},
      "render": {"spp": 16, "seed": 2}
    })");
    auto r = test::run_cli(dir, "render " + quoted(dir / "scene.json") + " --out " + quoted(dir / "img.exr") +
                                    " --shadow-out " + quoted(dir / "shadow.exr") + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto shadow = read_exr(dir / "shadow.exr");
    auto img = read_exr(dir / "img.exr");
    ASSERT_TRUE(shadow.has_value() && img.has_value());
    EXPECT_EQ(img->width, 192);
    EXPECT_EQ(img->height, 128);  // the plate's 3:2 aspect
    // The sun (18° up, toward u ≈ 216°, i.e. azimuth ≈ −36°) casts the sphere's shadow away
    // from it, so some catcher pixels are darkened; the sky above the horizon is untouched.
    int shadowed = 0;
    double top_min = 1;
    for (int y = 0; y < 128; ++y)
        for (int x = 0; x < 192; ++x) {
            const float s = shadow->at(x, y, 1);
            if (s < 0.7f) ++shadowed;
            if (y < 40) top_min = std::min(top_min, double(s));  // sky: the horizon is near row 73
        }
    EXPECT_GT(shadowed, 3);
    EXPECT_EQ(top_min, 1.0);

    test::write_bytes(dir / "no_catcher.json", R"({"environment": {"hdri": ")" + hdri().string() + R"("}, "render": {"spp": 1}})");
    auto bad = test::run_cli(dir, "render " + quoted(dir / "no_catcher.json") + " --out " + quoted(dir / "x.exr") +
                                      " --shadow-out " + quoted(dir / "s.exr"));
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("shadow_catcher"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace brdfkit
