// brdfkit sky: the real binary writes a CIE sky whose dynamic range, as `brdfkit info` reports
// it, is the one expected from the requested sun, zenith luminance and albedo; the sun by date
// and place; exit codes 2 (usage) and 1 (runtime) with their messages.
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/hdr_image.h>

#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;


// cli_tests links data_formats only, so the CIE clear sky (type 12, docs/sky.md) is written out
// here: L / Lz for unit element and sun directions, z up.
double clear_sky_relative(const Vec3d& d, const Vec3d& s) {
    auto f = [](double chi) { return 1 + 10 * (std::exp(-3 * chi) - std::exp(-3 * kPi / 2)) + 0.45 * std::cos(chi) * std::cos(chi); };
    auto phi = [](double cos_z) { return cos_z <= 0 ? 1.0 : 1 - std::exp(-0.32 / cos_z); };
    const double chi = std::acos(std::clamp(dot(d, s), -1.0, 1.0));
    return f(chi) * phi(d.z) / (f(std::acos(s.z)) * phi(1.0));
}
// x east, y north, z up; azimuth from north, clockwise.
Vec3d compass(double elevation_deg, double azimuth_deg) {
    const double e = elevation_deg * kRadPerDeg, a = azimuth_deg * kRadPerDeg;
    return {std::sin(a) * std::cos(e), std::cos(a) * std::cos(e), std::sin(e)};
}

TEST(SkyCli, InfoReportsTheExpectedDynamicRange) {
    test::TempDir dir;
    // The sun on the centre of pixel (1500, 300) of a 2048 x 1024 map, so that pixel lies fully
    // inside the 1.5-pixel-radius disc and holds the disc's own luminance.
    const int w = 2048, h = 1024;
    const double elevation = 90 - 180 * (300.5 / h), azimuth = 360 * (1500.5 / w) - 90;
    const double e_n = 100000, lz = 5000, albedo = 0.2;
    char args[512];
    std::snprintf(args, sizeof args,
                  "sky --type 12 --sun-elevation %.12g --sun-azimuth %.12g --zenith-luminance %g --sun-illuminance %g "
                  "--ground-albedo %g --width %d --json --out ",
                  elevation, azimuth, lz, e_n, albedo, w);
    RunResult r = test::run_cli(dir, args + quoted(dir / "sky.exr"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_NEAR(j["sun_elevation_deg"].get<double>(), elevation, 1e-9);
    EXPECT_NEAR(j["sun_horizontal_lux"].get<double>() / (e_n * std::sin(elevation * kRadPerDeg)), 1, 0.005);

    // Expected extremes, from the formulas: the brightest pixel is the disc plus the sky behind
    // it; the darkest is the ground or the darkest sky pixel.
    const Vec3d sun = compass(elevation, azimuth);
    const double l_sun = e_n / (kPi * std::pow(std::sin(0.265 * kRadPerDeg), 2));
    const double max_l = l_sun + lz * clear_sky_relative(sun, sun);
    double min_sky = HUGE_VAL;
    for (int y = 0; y < h / 2; ++y)
        for (int x = 0; x < w; ++x)
            min_sky = std::min(min_sky, lz * clear_sky_relative(equirect_direction((x + 0.5) / w, (y + 0.5) / h), sun));
    // E_sky by the midpoint rule in (Z, azimuth).
    double e_sky = 0;
    constexpr int nz = 400, na = 800;
    for (int i = 0; i < nz; ++i) {
        const double z = (i + 0.5) * kPi / 2 / nz;
        for (int jj = 0; jj < na; ++jj) {
            const double a = (jj + 0.5) * 2 * kPi / na;
            const Vec3d d{std::sin(z) * std::cos(a), std::sin(z) * std::sin(a), std::cos(z)};
            e_sky += lz * clear_sky_relative(d, sun) * std::cos(z) * std::sin(z) * (kPi / 2 / nz) * (2 * kPi / na);
        }
    }
    const double ground = albedo * (e_sky + e_n * std::sin(elevation * kRadPerDeg)) / kPi;
    const double expected = max_l / std::min(min_sky, ground);

    RunResult info = test::run_cli(dir, "info --json " + quoted(dir / "sky.exr"));
    ASSERT_EQ(info.exit_code, 0) << info.err;
    const nlohmann::json ij = nlohmann::json::parse(info.out);
    const double reported = ij["dynamic_range"]["max_over_min"].get<double>();
    std::printf("dynamic range: info %.6g, expected %.6g (sun %.6g cd/m2, darkest %.6g cd/m2)\n", reported, expected,
                max_l, std::min(min_sky, ground));
    EXPECT_NEAR(reported / expected, 1, 0.005);
    EXPECT_NEAR(j["dynamic_range"].get<double>() / expected, 1, 0.005);
    // The brightest pixel is where the sun was put.
    EXPECT_NEAR(ij["equirect"]["brightest_pixel_elevation_deg"].get<double>(), elevation, 0.01);
}

TEST(SkyCli, SunFromDateTimeAndPlace) {
    test::TempDir dir;
    RunResult r = test::run_cli(dir, "sky --type 3 --date 2003-10-17 --time 12:30:30 --utc-offset -7 --lat 39.742476 "
                                     "--lon -105.1786 --width 256 --out " + quoted(dir / "sky.hdr"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // The SPA paper's example instant and place: zenith 50.11162°, azimuth 194.34024° (at
    // 820 mbar and 11 °C; the CLI's standard atmosphere refracts a little more, < 0.01°).
    double el = 0, az = 0;
    const size_t at = r.out.find("sun: elevation ");
    ASSERT_NE(at, std::string::npos) << r.out;
    ASSERT_EQ(std::sscanf(r.out.c_str() + at, "sun: elevation %lf deg, azimuth %lf", &el, &az), 2) << r.out;
    EXPECT_NEAR(el, 90 - 50.11162, 0.02);
    EXPECT_NEAR(az, 194.34024, 0.01);
    EXPECT_NE(r.out.find("sun disc: none"), std::string::npos) << r.out;
    auto img = read_hdr_image(dir / "sky.hdr");
    ASSERT_TRUE(img) << img.error().to_string();
    EXPECT_EQ(img->width, 256);
    EXPECT_EQ(img->height, 128);
}

TEST(SkyCli, UsageAndRuntimeErrors) {
    test::TempDir dir;
    const std::string out = " --out " + quoted(dir / "s.exr");
    struct Case {
        std::string args;
        int code;
        std::string message;
    };
    const Case cases[] = {
        {"sky --type 12 --width 64" + out, 2, "position is missing"},
        {"sky --type 12 --sun-elevation 30 --sun-azimuth 0 --date 2023-06-01 --time 12:00 --lat 1 --lon 1 --width 64" + out,
         2, "not both"},
        {"sky --type 12 --sun-elevation 30 --width 64" + out, 2, "go together"},
        {"sky --type 16 --sun-elevation 30 --sun-azimuth 0 --width 64" + out, 2, "type"},
        {"sky --type 12 --sun-elevation 30 --sun-azimuth 0 --width 63" + out, 2, "even"},
        {"sky --type 12 --sun-elevation -3 --sun-azimuth 0 --width 64" + out, 2, "elevation"},
        {"sky --type 12 --sun-elevation 30 --sun-azimuth 0 --width 64 --out " + quoted(dir / "s.png"), 2, ".exr or .hdr"},
        {"sky --type 9 --sun-elevation 30 --sun-azimuth 0 --sun-illuminance 5000 --width 64" + out, 2, "no visible sun"},
        {"sky --type 12 --sun-elevation 30 --sun-azimuth 0 --zenith-luminance 5000 --turbidity 3 --width 64" + out, 2,
         "excludes"},
        {"sky --type 12 --date 2023-02-30 --time 12:00 --lat 50 --lon 10 --width 64" + out, 2, "day 30"},
        {"sky --type 12 --date 2023-02-03 --time 12h --lat 50 --lon 10 --width 64" + out, 2, "HH:MM"},
        {"sky --type 12 --date 2023-01-01 --time 02:00 --lat 50 --lon 10 --width 64" + out, 1, "below the horizon"},
        {"sky --type 12 --sun-elevation 30 --sun-azimuth 0 --width 64 --out " + quoted(dir / "no" / "s.exr"), 1, "s.exr"},
    };
    for (const Case& c : cases) {
        RunResult r = test::run_cli(dir, c.args);
        EXPECT_EQ(r.exit_code, c.code) << c.args << "\n" << r.err;
        EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\n" << r.err;
    }
}

}  // namespace
}  // namespace brdfkit
