// Sky classification: generated CIE skies of every type, with pixel noise, a smooth
// "cloud" perturbation and an arbitrary scale, are classified as their own type or a type of
// the same class — with the sun given (as sun extraction provides it) and with the sun searched;
// the real HDRIs of the shared data; bad input.
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/sky_classify.h>
#include <brdfkit/daylight/solar_position.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

namespace brdfkit {
namespace {


// A CIE sky (with its sun disc where the type has one) times `scale`, times per-pixel
// lognormal noise of `pixel_noise` (σ of ln) and a smooth perturbation of amplitude `smooth`.
CieSkyImage noisy_sky(int type, int width, double elevation_deg, double azimuth_deg, double scale,
                      double pixel_noise, double smooth, unsigned seed, bool disc = true) {
    CieSkyOptions o;
    o.type = type;
    o.width = width;
    o.sun_elevation_rad = elevation_deg * kRadPerDeg;
    o.sun_azimuth_rad = azimuth_deg * kRadPerDeg;
    o.zenith_luminance_cd_m2 = 4000;
    if (!disc && cie_sky_has_visible_sun(type)) o.sun_normal_illuminance_lux = 0;
    CieSkyImage s = make_cie_sky(o).value();
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0, 1);
    std::uniform_real_distribution<double> ph(0, 2 * kPi);
    const double p1 = ph(rng), p2 = ph(rng);
    for (int y = 0; y < s.image.height; ++y)
        for (int x = 0; x < s.image.width; ++x) {
            const double az = 2 * kPi * (x + 0.5) / width, th = kPi * (y + 0.5) / s.image.height;
            const double f = scale * std::exp(pixel_noise * n(rng) + smooth * std::sin(3 * az + p1) * std::cos(2 * th + p2));
            for (int c = 0; c < 3; ++c) s.image.at(x, y, c) = float(s.image.at(x, y, c) * f);
        }
    return s;
}

// The row of the confusion table for a set of fits; also checks own type or own class.
void check_and_count(int type, const SkyClassification& c, std::array<std::array<int, 15>, 15>& confusion) {
    confusion[size_t(type - 1)][size_t(c.best_type - 1)]++;
    EXPECT_EQ(cie_sky_class(c.best_type), cie_sky_class(type))
        << "type " << type << " classified as " << c.to_string();
}

void print_confusion(const char* title, const std::array<std::array<int, 15>, 15>& confusion) {
    std::printf("%s\ntrue\\found", title);
    for (int t = 1; t <= 15; ++t) std::printf(" %2d", t);
    std::printf("\n");
    for (int t = 1; t <= 15; ++t) {
        std::printf("%9d ", t);
        for (int f = 1; f <= 15; ++f) std::printf(" %2s", confusion[size_t(t - 1)][size_t(f - 1)] ? std::to_string(confusion[size_t(t - 1)][size_t(f - 1)]).c_str() : ".");
        std::printf("\n");
    }
}

TEST(SkyClassify, NoiselessSkyIsItsOwnTypeWithZeroError) {
    for (int type : {1, 7, 12, 15}) {
        CieSkyImage s = noisy_sky(type, 512, 35, 120, 1.0, 0, 0, 1);
        auto c = classify_sky(s.image, kRadianceEfficacyLmPerW, s.sun_dir, 3.0);
        ASSERT_TRUE(c) << c.error().to_string();
        EXPECT_EQ(c->best_type, type) << c->to_string();
        // Only the cell averaging of a curved function separates the model from the cells' means.
        EXPECT_LT(c->best_error, 2e-3) << c->to_string();
        // The absolute level comes back: Lz = 4000 cd/m² (the cell means bias it slightly).
        EXPECT_NEAR(c->fits[size_t(type - 1)].zenith_luminance / 4000, 1, 5e-3) << type;
    }
}

TEST(SkyClassify, NoisySkiesWithKnownSunClassifyByTypeOrClass) {
    std::array<std::array<int, 15>, 15> confusion{}, runner_up{};
    int own = 0, total = 0;
    double min_margin = HUGE_VAL;
    for (int type = 1; type <= 15; ++type) {
        for (int k = 0; k < 3; ++k) {
            const double el = std::array{12.0, 35.0, 60.0}[size_t(k)];
            const double az = 40.0 + 110 * k;
            CieSkyImage s = noisy_sky(type, 512, el, az, 0.0137 * (k + 1), 0.20, 0.10, unsigned(type * 10 + k));
            auto c = classify_sky(s.image, 1.0, s.sun_dir, 3.0);
            ASSERT_TRUE(c) << c.error().to_string();
            check_and_count(type, *c, confusion);
            runner_up[size_t(type - 1)][size_t(c->runner_up_type - 1)]++;
            min_margin = std::min(min_margin, c->runner_up_error / c->best_error);
            own += c->best_type == type;
            ++total;
        }
    }
    print_confusion("runner-up types, sun given:", runner_up);
    std::printf("smallest runner-up / best error ratio: %.3f\n", min_margin);
    print_confusion("confusion, sun given (3 skies per type: sun 12/35/60 deg, 20 % pixel noise, 10 % smooth):",
                    confusion);
    std::printf("own type: %d of %d\n", own, total);
    EXPECT_GE(own, total * 2 / 3);
}

TEST(SkyClassify, SlowNoisySkiesWithSunSearched) {
    std::array<std::array<int, 15>, 15> confusion{};
    int own = 0, total = 0;
    double worst_sun = 0;
    for (int type = 1; type <= 15; ++type) {
        for (int k = 0; k < 2; ++k) {
            const double el = std::array{22.0, 50.0}[size_t(k)];
            const double az = 200.0 + 97 * k;
            CieSkyImage s = noisy_sky(type, 256, el, az, 0.21 * (k + 1), 0.20, 0.10, unsigned(type * 10 + k + 5),
                                      /*disc=*/false);
            auto c = classify_sky(s.image, 1.0, std::nullopt, 0.0);
            ASSERT_TRUE(c) << c.error().to_string();
            EXPECT_TRUE(c->sun_searched);
            check_and_count(type, *c, confusion);
            own += c->best_type == type;
            ++total;
            // Types with a strong circumsolar peak give the sun's position back.
            const auto& fit = c->fits[size_t(type - 1)];
            if (type >= 7 && type != 9 && fit.sun_dir) {
                const double err = angle_between(*fit.sun_dir, s.sun_dir) / kRadPerDeg;
                EXPECT_LT(err, 2.0) << "type " << type;
                worst_sun = std::max(worst_sun, err);
            }
        }
    }
    print_confusion("confusion, sun searched (2 skies per type without the sun disc, as for an HDRI in which no "
                    "sun was found; 256x128, sun 22/50 deg, 20 % pixel noise, 10 % smooth):",
                    confusion);
    std::printf("own type: %d of %d; worst sun direction error (types 7, 8, 10-15) %.2f deg\n", own, total, worst_sun);
    EXPECT_GE(own, total / 2);
}

TEST(SkyClassify, RealHdris) {
    for (const char* name : {"syferfontein_18d_clear_1k.hdr", "immenstadter_horn_1k.hdr", "venice_sunset_1k.hdr",
                             "potsdamer_platz_1k.hdr"}) {
        auto img = read_hdr_image(test::shared_data(std::string("hdri/") + name));
        ASSERT_TRUE(img) << img.error().to_string();
        // The brightest pixel as the sun where there is one (what sun extraction would give).
        const LuminanceStats st = luminance_stats(*img);
        const Vec3d bright = equirect_direction((st.max_x + 0.5) / img->width, (st.max_y + 0.5) / img->height);
        const auto t0 = std::chrono::steady_clock::now();
        auto given = classify_sky(*img, kRadianceEfficacyLmPerW, bright, 5.0);
        const auto t1 = std::chrono::steady_clock::now();
        auto searched = classify_sky(*img, kRadianceEfficacyLmPerW, std::nullopt, 5.0);
        const auto t2 = std::chrono::steady_clock::now();
        ASSERT_TRUE(given && searched);
        std::printf("%-32s sun = brightest pixel: %s (%.0f ms)\n%-32s sun searched:          %s (%.0f ms)\n", name,
                    given->to_string().c_str(), std::chrono::duration<double, std::milli>(t1 - t0).count(), "",
                    searched->to_string().c_str(), std::chrono::duration<double, std::milli>(t2 - t1).count());
        if (std::string(name).find("syferfontein") != std::string::npos) {
            EXPECT_EQ(given->sky_class, SkyClass::Clear) << given->to_string();
        }
        if (std::string(name).find("potsdamer") != std::string::npos) {
            EXPECT_EQ(searched->sky_class, SkyClass::Overcast) << searched->to_string();
        }
    }
}

TEST(SkyClassify, RejectsBadInput) {
    HdrImage black(64, 32, 3);
    auto c = classify_sky(black, 1.0, std::nullopt, 3.0);
    ASSERT_FALSE(c);
    EXPECT_EQ(c.error().code, ErrorCode::Unsupported);
    EXPECT_NE(c.error().message.find("cells"), std::string::npos) << c.error().message;
    CieSkyImage s = noisy_sky(12, 64, 30, 0, 1, 0, 0, 1);
    EXPECT_FALSE(classify_sky(s.image, 0.0, std::nullopt, 3.0));
    EXPECT_FALSE(classify_sky(s.image, 1.0, Vec3d{0, 1, -0.5}, 3.0));
    EXPECT_FALSE(classify_sky(s.image, 1.0, Vec3d{0, 0, 0}, 3.0));
    EXPECT_FALSE(classify_sky(s.image, 1.0, std::nullopt, 50.0));
    SkyClassifyOptions bad;
    bad.cell_deg = 0.1;
    EXPECT_FALSE(classify_sky(s.image, 1.0, std::nullopt, 3.0, bad));
    HdrImage tiny(8, 4, 3);
    EXPECT_FALSE(classify_sky(tiny, 1.0, std::nullopt, 3.0));
    // NaN pixels are skipped, not fatal.
    for (int x = 0; x < 64; ++x) s.image.at(x, 3, 1) = NAN;
    EXPECT_TRUE(classify_sky(s.image, 1.0, s.sun_dir, 3.0));
}

}  // namespace
}  // namespace brdfkit
