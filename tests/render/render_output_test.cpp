// Render output: EXR metadata round trip and pixel values, the tone curve, the PNG.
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

TEST(RenderOutput, ToneCurveIsMonotoneSrgbEncodedAndSafe) {
    ToneMapOptions o;
    EXPECT_EQ(tone_map_channel(0, o), 0);
    EXPECT_EQ(tone_map_channel(-1, o), 0);
    EXPECT_EQ(tone_map_channel(NAN, o), 0);
    EXPECT_EQ(tone_map_channel(INFINITY, o), 0);
    EXPECT_EQ(tone_map_channel(1e300, o), 1);
    double prev = 0;
    for (double x = 1e-4; x < 1e4; x *= 1.1) {
        const double y = tone_map_channel(x, o);
        EXPECT_GE(y, prev);
        prev = y;
    }
    // ACES fit at 0.18 (mid grey): 0.18(2.51·0.18+0.03)/(0.18(2.43·0.18+0.59)+0.14) = 0.26690,
    // sRGB-encoded 1.055 · 0.26690^(1/2.4) − 0.055 = 0.55346.
    EXPECT_NEAR(tone_map_channel(0.18, o), 0.55346, 1e-5);
    // Exposure: +1 EV doubles the linear input.
    ToneMapOptions plus;
    plus.exposure_ev = 1;
    EXPECT_DOUBLE_EQ(tone_map_channel(0.09, plus), tone_map_channel(0.18, o));
    // Clamp curve: the plain sRGB encoding, 0.5 → 0.7354.
    ToneMapOptions clamp;
    clamp.curve = ToneCurve::Clamp;
    EXPECT_NEAR(tone_map_channel(0.5, clamp), 0.735357, 1e-5);
    EXPECT_NEAR(tone_map_channel(0.002, clamp), 0.002 * 12.92, 1e-12);
    EXPECT_EQ(tone_map_channel(3, clamp), 1);
}

TEST(RenderOutput, PngIsWrittenAndPixelsAreRgbOrdered) {
    test::TempDir dir;
    HdrImage img(2, 1, 3);
    img.at(0, 0, 0) = 100;  // red, saturated
    img.at(1, 0, 2) = 100;  // blue
    const std::vector<uint8_t> rgb = tone_map_srgb8(img, {});
    EXPECT_EQ(rgb, (std::vector<uint8_t>{255, 0, 0, 0, 0, 255}));
    ASSERT_TRUE(write_tonemapped_png(img, {}, dir / "x.png"));
    const std::string bytes = test::read_bytes(dir / "x.png");
    ASSERT_GT(bytes.size(), 24u);
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    // IHDR: width and height, big-endian, at bytes 16..23.
    auto be32 = [&](size_t o) {
        return (uint32_t(uint8_t(bytes[o])) << 24) | (uint32_t(uint8_t(bytes[o + 1])) << 16) |
               (uint32_t(uint8_t(bytes[o + 2])) << 8) | uint32_t(uint8_t(bytes[o + 3]));
    };
    EXPECT_EQ(be32(16), 2u);
    EXPECT_EQ(be32(20), 1u);
}

}  // namespace
}  // namespace brdfkit
