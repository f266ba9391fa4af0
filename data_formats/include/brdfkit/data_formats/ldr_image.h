// ldr_image.h — 8-bit display images: PNG and JPEG, read as linear light and written from a
// linear HdrImage through a tone curve. The one home of brdfkit's PNG/JPEG codecs (OpenCV's
// imgcodecs, in ldr_image.cpp only); every 8-bit output file goes through write_png.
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
#include <span>
#include <vector>

namespace brdfkit {

enum class ToneCurve { Aces, Clamp };

struct ToneMapOptions {
    double exposure_ev = 0;
    ToneCurve curve = ToneCurve::Aces;
};

// One channel through exposure, curve and sRGB encoding, in [0, 1].
double tone_map_channel(double linear, const ToneMapOptions& options);
// 8-bit sRGB, RGB interleaved, row 0 at the top.
std::vector<uint8_t> tone_map_srgb8(const HdrImage& image, const ToneMapOptions& options);

// `rgb` (width × height, RGB interleaved, row 0 at the top) as an 8-bit PNG, written atomically
// (write_file_atomic). Errors: InvalidArgument (sizes < 1 or rgb.size() ≠ 3 · width · height), Io.
[[nodiscard]] Result<void> write_png(std::span<const uint8_t> rgb, int width, int height,
                                     const std::filesystem::path& file);
// tone_map_srgb8 then write_png. Errors: InvalidArgument (invalid image), Io.
[[nodiscard]] Result<void> write_tonemapped_png(const HdrImage& image, const ToneMapOptions& options,
                                                const std::filesystem::path& file);

// A PNG or JPEG (8 or 16 bits per channel, grey or colour) as linear RGB: the sRGB transfer
// curve is undone (IEC 61966-2-1). Errors: NotFound, Malformed (unreadable), LimitExceeded
// (above kMaxHdrPixels), each naming the file.
[[nodiscard]] Result<HdrImage> read_ldr_image(const std::filesystem::path& file);

// A backplate photograph from disk: PNG or JPEG through read_ldr_image, or EXR/HDR through
// read_hdr_image, by extension. Errors: those of the readers, Unsupported (another extension).
[[nodiscard]] Result<HdrImage> read_backplate(const std::filesystem::path& file);

}  // namespace brdfkit
