// CIE standard general skies: the relative luminance against docs/sky.md's formula written out
// again here (own coefficient table, acos-based angles), the sun disc's horizontal illuminance
// and centroid as measured on the generated image, the sky's E_h against an independent
// numerical integral, the ground, the IES model's table in docs/sky.md, bad options.
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/solar_position.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace brdfkit {
namespace {


// docs/sky.md's coefficient table, typed in again independently of the library's.
struct Abcde {
    double a, b, c, d, e;
};
constexpr Abcde kTable[15] = {
    {4.0, -0.70, 0, -1.0, 0.00},   {4.0, -0.70, 2, -1.5, 0.15},   {1.1, -0.8, 0, -1.0, 0.00},
    {1.1, -0.8, 2, -1.5, 0.15},    {0, -1.0, 0, -1.0, 0.00},      {0, -1.0, 2, -1.5, 0.15},
    {0, -1.0, 5, -2.5, 0.30},      {0, -1.0, 10, -3.0, 0.45},     {-1.0, -0.55, 2, -1.5, 0.15},
    {-1.0, -0.55, 5, -2.5, 0.30},  {-1.0, -0.55, 10, -3.0, 0.45}, {-1.0, -0.32, 10, -3.0, 0.45},
    {-1.0, -0.32, 16, -3.0, 0.30}, {-1.0, -0.15, 16, -3.0, 0.30}, {-1.0, -0.15, 24, -2.8, 0.15},
};

double phi_z(const Abcde& k, double z) { return z >= kPi / 2 ? 1.0 : 1 + k.a * std::exp(k.b / std::cos(z)); }
double f_chi(const Abcde& k, double chi) {
    return 1 + k.c * (std::exp(k.d * chi) - std::exp(k.d * kPi / 2)) + k.e * std::cos(chi) * std::cos(chi);
}
// L/Lz for an element at zenith angle z, azimuth difference daz from the sun at zenith angle zs.
double expected_relative(const Abcde& k, double z, double zs, double daz) {
    const double chi = std::acos(std::clamp(std::cos(z) * std::cos(zs) + std::sin(z) * std::sin(zs) * std::cos(daz), -1.0, 1.0));
    return f_chi(k, chi) * phi_z(k, z) / (f_chi(k, zs) * phi_z(k, 0));
}

Vec3d dir_za(double z, double az) { return horizon_direction(kPi / 2 - z, az); }

TEST(CieSky, RelativeLuminanceMatchesFormulaForAllTypes) {
    for (int type = 1; type <= 15; ++type) {
        auto k = cie_sky_coefficients(type);
        ASSERT_TRUE(k);
        const Abcde& t = kTable[type - 1];
        EXPECT_EQ(k->a, t.a);
        EXPECT_EQ(k->e, t.e);
        for (double zs_deg : {0.0, 20.0, 45.0, 75.0, 89.0}) {
            const double zs = zs_deg * kRadPerDeg, saz = 200 * kRadPerDeg;
            const Vec3d sun = dir_za(zs, saz);
            // The zenith is 1 by definition.
            EXPECT_NEAR(cie_relative_luminance(*k, {0, 0, 1}, sun), 1.0, 1e-12) << type;
            // The sun point: f(0) φ(Zs) / (f(Zs) φ(0)), closed form.
            const double at_sun = (1 + t.c * (1 - std::exp(t.d * kPi / 2)) + t.e) * phi_z(t, zs) /
                                  (f_chi(t, zs) * phi_z(t, 0));
            EXPECT_NEAR(cie_relative_luminance(*k, sun, sun), at_sun, 1e-6 * at_sun) << type;
            // The horizon opposite the sun: χ = 90° + Zs, φ = 1.
            const double opposite = f_chi(t, kPi / 2 + zs) / (f_chi(t, zs) * phi_z(t, 0));
            EXPECT_NEAR(cie_relative_luminance(*k, dir_za(kPi / 2, saz + kPi), sun), opposite, 1e-6 * opposite);
            // A spread of directions.
            for (double z_deg : {5.0, 30.0, 60.0, 85.0, 89.99})
                for (double daz_deg : {0.0, 30.0, 90.0, 170.0, 300.0}) {
                    const double want = expected_relative(t, z_deg * kRadPerDeg, zs, daz_deg * kRadPerDeg);
                    const double got = cie_relative_luminance(*k, dir_za(z_deg * kRadPerDeg, saz + daz_deg * kRadPerDeg), sun);
                    EXPECT_NEAR(got, want, 1e-6 * want) << "type " << type << " Z " << z_deg << " daz " << daz_deg;
                }
        }
    }
}

TEST(CieSky, ClassesAndVisibleSun) {
    for (int t = 1; t <= 5; ++t) EXPECT_EQ(cie_sky_class(t), SkyClass::Overcast);
    for (int t = 6; t <= 10; ++t) EXPECT_EQ(cie_sky_class(t), SkyClass::PartlyCloudy);
    for (int t = 11; t <= 15; ++t) EXPECT_EQ(cie_sky_class(t), SkyClass::Clear);
    for (int t = 1; t <= 15; ++t) EXPECT_EQ(cie_sky_has_visible_sun(t), t >= 6 && t != 9) << t;
    EXPECT_FALSE(cie_sky_coefficients(0));
    EXPECT_FALSE(cie_sky_coefficients(16));
}

TEST(CieSky, IesModelReproducesDesignTable) {
    // docs/sky.md: clear-day E_sun : E_sky at J = 172.
    const double h[] = {5, 10, 20, 30, 40, 45, 60, 80};
    const double ratio[] = {0.18, 0.88, 2.31, 3.44, 4.32, 4.68, 5.50, 6.06};
    for (int i = 0; i < 8; ++i)
        EXPECT_NEAR(ies_daylight_availability(SkyClass::Clear, h[i] * kRadPerDeg, 172).ratio(), ratio[i], 0.006) << h[i];
    EXPECT_EQ(ies_daylight_availability(SkyClass::Overcast, 0.5, 172).direct_normal_lux, 0);
}

// Horizontal illuminance (lux) of an image's upper hemisphere, pixel-centre cosines.
double image_eh(const HdrImage& img, double efficacy, const HdrImage* minus = nullptr) {
    double sum = 0;
    for (int y = 0; y < img.height / 2; ++y) {
        const double omega = equirect_pixel_solid_angle(y, img.width, img.height);
        const double cz = std::cos(kPi * (y + 0.5) / img.height);
        for (int x = 0; x < img.width; ++x) {
            double v = 0.2126 * img.at(x, y, 0) + 0.7152 * img.at(x, y, 1) + 0.0722 * img.at(x, y, 2);
            if (minus) v -= 0.2126 * minus->at(x, y, 0) + 0.7152 * minus->at(x, y, 1) + 0.0722 * minus->at(x, y, 2);
            sum += v * efficacy * omega * cz;
        }
    }
    return sum;
}

TEST(CieSky, SunDiscHorizontalIlluminanceMatchesRequestAtAnyWidth) {
    const double e_n = 90000;  // lux, direct normal
    double worst = 0, worst_dir = 0;
    for (int width : {512, 1024, 2048}) {
        for (double el : {5.0, 18.5, 45.0, 70.0, 90.0}) {
            for (double az : {0.0, 123.4}) {
                CieSkyOptions o;
                o.type = 12;
                o.width = width;
                o.sun_elevation_rad = el * kRadPerDeg;
                o.sun_azimuth_rad = az * kRadPerDeg;
                o.sun_normal_illuminance_lux = e_n;
                o.zenith_luminance_cd_m2 = 6000;
                auto with = make_cie_sky(o);
                o.sun_normal_illuminance_lux = 0;
                auto without = make_cie_sky(o);
                ASSERT_TRUE(with && without);
                ASSERT_TRUE(with->has_sun_disc);
                ASSERT_FALSE(without->has_sun_disc);
                // Measured on the pixels: the sun layer is the difference of the two images.
                const double eh = image_eh(with->image, kRadianceEfficacyLmPerW, &without->image);
                const double want = e_n * std::sin(el * kRadPerDeg);
                const double rel = std::abs(eh / want - 1);
                EXPECT_LT(rel, 0.005) << "width " << width << " elevation " << el;
                EXPECT_NEAR(with->sun_horizontal_lux / want, 1, 0.005);
                worst = std::max(worst, rel);
                // Luminance-weighted centroid of the sun layer: on the true direction.
                Vec3d c{0, 0, 0};
                for (int y = 0; y < width / 4; ++y)
                    for (int x = 0; x < width; ++x) {
                        const double q = (double(with->image.at(x, y, 1)) - without->image.at(x, y, 1)) *
                                         equirect_pixel_solid_angle(y, width, width / 2);
                        c += q * equirect_direction((x + 0.5) / width, (y + 0.5) / (width / 2));
                    }
                const double err = angle_between(normalize(c), with->sun_dir) / kRadPerDeg;
                EXPECT_LT(err, 0.01) << "width " << width << " elevation " << el;
                worst_dir = std::max(worst_dir, err);
            }
        }
    }
    std::printf("sun disc: worst |E_h(image) / (E_n sin h) - 1| = %.2e, worst centroid error %.2e deg\n", worst,
                worst_dir);
}

TEST(CieSky, DiscWiderThanPixelsHasTheDiscLuminance) {
    CieSkyOptions o;
    o.type = 12;
    o.width = 6144;  // 0.059° pixels: the disc is 9 pixels across
    o.sun_elevation_rad = 30 * kRadPerDeg;
    o.sun_normal_illuminance_lux = 100000;
    auto s = make_cie_sky(o);
    ASSERT_TRUE(s);
    const double l_sun = 100000 / (kPi * std::pow(std::sin(0.265 * kRadPerDeg), 2));
    EXPECT_NEAR(s->sun_luminance_cd_m2 / l_sun, 1, 1e-12);
    const auto [u, v] = equirect_uv(s->sun_dir);
    const int x = int(u * o.width), y = int(v * o.width / 2);
    auto k = cie_sky_coefficients(12);
    const double sky = s->zenith_luminance_cd_m2 * cie_relative_luminance(*k, s->sun_dir, s->sun_dir);
    const double centre = s->image.at(x, y, 1) * kRadianceEfficacyLmPerW;
    EXPECT_NEAR(centre / (l_sun + sky), 1, 0.01);
    // Flat interior: pixels 3 away are the same.
    EXPECT_NEAR(s->image.at(x + 3, y, 1) / s->image.at(x, y, 1), 1, 0.01);
    EXPECT_NEAR(s->image.at(x, y - 3, 1) / s->image.at(x, y, 1), 1, 0.01);
    // Outside the disc (6 pixels = 0.35° away): only sky.
    EXPECT_LT(s->image.at(x + 6, y, 1) * kRadianceEfficacyLmPerW, 2 * sky);
}

TEST(CieSky, SkyIlluminanceMatchesIntegralOfFormula) {
    for (int type : {1, 5, 9, 12, 15}) {
        for (double el : {5.0, 40.0, 80.0}) {
            const Abcde& t = kTable[type - 1];
            const double zs = (90 - el) * kRadPerDeg;
            // Independent midpoint integral of L/Lz cos Z over the hemisphere in (Z, Δaz).
            constexpr int nz = 800, na = 1600;
            double integral = 0;
            for (int i = 0; i < nz; ++i) {
                const double z = (i + 0.5) * (kPi / 2) / nz;
                double ring = 0;
                for (int j = 0; j < na; ++j) ring += expected_relative(t, z, zs, (j + 0.5) * 2 * kPi / na);
                integral += ring * (2 * kPi / na) * std::cos(z) * std::sin(z) * (kPi / 2 / nz);
            }
            auto k = cie_sky_coefficients(type);
            const Vec3d sun = dir_za(zs, 1.0);
            EXPECT_NEAR(cie_sky_horizontal_illuminance_ratio(*k, sun) / integral, 1, 2e-5) << type << " " << el;
            CieSkyOptions o;
            o.type = type;
            o.width = 1024;
            o.sun_elevation_rad = el * kRadPerDeg;
            o.sun_azimuth_rad = 1.0;
            o.zenith_luminance_cd_m2 = 5000;
            if (cie_sky_has_visible_sun(type)) o.sun_normal_illuminance_lux = 0;
            auto s = make_cie_sky(o);
            ASSERT_TRUE(s) << s.error().to_string();
            const double eh = image_eh(s->image, kRadianceEfficacyLmPerW);
            std::printf("type %2d h %4.1f: E_sky/Lz integral %.6f sr, image %.6f sr (%.1e)\n", type, el, integral,
                        eh / 5000, eh / 5000 / integral - 1);
            EXPECT_NEAR(eh / (5000 * integral), 1, 1e-3) << type << " " << el;
            EXPECT_NEAR(s->sky_horizontal_lux / eh, 1, 1e-6);
        }
    }
}

TEST(CieSky, GroundIsLambertianUnderSkyAndSun) {
    CieSkyOptions o;
    o.type = 13;
    o.width = 1024;
    o.sun_elevation_rad = 35 * kRadPerDeg;
    o.ground_albedo = 0.3;
    auto s = make_cie_sky(o);
    ASSERT_TRUE(s);
    const double eh = image_eh(s->image, kRadianceEfficacyLmPerW);
    EXPECT_NEAR(eh / (s->sun_horizontal_lux + s->sky_horizontal_lux), 1, 1e-5);
    const double ground = s->image.at(100, 400, 0) * kRadianceEfficacyLmPerW;
    EXPECT_NEAR(ground / (0.3 * eh / kPi), 1, 1e-5);
    EXPECT_EQ(s->image.at(100, 256, 0), s->image.at(900, 511, 2));
    // Defaults: the IES clear-day sun and the gensky zenith luminance.
    const DaylightAvailability ies = ies_daylight_availability(SkyClass::Clear, 35 * kRadPerDeg, 172);
    EXPECT_NEAR(s->sun_normal_lux, ies.direct_normal_lux, 1e-9);
    EXPECT_NEAR(s->zenith_luminance_cd_m2, 1000 * ((1.376 * 2.45 - 1.81) * std::tan(35 * kRadPerDeg) + 0.38), 1e-9);
}

TEST(CieSky, DefaultLevelsByClass) {
    CieSkyOptions o;
    o.width = 256;
    o.sun_elevation_rad = 30 * kRadPerDeg;
    o.type = 1;
    auto over = make_cie_sky(o);
    ASSERT_TRUE(over);
    EXPECT_FALSE(over->has_sun_disc);
    EXPECT_NEAR(over->zenith_luminance_cd_m2, 1000 * (8.6 * 0.5 + 0.123), 1e-9);
    o.type = 7;  // partly cloudy: the sky's E_h is the IES partly cloudy diffuse illuminance
    auto part = make_cie_sky(o);
    ASSERT_TRUE(part);
    const DaylightAvailability ies = ies_daylight_availability(SkyClass::PartlyCloudy, 30 * kRadPerDeg, 172);
    EXPECT_NEAR(part->sky_horizontal_lux / ies.diffuse_horizontal_lux, 1, 2e-3);
    EXPECT_NEAR(part->sun_normal_lux, ies.direct_normal_lux, 1e-9);
}

TEST(CieSky, RejectsBadOptions) {
    auto bad = [](CieSkyOptions o, const char* word) {
        auto s = make_cie_sky(o);
        ASSERT_FALSE(s);
        EXPECT_EQ(s.error().code, ErrorCode::InvalidArgument);
        EXPECT_NE(s.error().message.find(word), std::string::npos) << s.error().message;
    };
    CieSkyOptions o;
    o.width = 64;
    CieSkyOptions t = o;
    t.type = 16;
    bad(t, "type");
    t = o;
    t.sun_elevation_rad = -0.1;
    bad(t, "elevation");
    t = o;
    t.width = 65;
    bad(t, "width");
    t = o;
    t.width = 30000;
    bad(t, "width");
    t = o;
    t.ground_albedo = 1.5;
    bad(t, "albedo");
    t = o;
    t.zenith_luminance_cd_m2 = -1;
    bad(t, "zenith luminance");
    t = o;
    t.sun_normal_illuminance_lux = NAN;
    bad(t, "sun illuminance");
    t = o;
    t.type = 9;
    t.sun_normal_illuminance_lux = 1000;
    bad(t, "no visible sun");
    t = o;
    t.turbidity = 1.0;
    bad(t, "turbidity");
}

TEST(CieSky, SunOnTheHorizonLosesItsLowerHalf) {
    CieSkyOptions o;
    o.type = 12;
    o.width = 4096;
    o.sun_elevation_rad = 0;
    o.sun_normal_illuminance_lux = 1000;
    auto s = make_cie_sky(o);
    ASSERT_TRUE(s);
    // Nothing of the sun goes into the ground; the ground is uniform.
    EXPECT_EQ(s->image.at(0, 1024, 0), s->image.at(2048, 1024, 0));
    EXPECT_GE(s->sun_horizontal_lux, 0);
    EXPECT_LT(s->sun_horizontal_lux, 1000 * std::sin(0.265 * kRadPerDeg));
}

}  // namespace
}  // namespace brdfkit
