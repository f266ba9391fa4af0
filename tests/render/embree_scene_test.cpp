// The Embree wrapper: hits, misses, occlusion, geometry indices, and spawned rays that neither
// hit their own surface nor skip a sheet 1e-4 m away, on both sides of thin geometry.
#include <brdfkit/render/embree_scene.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/render_scene.h>
#include <brdfkit/render/rng.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace brdfkit {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

TEST(EmbreeScene, HitsMissesAndOcclusion) {
    auto s = EmbreeScene::create();
    ASSERT_TRUE(s) << s.error().to_string();
    auto a = s->add_mesh(make_sphere(1.0, 64));
    TriangleMesh plane = make_plane(10, 10);
    transform_mesh(plane, {1, 1, 1}, {0, 0, 0}, {0, 0, -2});
    auto b = s->add_mesh(plane);
    ASSERT_TRUE(a && b);
    EXPECT_EQ(*a, 0u);
    EXPECT_EQ(*b, 1u);
    ASSERT_TRUE(s->commit());
    EXPECT_EQ(s->triangle_count(), make_sphere(1.0, 64).triangle_count() + 2);
    const RayHit h = s->intersect({0, 0, 5}, {0, 0, -1}, 0, kInf);
    ASSERT_TRUE(h.hit);
    EXPECT_EQ(h.geometry, 0u);
    EXPECT_NEAR(h.t, 4.0f, 1e-3f);
    EXPECT_GT(h.geometric_normal.z, 0);  // outward, counter-clockwise winding
    const RayHit h2 = s->intersect({3, 0, 5}, {0, 0, -1}, 0, kInf);
    ASSERT_TRUE(h2.hit);
    EXPECT_EQ(h2.geometry, 1u);
    EXPECT_NEAR(h2.t, 7.0f, 1e-4f);
    EXPECT_FALSE(s->intersect({30, 0, 5}, {0, 0, -1}, 0, kInf).hit);
    EXPECT_TRUE(s->occluded({0, 0, 5}, {0, 0, -1}, 0, kInf));
    EXPECT_FALSE(s->occluded({0, 0, 5}, {0, 0, -1}, 0, 3.5f));  // t_far before the sphere
    EXPECT_FALSE(s->occluded({0, 0, 5}, {0, 0, 1}, 0, kInf));
    EXPECT_FALSE(s->add_mesh(make_plane(1, 1))) << "no meshes after commit";
}

TEST(EmbreeScene, RejectsInvalidMeshes) {
    auto s = EmbreeScene::create();
    ASSERT_TRUE(s);
    TriangleMesh bad = make_plane(1, 1);
    bad.indices.push_back(99);
    bad.indices.push_back(0);
    bad.indices.push_back(1);
    EXPECT_FALSE(s->add_mesh(bad));
    EXPECT_FALSE(s->add_mesh(TriangleMesh{}));
}

TEST(EmbreeScene, SpawnedRaysAvoidSelfHitsButSeeASheetOneTenthMillimetreAway) {
    // Two parallel 4 m sheets 1e-4 m apart, at the origin and 5 m out (where a float ulp is
    // ~5e-7 m), under a uniform sky of radiance 1.
    //  - From above, the white top sheet reflects the sky: exactly 1 — a spawned ray or shadow
    //    ray that re-hits its own sheet would darken it.
    //  - From inside the gap (a camera between the sheets looking at a grazing angle), the
    //    white sheet's hemisphere is closed by the black one: ~0 — an offset larger than the
    //    gap would let its rays skip the black sheet and see the sky. Both sides: the white
    //    sheet below the black one, then above it.
    for (const double c0 : {0.0, 5.0}) {
        for (int white_below = 0; white_below < 2; ++white_below) {
            auto scene = RenderScene::create();
            ASSERT_TRUE(scene);
            const int white = scene->add_material(make_lambert_material({1, 1, 1}));
            const int black = scene->add_material(make_lambert_material({0, 0, 0}));
            TriangleMesh lower = make_plane(4, 4), upper = make_plane(4, 4);
            transform_mesh(lower, {1, 1, 1}, {0, 0, 0}, {c0, c0, c0});
            transform_mesh(upper, {1, 1, 1}, {0, 0, 0}, {c0, c0, c0 + 1e-4});
            ASSERT_TRUE(scene->add_mesh(lower, white_below ? white : black));
            ASSERT_TRUE(scene->add_mesh(upper, white_below ? black : white));
            scene->set_environment(Environment::uniform({1, 1, 1}));
            // In the gap, 1 m from the target, aiming at the white sheet at a slope of 5e-5.
            const double zw = white_below ? c0 : c0 + 1e-4;
            const Vec3d target{c0 + 0.5, c0, zw};
            scene->set_camera(PinholeCamera({c0 - 0.5, c0, c0 + 5e-5}, target, {0, 0, 1}, 1e-6, 4, 4));
            ASSERT_TRUE(scene->commit());
            RenderOptions o;
            o.spp = 64;
            o.max_depth = 4;
            auto r = render(*scene, o);
            ASSERT_TRUE(r);
            double gap = 0;
            for (size_t i = 0; i < r->image.pixels.size(); i += 3) gap += r->image.pixels[i];
            gap /= double(r->image.pixel_count());
            std::printf("[ thin sheets at %.0f m, white sheet %s ] radiance seen in the gap %.5f\n", c0,
                        white_below ? "below" : "above", gap);
            // Sky seen through the gap's open edges from 0.5–2 m inside: < 1e-4 of the hemisphere.
            EXPECT_LT(gap, 1e-3);
        }
        // From above: the top sheet (white) shows the sky.
        auto scene = RenderScene::create();
        ASSERT_TRUE(scene);
        const int white = scene->add_material(make_lambert_material({1, 1, 1}));
        TriangleMesh lower = make_plane(4, 4), upper = make_plane(4, 4);
        transform_mesh(lower, {1, 1, 1}, {0, 0, 0}, {c0, c0, c0});
        transform_mesh(upper, {1, 1, 1}, {0, 0, 0}, {c0, c0, c0 + 1e-4});
        ASSERT_TRUE(scene->add_mesh(lower, white));
        ASSERT_TRUE(scene->add_mesh(upper, white));
        scene->set_environment(Environment::uniform({1, 1, 1}));
        scene->set_camera(PinholeCamera({c0 + 0.01, c0, c0 + 1}, {c0, c0, c0}, {0, 1, 0}, 0.3, 8, 8));
        ASSERT_TRUE(scene->commit());
        RenderOptions o;
        o.spp = 64;
        o.keep_variance = true;
        auto r = render(*scene, o);
        ASSERT_TRUE(r);
        double mean = 0, var = 0;
        for (size_t i = 0; i < r->image.pixel_count(); ++i) {
            mean += r->image.pixels[3 * i];
            var += r->luminance_variance[i];
        }
        mean /= double(r->image.pixel_count());
        const double se = std::sqrt(var) / double(r->image.pixel_count());
        std::printf("[ thin sheets at %.0f m, seen from above ] radiance %.5f (se %.5f)\n", c0, mean, se);
        EXPECT_NEAR(mean, 1.0, 5 * se + 1e-4);
    }
}

}  // namespace
}  // namespace brdfkit
