// render_output.h — writing a render: linear OpenEXR with the render's metadata, and a
// tone-mapped 8-bit sRGB PNG.
//
// Tone curve (docs/rendering.md): x = 2^exposure_ev · L per channel (linear radiance), then
//   Aces:  y = x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)   (Narkowicz 2015, the ACES
//          filmic fit; y(0) = 0, y(∞) → 1.033, clamped to [0, 1])
//   Clamp: y = min(x, 1)
// then the sRGB transfer function (IEC 61966-2-1: 12.92 y below 0.0031308, else
// 1.055 y^(1/2.4) − 0.055) and rounding to 8 bits. Non-finite values become 0.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/hdr_image.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace brdfkit {

struct RenderMetadata {
    int spp = 0;
    double seconds = 0;
    uint64_t seed = 0;
    std::string scene_hash;  // SceneDescription::hash
    std::string scene_file;  // file name only (no machine paths)
    int threads = 0;         // over MPI ranks: the sum of every rank's threads
    int ranks = 1;           // MPI ranks the render was split over
    int max_depth = 0;
    std::string strategy;    // "mis", ...
};

// Float RGB EXR (zip), written atomically, with string attributes brdfkit:spp, brdfkit:time_s,
// brdfkit:seed, brdfkit:scene_hash, brdfkit:scene, brdfkit:threads, brdfkit:ranks, brdfkit:max_depth,
// brdfkit:strategy and software = "brdfkit". Errors: InvalidArgument (invalid image), Io.
[[nodiscard]] Result<void> write_render_exr(const HdrImage& image, const RenderMetadata& metadata,
                                            const std::filesystem::path& file);
// The brdfkit:* attributes of an EXR written by write_render_exr (name without the prefix →
// value). Errors: those of the OpenEXR reader, naming the file.
[[nodiscard]] Result<std::vector<std::pair<std::string, std::string>>> read_render_exr_metadata(
    const std::filesystem::path& file);

enum class ToneCurve { Aces, Clamp };

struct ToneMapOptions {
    double exposure_ev = 0;
    ToneCurve curve = ToneCurve::Aces;
};

// One channel through exposure, curve and sRGB encoding, in [0, 1].
double tone_map_channel(double linear, const ToneMapOptions& options);
// 8-bit sRGB, RGB interleaved, row 0 at the top.
std::vector<uint8_t> tone_map_srgb8(const HdrImage& image, const ToneMapOptions& options);
// PNG through OpenCV, written atomically. Errors: InvalidArgument, Io.
[[nodiscard]] Result<void> write_tonemapped_png(const HdrImage& image, const ToneMapOptions& options,
                                                const std::filesystem::path& file);

}  // namespace brdfkit
