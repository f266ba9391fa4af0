// angles.h — π and the degree/radian conversions, once. Angles are radians everywhere unless
// a name ends in `_deg` (docs/design.md#units); files and user-facing options speak degrees.
#pragma once
#include <numbers>

namespace brdfkit {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kRadPerDeg = kPi / 180.0;  // degrees × this = radians
inline constexpr double kDegPerRad = 180.0 / kPi;  // radians × this = degrees

constexpr double deg_to_rad(double degrees) { return degrees * kRadPerDeg; }
constexpr double rad_to_deg(double radians) { return radians * kDegPerRad; }

}  // namespace brdfkit
