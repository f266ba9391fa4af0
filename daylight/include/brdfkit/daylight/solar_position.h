// solar_position.h — where the sun is for a date, a time and a place, and how a compass
// direction (elevation above the horizon, azimuth from north) maps into brdfkit's world frame
// and its equirectangular images.
//
// Algorithm: the NOAA solar calculator's, i.e. Jean Meeus, "Astronomical Algorithms" (2nd ed.
// 1998), ch. 25 "Solar coordinates, lower accuracy" (geometric mean longitude and anomaly,
// equation of centre, aberration and nutation in longitude, mean obliquity with the nutation
// term), ch. 12 (Greenwich mean sidereal time) and ch. 13 (horizontal coordinates), plus the
// topocentric parallax of the sun (8.794" at 1 AU) and the atmospheric refraction of Reda &
// Andreas's SPA (NREL/TP-560-34302, eq. 42: Saemundsson's formula scaled by pressure and
// temperature). Stated accuracy (Meeus ch. 25): 0.01° in the sun's apparent longitude for
// 1950–2050; the test compares with the SPA paper's worked example (2003-10-17 12:30:30
// −7 h, 39.742476° N, 105.1786° W, 1830 m, 820 mbar, 11 °C, ΔT 67 s: zenith 50.11162°,
// azimuth 194.34024°) and agrees to better than 0.01° in both. Years outside [1900, 2100] are
// refused (the polynomials' ΔT and the stated accuracy do not reach there).
//
// World frame (z up as in docs/equirect.md): x = east, y = north, z = zenith — the local
// east-north-up frame, also Radiance's. A compass azimuth A (from north, clockwise seen from
// above, east = 90°) and an elevation h give
//   dir = (sin A cos h, cos A cos h, sin h),
// i.e. the equirect azimuth phi = atan2(y, x) = 90° − A and, with the equirect mapping
// phi_deg = 180 − u_deg, the image column u_deg = 90 + A (mod 360): north at u = 0.25, east at
// the image centre (u = 0.5), south at u = 0.75, west at the left/right edges. Angles in this
// header are degrees where the name says `_deg`, radians otherwise.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>

#include <string>

namespace brdfkit {

// A civil date and time. `utc_offset_hours` is the zone's offset from UTC (−7 for MST,
// +1 for CET); the instant is the local time minus the offset.
struct DateTime {
    int year = 2000, month = 1, day = 1;      // Gregorian calendar
    int hour = 12, minute = 0;                // 0–23, 0–59
    double second = 0;                        // [0, 61) (a leap second is accepted)
    double utc_offset_hours = 0;              // [−14, +14]

    std::string to_string() const;  // "2003-10-17 12:30:30 UTC-07:00"
};

// Where and under which atmosphere the sun is seen. Pressure and temperature only enter the
// refraction; elevation only the parallax (negligibly) — both as in the SPA.
struct SolarSite {
    double latitude_deg = 0;    // [−90, 90], north positive
    double longitude_deg = 0;   // [−180, 180], east positive (105.18° W is −105.18)
    double elevation_m = 0;     // above sea level
    double pressure_mbar = 1010;
    double temperature_c = 10;
    double delta_t_s = 69;      // TT − UT in seconds (69.2 s in 2023; 67 s in 2003)
    bool refraction = true;     // apparent (refracted) elevation; false: geometric (airless)
};

struct SolarPosition {
    double elevation_deg = 0;   // apparent elevation above the horizon (refracted if asked)
    double zenith_deg = 90;     // 90 − elevation_deg
    double azimuth_deg = 0;     // compass azimuth from north, clockwise (east 90°), [0, 360)
    double geometric_elevation_deg = 0;  // without refraction (with parallax)
    double declination_deg = 0;          // apparent (geocentric)
    double right_ascension_deg = 0;      // apparent (geocentric), [0, 360)
    double hour_angle_deg = 0;           // local, west positive, (−180, 180]
    double equation_of_time_min = 0;     // apparent − mean solar time, minutes
    double earth_sun_distance_au = 1;
    double julian_day = 0;               // UT Julian day of the instant

    Vec3d direction() const;  // unit world direction toward the sun (frame above)
    std::string to_string() const;  // "elevation 39.89°, azimuth 194.34° (from north, clockwise)"
};

// Errors: InvalidArgument naming the field (month 13, day 31 in April, hour 24, latitude 91°,
// year outside [1900, 2100], non-finite values, pressure <= 0 ...).
[[nodiscard]] Result<SolarPosition> solar_position(const DateTime& when, const SolarSite& where);

// Day of the year (1 Jan = 1, 31 Dec = 365 or 366) of a valid Gregorian date; for the daylight
// models' J. Aborts (BRDFKIT_CHECK) on an invalid date — validate with solar_position first.
int day_of_year(int year, int month, int day);

// Compass direction <-> world direction (frame at the top of this file). Radians.
Vec3d horizon_direction(double elevation_rad, double azimuth_rad);
struct HorizonAngles {
    double elevation_rad = 0;  // [−π/2, π/2]
    double azimuth_rad = 0;    // [0, 2π) from north, clockwise; 0 on the zenith/nadir
};
// `dir` need not be unit length but must be non-zero. Uses atan2 throughout (no asin near ±1).
HorizonAngles horizon_angles(const Vec3d& dir);

}  // namespace brdfkit
