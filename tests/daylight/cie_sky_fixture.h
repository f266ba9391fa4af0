// A generated CIE sky for the daylight tests (hdri_analysis_test, sun_extraction_test).
#pragma once
#include <brdfkit/core/angles.h>
#include <brdfkit/daylight/cie_sky.h>

#include <gtest/gtest.h>

#include <numbers>

namespace brdfkit::test {

inline CieSkyImage cie_sky(int type, double elevation_deg, double azimuth_deg, int width) {
    CieSkyOptions o;
    o.type = type;
    o.sun_elevation_rad = elevation_deg * kRadPerDeg;
    o.sun_azimuth_rad = azimuth_deg * kRadPerDeg;
    o.width = width;
    auto s = make_cie_sky(o);
    EXPECT_TRUE(s) << s.error().to_string();
    return std::move(*s);
}

}  // namespace brdfkit::test
