// brdfkit render: exit codes, messages, the EXR with its metadata, the PNG, spp/time options.
#include <brdfkit/data_formats/hdr_image.h>

#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;

RunResult run(const test::TempDir& dir, const std::string& args) { return test::run_cli(dir, args); }

std::string small_scene(const std::string& extra_object = "") {
    return R"({
      "camera": {"position": [0, -4, 1.5], "target": [0, 0, 0.5], "hfov_deg": 40, "resolution": [32, 24]},
      "materials": {"white": {"type": "lambert", "albedo": 0.8}, "paint": {"type": "analytic", "preset": "pearl-colorshift"}},
      "objects": [{"type": "sphere", "center": [0, 0, 0.6], "radius": 0.6, "material": "paint"},
                  {"type": "plane", "size": [20, 20], "material": "white"})" + extra_object + R"(],
      "environment": {"hdri": ")" + test::shared_data("hdri/syferfontein_18d_clear_1k.hdr").string() + R"("},
      "render": {"spp": 4, "seed": 3}
    })";
}

TEST(RenderCli, RendersExrWithMetadataAndPng) {
    test::TempDir dir;
    test::write_bytes(dir / "scene.json", small_scene());
    RunResult r = run(dir, "render " + quoted(dir / "scene.json") + " --out " + quoted(dir / "img.exr") + " --png " +
                               quoted(dir / "img.png") + " --spp 8 --threads 1 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["spp"], 8);
    EXPECT_EQ(j["width"], 32);
    EXPECT_EQ(j["seed"], 3);
    EXPECT_GT(j["rays"].get<double>(), 32 * 24 * 8);
    auto img = read_exr(dir / "img.exr");
    ASSERT_TRUE(img) << img.error().to_string();
    EXPECT_EQ(img->width, 32);
    EXPECT_EQ(img->height, 24);
    EXPECT_EQ(img->source.pixel_type, "float");
    bool has_spp = false, has_hash = false;
    for (const std::string& line : img->source.header_lines) {
        has_spp = has_spp || line.find("brdfkit:spp") != std::string::npos;
        has_hash = has_hash || line.find(j["scene_hash"].get<std::string>()) != std::string::npos;
    }
    EXPECT_TRUE(has_spp);
    EXPECT_TRUE(has_hash);
    EXPECT_EQ(test::read_bytes(dir / "img.png").substr(1, 3), "PNG");
    // Same seed and spp at another thread count: the same pixels.
    RunResult again = run(dir, "render " + quoted(dir / "scene.json") + " --out " + quoted(dir / "img2.exr") +
                                   " --spp 8 --threads 2");
    ASSERT_EQ(again.exit_code, 0) << again.err;
    auto img2 = read_exr(dir / "img2.exr");
    ASSERT_TRUE(img2);
    EXPECT_EQ(img2->pixels, img->pixels);
}

TEST(RenderCli, TimeBudget) {
    test::TempDir dir;
    test::write_bytes(dir / "scene.json", small_scene());
    RunResult r = run(dir, "render " + quoted(dir / "scene.json") + " --out " + quoted(dir / "t.exr") + " --time 0.5 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_GE(j["spp"].get<int>(), 1);
    EXPECT_LT(j["seconds"].get<double>(), 3.0);
}

TEST(RenderCli, ErrorsAndUsage) {
    test::TempDir dir;
    // Usage errors: exit 2.
    EXPECT_EQ(run(dir, "render").exit_code, 2);
    test::write_bytes(dir / "scene.json", small_scene());
    EXPECT_EQ(run(dir, "render " + quoted(dir / "scene.json")).exit_code, 2) << "--out is required";
    EXPECT_EQ(run(dir, "render " + quoted(dir / "scene.json") + " --out x.exr --spp 4 --time 2").exit_code, 2);
    EXPECT_EQ(run(dir, "render " + quoted(dir / "scene.json") + " --out x.exr --tonemap filmic").exit_code, 2);
    // Runtime errors: exit 1 with one line naming the file and the problem.
    RunResult missing = run(dir, "render " + quoted(dir / "nope.json") + " --out " + quoted(dir / "x.exr"));
    EXPECT_EQ(missing.exit_code, 1);
    EXPECT_NE(missing.err.find("nope.json"), std::string::npos) << missing.err;
    test::write_bytes(dir / "typo.json", R"({"camera": {"fov_deg": 40}})");
    RunResult typo = run(dir, "render " + quoted(dir / "typo.json") + " --out " + quoted(dir / "x.exr"));
    EXPECT_EQ(typo.exit_code, 1);
    EXPECT_NE(typo.err.find("camera.fov_deg: unknown key"), std::string::npos) << typo.err;
    test::write_bytes(dir / "obj.json", small_scene(R"(, {"type": "obj", "file": "missing_model.obj", "material": "white"})"));
    RunResult obj = run(dir, "render " + quoted(dir / "obj.json") + " --out " + quoted(dir / "x.exr"));
    EXPECT_EQ(obj.exit_code, 1);
    EXPECT_NE(obj.err.find("missing_model.obj"), std::string::npos) << obj.err;
    test::write_bytes(dir / "bad.obj", "v 0 0 0\nf 1 2 3\n");
    test::write_bytes(dir / "badobj.json", small_scene(R"(, {"type": "obj", "file": "bad.obj", "material": "white"})"));
    RunResult bad = run(dir, "render " + quoted(dir / "badobj.json") + " --out " + quoted(dir / "x.exr"));
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("bad.obj"), std::string::npos) << bad.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.exr"));
}

// environment.extract_sources (docs/daylight.md): the renderer extracts the HDRI's sun as a directional
// light (and corrects it when asked); the image stays close to the HDRI-only render, whose
// energy it conserves (the sun's light is moved from the map into the light, not added).
TEST(RenderCli, SceneAsksForSunExtraction) {
    test::TempDir dir;
    std::string scene = small_scene();
    const std::string env_key = R"("environment": {"hdri": ")";
    const size_t at = scene.find(env_key);
    ASSERT_NE(at, std::string::npos);
    const size_t close = scene.find("\"}", at);
    auto with_env = [&](const std::string& extra) {
        std::string s = scene;
        s.insert(close + 1, ", " + extra);
        return s;
    };
    test::write_bytes(dir / "plain.json", scene);
    test::write_bytes(dir / "extract.json", with_env(R"("extract_sources": true)"));
    test::write_bytes(dir / "corrected.json", with_env(R"("extract_sources": {"sun_ratio": "fixed:20"})"));
    test::write_bytes(dir / "bad.json", with_env(R"("extract_sources": {"sun_ratio": "fixed:-2"})"));
    auto mean_of = [&](const char* name) {
        RunResult r = run(dir, std::string("render ") + quoted(dir / name) + " --out " + quoted(dir / (std::string(name) + ".exr")) +
                                   " --spp 64 --threads 2");
        EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
        auto img = read_exr(dir / (std::string(name) + ".exr"));
        if (!img) return -1.0;
        double m = 0;
        for (float v : img->pixels) m += v;
        return m / double(img->pixels.size());
    };
    const double plain = mean_of("plain.json"), extracted = mean_of("extract.json"), corrected = mean_of("corrected.json");
    std::printf("mean pixel: HDRI only %.4f, extracted %.4f, corrected (fixed:20) %.4f\n", plain, extracted, corrected);
    EXPECT_NEAR(extracted / plain, 1, 0.1);
    EXPECT_GT(corrected, extracted);
    RunResult bad = run(dir, "render " + quoted(dir / "bad.json") + " --out " + quoted(dir / "b.exr"));
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("sun_ratio"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace brdfkit
