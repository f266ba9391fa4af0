// HDRI analysis: the resolution rule, dynamic range with the 1 cd/m² floor, sun and E_sun:E_sky
// against the model on generated CIE skies (clear, clipped, overcast), the verdict, the JSON and
// text reports and the overlay; and what it finds on the shared real HDRIs.
#include <brdfkit/core/angles.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/hdri_analysis.h>

#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <numbers>
#include "cie_sky_fixture.h"

namespace brdfkit {
namespace {


CieSkyImage sky(int type, double elevation_deg, double azimuth_deg, int width) {
    return test::cie_sky(type, elevation_deg, azimuth_deg, width);
}

TEST(HdriAnalysis, ResolutionRule) {
    auto r = check_resolution(12000, ViewSpec{60, 45, 2000, 1500});
    ASSERT_TRUE(r);
    EXPECT_NEAR(r->needed_px_per_deg, 2000.0 / 60, 1e-12);
    EXPECT_EQ(r->needed_width, 12000);
    EXPECT_EQ(r->needed_height, 6000);
    EXPECT_TRUE(r->sufficient);
    EXPECT_FALSE(check_resolution(11999, ViewSpec{60, 45, 2000, 1500})->sufficient);
    // The tighter axis decides: 60x30 at 2000x1500 needs 50 px/° (vertical).
    EXPECT_EQ(check_resolution(1024, ViewSpec{60, 30, 2000, 1500})->needed_width, 18000);
    EXPECT_FALSE(check_resolution(1024, ViewSpec{0, 45, 2000, 1500}));
    EXPECT_FALSE(check_resolution(1024, ViewSpec{60, 200, 2000, 1500}));
    EXPECT_FALSE(check_resolution(1024, ViewSpec{60, 45, 0, 1500}));
}

TEST(HdriAnalysis, ClearSkyWithSun) {
    const CieSkyImage s = sky(12, 40, 160, 1024);
    HdriAnalysisOptions o;
    o.view = ViewSpec{60, 45, 2000, 1500};
    auto a = analyze_hdri(s.image, o);
    ASSERT_TRUE(a) << a.error().to_string();
    std::printf("%s", a->to_text().c_str());
    // Dynamic range as cie_sky.h computes it (same floor rule), pixels × 179 = cd/m².
    EXPECT_NEAR(a->dynamic_range / s.dynamic_range, 1, 1e-5);
    EXPECT_NEAR(a->max_cd_m2 / s.max_luminance_cd_m2, 1, 1e-5);
    ASSERT_TRUE(a->has_sun);
    EXPECT_NEAR(a->sun_elevation_deg, 40, 0.1);
    EXPECT_NEAR(a->e_sun_lux / s.sun_horizontal_lux, 1, 0.01);
    ASSERT_TRUE(a->sky) << a->sky_error;
    EXPECT_EQ(a->sky->sky_class, SkyClass::Clear);
    EXPECT_TRUE(a->model.correct);
    EXPECT_FALSE(a->sun_underestimated);
    EXPECT_FALSE(a->resolution->sufficient);
    EXPECT_NE(a->verdict.find("needs 12000x6000"), std::string::npos) << a->verdict;
    const nlohmann::json j = nlohmann::json::parse(a->to_json());
    EXPECT_EQ(j["sources"].size(), 1u);
    EXPECT_EQ(j["segments"].size(), 16u);
    EXPECT_TRUE(j["has_sun"].get<bool>());
    EXPECT_EQ(j["sky"]["class"], "clear");
    // The 179 rule: nits_scale 1 reads the same file 179× darker, the ratio unchanged.
    HdriAnalysisOptions one;
    one.nits_scale = 1;
    one.classify = false;
    auto b = analyze_hdri(s.image, one);
    ASSERT_TRUE(b);
    EXPECT_NEAR(b->max_cd_m2 * 179, a->max_cd_m2, 1e-9 * a->max_cd_m2);
    EXPECT_NEAR(b->found_ratio, a->found_ratio, 1e-12);
}

TEST(HdriAnalysis, ClippedSunIsUnderestimated) {
    CieSkyImage s = sky(12, 45, 100, 1024);
    // A camera-like saturation: every channel at most 100× the zenith's value.
    const float level = 100 * s.image.at(0, 0, 1);
    for (float& v : s.image.pixels) v = std::min(v, level);
    auto a = analyze_hdri(s.image);
    ASSERT_TRUE(a);
    std::printf("clipped: found %.3f, model %.3f, dynamic range %.3g -> %s\n", a->found_ratio, a->model.ratio,
                a->dynamic_range, a->verdict.c_str());
    ASSERT_TRUE(a->has_sun);
    EXPECT_TRUE(a->sun_underestimated);
    EXPECT_FALSE(a->fit_for_sunlight);
    EXPECT_TRUE(a->fit_after_correction);
    EXPECT_NE(a->verdict.find("after sun correction"), std::string::npos);
}

TEST(HdriAnalysis, OvercastSkyHasNoSun) {
    const CieSkyImage s = sky(1, 40, 100, 512);
    auto a = analyze_hdri(s.image);
    ASSERT_TRUE(a);
    EXPECT_FALSE(a->has_sun);
    EXPECT_FALSE(a->fit_after_correction);
    ASSERT_TRUE(a->sky) << a->sky_error;
    EXPECT_EQ(a->sky->sky_class, SkyClass::Overcast);
    EXPECT_NE(a->verdict.find("not fit"), std::string::npos);
}

TEST(HdriAnalysis, FloorAndBadInput) {
    HdrImage img(64, 32);
    for (float& v : img.pixels) v = 0.001f;  // 0.18 cd/m²: below the floor everywhere
    auto a = analyze_hdri(img);
    ASSERT_TRUE(a);
    EXPECT_EQ(a->dynamic_range, 1);
    EXPECT_FALSE(a->has_sun);
    HdriAnalysisOptions o;
    o.nits_scale = 0;
    EXPECT_FALSE(analyze_hdri(img, o));
    o = {};
    o.day_of_year = 367;
    EXPECT_FALSE(analyze_hdri(img, o));
    img.at(1, 1, 0) = std::nanf("");
    auto bad = analyze_hdri(img);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::InvalidArgument);
}

TEST(HdriAnalysis, SharedHdrisAndOverlay) {
    test::TempDir dir;
    struct Expect {
        const char* file;
        bool sun;
    };
    for (const Expect& e : {Expect{"syferfontein_18d_clear_1k.hdr", true}, Expect{"immenstadter_horn_1k.hdr", true},
                            Expect{"venice_sunset_1k.hdr", true}, Expect{"potsdamer_platz_1k.hdr", false}}) {
        auto img = read_hdr_image(test::shared_data(std::string("hdri/") + e.file));
        ASSERT_TRUE(img) << img.error().to_string();
        ExtractionResult x;
        auto a = analyze_hdri(*img, {}, &x);
        ASSERT_TRUE(a) << a.error().to_string();
        std::printf("---- %s (%.2f s)\n%s", e.file, a->seconds, a->to_text().c_str());
        EXPECT_EQ(a->has_sun, e.sun) << e.file;
        const auto png = dir / (std::string(e.file) + ".png");
        ASSERT_TRUE(write_analysis_overlay(*img, *a, png, 512));
        EXPECT_EQ(test::read_bytes(png).substr(1, 3), "PNG");
    }
}

}  // namespace
}  // namespace brdfkit
