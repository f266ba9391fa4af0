// Scene descriptions become render scenes: every shape and material type, a table file, and
// clear errors for a table the renderer cannot use.
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/data_formats/scene.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/render_scene.h>

#include "test_util.h"

#include <gtest/gtest.h>

namespace brdfkit {
namespace {

TEST(RenderScene, BuildsEveryShapeAndMaterialTypeFromAScene) {
    test::TempDir dir;
    auto paint = make_analytic_brdf("solid-red");
    ASSERT_TRUE(paint);
    const AnalyticBrdf& b = **paint;
    auto table = tabulate_function([&](const Vec3d& wi, const Vec3d& wo) { return b.eval(wi, wo); }, *parse_table_grid("fast"));
    ASSERT_TRUE(table);
    ASSERT_TRUE(write_brdf_table(*table, dir / "red.bkt"));
    test::write_bytes(dir / "tri.obj", "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n");
    const std::string text = R"({
      "camera": {"position": [0, -3, 1.2], "target": [0, 0, 0.5], "vfov_deg": 40, "resolution": [24, 16]},
      "materials": {"white": {"type": "lambert", "albedo": 0.8}, "gloss": {"type": "ggx", "alpha": 0.2},
                    "paint": {"type": "analytic", "preset": "metallic-blue"}, "red": {"type": "table", "file": "red.bkt"}},
      "objects": [{"type": "sphere", "center": [0, 0, 0.5], "radius": 0.5, "material": "red"},
                  {"type": "box", "center": [-1.5, 0, 0.4], "size": [0.8, 0.8, 0.8], "material": "white"},
                  {"type": "torus", "center": [1.5, 0, 0.2], "major_radius": 0.4, "minor_radius": 0.15, "material": "gloss"},
                  {"type": "car", "center": [0, 2, 0], "size": [2, 0.9, 0.7], "material": "paint", "resolution": 48},
                  {"type": "obj", "file": "tri.obj", "center": [0, 4, 0.01], "material": "white"},
                  {"type": "plane", "size": [30, 30], "material": "white"}],
      "environment": {"uniform": [1, 1, 1]},
      "lights": [{"direction": [1, -1, 2], "irradiance": 3, "angular_radius_deg": 0.5}],
      "render": {"spp": 4}
    })";
    test::write_bytes(dir / "scene.json", text);
    auto desc = read_scene(dir / "scene.json");
    ASSERT_TRUE(desc) << desc.error().to_string();
    auto scene = build_render_scene(*desc);
    ASSERT_TRUE(scene) << scene.error().to_string();
    EXPECT_GT(scene->embree().triangle_count(), 1000u);
    EXPECT_EQ(scene->lights().size(), 1u);
    RenderOptions o;
    o.spp = 4;
    auto r = render(*scene, o);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->image.width, 24);
    EXPECT_EQ(r->image.height, 16);
    // The red table sphere at the centre is red.
    const float* c = &r->image.pixels[r->image.index(12, 8, 0)];
    EXPECT_GT(c[0], 1.5f * c[2]) << c[0] << " " << c[1] << " " << c[2];
}

TEST(RenderScene, RejectsATableWithTheWrongBandsNamingTheFile) {
    test::TempDir dir;
    const TableGrid g = *parse_table_grid("fast");
    auto t = BrdfTable::create(g, {TableBand{"550nm", 550}}, std::vector<float>(size_t(g.node_count()), 0.1f));
    ASSERT_TRUE(t);
    ASSERT_TRUE(write_brdf_table(*t, dir / "grey.bkt"));
    SceneDescription d;
    SceneMaterial m;
    m.name = "grey";
    m.type = SceneMaterialType::Table;
    m.file = dir / "grey.bkt";
    d.materials.push_back(m);
    auto scene = build_render_scene(d);
    ASSERT_FALSE(scene);
    EXPECT_EQ(scene.error().code, ErrorCode::Unsupported);
    EXPECT_NE(scene.error().message.find("grey.bkt"), std::string::npos) << scene.error().message;
    EXPECT_NE(scene.error().message.find("r, g, b"), std::string::npos) << scene.error().message;
}

TEST(RenderScene, CorruptHdriIsAnErrorNamingIt) {
    test::TempDir dir;
    test::write_bytes(dir / "sky.hdr", "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 8\n\x02\x02");
    SceneDescription d;
    d.environment.kind = SceneEnvironment::Kind::Hdri;
    d.environment.file = dir / "sky.hdr";
    auto scene = build_render_scene(d);
    ASSERT_FALSE(scene);
    EXPECT_NE(scene.error().message.find("sky.hdr"), std::string::npos) << scene.error().message;
}

}  // namespace
}  // namespace brdfkit
