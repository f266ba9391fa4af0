// Scene file: the shadow catcher and backplate blocks (docs/compositing.md).
#include <brdfkit/data_formats/scene.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace brdfkit {
namespace {

struct Fixture {
    test::TempDir dir;
    std::string hdri = test::shared_data("hdri/syferfontein_18d_clear_1k.hdr").string();
    Fixture() { std::ofstream(dir / "plate.jpg") << "bytes"; }  // the parser checks existence only

    Result<SceneDescription> parse(const std::string& extra, bool with_hdri = true) const {
        const std::string env = with_hdri ? R"("environment": {"hdri": ")" + hdri + R"("},)" : "";
        return parse_scene("{" + env + extra + "}", dir.path(), "s.json");
    }
};

TEST(SceneCatcher, ParsesCatcherAndBackplate) {
    Fixture f;
    auto s = f.parse(R"("shadow_catcher": {"height": 0.1, "size": 12},
                        "backplate": {"file": "plate.jpg", "hfov_deg": 55, "yaw_deg": 30, "pitch_deg": 4, "roll_deg": -1, "scale": 0.5})");
    ASSERT_TRUE(s.has_value()) << s.error().to_string();
    EXPECT_TRUE(s->shadow_catcher.enabled);
    EXPECT_DOUBLE_EQ(s->shadow_catcher.height, 0.1);
    EXPECT_DOUBLE_EQ(s->shadow_catcher.size, 12);
    EXPECT_TRUE(s->backplate.enabled);
    EXPECT_EQ(s->backplate.file, f.dir / "plate.jpg");
    EXPECT_DOUBLE_EQ(s->backplate.hfov_deg, 55);
    EXPECT_DOUBLE_EQ(s->backplate.yaw_deg, 30);
    EXPECT_DOUBLE_EQ(s->backplate.pitch_deg, 4);
    EXPECT_DOUBLE_EQ(s->backplate.roll_deg, -1);
    EXPECT_FALSE(s->backplate.align);
    ASSERT_TRUE(s->backplate.scale.has_value());
    EXPECT_DOUBLE_EQ(*s->backplate.scale, 0.5);

    auto defaults = f.parse(R"("shadow_catcher": {}, "backplate": {"file": "plate.jpg", "hfov_deg": 60, "align": true})");
    ASSERT_TRUE(defaults.has_value()) << defaults.error().to_string();
    EXPECT_DOUBLE_EQ(defaults->shadow_catcher.height, 0);
    EXPECT_DOUBLE_EQ(defaults->shadow_catcher.size, 40);
    EXPECT_TRUE(defaults->backplate.align);
    EXPECT_FALSE(defaults->backplate.scale.has_value());  // "auto"

    auto absent = f.parse(R"("render": {"spp": 1})");
    ASSERT_TRUE(absent.has_value());
    EXPECT_FALSE(absent->shadow_catcher.enabled);
    EXPECT_FALSE(absent->backplate.enabled);
}

TEST(SceneCatcher, ErrorsNameTheKey) {
    Fixture f;
    auto expect_error = [&](const std::string& extra, const std::string& needle, bool with_hdri = true) {
        auto s = f.parse(extra, with_hdri);
        ASSERT_FALSE(s.has_value()) << extra;
        EXPECT_NE(s.error().message.find(needle), std::string::npos) << s.error().message;
    };
    expect_error(R"("shadow_catcher": {"heigth": 0})", "shadow_catcher.heigth");
    expect_error(R"("shadow_catcher": {"size": 0})", "shadow_catcher.size");
    expect_error(R"("shadow_catcher": [0, 40])", "shadow_catcher");
    expect_error(R"("backplate": {"hfov_deg": 60, "yaw_deg": 0})", "backplate.file");
    expect_error(R"("backplate": {"file": "missing.jpg", "hfov_deg": 60, "yaw_deg": 0})", "missing.jpg");
    expect_error(R"("backplate": {"file": "plate.jpg", "yaw_deg": 0})", "backplate.hfov_deg");
    expect_error(R"("backplate": {"file": "plate.jpg", "hfov_deg": 200, "yaw_deg": 0})", "backplate.hfov_deg");
    expect_error(R"("backplate": {"file": "plate.jpg", "hfov_deg": 60})", "align");
    expect_error(R"("backplate": {"file": "plate.jpg", "hfov_deg": 60, "align": true, "yaw_deg": 3})", "not both");
    expect_error(R"("backplate": {"file": "plate.jpg", "hfov_deg": 60, "yaw_deg": 0, "pitch_deg": 95})", "backplate.pitch_deg");
    expect_error(R"("backplate": {"file": "plate.jpg", "hfov_deg": 60, "yaw_deg": 0, "scale": "bright"})", "backplate.scale");
    expect_error(R"("backplate": {"file": "plate.jpg", "hfov_deg": 60, "align": true})", "backplate.align", false);
}

}  // namespace
}  // namespace brdfkit
