// sun_correction.h — scales an extracted sun (never the sky) so that its horizontal
// illuminance stands in the right ratio to the sky's (docs/daylight.md, "Sun correction").
//
// The sun is the strongest extracted source above the horizon (sources[0] when its elevation
// is > 0; sun_extraction.h). Horizontal illuminances, both in the image's units × sr (the
// ratio needs no nits scale):
//   E_sun = E_⊥ · sin h                    (the sun light's horizontal irradiance)
//   E_sky = Σ Y cos θ dω over the clipped map's upper hemisphere + the other sources' E_h
//           (everything that is not the sun, as the models' "sky" is all the diffuse light).
// Target k (SunRatioSpec):
//   fixed:K            k = K (K = 4 reproduces the source paper's "CIE clear day");
//   model (default)    daylight_model_target() for the sky's class at the sun's elevation and
//                      the day of year — clear: IES clear day, partly cloudy: IES partly cloudy,
//                      overcast: no correction;
//   measured:DNI,DHI   k = DNI · sin h / DHI from illuminances recorded at the shoot.
// Factor f = k · E_sky / E_sun, applied only when f > 1 (the defect of real HDRIs is a clipped,
// too weak sun; a sun already stronger than the target is left alone and reported). Without a
// sun nothing is applied. f above warn_factor (~50) is applied but warned about: the HDRI is
// probably a low-dynamic-range photo.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/daylight_model.h>
#include <brdfkit/daylight/sky_classify.h>
#include <brdfkit/daylight/sun_extraction.h>

#include <optional>
#include <string>
#include <string_view>

namespace brdfkit {

enum class SunRatioMode { None, Fixed, Model, Measured };

struct SunRatioSpec {
    SunRatioMode mode = SunRatioMode::Model;
    double fixed_ratio = 4;            // fixed: k
    double direct_normal = 0;          // measured: DNI (any illuminance unit, same as DHI)
    double diffuse_horizontal = 0;     // measured: DHI
    std::string to_string() const;     // "model", "fixed:4", "measured:80000,15000", "none"
};

// "none" | "model" | "fixed:K" (K > 0) | "measured:DNI,DHI" (both > 0).
// Errors: InvalidArgument naming the text and what is expected.
[[nodiscard]] Result<SunRatioSpec> parse_sun_ratio(std::string_view text);

struct SunCorrectionOptions {
    SunRatioSpec ratio;
    int day_of_year = 172;             // 1–366, for the model's extraterrestrial term
    double warn_factor = 50;           // warn above this boost
};

struct SunCorrectionReport {
    bool has_sun = false;              // a source above the horizon was found
    bool applied = false;              // the sun was scaled (factor > 1)
    bool warned = false;               // factor > warn_factor
    std::string ratio_spec;            // SunRatioSpec::to_string()
    std::optional<SkyClass> sky_class; // as given to correct_sun (model mode needs it)
    std::string model;                 // the target's model ("IES clear day", "fixed", ...)
    double target_ratio = 0;           // k (0 when none applies)
    double found_ratio = 0;            // E_sun : E_sky before the correction
    double factor = 1;                 // applied to the sun (1 when nothing was applied)
    double sun_elevation_deg = 0;
    double e_sun_y = 0, e_sky_y = 0;   // before the correction, image units × sr
    std::string note;                  // why nothing was applied, or the warning
    std::string to_string() const;     // one line
    std::string to_json() const;       // JSON object text
};

// E_sky of an extraction: the clipped map's upper-hemisphere horizontal irradiance plus the
// horizontal irradiance of every source but `sun_index` (−1: of every source).
double sky_horizontal_y(const ExtractionResult& extraction, int sun_index);

// E_sun : E_sky of an extraction whose first source is the sun: its horizontal irradiance over
// sky_horizontal_y(extraction, 0). 0 without sources or without sky light.
double extracted_sun_ratio(const ExtractionResult& extraction);

// ---- a camera-clipped sun (the source paper's defect, generated for demos, benches and tests) ----

// `image` with every channel clipped at `level` (image units): what a camera's shortest
// exposure does to the sun, while the sky stays below the level.
HdrImage saturate_channels(const HdrImage& image, float level);

// The saturation level at which the sun extract_bright_sources(saturate_channels(image, level),
// options) finds is left with E_sun : E_sky = `ratio` (the ratio grows with the level):
// bisection in log space between the median pixel and the brightest one, 24 halvings (the level
// to ~1e-6 relative, finer than the ratio's own steps as whole pixels leave the sun's region);
// returns the lowest level found whose ratio reaches `ratio` — the brightest pixel (no clipping)
// when even the unclipped map's ratio is below it.
// Errors: InvalidArgument for ratio <= 0 or an empty image; those of extract_bright_sources.
[[nodiscard]] Result<float> saturation_level_for_ratio(const HdrImage& image, double ratio,
                                                       const ExtractionOptions& options = {});

// Scales extraction.sources[0] in place (irradiance, irradiance_y, excess_sum_y, horizontal_y)
// when it is a sun above the horizon and the target asks for more. `sky_class` is needed by
// model mode (without it model mode applies nothing and says so in the note).
// Errors: InvalidArgument for a day outside 1–366 or warn_factor <= 1.
[[nodiscard]] Result<SunCorrectionReport> correct_sun(ExtractionResult& extraction, std::optional<SkyClass> sky_class,
                                                      const SunCorrectionOptions& options = {});

// The sky class for a correction: classify_sky() on the clipped map (the other sources
// removed) with the sun's direction given and its surroundings excluded (4 × its angular
// radius, clamped to [5°, 20°]: a clipped or blooming circumsolar region would dominate the
// fit). Without a sun the sun is searched. `nits_scale`: cd/m² per stored unit of Y.
// Errors: those of classify_sky.
[[nodiscard]] Result<SkyClassification> classify_for_correction(const ExtractionResult& extraction, double nits_scale);

// Extraction, classification (model mode only) and correction in one call, as the renderer
// does it for a scene that asks for it.
struct SunPipelineOptions {
    ExtractionOptions extraction;
    SunCorrectionOptions correction;
    double nits_scale = kRadianceEfficacyLmPerW;
};
struct SunPipelineResult {
    ExtractionResult extraction;
    SunCorrectionReport correction;
    std::optional<SkyClassification> sky;  // when classified
    std::string sky_error;                 // when classification failed (model mode then applies nothing)
};
// Errors: those of extract_bright_sources and correct_sun. A failed classification is not an
// error: it is reported and the model correction is skipped.
[[nodiscard]] Result<SunPipelineResult> extract_and_correct(const HdrImage& image, const SunPipelineOptions& options);

}  // namespace brdfkit
