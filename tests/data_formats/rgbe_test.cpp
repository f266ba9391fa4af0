// Radiance RGBE codec: the shared Poly Haven HDRIs (read, statistics against SOURCES.md, round
// trips through .hdr and .exr), the decoding convention, orientations, old-style RLE, the
// float → RGBE rules, and bad input.
#include <brdfkit/core/angles.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/hdr_image.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace brdfkit {
namespace {


using test::LogCapture;
using test::read_bytes;
using test::TempDir;
using test::write_bytes;

std::string px(int r, int g, int b, int e) { return {char(r), char(g), char(b), char(e)}; }

const std::string kHeader = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n";

// ---- the shared HDRIs -------------------------------------------------------------------------

struct Hdri {
    const char* name;
    double peak_y, elev_deg, u_deg, median_up, e_h_up;  // from SOURCES.md
};
// The numbers measured by the data's curator (SOURCES.md), to 3–5 significant figures.
constexpr Hdri kHdris[] = {
    {"syferfontein_18d_clear_1k", 134650, 18.5, 216, 0.106, 4.81},
    {"immenstadter_horn_1k", 6720, 35.3, 216, 0.330, 3.82},
    {"venice_sunset_1k", 2106, 3.3, 216, 0.514, 2.21},
    {"potsdamer_platz_1k", 11, 20.6, 129, 1.712, 4.23},
};

std::filesystem::path hdri_path(const Hdri& h) {
    return std::filesystem::path(BRDFKIT_SHARED_DATA_DIR) / "hdri" / (std::string(h.name) + ".hdr");
}

double luminance(const HdrImage& img, int x, int y) {
    return 0.2126 * img.at(x, y, 0) + 0.7152 * img.at(x, y, 1) + 0.0722 * img.at(x, y, 2);
}

TEST(RgbeSharedHdri, ReadsAndMatchesSourcesStatistics) {
    for (const Hdri& h : kHdris) {
        SCOPED_TRACE(h.name);
        auto img = read_rgbe(hdri_path(h));
        ASSERT_TRUE(img) << img.error().to_string();
        EXPECT_EQ(img->width, 1024);
        EXPECT_EQ(img->height, 512);
        EXPECT_EQ(img->channels, 3);
        EXPECT_EQ(img->source.format, HdrFormat::Radiance);
        EXPECT_EQ(img->source.compression, "rle");
        EXPECT_EQ(img->source.exposure, 1.0);
        EXPECT_EQ(img->source.orientation, "-Y 512 +X 1024");
        const LuminanceStats s = luminance_stats(*img);
        EXPECT_EQ(s.nonfinite, 0);
        EXPECT_EQ(s.negative, 0);
        EXPECT_GE(s.min, 0.0);
        // Peak: SOURCES' decoder and ours may differ by the half-unit bin-centre offset, at
        // most 0.5/128 = 0.4 % of a channel.
        EXPECT_NEAR(s.max / h.peak_y, 1.0, 0.005);
        const double elev = 90 - 180 * (s.max_y + 0.5) / img->height;
        const double u_deg = 360 * (s.max_x + 0.5) / img->width;
        EXPECT_NEAR(elev, h.elev_deg, 0.36);  // one pixel is 0.35°
        EXPECT_NEAR(u_deg, h.u_deg, 0.36 + 0.5);  // SOURCES rounds u_deg to 1°
        // The peak's direction through the convention: Blender azimuth = 180 - u_deg.
        const Vec3d sun = equirect_direction((s.max_x + 0.5) / img->width, (s.max_y + 0.5) / img->height);
        EXPECT_NEAR(std::atan2(sun.y, sun.x) * 180 / kPi, 180 - u_deg, 1e-9);
        EXPECT_NEAR(std::asin(sun.z) * 180 / kPi, elev, 1e-9);

        // Upper hemisphere: median Y and horizontal illuminance E_h = Σ Y cosθ dω.
        std::vector<double> up;
        double e_h = 0;
        for (int y = 0; y < img->height / 2; ++y) {
            const double theta = kPi * (y + 0.5) / img->height;
            const double omega = equirect_pixel_solid_angle(y, img->width, img->height);
            for (int x = 0; x < img->width; ++x) {
                const double lum = luminance(*img, x, y);
                up.push_back(lum);
                e_h += lum * std::cos(theta) * omega;
            }
        }
        std::nth_element(up.begin(), up.begin() + std::ptrdiff_t(up.size() / 2), up.end());
        const double median_up = up[up.size() / 2];
        std::printf("%-28s peak Y %.6g at (%d,%d) elev %.2f u_deg %.2f; median Y(up) %.4g; E_h(up) %.4g; "
                    "mean Y %.4g median Y %.4g\n",
                    h.name, s.max, s.max_x, s.max_y, elev, u_deg, median_up, e_h, s.mean, s.median);
        // SOURCES gives 3–4 significant figures; allow that rounding plus the 0.4 % offset.
        EXPECT_NEAR(median_up / h.median_up, 1.0, 0.01);
        EXPECT_NEAR(e_h / h.e_h_up, 1.0, 0.01);
    }
}

TEST(RgbeSharedHdri, RoundTripsThroughRgbeBitExactRleAndFlat) {
    TempDir dir;
    size_t compared = 0, differing = 0;
    double worst_rle_size_ratio = 0;
    for (const Hdri& h : kHdris) {
        SCOPED_TRACE(h.name);
        auto img = read_rgbe(hdri_path(h));
        ASSERT_TRUE(img) << img.error().to_string();
        for (const RgbeEncoding enc : {RgbeEncoding::RunLength, RgbeEncoding::Flat}) {
            const auto file = dir / (std::string(h.name) + (enc == RgbeEncoding::Flat ? "_flat.hdr" : "_rle.hdr"));
            ASSERT_TRUE(write_rgbe(*img, file, enc));
            auto back = read_rgbe(file);
            ASSERT_TRUE(back) << back.error().to_string();
            EXPECT_EQ(back->source.compression, enc == RgbeEncoding::Flat ? "flat" : "rle");
            ASSERT_EQ(back->pixels.size(), img->pixels.size());
            size_t differ = 0;
            for (size_t i = 0; i < img->pixels.size(); ++i) differ += back->pixels[i] != img->pixels[i];
            EXPECT_EQ(differ, 0u);
            compared += img->pixels.size();
            differing += differ;
            const auto size = std::filesystem::file_size(file);
            if (enc == RgbeEncoding::Flat) {
                EXPECT_GE(size, 1024u * 512u * 4u);
                EXPECT_LT(size, 1024u * 512u * 4u + 200u);
            } else {
                // Our RLE should be about as tight as the original (Photoshop's) encoder.
                std::printf("%-28s rle %ju bytes (original %ju)\n", h.name, uintmax_t(size),
                            uintmax_t(std::filesystem::file_size(hdri_path(h))));
                const double ratio = double(size) / double(std::filesystem::file_size(hdri_path(h)));
                worst_rle_size_ratio = std::max(worst_rle_size_ratio, ratio);
                EXPECT_LT(ratio, 1.1);
            }
        }
    }
    test::record_count("files", std::size(kHdris));
    test::record_count("values_compared", compared);
    test::record_count("values_differing", differing);
    test::record_measurement("worst_rle_size_ratio", worst_rle_size_ratio);
}

TEST(RgbeSharedHdri, ConvertsToExrFloatExactlyAndHalfWithinHalfPrecision) {
    TempDir dir;
    size_t float_differing = 0, half_values = 0, above_half = 0;
    double half_worst = 0, max_above_half = 0;
    std::string promoted;  // the files the default writer stores as float
    for (const Hdri& h : kHdris) {
        SCOPED_TRACE(h.name);
        auto img = read_rgbe(hdri_path(h));
        ASSERT_TRUE(img) << img.error().to_string();
        const LuminanceStats s = luminance_stats(*img);

        ASSERT_TRUE(write_exr(*img, dir / "f.exr", {.pixel_type = ExrPixelType::Float}));
        auto f = read_exr(dir / "f.exr");
        ASSERT_TRUE(f) << f.error().to_string();
        EXPECT_EQ(f->source.pixel_type, "float");
        EXPECT_EQ(f->source.compression, "zip");
        EXPECT_EQ(f->pixels, img->pixels);
        ASSERT_EQ(f->pixels.size(), img->pixels.size());
        for (size_t i = 0; i < img->pixels.size(); ++i) float_differing += f->pixels[i] != img->pixels[i];
        const LuminanceStats sf = luminance_stats(*f);
        EXPECT_EQ(sf.max, s.max);
        EXPECT_EQ(sf.mean, s.mean);
        EXPECT_EQ(sf.median, s.median);

        // Half, clamped so that the file stays half even where the sun exceeds 65504.
        const float max_channel = *std::max_element(img->pixels.begin(), img->pixels.end());
        LogCapture log;
        ASSERT_TRUE(write_exr(*img, dir / "h.exr", {.pixel_type = ExrPixelType::Half,
                                                    .half_overflow = HalfOverflow::Clamp}));
        auto hf = read_exr(dir / "h.exr");
        ASSERT_TRUE(hf) << hf.error().to_string();
        EXPECT_EQ(hf->source.pixel_type, "half");
        double worst = 0;
        size_t normal = 0, clamped = 0;
        for (size_t i = 0; i < img->pixels.size(); ++i) {
            const float v = img->pixels[i];
            if (v > 65504) {
                EXPECT_EQ(hf->pixels[i], 65504.0f);
                ++clamped;
            } else if (v >= 6.103515625e-05f) {  // half's smallest normal
                worst = std::max(worst, std::abs(double(hf->pixels[i]) - v) / v);
                ++normal;
            } else {
                EXPECT_NEAR(hf->pixels[i], v, 6e-8);  // subnormal spacing 2^-24
            }
        }
        std::printf("%-28s half: %zu normal values, worst rel err %.3g, %zu clamped (max channel %g)\n",
                    h.name, normal, worst, clamped, double(max_channel));
        half_values += normal;
        half_worst = std::max(half_worst, worst);
        above_half += clamped;
        if (clamped) {
            max_above_half = std::max(max_above_half, double(max_channel));
            promoted += (promoted.empty() ? "" : " ") + std::string(h.name);
        }
        // Round to nearest with an 11-bit significand; RGBE values ((m + 0.5) · 2^k, 9 significant
        // bits) are in fact exact in half, so the measured error is 0 inside half's normal range.
        EXPECT_LE(worst, 1.0 / 2048 + 1e-9);
        EXPECT_EQ(clamped > 0, max_channel > 65504);
        EXPECT_EQ(clamped > 0, log.warnings().find("clamped to 65504") != std::string::npos);
        const LuminanceStats sh = luminance_stats(*hf);
        if (clamped == 0) {
            EXPECT_NEAR(sh.max / s.max, 1.0, 1e-3);
        }
        EXPECT_NEAR(sh.median / s.median, 1.0, 1e-3);
        if (clamped == 0) {
            EXPECT_NEAR(sh.mean / s.mean, 1.0, 1e-3);
        }

        // Default options: half, promoted to float when values exceed half's range.
        ASSERT_TRUE(write_exr(*img, dir / "d.exr"));
        auto d = read_exr(dir / "d.exr");
        ASSERT_TRUE(d);
        EXPECT_EQ(d->source.pixel_type, max_channel > 65504 ? "float" : "half");
        auto err = write_exr(*img, dir / "e.exr", {.half_overflow = HalfOverflow::Error});
        EXPECT_EQ(bool(err), !(max_channel > 65504));
        if (!err) {
            EXPECT_EQ(err.error().code, ErrorCode::InvalidArgument);
        }
    }
    test::record_count("float_values_differing", float_differing);
    test::record_count("half_normal_values", half_values);
    test::record_measurement("half_worst_relative_error", half_worst);
    test::record_count("values_above_half_range", above_half);
    test::record_measurement("max_value_above_half_range", max_above_half);
    RecordProperty("promoted_to_float", promoted);
}

// ---- decoding convention and header ---------------------------------------------------------

TEST(RgbeReader, DecodesBinCentresAndDividesExposure) {
    TempDir dir;
    const std::string body = "-Y 1 +X 3\n" + px(128, 64, 0, 129) + px(0, 0, 0, 0) + px(255, 255, 255, 255);
    write_bytes(dir / "a.hdr", kHeader + body);
    auto a = read_rgbe(dir / "a.hdr");
    ASSERT_TRUE(a) << a.error().to_string();
    EXPECT_EQ(a->source.compression, "flat");
    // (m + 0.5) · 2^(e − 136), e = 129 → 2^-7.
    EXPECT_EQ(a->at(0, 0, 0), 128.5f / 128);
    EXPECT_EQ(a->at(0, 0, 1), 64.5f / 128);
    EXPECT_EQ(a->at(0, 0, 2), 0.5f / 128);
    EXPECT_EQ(a->at(1, 0, 0), 0.0f);
    EXPECT_EQ(a->at(2, 0, 0), float(255.5 * std::ldexp(1.0, 119)));

    // Exposure lines multiply; colour correction per channel; other lines are kept.
    write_bytes(dir / "b.hdr", "#?RGBE\n# made by hand\nEXPOSURE=2\nFORMAT=32-bit_rle_rgbe\nEXPOSURE= 0.5e1\n"
                               "COLORCORR=1 2 4\nPRIMARIES=0 0 0 0 0 0 0 0\n\n" + body);
    auto b = read_rgbe(dir / "b.hdr");
    ASSERT_TRUE(b) << b.error().to_string();
    EXPECT_EQ(b->source.exposure, 10.0);
    EXPECT_EQ(b->source.color_correction[2], 4.0);
    EXPECT_FLOAT_EQ(b->at(0, 0, 0), 128.5f / 128 / 10);
    EXPECT_FLOAT_EQ(b->at(0, 0, 1), 64.5f / 128 / 20);
    EXPECT_FLOAT_EQ(b->at(0, 0, 2), 0.5f / 128 / 40);
    ASSERT_EQ(b->source.header_lines.size(), 2u);
    EXPECT_EQ(b->source.header_lines[0], "# made by hand");
    EXPECT_EQ(b->source.header_lines[1], "PRIMARIES=0 0 0 0 0 0 0 0");

    // No FORMAT line: Radiance assumes rgbe.
    write_bytes(dir / "c.hdr", "#?RADIANCE\n\n" + body);
    EXPECT_TRUE(read_rgbe(dir / "c.hdr"));
}

// All 8 resolution-line orientations on a 3x2 picture whose pixel k carries red (128+k+0.5)/128.
TEST(RgbeReader, HandlesAllEightOrientations) {
    TempDir dir;
    // expected[y][x] = the file-order index of the pixel that lands at (x, y); +Y is up, +X right.
    struct Case {
        const char* res;
        int expected[2][3];
    };
    const Case cases[] = {
        {"-Y 2 +X 3", {{0, 1, 2}, {3, 4, 5}}},  // standard: top row first, left to right
        {"-Y 2 -X 3", {{2, 1, 0}, {5, 4, 3}}},  // mirrored
        {"+Y 2 +X 3", {{3, 4, 5}, {0, 1, 2}}},  // bottom row first
        {"+Y 2 -X 3", {{5, 4, 3}, {2, 1, 0}}},  // rotated 180°
        {"+X 3 -Y 2", {{0, 2, 4}, {1, 3, 5}}},  // columns left to right, each top to bottom
        {"+X 3 +Y 2", {{1, 3, 5}, {0, 2, 4}}},  // columns left to right, each bottom to top
        {"-X 3 -Y 2", {{4, 2, 0}, {5, 3, 1}}},
        {"-X 3 +Y 2", {{5, 3, 1}, {4, 2, 0}}},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(c.res);
        std::string data;
        for (int k = 0; k < 6; ++k) data += px(128 + k, 128, 128, 129);
        write_bytes(dir / "o.hdr", kHeader + c.res + "\n" + data);
        auto img = read_rgbe(dir / "o.hdr");
        ASSERT_TRUE(img) << img.error().to_string();
        ASSERT_EQ(img->width, 3);
        ASSERT_EQ(img->height, 2);
        for (int y = 0; y < 2; ++y)
            for (int x = 0; x < 3; ++x)
                EXPECT_EQ(img->at(x, y, 0), (128 + c.expected[y][x] + 0.5f) / 128) << x << "," << y;
    }
}

TEST(RgbeReader, DecodesOldStyleRunLength) {
    TempDir dir;
    // 300 pixels: A, 10 repeats (1,1,1,10), 256 more (1,1,1,1 << 8), then 33 literal B's.
    std::string line = px(200, 100, 50, 130) + px(1, 1, 1, 10) + px(1, 1, 1, 1);
    for (int i = 0; i < 33; ++i) line += px(150, 150, 150, 120 + i % 3);
    write_bytes(dir / "old.hdr", kHeader + "-Y 2 +X 300\n" + line + line);
    auto img = read_rgbe(dir / "old.hdr");
    ASSERT_TRUE(img) << img.error().to_string();
    EXPECT_EQ(img->source.compression, "old-rle");
    for (int y = 0; y < 2; ++y) {
        for (int x = 0; x < 267; ++x) ASSERT_EQ(img->at(x, y, 0), 200.5f / 64) << x;
        EXPECT_EQ(img->at(267, y, 1), float(150.5 * std::ldexp(1.0, 120 - 136)));
    }
    // A repeat that overruns the line, and one with nothing to repeat.
    write_bytes(dir / "over.hdr", kHeader + "-Y 1 +X 5\n" + px(9, 9, 9, 130) + px(1, 1, 1, 5));
    auto over = read_rgbe(dir / "over.hdr");
    ASSERT_FALSE(over);
    EXPECT_NE(over.error().message.find("scanline 0: repeat of 5 at pixel 1 overruns"), std::string::npos)
        << over.error().message;
    write_bytes(dir / "first.hdr", kHeader + "-Y 1 +X 2\n" + px(1, 1, 1, 1) + px(9, 9, 9, 130));
    EXPECT_FALSE(read_rgbe(dir / "first.hdr"));
}

// ---- writer ----------------------------------------------------------------------------------

TEST(RgbeWriter, FloatToRgbeErrorWithinHalfAMantissaStep) {
    TempDir dir;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> log10v(-30, 30), unit(0, 1);
    HdrImage img(64, 32);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const double base = std::pow(10.0, log10v(rng));
            for (int c = 0; c < 3; ++c) img.at(x, y, c) = float(base * (c == 0 ? 1 : unit(rng)));
        }
    img.at(0, 0, 0) = img.at(0, 0, 1) = img.at(0, 0, 2) = 0;
    for (int c = 0; c < 3; ++c) img.at(1, 0, c) = 1e-39f;  // below RGBE's smallest exponent: black
    img.at(2, 0, 0) = 0.25f;  // exact powers of two
    img.at(2, 0, 1) = 1.0f;
    img.at(2, 0, 2) = 0.5f;
    ASSERT_TRUE(write_rgbe(img, dir / "w.hdr"));
    auto back = read_rgbe(dir / "w.hdr");
    ASSERT_TRUE(back) << back.error().to_string();
    double worst = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const double mx = std::max({img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2)});
            if (x == 1 && y == 0) continue;  // the deliberate underflow
            for (int c = 0; c < 3; ++c)
                if (mx > 0) worst = std::max(worst, std::abs(double(back->at(x, y, c)) - img.at(x, y, c)) / mx);
        }
    std::printf("float -> RGBE -> float: worst error %.4g of the pixel's largest channel\n", worst);
    EXPECT_LE(worst, 1.0 / 256 + 1e-7);  // half of the mantissa step, which is 1/128 of mx at worst
    EXPECT_EQ(back->at(0, 0, 0), 0.0f);
    EXPECT_EQ(back->at(1, 0, 0), 0.0f);
    EXPECT_EQ(back->at(2, 0, 0), 32.5f / 128);
    EXPECT_EQ(back->at(2, 0, 1), 128.5f / 128);
    // Re-encoding decoded values is the identity.
    ASSERT_TRUE(write_rgbe(*back, dir / "w2.hdr"));
    auto again = read_rgbe(dir / "w2.hdr");
    ASSERT_TRUE(again);
    EXPECT_EQ(again->pixels, back->pixels);
}

TEST(RgbeWriter, RefusesNanAndInfClampsNegativeAndHuge) {
    TempDir dir;
    HdrImage img(10, 2);
    for (float& v : img.pixels) v = 0.5f;
    img.at(3, 1, 2) = NAN;
    auto r = write_rgbe(img, dir / "nan.hdr");
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(r.error().message.find("pixel 3,1"), std::string::npos) << r.error().message;
    EXPECT_FALSE(std::filesystem::exists(dir / "nan.hdr"));
    img.at(3, 1, 2) = -INFINITY;
    EXPECT_FALSE(write_rgbe(img, dir / "inf.hdr"));

    img.at(3, 1, 2) = -2.0f;
    img.at(4, 1, 0) = std::numeric_limits<float>::max();
    LogCapture log;
    ASSERT_TRUE(write_rgbe(img, dir / "clamp.hdr"));
    EXPECT_NE(log.warnings().find("1 negative channel values"), std::string::npos) << log.warnings();
    EXPECT_NE(log.warnings().find("clamped to the largest RGBE value"), std::string::npos);
    auto back = read_rgbe(dir / "clamp.hdr");
    ASSERT_TRUE(back);
    // Written as mantissa 0 beside 0.5 (exponent byte 128); read back as the bin centre 0.5 · 2^-8.
    EXPECT_EQ(back->at(3, 1, 2), 0.5f / 256);
    EXPECT_EQ(back->at(4, 1, 0), float(255.5 * std::ldexp(1.0, 119)));
    EXPECT_TRUE(std::isfinite(back->at(4, 1, 0)));
}

TEST(RgbeWriter, UsesRleOnlyForWidthsEightTo32767) {
    TempDir dir;
    const std::string hdr_prefix = "#?RADIANCE\n";
    for (const int w : {1, 7, 8, 300, 32767, 32768}) {
        SCOPED_TRACE(w);
        HdrImage img(w, 2, 4);  // alpha is dropped
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 4; ++c) img.at(x, 0, c) = img.at(x, 1, c) = float((x / 5) % 3 + c);
        ASSERT_TRUE(write_rgbe(img, dir / "w.hdr", RgbeEncoding::RunLength));
        const std::string bytes = read_bytes(dir / "w.hdr");
        EXPECT_EQ(bytes.rfind(hdr_prefix, 0), 0u);
        EXPECT_NE(bytes.find("SOFTWARE=brdfkit\n"), std::string::npos);
        EXPECT_NE(bytes.find("\n-Y 2 +X " + std::to_string(w) + "\n"), std::string::npos);
        auto back = read_rgbe(dir / "w.hdr");
        ASSERT_TRUE(back) << back.error().to_string();
        EXPECT_EQ(back->channels, 3);
        const bool rle = w >= 8 && w <= 32767;
        EXPECT_EQ(back->source.compression, rle ? "rle" : "flat");
        const size_t body = bytes.size() - (bytes.find("+X " + std::to_string(w) + "\n") + 4 + std::to_string(w).size());
        if (!rle) {
            EXPECT_EQ(body, size_t(w) * 2 * 4);
        } else if (w >= 300) {
            EXPECT_LT(body, size_t(w) * 2 * 4 / 2);  // runs of 5 compress
        }
        for (int x = 0; x < w; ++x) {
            const float mx = std::max({img.at(x, 1, 0), img.at(x, 1, 1), img.at(x, 1, 2)});
            for (int c = 0; c < 3; ++c) ASSERT_NEAR(back->at(x, 1, c), img.at(x, 1, c), mx / 256) << x;
        }
    }
}

// ---- bad input --------------------------------------------------------------------------------

Result<HdrImage> read_string(const TempDir& dir, const std::string& bytes, const std::string& name = "bad.hdr") {
    write_bytes(dir / name, bytes);
    return read_rgbe(dir / name);
}

void expect_error(const Result<HdrImage>& r, ErrorCode code, const std::string& fragment) {
    ASSERT_FALSE(r) << "expected failure with '" << fragment << "'";
    EXPECT_EQ(r.error().code, code) << r.error().message;
    EXPECT_NE(r.error().message.find(fragment), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("bad.hdr"), std::string::npos) << r.error().message;
}

TEST(RgbeReader, RejectsBadMagicHeaderAndResolutionLines) {
    TempDir dir;
    const std::string line = px(128, 128, 128, 129);
    expect_error(read_string(dir, ""), ErrorCode::Malformed, "empty file");
    expect_error(read_string(dir, "P6\n3 2\n255\n"), ErrorCode::Malformed, "no '#?RADIANCE'");
    expect_error(read_string(dir, "#?RADIANCEX\n\n-Y 1 +X 1\n" + line), ErrorCode::Malformed, "unknown magic");
    expect_error(read_string(dir, "#?RADIANCE"), ErrorCode::Malformed, "magic line");
    expect_error(read_string(dir, "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n"), ErrorCode::Malformed, "inside the header");
    expect_error(read_string(dir, "#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 1 +X 1\n" + line),
                 ErrorCode::Unsupported, "xyze");
    expect_error(read_string(dir, "#?RADIANCE\nFORMAT=24-bit_rgb\n\n-Y 1 +X 1\n" + line),
                 ErrorCode::Unsupported, "unknown FORMAT");
    expect_error(read_string(dir, "#?RADIANCE\nEXPOSURE=abc\n\n-Y 1 +X 1\n" + line), ErrorCode::Malformed,
                 "EXPOSURE must be a positive number");
    expect_error(read_string(dir, "#?RADIANCE\nEXPOSURE=-1\n\n-Y 1 +X 1\n" + line), ErrorCode::Malformed, "EXPOSURE");
    expect_error(read_string(dir, "#?RADIANCE\nCOLORCORR=1 2\n\n-Y 1 +X 1\n" + line), ErrorCode::Malformed,
                 "COLORCORR");
    expect_error(read_string(dir, kHeader + "-Y 1 +X 1"), ErrorCode::Malformed, "resolution line");
    for (const char* res : {"-Y 1 -Y 1", "Y 1 X 1", "-Y 1 +X", "-Y1 +X 1", "-Y 1 +X 1 extra", "-Y -1 +X 1",
                            "+Z 1 +X 1", "-Y 99999999999999999999 +X 1"}) {
        SCOPED_TRACE(res);
        expect_error(read_string(dir, kHeader + res + "\n" + line), ErrorCode::Malformed, "bad resolution line");
    }
    expect_error(read_string(dir, kHeader + "-Y 0 +X 1\n" + line), ErrorCode::Malformed, "zero size");
}

// Regression (bad-input catalogue, docs/fuzzing.md): EXPOSURE=1e-300 is a finite positive
// number, but dividing stored values by it leaves float's range; the reader used to return Inf
// pixels. Several EXPOSURE lines whose product overflows are refused the same way.
TEST(RgbeReader, RefusesExposureThatPushesPixelsBeyondFloat) {
    TempDir dir;
    const std::string body = "FORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 2\n" + px(200, 100, 50, 130) + px(0, 0, 0, 0);
    expect_error(read_string(dir, "#?RADIANCE\nEXPOSURE=1e-300\n" + body), ErrorCode::Malformed, "beyond float range");
    std::string many = "#?RADIANCE\n";
    for (int i = 0; i < 4; ++i) many += "EXPOSURE=1e100\n";
    expect_error(read_string(dir, many + body), ErrorCode::Malformed, "not a finite positive factor");
    // A small but representable exposure still reads, and pixels are finite.
    auto ok = read_string(dir, "#?RADIANCE\nEXPOSURE=1e-20\n" + body);
    ASSERT_TRUE(ok) << ok.error().to_string();
    EXPECT_TRUE(std::isfinite(ok->at(0, 0, 0)));
    EXPECT_NEAR(ok->at(0, 0, 0), 200.5 * std::ldexp(1.0, 130 - 136) / 1e-20, 1e15);
}

TEST(RgbeReader, RejectsAbsurdDimensionsFastWithoutAllocating) {
    TempDir dir;
    const auto t0 = std::chrono::steady_clock::now();
    expect_error(read_string(dir, kHeader + "-Y 1000000000 +X 1000000000\n" + px(1, 2, 3, 4)),
                 ErrorCode::LimitExceeded, "above the reader's limit");
    expect_error(read_string(dir, kHeader + "-Y 65537 +X 1\n" + px(1, 2, 3, 4)), ErrorCode::LimitExceeded,
                 "65536");
    // Within the caps (2^28 pixels) but the file cannot hold it: refused before allocating 1 GiB.
    expect_error(read_string(dir, kHeader + "-Y 8192 +X 32768\n" + std::string(1000, '\x02')),
                 ErrorCode::Malformed, "truncated");
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(ms, 500.0);
}

TEST(RgbeReader, RejectsBrokenRunLengthScanlines) {
    TempDir dir;
    const std::string res = "-Y 2 +X 8\n";
    std::string good;  // one valid RLE scanline of 8: each plane a run of 8
    const std::string rle8("\x02\x02\x00\x08", 4);  // RLE scanline header, length 8
    good += rle8;
    for (int c = 0; c < 4; ++c) good += std::string{char(128 + 8), char(c == 3 ? 129 : 100)};
    ASSERT_TRUE(read_string(dir, kHeader + res + good + good, "ok.hdr"));

    std::string overrun = rle8;
    overrun += std::string{char(128 + 9), 'x'};
    expect_error(read_string(dir, kHeader + res + good + overrun), ErrorCode::Malformed,
                 "scanline 1: run of 9 at pixel 0 (channel 0) overruns the line of 8");
    std::string literal = rle8;
    literal += std::string{char(5), 'a', 'b', 'c', 'd', 'e', char(4), 'a', 'b', 'c', 'd'};
    expect_error(read_string(dir, kHeader + res + literal + good), ErrorCode::Malformed,
                 "scanline 0: literal of 4 at pixel 5 (channel 0) overruns");
    std::string zero = rle8;
    zero += std::string(1, '\0');
    expect_error(read_string(dir, kHeader + res + good + zero + std::string(40, 'x')), ErrorCode::Malformed,
                 "scanline 1: zero-length literal");
    std::string length("\x02\x02\x00\x09", 4);
    expect_error(read_string(dir, kHeader + res + length + std::string(40, 'x')), ErrorCode::Malformed,
                 "declares length 9");
}

TEST(RgbeReader, RejectsTruncationAtEveryKindOfOffset) {
    TempDir dir;
    const std::string original =
        read_bytes(std::filesystem::path(BRDFKIT_SHARED_DATA_DIR) / "hdri" / "potsdamer_platz_1k.hdr");
    ASSERT_GT(original.size(), 100000u);
    const size_t res_at = original.find("-Y 512");
    ASSERT_NE(res_at, std::string::npos);
    const size_t data_at = original.find('\n', res_at) + 1;
    struct Cut {
        size_t at;
        const char* fragment;
    };
    const Cut cuts[] = {
        {0, "empty file"},
        {1, "no '#?RADIANCE'"},
        {5, "magic line"},
        {30, "inside the header"},
        {res_at, "resolution line"},
        {res_at + 8, "resolution line"},
        {data_at, "truncated"},
        {data_at + 3, "truncated"},
        {data_at + 2000, "truncated"},      // fewer than 4 bytes per scanline left
        {data_at + 3000, "scanline"},       // enough for the size check, not for the data
        {original.size() / 2, "scanline"},  // mid-image, inside a run or literal
        {original.size() - 1, "scanline 511"},
    };
    for (const Cut& c : cuts) {
        SCOPED_TRACE(c.at);
        expect_error(read_string(dir, original.substr(0, c.at)), ErrorCode::Malformed, c.fragment);
    }
}

// Random garbage and random corruptions of a valid file: always a clean answer, never a crash
// (run under ASan/UBSan in the sanitizer build).
TEST(RgbeReader, SurvivesGarbageAndCorruption) {
    TempDir dir;
    std::mt19937_64 rng(99);
    std::uniform_int_distribution<int> byte(0, 255);
    for (int k = 0; k < 50; ++k) {
        std::string junk(size_t(1 + k * 37), '\0');
        for (char& ch : junk) ch = char(byte(rng));
        auto r = read_string(dir, junk);
        EXPECT_FALSE(r);
        auto r2 = read_string(dir, kHeader + "-Y 16 +X 40\n" + junk);
        EXPECT_FALSE(r2);
        if (!r2) {
            EXPECT_EQ(r2.error().code, ErrorCode::Malformed);
        }
    }
    HdrImage img(40, 16);
    for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = float((i * 7919) % 13) * 0.3f;
    ASSERT_TRUE(write_rgbe(img, dir / "valid.hdr"));
    const std::string valid = read_bytes(dir / "valid.hdr");
    int ok = 0, failed = 0;
    for (int k = 0; k < 2000; ++k) {
        std::string bad = valid;
        const int flips = 1 + k % 4;
        for (int f = 0; f < flips; ++f)
            bad[size_t(rng() % bad.size())] = char(byte(rng));
        auto r = read_string(dir, bad, "fuzz.hdr");
        if (r) {
            ++ok;
            EXPECT_EQ(r->pixels.size(), size_t(r->width) * size_t(r->height) * 3);
        } else {
            ++failed;
            EXPECT_NE(r.error().message.find("fuzz.hdr"), std::string::npos);
        }
    }
    std::printf("2000 corrupted files: %d read, %d refused\n", ok, failed);
    EXPECT_GT(failed, 0);
}

}  // namespace
}  // namespace brdfkit
