// Render output: EXR metadata round trip and pixel values.
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/render/render_output.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>

namespace brdfkit {
namespace {

TEST(RenderOutput, ExrKeepsFloatPixelsAndMetadata) {
    test::TempDir dir;
    HdrImage img(5, 3, 3);
    for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = float(i) * 1234.5f + 1e5f;  // beyond half's range
    RenderMetadata m;
    m.spp = 77;
    m.seconds = 1.25;
    m.seed = 42;
    m.scene_hash = "0123456789abcdef";
    m.scene_file = "scene.json";
    m.threads = 2;
    m.ranks = 3;
    m.max_depth = 8;
    m.strategy = "mis";
    ASSERT_TRUE(write_render_exr(img, m, dir / "out.exr"));
    auto back = read_exr(dir / "out.exr");
    ASSERT_TRUE(back) << back.error().to_string();
    EXPECT_EQ(back->width, 5);
    EXPECT_EQ(back->pixels, img.pixels) << "float EXR: exact";
    auto meta = read_render_exr_metadata(dir / "out.exr");
    ASSERT_TRUE(meta) << meta.error().to_string();
    std::map<std::string, std::string> kv(meta->begin(), meta->end());
    EXPECT_EQ(kv["spp"], "77");
    EXPECT_EQ(kv["time_s"], "1.250");
    EXPECT_EQ(kv["seed"], "42");
    EXPECT_EQ(kv["scene_hash"], "0123456789abcdef");
    EXPECT_EQ(kv["strategy"], "mis");
    EXPECT_EQ(kv["threads"], "2");
    EXPECT_EQ(kv["ranks"], "3");
    // No temporary left behind.
    int files = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir.path())) files += e.is_regular_file() ? 1 : 0;
    EXPECT_EQ(files, 1);
    auto bad = write_render_exr(img, m, dir / "no_such_folder" / "x.exr");
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().message.find("x.exr"), std::string::npos);
}

}  // namespace
}  // namespace brdfkit
