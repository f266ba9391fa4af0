#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/ldr_image.h>
#include <brdfkit/daylight/backplate_alignment.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace brdfkit {
namespace {


std::string hdri_path(const std::string& name) { return std::string(BRDFKIT_SHARED_DATA_DIR) + "/hdri/" + name; }

TEST(Backplate, YawPitchRollRoundTripAndAxes) {
    const auto level = CameraOrientation::from_yaw_pitch_roll(0, 0, 0);
    EXPECT_NEAR(level.forward.x, 1, 1e-15);
    EXPECT_NEAR(level.right.y, -1, 1e-15);  // looking along +x with z up, +y is on the left
    EXPECT_NEAR(level.up.z, 1, 1e-15);
    for (double yaw : {-170.0, -45.0, 0.0, 30.0, 135.0})
        for (double pitch : {-60.0, 0.0, 12.5, 80.0})
            for (double roll : {-20.0, 0.0, 3.0}) {
                const auto o = CameraOrientation::from_yaw_pitch_roll(yaw, pitch, roll);
                EXPECT_NEAR(o.yaw_deg(), yaw, 1e-9);
                EXPECT_NEAR(o.pitch_deg(), pitch, 1e-9);
                EXPECT_NEAR(o.roll_deg(), roll, 1e-9);
                EXPECT_NEAR(dot(o.right, o.up), 0, 1e-12);
                EXPECT_NEAR(dot(o.right, o.forward), 0, 1e-12);
            }
    // Positive roll turns the image clockwise as seen: `up` leans toward `right`.
    const auto rolled = CameraOrientation::from_yaw_pitch_roll(0, 0, 10);
    EXPECT_GT(dot(rolled.up, level.right), 0);
    EXPECT_NEAR(rotation_angle_deg(level, rolled), 10, 1e-9);
    EXPECT_NEAR(rotation_angle_deg(level, CameraOrientation::from_yaw_pitch_roll(0.001, 0, 0)), 0.001, 1e-9);
    EXPECT_NEAR(rotation_angle_deg(level, CameraOrientation::from_yaw_pitch_roll(180, 0, 0)), 180, 1e-9);
}

TEST(Backplate, ViewCameraProjectsWhatItCasts) {
    const ViewCamera cam{CameraOrientation::from_yaw_pitch_roll(40, 10, -5), 70, 640, 427};
    for (double px : {0.5, 100.25, 320.0, 639.5})
        for (double py : {0.5, 213.5, 426.5}) {
            double x = 0, y = 0;
            ASSERT_TRUE(cam.project(cam.direction(px, py), x, y));
            EXPECT_NEAR(x, px, 1e-9);
            EXPECT_NEAR(y, py, 1e-9);
        }
    // The left and right image edges are hfov apart.
    EXPECT_NEAR(angle_between(cam.direction(0, 213.5), cam.direction(640, 213.5)) / kRadPerDeg, 70, 1e-9);
    double x = 0, y = 0;
    EXPECT_FALSE(cam.project(-cam.orientation.forward, x, y));
}

TEST(Backplate, ReprojectionSamplesTheEquirectAtTheViewDirections) {
    // A smooth function of direction as an equirect; the view must show the same function.
    HdrImage env(512, 256);
    auto f = [](const Vec3d& d) { return 1.0 + 0.5 * d.x + 0.25 * d.y * d.y + 0.125 * d.z; };
    for (int y = 0; y < env.height; ++y)
        for (int x = 0; x < env.width; ++x) {
            const double value = f(equirect_direction((x + 0.5) / env.width, (y + 0.5) / env.height));
            for (int c = 0; c < 3; ++c) env.at(x, y, c) = float(value);
        }
    // Looking across the 0°/360° seam (−x) and up toward the zenith.
    for (const auto& o : {CameraOrientation::from_yaw_pitch_roll(180, 0, 0), CameraOrientation::from_yaw_pitch_roll(90, 70, 15)}) {
        const ViewCamera cam{o, 90, 200, 150};
        const HdrImage view = reproject_equirect(env, cam);
        double worst = 0;
        for (int y = 0; y < cam.height; y += 7)
            for (int x = 0; x < cam.width; x += 7)
                worst = std::max(worst, std::abs(view.at(x, y, 1) - f(cam.direction(x + 0.5, y + 0.5))));
        EXPECT_LT(worst, 2e-3) << o.to_string();  // bilinear on a 0.7°-pixel grid
    }
}

// Separable Gaussian blur, edges clamped: the lens and the demosaic a real backplate has.
void blur(HdrImage& img, double sigma) {
    const int r = int(std::ceil(3 * sigma));
    std::vector<double> k(size_t(2 * r + 1));
    double sum = 0;
    for (int i = -r; i <= r; ++i) sum += k[size_t(i + r)] = std::exp(-0.5 * i * i / (sigma * sigma));
    for (auto& v : k) v /= sum;
    HdrImage tmp = img;
    for (int pass = 0; pass < 2; ++pass) {
        const HdrImage& src = pass == 0 ? img : tmp;
        HdrImage& dst = pass == 0 ? tmp : img;
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x)
                for (int c = 0; c < 3; ++c) {
                    double acc = 0;
                    for (int i = -r; i <= r; ++i) {
                        const int xx = pass == 0 ? std::clamp(x + i, 0, img.width - 1) : x;
                        const int yy = pass == 1 ? std::clamp(y + i, 0, img.height - 1) : y;
                        acc += k[size_t(i + r)] * src.at(xx, yy, c);
                    }
                    dst.at(x, y, c) = float(acc);
                }
    }
}

// A backplate "photographed" from the HDRI's own position at a known orientation: 2448×1632
// (4.0 MP), blurred, with shot-like noise, two stops darker, through a tone curve into an 8-bit
// sRGB PNG, and read back as a user's file would be.
HdrImage photograph(const HdrImage& hdri, const CameraOrientation& truth, double hfov_deg, const test::TempDir& dir,
                    uint64_t seed, int width = 2448, int height = 1632) {
    const ViewCamera cam{truth, hfov_deg, width, height};
    HdrImage plate = reproject_equirect(hdri, cam);
    blur(plate, 1.5);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal(0, 1);
    for (auto& v : plate.pixels) v = float(std::max(0.0, v * (1 + 0.02 * normal(rng))));
    const auto png = dir / "plate.png";
    const LuminanceStats stats = luminance_stats(plate);
    ToneMapOptions tone;
    tone.exposure_ev = std::log2(0.18 / std::max(stats.median, 1e-6)) - 2;
    EXPECT_TRUE(write_tonemapped_png(plate, tone, png).has_value());
    auto read = read_backplate(png);
    EXPECT_TRUE(read.has_value()) << read.error().to_string();
    return read ? *read : HdrImage(8, 8);
}

struct AlignCase {
    const char* hdri;
    double yaw, pitch, roll;
};

TEST(BackplateSlow, AlignsBackplatesReprojectedFromEachHdri) {
    test::TempDir dir;
    const AlignCase cases[] = {{"syferfontein_18d_clear_1k.hdr", 37.0, 3.0, 1.5},
                               {"immenstadter_horn_1k.hdr", -121.0, 6.0, -2.0},
                               {"venice_sunset_1k.hdr", 152.0, 1.0, 0.5},
                               {"potsdamer_platz_1k.hdr", -10.0, 8.0, 2.5}};
    for (const auto& c : cases) {
        auto hdri = read_hdr_image(hdri_path(c.hdri));
        ASSERT_TRUE(hdri.has_value()) << hdri.error().to_string();
        const auto truth = CameraOrientation::from_yaw_pitch_roll(c.yaw, c.pitch, c.roll);
        const HdrImage plate = photograph(*hdri, truth, 60, dir, 7);
        AlignOptions o;
        o.hfov_deg = 60;
        auto found = align_backplate(*hdri, plate, o);
        ASSERT_TRUE(found.has_value()) << c.hdri << ": " << found.error().to_string();
        const double error = rotation_angle_deg(found->orientation, truth);
        std::printf("%-32s truth %s -> found %s: error %.3f°\n", c.hdri, truth.to_string().c_str(),
                    found->to_string().c_str(), error);
        EXPECT_LE(error, 0.5) << c.hdri;
    }
}

TEST(Backplate, FeaturelessOrTooCoarseIsAClearError) {
    test::TempDir dir;
    auto hdri = read_hdr_image(hdri_path("syferfontein_18d_clear_1k.hdr"));
    ASSERT_TRUE(hdri.has_value());
    AlignOptions o;
    o.hfov_deg = 40;
    // Straight into the clear sky, away from the sun: nothing to match.
    const HdrImage sky = photograph(*hdri, CameraOrientation::from_yaw_pitch_roll(-60, 65, 0), 40, dir, 3, 960, 640);
    auto up = align_backplate(*hdri, sky, o);
    ASSERT_FALSE(up.has_value());
    EXPECT_EQ(up.error().code, ErrorCode::NotFound);
    EXPECT_NE(up.error().message.find("by hand"), std::string::npos) << up.error().message;
    std::printf("clear sky view: %s\n", up.error().message.c_str());

    // An HDRI of 64×32 pixels: a 40° view holds 7 of its pixels.
    HdrImage tiny(64, 32);
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 64; ++x)
            for (int ch = 0; ch < 3; ++ch) {
                double s = 0;
                for (int j = 0; j < 16; ++j)
                    for (int i = 0; i < 16; ++i) s += hdri->at(x * 16 + i, y * 16 + j, ch);
                tiny.at(x, y, ch) = float(s / 256);
            }
    const HdrImage plate = photograph(*hdri, CameraOrientation::from_yaw_pitch_roll(30, 2, 0), 40, dir, 4, 960, 640);
    auto coarse = align_backplate(tiny, plate, o);
    ASSERT_FALSE(coarse.has_value());
    EXPECT_NE(coarse.error().message.find("by hand"), std::string::npos) << coarse.error().message;
    std::printf("64x32 HDRI: %s\n", coarse.error().message.c_str());
}

}  // namespace
}  // namespace brdfkit
