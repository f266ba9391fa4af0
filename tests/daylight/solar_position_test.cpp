// Solar position against published reference values: the SPA paper's worked example (Reda &
// Andreas, NREL/TP-560-34302, Table A5.1) and Meeus's example 25.a; the compass convention and
// its mapping to the equirect image; bad input.
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/daylight/solar_position.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace brdfkit {
namespace {

// Meeus ch. 25's stated accuracy of the lower-accuracy solar coordinates.
constexpr double kStatedAccuracyDeg = 0.01;

TEST(SolarPosition, MatchesSpaWorkedExample) {
    // SPA paper: 2003-10-17 12:30:30 local, zone −7 h, 39.742476 N, 105.1786 W, 1830.14 m,
    // 820 mbar, 11 °C, ΔT = 67 s → topocentric zenith 50.11162°, azimuth 194.34024°.
    DateTime t{2003, 10, 17, 12, 30, 30, -7};
    SolarSite o;
    o.latitude_deg = 39.742476;
    o.longitude_deg = -105.1786;
    o.elevation_m = 1830.14;
    o.pressure_mbar = 820;
    o.temperature_c = 11;
    o.delta_t_s = 67;
    auto p = solar_position(t, o);
    ASSERT_TRUE(p) << p.error().to_string();
    std::printf("SPA example: zenith %.5f (SPA 50.11162), azimuth %.5f (SPA 194.34024), errors %.5f, %.5f deg\n",
                p->zenith_deg, p->azimuth_deg, p->zenith_deg - 50.11162, p->azimuth_deg - 194.34024);
    EXPECT_NEAR(p->zenith_deg, 50.11162, kStatedAccuracyDeg);
    EXPECT_NEAR(p->azimuth_deg, 194.34024, kStatedAccuracyDeg);
    // SPA's intermediate values: geocentric declination −9.31434°, right ascension 202.22741°,
    // equation of time 14.641503 min.
    EXPECT_NEAR(p->declination_deg, -9.31434, kStatedAccuracyDeg);
    EXPECT_NEAR(p->right_ascension_deg, 202.22741, kStatedAccuracyDeg);
    EXPECT_NEAR(p->equation_of_time_min, 14.641503, 0.05);  // 0.01° of longitude ≈ 0.04 min
    EXPECT_NEAR(p->julian_day, 2452930.312847, 1e-6);      // SPA's JD of the instant
    // The refraction raises the sun: ~0.016° at 820 mbar and 40° elevation.
    EXPECT_GT(p->elevation_deg - p->geometric_elevation_deg, 0.010);
    EXPECT_LT(p->elevation_deg - p->geometric_elevation_deg, 0.020);
}

TEST(SolarPosition, MatchesMeeusExample25a) {
    // Meeus example 25.a: 1992 October 13.0 TD → apparent α = 198.38083°, δ = −7.78507°,
    // R = 0.99766 AU (lower-accuracy method). ΔT = 0 makes the UT instant the TD instant.
    SolarSite o;
    o.delta_t_s = 0;
    auto p = solar_position(DateTime{1992, 10, 13, 0, 0, 0, 0}, o);
    ASSERT_TRUE(p) << p.error().to_string();
    EXPECT_NEAR(p->right_ascension_deg, 198.38083, 2e-4);
    EXPECT_NEAR(p->declination_deg, -7.78507, 2e-4);
    EXPECT_NEAR(p->earth_sun_distance_au, 0.99766, 1e-5);
}

TEST(SolarPosition, AzimuthIsFromNorthClockwise) {
    SolarSite north;  // 40° N at Greenwich around local noon in December: sun due south, low
    north.latitude_deg = 40;
    north.refraction = false;
    auto p = solar_position(DateTime{2020, 12, 21, 12, 0, 0, 0}, north);
    ASSERT_TRUE(p);
    EXPECT_NEAR(p->azimuth_deg, 180, 1.0);
    EXPECT_NEAR(p->elevation_deg, 90 - 40 - 23.44, 0.1);
    // Morning: east of south (azimuth < 180); afternoon: west (> 180).
    auto am = solar_position(DateTime{2020, 12, 21, 9, 0, 0, 0}, north);
    auto pm = solar_position(DateTime{2020, 12, 21, 15, 0, 0, 0}, north);
    ASSERT_TRUE(am && pm);
    EXPECT_GT(am->azimuth_deg, 90);
    EXPECT_LT(am->azimuth_deg, 180);
    EXPECT_GT(pm->azimuth_deg, 180);
    EXPECT_LT(pm->azimuth_deg, 270);
    // The same local time written in another zone is the same instant.
    auto zoned = solar_position(DateTime{2020, 12, 21, 14, 0, 0, 2}, north);
    ASSERT_TRUE(zoned);
    EXPECT_NEAR(zoned->azimuth_deg, p->azimuth_deg, 1e-9);
    // Southern hemisphere at noon: the sun is to the north.
    SolarSite south = north;
    south.latitude_deg = -40;
    auto s = solar_position(DateTime{2020, 6, 21, 12, 0, 0, 0}, south);
    ASSERT_TRUE(s);
    EXPECT_TRUE(s->azimuth_deg < 2 || s->azimuth_deg > 358) << s->azimuth_deg;
}

TEST(SolarPosition, DirectionFrameAndEquirectMapping) {
    // x east, y north, z up.
    const Vec3d n = horizon_direction(0, 0), e = horizon_direction(0, 90 * kRadPerDeg);
    EXPECT_NEAR(n.y, 1, 1e-15);
    EXPECT_NEAR(e.x, 1, 1e-15);
    EXPECT_NEAR(horizon_direction(90 * kRadPerDeg, 1.0).z, 1, 1e-15);
    for (double el : {-80.0, -10.0, 0.0, 5.0, 45.0, 89.9}) {
        for (double az : {0.0, 10.0, 90.0, 180.0, 269.0, 359.5}) {
            const HorizonAngles a = horizon_angles(horizon_direction(el * kRadPerDeg, az * kRadPerDeg));
            EXPECT_NEAR(a.elevation_rad / kRadPerDeg, el, 1e-10);
            EXPECT_NEAR(a.azimuth_rad / kRadPerDeg, az, 1e-10);
            // Image column: u_deg = 90 + azimuth (mod 360); elevation = 90 − 180 v.
            const auto [u, v] = equirect_uv(horizon_direction(el * kRadPerDeg, az * kRadPerDeg));
            EXPECT_NEAR(std::remainder(360 * u - 90 - az, 360.0), 0, 1e-9) << el << " " << az;
            EXPECT_NEAR(90 - 180 * v, el, 1e-9);
        }
    }
    EXPECT_EQ(horizon_angles({0, 0, 1}).azimuth_rad, 0);
}

TEST(SolarPosition, DayOfYear) {
    EXPECT_EQ(day_of_year(2023, 1, 1), 1);
    EXPECT_EQ(day_of_year(2023, 6, 21), 172);
    EXPECT_EQ(day_of_year(2024, 12, 31), 366);
    EXPECT_EQ(day_of_year(2023, 12, 31), 365);
}

TEST(SolarPosition, RejectsBadInput) {
    SolarSite o;
    auto expect_bad = [&](DateTime t, const SolarSite& where, const char* word) {
        auto p = solar_position(t, where);
        ASSERT_FALSE(p) << t.to_string();
        EXPECT_EQ(p.error().code, ErrorCode::InvalidArgument);
        EXPECT_NE(p.error().message.find(word), std::string::npos) << p.error().message;
    };
    expect_bad({2023, 13, 1, 12, 0, 0, 0}, o, "month");
    expect_bad({2023, 4, 31, 12, 0, 0, 0}, o, "day");
    expect_bad({2023, 2, 29, 12, 0, 0, 0}, o, "day");
    expect_bad({2023, 1, 1, 24, 0, 0, 0}, o, "hour");
    expect_bad({2023, 1, 1, 12, 60, 0, 0}, o, "minute");
    expect_bad({2023, 1, 1, 12, 0, NAN, 0}, o, "second");
    expect_bad({2023, 1, 1, 12, 0, 0, 15}, o, "UTC offset");
    expect_bad({2300, 1, 1, 12, 0, 0, 0}, o, "year");
    SolarSite bad = o;
    bad.latitude_deg = 91;
    expect_bad({2023, 1, 1, 12, 0, 0, 0}, bad, "latitude");
    bad = o;
    bad.longitude_deg = NAN;
    expect_bad({2023, 1, 1, 12, 0, 0, 0}, bad, "longitude");
    bad = o;
    bad.pressure_mbar = 0;
    expect_bad({2023, 1, 1, 12, 0, 0, 0}, bad, "pressure");
    EXPECT_TRUE(solar_position({2024, 2, 29, 23, 59, 60.5, 0}, o));  // leap day, leap second
}

}  // namespace
}  // namespace brdfkit
