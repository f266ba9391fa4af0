// Tests of hdr_image.h that are not codec-specific: the equirectangular convention, luminance
// statistics, HdrImage validation and the read/write dispatch.
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/hdr_image.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>

namespace brdfkit {
namespace {


using test::TempDir;

Vec3d random_sphere(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::uniform_real_distribution<double> a(0.0, 2 * kPi);
    const double z = u(rng), phi = a(rng);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    return {r * std::cos(phi), r * std::sin(phi), z};
}

TEST(Equirect, DirectionOfUvRoundTripsRandomDirections) {
    std::mt19937_64 rng(7);
    double worst = 0;
    for (int k = 0; k < 200000; ++k) {
        const Vec3d d = random_sphere(rng);
        const auto [u, v] = equirect_uv(d);
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
        ASSERT_GE(v, 0.0);
        ASSERT_LE(v, 1.0);
        worst = std::max(worst, angle_between(equirect_direction(u, v), d));
    }
    // Directions within 1e-9 of the poles and on the seam (phi = ±pi) as well.
    for (const Vec3d d : {Vec3d{1e-10, 0, 1}, Vec3d{0, -1e-10, -1}, Vec3d{-1, 1e-300, 0},
                          Vec3d{-1, -1e-300, 0}, Vec3d{-1, -0.0, 0.3}, Vec3d{0, 0, 1}, Vec3d{0, 0, -1}}) {
        const Vec3d n = normalize(d);
        const auto [u, v] = equirect_uv(n);
        EXPECT_GE(u, 0.0);
        EXPECT_LT(u, 1.0);
        worst = std::max(worst, angle_between(equirect_direction(u, v), n));
    }
    std::printf("equirect direction(uv(d)) worst angle error %.3g rad\n", worst);
    test::record_measurement("max_angle_error_rad", worst);
    EXPECT_LT(worst, 1e-12);
}

TEST(Equirect, UvOfDirectionRoundTripsRandomUv) {
    std::mt19937_64 rng(8);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    double worst_u = 0, worst_v = 0;
    for (int k = 0; k < 100000; ++k) {
        const double u = unit(rng), v = 1e-6 + (1 - 2e-6) * unit(rng);  // u is undefined at the poles
        const auto [u2, v2] = equirect_uv(equirect_direction(u, v));
        double du = std::abs(u2 - u);
        du = std::min(du, 1 - du);  // u is periodic
        worst_u = std::max(worst_u, du * std::sin(kPi * v));  // as an angle on the sphere / 2pi
        worst_v = std::max(worst_v, std::abs(v2 - v));
    }
    EXPECT_LT(worst_u, 1e-13);
    EXPECT_LT(worst_v, 1e-13);
}

// The convention, spelled out: it must match Blender/Cycles (phi = atan2(y, x) = 180 - u_deg).
TEST(Equirect, MatchesTheBlenderConvention) {
    auto expect_dir = [](double u, double v, Vec3d want) {
        const Vec3d d = equirect_direction(u, v);
        EXPECT_LT(angle_between(d, want), 1e-15) << "u=" << u << " v=" << v << " got " << d.to_string();
    };
    expect_dir(0.5, 0.5, {1, 0, 0});    // image centre looks along +x
    expect_dir(0.25, 0.5, {0, 1, 0});   // a quarter from the left: +y
    expect_dir(0.75, 0.5, {0, -1, 0});  // three quarters: -y
    expect_dir(0.0, 0.5, {-1, 0, 0});   // the seam: -x
    expect_dir(1.0, 0.5, {-1, 0, 0});   // u wraps
    expect_dir(0.3, 0.0, {0, 0, 1});    // top edge: zenith
    expect_dir(0.3, 1.0, {0, 0, -1});   // bottom edge: nadir
    for (double u_deg : {10.0, 129.0, 216.0, 350.0}) {
        const Vec3d d = equirect_direction(u_deg / 360, 0.4);
        double phi_deg = std::atan2(d.y, d.x) * 180 / kPi;
        double want = 180 - u_deg;
        if (want > 180) want -= 360;
        EXPECT_NEAR(phi_deg, want, 1e-12) << "u_deg " << u_deg;
    }
    // Elevation of a pixel row: 90 - 180 (y + 0.5) / H degrees.
    const Vec3d d = equirect_direction(0.1, (100 + 0.5) / 512);
    EXPECT_NEAR(std::asin(d.z) * 180 / kPi, 90 - 180 * 100.5 / 512, 1e-12);
}

TEST(Equirect, ZenithRowMapsNearPlusZ) {
    const int w = 1024, h = 512;
    for (int x = 0; x < w; x += 97) {
        const Vec3d d = equirect_direction((x + 0.5) / w, 0.5 / h);
        EXPECT_NEAR(spherical_theta(d), kPi * 0.5 / h, 1e-15);
        EXPECT_GT(d.z, std::cos(kPi / h));
        const Vec3d n = equirect_direction((x + 0.5) / w, (h - 0.5) / h);
        EXPECT_LT(n.z, -std::cos(kPi / h));
    }
}

TEST(Equirect, PixelSolidAnglesSumToFourPi) {
    double worst = 0;
    for (const auto& [w, h] : {std::pair{1, 1}, std::pair{7, 3}, std::pair{1024, 512}, std::pair{8192, 4096},
                              std::pair{3, 65536}}) {
        double sum = 0;
        for (int row = 0; row < h; ++row) {
            const double omega = equirect_pixel_solid_angle(row, w, h);
            ASSERT_GT(omega, 0.0);
            sum += omega * w;
        }
        EXPECT_NEAR(sum, 4 * kPi, 1e-9) << w << "x" << h;
        worst = std::max(worst, std::abs(sum - 4 * kPi));
        // Symmetric about the horizon, and equal to the exact band area.
        EXPECT_EQ(equirect_pixel_solid_angle(0, w, h), equirect_pixel_solid_angle(h - 1, w, h));
        const double half_row = std::sin(kPi / (2 * h));
        const double exact0 = 2 * kPi / w * 2 * half_row * half_row;  // 1 - cos(pi/h) without cancellation
        EXPECT_NEAR(equirect_pixel_solid_angle(0, w, h) / exact0, 1.0, 1e-12);
    }
    // The polar row of a huge panorama, where cos(theta0) - cos(theta1) would cancel.
    const double tiny = equirect_pixel_solid_angle(0, 65536, 32768);
    const double dtheta = kPi / 32768;
    const double s = std::sin(dtheta / 2);
    EXPECT_NEAR(tiny / (2 * kPi / 65536 * 2 * s * s), 1.0, 1e-13);
    test::record_measurement("max_abs_error_sr", worst);
}

TEST(LuminanceStats, KnownValuesNonFiniteAndNegative) {
    HdrImage img(3, 2);
    const float rgb[6][3] = {{1, 1, 1}, {2, 2, 2}, {0, 10, 0}, {-1, -1, -1},
                             {NAN, 0, 0}, {INFINITY, 1, 1}};
    for (int i = 0; i < 6; ++i)
        for (int c = 0; c < 3; ++c) img.at(i % 3, i / 3, c) = rgb[i][c];
    const LuminanceStats s = luminance_stats(img);
    EXPECT_EQ(s.finite, 4);
    EXPECT_EQ(s.nonfinite, 2);
    EXPECT_EQ(s.negative, 1);
    EXPECT_DOUBLE_EQ(s.min, -1.0);
    EXPECT_NEAR(s.max, 7.152, 1e-12);  // pure green 10 → Y = 0.7152 · 10
    EXPECT_EQ(s.max_x, 2);
    EXPECT_EQ(s.max_y, 0);
    EXPECT_NEAR(s.mean, (1 + 2 + 7.152 - 1) / 4, 1e-12);
    EXPECT_NEAR(s.median, 1.5, 1e-12);  // even count: mean of 1 and 2
    img.at(1, 1, 0) = 100;             // the NaN pixel becomes finite and brightest
    const LuminanceStats t = luminance_stats(img);
    EXPECT_EQ(t.finite, 5);
    EXPECT_NEAR(t.median, 2.0, 1e-12);  // of -1, 1, 2, 7.152, 21.26
    EXPECT_NEAR(t.max, 21.26, 1e-12);
    EXPECT_EQ(t.max_x, 1);
    EXPECT_EQ(t.max_y, 1);
    std::printf("%s\n", t.to_string().c_str());
}

TEST(LuminanceStats, AllNonFiniteGivesZeros) {
    HdrImage img(2, 1);
    for (float& v : img.pixels) v = NAN;
    const LuminanceStats s = luminance_stats(img);
    EXPECT_EQ(s.finite, 0);
    EXPECT_EQ(s.nonfinite, 2);
    EXPECT_EQ(s.max, 0.0);
    EXPECT_EQ(s.median, 0.0);
}

TEST(HdrImage, ValidateRejectsInconsistentImages) {
    HdrImage ok(4, 2, 4);
    EXPECT_TRUE(ok.validate());
    EXPECT_EQ(ok.pixels.size(), 32u);
    HdrImage bad = ok;
    bad.pixels.pop_back();
    EXPECT_EQ(bad.validate().error().code, ErrorCode::InvalidArgument);
    bad = ok;
    bad.channels = 2;
    EXPECT_EQ(bad.validate().error().code, ErrorCode::InvalidArgument);
    HdrImage empty;
    EXPECT_FALSE(empty.validate());
    TempDir dir;
    EXPECT_EQ(write_rgbe(bad, dir / "x.hdr").error().code, ErrorCode::InvalidArgument);
    EXPECT_EQ(write_exr(bad, dir / "x.exr").error().code, ErrorCode::InvalidArgument);
    EXPECT_FALSE(std::filesystem::exists(dir / "x.hdr"));
}

TEST(HdrImageDispatch, ByContentThenExtension) {
    TempDir dir;
    HdrImage img(8, 4);
    for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = float(i % 7) * 0.25f;
    ASSERT_TRUE(write_hdr_image(img, dir / "a.exr"));
    ASSERT_TRUE(write_hdr_image(img, dir / "a.HDR"));
    // Swap the names: the content decides.
    std::filesystem::rename(dir / "a.exr", dir / "exr_content.hdr");
    std::filesystem::rename(dir / "a.HDR", dir / "rgbe_content.exr");
    auto e = read_hdr_image(dir / "exr_content.hdr");
    ASSERT_TRUE(e) << e.error().to_string();
    EXPECT_EQ(e->source.format, HdrFormat::OpenExr);
    auto r = read_hdr_image(dir / "rgbe_content.exr");
    ASSERT_TRUE(r) << r.error().to_string();
    EXPECT_EQ(r->source.format, HdrFormat::Radiance);
    for (size_t i = 0; i < img.pixels.size(); ++i) {
        EXPECT_EQ(e->pixels[i], img.pixels[i]);  // quarters are exact in half
        const size_t p = i - i % 3;
        const float mx = std::max({img.pixels[p], img.pixels[p + 1], img.pixels[p + 2]});
        EXPECT_NEAR(r->pixels[i], img.pixels[i], mx / 256);  // RGBE: half a mantissa step
    }

    {
        std::ofstream(dir / "junk.png") << "not an image at all";
    }
    auto u = read_hdr_image(dir / "junk.png");
    ASSERT_FALSE(u);
    EXPECT_EQ(u.error().code, ErrorCode::Unsupported);
    EXPECT_NE(u.error().message.find("junk.png"), std::string::npos);
    auto missing = read_hdr_image(dir / "missing.exr");
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
    auto w = write_hdr_image(img, dir / "out.png");
    ASSERT_FALSE(w);
    EXPECT_EQ(w.error().code, ErrorCode::Unsupported);
}

}  // namespace
}  // namespace brdfkit
