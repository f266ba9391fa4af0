#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/mesh.h>
#include <brdfkit/render/render_scene.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace brdfkit {
namespace {


std::string hdri_path(const std::string& name) { return std::string(BRDFKIT_SHARED_DATA_DIR) + "/hdri/" + name; }

RenderScene scene_with(Environment env, const PinholeCamera& cam, bool catcher, bool sphere,
                       std::vector<DirectionalLight> lights = {}) {
    auto s = RenderScene::create();
    EXPECT_TRUE(s.has_value());
    if (sphere) {
        const int m = s->add_material(make_lambert_material({0.8, 0.8, 0.8}));
        TriangleMesh mesh = make_sphere(0.5, 256);
        transform_mesh(mesh, {1, 1, 1}, {0, 0, 0}, {0, 0, 1.5});
        EXPECT_TRUE(s->add_mesh(std::move(mesh), m).has_value());
    }
    s->set_environment(std::move(env));
    for (const auto& l : lights) s->add_light(l);
    if (catcher) s->set_shadow_catcher(ShadowCatcher{0, 40});
    s->set_camera(cam);
    EXPECT_TRUE(s->commit().has_value());
    return std::move(*s);
}

TEST(ShadowCatcher, IntersectsOnlyItsSquareFromEitherSide) {
    const ShadowCatcher c{0.5, 4};
    double t = 0;
    EXPECT_TRUE(c.intersect({0, 0, 2}, {0, 0, -1}, 1e9, t));
    EXPECT_DOUBLE_EQ(t, 1.5);
    EXPECT_FALSE(c.intersect({0, 0, 2}, {0, 0, -1}, 1.0, t));          // an object is nearer
    EXPECT_FALSE(c.intersect({3, 0, 2}, {0, 0, -1}, 1e9, t));          // outside the square
    EXPECT_FALSE(c.intersect({0, 0, 2}, {1, 0, 0}, 1e9, t));           // parallel
    EXPECT_FALSE(c.intersect({0, 0, 2}, {0, 0, 1}, 1e9, t));           // pointing away
    EXPECT_TRUE(c.intersect({0, 0, -1}, {0, 0, 1}, 1e9, t));           // from below, too
}

TEST(ShadowCatcher, WithNoObjectItRendersExactlyTheBackground) {
    auto img = read_hdr_image(hdri_path("syferfontein_18d_clear_1k.hdr"));
    ASSERT_TRUE(img.has_value());
    auto env = Environment::from_image(*img, 0.3, 1);
    ASSERT_TRUE(env.has_value());
    // Looking down across the catcher and up over the horizon: both halves must be untouched.
    const PinholeCamera cam({0, -6, 1.5}, {0, 0, 0.5}, {0, 0, 1}, 0.9, 64, 48);
    RenderOptions o;
    o.spp = 4;
    o.threads = 2;
    auto plain = render(scene_with(*env, cam, false, false), o);
    auto caught = render(scene_with(*env, cam, true, false), o);
    ASSERT_TRUE(plain.has_value() && caught.has_value());
    EXPECT_EQ(plain->image.pixels, caught->image.pixels);
    ASSERT_EQ(caught->shadow_factor.width, 64);
    int on_catcher = 0;
    for (size_t i = 0; i < caught->catcher_coverage.size(); ++i) {
        on_catcher += caught->catcher_coverage[i] > 0;
        for (int c = 0; c < 3; ++c) EXPECT_EQ(caught->shadow_factor.pixels[3 * i + size_t(c)], 1.0f);
    }
    EXPECT_GT(on_catcher, 64 * 10);  // the lower part of the frame sees the catcher
    EXPECT_LT(on_catcher, 64 * 48);
}

// A sphere (r = 0.5 at height 1.5) under a delta sun at 60° elevation and a uniform sky of
// radiance 1. At the ground point on the line from the sun through the sphere's centre (the
// umbra) the sun is blocked and the sphere hides a cap of the sky of half-angle α = asin(r/d),
// its axis β = 30° from the zenith: projected solid angle π sin²α cos β (exact while the cap is
// above the horizon). So S = (π − π sin²α cos β) / (π + E⊥ sin 60°).
TEST(ShadowCatcher, UmbraShowsTheVisibleSkyFraction) {
    const double elevation = 60 * kPi / 180, e_perp = 10;
    const Vec3d sun{std::cos(elevation), 0, std::sin(elevation)};
    const Vec3d centre{0, 0, 1.5};
    const double d = centre.z / sun.z;
    const Vec3d umbra = centre - sun * d;
    const double sin2a = 0.25 / (d * d), cos_b = std::cos(kPi / 2 - elevation);
    const double expected = (kPi - kPi * sin2a * cos_b) / (kPi + e_perp * sun.z);

    // A narrow camera low beside the sphere, aimed at the umbra point (±3 cm around it).
    const PinholeCamera cam(umbra + Vec3d{0, -3, 0.3}, umbra, {0, 0, 1}, 1.0 * kPi / 180, 32, 32);
    RenderOptions o;
    o.spp = 256;
    o.threads = 2;
    const RenderScene s = scene_with(Environment::uniform({1, 1, 1}), cam, true, true,
                                     {DirectionalLight(sun, {e_perp, e_perp, e_perp}, 0)});
    auto r = render(s, o);
    ASSERT_TRUE(r.has_value());
    double sum = 0, composite = 0;
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) {
            sum += r->shadow_factor.at(x, y, 1);
            composite += r->image.at(x, y, 1);
        }
    const double mean = sum / 1024;
    std::printf("umbra shadow factor %.5f, expected %.5f (E_sky,visible / (E_sky + E_sun)); error %.3f %%\n", mean,
                expected, 100 * (mean / expected - 1));
    EXPECT_NEAR(mean / expected, 1.0, 0.01);
    // The composite is the background (the uniform sky below the horizon: radiance 1) × S.
    EXPECT_NEAR(composite / 1024 / expected, 1.0, 0.01);
}

TEST(ShadowCatcher, BackplateIsTheBackgroundThroughItsCamera) {
    // A linear gradient: its bilinear lookup is exact, so a pixel's mean over its jittered
    // samples is the plate's value at the mean sample position — the pixel centre within
    // 0.29/sqrt(spp) pixel. The render must reproduce the plate (× scale) wherever nothing is
    // in front (here: everywhere; the catcher below shows it × 1). Half a pixel of
    // misregistration would be an error of 0.02.
    const int w = 48, h = 32;
    BackplateLayer plate;
    plate.image = HdrImage(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            plate.image.at(x, y, 0) = float(0.1 + 0.01 * x);
            plate.image.at(x, y, 1) = float(0.2 + 0.02 * y);
            plate.image.at(x, y, 2) = 0.5f;
        }
    plate.camera = ViewCamera{CameraOrientation::from_yaw_pitch_roll(90, -5, 2), 50, w, h};
    plate.scale = 2;
    const Vec3d position{0, 0, 1.6};
    const double vfov = 2 * std::atan(std::tan(25 * kPi / 180) * h / w);
    const PinholeCamera cam(position, position + plate.camera.orientation.forward, plate.camera.orientation.up, vfov, w, h);
    auto s = RenderScene::create();
    ASSERT_TRUE(s.has_value());
    s->set_environment(Environment::uniform({7, 7, 7}));
    s->set_shadow_catcher(ShadowCatcher{0, 40});
    s->set_backplate(plate);
    s->set_camera(cam);
    ASSERT_TRUE(s->commit().has_value());
    RenderOptions o;
    o.spp = 256;
    auto r = render(*s, o);
    ASSERT_TRUE(r.has_value());
    double worst = 0;
    // Inner pixels only: at the frame's edge a jittered sample can fall outside the plate.
    for (int y = 1; y < h - 1; ++y)
        for (int x = 1; x < w - 1; ++x)
            for (int c = 0; c < 3; ++c)
                worst = std::max(worst, std::abs(r->image.at(x, y, c) - 2.0 * plate.image.at(x, y, c)));
    EXPECT_LT(worst, 0.004);
}

}  // namespace
}  // namespace brdfkit
