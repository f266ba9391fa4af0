// cie_sky.cpp — the 15 CIE standard general skies as formulas and as equirect images (see
// cie_sky.h for the formulas, the units and how the sun disc is put into pixels).
#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/solar_position.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unordered_map>
#include <vector>

namespace brdfkit {
namespace {

constexpr Logger kLog("daylight");

// ISO 15469:2004 / CIE S 011/E:2003, Table 1 (docs/sky.md, "The skies"): a, b, c, d, e per type.
constexpr CieSkyCoefficients kCoefficients[kCieSkyTypes] = {
    {4.0, -0.70, 0, -1.0, 0.00},   {4.0, -0.70, 2, -1.5, 0.15},  {1.1, -0.8, 0, -1.0, 0.00},
    {1.1, -0.8, 2, -1.5, 0.15},    {0, -1.0, 0, -1.0, 0.00},     {0, -1.0, 2, -1.5, 0.15},
    {0, -1.0, 5, -2.5, 0.30},      {0, -1.0, 10, -3.0, 0.45},    {-1.0, -0.55, 2, -1.5, 0.15},
    {-1.0, -0.55, 5, -2.5, 0.30},  {-1.0, -0.55, 10, -3.0, 0.45}, {-1.0, -0.32, 10, -3.0, 0.45},
    {-1.0, -0.32, 16, -3.0, 0.30}, {-1.0, -0.15, 16, -3.0, 0.30}, {-1.0, -0.15, 24, -2.8, 0.15},
};

constexpr const char* kDescriptions[kCieSkyTypes] = {
    "CIE standard overcast sky, steep luminance gradation towards zenith, azimuthal uniformity",
    "overcast, steep luminance gradation and slight brightening towards the sun",
    "overcast, moderately graded with azimuthal uniformity",
    "overcast, moderately graded and slight brightening towards the sun",
    "sky of uniform luminance",
    "partly cloudy sky, no gradation towards zenith, slight brightening towards the sun",
    "partly cloudy sky, no gradation towards zenith, brighter circumsolar region",
    "partly cloudy sky, no gradation towards zenith, distinct solar corona",
    "partly cloudy, with the obscured sun",
    "partly cloudy, with brighter circumsolar region",
    "white-blue sky with distinct solar corona",
    "CIE standard clear sky, low luminance turbidity",
    "CIE standard clear sky, polluted atmosphere",
    "cloudless turbid sky with broad solar corona",
    "white-blue turbid sky with broad solar corona",
};

void check_type(int type) { BRDFKIT_CHECK_MSG(type >= 1 && type <= kCieSkyTypes, "CIE sky type " << type); }

// Gauss–Legendre nodes and weights on [0, 1] (Newton on P_n; n small, computed once).
struct GaussLegendre {
    std::vector<double> x, w;
    explicit GaussLegendre(int n) {
        for (int i = 0; i < n; ++i) {
            double z = std::cos(kPi * (i + 0.75) / (n + 0.5)), dp = 0;
            for (int it = 0; it < 100; ++it) {
                double p0 = 1, p1 = z;
                for (int k = 2; k <= n; ++k) {
                    const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n * (z * p1 - p0) / (z * z - 1);
                const double dz = p1 / dp;
                z -= dz;
                if (std::abs(dz) < 1e-15) break;
            }
            x.push_back(0.5 * (1 - z));
            w.push_back(1.0 / ((1 - z * z) * dp * dp));  // 2 / ((1 − z²) P'²) halved for [0, 1]
        }
    }
};

Unexpected invalid(const std::string& what) { return unexpected(ErrorCode::InvalidArgument, "CIE sky: " + what); }

}  // namespace

std::string CieSkyCoefficients::to_string() const {
    char buf[128];
    std::snprintf(buf, sizeof buf, "a=%g b=%g c=%g d=%g e=%g", a, b, c, d, e);
    return buf;
}

Result<CieSkyCoefficients> cie_sky_coefficients(int type) {
    if (type < 1 || type > kCieSkyTypes)
        return invalid(str("type ", type, " is not one of the 15 standard general skies (1-15)"));
    return kCoefficients[type - 1];
}

const char* to_string(SkyClass sky_class) {
    switch (sky_class) {
        case SkyClass::Overcast: return "overcast";
        case SkyClass::PartlyCloudy: return "partly cloudy";
        case SkyClass::Clear: return "clear";
    }
    return "?";
}

SkyClass cie_sky_class(int type) {
    check_type(type);
    if (type <= 5) return SkyClass::Overcast;
    if (type <= 10) return SkyClass::PartlyCloudy;
    return SkyClass::Clear;
}

bool cie_sky_has_visible_sun(int type) {
    check_type(type);
    return type >= 6 && type != 9;
}

const char* cie_sky_description(int type) {
    check_type(type);
    return kDescriptions[type - 1];
}

double cie_gradation(const CieSkyCoefficients& k, double cos_zenith) {
    // b < 0 for every type, so exp(b / cos Z) -> 0 at the horizon: the limit 1 is exact there
    // and avoids 0 / 0 at cos Z = 0.
    if (cos_zenith <= 0) return 1.0;
    return 1.0 + k.a * std::exp(k.b / cos_zenith);
}

double cie_indicatrix(const CieSkyCoefficients& k, double chi) {
    const double cc = std::cos(chi);
    return 1.0 + k.c * (std::exp(k.d * chi) - std::exp(k.d * kPi / 2)) + k.e * cc * cc;
}

namespace {
// The formula with its sun-dependent constants precomputed, for the per-pixel loops. The angle
// chi is 2 atan2(|d − s|, |d + s|) from componentwise differences (accurate at 0 and pi), and
// cos² chi is (d·s)², so a pixel costs one exp, one atan2 and two square roots.
struct SkyEvaluator {
    CieSkyCoefficients k;
    Vec3d sun;
    double exp_d_half_pi = 0, inv_norm = 0;

    SkyEvaluator(const CieSkyCoefficients& coeffs, const Vec3d& sun_dir) : k(coeffs), sun(sun_dir) {
        exp_d_half_pi = std::exp(k.d * kPi / 2);
        inv_norm = 1.0 / (cie_indicatrix(k, angle_between(sun, Vec3d{0, 0, 1})) * cie_gradation(k, 1.0));
    }
    double indicatrix(const Vec3d& d) const {
        const Vec3d m = d - sun, p = d + sun;
        const double chi = 2 * std::atan2(std::sqrt(dot(m, m)), std::sqrt(dot(p, p)));
        const double cc = dot(d, sun);
        return 1.0 + k.c * (std::exp(k.d * chi) - exp_d_half_pi) + k.e * cc * cc;
    }
    // L / Lz given the element's gradation (which depends on its zenith angle only).
    double relative(const Vec3d& d, double gradation) const { return indicatrix(d) * gradation * inv_norm; }
};
}  // namespace

double cie_relative_luminance(const CieSkyCoefficients& k, const Vec3d& element_dir, const Vec3d& sun_dir) {
    const SkyEvaluator ev(k, sun_dir);
    return ev.relative(element_dir, cie_gradation(k, element_dir.z));
}

double cie_sky_horizontal_illuminance_ratio(const CieSkyCoefficients& k, const Vec3d& sun_dir) {
    // Composite Gauss–Legendre in mu = cos Z (64 panels × 8 nodes; the indicatrix has a cusp at
    // the sun, so panels rather than one high order) and the midpoint rule in azimuth, which
    // converges fast for a smooth periodic integrand. ∫ L/Lz cos Z dω = ∫∫ L/Lz mu dmu dphi.
    static const GaussLegendre gl(8);
    const SkyEvaluator ev(k, sun_dir);
    constexpr int kPanels = 64, kAzimuth = 720;
    double total = 0;
    for (int p = 0; p < kPanels; ++p) {
        for (size_t i = 0; i < gl.x.size(); ++i) {
            const double mu = (p + gl.x[i]) / kPanels;
            const double s = std::sqrt(std::max(0.0, 1 - mu * mu));
            const double gradation = cie_gradation(k, mu);
            double ring = 0;
            for (int j = 0; j < kAzimuth; ++j) {
                const double phi = 2 * kPi * (j + 0.5) / kAzimuth;
                ring += ev.relative({s * std::cos(phi), s * std::sin(phi), mu}, gradation);
            }
            total += gl.w[i] / kPanels * mu * ring * (2 * kPi / kAzimuth);
        }
    }
    return total;
}

double clear_sky_zenith_luminance(double sun_elevation_rad, double turbidity) {
    const double h = std::clamp(sun_elevation_rad, 0.0, 80.0 * kRadPerDeg);
    return 1000.0 * ((1.376 * turbidity - 1.81) * std::tan(h) + 0.38);
}

double overcast_sky_zenith_luminance(double sun_elevation_rad) {
    return 1000.0 * (8.6 * std::sin(std::max(0.0, sun_elevation_rad)) + 0.123);
}

DaylightAvailability ies_daylight_availability(SkyClass sky_class, double sun_elevation_rad, int day_of_year) {
    DaylightAvailability d;
    const double sh = std::sin(std::clamp(sun_elevation_rad, 0.0, kPi / 2));
    const double ext = 127.5e3 * (1 + 0.034 * std::cos(2 * kPi * (day_of_year - 2) / 365.0));
    switch (sky_class) {
        case SkyClass::Clear:
            if (sh > 0) d.direct_normal_lux = ext * std::exp(-0.21 / sh);
            d.diffuse_horizontal_lux = 1000.0 * (0.8 + 15.5 * std::sqrt(sh));
            break;
        case SkyClass::PartlyCloudy:
            if (sh > 0) d.direct_normal_lux = ext * std::exp(-0.80 / sh);
            d.diffuse_horizontal_lux = 1000.0 * (0.3 + 45.0 * sh);
            break;
        case SkyClass::Overcast: d.diffuse_horizontal_lux = 1000.0 * (0.3 + 21.0 * sh); break;
    }
    d.direct_horizontal_lux = d.direct_normal_lux * sh;
    return d;
}

std::string CieSkyImage::to_string() const {
    const HorizonAngles a = horizon_angles(sun_dir);
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%dx%d CIE sky, sun elevation %.4f deg azimuth %.4f deg, Lz %.6g cd/m2, %s, E_sun %.6g lx "
                  "(horizontal), E_sky %.6g lx, ground %.6g cd/m2, dynamic range %.6g",
                  image.width, image.height, a.elevation_rad / kRadPerDeg, a.azimuth_rad / kRadPerDeg, zenith_luminance_cd_m2,
                  has_sun_disc ? ("sun disc " + std::to_string(sun_luminance_cd_m2) + " cd/m2").c_str() : "no sun disc",
                  sun_horizontal_lux, sky_horizontal_lux, ground_luminance_cd_m2, dynamic_range);
    return buf;
}

namespace {

// The options' domains, in the order cie_sky.h lists its errors.
Result<void> check_sky_options(const CieSkyOptions& o) {
    if (auto coeffs = cie_sky_coefficients(o.type); !coeffs) return coeffs.error();
    const double h = o.sun_elevation_rad;
    if (!(h >= 0 && h <= kPi / 2 + 1e-12))
        return invalid(str("sun elevation ", h / kRadPerDeg,
                           " deg is outside [0, 90]: the standard skies are defined for a sun above the horizon"));
    if (!std::isfinite(o.sun_azimuth_rad)) return invalid("sun azimuth is not finite");
    if (o.width < 8 || o.width > 23170 || o.width % 2 != 0)
        return invalid(str("width ", o.width,
                           " must be even and in [8, 23170] (height = width/2 puts the horizon on a row boundary)"));
    if (!(o.ground_albedo >= 0 && o.ground_albedo <= 1))
        return invalid(str("ground albedo ", o.ground_albedo, " is not in [0, 1]"));
    if (!(o.efficacy_lm_per_w > 0 && std::isfinite(o.efficacy_lm_per_w)))
        return invalid(str("luminous efficacy ", o.efficacy_lm_per_w, " lm/W must be positive"));
    if (o.day_of_year < 1 || o.day_of_year > 366) return invalid(str("day of year ", o.day_of_year, " is not in 1-366"));
    if (o.zenith_luminance_cd_m2 && !(*o.zenith_luminance_cd_m2 > 0 && std::isfinite(*o.zenith_luminance_cd_m2)))
        return invalid(str("zenith luminance ", *o.zenith_luminance_cd_m2, " cd/m2 must be positive and finite"));
    if (!(o.turbidity >= 1.7 && o.turbidity <= 20))
        return invalid(str("turbidity ", o.turbidity,
                           " is not in [1.7, 20] (below 1.7 the clear-sky zenith formula turns negative)"));
    if (o.sun_normal_illuminance_lux &&
        !(*o.sun_normal_illuminance_lux >= 0 && std::isfinite(*o.sun_normal_illuminance_lux)))
        return invalid(str("sun illuminance ", *o.sun_normal_illuminance_lux, " lx must be >= 0 and finite"));
    if (!cie_sky_has_visible_sun(o.type) && o.sun_normal_illuminance_lux && *o.sun_normal_illuminance_lux > 0)
        return invalid(str("type ", o.type, " (", cie_sky_description(o.type),
                           ") has no visible sun, so a sun illuminance cannot be given"));
    return {};
}

// The zenith luminance: given, or by the class's rule (CieSkyOptions::zenith_luminance_cd_m2).
double zenith_luminance(const CieSkyOptions& o, const CieSkyCoefficients& k, const Vec3d& sun, SkyClass cls,
                        const DaylightAvailability& ies) {
    const double h = o.sun_elevation_rad;
    if (o.zenith_luminance_cd_m2) return *o.zenith_luminance_cd_m2;
    if (o.ies_levels || cls == SkyClass::PartlyCloudy)
        return ies.diffuse_horizontal_lux / cie_sky_horizontal_illuminance_ratio(k, sun);
    if (cls == SkyClass::Clear) {
        if (h > 80 * kRadPerDeg)
            kLog.warning(str("CIE sky: the clear-sky zenith luminance formula diverges toward a zenith sun; "
                             "evaluated at 80 deg instead of ", h / kRadPerDeg, " deg"));
        return clear_sky_zenith_luminance(h, o.turbidity);
    }
    return overcast_sky_zenith_luminance(h);
}

// Sky layer: the formula at each pixel centre of the upper `sky_rows` rows, returning the
// layer's horizontal illuminance. Rows are independent; the per-row sums are added in order
// afterwards so the result does not depend on the thread schedule.
double paint_sky_layer(HdrImage& img, const CieSkyCoefficients& k, const SkyEvaluator& ev, double lz, double eff,
                       int sky_rows) {
    const int w = img.width, hgt = img.height;
    std::vector<double> row_eh(size_t(sky_rows), 0.0);
    tbb::parallel_for(tbb::blocked_range<int>(0, sky_rows), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y != r.end(); ++y) {
            const double omega = equirect_pixel_solid_angle(y, w, hgt);
            const double cos_z = equirect_direction(0.5, (y + 0.5) / hgt).z;
            const double gradation = cie_gradation(k, cos_z);
            double sum = 0;
            for (int x = 0; x < w; ++x) {
                const Vec3d d = equirect_direction((x + 0.5) / w, (y + 0.5) / hgt);
                const float v = float(lz * ev.relative(d, gradation) / eff);
                img.at(x, y, 0) = img.at(x, y, 1) = img.at(x, y, 2) = v;
                sum += double(v) * eff * cos_z * omega;
            }
            row_eh[size_t(y)] = sum;
        }
    });
    double total = 0;
    for (double s : row_eh) total += s;
    return total;
}

// The sun disc supersampled on a symmetric grid in its tangent plane (gnomonic coordinates
// x, y; dω = dx dy / (1 + ρ²)^{3/2}, cos α = (1 + ρ²)^{-1/2}): the points in front of the
// ground with their (u, v) and dω, and Σ dω cos α over the whole disc, hidden part included.
struct SunDiscGrid {
    struct Point {
        double u, v, q;
    };
    std::vector<Point> points;
    double norm = 0;
};

SunDiscGrid sample_sun_disc(const Vec3d& sun, int hgt) {
    const double r = kSunAngularRadiusDeg * kRadPerDeg;
    const Vec3d helper = std::abs(sun.z) < 0.9 ? Vec3d{0, 0, 1} : Vec3d{1, 0, 0};
    const Vec3d e1 = normalize(cross(helper, sun)), e2 = cross(sun, e1);
    const double row_angle = kPi / hgt;
    // At least 256 × 256: the points inside the circle then match its area to ~1e-3, so the
    // disc interior has L_sun (the normalisation keeps the total exact in any case).
    const int n = std::clamp(int(std::ceil(2 * r / (row_angle / 8))), 256, 2048);
    const double tan_r = std::tan(r);
    SunDiscGrid grid;
    for (int i = 0; i < n; ++i) {
        const double px = (-1 + (2 * i + 1.0) / n) * tan_r;
        for (int j = 0; j < n; ++j) {
            const double py = (-1 + (2 * j + 1.0) / n) * tan_r;
            const double rho2 = px * px + py * py;
            if (rho2 > tan_r * tan_r) continue;
            const double domega = 1.0 / std::pow(1 + rho2, 1.5);
            grid.norm += domega / std::sqrt(1 + rho2);
            const Vec3d d = normalize(sun + px * e1 + py * e2);
            if (d.z <= 0) continue;  // behind the ground
            const auto [u, v] = equirect_uv(d);
            grid.points.push_back({u, v, domega});
        }
    }
    return grid;
}

// Each point's energy Q_i = dω_i × `scale` splatted bilinearly in (u, v) into the sky rows:
// pixel index -> Q (lux · sr / sr = cd/m² · sr).
std::unordered_map<size_t, double> splat_sun_energy(const SunDiscGrid& grid, double scale, int w, int hgt,
                                                    int sky_rows) {
    std::unordered_map<size_t, double> energy;
    for (const SunDiscGrid::Point& p : grid.points) {
        const double q = p.q * scale;
        const double fx = p.u * w - 0.5, fy = p.v * hgt - 0.5;
        const int x0 = int(std::floor(fx));
        const double tx = fx - x0;
        int y0 = int(std::floor(fy));
        double ty = fy - y0;
        // Keep the splat inside the sky rows: above the first row centre all goes to row 0,
        // below the last sky row's centre all to that row (never into the ground).
        if (y0 < 0) {
            y0 = 0;
            ty = 0;
        }
        if (y0 >= sky_rows - 1) {
            y0 = sky_rows - 1;
            ty = 0;
        }
        const int xa = ((x0 % w) + w) % w, xb = (xa + 1) % w;
        const int ya = y0, yb = std::min(y0 + 1, sky_rows - 1);
        energy[size_t(ya) * size_t(w) + size_t(xa)] += q * (1 - tx) * (1 - ty);
        energy[size_t(ya) * size_t(w) + size_t(xb)] += q * tx * (1 - ty);
        energy[size_t(yb) * size_t(w) + size_t(xa)] += q * (1 - tx) * ty;
        energy[size_t(yb) * size_t(w) + size_t(xb)] += q * tx * ty;
    }
    return energy;
}

// Sun layer: the disc's points, their energies normalised so that Σ Q_i cos α_i = E_n exactly
// (the grid's ragged edge would otherwise miss the disc's area by O(1/n)), splatted and added
// to the sky. Returns the layer's horizontal illuminance as stored (after float rounding), so
// it matches what a reader of the file finds.
double add_sun_layer(HdrImage& img, const Vec3d& sun, double sun_normal_lux, double eff, int sky_rows) {
    const int w = img.width, hgt = img.height;
    const SunDiscGrid grid = sample_sun_disc(sun, hgt);
    double sun_horizontal_lux = 0;
    for (const auto& [index, q] : splat_sun_energy(grid, sun_normal_lux / grid.norm, w, hgt, sky_rows)) {
        if (q <= 0) continue;
        const int x = int(index % size_t(w)), y = int(index / size_t(w));
        const double omega = equirect_pixel_solid_angle(y, w, hgt);
        const float add = float(q / omega / eff);
        const float before = img.at(x, y, 0);
        const float after = before + add;
        img.at(x, y, 0) = img.at(x, y, 1) = img.at(x, y, 2) = after;
        const Vec3d d = equirect_direction((x + 0.5) / w, (y + 0.5) / hgt);
        sun_horizontal_lux += (double(after) - double(before)) * eff * omega * d.z;
    }
    return sun_horizontal_lux;
}

// The extremes over all pixels and the dynamic range they give.
void set_luminance_range(CieSkyImage& out, const HdrImage& img, double eff) {
    double lo = HUGE_VAL, hi = 0;
    for (size_t i = 0; i < img.pixels.size(); i += 3) {
        lo = std::min(lo, double(img.pixels[i]));
        hi = std::max(hi, double(img.pixels[i]));
    }
    out.min_luminance_cd_m2 = lo * eff;
    out.max_luminance_cd_m2 = hi * eff;
    out.dynamic_range = std::max(out.max_luminance_cd_m2, 1.0) / std::max(out.min_luminance_cd_m2, 1.0);
}

}  // namespace

Result<CieSkyImage> make_cie_sky(const CieSkyOptions& o) {
    BRDFKIT_TRY(check_sky_options(o));
    const CieSkyCoefficients k = cie_sky_coefficients(o.type).value();
    const double h = o.sun_elevation_rad;
    CieSkyImage out;
    const Vec3d sun = normalize(horizon_direction(h, o.sun_azimuth_rad));
    out.sun_dir = sun;
    const SkyClass cls = cie_sky_class(o.type);
    const DaylightAvailability ies = ies_daylight_availability(cls, h, o.day_of_year);
    out.zenith_luminance_cd_m2 = zenith_luminance(o, k, sun, cls, ies);
    out.sun_normal_lux = cie_sky_has_visible_sun(o.type) ? o.sun_normal_illuminance_lux.value_or(ies.direct_normal_lux) : 0.0;
    out.has_sun_disc = out.sun_normal_lux > 0;

    const int w = o.width, hgt = o.width / 2, sky_rows = hgt / 2;
    const double eff = o.efficacy_lm_per_w;
    HdrImage img(w, hgt, 3);
    out.sky_horizontal_lux = paint_sky_layer(img, k, SkyEvaluator(k, sun), out.zenith_luminance_cd_m2, eff, sky_rows);
    if (out.has_sun_disc) {
        const double sin_r = std::sin(kSunAngularRadiusDeg * kRadPerDeg);
        out.sun_luminance_cd_m2 = out.sun_normal_lux / (kPi * sin_r * sin_r);
        out.sun_horizontal_lux = add_sun_layer(img, sun, out.sun_normal_lux, eff, sky_rows);
    }
    // Ground: Lambertian under the image's own sky + sun.
    out.ground_luminance_cd_m2 = o.ground_albedo * (out.sky_horizontal_lux + out.sun_horizontal_lux) / kPi;
    const float ground = float(out.ground_luminance_cd_m2 / eff);
    for (int y = sky_rows; y < hgt; ++y)
        for (int x = 0; x < w; ++x) img.at(x, y, 0) = img.at(x, y, 1) = img.at(x, y, 2) = ground;
    set_luminance_range(out, img, eff);
    out.image = std::move(img);
    kLog.debug(str("CIE sky type ", o.type, ": ", out.to_string()));
    return out;
}

}  // namespace brdfkit
