// 8-bit images: the tone curve, the PNG writer, and reading PNG/JPEG backplates.
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/ldr_image.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

namespace brdfkit {
namespace {

TEST(LdrImage, ToneCurveIsMonotoneSrgbEncodedAndSafe) {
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

TEST(LdrImage, PngIsWrittenAndPixelsAreRgbOrdered) {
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

TEST(LdrImage, ReadBackplateErrorsNameTheFile) {
    test::TempDir dir;
    auto missing = read_backplate(dir / "none.png");
    ASSERT_FALSE(missing.has_value());
    EXPECT_NE(missing.error().message.find("none.png"), std::string::npos);
    auto bad_ext = read_backplate(dir / "plate.tiff");
    ASSERT_FALSE(bad_ext.has_value());
    EXPECT_EQ(bad_ext.error().code, ErrorCode::Unsupported);
    {
        std::ofstream junk_file(dir / "junk.jpg", std::ios::binary);
        junk_file << "not a jpeg at all";
    }
    auto junk = read_backplate(dir / "junk.jpg");
    ASSERT_FALSE(junk.has_value());
    EXPECT_EQ(junk.error().code, ErrorCode::Malformed);
    EXPECT_NE(junk.error().message.find("junk.jpg"), std::string::npos);
}

}  // namespace
}  // namespace brdfkit
