// hdri_analysis.h — is an HDRI fit to light a scene with sunlight? Dynamic range, the sun and
// other bright sources (sun_extraction.h), E_sun : E_sky against the daylight model
// (daylight_model.h), the sky's CIE class (sky_classify.h), whether the resolution suffices for
// a background view, and one verdict line with its reasons (docs/daylight.md).
//
// Luminance rule. L (cd/m²) = nits_scale × Y, Y = 0.2126 R + 0.7152 G + 0.0722 B of the stored
// linear values. brdfkit reads every HDRI's pixels as radiance in W/(sr·m²) (environment.h), so
// the default nits_scale is 179 lm/W, the efficacy Radiance uses to read its own files back
// (docs/design.md#units) — for Radiance and OpenEXR files alike; give nits_scale = 1 for an EXR that
// already stores cd/m², or the camera's calibration factor. Values below 1 cd/m² count as
// 1 cd/m² (docs/daylight.md), so dynamic range = max(L_max, 1) / max(L_min, 1), over every finite
// pixel of the whole map.
// Needed dynamic range (source paper): ≥ 1e6 for a clear sky with sun, ≥ 1e5 partly cloudy.
// Illuminances: E_sun = E_⊥ sin h of the extracted sun and E_sky = the rest of the upper
// hemisphere (sun_correction.h), both × nits_scale → lux.
// Sun underestimated: E_sun : E_sky below half the model's ratio (the IES model gives mean
// values and warns that a moment may be twice or half of them, so only a larger shortfall is a
// defect of the file rather than of the day).
// Resolution for a view of fov_h × fov_v degrees at W × H pixels: the view needs
// max(W / fov_h, H / fov_v) pixels per degree (the mean over the view; a pinhole's edges need
// somewhat more), the panorama has width / 360; needed panorama = 360 · ppd × 180 · ppd
// (60° × 45° at 2000 × 1500 → 33.3 px/° → 12000 × 6000).
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/daylight/daylight_model.h>
#include <brdfkit/daylight/sky_classify.h>
#include <brdfkit/daylight/sun_extraction.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace brdfkit {

struct ViewSpec {
    double fov_h_deg = 60, fov_v_deg = 45;  // (0, 360] × (0, 180]
    int width = 2000, height = 1500;        // >= 1
};

struct ResolutionCheck {
    ViewSpec view;
    double needed_px_per_deg = 0;
    double have_px_per_deg = 0;   // panorama width / 360
    int needed_width = 0, needed_height = 0;
    bool sufficient = false;
};

// Errors: InvalidArgument for fields outside their domains.
[[nodiscard]] Result<ResolutionCheck> check_resolution(int panorama_width, const ViewSpec& view);

struct HdriAnalysisOptions {
    double nits_scale = kRadianceEfficacyLmPerW;  // cd/m² per stored unit of Y, > 0
    ExtractionOptions extraction;
    int day_of_year = 172;                        // 1–366, for the daylight model
    std::optional<ViewSpec> view;                 // resolution check when given
    bool classify = true;                         // fit the 15 CIE skies (sky_classify.h)
};

struct HdriAnalysis {
    int width = 0, height = 0;
    double nits_scale = 0;
    std::string nits_rule;             // how the scale was chosen, in words
    // Luminance over every finite pixel, cd/m², before the 1 cd/m² floor.
    double min_cd_m2 = 0, max_cd_m2 = 0, median_cd_m2 = 0;
    int64_t nonfinite = 0, negative = 0;
    double dynamic_range = 0;          // with the floor
    double required_dynamic_range = 0; // for the sky class (1e6 clear, 1e5 partly cloudy, 0 overcast/unknown)
    std::vector<SegmentStats> segments;  // image units (× nits_scale for cd/m²)
    std::vector<BrightSource> sources;   // as extracted (image units × sr)
    int sources_below_floor = 0;
    bool has_sun = false;
    double sun_elevation_deg = 0, sun_azimuth_deg = 0, sun_u_deg = 0;
    double e_sun_lux = 0, e_sky_lux = 0, found_ratio = 0;
    std::optional<SkyClassification> sky;
    std::string sky_error;             // why classification failed, if it did
    SunSkyTarget model;                // for the sky class and the sun's elevation
    bool sun_underestimated = false;
    std::optional<ResolutionCheck> resolution;
    bool fit_for_sunlight = false;
    bool fit_after_correction = false;
    std::string verdict;               // one line
    std::vector<std::string> reasons;
    double seconds = 0;                // wall time of the analysis

    std::string to_text() const;       // a multi-line summary for people
    std::string to_json() const;       // the same as JSON
};

// Analyses `image` (equirect, docs/equirect.md). If `extraction_out` is given it receives the
// extraction (clipped map and sources) so a caller need not repeat it.
// Errors: InvalidArgument (invalid image or options, a non-finite or negative pixel — through
// extract_bright_sources). Classification failures are not errors: they are reported in
// sky_error and the verdict.
[[nodiscard]] Result<HdriAnalysis> analyze_hdri(const HdrImage& image, const HdriAnalysisOptions& options = {},
                                                ExtractionResult* extraction_out = nullptr);

// The overlay PNG: the HDRI tone-mapped (exposure putting the upper hemisphere's median
// luminance at mid-grey, then render_output.h's ACES curve and sRGB), the 16 segments' borders
// in white with their mean luminance (cd/m²), the horizon, and each source's region in red
// outline with a circle at its direction (the sun's in yellow) and its index. At most
// `max_width` pixels wide (downscaled by area averaging before tone mapping; 0 = full size).
// Errors: InvalidArgument (invalid image), Io.
[[nodiscard]] Result<void> write_analysis_overlay(const HdrImage& image, const HdriAnalysis& analysis,
                                                  const std::filesystem::path& file, int max_width = 0);

}  // namespace brdfkit
