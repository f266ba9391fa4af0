// Films (film.h) and the render()/render_samples()/resolve_film() split of integrator.h: any
// split of the samples into passes and of the tiles into shares gives the same bits; film
// files round-trip and refuse bad or foreign input.
#include <brdfkit/render/film.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/mesh.h>
#include <brdfkit/render/render_scene.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <string>

namespace brdfkit {
namespace {

// A small scene with interreflections, a directional light and a shadow catcher, so every
// film channel (radiance, luminance², shadow sums, catcher hits) is exercised.
RenderScene test_scene(int width, int height) {
    auto s = RenderScene::create();
    EXPECT_TRUE(s.has_value());
    const int m = s->add_material(make_lambert_material({0.7, 0.6, 0.5}));
    TriangleMesh mesh = make_sphere(0.5, 64);
    transform_mesh(mesh, {1, 1, 1}, {0, 0, 0}, {0, 0, 0.6});
    EXPECT_TRUE(s->add_mesh(std::move(mesh), m).has_value());
    auto img = read_hdr_image(test::shared_data("hdri/syferfontein_18d_clear_1k.hdr"));
    EXPECT_TRUE(img.has_value());
    auto env = Environment::from_image(*img, 0.3, 1);
    EXPECT_TRUE(env.has_value());
    s->set_environment(std::move(*env));
    s->set_shadow_catcher(ShadowCatcher{0, 20});
    s->set_camera(PinholeCamera({0, -3, 1.2}, {0, 0, 0.5}, {0, 0, 1}, 0.8, width, height));
    EXPECT_TRUE(s->commit().has_value());
    return std::move(*s);
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}
bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

RenderOptions test_options() {
    RenderOptions o;
    o.spp = 7;
    o.seed = 5;
    o.threads = 2;
    o.keep_variance = true;
    o.tile_size = 8;
    return o;
}

TEST(Film, OwnedPixelsPartitionTheImage) {
    // An image that is not a multiple of the tile size, shared by more ranks than some tile
    // rows have tiles: every pixel belongs to exactly one share.
    const int w = 37, h = 19, ts = 8;
    for (int count : {1, 2, 3, 7, 40}) {
        std::vector<int> owners(size_t(w) * h, 0);
        for (int r = 0; r < count; ++r)
            for (uint32_t p : owned_pixels(w, h, ts, {r, count})) ++owners[p];
        for (size_t p = 0; p < owners.size(); ++p) ASSERT_EQ(owners[p], 1) << "pixel " << p << ", " << count << " shares";
    }
}

TEST(Film, PassesAndTileSharesAreBitIdenticalToOneRender) {
    const RenderScene scene = test_scene(29, 21);
    const RenderOptions o = test_options();
    auto whole = render(scene, o);
    ASSERT_TRUE(whole) << whole.error().to_string();

    // Three shares (as three MPI ranks would), each in uneven passes 0-1, 1-4, 4-7, merged in
    // the order 2, 0, 1.
    std::vector<Film> parts;
    for (int r = 0; r < 3; ++r) {
        Film f = make_film(scene, o, {r, 3});
        for (auto [s0, s1] : {std::pair{0, 1}, {1, 4}, {4, 7}}) ASSERT_TRUE(render_samples(scene, o, s0, s1, f));
        parts.push_back(std::move(f));
    }
    Film merged = make_film(scene, o);
    merged.spp = o.spp;
    for (int r : {2, 0, 1}) ASSERT_TRUE(merge_film(merged, parts[size_t(r)]));
    const RenderResult split = resolve_film(merged);
    EXPECT_TRUE(same_bits(split.image.pixels, whole->image.pixels));
    EXPECT_TRUE(same_bits(split.luminance_variance, whole->luminance_variance));
    EXPECT_TRUE(same_bits(split.shadow_factor.pixels, whole->shadow_factor.pixels));
    EXPECT_TRUE(same_bits(split.catcher_coverage, whole->catcher_coverage));
    EXPECT_EQ(split.stats.spp, 7);
    EXPECT_EQ(split.stats.rays, whole->stats.rays);
    // The scene has something in every channel (else the comparison proves little).
    double coverage = 0;
    for (float c : split.catcher_coverage) coverage += c;
    EXPECT_GT(coverage, 10);
    EXPECT_GT(split.image.pixels[0] + split.image.pixels[3 * 29 * 21 - 1], 0.0f);

    // And a sum of per-pass partial sums (the obvious alternative) is not the same bits,
    // which is why render_samples continues each pixel's sums: the comparison above can fail.
    Film a = make_film(scene, o), b = make_film(scene, o), last4 = make_film(scene, o);
    ASSERT_TRUE(render_samples(scene, o, 0, 7, a));
    ASSERT_TRUE(render_samples(scene, o, 0, 3, b));
    // Samples 3..6 alone: a zeroed film that claims to hold 3 samples.
    last4.spp = 3;
    ASSERT_TRUE(render_samples(scene, o, 3, 7, last4));
    const std::vector<double>& partial = b.radiance_sum;
    size_t differing = 0;
    for (size_t i = 0; i < partial.size(); ++i) differing += (partial[i] + last4.radiance_sum[i]) != a.radiance_sum[i];
    EXPECT_GT(differing, 0u) << "pass-local sums happened to round like sequential ones everywhere";
}

TEST(Film, RenderSamplesRefusesRangesThatDoNotContinueTheFilm) {
    const RenderScene scene = test_scene(8, 8);
    const RenderOptions o = test_options();
    Film f = make_film(scene, o);
    EXPECT_FALSE(render_samples(scene, o, 1, 2, f));  // the film holds 0 samples
    ASSERT_TRUE(render_samples(scene, o, 0, 2, f));
    EXPECT_FALSE(render_samples(scene, o, 2, 2, f));  // empty range
    EXPECT_FALSE(render_samples(scene, o, 0, 3, f));  // starts over
    RenderOptions other = o;
    other.tile_size = 4;  // the film's tiling was 8
    auto r = render_samples(scene, other, 2, 3, f);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("tile size"), std::string::npos) << r.error().message;
}

TEST(Film, FileRoundTripsTheOwnedPixelsBitForBit) {
    test::TempDir dir;
    const RenderScene scene = test_scene(21, 13);
    const RenderOptions o = test_options();
    Film f = make_film(scene, o, {1, 2});
    ASSERT_TRUE(render_samples(scene, o, 0, 3, f));
    const FilmKey key{"0123456789abcdef", 5, 42};
    ASSERT_TRUE(write_film_file(f, key, dir / "f.bkfilm"));
    auto back = read_film_file(dir / "f.bkfilm", key);
    ASSERT_TRUE(back) << back.error().to_string();
    EXPECT_EQ(back->spp, 3);
    EXPECT_EQ(back->share.index, 1);
    EXPECT_EQ(back->share.count, 2);
    EXPECT_EQ(back->rays, f.rays);
    EXPECT_TRUE(same_bits(back->radiance_sum, f.radiance_sum));
    EXPECT_TRUE(same_bits(back->luminance_sq_sum, f.luminance_sq_sum));
    EXPECT_TRUE(same_bits(back->shadow_sum, f.shadow_sum));
    EXPECT_EQ(back->catcher_hits, f.catcher_hits);
    // A resumed film continues to the same bits as an uninterrupted one.
    ASSERT_TRUE(render_samples(scene, o, 3, 7, *back));
    Film clean = make_film(scene, o, {1, 2});
    ASSERT_TRUE(render_samples(scene, o, 0, 7, clean));
    EXPECT_TRUE(same_bits(back->radiance_sum, clean.radiance_sum));
}

TEST(Film, FileRefusesForeignAndBrokenFiles) {
    test::TempDir dir;
    const RenderScene scene = test_scene(16, 8);
    const RenderOptions o = test_options();
    Film f = make_film(scene, o);
    ASSERT_TRUE(render_samples(scene, o, 0, 1, f));
    const FilmKey key{"0123456789abcdef", 5, 42};
    const auto file = dir / "f.bkfilm";
    ASSERT_TRUE(write_film_file(f, key, file));
    const std::string good = test::read_bytes(file);

    auto expect_error = [&](const FilmKey& k, ErrorCode code, const std::string& words) {
        auto r = read_film_file(file, k);
        ASSERT_FALSE(r) << words;
        EXPECT_EQ(r.error().code, code) << r.error().to_string();
        EXPECT_NE(r.error().message.find(file.string()), std::string::npos) << r.error().message;
        EXPECT_NE(r.error().message.find(words), std::string::npos) << r.error().message;
    };
    expect_error({"fedcba9876543210", 5, 42}, ErrorCode::Malformed, "checkpoint of scene 0123456789abcdef seed 5");
    expect_error({"0123456789abcdef", 6, 42}, ErrorCode::Malformed, "this render is scene 0123456789abcdef seed 6");
    expect_error({"0123456789abcdef", 5, 43}, ErrorCode::Malformed, "other settings");
    test::write_bytes(file, good.substr(0, good.size() - 5));
    expect_error(key, ErrorCode::Malformed, "truncated");
    test::write_bytes(file, good + "x");
    expect_error(key, ErrorCode::Malformed, "trailing");
    test::write_bytes(file, good.substr(0, 30));
    expect_error(key, ErrorCode::Malformed, "truncated header");
    test::write_bytes(file, "PNG....");
    expect_error(key, ErrorCode::Malformed, "magic");
    // A header claiming a 2³⁰-pixel-wide image: refused before anything is allocated.
    std::string huge = good;
    const size_t width_at = 8 + 4 + 16 + 8 + 8;
    const int32_t wide = 1 << 30;
    std::memcpy(huge.data() + width_at, &wide, 4);
    test::write_bytes(file, huge);
    expect_error(key, ErrorCode::LimitExceeded, "outside 1..16384");
    // A NaN sum (a corrupt payload) is refused too.
    std::string nan = good;
    const double q = std::numeric_limits<double>::quiet_NaN();
    const size_t payload = 16 * 8 * (3 * 8 + 8 + 3 * 8 + 4);  // radiance, Y², shadow, hits
    std::memcpy(nan.data() + nan.size() - payload, &q, 8);
    test::write_bytes(file, nan);
    expect_error(key, ErrorCode::Malformed, "non-finite");
    std::filesystem::remove(file);
    auto missing = read_film_file(file, key);
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
}

}  // namespace
}  // namespace brdfkit
