// Scene file parser: a full scene, strictness (unknown keys, types, ranges), missing files,
// unknown materials, the field-of-view conversion and the input hash.
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/scene.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace brdfkit {
namespace {


std::string full_scene(const std::string& hdri) {
    return R"({
      "camera": {"position": [0, -6, 2], "target": [0, 0, 0.8], "up": [0, 0, 1], "hfov_deg": 40,
                 "resolution": [320, 240], "exposure_ev": -1},
      "materials": {"white": {"type": "lambert", "albedo": 0.8},
                    "gloss": {"type": "ggx", "alpha": 0.05, "eta": 1.5, "tint": [1, 0.9, 0.8]},
                    "paint": {"type": "analytic", "preset": "pearl-colorshift"}},
      "objects": [
        {"type": "sphere", "center": [0, 0, 0.8], "radius": 0.8, "material": "gloss"},
        {"type": "box", "center": [-1.8, 0.6, 0.45], "size": [0.9, 0.9, 0.9], "material": "white", "rotate_deg": [0, 0, 30]},
        {"type": "torus", "center": [1.8, 0.4, 0.18], "major_radius": 0.5, "minor_radius": 0.18, "material": "white"},
        {"type": "car", "name": "car", "center": [0, 3, 0], "material": "paint", "resolution": 64},
        {"type": "plane", "center": [0, 0, 0], "size": [40, 40], "material": "white"}],
      "environment": {"hdri": ")" + hdri + R"(", "rotation_deg": 90, "scale": 2},
      "lights": [{"type": "directional", "elevation_deg": 30, "azimuth_deg": 45, "irradiance": [1000, 900, 800],
                  "angular_radius_deg": 0.265}],
      "render": {"spp": 32, "max_depth": 6, "rr_depth": 2, "seed": 7, "threads": 2}
    })";
}

TEST(Scene, ParsesAFullScene) {
    const auto hdri = test::shared_data("hdri/syferfontein_18d_clear_1k.hdr");
    auto s = parse_scene(full_scene(hdri.string()), "/", "full.json");
    ASSERT_TRUE(s) << s.error().to_string();
    EXPECT_EQ(s->camera.width, 320);
    EXPECT_EQ(s->camera.height, 240);
    // 40° horizontal on a 4:3 image: tan(v/2) = tan(20°)·3/4 → v = 30.537°.
    EXPECT_NEAR(s->camera.vfov_rad / kRadPerDeg, 2 * std::atan(std::tan(20 * kRadPerDeg) * 0.75) / kRadPerDeg, 1e-12);
    EXPECT_NEAR(s->camera.vfov_rad / kRadPerDeg, 30.537, 0.001);
    EXPECT_EQ(s->camera.exposure_ev, -1);
    ASSERT_EQ(s->materials.size(), 3u);
    // Materials are kept in name order (JSON objects are unordered).
    EXPECT_EQ(s->materials[0].name, "gloss");
    EXPECT_EQ(s->materials[0].type, SceneMaterialType::Ggx);
    EXPECT_EQ(s->materials[0].ggx.alpha, 0.05);
    ASSERT_EQ(s->objects.size(), 5u);
    EXPECT_EQ(s->objects[0].shape, SceneShape::Sphere);
    EXPECT_EQ(s->materials[size_t(s->objects[0].material_index)].name, "gloss");
    EXPECT_EQ(s->materials[size_t(s->objects[3].material_index)].preset, "pearl-colorshift");
    EXPECT_NEAR(s->objects[1].rotate_rad.z, 30 * kRadPerDeg, 1e-15);
    EXPECT_EQ(s->objects[3].shape, SceneShape::Car);
    EXPECT_EQ(s->objects[3].size.x, 4.2);  // the default car size
    EXPECT_EQ(s->environment.kind, SceneEnvironment::Kind::Hdri);
    EXPECT_NEAR(s->environment.rotation_rad, std::numbers::pi / 2, 1e-15);
    EXPECT_EQ(s->environment.scale, 2);
    ASSERT_EQ(s->lights.size(), 1u);
    const Vec3d d = s->lights[0].direction;
    EXPECT_NEAR(d.z, 0.5, 1e-12);
    EXPECT_NEAR(d.x, d.y, 1e-12);
    EXPECT_NEAR(s->lights[0].angular_radius_rad, 0.265 * kRadPerDeg, 1e-15);
    EXPECT_EQ(s->render.spp, 32);
    EXPECT_EQ(s->render.seed, 7u);
    EXPECT_EQ(s->hash.size(), 16u);
}

// Each bad input and a fragment its error must contain.
struct BadCase {
    std::string json, expect;
    ErrorCode code;
};

TEST(Scene, RejectsBadInputNamingTheKeyOrFile) {
    const std::vector<BadCase> cases = {
        {R"({"camera": {"positon": [0, 0, 0]}})", "camera.positon: unknown key", ErrorCode::Malformed},
        {R"({"objects": [{"type": "sphere", "radious": 1, "material": "m"}], "materials": {"m": {"type": "lambert"}}})",
         "objects[0].radious: unknown key", ErrorCode::Malformed},
        {R"({"objects": [{"type": "sphere", "material": "nope"}]})", "no material named 'nope'", ErrorCode::InvalidArgument},
        {R"({"materials": {"t": {"type": "table", "file": "missing_table.bkt"}}})", "missing_table.bkt does not exist",
         ErrorCode::NotFound},
        {R"({"environment": {"hdri": "no_such_sky.hdr"}})", "no_such_sky.hdr does not exist", ErrorCode::NotFound},
        {R"({"materials": {"m": {"type": "lambert", "albedo": 1.5}}})", "materials.m.albedo", ErrorCode::InvalidArgument},
        {R"({"materials": {"m": {"type": "analytic", "preset": "no-such-paint"}}})", "pearl-colorshift", ErrorCode::NotFound},
        {R"({"materials": {"m": {"type": "velvet"}}})", "materials.m.type", ErrorCode::InvalidArgument},
        {R"({"camera": {"resolution": [100000, 10]}})", "camera.resolution[0]", ErrorCode::LimitExceeded},
        {R"({"camera": {"vfov_deg": 30, "hfov_deg": 40}})", "not both", ErrorCode::InvalidArgument},
        {R"({"camera": {"position": [0, 0, 0], "target": [0, 0, 0]}})", "coincide", ErrorCode::InvalidArgument},
        {R"({"render": {"spp": 0}})", "render.spp", ErrorCode::InvalidArgument},
        {R"({"render": {"spp": "many"}})", "render.spp: expected an integer", ErrorCode::Malformed},
        {R"({"lights": [{"irradiance": 5}]})", "lights[0].direction: missing", ErrorCode::Malformed},
        {R"({"objects": [{"type": "torus", "major_radius": 0.2, "minor_radius": 0.3, "material": "m"}],
             "materials": {"m": {"type": "lambert"}}})", "objects[0].minor_radius", ErrorCode::InvalidArgument},
        {R"({"objects": [{"type": "obj", "file": "nothing.obj", "material": "m"}], "materials": {"m": {"type": "lambert"}}})",
         "objects[0].file: file", ErrorCode::NotFound},
        {R"({"extra": 1})", "(top level).extra: unknown key", ErrorCode::Malformed},
        {R"({"camera": {)", "not valid JSON", ErrorCode::Malformed},
        {R"([1, 2])", "expected a JSON object", ErrorCode::Malformed},
        {R"({"environment": {"uniform": [1, 1, NaN]}})", "not valid JSON", ErrorCode::Malformed},
    };
    test::TempDir dir;
    for (const BadCase& c : cases) {
        auto s = parse_scene(c.json, dir.path(), "bad.json");
        ASSERT_FALSE(s) << c.json;
        EXPECT_EQ(s.error().code, c.code) << c.json << " -> " << s.error().message;
        EXPECT_NE(s.error().message.find("bad.json"), std::string::npos) << s.error().message;
        EXPECT_NE(s.error().message.find(c.expect), std::string::npos) << "want '" << c.expect << "' in: " << s.error().message;
    }
}

TEST(Scene, RelativePathsAreRelativeToTheSceneFileAndTheHashCoversFiles) {
    test::TempDir dir;
    test::write_bytes(dir / "model.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const std::string text = R"({"materials": {"m": {"type": "lambert"}},
                                 "objects": [{"type": "obj", "file": "model.obj", "material": "m", "scale": 2}]})";
    test::write_bytes(dir / "scene.json", text);
    auto a = read_scene(dir / "scene.json");
    ASSERT_TRUE(a) << a.error().to_string();
    EXPECT_EQ(a->objects[0].file, dir / "model.obj");
    EXPECT_EQ(a->objects[0].scale.y, 2);
    // Same text, different mesh content: a different hash.
    test::write_bytes(dir / "model.obj", "v 0 0 0\nv 1 0 0\nv 0 2 0\nf 1 2 3\n");
    auto b = read_scene(dir / "scene.json");
    ASSERT_TRUE(b);
    EXPECT_NE(a->hash, b->hash);
    auto c = read_scene(dir / "scene.json");
    ASSERT_TRUE(c);
    EXPECT_EQ(b->hash, c->hash);
    auto missing = read_scene(dir / "nope.json");
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
}

TEST(Scene, ShippedComparisonSceneParses) {
    // scenes/ names the shared HDRI by a path relative to the scene file.
    const std::filesystem::path file = std::filesystem::path(BRDFKIT_SOURCE_DIR) /
                                       "scenes" / "cycles_comparison.json";
    auto s = read_scene(file);
    ASSERT_TRUE(s) << s.error().to_string();
    EXPECT_EQ(s->objects.size(), 4u);
    EXPECT_EQ(s->camera.width, 320);
    EXPECT_EQ(s->environment.kind, SceneEnvironment::Kind::Hdri);
}

}  // namespace
}  // namespace brdfkit

namespace brdfkit {
namespace {

// environment.extract_sources (docs/daylight.md): off by default, a bool or an object of settings,
// strict like the rest, and only with an HDRI.
TEST(Scene, EnvironmentSourceExtraction) {
    const std::string hdri = test::shared_data("hdri/syferfontein_18d_clear_1k.hdr").string();
    auto scene = [&](const std::string& env) {
        return parse_scene(R"({"materials": {"w": {"type": "lambert"}}, "objects": [{"type": "sphere", "material": "w"}],
                              "environment": )" + env + "}",
                           "/", "x.json");
    };
    auto plain = scene(R"({"hdri": ")" + hdri + R"("})");
    ASSERT_TRUE(plain) << plain.error().to_string();
    EXPECT_FALSE(plain->environment.extract.enabled);
    auto on = scene(R"({"hdri": ")" + hdri + R"(", "extract_sources": true})");
    ASSERT_TRUE(on) << on.error().to_string();
    EXPECT_TRUE(on->environment.extract.enabled);
    EXPECT_EQ(on->environment.extract.sun_ratio, "none");
    EXPECT_FALSE(on->environment.extract.peak_factor.has_value());
    auto full = scene(R"({"hdri": ")" + hdri + R"(", "extract_sources": {"peak_factor": 30, "max_radius_deg": 2,
                         "member_factor": 4, "min_energy_fraction": 1e-3, "sun_ratio": "fixed:4", "day_of_year": 100,
                         "nits_scale": 1}})");
    ASSERT_TRUE(full) << full.error().to_string();
    const SceneEnvironment::Extraction& x = full->environment.extract;
    EXPECT_TRUE(x.enabled);
    EXPECT_EQ(*x.peak_factor, 30);
    EXPECT_EQ(*x.max_radius_deg, 2);
    EXPECT_EQ(*x.member_factor, 4);
    EXPECT_EQ(*x.min_energy_fraction, 1e-3);
    EXPECT_EQ(x.sun_ratio, "fixed:4");
    EXPECT_EQ(x.day_of_year, 100);
    EXPECT_EQ(x.nits_scale, 1);
    struct Bad {
        std::string env, needle;
    };
    const Bad bad[] = {
        {R"({"uniform": 1, "extract_sources": true})", "needs an hdri"},
        {R"({"hdri": ")" + hdri + R"(", "extract_sources": {"peak_factr": 3}})", "extract_sources.peak_factr"},
        {R"({"hdri": ")" + hdri + R"(", "extract_sources": {"peak_factor": 1}})", "extract_sources.peak_factor"},
        {R"({"hdri": ")" + hdri + R"(", "extract_sources": {"max_radius_deg": 90}})", "max_radius_deg"},
        {R"({"hdri": ")" + hdri + R"(", "extract_sources": {"day_of_year": 400}})", "day_of_year"},
        {R"({"hdri": ")" + hdri + R"(", "extract_sources": {"sun_ratio": 4}})", "sun_ratio"},
        {R"({"hdri": ")" + hdri + R"(", "extract_sources": "yes"})", "extract_sources"},
    };
    for (const Bad& b : bad) {
        auto s = scene(b.env);
        ASSERT_FALSE(s) << b.env;
        EXPECT_NE(s.error().message.find(b.needle), std::string::npos) << s.error().message;
        EXPECT_NE(s.error().message.find("x.json"), std::string::npos) << s.error().message;
    }
}

}  // namespace
}  // namespace brdfkit
