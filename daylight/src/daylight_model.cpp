// daylight_model.cpp — which daylight model applies to a sky class (daylight_model.h).
#include <brdfkit/daylight/daylight_model.h>

#include <brdfkit/core/log.h>

#include <cmath>

namespace brdfkit {

std::string SunSkyTarget::to_string() const {
    return correct ? str(model, ": E_sun : E_sky = ", ratio) : str(model, ": no correction");
}

SunSkyTarget daylight_model_target(SkyClass sky_class, double elevation_rad, int day_of_year) {
    SunSkyTarget t;
    switch (sky_class) {
        case SkyClass::Clear: t.model = "IES clear day"; break;
        case SkyClass::PartlyCloudy: t.model = "IES partly cloudy (c = 0.80)"; break;
        case SkyClass::Overcast: t.model = "overcast: no direct sun"; return t;
    }
    if (!(elevation_rad > 0)) {
        t.model += ", sun at or below the horizon";
        return t;
    }
    t.daylight = ies_daylight_availability(sky_class, elevation_rad, day_of_year);
    t.ratio = t.daylight.ratio();
    t.correct = t.ratio > 0;
    return t;
}

SunSkyTarget measured_target(double direct_normal, double diffuse_horizontal, double elevation_rad) {
    SunSkyTarget t;
    t.model = str("measured (DNI ", direct_normal, ", DHI ", diffuse_horizontal, ")");
    if (!(direct_normal > 0) || !(diffuse_horizontal > 0) || !(elevation_rad > 0)) return t;
    t.daylight.direct_normal_lux = direct_normal;
    t.daylight.direct_horizontal_lux = direct_normal * std::sin(elevation_rad);
    t.daylight.diffuse_horizontal_lux = diffuse_horizontal;
    t.ratio = t.daylight.ratio();
    t.correct = true;
    return t;
}

}  // namespace brdfkit
