// integrator.h — the path tracer: unidirectional paths from the camera with next-event
// estimation to the environment and every directional light at each vertex, BRDF importance
// sampling for the continuation, multiple importance sampling with the power heuristic
// (Veach 1997) between the two for every non-delta light, and Russian roulette.
//
// Radiometry: pixel values are radiance in the scene's units (W/(sr·m²) for an HDRI in
// physical units), averaged over the pixel's footprint (box filter, uniform jitter).
// Surfaces are two-sided and reflect only: a direction on the other side of the geometric
// surface than the viewer carries nothing, so shading normals cannot leak light through.
//
// Shadow catcher and backplate (render_scene.h): a camera ray that reaches the catcher before
// any object shows the background × the catcher's shadow factor there (the composite of the
// double frame); the background is the backplate where it covers the ray, else the environment.
// Rays leaving objects that reach the catcher see the environment × that factor (see
// Tracer::catcher_transmittance).
//
// Determinism: sample s of pixel p draws from PathSampler(seed, p, s) (rng.h: Owen-scrambled
// Sobol' slots for the first dimensions, PCG32 after them); the image for a seed and sample
// count is identical at any thread count, tile size or pass split (also with a time budget,
// which only decides how many samples there are).
#pragma once
#include <brdfkit/core/progress.h>
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/render/film.h>
#include <brdfkit/render/render_scene.h>

#include <cstdint>
#include <vector>

namespace brdfkit {

// Which strategies estimate light arriving from the environment and disc lights. Delta
// lights can only be reached by next-event estimation, so BrdfOnly ignores them.
enum class LightStrategy { Mis, BrdfOnly, LightOnly };
const char* to_string(LightStrategy strategy);

struct RenderOptions {
    int spp = 16;                 // samples per pixel, when time_budget_s == 0
    double time_budget_s = 0;     // > 0: add samples in passes until this much time is used
    int max_depth = 8;            // surface interactions per path (1 = direct light only)
    int rr_depth = 3;             // Russian roulette from this interaction on
    uint64_t seed = 1;
    int threads = 0;              // 0: every core
    LightStrategy strategy = LightStrategy::Mis;
    bool env_compensation = true; // MIS compensation of the environment sampler (Mis only)
    bool keep_variance = false;   // also return the per-pixel variance of the mean luminance
    bool stratified = true;       // PathSampler's Sobol' slots; false: independent PCG32 numbers only
    int tile_size = 16;
};

struct RenderStats {
    int spp = 0;
    double seconds = 0;            // wall time of the sampling passes
    int64_t camera_samples = 0;
    int64_t rays = 0;              // intersect + occluded queries
    int threads = 0;
    std::string to_string() const;
};

struct RenderResult {
    HdrImage image;                        // linear RGB radiance, camera width × height
    std::vector<float> luminance_variance; // per pixel, variance of the mean's Rec.709 Y (keep_variance)
    // With a shadow catcher (render_scene.h): per pixel and channel, the mean shadow factor of
    // the camera samples that saw the catcher (1 where none did). Each sample's factor is an
    // unbiased one-sample estimate, so a pixel's mean is unbiased but noisy and may stray
    // slightly outside [0, 1]; it is left so rather than clamped (a clamp would bias it).
    HdrImage shadow_factor;
    std::vector<float> catcher_coverage;   // per pixel, the share of camera samples that saw the catcher
    RenderStats stats;
};

// Errors: InvalidArgument for options out of range (spp < 1, max_depth < 1, ...).
// make_film + render_samples (one pass, or passes under a time budget) + resolve_film.
[[nodiscard]] Result<RenderResult> render(const RenderScene& scene, const RenderOptions& options,
                                          const ProgressCallback& progress = {});

// An empty film (film.h) for the scene's camera, options.tile_size, keep_variance and catcher,
// covering the tiles of `share` (the whole image by default).
Film make_film(const RenderScene& scene, const RenderOptions& options, TileShare share = {});

// Adds samples [s0, s1) of every pixel of `film`'s tiles to its sums (options.spp and
// time_budget_s are ignored; the rest of `options` as for render()). s0 must equal film.spp:
// each pixel's float64 sums continue in sample order, so the film after any split of
// [0, spp) into passes is bit-identical to one pass, and films of the shares of one count
// merge (film.h) into the film of the whole image bit for bit. `progress` counts the film's
// tiles of this pass. Errors: InvalidArgument (options out of range, a film of another size,
// tiling or channels, samples that do not continue the film).
[[nodiscard]] Result<void> render_samples(const RenderScene& scene, const RenderOptions& options, int s0, int s1,
                                          Film& film, const ProgressCallback& progress = {});

// The image (sum / spp, as float), variance and catcher images of a whole film with
// film.spp >= 1 (BRDFKIT_CHECK), and its statistics (stats.seconds = film.seconds).
RenderResult resolve_film(const Film& film);

}  // namespace brdfkit
