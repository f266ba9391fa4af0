// daylight_model.h — the target sun : sky ratio of the sun correction: which published
// daylight-availability model applies to a sky class, and what E_sun : E_sky it gives for a
// solar elevation and a day of year.
//
// Model: the IES daylight-availability model (IES RP-21-1984, "Recommended practice for the
// calculation of daylight availability", J. Illum. Eng. Soc. 13(4):381–392, 1984; the IES
// Lighting Handbook's daylight chapter), implemented once in cie_sky.h
// (ies_daylight_availability), which also sets the CIE skies' default levels:
//   E_xt  = 127.5 klx · [1 + 0.034 cos(2π (J − 2) / 365)]
//   E_dn  = E_xt · exp(−c / sin h),   E_sun = E_dn · sin h,   E_sky = A + B · sin^C h klx
//   clear          c = 0.21, A = 0.8, B = 15.5, C = 0.5   (docs/sky.md's table: 0.18 … 6.06)
//   partly cloudy  c = 0.80, A = 0.3, B = 45.0, C = 1.0
//   overcast       no direct sun                          → no correction
// The model gives *mean design values* for the sky condition (the IES warns that a moment may
// be twice or half the model); that is the right target for a sun an HDRI clipped, not a
// measurement — for one, use the measured ratio (DNI and DHI recorded at the shoot).
#pragma once
#include <brdfkit/daylight/cie_sky.h>

#include <string>

namespace brdfkit {

struct SunSkyTarget {
    bool correct = false;       // false: no correction applies (overcast, sun at or below the horizon)
    double ratio = 0;           // target E_sun : E_sky (horizontal illuminances)
    std::string model;          // "IES clear day", "IES partly cloudy (c = 0.80)", "overcast: none"
    DaylightAvailability daylight;  // the model's illuminances (lux)
    std::string to_string() const;
};

// The model for `sky_class` at solar elevation `elevation_rad` (radians above the horizon) on
// `day_of_year` (1–366).
SunSkyTarget daylight_model_target(SkyClass sky_class, double elevation_rad, int day_of_year = 172);

// The ratio from illuminances measured at the shoot: E_sun : E_sky = DNI · sin h / DHI, with DNI
// the direct-normal and DHI the diffuse-horizontal illuminance (any one unit, both > 0).
SunSkyTarget measured_target(double direct_normal, double diffuse_horizontal, double elevation_rad);

}  // namespace brdfkit
