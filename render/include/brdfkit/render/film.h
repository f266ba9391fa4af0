// film.h — the per-pixel float64 sums a render accumulates before it divides by the sample
// count, the tile shares that split a film between processes (MPI ranks), and film files for
// checkpoints.
//
// Units: radiance_sum holds Σ L over the samples of a pixel (radiance in the scene's units ×
// samples, e.g. W/(sr·m²)); luminance_sq_sum Σ Y² of the same samples (Rec.709 Y); shadow_sum
// Σ of the shadow catcher's per-sample shadow factor (dimensionless) over the catcher_hits
// samples that saw the catcher. integrator.h's resolve_film() turns the sums into a RenderResult.
//
// Bit-identical splits: render_samples() continues each pixel's sums in sample order, so a
// film's sums depend only on (seed, pixel, samples 0..spp-1), never on how the samples were
// split into passes. A TileShare gives each pixel to exactly one film; adding films of disjoint
// shares (merge_film, or MPI_Reduce with MPI_SUM) adds exact zeros to every other film's value,
// so the merged film is bit-identical to one rendered whole, in any reduction order.
#pragma once
#include <brdfkit/core/result.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace brdfkit {

// The tiles (tile_size squares, row-major over the image) one film covers: tile t belongs to
// share `index` of `count` when t % count == index — interleaved, so every share gets tiles
// from the whole image and the work balances without measuring it.
struct TileShare {
    int index = 0;  // in [0, count)
    int count = 1;  // >= 1
    bool owns(int tile) const { return tile % count == index; }
    std::string to_string() const;
};

// Caps for films read from files (untrusted): the image side of scene files and a pixel count
// of 16384 × 16384.
inline constexpr int kMaxFileSide = 16384;
inline constexpr int kMaxFileTileShares = 1 << 20;

struct Film {
    int width = 0, height = 0;
    int tile_size = 16;                     // the tiling that `share` refers to
    TileShare share;
    int spp = 0;                            // samples accumulated in every owned pixel
    std::vector<double> radiance_sum;       // 3 per pixel (RGB), row-major
    std::vector<double> luminance_sq_sum;   // 1 per pixel; empty unless the variance is kept
    std::vector<double> shadow_sum;         // 3 per pixel; empty without a shadow catcher
    std::vector<int32_t> catcher_hits;      // 1 per pixel; empty without a shadow catcher
    int64_t rays = 0;                       // ray queries made (statistics)
    double seconds = 0;                     // wall time spent sampling (statistics)
    int threads = 0;                        // worker threads of the last pass (statistics)

    // A zeroed film. Needs width, height, tile_size >= 1 and a valid share (BRDFKIT_CHECK).
    static Film create(int width, int height, int tile_size, bool keep_variance, bool catcher,
                       TileShare share = {});
    size_t pixel_count() const { return size_t(width) * size_t(height); }
    bool keeps_variance() const { return !luminance_sq_sum.empty(); }
    bool has_catcher() const { return !catcher_hits.empty(); }
    std::string to_string() const;
};

// The pixel indices (y·width + x) of the tiles `share` owns, tile by tile in tile order and
// row by row inside a tile. Every pixel is owned by exactly one share of a count.
std::vector<uint32_t> owned_pixels(int width, int height, int tile_size, TileShare share);

// Adds `part`'s sums and statistics into `total` (same size, tiling, channels and spp; shares
// may differ). Exact — so order-independent — where at most one of the two is non-zero, as for
// disjoint shares. `total` keeps its share (no coverage bookkeeping: the caller merges the
// complementary shares of one count and then treats the total as whole). Errors:
// InvalidArgument naming the mismatch.
[[nodiscard]] Result<void> merge_film(Film& total, const Film& part);

// What a checkpoint film must match to be reused: the scene (SceneDescription::hash), the seed
// and a hash of every other setting that changes the samples (settings_hash below).
struct FilmKey {
    std::string scene_hash;     // at most 64 characters
    uint64_t seed = 0;
    uint64_t settings_hash = 0;
    std::string to_string() const;
};

// Writes the owned pixels of `film` with `key` in a little binary file ("BKFILM1", header with
// the key, size, tiling, share, sample range [0, spp), then the sums), atomically (temp file +
// rename, file_io.h), so a killed process leaves the previous checkpoint or the new one.
// Errors: Io.
[[nodiscard]] Result<void> write_film_file(const Film& film, const FilmKey& key, const std::filesystem::path& file);

// Reads a film written by write_film_file. Errors name the file: NotFound, Io, Malformed
// (magic, truncated or oversized data, values out of range, a key other than `expected`:
// "…: checkpoint of scene 1f… seed 3, this render is scene 9a… seed 3"), LimitExceeded (sizes
// above the caps). Sizes are checked against the file size before anything is allocated.
[[nodiscard]] Result<Film> read_film_file(const std::filesystem::path& file, const FilmKey& expected);

}  // namespace brdfkit
