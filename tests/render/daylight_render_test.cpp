// Daylight renders at thumbnail size (the full-size study is bench/daylight_bench.cpp, results
// in docs/daylight.md): a layered-paint sphere standing on a grey plane, rendered through the
// scene file path (environment.extract_sources) so that extraction and correction are the ones
// `brdfkit render` runs.
//  - Under syferfontein, extracting the sun leaves the image's expectation alone (the lights
//    carry exactly what was clipped) and, for a matte sphere, lowers the variance at equal spp.
//  - Under a generated clear sky whose sun was clipped to 1:5, the HDRI alone and extraction
//    alone render far too dark a scene; the model correction brings the render to the
//    unclipped sky's.
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/scene.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/sun_correction.h>
#include <brdfkit/daylight/sun_extraction.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/render_scene.h>

#include "daylight/cie_sky_fixture.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <string>

namespace brdfkit {
namespace {


// The sphere scene of scenes/daylight_sphere.json at 64×36 px. `environment` is the JSON object.
std::string sphere_scene(const std::string& environment, const std::string& paint) {
    return R"({"camera": {"position": [-1.5, -8.5, 2.6], "target": [-1.6, 1.2, 0.5], "up": [0, 0, 1],
                          "hfov_deg": 50, "resolution": [64, 36]},
               "materials": {"paint": )" + paint + R"(,
                             "ground": {"type": "lambert", "albedo": 0.2}},
               "objects": [{"type": "sphere", "center": [0, 0, 1], "radius": 1, "material": "paint", "resolution": 48},
                           {"type": "plane", "center": [0, 0, 0], "size": [60, 60], "material": "ground"}],
               "environment": )" +
           environment + R"(, "render": {"max_depth": 4}})";
}

constexpr const char* kPearl = R"({"type": "analytic", "preset": "pearl-colorshift"})";
constexpr const char* kMatte = R"({"type": "lambert", "albedo": 0.5})";

RenderResult render_sphere(const std::string& environment, const std::filesystem::path& base, int spp, uint64_t seed,
                           std::vector<DirectionalLight>* lights = nullptr, const char* paint = kPearl) {
    auto d = parse_scene(sphere_scene(environment, paint), base, "daylight_test.json");
    EXPECT_TRUE(d) << d.error().to_string();
    auto s = build_render_scene(*d);
    EXPECT_TRUE(s) << s.error().to_string();
    if (lights) *lights = s->lights();
    RenderOptions o;
    o.spp = spp;
    o.seed = seed;
    o.threads = 1;
    o.max_depth = d->render.max_depth;
    o.keep_variance = true;
    auto r = render(*s, o);
    EXPECT_TRUE(r) << r.error().to_string();
    return std::move(*r);
}

double mean_luminance(const HdrImage& img) {
    double s = 0;
    for (size_t p = 0; p < img.pixel_count(); ++p)
        s += 0.2126 * img.pixels[3 * p] + 0.7152 * img.pixels[3 * p + 1] + 0.0722 * img.pixels[3 * p + 2];
    return s / double(img.pixel_count());
}

double relative_rmse(const HdrImage& a, const HdrImage& ref) {
    double s = 0, m = 0;
    for (size_t i = 0; i < ref.pixels.size(); ++i) {
        const double d = double(a.pixels[i]) - ref.pixels[i];
        s += d * d;
        m += ref.pixels[i];
    }
    return std::sqrt(s / double(ref.pixels.size())) / (m / double(ref.pixels.size()));
}

// Σ over pixels of the variance of each pixel's mean luminance, over the mean luminance²:
// the squared relative noise of the image.
double relative_variance(const RenderResult& r) {
    double v = 0;
    for (float x : r.luminance_variance) v += x;
    const double m = mean_luminance(r.image);
    return v / double(r.luminance_variance.size()) / (m * m);
}

TEST(DaylightRender, ExtractionKeepsTheImageAndLowersTheNoiseUnderSyferfontein) {
    const std::string hdri = std::string(BRDFKIT_SHARED_DATA_DIR) + "/hdri/syferfontein_18d_clear_1k.hdr";
    const std::string base = R"({"hdri": ")" + hdri + R"(")";
    for (const char* paint : {kMatte, kPearl}) {
        std::vector<DirectionalLight> lights;
        const RenderResult a = render_sphere(base + "}", ".", 64, 1, nullptr, paint);
        const RenderResult b = render_sphere(base + R"(, "extract_sources": true})", ".", 64, 2, &lights, paint);
        ASSERT_EQ(lights.size(), 1u);
        const double ma = mean_luminance(a.image), mb = mean_luminance(b.image);
        const double va = relative_variance(a), vb = relative_variance(b);
        // The standard error of the image mean, from the per-pixel variances (pixels independent).
        const double se = std::sqrt((va + vb) / double(a.image.pixel_count()));
        std::printf("%s: mean luminance HDRI only %.5g, extracted %.5g (%+.2f %%, se %.2f %%); relative variance per "
                    "pixel %.4g vs %.4g: %.2fx\n",
                    paint == kMatte ? "matte" : "pearl", ma, mb, 100 * (mb / ma - 1), 100 * se, va, vb, va / vb);
        // The lights carry exactly what was clipped: the same expectation.
        EXPECT_NEAR(mb / ma, 1.0, std::max(0.01, 4 * se));
        // A matte sphere: extraction lowers the per-pixel variance at equal spp (measured 1.50x;
        // the env sampler already puts most samples on the sun's pixels, so the gain is the
        // sun's Bernoulli share, not more). The pearl paint's noise is its sun highlights and
        // the caustics it throws on the ground, which get sharper when the 82-pixel sun region
        // becomes a 0.37° disc (measured 0.65x, docs/daylight.md): only printed.
        if (paint == kMatte) {
            EXPECT_GT(va / vb, 1.25);
        }
    }
}

// A clear sky whose levels follow the IES clear-day model, so the model correction restores its
// true sun (the construction of sun_correction_test's PaperCases; CieSkyOptions::ies_levels).
CieSkyImage model_clear_sky(double elevation_deg, double compass_azimuth_deg, int width) {
    CieSkyOptions o;
    o.type = 12;
    o.sun_elevation_rad = elevation_deg * kRadPerDeg;
    o.sun_azimuth_rad = compass_azimuth_deg * kRadPerDeg;
    o.width = width;
    o.ies_levels = true;
    auto s = make_cie_sky(o);
    EXPECT_TRUE(s) << s.error().to_string();
    return std::move(*s);
}

TEST(DaylightRender, CorrectionRestoresTheRenderOfAClippedSky) {
    test::TempDir dir;
    const CieSkyImage truth = model_clear_sky(30, 125.87, 512);
    // Clip every channel at the level that leaves E_sun : E_sky = 1:5.
    auto level = saturation_level_for_ratio(truth.image, 0.2);
    ASSERT_TRUE(level) << level.error().to_string();
    ExrWriteOptions exact;
    exact.pixel_type = ExrPixelType::Float;
    ASSERT_TRUE(write_exr(truth.image, dir / "truth.exr", exact));
    ASSERT_TRUE(write_exr(saturate_channels(truth.image, *level), dir / "clipped.exr", exact));

    const RenderResult t = render_sphere(R"({"hdri": "truth.exr", "extract_sources": true})", dir.path(), 64, 1);
    const RenderResult a = render_sphere(R"({"hdri": "clipped.exr"})", dir.path(), 64, 2);
    const RenderResult b = render_sphere(R"({"hdri": "clipped.exr", "extract_sources": true})", dir.path(), 64, 3);
    const RenderResult c =
        render_sphere(R"({"hdri": "clipped.exr", "extract_sources": {"sun_ratio": "model"}})", dir.path(), 64, 4);
    const double ea = relative_rmse(a.image, t.image), eb = relative_rmse(b.image, t.image),
                 ec = relative_rmse(c.image, t.image);
    const double mt = mean_luminance(t.image);
    std::printf("relative RMSE against the unclipped sky: HDRI only %.4f, extraction %.4f, corrected %.4f; mean "
                "luminance / truth: %.4f, %.4f, %.4f\n",
                ea, eb, ec, mean_luminance(a.image) / mt, mean_luminance(b.image) / mt, mean_luminance(c.image) / mt);
    // Measured 0.764, 0.763, 0.045; means 0.459, 0.459, 0.998 of the truth's.
    EXPECT_GT(ea, 0.4);
    EXPECT_GT(eb, 0.4);
    EXPECT_LT(ec, 0.25 * eb);
    EXPECT_NEAR(mean_luminance(c.image) / mt, 1.0, 0.03);
}

// A scene that asks for extraction: the renderer's lights are the extracted sun, turned and
// scaled with the map, and the map it renders with is the clipped one.
TEST(DaylightScene, EnvironmentGetsTheExtractedSunAsALight) {
    test::TempDir dir;
    const CieSkyImage s = test::cie_sky(12, 35, 120, 512);
    ASSERT_TRUE(write_exr(s.image, dir / "sky.exr", {ExrPixelType::Float}));
    const std::string text = R"({"materials": {"w": {"type": "lambert"}},
        "objects": [{"type": "sphere", "material": "w"}],
        "environment": {"hdri": "sky.exr", "rotation_deg": 90, "scale": 2, "extract_sources": true}})";
    auto desc = parse_scene(text, dir.path(), "scene.json");
    ASSERT_TRUE(desc) << desc.error().to_string();
    auto scene = build_render_scene(*desc);
    ASSERT_TRUE(scene) << scene.error().to_string();
    ASSERT_EQ(scene->lights().size(), 1u);
    auto x = extract_bright_sources(s.image);
    ASSERT_TRUE(x);
    const Vec3d d = x->sources[0].direction;
    const Vec3d turned{-d.y, d.x, d.z};  // +90° about z
    const DirectionalLight& l = scene->lights()[0];
    EXPECT_LT(angle_between(l.direction(), turned) / kRadPerDeg, 1e-9);
    EXPECT_NEAR(l.irradiance().g, 2 * x->sources[0].irradiance.g, 1e-9 * l.irradiance().g);
    // The map seen along the sun's world direction is the clipped fill, not the sun.
    const double seen = rec709_luminance(scene->environment().eval(turned));
    EXPECT_LT(seen, 2 * 10 * rec709_luminance(x->sources[0].fill));
    EXPECT_GT(x->sources[0].peak_y_value, 1000 * rec709_luminance(x->sources[0].fill));
}

}  // namespace
}  // namespace brdfkit
