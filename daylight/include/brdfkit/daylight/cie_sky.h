// cie_sky.h — the 15 CIE standard general skies (ISO 15469:2004 / CIE S 011/E:2003) with a
// 0.53° sun disc, in absolute units, as equirectangular HDR images; and the IES daylight-
// availability model that sets their default absolute levels.
//
// Relative luminance (docs/sky.md). Z = zenith angle of the sky element, Zs = of the sun,
// chi = angle between element and sun:
//   gradation  phi(Z) = 1 + a exp(b / cos Z)        (phi(pi/2) = 1: the limit, no division by 0)
//   indicatrix f(chi) = 1 + c (exp(d chi) − exp(d pi/2)) + e cos² chi
//   L / Lz     = f(chi) phi(Z) / (f(Zs) phi(0))
// Angles come from unit vectors by atan2 (angle_between), never acos of a dot product.
//
// Classes (SkyClass), by the standard's own descriptions of the types: 1–4 overcast, 5 "sky of
// uniform luminance", 6–10 partly cloudy, 11–15 clear to turbid. Type 5 is put with the
// overcast skies: a = 0 and c = e = 0, so it has neither gradation nor any brightening toward
// the sun — nothing in it says where the sun is or how strong it is, which is exactly the
// property that makes a sky "overcast" for the sun correction (no correction is applied).
//
// Visible sun disc (cie_sky_has_visible_sun): types 6, 7, 8, 10 and 11–15. Not types 1–5 (the
// sun is behind the overcast; types 2 and 4 only brighten toward it) and not type 9, which the
// standard describes as "partly cloudy with the obscured sun".
//
// Image (make_cie_sky): world frame of solar_position.h (x east, y north, z up) in the
// equirect convention of hdr_image.h / docs/equirect.md; width W even, height W/2, so the
// horizon is the boundary between rows H/2 − 1 and H/2. Grey pixels (R = G = B), each
// value = luminance / efficacy: with the default 179 lm/W the pixels are radiance in W/(sr·m²)
// the way Radiance reads them back (Y = 0.2126 R + 0.7152 G + 0.0722 B = L / 179);
// efficacy 1 writes cd/m² directly.
//  - sky pixels: Lz · L/Lz at the pixel centre (the luminance varies smoothly on the pixel
//    scale; the sky's E_h from the pixels matches the integral of the formula to ~1e-4);
//  - sun disc (radius 0.265°, uniform radiance L_sun = E_n / (pi sin² r), so that it gives
//    E_n on a plane normal to it): its footprint is supersampled on a fine grid of the disc
//    (spacing at most 1/8 of a pixel row, at least 256 × 256 points) and each point's energy
//    L_sun dω is splatted bilinearly in (u, v) to the four nearest pixel centres. That puts
//    the disc's exact solid-angle integral into the pixels it covers (and, for a disc smaller
//    than a pixel, into the neighbours needed) while keeping its energy-weighted mean direction
//    on the true sun direction: the image's own Σ L dω cos θ of the sun equals E_n sin h to a
//    few 1e-5 at any width, the luminance-weighted centroid lies on the true direction, and a
//    disc wider than a pixel keeps its flat interior with a one-pixel soft edge. The part of a
//    disc below the horizon (a sun lower than 0.265°) is dropped, as the ground hides it.
//  - ground (rows below the horizon): Lambertian, L_ground = albedo · E_h / pi with E_h the
//    image's own horizontal illuminance of sky plus sun.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/hdr_image.h>

#include <array>
#include <optional>
#include <string>

namespace brdfkit {

inline constexpr int kCieSkyTypes = 15;
inline constexpr double kSunAngularRadiusDeg = 0.265;       // 0.53° diameter (docs/design.md#numbers)
inline constexpr double kRadianceEfficacyLmPerW = 179.0;    // Radiance's luminous efficacy

// Gradation (a, b) and indicatrix (c, d, e) parameters of one standard sky type.
struct CieSkyCoefficients {
    double a = 0, b = 0, c = 0, d = 0, e = 0;
    std::string to_string() const;  // "a=-1 b=-0.32 c=10 d=-3 e=0.45"
};

// Errors: InvalidArgument unless 1 <= type <= 15.
[[nodiscard]] Result<CieSkyCoefficients> cie_sky_coefficients(int type);

enum class SkyClass { Overcast, PartlyCloudy, Clear };
const char* to_string(SkyClass sky_class);  // "overcast", "partly cloudy", "clear"
// Class of a type (header comment). Aborts (BRDFKIT_CHECK) unless 1 <= type <= 15.
SkyClass cie_sky_class(int type);
// Whether the type shows a sun disc (header comment). Aborts unless 1 <= type <= 15.
bool cie_sky_has_visible_sun(int type);
// The standard's one-line description, e.g. "CIE standard clear sky, low luminance turbidity".
const char* cie_sky_description(int type);

// phi(Z) for the cosine of the zenith angle; cos Z <= 0 (horizon and below) gives the limit 1.
double cie_gradation(const CieSkyCoefficients& k, double cos_zenith);
// f(chi) for the angle chi in [0, pi] (radians).
double cie_indicatrix(const CieSkyCoefficients& k, double chi);
// L / Lz for a sky element direction and the sun direction (both unit, z up). Elements below
// the horizon are evaluated with the horizon's gradation (cos Z clamped to 0); the sun may be
// anywhere above the horizon, including the zenith (f(Zs) = f(0) then).
double cie_relative_luminance(const CieSkyCoefficients& k, const Vec3d& element_dir, const Vec3d& sun_dir);

// E_h / Lz: the horizontal illuminance of the sky (upper hemisphere, no sun disc) per unit
// zenith luminance, in sr (∫ L/Lz cos Z dω), by Gauss–Legendre quadrature in cos Z times a
// midpoint rule in azimuth (64 panels × 8 nodes × 720 azimuths; ~1e-6 relative, the
// indicatrix's cusp at the sun limits it). About 40 ms.
double cie_sky_horizontal_illuminance_ratio(const CieSkyCoefficients& k, const Vec3d& sun_dir);

// Zenith luminance models (cd/m², docs/sky.md), sun elevation h in radians (> 0):
//  clear (Karayel et al. 1984, as Radiance's gensky): (1.376 T − 1.81) tan h + 0.38 kcd/m².
//    tan h grows without bound toward the zenith, so h is capped at 80° (documented choice).
//  overcast (gensky): 8.6 sin h + 0.123 kcd/m².
double clear_sky_zenith_luminance(double sun_elevation_rad, double turbidity);
double overcast_sky_zenith_luminance(double sun_elevation_rad);

// IES daylight-availability model (IES Lighting Handbook, after Robbins 1986), klx → lux:
//   E_xt = 127.5 klx · [1 + 0.034 cos(2 pi (J − 2) / 365)]    (extraterrestrial, J day of year)
//   direct normal  E_dn = E_xt exp(−c / sin h),  c = 0.21 clear, 0.80 partly cloudy, none overcast
//   direct horiz.  E_sun = E_dn sin h
//   diffuse horiz. E_sky = A + B sin^C h klx: clear 0.8 + 15.5 sin^0.5 h, partly cloudy
//                  0.3 + 45.0 sin h, overcast 0.3 + 21.0 sin h.
// h <= 0 gives zero direct light and E_sky = A. These are the clear-day numbers of docs/sky.md's
// E_sun : E_sky table (there J = 172).
struct DaylightAvailability {
    double direct_normal_lux = 0;
    double direct_horizontal_lux = 0;
    double diffuse_horizontal_lux = 0;
    double ratio() const { return diffuse_horizontal_lux > 0 ? direct_horizontal_lux / diffuse_horizontal_lux : 0; }
};
DaylightAvailability ies_daylight_availability(SkyClass sky_class, double sun_elevation_rad, int day_of_year);

struct CieSkyOptions {
    int type = 12;                       // 1–15
    double sun_elevation_rad = 0.7854;   // [0, pi/2], apparent elevation
    double sun_azimuth_rad = 3.1416;     // compass azimuth from north, clockwise (solar_position.h)
    // Absolute level of the sky. If set: the zenith luminance in cd/m². Otherwise, by class:
    // clear → clear_sky_zenith_luminance(h, turbidity); overcast → overcast_sky_zenith_luminance(h);
    // partly cloudy → the Lz that makes the sky's E_h equal the IES partly cloudy diffuse E_sky.
    std::optional<double> zenith_luminance_cd_m2;
    // Unless zenith_luminance_cd_m2 is set: for every class, the Lz that makes the sky's E_h the
    // IES diffuse E_sky (as for partly cloudy skies), so that with the default sun (the IES DNI)
    // the map's E_sun : E_sky is the IES model's ratio — the sky the model correction restores.
    bool ies_levels = false;
    double turbidity = 2.45;             // Linke-like turbidity of the clear-sky Lz formula, >= 1.7
    // Direct-NORMAL illuminance of the sun disc in lux (a plane facing the sun; the horizontal
    // illuminance is this · sin h). Default: the IES model for the type's class and day_of_year.
    // Must be unset or 0 for types without a visible sun.
    std::optional<double> sun_normal_illuminance_lux;
    int day_of_year = 172;               // 1–366, for the IES model's extraterrestrial term
    double ground_albedo = 0.2;          // [0, 1], Lambertian ground below the horizon
    int width = 2048;                    // even, [8, 23170]; height = width / 2
    double efficacy_lm_per_w = kRadianceEfficacyLmPerW;  // pixel = luminance / efficacy, > 0
};

struct CieSkyImage {
    HdrImage image;                      // width × width/2 RGB, pixel = cd/m² / efficacy
    Vec3d sun_dir;                       // unit world direction toward the sun
    double zenith_luminance_cd_m2 = 0;
    bool has_sun_disc = false;
    double sun_luminance_cd_m2 = 0;      // uniform disc luminance E_n / (pi sin² r); 0 without a disc
    double sun_normal_lux = 0;           // E_n as requested (or modelled)
    // The image's own horizontal illuminances (lux), Σ Y·efficacy · cos θ · dω over the upper
    // hemisphere's pixels with pixel-centre cosines — what an HDRI analysis of the file finds.
    double sun_horizontal_lux = 0;       // the sun layer alone (≈ E_n sin h)
    double sky_horizontal_lux = 0;       // the sky layer alone
    double ground_luminance_cd_m2 = 0;   // albedo · (sun + sky E_h) / pi
    double min_luminance_cd_m2 = 0, max_luminance_cd_m2 = 0;  // over all pixels
    // max / min with values below 1 cd/m² counted as 1 (hdri_analysis.h's dynamic range).
    double dynamic_range = 0;
    std::string to_string() const;
};

// Errors: InvalidArgument naming the option (type outside 1–15, sun below the horizon or above
// 90°, odd or out-of-range width, negative or non-finite luminance/illuminance, albedo outside
// [0, 1], a sun illuminance for a type without a visible sun, ...).
[[nodiscard]] Result<CieSkyImage> make_cie_sky(const CieSkyOptions& options);

}  // namespace brdfkit
