// solar_position.cpp — Meeus ch. 7/12/13/25 (the NOAA calculator's algorithm) with SPA's
// refraction; see solar_position.h for the sources, the accuracy and the frame.
#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/daylight/solar_position.h>

#include <cmath>
#include <cstdio>

namespace brdfkit {
namespace {


double sind(double deg) { return std::sin(deg * kRadPerDeg); }
double cosd(double deg) { return std::cos(deg * kRadPerDeg); }
// Angle in [0, 360).
double wrap360(double deg) {
    double r = std::fmod(deg, 360.0);
    if (r < 0) r += 360.0;
    return r >= 360.0 ? 0.0 : r;
}
// Angle in (−180, 180].
double wrap180(double deg) {
    double r = wrap360(deg);
    return r > 180.0 ? r - 360.0 : r;
}

bool is_leap(int year) { return (year % 4 == 0 && year % 100 != 0) || year % 400 == 0; }
int days_in_month(int year, int month) {
    static constexpr int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    return month == 2 && is_leap(year) ? 29 : kDays[month - 1];
}

// Julian day (Meeus ch. 7, Gregorian calendar) of year/month/day with a fractional day.
double julian_day(int year, int month, double day) {
    if (month <= 2) {
        year -= 1;
        month += 12;
    }
    const double a = std::floor(year / 100.0);
    const double b = 2 - a + std::floor(a / 4);
    return std::floor(365.25 * (year + 4716)) + std::floor(30.6001 * (month + 1)) + day + b - 1524.5;
}

Unexpected invalid(const std::string& what) {
    return unexpected(ErrorCode::InvalidArgument, "solar position: " + what);
}

Result<void> validate(const DateTime& t, const SolarSite& o) {
    if (t.year < 1900 || t.year > 2100)
        return invalid(str("year ", t.year, " is outside [1900, 2100], where the algorithm's stated accuracy holds"));
    if (t.month < 1 || t.month > 12) return invalid(str("month ", t.month, " is not in 1-12"));
    if (t.day < 1 || t.day > days_in_month(t.year, t.month))
        return invalid(str("day ", t.day, " does not exist in ", t.year, "-", t.month));
    if (t.hour < 0 || t.hour > 23) return invalid(str("hour ", t.hour, " is not in 0-23"));
    if (t.minute < 0 || t.minute > 59) return invalid(str("minute ", t.minute, " is not in 0-59"));
    if (!(t.second >= 0 && t.second < 61)) return invalid(str("second ", t.second, " is not in [0, 61)"));
    if (!(t.utc_offset_hours >= -14 && t.utc_offset_hours <= 14))
        return invalid(str("UTC offset ", t.utc_offset_hours, " h is not in [-14, 14]"));
    if (!(o.latitude_deg >= -90 && o.latitude_deg <= 90))
        return invalid(str("latitude ", o.latitude_deg, " deg is not in [-90, 90]"));
    if (!(o.longitude_deg >= -180 && o.longitude_deg <= 180))
        return invalid(str("longitude ", o.longitude_deg, " deg is not in [-180, 180] (east positive)"));
    if (!std::isfinite(o.elevation_m) || o.elevation_m < -500 || o.elevation_m > 10000)
        return invalid(str("site elevation ", o.elevation_m, " m is not in [-500, 10000]"));
    if (!(o.pressure_mbar > 0 && o.pressure_mbar <= 1200))
        return invalid(str("pressure ", o.pressure_mbar, " mbar is not in (0, 1200]"));
    if (!(o.temperature_c > -100 && o.temperature_c < 80))
        return invalid(str("temperature ", o.temperature_c, " C is not in (-100, 80)"));
    if (!(std::abs(o.delta_t_s) <= 300)) return invalid(str("delta T ", o.delta_t_s, " s is not in [-300, 300]"));
    return {};
}

}  // namespace

std::string DateTime::to_string() const {
    char buf[96];
    const double off = std::abs(utc_offset_hours);
    const int off_h = int(off), off_m = int(std::lround((off - off_h) * 60));
    std::snprintf(buf, sizeof buf, "%04d-%02d-%02d %02d:%02d:%06.3f UTC%c%02d:%02d", year, month, day, hour, minute,
                  second, utc_offset_hours < 0 ? '-' : '+', off_h, off_m);
    return buf;
}

Vec3d SolarPosition::direction() const { return horizon_direction(elevation_deg * kRadPerDeg, azimuth_deg * kRadPerDeg); }

std::string SolarPosition::to_string() const {
    char buf[160];
    std::snprintf(buf, sizeof buf, "elevation %.4f deg, azimuth %.4f deg (from north, clockwise)", elevation_deg,
                  azimuth_deg);
    return buf;
}

Result<SolarPosition> solar_position(const DateTime& when, const SolarSite& where) {
    BRDFKIT_TRY(validate(when, where));
    SolarPosition p;
    const double day_fraction =
        (when.hour + when.minute / 60.0 + when.second / 3600.0 - when.utc_offset_hours) / 24.0;
    const double jd = julian_day(when.year, when.month, when.day + day_fraction);
    p.julian_day = jd;
    // Dynamical time for the sun's coordinates, universal time for the Earth's rotation.
    const double jde = jd + where.delta_t_s / 86400.0;
    const double t = (jde - 2451545.0) / 36525.0;
    const double t_ut = (jd - 2451545.0) / 36525.0;

    // Meeus ch. 25 (lower accuracy), all in degrees.
    const double l0 = wrap360(280.46646 + t * (36000.76983 + t * 0.0003032));   // mean longitude
    const double m = 357.52911 + t * (35999.05029 - t * 0.0001537);             // mean anomaly
    const double e = 0.016708634 - t * (0.000042037 + t * 0.0000001267);       // eccentricity
    const double c = (1.914602 - t * (0.004817 + t * 0.000014)) * sind(m) + (0.019993 - t * 0.000101) * sind(2 * m) +
                     0.000289 * sind(3 * m);                                      // equation of centre
    const double true_longitude = l0 + c;
    const double nu = m + c;
    p.earth_sun_distance_au = 1.000001018 * (1 - e * e) / (1 + e * cosd(nu));
    const double omega = 125.04 - 1934.136 * t;  // longitude of the Moon's ascending node
    // Apparent longitude: aberration (−20.4898"/R ≈ −0.00569°) and the main nutation term.
    const double lambda = true_longitude - 0.00569 - 0.00478 * sind(omega);
    // Mean obliquity (Meeus eq. 22.2) and the apparent one (eq. 25.8).
    const double eps0 = 23.0 + (26.0 + (21.448 - t * (46.8150 + t * (0.00059 - t * 0.001813))) / 60.0) / 60.0;
    const double eps = eps0 + 0.00256 * cosd(omega);
    p.right_ascension_deg = wrap360(std::atan2(cosd(eps) * sind(lambda), cosd(lambda)) / kRadPerDeg);
    // atan2 form of asin(sin ε sin λ): accurate everywhere.
    const double sin_dec = sind(eps) * sind(lambda);
    p.declination_deg = std::atan2(sin_dec, std::sqrt(std::max(0.0, 1 - sin_dec * sin_dec))) / kRadPerDeg;

    // Nutation in longitude (Meeus ch. 22, the two largest terms) for the apparent sidereal time.
    const double delta_psi = (-17.20 * sind(omega) - 1.32 * sind(2 * l0)) / 3600.0;
    const double gmst = 280.46061837 + 360.98564736629 * (jd - 2451545.0) + t_ut * t_ut * (0.000387933 - t_ut / 38710000.0);
    const double gast = gmst + delta_psi * cosd(eps);
    const double h = wrap180(gast + where.longitude_deg - p.right_ascension_deg);
    p.hour_angle_deg = h;
    // Equation of time (Meeus eq. 28.1), in minutes of time.
    p.equation_of_time_min = 4.0 * wrap180(l0 - 0.0057183 - p.right_ascension_deg + delta_psi * cosd(eps));

    // Horizontal coordinates from the local east-north-up components (no asin/acos).
    const double phi = where.latitude_deg, dec = p.declination_deg;
    const double east = -cosd(dec) * sind(h);
    const double north = cosd(phi) * sind(dec) - sind(phi) * cosd(dec) * cosd(h);
    const double up = sind(phi) * sind(dec) + cosd(phi) * cosd(dec) * cosd(h);
    double elevation = std::atan2(up, std::hypot(east, north)) / kRadPerDeg;
    // Topocentric parallax: the sun's horizontal parallax 8.794" / R lowers it by ξ cos e.
    elevation -= 8.794 / 3600.0 / p.earth_sun_distance_au * cosd(elevation);
    p.geometric_elevation_deg = elevation;
    p.azimuth_deg = wrap360(std::atan2(east, north) / kRadPerDeg);
    // SPA eq. 42 (Saemundsson, scaled by pressure and temperature); SPA applies it while any part
    // of the sun can be above the refracted horizon, e0 >= −(0.26667° + 0.5667°).
    if (where.refraction && elevation >= -(0.26667 + 0.5667)) {
        elevation += (where.pressure_mbar / 1010.0) * (283.0 / (273.0 + where.temperature_c)) * 1.02 /
                     (60.0 * std::tan((elevation + 10.3 / (elevation + 5.11)) * kRadPerDeg));
    }
    p.elevation_deg = elevation;
    p.zenith_deg = 90.0 - elevation;
    return p;
}

int day_of_year(int year, int month, int day) {
    BRDFKIT_CHECK_MSG(month >= 1 && month <= 12 && day >= 1 && day <= days_in_month(year, month),
                      "invalid date " << year << "-" << month << "-" << day);
    int n = day;
    for (int i = 1; i < month; ++i) n += days_in_month(year, i);
    return n;
}

Vec3d horizon_direction(double elevation_rad, double azimuth_rad) {
    const double ch = std::cos(elevation_rad);
    return {std::sin(azimuth_rad) * ch, std::cos(azimuth_rad) * ch, std::sin(elevation_rad)};
}

HorizonAngles horizon_angles(const Vec3d& dir) {
    HorizonAngles a;
    const double horizontal = std::hypot(dir.x, dir.y);
    a.elevation_rad = std::atan2(dir.z, horizontal);
    if (horizontal > 0) {
        a.azimuth_rad = std::atan2(dir.x, dir.y);
        if (a.azimuth_rad < 0) a.azimuth_rad += 2 * kPi;
        if (a.azimuth_rad >= 2 * kPi) a.azimuth_rad = 0;
    }
    return a;
}

}  // namespace brdfkit
