// OpenEXR reader/writer. Files with unusual layouts (Y-only, uint, mixed types, data window
// unlike the display window, NaN/Inf, absurd sizes) are built byte by byte by a tiny
// uncompressed-scanline EXR writer below, independent of the library and of our writer.
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/hdr_image.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <OpenEXR/ImfTiledRgbaFile.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <tuple>
#include <vector>

namespace brdfkit {
namespace {

using test::LogCapture;
using test::read_bytes;
using test::TempDir;
using test::write_bytes;

// ---- a minimal EXR writer (uncompressed scanlines, little-endian) -----------------------------

enum class PixType { Uint = 0, Half = 1, Float = 2 };

struct Box {
    int x0, y0, x1, y1;
};

template <typename T>
void put(std::string& s, T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    s.append(b, sizeof(T));
}

// Float → half bits for zero, normal values and Inf/NaN (tests use values exact in half).
uint16_t half_bits(float f) {
    uint32_t b;
    std::memcpy(&b, &f, 4);
    const uint16_t sign = uint16_t((b >> 16) & 0x8000);
    const int exp = int((b >> 23) & 0xff);
    const uint32_t mant = b & 0x7fffff;
    if (exp == 255) return uint16_t(sign | 0x7c00 | (mant ? 0x200 : 0));
    if (exp == 0) return sign;
    const int e = exp - 127 + 15;
    if (e >= 31) return uint16_t(sign | 0x7c00);
    if (e <= 0) return sign;
    return uint16_t(sign | (e << 10) | (mant >> 13));
}

struct ChannelSpec {
    std::string name;
    PixType type;
};

// value(channel index, x, y) for every pixel of the data window.
// tile > 0 writes a single-level tiled file with tile x tile pixel tiles instead of scanlines.
std::string tiny_exr(std::vector<ChannelSpec> channels, Box data, Box display,
                     const std::function<double(int, int, int)>& value, int tile = 0) {
    std::sort(channels.begin(), channels.end(), [](auto& a, auto& b) { return a.name < b.name; });
    std::string s = "\x76\x2f\x31\x01";
    put<int32_t>(s, tile > 0 ? 2 | 0x200 : 2);
    auto attr = [&](const std::string& name, const std::string& type, const std::string& v) {
        s += name;
        s.push_back('\0');
        s += type;
        s.push_back('\0');
        put<int32_t>(s, int32_t(v.size()));
        s += v;
    };
    std::string chlist;
    for (const auto& c : channels) {
        chlist += c.name;
        chlist.push_back('\0');
        put<int32_t>(chlist, int32_t(c.type));
        chlist.append(4, '\0');  // pLinear + reserved
        put<int32_t>(chlist, 1);
        put<int32_t>(chlist, 1);
    }
    chlist.push_back('\0');
    auto box = [](Box b) {
        std::string v;
        put<int32_t>(v, b.x0);
        put<int32_t>(v, b.y0);
        put<int32_t>(v, b.x1);
        put<int32_t>(v, b.y1);
        return v;
    };
    std::string f1, v2;
    put<float>(f1, 1.0f);
    put<float>(v2, 0.0f);
    put<float>(v2, 0.0f);
    attr("channels", "chlist", chlist);
    attr("compression", "compression", std::string(1, '\0'));
    attr("dataWindow", "box2i", box(data));
    attr("displayWindow", "box2i", box(display));
    attr("lineOrder", "lineOrder", std::string(1, '\0'));
    attr("pixelAspectRatio", "float", f1);
    attr("screenWindowCenter", "v2f", v2);
    attr("screenWindowWidth", "float", f1);
    if (tile > 0) {
        std::string desc;
        put<uint32_t>(desc, uint32_t(tile));
        put<uint32_t>(desc, uint32_t(tile));
        desc.push_back('\0');  // ONE_LEVEL, round down
        attr("tiles", "tiledesc", desc);
    }
    s.push_back('\0');
    const int64_t rows = int64_t(data.y1) - data.y0 + 1;
    if (rows > 4096 || int64_t(data.x1) - data.x0 + 1 > 4096) {  // absurd windows: header and a short table
        put<uint64_t>(s, 0);
        return s;
    }
    auto pixel = [&](std::string& out, size_t c, int x, int y) {
        const double v = value(int(c), x, y);
        switch (channels[c].type) {
            case PixType::Uint: put<uint32_t>(out, uint32_t(v)); break;
            case PixType::Half: put<uint16_t>(out, half_bits(float(v))); break;
            case PixType::Float: put<float>(out, float(v)); break;
        }
    };
    const size_t table_at = s.size();
    if (tile > 0) {
        const int tiles_x = (data.x1 - data.x0 + tile) / tile, tiles_y = (data.y1 - data.y0 + tile) / tile;
        s.append(size_t(tiles_x * tiles_y) * 8, '\0');
        for (int ty = 0; ty < tiles_y; ++ty)
            for (int tx = 0; tx < tiles_x; ++tx) {
                const uint64_t offset = s.size();
                std::memcpy(&s[table_at + size_t(ty * tiles_x + tx) * 8], &offset, 8);
                std::string block;
                const int xa = data.x0 + tx * tile, xb = std::min(data.x1, xa + tile - 1);
                const int ya = data.y0 + ty * tile, yb = std::min(data.y1, ya + tile - 1);
                for (int y = ya; y <= yb; ++y)
                    for (size_t c = 0; c < channels.size(); ++c)
                        for (int x = xa; x <= xb; ++x) pixel(block, c, x, y);
                for (const int v : {tx, ty, 0, 0}) put<int32_t>(s, v);
                put<int32_t>(s, int32_t(block.size()));
                s += block;
            }
        return s;
    }
    s.append(size_t(rows) * 8, '\0');
    for (int y = data.y0; y <= data.y1; ++y) {
        const uint64_t offset = s.size();
        std::memcpy(&s[table_at + size_t(y - data.y0) * 8], &offset, 8);
        std::string line;
        for (size_t c = 0; c < channels.size(); ++c)
            for (int x = data.x0; x <= data.x1; ++x) pixel(line, c, x, y);
        put<int32_t>(s, y);
        put<int32_t>(s, int32_t(line.size()));
        s += line;
    }
    return s;
}

void expect_malformed_exr(const Result<HdrImage>& r) {
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Malformed) << r.error().message;
}

double pattern(int c, int x, int y) { return 100 + 10 * x + y + 0.25 * c; }  // exact in half

// ---- our writer ↔ our reader -------------------------------------------------------------------

HdrImage gradient(int w, int h, int channels) {
    HdrImage img(w, h, channels);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < channels; ++c)
                img.at(x, y, c) = c == 3 ? float(x) / float(w) : float(0.1 + 3.0 * x / w + 0.7 * y / h + 0.2 * c);
    img.at(1, 1, 0) = 1234.5f;  // a highlight
    return img;
}

TEST(ExrIo, RoundTripsEveryCompressionHalfAndFloat) {
    TempDir dir;
    const char* lossless[] = {"none", "rle", "zips", "zip", "piz"};
    const char* lossy[] = {"pxr24", "b44", "b44a", "dwaa", "dwab"};
    for (const int channels : {3, 4}) {
        const HdrImage img = gradient(67, 41, channels);
        // Reference: what half rounding alone does.
        ASSERT_TRUE(write_exr(img, dir / "ref.exr", {.pixel_type = ExrPixelType::Half, .compression = "none"}));
        auto ref = read_exr(dir / "ref.exr");
        ASSERT_TRUE(ref) << ref.error().to_string();
        for (size_t i = 0; i < img.pixels.size(); ++i)
            ASSERT_NEAR(ref->pixels[i], img.pixels[i], std::abs(img.pixels[i]) / 2048 + 1e-7);
        for (const ExrPixelType type : {ExrPixelType::Half, ExrPixelType::Float}) {
            const HdrImage& want = type == ExrPixelType::Half ? *ref : img;
            for (const char* comp : lossless) {
                SCOPED_TRACE(std::string(comp) + (type == ExrPixelType::Half ? " half" : " float") +
                             std::to_string(channels));
                ASSERT_TRUE(write_exr(img, dir / "a.exr", {.pixel_type = type, .compression = comp}));
                auto back = read_exr(dir / "a.exr");
                ASSERT_TRUE(back) << back.error().to_string();
                EXPECT_EQ(back->source.compression, comp);
                EXPECT_EQ(back->source.pixel_type, type == ExrPixelType::Half ? "half" : "float");
                EXPECT_EQ(back->channels, channels);
                EXPECT_EQ(back->pixels, want.pixels);
            }
            for (const char* comp : lossy) {
                SCOPED_TRACE(std::string(comp) + (type == ExrPixelType::Half ? " half" : " float"));
                ASSERT_TRUE(write_exr(img, dir / "l.exr", {.pixel_type = type, .compression = comp}));
                auto back = read_exr(dir / "l.exr");
                ASSERT_TRUE(back) << back.error().to_string();
                EXPECT_EQ(back->source.compression, comp);
                const double m0 = luminance_stats(want).mean, m1 = luminance_stats(*back).mean;
                EXPECT_NEAR(m1 / m0, 1.0, 0.02) << "mean luminance";
            }
        }
    }
}

TEST(ExrIo, WriterOptionsAndErrors) {
    TempDir dir;
    HdrImage img = gradient(16, 8, 3);
    auto bad = write_exr(img, dir / "x.exr", {.compression = "lzma"});
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(bad.error().message.find("valid: none, rle"), std::string::npos) << bad.error().message;
    EXPECT_TRUE(write_exr(img, dir / "upper.exr", {.compression = "PIZ"}));
    auto io = write_exr(img, dir / "no_such_folder" / "x.exr");
    ASSERT_FALSE(io);
    EXPECT_EQ(io.error().code, ErrorCode::Io);

    // Half overflow: the three policies.
    img.at(2, 3, 1) = 1e5f;
    img.at(3, 3, 1) = -7e4f;
    LogCapture log;
    auto err = write_exr(img, dir / "e.exr", {.half_overflow = HalfOverflow::Error});
    ASSERT_FALSE(err);
    EXPECT_EQ(err.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(err.error().message.find("2 finite values exceed"), std::string::npos) << err.error().message;
    ASSERT_TRUE(write_exr(img, dir / "c.exr", {.half_overflow = HalfOverflow::Clamp}));
    auto c = read_exr(dir / "c.exr");
    ASSERT_TRUE(c);
    EXPECT_EQ(c->source.pixel_type, "half");
    EXPECT_EQ(c->at(2, 3, 1), 65504.0f);
    EXPECT_EQ(c->at(3, 3, 1), -65504.0f);
    ASSERT_TRUE(write_exr(img, dir / "p.exr"));  // default: promote
    auto p = read_exr(dir / "p.exr");
    ASSERT_TRUE(p);
    EXPECT_EQ(p->source.pixel_type, "float");
    EXPECT_EQ(p->at(2, 3, 1), 1e5f);
    EXPECT_NE(log.warnings().find("writing float instead of half"), std::string::npos) << log.warnings();
    EXPECT_NE(log.warnings().find("clamped to 65504"), std::string::npos);
}

// ---- hand-built files --------------------------------------------------------------------------

TEST(ExrReader, LuminanceOnlyFileBecomesGreyRgb) {
    TempDir dir;
    write_bytes(dir / "y.exr", tiny_exr({{"Y", PixType::Half}}, {0, 0, 4, 2}, {0, 0, 4, 2}, pattern));
    auto img = read_exr(dir / "y.exr");
    ASSERT_TRUE(img) << img.error().to_string();
    EXPECT_EQ(img->channels, 3);
    EXPECT_EQ(img->source.pixel_type, "half");
    EXPECT_EQ(img->source.compression, "none");
    ASSERT_EQ(img->source.file_channels, std::vector<std::string>{"Y"});
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 5; ++x)
            for (int c = 0; c < 3; ++c) EXPECT_EQ(img->at(x, y, c), float(pattern(0, x, y)));
}

TEST(ExrReader, ReadsUintAndMixedChannelTypes) {
    TempDir dir;
    write_bytes(dir / "u.exr", tiny_exr({{"R", PixType::Uint}, {"G", PixType::Uint}, {"B", PixType::Uint}},
                                        {0, 0, 2, 1}, {0, 0, 2, 1},
                                        // file order B, G, R: B carries a large value
                                        [](int c, int x, int y) { return 4000000000.0 * (c == 0) + 7 * x + y; }));
    auto u = read_exr(dir / "u.exr");
    ASSERT_TRUE(u) << u.error().to_string();
    EXPECT_EQ(u->source.pixel_type, "uint");
    EXPECT_EQ(u->at(2, 1, 0), 15.0f);
    EXPECT_EQ(u->at(2, 1, 1), 15.0f);
    EXPECT_EQ(u->at(2, 1, 2), float(4000000015.0));  // float's nearest

    write_bytes(dir / "m.exr", tiny_exr({{"R", PixType::Half}, {"G", PixType::Float}, {"B", PixType::Uint}, {"A", PixType::Half}},
                                        {0, 0, 3, 2}, {0, 0, 3, 2}, [](int c, int x, int y) {
                                            // sorted order: A, B, G, R
                                            return c == 0 ? 0.5 : pattern(c, x, y);
                                        }));
    auto m = read_exr(dir / "m.exr");
    ASSERT_TRUE(m) << m.error().to_string();
    EXPECT_EQ(m->source.pixel_type, "mixed");
    EXPECT_EQ(m->channels, 4);
    EXPECT_EQ(m->at(3, 2, 0), float(pattern(3, 3, 2)));           // R (index 3 after sorting)
    EXPECT_EQ(m->at(3, 2, 1), float(pattern(2, 3, 2)));           // G
    EXPECT_EQ(m->at(3, 2, 2), float(uint32_t(pattern(1, 3, 2))));  // B, uint truncates 0.25
    EXPECT_EQ(m->at(3, 2, 3), 0.5f);                              // A

    LogCapture log;
    write_bytes(dir / "rg.exr", tiny_exr({{"R", PixType::Float}, {"G", PixType::Float}}, {0, 0, 1, 1},
                                         {0, 0, 1, 1}, pattern));
    auto rg = read_exr(dir / "rg.exr");
    ASSERT_TRUE(rg) << rg.error().to_string();
    EXPECT_EQ(rg->at(1, 1, 2), 0.0f);
    EXPECT_EQ(rg->at(1, 1, 1), float(pattern(0, 1, 1)));  // G sorts first
    EXPECT_NE(log.warnings().find("missing ones read as 0"), std::string::npos);
}

TEST(ExrReader, HonoursDataAndDisplayWindows) {
    TempDir dir;
    const std::vector<ChannelSpec> rgb = {{"R", PixType::Float}, {"G", PixType::Float}, {"B", PixType::Float}};
    // Data inside the display window: the rest is black.
    write_bytes(dir / "in.exr", tiny_exr(rgb, {1, 1, 2, 1}, {0, 0, 3, 2}, pattern));
    auto in = read_exr(dir / "in.exr");
    ASSERT_TRUE(in) << in.error().to_string();
    ASSERT_EQ(in->width, 4);
    ASSERT_EQ(in->height, 3);
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 4; ++x) {
            const bool inside = y == 1 && (x == 1 || x == 2);
            // file channel order is B, G, R → pattern(2 - c)
            for (int c = 0; c < 3; ++c)
                EXPECT_EQ(in->at(x, y, c), inside ? float(pattern(2 - c, x, y)) : 0.0f) << x << "," << y;
        }
    // Data beyond the display window on every side, with a negative origin: cropped.
    write_bytes(dir / "over.exr", tiny_exr(rgb, {-2, -1, 4, 3}, {0, 0, 2, 1}, pattern));
    auto over = read_exr(dir / "over.exr");
    ASSERT_TRUE(over) << over.error().to_string();
    ASSERT_EQ(over->width, 3);
    ASSERT_EQ(over->height, 2);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 3; ++x) EXPECT_EQ(over->at(x, y, 0), float(pattern(2, x, y)));
    // A display window away from the origin: pixel (0, 0) is display (10, 20).
    write_bytes(dir / "off.exr", tiny_exr(rgb, {9, 20, 12, 21}, {10, 20, 12, 21}, pattern));
    auto off = read_exr(dir / "off.exr");
    ASSERT_TRUE(off) << off.error().to_string();
    ASSERT_EQ(off->width, 3);
    EXPECT_EQ(off->at(0, 0, 0), float(pattern(2, 10, 20)));
    EXPECT_EQ(off->at(2, 1, 1), float(pattern(1, 12, 21)));
    // Disjoint windows: all black, no error.
    write_bytes(dir / "apart.exr", tiny_exr(rgb, {50, 50, 51, 51}, {0, 0, 1, 1}, pattern));
    auto apart = read_exr(dir / "apart.exr");
    ASSERT_TRUE(apart) << apart.error().to_string();
    for (float v : apart->pixels) EXPECT_EQ(v, 0.0f);
}

TEST(ExrReader, ReadsTiledFiles) {
    TempDir dir;
    const std::vector<ChannelSpec> rgba = {{"R", PixType::Half}, {"G", PixType::Half}, {"B", PixType::Half},
                                           {"A", PixType::Float}};
    // 11x7 in 4x4 tiles (partial tiles at the right and bottom), data window offset by (-1, 2).
    write_bytes(dir / "t.exr", tiny_exr(rgba, {-1, 2, 9, 8}, {-1, 2, 9, 8}, pattern, 4));
    auto img = read_exr(dir / "t.exr");
    ASSERT_TRUE(img) << img.error().to_string();
    ASSERT_EQ(img->width, 11);
    ASSERT_EQ(img->height, 7);
    ASSERT_EQ(img->channels, 4);
    EXPECT_EQ(img->source.pixel_type, "mixed");
    for (int y = 0; y < 7; ++y)
        for (int x = 0; x < 11; ++x) {
            // file order A, B, G, R
            ASSERT_EQ(img->at(x, y, 0), float(pattern(3, x - 1, y + 2))) << x << "," << y;
            ASSERT_EQ(img->at(x, y, 3), float(pattern(0, x - 1, y + 2)));
        }
    write_bytes(dir / "cut.exr", tiny_exr(rgba, {0, 0, 9, 9}, {0, 0, 9, 9}, pattern, 4).substr(0, 700));
    expect_malformed_exr(read_exr(dir / "cut.exr"));
}

// NaN and Inf are kept as stored; luminance_stats counts them and leaves them out.
TEST(ExrReader, KeepsNanAndInfAndStatsCountThem) {
    TempDir dir;
    auto value = [](int c, int x, int y) -> double {
        if (x == 1 && y == 0) return NAN;
        if (x == 2 && y == 1 && c == 2) return INFINITY;  // file order A, B, G, R: G
        if (x == 0 && y == 1) return -INFINITY;
        return 1.0;
    };
    for (const PixType t : {PixType::Float, PixType::Half}) {
        write_bytes(dir / "nan.exr", tiny_exr({{"R", t}, {"G", t}, {"B", t}, {"A", t}}, {0, 0, 2, 1},
                                              {0, 0, 2, 1}, value));
        auto img = read_exr(dir / "nan.exr");
        ASSERT_TRUE(img) << img.error().to_string();
        EXPECT_TRUE(std::isnan(img->at(1, 0, 0)));
        EXPECT_EQ(img->at(2, 1, 1), INFINITY);
        EXPECT_EQ(img->at(0, 1, 2), -INFINITY);
        const LuminanceStats s = luminance_stats(*img);
        EXPECT_EQ(s.nonfinite, 3);
        EXPECT_EQ(s.finite, 3);
        EXPECT_DOUBLE_EQ(s.max, 1.0);
        // Our writer keeps them too (EXR can store them).
        ASSERT_TRUE(write_exr(*img, dir / "again.exr", {.pixel_type = ExrPixelType::Float}));
        auto again = read_exr(dir / "again.exr");
        ASSERT_TRUE(again);
        EXPECT_EQ(luminance_stats(*again).nonfinite, 3);
    }
}

TEST(ExrReader, RejectsUnsupportedAndAbsurdFiles) {
    TempDir dir;
    write_bytes(dir / "z.exr", tiny_exr({{"Z", PixType::Float}, {"depth.V", PixType::Half}}, {0, 0, 1, 1},
                                        {0, 0, 1, 1}, pattern));
    auto z = read_exr(dir / "z.exr");
    ASSERT_FALSE(z);
    EXPECT_EQ(z.error().code, ErrorCode::Unsupported);
    EXPECT_NE(z.error().message.find("channels: Z, depth.V"), std::string::npos) << z.error().message;

    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<ChannelSpec> rgb = {{"R", PixType::Half}, {"G", PixType::Half}, {"B", PixType::Half}};
    for (const auto& [data, display] : {std::pair{Box{0, 0, 999999999, 999999999}, Box{0, 0, 999999999, 999999999}},
                                        std::pair{Box{0, 0, 1, 1}, Box{0, 0, 100000, 9}},
                                        std::pair{Box{0, 0, 30000, 30000}, Box{0, 0, 30000, 30000}},
                                        std::pair{Box{-2000000000, 0, 2000000000, 0}, Box{0, 0, 1, 0}}}) {
        write_bytes(dir / "huge.exr", tiny_exr(rgb, data, display, pattern));
        auto h = read_exr(dir / "huge.exr");
        ASSERT_FALSE(h) << data.x1 << " " << display.x1;
        EXPECT_TRUE(h.error().code == ErrorCode::LimitExceeded || h.error().code == ErrorCode::Malformed)
            << h.error().to_string();
        EXPECT_NE(h.error().message.find("huge.exr"), std::string::npos);
        std::printf("absurd EXR window: %s\n", h.error().message.c_str());
    }
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
}

// Regression (docs/fuzzing.md): the pixel buffer follows decoded data, not the header. A file
// whose windows claim 16384 x 16384 but that holds one scanline of data (and a zeroed offset
// table) is refused by the library before anything is sized from the header; and display-window
// padding beyond kMaxExrPaddingBytes (zeros no file data stand for) is refused up front.
TEST(ExrReader, MemoryFollowsTheDataNotTheHeader) {
    TempDir dir;
    const std::vector<ChannelSpec> rgb = {{"R", PixType::Half}, {"G", PixType::Half}, {"B", PixType::Half}};
    // Display 8192 x 4096 around a 2 x 2 data window: 384 MiB of RGB float padding.
    write_bytes(dir / "padded.exr", tiny_exr(rgb, {0, 0, 1, 1}, {0, 0, 8191, 4095}, pattern));
    auto padded = read_exr(dir / "padded.exr");
    ASSERT_FALSE(padded);
    EXPECT_EQ(padded.error().code, ErrorCode::LimitExceeded) << padded.error().message;
    EXPECT_NE(padded.error().message.find("zero padding"), std::string::npos) << padded.error().message;
    EXPECT_NE(padded.error().message.find("padded.exr"), std::string::npos);
    // Padding within the cap still reads, zero outside the data window.
    write_bytes(dir / "small_pad.exr", tiny_exr(rgb, {2, 1, 3, 2}, {0, 0, 63, 31}, pattern));
    auto small = read_exr(dir / "small_pad.exr");
    ASSERT_TRUE(small) << small.error().to_string();
    EXPECT_EQ(small->width, 64);
    EXPECT_EQ(small->height, 32);
    EXPECT_EQ(small->pixels.size(), size_t(64) * 32 * 3);
    EXPECT_EQ(small->at(0, 0, 0), 0.0f);
    EXPECT_EQ(small->at(63, 31, 2), 0.0f);
    EXPECT_EQ(small->at(2, 1, 0), float(pattern(2, 2, 1)));  // tiny_exr sorts channels: R is index 2
    // A data window of 16384 rows with one row of data: refused, and fast.
    std::string cut = tiny_exr(rgb, {0, 0, 16383, 16383}, {0, 0, 16383, 16383}, pattern);
    write_bytes(dir / "cut.exr", cut);
    const auto t0 = std::chrono::steady_clock::now();
    auto r = read_exr(dir / "cut.exr");
    ASSERT_FALSE(r);
    EXPECT_TRUE(r.error().code == ErrorCode::Malformed || r.error().code == ErrorCode::LimitExceeded)
        << r.error().to_string();
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
}

// Regression (fuzz finding, docs/fuzzing.md): OpenEXR 3.1 allocates an attribute's value from
// its size field before reading it, so a 1.5 KB file whose unknown attribute claimed 1.85 GB
// took 12-28 s of zero-filling under the fuzzer. The reader now walks the header first: sizes
// beyond the file, and sizes that disagree with the type (which would desynchronise the
// library's reading from ours), are refused before the library sees the bytes.
TEST(ExrReader, RefusesAttributeSizesTheFileCannotHold) {
    TempDir dir;
    const std::vector<ChannelSpec> rgb = {{"R", PixType::Half}, {"G", PixType::Half}, {"B", PixType::Half}};
    const std::string valid = tiny_exr(rgb, {0, 0, 3, 1}, {0, 0, 3, 1}, pattern);
    // Inserts an attribute first in the header and shifts the two scanline offsets (absolute
    // file positions) by its length. The file ends with the 2-entry offset table and two
    // chunks of 8 + 4·3·2 bytes.
    auto with_attribute = [&](const std::string& name, const std::string& type, int32_t size, const std::string& value) {
        std::string attr = name + '\0' + type + '\0';
        put<int32_t>(attr, size);
        attr += value;
        std::string b = valid.substr(0, 8) + attr + valid.substr(8);
        const size_t table_at = b.size() - 2 * 8 - 2 * (8 + 24);
        for (size_t k = 0; k < 2; ++k) {
            uint64_t offset;
            std::memcpy(&offset, b.data() + table_at + 8 * k, 8);
            offset += attr.size();
            std::memcpy(b.data() + table_at + 8 * k, &offset, 8);
        }
        return b;
    };
    const auto t0 = std::chrono::steady_clock::now();
    write_bytes(dir / "huge_attr.exr", with_attribute("junk", "mystery", 1852402688, "abcd"));
    auto huge = read_exr(dir / "huge_attr.exr");
    ASSERT_FALSE(huge);
    EXPECT_EQ(huge.error().code, ErrorCode::Malformed);
    EXPECT_NE(huge.error().message.find("claims 1852402688 bytes"), std::string::npos) << huge.error().message;
    EXPECT_NE(huge.error().message.find("huge_attr.exr"), std::string::npos);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);

    write_bytes(dir / "short_box.exr", with_attribute("extraWindow", "box2i", 10, std::string(10, '\0')));
    auto box = read_exr(dir / "short_box.exr");
    ASSERT_FALSE(box);
    EXPECT_NE(box.error().message.find("has size 10, expected 16"), std::string::npos) << box.error().message;

    std::string preview;
    put<uint32_t>(preview, 100000);
    put<uint32_t>(preview, 100000);
    write_bytes(dir / "preview.exr", with_attribute("preview", "preview", 8, preview));
    auto pv = read_exr(dir / "preview.exr");
    ASSERT_FALSE(pv);
    EXPECT_NE(pv.error().message.find("preview"), std::string::npos) << pv.error().message;

    // A well-formed extra attribute of an unknown type still reads.
    write_bytes(dir / "extra.exr", with_attribute("note", "mystery", 4, "abcd"));
    auto extra = read_exr(dir / "extra.exr");
    ASSERT_TRUE(extra) << extra.error().to_string();
    EXPECT_EQ(extra->width, 4);
}

// Regression (fuzz finding, docs/fuzzing.md): OpenEXR 3.1 copies an uncompressed scan line into
// the frame buffer by the size the line should have, not by what its chunk declares, and read
// past the chunk (a SEGV) for a data window 32784 pixels wide in a 1 KB file. Every chunk of an
// uncompressed file must now declare exactly its line's size.
TEST(ExrReader, RefusesUncompressedChunksShorterThanTheirLine) {
    TempDir dir;
    const std::vector<ChannelSpec> rgb = {{"R", PixType::Half}, {"G", PixType::Half}, {"B", PixType::Half}};
    const std::string valid = tiny_exr(rgb, {0, 0, 3, 1}, {0, 0, 3, 1}, pattern);
    write_bytes(dir / "valid.exr", valid);
    ASSERT_TRUE(read_exr(dir / "valid.exr"));

    // The data window 32784 wide, the display window and the 24-byte chunks unchanged.
    std::string wide = valid;
    const std::string key = std::string("dataWindow") + '\0' + "box2i" + '\0';
    const size_t at = wide.find(key);
    ASSERT_NE(at, std::string::npos);
    const int32_t x_max = 32783;
    std::memcpy(wide.data() + at + key.size() + 4 + 8, &x_max, 4);
    write_bytes(dir / "wide.exr", wide);
    auto r = read_exr(dir / "wide.exr");
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Malformed);
    EXPECT_NE(r.error().message.find("declares 24 bytes of pixel data, its channels need 196704"), std::string::npos)
        << r.error().message;
    EXPECT_NE(r.error().message.find("wide.exr"), std::string::npos);

    // A chunk that declares less than its line (the last chunk starts 32 bytes before the end).
    std::string short_chunk = valid;
    const int32_t declared = 12;
    std::memcpy(short_chunk.data() + short_chunk.size() - 32 + 4, &declared, 4);
    write_bytes(dir / "short.exr", short_chunk);
    auto s = read_exr(dir / "short.exr");
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("declares 12 bytes"), std::string::npos) << s.error().message;

    // The same for a single-level tiled file: 4x2 pixels in one 4x4 tile, the tile's chunk
    // declaring less than the 4x2 pixels it holds.
    const std::string tiled = tiny_exr(rgb, {0, 0, 3, 1}, {0, 0, 3, 1}, pattern, 4);
    write_bytes(dir / "tiled.exr", tiled);
    ASSERT_TRUE(read_exr(dir / "tiled.exr"));
    std::string short_tile = tiled;
    const int32_t tile_declared = 8;  // the tile needs 4·2·3·2 = 48 bytes
    std::memcpy(short_tile.data() + short_tile.size() - 48 - 4, &tile_declared, 4);
    write_bytes(dir / "short_tile.exr", short_tile);
    auto t = read_exr(dir / "short_tile.exr");
    ASSERT_FALSE(t);
    EXPECT_NE(t.error().message.find("declares 8 bytes of pixel data, its channels need 48"), std::string::npos)
        << t.error().message;
}

// Mip- and rip-mapped uncompressed files, as OpenEXR writes them, read (level 0); a tile chunk of
// a lower level that declares less than its tile is refused like one of level 0.
TEST(ExrReader, ChecksTheTilesOfEveryMipAndRipLevel) {
    TempDir dir;
    const int w = 37, h = 21;
    std::vector<Imf::Rgba> px(size_t(w * h));
    for (int i = 0; i < w * h; ++i) px[size_t(i)] = Imf::Rgba(float(i % w), float(i / w), 0.5f, 1.0f);
    for (const auto& [mode, rounding, label] :
         {std::tuple{Imf::MIPMAP_LEVELS, Imf::ROUND_DOWN, "mip_down"}, std::tuple{Imf::MIPMAP_LEVELS, Imf::ROUND_UP, "mip_up"},
          std::tuple{Imf::RIPMAP_LEVELS, Imf::ROUND_DOWN, "rip_down"}}) {
        SCOPED_TRACE(label);
        const std::filesystem::path file = dir / (std::string(label) + ".exr");
        {
            Imf::TiledRgbaOutputFile out(file.c_str(), w, h, 8, 8, mode, rounding, Imf::WRITE_RGB, 1.0f, Imath::V2f(0, 0), 1.0f,
                                         Imf::INCREASING_Y, Imf::NO_COMPRESSION);
            for (int ly = 0; ly < out.numYLevels(); ++ly)
                for (int lx = 0; lx < out.numXLevels(); ++lx) {
                    if (mode == Imf::MIPMAP_LEVELS && lx != ly) continue;
                    // Every level shows the top-left corner of the image: the content does not matter here.
                    out.setFrameBuffer(px.data(), 1, size_t(w));
                    out.writeTiles(0, out.numXTiles(lx) - 1, 0, out.numYTiles(ly) - 1, lx, ly);
                }
        }
        auto img = read_exr(file);
        ASSERT_TRUE(img) << img.error().to_string();
        EXPECT_EQ(img->width, w);
        EXPECT_EQ(img->at(5, 3, 0), 5.0f);
        EXPECT_EQ(img->at(5, 3, 1), 3.0f);
        // The last chunk in the file is the last tile of the smallest level: 1x1 pixels (mip-map,
        // or the rip-map's last level) of 3 half channels, 6 bytes after its 20-byte header.
        std::string bytes = read_bytes(file);
        const int32_t declared = 2;
        std::memcpy(bytes.data() + bytes.size() - 6 - 4, &declared, 4);
        write_bytes(dir / "short.exr", bytes);
        auto r = read_exr(dir / "short.exr");
        ASSERT_FALSE(r);
        EXPECT_EQ(r.error().code, ErrorCode::Malformed);
        EXPECT_NE(r.error().message.find("declares 2 bytes of pixel data, its channels need 6"), std::string::npos)
            << r.error().message;
        EXPECT_EQ(r.error().message.find("of level (0, 0)"), std::string::npos) << r.error().message;
    }
}

// Regression: a byte-swapped (big-endian) magic is named as such.
TEST(ExrReader, NamesAByteSwappedMagic) {
    TempDir dir;
    write_bytes(dir / "be.exr", std::string("\x01\x31\x2f\x76", 4) + std::string(64, '\0'));
    auto r = read_exr(dir / "be.exr");
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("big-endian"), std::string::npos) << r.error().message;
}

void expect_malformed(const Result<HdrImage>& r, const std::string& name) {
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Malformed) << r.error().message;
    EXPECT_NE(r.error().message.find(name), std::string::npos) << r.error().message;
}

TEST(ExrReader, RejectsEmptyWrongMagicTruncatedAndGarbage) {
    TempDir dir;
    write_bytes(dir / "empty.exr", "");
    expect_malformed(read_exr(dir / "empty.exr"), "empty.exr");
    write_bytes(dir / "magic.exr", "#?RADIANCE\n\n-Y 1 +X 1\n1234");
    expect_malformed(read_exr(dir / "magic.exr"), "bad magic");
    EXPECT_EQ(read_exr(dir / "missing.exr").error().code, ErrorCode::NotFound);

    // Truncations of a ZIP file written by our writer and of an uncompressed hand-built one.
    ASSERT_TRUE(write_exr(gradient(64, 40, 4), dir / "zip.exr"));
    const std::string files[] = {read_bytes(dir / "zip.exr"),
                                 tiny_exr({{"R", PixType::Float}, {"G", PixType::Float}, {"B", PixType::Float}},
                                          {0, 0, 15, 9}, {0, 0, 15, 9}, pattern)};
    for (const std::string& full : files) {
        const size_t header_end = full.find("screenWindowWidth") + 40;
        for (const size_t cut : {size_t(3), size_t(4), size_t(8), size_t(30), size_t(120), header_end,
                                 header_end + 20, full.size() / 2, full.size() - 100, full.size() - 1}) {
            SCOPED_TRACE(cut);
            write_bytes(dir / "cut.exr", full.substr(0, cut));
            expect_malformed(read_exr(dir / "cut.exr"), "cut.exr");
        }
    }
    std::mt19937_64 rng(5);
    std::string garbage = "\x76\x2f\x31\x01";
    for (int i = 0; i < 5000; ++i) garbage.push_back(char(rng()));
    write_bytes(dir / "garbage.exr", garbage);
    expect_malformed(read_exr(dir / "garbage.exr"), "garbage.exr");
}

// Random byte corruptions of valid files: a clean answer every time, never a crash.
TEST(ExrReader, SurvivesCorruption) {
    TempDir dir;
    ASSERT_TRUE(write_exr(gradient(32, 20, 3), dir / "v.exr", {.compression = "zip"}));
    ASSERT_TRUE(write_exr(gradient(32, 20, 4), dir / "p.exr", {.pixel_type = ExrPixelType::Float, .compression = "piz"}));
    const std::string valid[] = {read_bytes(dir / "v.exr"), read_bytes(dir / "p.exr"),
                                 tiny_exr({{"Y", PixType::Half}}, {0, 0, 7, 7}, {0, 0, 7, 7}, pattern)};
    std::mt19937_64 rng(17);
    int ok = 0, failed = 0;
    for (int k = 0; k < 300; ++k) {
        std::string bad = valid[k % 3];
        for (int f = 0; f < 1 + k % 3; ++f) bad[4 + rng() % (bad.size() - 4)] = char(rng());
        write_bytes(dir / "fuzz.exr", bad);
        auto r = read_exr(dir / "fuzz.exr");
        if (r) {
            ++ok;
            EXPECT_TRUE(r->validate());
        } else {
            ++failed;
            EXPECT_NE(r.error().message.find("fuzz.exr"), std::string::npos);
        }
    }
    std::printf("300 corrupted EXR files: %d read, %d refused\n", ok, failed);
    EXPECT_GT(failed, 0);
}

}  // namespace
}  // namespace brdfkit
