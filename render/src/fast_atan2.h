// fast_atan2.h (internal) — atan2 from a polynomial, for the environment map's pixel lookups
// (environment.cpp), which run several times per path vertex.
#pragma once
#include <brdfkit/core/angles.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace brdfkit::internal {

// atan2(y, x) from a polynomial: atan on [0, 1] as t·P(t²), P of degree 8 interpolating
// atan(√s)/√s at the Chebyshev nodes of s ∈ [0, 1] (its largest error, 9.7e-9 rad, at the
// ends), with the octant reduction of std::atan2 and its conventions (the result's sign is
// y's, ±π for y = ±0 and x < 0; std::atan2 itself for x = y = 0 and NaNs). For finite
// arguments |fast_atan2(y, x) − atan2(y, x)| <= kFastAtan2MaxError (2× the measured error,
// checked by sampling_test). A fraction of the cost of glibc's correctly rounded atan2; the
// environment's lookups use it and decide with std::atan2 wherever the bound could put the
// direction in another pixel, so they pick exactly the pixels std::atan2 would.
inline constexpr double kFastAtan2MaxError = 2e-8;

inline double fast_atan2(double y, double x) {
    const double ax = std::abs(x), ay = std::abs(y);
    const double hi = std::max(ax, ay), lo = std::min(ax, ay);
    // Zeros, infinities and NaNs (ax + ay is NaN when either is: std::max drops a NaN) as std::atan2.
    if (!(hi > 0) || !(hi < std::numeric_limits<double>::infinity()) || std::isnan(ax + ay)) return std::atan2(y, x);
    // atan(t) for t = lo/hi in [0, 1] as t·P(t²) (coefficients: the fit described above).
    const double t = lo / hi, s = t * t;
    double p = 0.002766283501762026;
    p = p * s - 0.01573124912218365;
    p = p * s + 0.04213762358919304;
    p = p * s - 0.07456854826004547;
    p = p * s + 0.10618370636953849;
    p = p * s - 0.14197797794085124;
    p = p * s + 0.19991872029109073;
    p = p * s - 0.33333036709286273;
    p = p * s + 0.9999999817886557;
    double a = t * p;
    if (ay > ax) a = kPi / 2 - a;
    if (std::signbit(x)) a = kPi - a;
    return std::copysign(a, y);
}

}  // namespace brdfkit::internal
