// Sun correction: the IES clear-day ratio table of docs/sky.md, the sun-ratio parser, and generated
// clear skies whose sun was clipped to a camera-like saturation (E_sun : E_sky about 1:1 and
// 1:5, the source paper's two cases) restored to the model ratio.
#include <brdfkit/core/angles.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/daylight_model.h>
#include <brdfkit/daylight/sun_correction.h>
#include <brdfkit/daylight/sun_extraction.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace brdfkit {
namespace {


TEST(DaylightModel, ReproducesTheClearDayRatioTable) {
    const double h[] = {5, 10, 20, 30, 40, 45, 60, 80};
    const double table[] = {0.18, 0.88, 2.31, 3.44, 4.32, 4.68, 5.50, 6.06};
    for (int i = 0; i < 8; ++i) {
        const SunSkyTarget t = daylight_model_target(SkyClass::Clear, h[i] * kRadPerDeg, 172);
        std::printf("h %2.0f°: E_sun:E_sky %.4f (table %.2f)\n", h[i], t.ratio, table[i]);
        EXPECT_TRUE(t.correct);
        EXPECT_NEAR(t.ratio, table[i], 0.005) << "h = " << h[i];
    }
}

TEST(DaylightModel, PartlyCloudyOvercastAndMeasured) {
    // RP-21 partly cloudy at 45°, J = 172: E_dn = E_xt exp(-0.80 / sin h), E_sky = 0.3 + 45 sin h klx.
    const double sh = std::sin(45 * kRadPerDeg);
    const double ext = 127.5e3 * (1 + 0.034 * std::cos(2 * std::numbers::pi * 170 / 365));
    const double expect = ext * std::exp(-0.80 / sh) * sh / (300 + 45e3 * sh);
    const SunSkyTarget p = daylight_model_target(SkyClass::PartlyCloudy, 45 * kRadPerDeg, 172);
    EXPECT_TRUE(p.correct);
    EXPECT_NEAR(p.ratio, expect, 1e-9 * expect);
    EXPECT_LT(p.ratio, daylight_model_target(SkyClass::Clear, 45 * kRadPerDeg, 172).ratio);
    EXPECT_FALSE(daylight_model_target(SkyClass::Overcast, 45 * kRadPerDeg, 172).correct);
    EXPECT_FALSE(daylight_model_target(SkyClass::Clear, -1 * kRadPerDeg, 172).correct);
    const SunSkyTarget m = measured_target(80000, 20000, 30 * kRadPerDeg);
    EXPECT_NEAR(m.ratio, 2.0, 1e-12);
}

TEST(SunRatio, Parses) {
    auto f = parse_sun_ratio("fixed:4");
    ASSERT_TRUE(f);
    EXPECT_EQ(f->mode, SunRatioMode::Fixed);
    EXPECT_EQ(f->fixed_ratio, 4);
    auto m = parse_sun_ratio("measured:85000,18000");
    ASSERT_TRUE(m);
    EXPECT_EQ(m->direct_normal, 85000);
    EXPECT_EQ(m->diffuse_horizontal, 18000);
    EXPECT_EQ(parse_sun_ratio("model")->mode, SunRatioMode::Model);
    EXPECT_EQ(parse_sun_ratio("none")->mode, SunRatioMode::None);
    for (const char* bad : {"", "fixed:", "fixed:-1", "fixed:0", "fixed:4x", "measured:1", "measured:1,", "measured:,2",
                            "measured:1,-2", "modelx", "Fixed:4"}) {
        auto r = parse_sun_ratio(bad);
        EXPECT_FALSE(r) << bad;
        if (!r) {
            EXPECT_NE(r.error().message.find("sun ratio"), std::string::npos);
        }
    }
}

// A clear sky whose levels follow the IES clear-day model, so the true E_sun : E_sky is the
// model's ratio (CieSkyOptions::ies_levels: the zenith luminance makes the sky's E_h the model's
// E_sky).
CieSkyImage model_clear_sky(double elevation_deg, int width) {
    CieSkyOptions o;
    o.type = 12;
    o.sun_elevation_rad = elevation_deg * kRadPerDeg;
    o.sun_azimuth_rad = 200 * kRadPerDeg;
    o.width = width;
    o.ground_albedo = 0.2;
    o.ies_levels = true;
    auto s = make_cie_sky(o);
    EXPECT_TRUE(s) << s.error().to_string();
    return std::move(*s);
}

// The saturation level at which the clipped sun's E_sun : E_sky becomes `ratio`.
float level_for_ratio(const HdrImage& img, double ratio) {
    auto level = saturation_level_for_ratio(img, ratio);
    EXPECT_TRUE(level) << level.error().to_string();
    return level ? *level : 0.0f;
}

// Irradiance (luminance) at point `p` of the ground plane (normal +z) from the map and the
// lights, with a sphere of radius 1 standing on the plane at the origin as the only occluder:
// the exact pixel quadrature of what the renderer's shadow catcher estimates.
double ground_irradiance(const HdrImage& map, const std::vector<BrightSource>& lights, const Vec3d& p) {
    const Vec3d c{0, 0, 1};
    auto visible = [&](const Vec3d& w) {
        const Vec3d pc = c - p;
        const double t = dot(w, pc);
        return !(t > 0 && length_squared(pc) - t * t < 1.0);
    };
    double e = 0;
    for (int y = 0; y < map.height / 2; ++y) {
        const double dw = equirect_pixel_solid_angle(y, map.width, map.height);
        for (int x = 0; x < map.width; ++x) {
            const Vec3d w = equirect_direction((x + 0.5) / map.width, (y + 0.5) / map.height);
            if (w.z <= 0 || !visible(w)) continue;
            const double Y = 0.2126 * map.at(x, y, 0) + 0.7152 * map.at(x, y, 1) + 0.0722 * map.at(x, y, 2);
            e += Y * w.z * dw;
        }
    }
    for (const BrightSource& l : lights)
        if (l.direction.z > 0 && visible(l.direction)) e += l.irradiance_y * l.direction.z;
    return e;
}

// Shadow contrast under the sphere: irradiance at the centre of its sun shadow over that of a
// point 6 m away on the sunny side.
double shadow_contrast(const HdrImage& map, const std::vector<BrightSource>& lights, const Vec3d& sun) {
    const Vec3d c{0, 0, 1};
    const Vec3d shadow = c - sun * (c.z / sun.z);
    const Vec3d lit = normalize(Vec3d{sun.x, sun.y, 0}) * 6.0;
    return ground_irradiance(map, lights, shadow) / ground_irradiance(map, lights, lit);
}

struct ClipCase {
    double elevation_deg;
    double clipped_ratio;
    int width;
};

class ClippedSunRestored : public ::testing::TestWithParam<ClipCase> {};

TEST_P(ClippedSunRestored, ToTheModelRatioWithinTwoPercent) {
    const ClipCase c = GetParam();
    const CieSkyImage truth = model_clear_sky(c.elevation_deg, c.width);
    auto x_true = extract_bright_sources(truth.image);
    ASSERT_TRUE(x_true);
    ASSERT_EQ(x_true->sources.size(), 1u);
    const double true_e = x_true->sources[0].irradiance_y;
    const float level = level_for_ratio(truth.image, c.clipped_ratio);
    const HdrImage clipped = saturate_channels(truth.image, level);
    auto x = extract_bright_sources(clipped);
    ASSERT_TRUE(x);
    ASSERT_EQ(x->sources.size(), 1u);
    const double found = extracted_sun_ratio(*x);
    SunCorrectionOptions o;  // model
    auto r = correct_sun(*x, SkyClass::Clear, o);
    ASSERT_TRUE(r) << r.error().to_string();
    const SunSkyTarget model = daylight_model_target(SkyClass::Clear, c.elevation_deg * kRadPerDeg, 172);
    const double restored = extracted_sun_ratio(*x);
    std::printf("h %4.1f° %dx%d, saturation %.4g: found %.3f (asked %.2f), model %.3f, factor %.2f, restored %.4f, "
                "sun E vs unclipped %+.3f%%\n",
                c.elevation_deg, truth.image.width, truth.image.height, double(level), found, c.clipped_ratio, model.ratio,
                r->factor, restored, 100 * (x->sources[0].irradiance_y / true_e - 1));
    EXPECT_NEAR(found, c.clipped_ratio, 0.02 * c.clipped_ratio);
    EXPECT_TRUE(r->applied);
    EXPECT_NEAR(restored / model.ratio, 1, 0.02);
    // The restored sun is the unclipped sky's sun: the clipped sky's E_sky is the true one.
    EXPECT_NEAR(x->sources[0].irradiance_y / true_e, 1, 0.02);
    EXPECT_NEAR(truth.sun_horizontal_lux / truth.sky_horizontal_lux / model.ratio, 1, 0.02);
    // A sphere on a plane: the same shadow contrast as under the unclipped sky.
    if (c.width <= 1024) {
        auto x_clip = extract_bright_sources(clipped);
        ASSERT_TRUE(x_clip);
        const double c_true = shadow_contrast(truth.image, {}, truth.sun_dir);
        const double c_clipped = shadow_contrast(clipped, {}, truth.sun_dir);
        const double c_restored = shadow_contrast(x->clipped, x->sources, truth.sun_dir);
        std::printf("  shadow contrast: unclipped %.4f, clipped %.4f, restored %.4f (%+.3f%%)\n", c_true, c_clipped,
                    c_restored, 100 * (c_restored / c_true - 1));
        EXPECT_NEAR(c_restored / c_true, 1, 0.02);
        EXPECT_GT(c_clipped / c_true, 1.1);  // the clipped sky's shadow is visibly too weak
    }
}

std::string clip_case_name(const ::testing::TestParamInfo<ClipCase>& i) {
    return "h" + std::to_string(int(i.param.elevation_deg)) + "_r" + std::to_string(int(i.param.clipped_ratio * 10)) + "_w" +
           std::to_string(i.param.width);
}

INSTANTIATE_TEST_SUITE_P(PaperCases, ClippedSunRestored,
                         ::testing::Values(ClipCase{45, 1.0, 1024}, ClipCase{45, 0.2, 1024}, ClipCase{30, 1.0, 512},
                                           ClipCase{60, 0.2, 512}),
                         clip_case_name);
// A 2048×1024 map: 32 extractions of 2 M pixels for the bisection (label slow).
INSTANTIATE_TEST_SUITE_P(SlowLargeMap, ClippedSunRestored, ::testing::Values(ClipCase{20, 0.2, 2048}),
                         clip_case_name);

TEST(SunCorrection, OnlyUpwardNothingWithoutSunAndWarns) {
    const CieSkyImage truth = model_clear_sky(45, 512);
    auto x = extract_bright_sources(truth.image);
    ASSERT_TRUE(x);
    const double e0 = x->sources[0].irradiance_y;
    // The model ratio (4.68) is met already; a fixed 2 asks for less: nothing changes.
    SunCorrectionOptions o;
    o.ratio = *parse_sun_ratio("fixed:2");
    auto r = correct_sun(*x, SkyClass::Clear, o);
    ASSERT_TRUE(r);
    EXPECT_TRUE(r->has_sun);
    EXPECT_FALSE(r->applied);
    EXPECT_EQ(r->factor, 1);
    EXPECT_EQ(x->sources[0].irradiance_y, e0);
    // Overcast class under model: no correction.
    o.ratio = *parse_sun_ratio("model");
    auto ov = correct_sun(*x, SkyClass::Overcast, o);
    ASSERT_TRUE(ov);
    EXPECT_FALSE(ov->applied);
    // A fixed 500 is a boost of ~100×: applied, with a warning.
    o.ratio = *parse_sun_ratio("fixed:500");
    auto w = correct_sun(*x, SkyClass::Clear, o);
    ASSERT_TRUE(w);
    EXPECT_TRUE(w->applied);
    EXPECT_TRUE(w->warned);
    EXPECT_NEAR(extracted_sun_ratio(*x), 500, 500 * 1e-9);
    // No sun: nothing.
    ExtractionResult empty;
    empty.clipped = truth.image;
    auto n = correct_sun(empty, SkyClass::Clear, o);
    ASSERT_TRUE(n);
    EXPECT_FALSE(n->has_sun);
    EXPECT_FALSE(n->applied);
    o.day_of_year = 0;
    EXPECT_FALSE(correct_sun(*x, SkyClass::Clear, o));
}

TEST(SunCorrection, MeasuredRatio) {
    const CieSkyImage truth = model_clear_sky(30, 512);
    auto x = extract_bright_sources(saturate_channels(truth.image, level_for_ratio(truth.image, 1.0)));
    ASSERT_TRUE(x);
    SunCorrectionOptions o;
    o.ratio = *parse_sun_ratio("measured:90000,15000");
    auto r = correct_sun(*x, std::nullopt, o);
    ASSERT_TRUE(r);
    EXPECT_TRUE(r->applied);
    // The clipped sun's centroid is within 0.1° of 30°; the target uses the found elevation.
    EXPECT_NEAR(r->target_ratio, 90000 * std::sin(r->sun_elevation_deg * kRadPerDeg) / 15000, 1e-9);
    EXPECT_NEAR(r->target_ratio, 3.0, 0.01);
    EXPECT_NEAR(extracted_sun_ratio(*x), r->target_ratio, 1e-9);
}

}  // namespace
}  // namespace brdfkit
