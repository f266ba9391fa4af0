// sky_classify.h — which of the 15 CIE standard general skies (cie_sky.h) an HDRI's sky looks
// like, and so whether it is overcast, partly cloudy or clear (what the sun correction needs).
//
// Method. The upper hemisphere of the equirect image (docs/equirect.md; elevations in
// [min_elevation_deg, 90°], where the ground, trees and buildings of a real HDRI mostly end)
// is binned into cells of about cell_deg × cell_deg (fewer azimuth cells toward the zenith);
// each cell holds the solid-angle-weighted mean Rec.709 luminance of its valid pixels, their
// solid angle and their mean direction. Pixels within exclude_deg of the sun are left out (the
// disc and a clipped or blooming circumsolar region would dominate any fit), as are
// non-finite and non-positive ones. For each type t and sun direction s the model is
// log Y = log k + log(L/Lz)_t(d; s) with a free scale k; the residual is measured in natural
// log luminance (a sky spans two decades; relative errors matter, not absolute ones) and
// weighted by the cells' solid angles. For fixed (t, s) the best log k is the weighted mean
// residual, so each fit is closed-form; the error is the weighted rms log residual (0.05 ≈ 5 %).
// Without a known sun, s is searched for every type: a grid of search_grid_deg (5°) over
// elevation [0, 90]° × azimuth [0, 360)°, scored on cells twice as large (it only has to find
// the basin), then a pattern search down to 0.05° on the full cells. With exclude_deg > 0 the
// cells within max(exclude_deg, cell_deg) of the trial sun are left out, so each trial is scored
// on the sky it does not hide; with 0 nothing is excluded (an HDRI with no sun left in it).
// Types 1, 3 and 5 do not depend on the sun at all (c = e = 0); their sun is reported as unknown.
// Cost at 1024 × 512: ~0.1 s with the sun given, ~0.8 s searched (2 shared cores, loaded).
//
// Absolute level: the fitted k of the best type is its zenith luminance in image units;
// times `nits_scale` (cd/m² per image unit: 179 for Radiance files in W/(sr·m²), 1 for an
// image already in cd/m²) it is reported in cd/m². The fit itself is scale-free.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/daylight/cie_sky.h>

#include <array>
#include <optional>
#include <string>

namespace brdfkit {

struct SkyClassifyOptions {
    double min_elevation_deg = 2;  // cells below this elevation are not used, [0, 60]
    double cell_deg = 3;           // cell size, [0.5, 15]
    double search_grid_deg = 5;    // coarse sun grid when no sun is given, [1, 30]
};

// The fit of one type.
struct SkyTypeFit {
    int type = 0;                        // 1–15
    double rms_log_error = 0;            // weighted rms of ln(Y / model), the fit error
    std::optional<Vec3d> sun_dir;        // the sun used (given or found); nullopt for 1, 3, 5
    double zenith_luminance = 0;         // k, image units · nits_scale (cd/m² if nits_scale is right)
};

struct SkyClassification {
    std::array<SkyTypeFit, kCieSkyTypes> fits;  // fits[t − 1] is type t
    int best_type = 0, runner_up_type = 0;
    double best_error = 0, runner_up_error = 0;  // rms ln error of those two
    SkyClass sky_class = SkyClass::Overcast;     // cie_sky_class(best_type)
    bool sun_searched = false;                   // true when no sun_dir was given
    std::optional<Vec3d> sun_dir;                // the best type's sun (given or found)
    int cells_used = 0;
    double solid_angle_used_sr = 0;

    std::string to_string() const;  // "CIE type 12 (clear), error 0.031; runner-up 11 (0.045)"
};

// `image`: equirect RGB(A), at least 16 × 8. `nits_scale` > 0 (see above). `sun_dir`: unit
// world direction of the sun if known (e.g. from sun extraction) — then it is not searched;
// it must be above the horizon or at most 1° below it (a horizon sun's centroid). `exclude_deg` in [0, 45]: the radius around the sun (given or
// trial) that is left out of the fit.
// Errors: InvalidArgument (invalid image, nits_scale, exclude_deg, options, a sun below the
// horizon), Unsupported (fewer than 30 usable cells: the sky is mostly missing, black or NaN —
// the message says how many cells were usable).
[[nodiscard]] Result<SkyClassification> classify_sky(const HdrImage& image, double nits_scale,
                                                     std::optional<Vec3d> sun_dir, double exclude_deg,
                                                     const SkyClassifyOptions& options = {});

}  // namespace brdfkit
