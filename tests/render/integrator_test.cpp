// Path tracer checks with known answers: white furnace, a Lambert sphere under a directional
// light, a Lambert plane under a smooth sky, MIS against each strategy alone, determinism
// across thread counts, a tabulated paint against the analytic one, a sun 10^6 × the sky, and
// the energy of a near-delta clearcoat highlight of the sun's disc.
//
// Tolerances are k standard errors of the estimate, from the per-pixel variances the renderer
// returns (keep_variance), plus stated model errors (tessellation, table interpolation).
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/frame.h>
#include <brdfkit/data_formats/brdf_source.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/mesh.h>
#include <brdfkit/render/render_scene.h>
#include <brdfkit/render/rng.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace brdfkit {
namespace {


double lum(const HdrImage& img, int x, int y) {
    return 0.2126 * img.at(x, y, 0) + 0.7152 * img.at(x, y, 1) + 0.0722 * img.at(x, y, 2);
}

RenderScene make_scene(std::vector<std::pair<TriangleMesh, std::shared_ptr<const Material>>> objects, Environment env,
                       const PinholeCamera& cam, std::vector<DirectionalLight> lights = {}) {
    auto s = RenderScene::create();
    EXPECT_TRUE(s);
    for (auto& [mesh, mat] : objects) {
        const int m = s->add_material(mat);
        EXPECT_TRUE(s->add_mesh(std::move(mesh), m));
    }
    s->set_environment(std::move(env));
    for (const DirectionalLight& l : lights) s->add_light(l);
    s->set_camera(cam);
    EXPECT_TRUE(s->commit());
    return std::move(*s);
}

RenderResult render_ok(const RenderScene& s, RenderOptions o) {
    auto r = render(s, o);
    EXPECT_TRUE(r) << r.error().to_string();
    return std::move(*r);
}

TriangleMesh translated(TriangleMesh m, const Vec3d& t) {
    transform_mesh(m, {1, 1, 1}, {0, 0, 0}, t);
    return m;
}

// A smooth sky: L(θ) = 1 + 3 cos²θ above the horizon (bluish), 0.3 below, plus a broad bright
// blob — enough structure for importance sampling to matter, smooth enough for BRDF sampling.
HdrImage smooth_sky(int w, int h, double blob = 20) {
    HdrImage img(w, h, 3);
    const Vec3d blob_dir = direction_from_elevation_azimuth(0.5, -0.6);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const Vec3d d = equirect_direction((x + 0.5) / w, (y + 0.5) / h);
            double L = d.z > 0 ? 1 + 3 * d.z * d.z : 0.3;
            L += blob * std::exp(-std::pow(angle_between(d, blob_dir) / 0.25, 2));
            img.at(x, y, 0) = float(0.8 * L);
            img.at(x, y, 1) = float(0.9 * L);
            img.at(x, y, 2) = float(L);
        }
    return img;
}

TEST(Integrator, WhiteFurnaceSphereAndTorus) {
    // A white (albedo 1) Lambert object under a uniform environment of radiance 1 reflects
    // exactly 1 everywhere — for the torus only with every interreflection, which also tests
    // that spawned rays never hit their own surface.
    for (int shape = 0; shape < 2; ++shape) {
        TriangleMesh mesh = shape == 0 ? make_sphere(1.0, 128) : make_torus(1.0, 0.45, 128);
        const PinholeCamera cam({0, -4, 1.5}, {0, 0, 0}, {0, 0, 1}, 0.7, 32, 32);
        RenderScene s = make_scene({{std::move(mesh), make_lambert_material({1, 1, 1})}}, Environment::uniform({1, 1, 1}), cam);
        RenderOptions o;
        o.spp = 64;
        o.max_depth = 200;
        o.keep_variance = true;
        const RenderResult r = render_ok(s, o);
        double sum = 0, var = 0;
        for (int y = 0; y < 32; ++y)
            for (int x = 0; x < 32; ++x) {
                sum += lum(r.image, x, y);
                var += r.luminance_variance[size_t(y) * 32 + size_t(x)];
            }
        const double mean = sum / 1024, se = std::sqrt(var) / 1024;
        std::printf("[ white furnace %s ] mean %.5f, standard error %.5f\n", shape == 0 ? "sphere" : "torus", mean, se);
        EXPECT_NEAR(mean, 1.0, 0.005);
        EXPECT_NEAR(mean, 1.0, 5 * se + 2e-4);
    }
}

TEST(Integrator, LambertSphereUnderADirectionalLightMatchesTheAnalyticRadiance) {
    const Vec3d l = normalize(Vec3d{0.6, -0.5, 0.62});
    const double E = 3.0, albedo = 0.7;
    const PinholeCamera cam({0, -5, 0}, {0, 0, 0}, {0, 0, 1}, 0.5, 48, 48);
    RenderScene s = make_scene({{make_sphere(1.0, 384), make_lambert_material({albedo, albedo, albedo})}}, Environment(), cam,
                               {DirectionalLight(l, {E, E, E}, 0)});
    RenderOptions o;
    o.spp = 64;
    o.keep_variance = true;
    const RenderResult r = render_ok(s, o);
    // Reference: the pixel average of ρ/π · E · max(0, n·l) over an 8×8 grid of rays against the
    // exact sphere; pixels that touch the silhouette or the terminator are skipped. The render's
    // only noise is the pixel jitter (the light is a delta, NEE is exact), so each pixel must be
    // within 5 standard errors of its mean plus 0.2 % of the peak for the tessellation.
    const double peak = albedo / kPi * E;
    double worst_z = 0, worst_abs = 0;
    int compared = 0;
    for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 48; ++x) {
            double acc = 0;
            bool all_hit = true, all_lit = true, none_lit = true;
            for (int a = 0; a < 8; ++a)
                for (int b = 0; b < 8; ++b) {
                    const Vec3d d = cam.direction(x + (a + 0.5) / 8, y + (b + 0.5) / 8);
                    const Vec3d o0 = cam.position();
                    const double bq = dot(o0, d), c = dot(o0, o0) - 1, disc = bq * bq - c;
                    if (disc <= 0) {
                        all_hit = false;
                        continue;
                    }
                    const Vec3d p = o0 + d * (-bq - std::sqrt(disc));
                    const double cos_l = dot(p, l);
                    all_lit = all_lit && cos_l > 0.02;
                    none_lit = none_lit && cos_l <= 0;
                    acc += peak * std::max(0.0, cos_l);
                }
            if (!all_hit || !(all_lit || none_lit)) continue;
            const double ref = acc / 64;
            const double got = lum(r.image, x, y);  // grey: every channel equal
            const double se = std::sqrt(r.luminance_variance[size_t(y) * 48 + size_t(x)]);
            const double err = std::abs(got - ref);
            worst_abs = std::max(worst_abs, err / peak);
            worst_z = std::max(worst_z, err / (se + 1e-12));
            EXPECT_LT(err, 5 * se + 0.002 * peak) << "pixel " << x << "," << y << " got " << got << " want " << ref;
            ++compared;
        }
    std::printf("[ Lambert sphere, directional light ] %d pixels, worst error %.5f of the peak radiance, worst %.2f se\n",
                compared, worst_abs, worst_z);
    EXPECT_GT(compared, 800);
}

TEST(Integrator, LambertPlaneUnderASmoothSkyMatchesNumericalIntegration) {
    const int w = 128, h = 64;
    const HdrImage sky = smooth_sky(w, h);
    auto env = Environment::from_image(sky, 0.4, 1.0);
    ASSERT_TRUE(env);
    // Irradiance on a +z plane from the piecewise-constant map, exactly per pixel row:
    // ∫ cos θ dω over a pixel = (2π/W) · (sin²θ1 − sin²θ0)/2.
    double E[3] = {0, 0, 0};
    for (int y = 0; y < h / 2; ++y) {
        const double s0 = std::sin(kPi * y / h), s1 = std::sin(kPi * (y + 1) / h);
        const double wcos = (2 * kPi / w) * 0.5 * (s1 * s1 - s0 * s0);
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) E[c] += sky.at(x, y, c) * wcos;
    }
    const double albedo = 0.6;
    const PinholeCamera cam({0, -3, 2}, {0, 0, 0}, {0, 0, 1}, 0.4, 24, 24);
    RenderScene s = make_scene({{make_plane(200, 200), make_lambert_material({albedo, albedo, albedo})}}, std::move(*env), cam);
    for (LightStrategy strategy : {LightStrategy::Mis, LightStrategy::LightOnly, LightStrategy::BrdfOnly}) {
        RenderOptions o;
        o.spp = 64;
        o.strategy = strategy;
        o.keep_variance = true;
        const RenderResult r = render_ok(s, o);
        double sum = 0, var = 0;
        for (int y = 0; y < 24; ++y)
            for (int x = 0; x < 24; ++x) {
                sum += lum(r.image, x, y);
                var += r.luminance_variance[size_t(y) * 24 + size_t(x)];
            }
        const double n = 24 * 24, mean = sum / n, se = std::sqrt(var) / n;
        const double ref = albedo / kPi * (0.2126 * E[0] + 0.7152 * E[1] + 0.0722 * E[2]);
        std::printf("[ Lambert plane, smooth sky, %-10s ] mean %.5f, reference %.5f, rel. diff %+.5f, se %.5f\n",
                    to_string(strategy), mean, ref, mean / ref - 1, se / ref);
        EXPECT_NEAR(mean, ref, 5 * se + 1e-4 * ref) << to_string(strategy);
        if (strategy == LightStrategy::Mis) {
            EXPECT_NEAR(mean, ref, 0.005 * ref);
        }
    }
}

// Block means (4×4 pixels) of two renders agree within k standard errors.
void expect_same_within_noise(const RenderResult& a, const RenderResult& b, const std::string& label, double k = 4.5,
                              double model_rel = 0) {
    const int w = a.image.width, h = a.image.height, bs = 4;
    double worst = 0, chi2 = 0;
    int blocks = 0;
    for (int by = 0; by + bs <= h; by += bs)
        for (int bx = 0; bx + bs <= w; bx += bs) {
            double ma = 0, mb = 0, va = 0, vb = 0;
            for (int y = by; y < by + bs; ++y)
                for (int x = bx; x < bx + bs; ++x) {
                    ma += lum(a.image, x, y);
                    mb += lum(b.image, x, y);
                    va += a.luminance_variance[size_t(y) * size_t(w) + size_t(x)];
                    vb += b.luminance_variance[size_t(y) * size_t(w) + size_t(x)];
                }
            const double n = bs * bs;
            ma /= n, mb /= n, va /= n * n, vb /= n * n;
            const double model = model_rel * 0.5 * (ma + mb);
            const double z = (ma - mb) / std::sqrt(va + vb + model * model + 1e-30);
            if (std::abs(z) > 4) std::printf("  block %d %d: %.5f vs %.5f (se %.5f %.5f)\n", bx, by, ma, mb, std::sqrt(va), std::sqrt(vb));
            worst = std::max(worst, std::abs(z));
            chi2 += z * z;
            ++blocks;
        }
    std::printf("[ %-44s ] %d blocks, max |z| %.2f, mean z^2 %.2f\n", label.c_str(), blocks, worst, chi2 / blocks);
    EXPECT_LT(worst, k) << label;
    EXPECT_LT(chi2 / blocks, 2.0) << label;  // E[z²] = 1 when the two agree and the errors are right
}

TEST(Integrator, MisBrdfOnlyAndLightOnlyConvergeToTheSameImage) {
    auto env = Environment::from_image(smooth_sky(128, 64), 0.0, 1.0);
    ASSERT_TRUE(env);
    const PinholeCamera cam({0, -4, 1.6}, {0, 0, 0.5}, {0, 0, 1}, 0.55, 32, 32);
    std::vector<std::pair<TriangleMesh, std::shared_ptr<const Material>>> objects;
    objects.emplace_back(translated(make_sphere(0.6, 96), {0, 0, 0.6}),
                         make_analytic_material(std::make_shared<GgxBrdf>(GgxParams{0.15, 1.5, {1, 1, 1}})));
    objects.emplace_back(make_plane(20, 20), make_lambert_material({0.5, 0.5, 0.5}));
    // A disc light as well, large enough (radius 8°) that BRDF sampling alone finds it often:
    // per-pixel z-scores need every pixel to have many hits, or the sample variance itself
    // is wrong (rare-event estimates). The small-disc case is NeeAndBrdfSamplingAgreeOnADisc.
    RenderScene s = make_scene(std::move(objects), std::move(*env), cam,
                               {DirectionalLight(direction_from_elevation_azimuth(0.6, -2.0), {5, 5, 5}, 8 * kPi / 180)});
    RenderOptions o;
    o.spp = 256;
    o.keep_variance = true;
    o.seed = 11;
    const RenderResult mis = render_ok(s, o);
    o.strategy = LightStrategy::LightOnly;
    o.seed = 12;
    const RenderResult light = render_ok(s, o);
    o.strategy = LightStrategy::BrdfOnly;
    o.seed = 13;
    o.spp = 2048;
    const RenderResult brdf = render_ok(s, o);
    expect_same_within_noise(mis, light, "MIS vs light sampling only");
    expect_same_within_noise(mis, brdf, "MIS vs BRDF sampling only");
    expect_same_within_noise(light, brdf, "light only vs BRDF only");
}

TEST(Integrator, NeeAndBrdfSamplingAgreeOnADisc) {
    // One shading point, a 3° disc light, GGX α = 0.15: the light-sampling and the BRDF-sampling
    // estimators of the reflected radiance agree within 4 standard errors for several geometries.
    auto m = make_analytic_material(std::make_shared<GgxBrdf>(GgxParams{0.15, 1.5, {1, 1, 1}}));
    for (double tl : {0.3, 1.2})
        for (double to : {0.5, 1.45}) {
            DirectionalLight light(spherical_direction(tl, 3.0), {5, 5, 5}, 3 * kPi / 180);
            const Vec3d wo = spherical_direction(to, 0.0);
            Pcg32 rng(1, 2);
            double a = 0, a2 = 0, b = 0, b2 = 0;
            const int n = 400000;
            for (int i = 0; i < n; ++i) {
                const LightSample s = light.sample(rng.uniform(), rng.uniform());
                const double x = s.direction.z > 0 ? m->eval(s.direction, wo).r * s.direction.z * s.radiance.r / s.pdf : 0;
                a += x, a2 += x * x;
                auto bs = m->sample(wo, rng);
                const double y = bs ? bs->f.r * bs->wi.z / bs->pdf * light.eval(bs->wi).r : 0;
                b += y, b2 += y * y;
            }
            a /= n, b /= n;
            const double se = std::sqrt((a2 / n - a * a) / n + (b2 / n - b * b) / n);
            EXPECT_NEAR(a, b, 4 * se) << "light at " << tl << ", view at " << to;
        }
}

TEST(Integrator, StratifiedSamplesConvergeToTheSameImageWithLessNoise) {
    // PathSampler's Sobol' slots (RenderOptions::stratified, the default) against independent
    // PCG32 numbers on a Lambert sphere and ground under the smooth sky with a disc light:
    // the two agree within noise (no bias), and at equal spp the stratified render's RMS error
    // against a 2048-spp independent reference is clearly lower.
    auto env = Environment::from_image(smooth_sky(128, 64), 0.0, 1.0);
    ASSERT_TRUE(env);
    const PinholeCamera cam({0, -4, 1.6}, {0, 0, 0.5}, {0, 0, 1}, 0.55, 32, 32);
    std::vector<std::pair<TriangleMesh, std::shared_ptr<const Material>>> objects;
    objects.emplace_back(translated(make_sphere(0.6, 96), {0, 0, 0.6}), make_lambert_material({0.8, 0.8, 0.8}));
    objects.emplace_back(make_plane(20, 20), make_lambert_material({0.5, 0.5, 0.5}));
    RenderScene s = make_scene(std::move(objects), std::move(*env), cam,
                               {DirectionalLight(direction_from_elevation_azimuth(0.6, -2.0), {5, 5, 5}, 2 * kPi / 180)});
    RenderOptions o;
    o.keep_variance = true;
    o.stratified = false;
    o.spp = 2048;
    o.seed = 100;
    const RenderResult ref = render_ok(s, o);
    o.spp = 256;
    o.stratified = true;
    o.seed = 101;
    const RenderResult strat = render_ok(s, o);
    expect_same_within_noise(strat, ref, "stratified vs independent");
    auto rms = [&](const RenderResult& r) {
        double e = 0;
        for (int y = 0; y < 32; ++y)
            for (int x = 0; x < 32; ++x) e += std::pow(lum(r.image, x, y) - lum(ref.image, x, y), 2);
        return std::sqrt(e / (32 * 32));
    };
    for (int spp : {16, 64}) {
        o.spp = spp;
        double e[2];
        for (bool stratified : {false, true}) {
            o.stratified = stratified;
            o.seed = 200 + uint64_t(spp) + (stratified ? 1 : 0);
            e[stratified] = rms(render_ok(s, o));
        }
        std::printf("[ stratified vs independent, %3d spp ] RMSE %.5f vs %.5f (ratio %.3f)\n", spp, e[1], e[0], e[1] / e[0]);
        EXPECT_LT(e[1], 0.85 * e[0]) << spp << " spp";
    }
}

TEST(Integrator, SameImageForASeedAtAnyThreadCountAndTileSize) {
    auto env = Environment::from_image(smooth_sky(64, 32), 0.0, 1.0);
    ASSERT_TRUE(env);
    const PinholeCamera cam({0, -4, 1}, {0, 0, 0}, {0, 0, 1}, 0.6, 20, 13);
    RenderScene s = make_scene({{make_torus(1, 0.3, 64), make_lambert_material({0.8, 0.7, 0.6})}}, std::move(*env), cam);
    RenderOptions o;
    o.spp = 8;
    o.threads = 1;
    const RenderResult a = render_ok(s, o);
    o.threads = 2;
    o.tile_size = 7;
    const RenderResult b = render_ok(s, o);
    EXPECT_EQ(a.image.pixels, b.image.pixels);
    o.seed = 2;
    const RenderResult c = render_ok(s, o);
    EXPECT_NE(a.image.pixels, c.image.pixels);
    EXPECT_EQ(a.stats.spp, 8);
    EXPECT_GT(a.stats.rays, a.stats.camera_samples);
}

TEST(Integrator, TimeBudgetRendersForAboutThatLong) {
    const PinholeCamera cam({0, -4, 1}, {0, 0, 0}, {0, 0, 1}, 0.6, 16, 16);
    RenderScene s = make_scene({{make_sphere(1, 32), make_lambert_material({0.5, 0.5, 0.5})}}, Environment::uniform({1, 1, 1}), cam);
    RenderOptions o;
    o.time_budget_s = 0.3;
    const RenderResult r = render_ok(s, o);
    EXPECT_GE(r.stats.spp, 1);
    EXPECT_LT(r.stats.seconds, 1.5);
    // The image of a timed render equals a fixed-spp render with the same sample count.
    RenderOptions f;
    f.spp = r.stats.spp;
    EXPECT_EQ(render_ok(s, f).image.pixels, r.image.pixels);
}

TEST(Integrator, RejectsBadOptions) {
    const PinholeCamera cam({0, -4, 1}, {0, 0, 0}, {0, 0, 1}, 0.6, 4, 4);
    RenderScene s = make_scene({}, Environment::uniform({1, 1, 1}), cam);
    RenderOptions o;
    o.spp = 0;
    EXPECT_FALSE(render(s, o));
    o.spp = 1;
    o.max_depth = 0;
    EXPECT_FALSE(render(s, o));
    o.max_depth = 1;
    EXPECT_TRUE(render(s, o));  // an empty scene shows the environment
}

TEST(Integrator, SlowTableFromLayeredPaintRendersLikeTheAnalyticPaint) {
    auto preset = make_analytic_brdf("metallic-blue");
    ASSERT_TRUE(preset);
    std::shared_ptr<const AnalyticBrdf> paint(std::move(*preset));
    auto grid = parse_table_grid("accurate");
    auto table = tabulate_function([&](const Vec3d& wi, const Vec3d& wo) { return paint->eval(wi, wo); }, *grid);
    ASSERT_TRUE(table);
    // The table material evaluates through the table (its own interpolation) and samples it.
    class TableSource final : public BrdfSource {
      public:
        explicit TableSource(const BrdfTable& t) : t_(t) {}
        std::vector<std::string> band_names() const override { return {"r", "g", "b"}; }
        void eval(const Vec3d& wi, const Vec3d& wo, std::span<double> out) const override {
            float v[3];
            t_.eval(to_specular(wi, wo), std::span<float>(v, 3));
            for (int i = 0; i < 3; ++i) out[size_t(i)] = v[i];
        }
        std::string describe() const override { return t_.to_string(); }

      private:
        BrdfTable t_;
    };
    auto table_mat = make_table_material(std::make_shared<TableSource>(*table), *table);
    ASSERT_TRUE(table_mat) << table_mat.error().to_string();
    std::shared_ptr<const Material> tm(std::move(*table_mat));
    const PinholeCamera cam({0, -3.2, 0.8}, {0, 0, 0}, {0, 0, 1}, 0.65, 32, 32);
    RenderOptions o;
    o.spp = 256;
    o.keep_variance = true;
    RenderResult res[2];
    for (int k = 0; k < 2; ++k) {
        auto env = Environment::from_image(smooth_sky(128, 64, 8), 0.0, 1.0);
        ASSERT_TRUE(env);
        RenderScene s = make_scene({{make_sphere(1, 128), k == 0 ? make_analytic_material(paint) : tm}}, std::move(*env), cam);
        o.seed = 100 + uint64_t(k);
        res[k] = render_ok(s, o);
    }
    expect_same_within_noise(res[0], res[1], "accurate table vs analytic metallic-blue");
}

// RMSE of `img` against `ref` over the pixels in `mask`.
double rmse(const HdrImage& img, const HdrImage& ref, const std::vector<int>& mask) {
    double s = 0;
    for (int i : mask) {
        const int x = i % img.width, y = i / img.width;
        const double d = lum(img, x, y) - lum(ref, x, y);
        s += d * d;
    }
    return std::sqrt(s / double(mask.size()));
}

TEST(Integrator, SlowSunAMillionTimesTheSkyConverges) {
    // A 256×128 sky of radiance 1 with a 2×2-pixel sun of 1e6 (the sun's irradiance ~100× the
    // sky's at this elevation) on a glossy sphere (GGX α = 0.2) over a grey ground. Over the
    // highlight region the RMS error against an 8192-spp reference must fall as 1/sqrt(spp):
    // an estimator with fireflies (infinite or huge variance) shows a flatter, erratic curve.
    // Each sample count uses its own seed, so the errors of the four renders are independent.
    HdrImage sky(256, 128, 3);
    for (float& v : sky.pixels) v = 1;
    const int sx = 40, sy = 40;  // elevation ~ 33°
    for (int y = sy; y < sy + 2; ++y)
        for (int x = sx; x < sx + 2; ++x)
            for (int c = 0; c < 3; ++c) sky.at(x, y, c) = 1e6f;
    const Vec3d sun = equirect_direction((sx + 1.0) / 256, (sy + 1.0) / 128);
    // PinholeCamera on the sun's side, a little to the right, framing the sphere and its highlight.
    const Vec3d cam_pos = Vec3d{sun.x + 0.3 * sun.y, sun.y - 0.3 * sun.x, 0} * (3 / std::hypot(sun.x, sun.y)) + Vec3d{0, 0, 1.5};
    const PinholeCamera cam(cam_pos, {0, 0, 0.6}, {0, 0, 1}, 0.3, 32, 32);
    auto env = Environment::from_image(sky, 0.0, 1.0);
    ASSERT_TRUE(env);
    std::vector<std::pair<TriangleMesh, std::shared_ptr<const Material>>> objects;
    objects.emplace_back(translated(make_sphere(0.6, 96), {0, 0, 0.6}),
                         make_analytic_material(std::make_shared<GgxBrdf>(GgxParams{0.2, 1.5, {1, 1, 1}})));
    objects.emplace_back(make_plane(20, 20), make_lambert_material({0.4, 0.4, 0.4}));
    RenderScene s = make_scene(std::move(objects), std::move(*env), cam);
    RenderOptions o;
    o.seed = 999;
    o.spp = 8192;
    const RenderResult ref = render_ok(s, o);
    // Highlight region (the sunlit sphere and ground): pixels above 20× the sky's radiance.
    std::vector<int> mask;
    double peak = 0;
    for (int i = 0; i < 32 * 32; ++i) {
        const double v = lum(ref.image, i % 32, i / 32);
        peak = std::max(peak, v);
        if (v > 20) mask.push_back(i);
    }
    ASSERT_GE(mask.size(), 20u) << "the highlight must cover enough pixels for a stable RMSE";
    const int counts[5] = {16, 32, 64, 128, 256};
    double ax = 0, ay = 0, axx = 0, axy = 0;
    std::printf("[ sun 1e6 x sky ] %zu highlight pixels, peak %.4g; RMSE:", mask.size(), peak);
    for (int k = 0; k < 5; ++k) {
        o.seed = 1 + uint64_t(k);
        o.spp = counts[k];
        const double e = rmse(render_ok(s, o).image, ref.image, mask);
        std::printf(" %d spp %.4g;", counts[k], e);
        const double lx = std::log(double(counts[k])), ly = std::log(e);
        ax += lx, ay += ly, axx += lx * lx, axy += lx * ly;
    }
    const double slope = (5 * axy - ax * ay) / (5 * axx - ax * ax);
    std::printf(" slope %.3f\n", slope);
    // 1/sqrt(spp) is slope −0.5; with ≥ 20 pixels the RMSE of each render is known to ~15 %,
    // which moves the fitted slope by ~0.1; the reference's own noise flattens it by < 0.02.
    EXPECT_LT(slope, -0.35);
    EXPECT_GT(slope, -0.65);
}

TEST(Integrator, NarrowClearcoatHighlightOfTheSunCarriesTheRightEnergy) {
    // A GGX sphere (α = 0.005, η = 1.5) of radius R lit only by a 0.265°-radius sun of
    // irradiance E, seen by a far camera that frames the highlight. Its intensity (radiance
    // integrated over projected area) is close to E R² F(θd)/4 — a mirror sphere's R²/4 — with
    // θd half the angle between light and view; exactly, it is the integral over the frame of
    // the analytic radiance of the exact sphere, which the test computes by quadrature (8×8
    // points per pixel, 16 stratified directions over the disc) with the camera's own rays.
    const double R = 1, E = 1000, alpha = 0.005, eta = 1.5, r_sun = 0.265 * kPi / 180;
    const Vec3d l = direction_from_elevation_azimuth(0.5, 0.3);
    const Vec3d v = normalize(Vec3d{0.2, -1, 0.1});
    const Vec3d h = normalize(l + v);
    const double cos_d = dot(l, h);
    const Vec3d spot = h * R;  // highlight point
    const double dist = 100, half_width = 0.04;
    const int res = 48;
    const double vfov = 2 * std::atan(half_width / dist);
    const PinholeCamera cam(spot + v * dist, spot, {0, 0, 1}, vfov, res, res);
    const GgxParams gp{alpha, eta, {1, 1, 1}};
    RenderScene s = make_scene({{make_sphere(R, 1024), make_analytic_material(std::make_shared<GgxBrdf>(gp))}}, Environment(), cam,
                               {DirectionalLight(l, {E, E, E}, r_sun)});
    RenderOptions o;
    o.spp = 64;
    o.max_depth = 2;
    o.keep_variance = true;
    const RenderResult r = render_ok(s, o);
    const double pixel_side = 2 * dist * std::tan(vfov / 2) / res;  // at the spot's distance
    double sum = 0, var = 0;
    for (int y = 0; y < res; ++y)
        for (int x = 0; x < res; ++x) {
            sum += lum(r.image, x, y);
            var += r.luminance_variance[size_t(y) * res + size_t(x)];
        }
    const double intensity = sum * pixel_side * pixel_side, se = std::sqrt(var) * pixel_side * pixel_side;

    // Quadrature reference over the same frame.
    const GgxBrdf ggx(gp);
    const Framed lf = Framed::from_normal(l);
    std::vector<Vec3d> disc;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            const double rr = r_sun * std::sqrt((i + 0.5) / 4), ph = 2 * kPi * (j + 0.5) / 4;
            disc.push_back(normalize(lf.from_local({rr * std::cos(ph), rr * std::sin(ph), 1})));
        }
    const double L_sun = E / (kPi * std::sin(r_sun) * std::sin(r_sun));
    const double omega = 2 * kPi * (1 - std::cos(r_sun));
    double ref_sum = 0;
    const int q = 8;
    for (int y = 0; y < res * q; ++y)
        for (int x = 0; x < res * q; ++x) {
            const Vec3d d = cam.direction((x + 0.5) / q, (y + 0.5) / q);
            const Vec3d o0 = cam.position();
            const double bq = dot(o0, d), c = dot(o0, o0) - R * R, disc_b = bq * bq - c;
            if (disc_b <= 0) continue;
            const Vec3d n = normalize(o0 + d * (-bq - std::sqrt(disc_b)));
            const Framed nf = Framed::from_normal(n);
            const Vec3d wo = nf.to_local(-d);
            double Lx = 0;
            for (const Vec3d& li : disc) {
                const Vec3d wi = nf.to_local(li);
                if (wi.z > 0) Lx += ggx.eval(wi, wo).r * wi.z;
            }
            ref_sum += Lx / double(disc.size()) * L_sun * omega;
        }
    const double reference = ref_sum / (q * q) * pixel_side * pixel_side;
    const double mirror = E * R * R * fresnel_dielectric(cos_d, eta) / 4;
    std::printf("[ clearcoat highlight a=0.005, sun 0.265 deg ] intensity %.5g W/sr, quadrature %.5g (mirror-sphere limit %.5g), "
                "rel. diff %+.4f, se %.4f\n",
                intensity, reference, mirror, intensity / reference - 1, se / reference);
    // The frame holds most of the energy (GGX tails beyond ±0.04 rad carry ~(α/0.04)²).
    EXPECT_NEAR(reference, mirror, 0.03 * mirror);
    // Tessellation (1024 segments) and the orthographic footprint: 0.5 %; noise: 4 se.
    EXPECT_NEAR(intensity, reference, 4 * se + 0.005 * reference);
}

}  // namespace
}  // namespace brdfkit
