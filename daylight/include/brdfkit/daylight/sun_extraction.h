// sun_extraction.h — finds the sun and other small bright sources in an equirect HDRI, turns
// each into a directional light and clips its pixels, keeping the energy exact (docs/daylight.md, the
// source paper's three-coefficient method).
//
// Segments. The upper hemisphere is split into 16 segments of 45° × 45°: 8 in azimuth by image
// column (segment k holds u_deg in [45k, 45k + 45), u_deg = 360 u; azimuth φ = 180° − u_deg, see
// docs/equirect.md) × 2 in elevation (row 0: 0–45°, row 1: 45–90°), a pixel belonging to the
// segment of its centre. Per segment:
//   mean M   = Σ Y dω / Σ dω over its pixels (Y = Rec.709 luminance in the image's units,
//              dω the exact pixel solid angle of equirect_pixel_solid_angle),
//   sky mean S = the same mean over the pixels with Y < peak_factor · M (the segment without its
//              source candidates; what "the sky around it" is).
// The three coefficients (all options, defaults tuned on generated CIE skies and the shared
// HDRIs, docs/daylight.md):
//   1. peak threshold   T = peak_factor · M: a source's brightest pixel must exceed it.
//   2. max radius       R: member pixels lie within R of the brightest pixel.
//   3. member minimum   m = member_factor · S: member pixels must be at least this bright
//                       (the threshold of the seed's segment, also across segment borders).
// Region. Seeds are the upper-hemisphere pixels above their segment's T, taken brightest first;
// a seed not yet in a source grows a region by 8-connected flood fill over pixels ≥ m within
// R. Neighbours wrap at the 0°/360° seam and across the poles (row 0's neighbour above pixel x
// is row 0's pixel x + W/2), so a source on the seam or at the zenith is one region. The fill
// may go below the horizon (a setting sun's disc is cut by it); seeds may not. Bright pixels
// beyond R stay unassigned and seed further sources.
// Energy floor. A region whose excess Σ (Y − Y_fill) dω is below min_energy_fraction of the
// whole map's Σ Y dω is not a source (its pixels are left as they are and seed nothing more):
// bright sky patches and cloud edges carry little energy and must not become lights.
// Clipping. A source's pixels are lowered, per channel, to the surrounding sky level, the fill:
// the mean colour of the ring of non-source pixels within fill_ring_px pixels (8-neighbour
// steps) of the region whose luminance lies in the ring's interquartile range (robust to a
// neighbouring cloud edge or source). A pixel below the fill in a channel keeps its value
// there. The light carries exactly what was removed.
// Light. Per luminance: V = Σ (Y − Y_clipped) ω dω over the region (ω the pixel centre's unit
// direction). Direction d = V / |V|: the solid-angle- and luminance-weighted centroid.
// Irradiance per channel c on the plane perpendicular to d: E_c = d · Σ (L_c − L_c,clipped) ω dω.
// For any normal n that sees the whole region (n · ω > 0 on it), Σ (Y − Y_clipped)(n · ω) dω =
// n · V = E_Y (n · d): the light plus the clipped map give the original irradiance exactly, to
// rounding; E_Y differs from the plain Σ (Y − Y_clipped) dω (also reported) by the mean
// (1 − cos α) over the region, < 1e-3 for R ≤ 2.5°. Angular radius r = max(0.265°, √2 · α_rms),
// α_rms the excess-weighted rms angle of the region's pixel centres from d (a uniform disc of
// radius r has α_rms = r / √2).
#pragma once
#include <brdfkit/core/color.h>
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/daylight/cie_sky.h>  // kSunAngularRadiusDeg

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace brdfkit {

inline constexpr int kSegmentsAzimuth = 8;
inline constexpr int kSegmentsElevation = 2;
inline constexpr int kSegmentCount = kSegmentsAzimuth * kSegmentsElevation;

struct ExtractionOptions {
    double peak_factor = 20;             // T = peak_factor · segment mean; > 1
    double max_radius_deg = 3.0;         // R, in (0, 45]
    double member_factor = 3;            // m = member_factor · segment sky mean; > 0
    double min_energy_fraction = 2e-4;   // of the map's Σ Y dω; in [0, 1)
    int fill_ring_px = 3;                // ring width for the fill level, in [1, 64]
    int max_sources = 32;                // at most this many lights (the strongest kept), >= 1
    // Regions grown before giving up (bounds the work on a map full of candidates), >= 1.
    int max_regions = 4096;

    // InvalidArgument naming the option when a value is outside its domain.
    [[nodiscard]] Result<void> validate() const;
    std::string to_string() const;
};

// One of the 16 upper-hemisphere segments.
struct SegmentStats {
    int index = 0;                       // elevation_row * 8 + azimuth_col
    int azimuth_col = 0, elevation_row = 0;
    double u0_deg = 0, u1_deg = 0;       // image columns covered, u_deg = 360 u
    double elevation0_deg = 0, elevation1_deg = 0;
    double solid_angle_sr = 0;           // Σ dω of its pixels
    double mean = 0;                     // M, image units (Y)
    double sky_mean = 0;                 // S
    double peak_threshold = 0;           // T
    double member_threshold = 0;         // m
    double max = 0;                      // brightest pixel
    int max_x = -1, max_y = -1;
    std::string to_string() const;
};

struct BrightSource {
    Vec3d direction{0, 0, 1};            // unit, image frame (equirect convention), toward the source
    double elevation_deg = 0;            // above the horizon
    double azimuth_deg = 0;              // φ, from +x toward +y, in (−180, 180]
    double u_deg = 0;                    // image column of the direction, 360 u
    Rgb irradiance;                      // E_c on the plane ⊥ direction, image units × sr (W/m²)
    double irradiance_y = 0;             // E_Y = |V|, luminance of `irradiance`
    double excess_sum_y = 0;             // Σ (Y − Y_clipped) dω (≈ E_Y for a small source)
    double horizontal_y = 0;             // E_Y · max(0, d_z): its horizontal irradiance
    double angular_radius_rad = 0;       // >= 0.265°
    double region_solid_angle_sr = 0;    // Σ dω of the region's pixels
    int pixel_count = 0;
    int peak_x = -1, peak_y = -1;        // the seed (brightest pixel)
    double peak_y_value = 0;             // its luminance
    int segment = -1;                    // the seed's segment index
    Rgb fill;                            // the level its pixels were clipped to
    bool hit_max_radius = false;         // the region reached R (a larger glow was cut off)
    std::vector<int64_t> pixels;         // y·W + x of the region's pixels (for overlays)
    std::string to_string() const;
};

struct ExtractionResult {
    std::vector<BrightSource> sources;   // by decreasing irradiance_y
    HdrImage clipped;                    // the input with the sources' pixels lowered to their fill
    std::vector<SegmentStats> segments;  // the 16 segments
    double map_power_y = 0;              // Σ Y dω over the whole sphere (image units × sr)
    int candidates_below_floor = 0;      // regions dropped by the energy floor
    int sources_dropped_by_cap = 0;      // weakest sources beyond max_sources (left in the map)
    bool region_cap_reached = false;     // max_regions stopped the search
    std::string to_string() const;
};

// Finds the sources, clips them and returns the lights. Alpha, if any, is kept unchanged.
// Errors: InvalidArgument for invalid options, an invalid image, or a non-finite or negative
// pixel (naming the first: a map that holds them has no defined energy).
[[nodiscard]] Result<ExtractionResult> extract_bright_sources(const HdrImage& image,
                                                              const ExtractionOptions& options = {});

// Irradiance (luminance, image units × sr) on a surface of unit normal `normal` from the whole
// map: Σ Y max(0, n · ω) dω over all pixels.
double map_irradiance_y(const HdrImage& image, const Vec3d& normal);
// The same from a source treated as the directional light it becomes: E_Y · max(0, n · d).
double source_irradiance_y(const BrightSource& source, const Vec3d& normal);

// The lights file of `brdfkit hdri extract`: {"lights": [scene-file directional lights, which
// can be pasted into a scene's "lights"], "sources": [details per light], ...}. `scale`
// multiplies the irradiances (the nits scale is not applied: lights are in the image's units ×
// sr, as the scene's lights). Errors: Io.
[[nodiscard]] Result<void> write_lights_json(const std::vector<BrightSource>& sources,
                                             const std::filesystem::path& file,
                                             const std::string& extra_json_object = "{}");
// The "lights" array entry of one source (JSON text).
std::string light_json(const BrightSource& source);

}  // namespace brdfkit
