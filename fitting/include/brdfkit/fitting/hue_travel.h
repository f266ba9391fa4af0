// hue_travel.h — the colour travel of a goniochromatic (colour-shifting) paint along the in-plane
// aspecular path, and how well a model follows it (a target of docs/fitting.md: the hue travel of
// the Mystic lacquer reproduced).
//
// The path: the plane of incidence at a fixed incidence σ, parameterised by the signed aspecular
// angle γ of the car-paint industry (coords.h's aspecular_coords): γ > 0 turns the view from the
// mirror direction toward the normal (φ = 0; 45as110 looks back near the light), γ < 0 toward
// grazing (φ = π). Visible for −(90° − σ) < γ < 90° + σ. Colour: CIELAB of the reflectance factor
// π·f under D65 (table_metrics.h's BandColor: CIE 1964 10° for spectral bands; the 1931 2°
// through the Rec.709 matrix for r,g,b). Hue h_ab = atan2(b*, a*) in degrees, chroma
// C*ab = √(a*² + b*²); a hue is only meaningful where the chroma is well above its noise, so hue
// ranges skip points below `min_chroma` (5 by default: the dark end of the Mystique path turns
// through every hue at C*ab ≈ 1 from noise alone).
//
// Measured paths come from the samples that lie on the plane (within a tolerance); a model's
// path is evaluated at exactly those geometries, so the two compare point by point, or on any
// γ grid for plotting.
#pragma once
#include <brdfkit/core/color.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/fitting/table_metrics.h>

#include <functional>
#include <span>
#include <string>
#include <vector>

namespace brdfkit {

struct HuePathPoint {
    double sigma_deg = 0;      // incidence σ = θi
    double aspecular_deg = 0;  // signed γ: > 0 toward the normal (φ = 0), < 0 toward grazing (φ = π)
    Lab lab;
    size_t sample = size_t(-1);  // measured points: the sample's position in its set

    double chroma() const;   // C*ab
    double hue_deg() const;  // h_ab in (−180, 180]
    std::string to_string() const;
};

// The samples of `set` on the plane of incidence (out-of-plane angle of ωo about the mirror
// direction, asin|sin ϑ sin φ|, below `tolerance_deg`) whose σ is within `tolerance_deg` of
// `sigma_deg`, as path points sorted by γ, each with its colour through `color` (which must be
// built for the set's bands). Empty if none lie there.
std::vector<HuePathPoint> measured_hue_path(const SampleSet& set, const BandColor& color, double sigma_deg,
                                            double tolerance_deg = 0.5);

// f per band (1/sr) at a geometry: a table's eval, an analytic model's, ...
using BandEvaluator = std::function<void(const SpecularCoordsd& c, std::span<double> f)>;

// A model's path at incidence `sigma_deg` and the signed aspecular angles `aspecular_deg`.
// `bands` values per evaluation; `color` built for those bands.
std::vector<HuePathPoint> model_hue_path(const BandEvaluator& eval, int bands, const BandColor& color,
                                         double sigma_deg, std::span<const double> aspecular_deg);
// The same at the geometries of `reference` (point by point).
std::vector<HuePathPoint> model_hue_path(const BandEvaluator& eval, int bands, const BandColor& color,
                                         std::span<const HuePathPoint> reference);

// The hue range of a path: h_ab unwrapped along the path (consecutive points kept within 180° of
// each other), max − min, in degrees, over the points with C*ab ≥ min_chroma. 0 with < 2 such points.
double hue_range_deg(std::span<const HuePathPoint> path, double min_chroma = 5);

// A model's path against the measured one, point by point (same geometries, same order).
struct HueTravelComparison {
    int points = 0;
    double mean_delta_e00 = 0, median_delta_e00 = 0, max_delta_e00 = 0;  // CIEDE2000 per point
    // hue_range_deg of the reference over its points with C*ab ≥ min_chroma; of the model over
    // the points where both chromas are ≥ min_chroma (where both hues are defined).
    double reference_hue_range_deg = 0;
    double model_hue_range_deg = 0;
    // Mean |Δh_ab| over the points where both chromas ≥ min_chroma (degrees): does the model turn
    // the same way where the paint does?
    double mean_abs_hue_difference_deg = 0;
    int hue_points = 0;

    std::string to_string() const;
};
// `reference` and `model` must have the same size.
HueTravelComparison compare_hue_paths(std::span<const HuePathPoint> reference, std::span<const HuePathPoint> model,
                                      double min_chroma = 5);

}  // namespace brdfkit
