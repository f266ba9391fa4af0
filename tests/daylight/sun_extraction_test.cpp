// Bright-source extraction on generated CIE skies (cie_sky.h) with known suns: one source per
// sun, its direction and irradiance, none on overcast skies, the seam and the zenith, several
// sources, exact energy for several surface normals, and bad input.
#include <brdfkit/core/angles.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/sun_extraction.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include "cie_sky_fixture.h"

namespace brdfkit {
namespace {


CieSkyImage sky(int type, double elevation_deg, double azimuth_deg, int width) {
    return test::cie_sky(type, elevation_deg, azimuth_deg, width);
}

std::string describe(const ExtractionResult& x) {
    std::string s = x.to_string();
    for (const BrightSource& src : x.sources)
        s += "\n  " + src.to_string() + " peak (" + std::to_string(src.peak_x) + ", " + std::to_string(src.peak_y) + ") " +
             std::to_string(src.peak_y_value);
    return s;
}

// Normals to test energy on: up, tilted, horizontal toward and away from the sun's azimuth and
// across it, and down; each kept at least 10° away from grazing the sun, where a region of up to
// R = 3° would straddle the surface's horizon (there only the pixels' partial view is right).
std::vector<Vec3d> test_normals(const Vec3d& sun) {
    std::vector<Vec3d> candidates = {{0, 0, 1}, {0, 0, -1}, normalize(Vec3d{1, 1, 1}), normalize(Vec3d{-1, 0.3, 0.5}),
                                     normalize(Vec3d{0.2, -1, -0.4})};
    const Vec3d hs = normalize(Vec3d{sun.x, sun.y, 0} + Vec3d{1e-9, 0, 0});
    candidates.push_back(hs);                        // horizontal, toward the sun's azimuth
    candidates.push_back(-hs);                       // horizontal, away from it
    candidates.push_back(normalize(cross(hs, Vec3d{0, 0, 1}) + hs * 0.5));  // horizontal, oblique
    std::vector<Vec3d> out;
    for (const Vec3d& n : candidates)
        if (std::abs(dot(n, sun)) > std::sin(10 * kRadPerDeg)) out.push_back(n);
    return out;
}

// Max relative energy error over the normals: |E(lights) + E(clipped) − E(original)| / E(original).
double energy_error(const HdrImage& original, const ExtractionResult& x, const Vec3d& sun, double* worst_normal_z = nullptr) {
    double worst = 0;
    for (const Vec3d& n : test_normals(sun)) {
        const double e0 = map_irradiance_y(original, n);
        double e1 = map_irradiance_y(x.clipped, n);
        for (const BrightSource& s : x.sources) e1 += source_irradiance_y(s, n);
        const double err = std::abs(e1 - e0) / e0;
        if (err > worst) {
            worst = err;
            if (worst_normal_z) *worst_normal_z = n.z;
        }
    }
    return worst;
}

struct SunCase {
    int type;
    double elevation_deg, azimuth_deg;
    int width;
};

class CieSunExtraction : public ::testing::TestWithParam<SunCase> {};

TEST_P(CieSunExtraction, OneSourceWithTheSunsDirectionAndIrradiance) {
    const SunCase c = GetParam();
    const CieSkyImage s = sky(c.type, c.elevation_deg, c.azimuth_deg, c.width);
    const auto t0 = std::chrono::steady_clock::now();
    auto x = extract_bright_sources(s.image);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(x) << x.error().to_string();
    ASSERT_EQ(x->sources.size(), 1u) << describe(*x);
    const BrightSource& src = x->sources[0];
    const double dir_err_deg = angle_between(src.direction, s.sun_dir) / kRadPerDeg;
    // The disc's own E_n in image units (pixels are cd/m² / 179); the part below the horizon of a
    // sun lower than its radius is not in the image, so compare with the image's own sun layer.
    const double sin_h = std::sin(c.elevation_deg * kRadPerDeg);
    const double expected_e = s.sun_horizontal_lux / kRadianceEfficacyLmPerW / sin_h;
    const double e_err = src.irradiance_y / expected_e - 1;
    const double energy = energy_error(s.image, *x, s.sun_dir);
    std::printf("type %2d h %5.2f° A %6.2f° %4dx%-4d: direction error %.4f°, E error %+.5f%%, radius %.3f°, %d px, "
                "energy error %.2e, %.0f ms\n",
                c.type, c.elevation_deg, c.azimuth_deg, s.image.width, s.image.height, dir_err_deg, 100 * e_err,
                src.angular_radius_rad / kRadPerDeg, src.pixel_count, energy, ms);
    EXPECT_LE(dir_err_deg, 0.1);
    EXPECT_LE(std::abs(e_err), 0.01);
    EXPECT_LE(energy, 1e-3);
    EXPECT_GE(src.angular_radius_rad, kSunAngularRadiusDeg * kRadPerDeg * (1 - 1e-12));
    EXPECT_NEAR(src.elevation_deg, c.elevation_deg, 0.1);
}

INSTANTIATE_TEST_SUITE_P(
    Skies, CieSunExtraction,
    ::testing::Values(SunCase{12, 45, 180, 1024}, SunCase{12, 45, 180, 512}, SunCase{12, 45, 180, 2048},
                      SunCase{12, 2, 120, 1024},   // a low, dim sun just above the horizon
                      SunCase{12, 5, 250, 512}, SunCase{12, 10, 33, 1024}, SunCase{12, 20, 77.7, 512},
                      SunCase{12, 70, 300, 1024}, SunCase{12, 89.8, 10, 1024},  // at the zenith: across the pole
                      SunCase{12, 89.9, 200, 512}, SunCase{12, 30, 270, 1024},  // on the 0°/360° seam (u = 0)
                      SunCase{12, 30, 270, 512}, SunCase{12, 60, 270.1, 2048}, SunCase{11, 35, 140, 1024},
                      SunCase{13, 25, 60, 1024}, SunCase{14, 50, 220, 512}, SunCase{15, 15, 310, 1024},
                      SunCase{6, 40, 100, 1024}, SunCase{7, 30, 200, 1024}, SunCase{8, 55, 20, 512},
                      SunCase{10, 12, 160, 1024}),
    [](const ::testing::TestParamInfo<SunCase>& i) {
        return "type" + std::to_string(i.param.type) + "_h" + std::to_string(int(i.param.elevation_deg * 10)) + "_A" +
               std::to_string(int(i.param.azimuth_deg * 10)) + "_w" + std::to_string(i.param.width);
    });

TEST(SunExtraction, SeamSunIsOneRegionTouchingBothEdges) {
    const CieSkyImage s = sky(12, 30, 270, 1024);  // u = 0: the disc is split between x = 0 and x = W − 1
    auto x = extract_bright_sources(s.image);
    ASSERT_TRUE(x);
    ASSERT_EQ(x->sources.size(), 1u);
    bool left = false, right = false;
    for (int64_t p : x->sources[0].pixels) {
        left = left || p % s.image.width == 0;
        right = right || p % s.image.width == s.image.width - 1;
    }
    EXPECT_TRUE(left && right);
}

TEST(SunExtraction, ZenithSunIsOneRegionAcrossThePole) {
    const CieSkyImage s = sky(12, 89.85, 0, 512);
    auto x = extract_bright_sources(s.image);
    ASSERT_TRUE(x);
    ASSERT_EQ(x->sources.size(), 1u) << describe(*x);
    // Row 0 pixels on both sides of the pole (columns half a turn apart).
    int min_x = s.image.width, max_x = -1;
    for (int64_t p : x->sources[0].pixels)
        if (p / s.image.width == 0) {
            min_x = std::min<int>(min_x, int(p % s.image.width));
            max_x = std::max<int>(max_x, int(p % s.image.width));
        }
    EXPECT_GT(max_x - min_x, s.image.width / 4);
}

TEST(SunExtraction, OvercastAndObscuredSunSkiesHaveNoSource) {
    for (int type : {1, 2, 3, 4, 5, 9})
        for (double h : {5.0, 30.0, 60.0, 85.0})
            for (int width : {512, 1024}) {
                const CieSkyImage s = sky(type, h, 150, width);
                auto x = extract_bright_sources(s.image);
                ASSERT_TRUE(x);
                EXPECT_EQ(x->sources.size(), 0u) << "type " << type << " h " << h << ": " << x->sources[0].to_string();
            }
}

TEST(SunExtraction, SeveralSources) {
    CieSkyImage s = sky(12, 40, 100, 1024);
    // Two lamps: 3×3 pixel patches, far from the sun, one in the lower sky, one near the zenith.
    const Vec3d lamp_dirs[2] = {normalize(Vec3d{-1, -0.5, 0.3}), normalize(Vec3d{0.1, -0.1, 1})};
    for (const Vec3d& d : lamp_dirs) {
        auto [u, v] = equirect_uv(d);
        const int cx = int(u * s.image.width), cy = int(v * s.image.height);
        for (int y = cy - 1; y <= cy + 1; ++y)
            for (int x = cx - 1; x <= cx + 1; ++x)
                for (int c = 0; c < 3; ++c) s.image.at(x, y, c) += 2e5f;
    }
    auto x = extract_bright_sources(s.image);
    ASSERT_TRUE(x);
    ASSERT_EQ(x->sources.size(), 3u);
    EXPECT_LT(angle_between(x->sources[0].direction, s.sun_dir) / kRadPerDeg, 0.1);
    for (const Vec3d& d : lamp_dirs) {
        double best = 1e9;
        for (const BrightSource& src : x->sources) best = std::min(best, angle_between(src.direction, d) / kRadPerDeg);
        EXPECT_LT(best, 0.5);  // a 3×3 patch: its centre pixel, within half a pixel diagonal
    }
    EXPECT_LE(energy_error(s.image, *x, s.sun_dir), 1e-3);
}

TEST(SunExtraction, EnergyFloorDropsFaintSpots) {
    CieSkyImage s = sky(12, 40, 100, 1024);
    // A single pixel 50× brighter than its segment mean is a "source" by its peak, but it carries
    // ~1e-5 of the map's light (2e-4 is the floor): below the floor.
    auto [u, v] = equirect_uv(normalize(Vec3d{-1, 0, 0.4}));
    const int px = int(u * s.image.width), py = int(v * s.image.height);
    const float boost = 50 * s.image.at(px, py, 1);
    for (int c = 0; c < 3; ++c) s.image.at(px, py, c) += boost;
    auto x = extract_bright_sources(s.image);
    ASSERT_TRUE(x);
    EXPECT_EQ(x->sources.size(), 1u);
    EXPECT_GE(x->candidates_below_floor, 1);
    ExtractionOptions no_floor;
    no_floor.min_energy_fraction = 0;
    auto y = extract_bright_sources(s.image, no_floor);
    ASSERT_TRUE(y);
    EXPECT_GE(y->sources.size(), 2u);
}

TEST(SunExtraction, RealHdriEnergyIsConserved) {
    auto img = read_hdr_image(test::shared_data("hdri/syferfontein_18d_clear_1k.hdr"));
    ASSERT_TRUE(img) << img.error().to_string();
    auto x = extract_bright_sources(*img);
    ASSERT_TRUE(x);
    ASSERT_GE(x->sources.size(), 1u);
    const BrightSource& sun = x->sources[0];
    std::printf("syferfontein: %zu sources, sun elevation %.2f°, azimuth %.2f°, u %.1f°, radius %.2f°, %d px\n",
                x->sources.size(), sun.elevation_deg, sun.azimuth_deg, sun.u_deg, sun.angular_radius_rad / kRadPerDeg,
                sun.pixel_count);
    // docs/equirect.md: the brightest pixel is at u_deg 216, elevation 18.5°.
    EXPECT_NEAR(sun.u_deg, 216, 1.0);
    EXPECT_NEAR(sun.elevation_deg, 18.5, 1.0);
    EXPECT_LE(energy_error(*img, *x, sun.direction), 1e-3);
}

TEST(SunExtraction, RejectsBadInputAndOptions) {
    HdrImage img(64, 32);
    img.at(3, 4, 1) = std::numeric_limits<float>::quiet_NaN();
    auto x = extract_bright_sources(img);
    ASSERT_FALSE(x);
    EXPECT_EQ(x.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(x.error().message.find("(3, 4)"), std::string::npos) << x.error().message;
    img.at(3, 4, 1) = -1;
    EXPECT_FALSE(extract_bright_sources(img));
    img.at(3, 4, 1) = 0;
    ExtractionOptions o;
    o.peak_factor = 1;
    auto bad = extract_bright_sources(img, o);
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().message.find("peak factor"), std::string::npos);
    o = {};
    o.max_radius_deg = 0;
    EXPECT_FALSE(extract_bright_sources(img, o));
    o = {};
    o.min_energy_fraction = 1;
    EXPECT_FALSE(extract_bright_sources(img, o));
    // A black map: no source, no crash.
    auto black = extract_bright_sources(img);
    ASSERT_TRUE(black);
    EXPECT_TRUE(black->sources.empty());
    HdrImage broken;
    broken.width = 4;
    broken.height = 2;
    EXPECT_FALSE(extract_bright_sources(broken));
}

}  // namespace
}  // namespace brdfkit
