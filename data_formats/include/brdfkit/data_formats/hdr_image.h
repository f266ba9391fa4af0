// hdr_image.h — linear high-dynamic-range RGB(A) images: OpenEXR and Radiance RGBE (.hdr)
// readers/writers, luminance statistics, and the equirectangular (lat-long) environment-map
// convention that every brdfkit module uses.
//
// Pixels are linear floats in the file's own units: for Radiance files radiance in W/(sr·m²)
// per channel as stored (Radiance reads them back as luminance with 179 lm/W), with the
// header's EXPOSURE (and COLORCORR) already divided out; for OpenEXR whatever the producer
// wrote (usually relative scene-linear). No colour-space conversion is applied: primaries are
// reported (Radiance PRIMARIES, EXR chromaticities) in `HdrSourceInfo::header_lines`, not used.
//
// Equirectangular convention (also docs/equirect.md), world frame z up as in the BRDF local
// frame (normal +z), and identical to Blender/Cycles' and thus to the Poly Haven HDRIs:
//   u in [0,1) left to right, v in [0,1] top to bottom; pixel (x, y) has its centre at
//   u = (x + 0.5) / W, v = (y + 0.5) / H; row 0 is the zenith side.
//   polar angle from the zenith   theta = pi * v
//   azimuth (about +z, from +x counter-clockwise seen from above)   phi = pi - 2 pi u
//   direction = (sin theta cos phi, sin theta sin phi, cos theta)
// So the image centre (u = 0.5) looks along +x, u = 0.25 along +y, u = 0.75 along -y, and the
// left/right edges along -x; azimuth decreases (turns clockwise seen from above) as u grows.
// In degrees: phi_deg = 180 - u_deg, where u_deg = 360 u (Blender's atan2(y, x) = 180 - u_deg).
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace brdfkit {

// Stated caps for every HDR reader and writer (above them: LimitExceeded). 2^28 pixels is a
// 23170² panorama: 3 GiB of RGB floats, the most we ever allocate for one image.
inline constexpr int kMaxHdrSide = 65536;
inline constexpr int64_t kMaxHdrPixels = int64_t(1) << 28;
// Memory follows the data, not the header (docs/fuzzing.md): the readers allocate the pixel
// buffer only as pixel data decode — RGBE per decoded scanline (after checking the file can hold
// one 4-byte scanline per row), OpenEXR per decoded block of rows — so a header that lies about
// the size of a short file costs at most what the file really holds plus one block (≤ 16 MiB).
// The one exception, OpenEXR display-window pixels outside the data window (zeros, valid per the
// format, not backed by data), is capped here: more padding than this is refused.
inline constexpr int64_t kMaxExrPaddingBytes = int64_t(64) << 20;

enum class HdrFormat { Unknown, OpenExr, Radiance };
const char* to_string(HdrFormat format);

// Where an image came from, for `brdfkit info` and for error reports. Filled by the readers;
// the writers ignore it (a written file describes itself).
struct HdrSourceInfo {
    HdrFormat format = HdrFormat::Unknown;
    // EXR: "none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab".
    // Radiance: "rle" (every scanline new-style run-length), "flat", "old-rle" or "mixed".
    std::string compression;
    // EXR: "half", "float", "uint" or "mixed" (of the channels read); Radiance: "rgbe".
    std::string pixel_type;
    // Radiance: product of all EXPOSURE= lines (1 if none); the stored values were divided by
    // it, so `pixels` are in the file's physical units. 1 for EXR.
    double exposure = 1.0;
    // Radiance: product of COLORCORR= lines per channel, also divided out. {1,1,1} for EXR.
    double color_correction[3] = {1, 1, 1};
    // Radiance: the resolution line as found ("-Y 512 +X 1024").
    std::string orientation;
    // Radiance: header lines as found, except the magic, FORMAT=, EXPOSURE= and COLORCORR=
    // (those are reported above). EXR: one "name (type) = value" line per header attribute.
    std::vector<std::string> header_lines;
    // Channels found in the file, in file order (EXR: "R", "G", "B", "A", "Y", ...).
    std::vector<std::string> file_channels;
    // EXR: every string attribute of the header (name → whole value), in header order; a
    // brdfkit render's metadata is among them (render/render_output.h). Empty for Radiance.
    std::vector<std::pair<std::string, std::string>> string_attributes;

    std::string to_string() const;
};

// A linear RGB(A) float image, row-major, row 0 at the top, channels interleaved.
struct HdrImage {
    int width = 0, height = 0;
    int channels = 3;           // 3 (RGB) or 4 (RGBA; as in EXR, colour premultiplied by alpha)
    std::vector<float> pixels;  // width * height * channels
    HdrSourceInfo source;

    HdrImage() = default;
    // A black image; aborts (BRDFKIT_CHECK) on sizes outside [1, kMaxHdrSide] or above
    // kMaxHdrPixels, or channels other than 3 or 4 — callers validate untrusted sizes first.
    HdrImage(int width, int height, int channels = 3);

    size_t index(int x, int y, int c) const {
        return (size_t(y) * size_t(width) + size_t(x)) * size_t(channels) + size_t(c);
    }
    // Unchecked access; 0 <= x < width, 0 <= y < height, 0 <= c < channels.
    float at(int x, int y, int c) const { return pixels[index(x, y, c)]; }
    float& at(int x, int y, int c) { return pixels[index(x, y, c)]; }
    size_t pixel_count() const { return size_t(width) * size_t(height); }

    // InvalidArgument unless sizes are in range, channels is 3 or 4 and pixels.size() matches.
    [[nodiscard]] Result<void> validate() const;
    std::string to_string() const;  // "1024x512 RGB, radiance rle rgbe, exposure 1"
};

// ---- OpenEXR -------------------------------------------------------------------------------

enum class ExrPixelType { Half, Float };

// What write_exr does with finite values beyond half's range (|v| > 65504) when asked for Half.
enum class HalfOverflow {
    PromoteToFloat,  // write the whole file as float instead, with a log warning (default:
                     // an HDRI's sun often exceeds 65504 and clipping it is the defect we fight)
    Clamp,           // clamp to ±65504, with a log warning naming the count
    Error,           // refuse with InvalidArgument
};

struct ExrWriteOptions {
    ExrPixelType pixel_type = ExrPixelType::Half;
    // One of "none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab"
    // (case-insensitive); pxr24, b44(a) and dwa(a/b) are lossy.
    std::string compression = "zip";
    HalfOverflow half_overflow = HalfOverflow::PromoteToFloat;
    // String attributes (name → value) written into the header after software = "brdfkit".
    std::vector<std::pair<std::string, std::string>> string_attributes;
};

// Reads part 0 of a scanline or tiled OpenEXR file: channels R, G, B (+ A if present), or a
// luminance-only Y file (grey RGB), or luminance/chroma Y+RY+BY (converted by the library at
// half precision); half, float and uint channels become float. The image is the display
// window; pixels outside the data window are 0, data outside the display window is dropped.
// NaN and Inf are kept as stored (luminance_stats counts them). Every OpenEXR exception
// becomes an error naming the file.
// Errors: NotFound, Io, LimitExceeded (display or data window above the caps), Malformed
// (not an EXR, truncated or corrupt), Unsupported (deep data, no R/G/B or Y channels).
[[nodiscard]] Result<HdrImage> read_exr(const std::filesystem::path& file);
// The same from the file's bytes in memory (an Imf::IStream over them; for fuzzing and tests).
// `name` stands for the file in messages.
[[nodiscard]] Result<HdrImage> parse_exr(std::string bytes, std::string_view name);

// Writes a single-part scanline EXR with channels R, G, B (+ A), display = data window, the
// attribute software = "brdfkit" and options.string_attributes, written atomically
// (write_file_atomic). Non-finite values are written as they are (EXR can hold them).
// Errors: InvalidArgument (invalid image, unknown compression name, half overflow with
// HalfOverflow::Error), Io.
[[nodiscard]] Result<void> write_exr(const HdrImage& image, const std::filesystem::path& file,
                                     const ExrWriteOptions& options = {});

// ---- Radiance RGBE ---------------------------------------------------------------------------

enum class RgbeEncoding { Flat, RunLength };

// Reads a Radiance picture: magic "#?RADIANCE" or "#?RGBE", FORMAT=32-bit_rle_rgbe (xyze is
// refused as Unsupported: converting it needs the file's primaries and white), all 8
// resolution-line orientations, flat, new-style RLE and old-style RLE scanlines in any mix.
// A byte triple (m, e) decodes to (m + 0.5) · 2^(e − 136), the bin centre, as Radiance and
// Blender do (e = 0 is black); then EXPOSURE and COLORCORR are divided out.
// Errors: NotFound, Io, Malformed (bad magic, header, resolution line, or a scanline —
// "scanline 17: run overruns the line"), Unsupported (xyze or another FORMAT), LimitExceeded
// (width or height > kMaxHdrSide or W·H > kMaxHdrPixels).
[[nodiscard]] Result<HdrImage> read_rgbe(const std::filesystem::path& file);
// The same from bytes in memory; `name` stands for the file in messages.
[[nodiscard]] Result<HdrImage> parse_rgbe(std::string_view bytes, std::string_view name);

// Writes "#?RADIANCE", a SOFTWARE=brdfkit line, FORMAT=32-bit_rle_rgbe and "-Y H +X W", then
// scanlines top to bottom: new-style RLE when requested and 8 <= width < 32768, flat otherwise.
// Alpha is dropped. Floats become RGBE per Ward (frexp of the largest channel, mantissas
// truncated); values below 2^-128-ish become black. Refuses NaN and ±Inf (InvalidArgument naming
// the count and the first pixel): RGBE cannot store them and guessing hides a bug upstream.
// Negative values (RGBE has no sign) are clamped to 0 and values above the largest RGBE value
// (~1.7e38) to it, each with a log warning naming the count.
// Errors: InvalidArgument, Io.
[[nodiscard]] Result<void> write_rgbe(const HdrImage& image, const std::filesystem::path& file,
                                      RgbeEncoding encoding = RgbeEncoding::RunLength);
// The bytes write_rgbe writes (same checks and errors; `name` labels them).
[[nodiscard]] Result<std::string> encode_rgbe(const HdrImage& image, RgbeEncoding encoding,
                                              std::string_view name);

// ---- dispatch --------------------------------------------------------------------------------

// Reads by content (EXR magic 76 2f 31 01, or "#?"), falling back to the extension.
// Errors: those of read_exr/read_rgbe, Unsupported (neither format).
[[nodiscard]] Result<HdrImage> read_hdr_image(const std::filesystem::path& file);
// Writes by extension: .exr (default ExrWriteOptions), .hdr / .pic / .rgbe (RLE).
// Errors: those of the writers, Unsupported (other extensions).
[[nodiscard]] Result<void> write_hdr_image(const HdrImage& image, const std::filesystem::path& file);

// ---- statistics ------------------------------------------------------------------------------

// Rec.709 luminance Y = 0.2126 R + 0.7152 G + 0.0722 B per pixel, in the image's units, over
// the pixels whose Y is finite (alpha ignored). With no finite pixel, min/max/mean/median are 0.
struct LuminanceStats {
    double min = 0, max = 0, mean = 0, median = 0;  // median of an even count: mean of the two
    int64_t finite = 0;     // pixels that entered the statistics
    int64_t nonfinite = 0;  // pixels whose Y is NaN or ±Inf (any channel non-finite)
    int64_t negative = 0;   // finite pixels with Y < 0
    int max_x = -1, max_y = -1;  // the brightest pixel (first in row-major order)

    std::string to_string() const;
};
LuminanceStats luminance_stats(const HdrImage& image);

// ---- equirectangular mapping -------------------------------------------------------------

// Unit direction of (u, v) per the convention at the top of this file; u is taken modulo 1,
// v is clamped to [0, 1].
Vec3d equirect_direction(double u, double v);
// Inverse of equirect_direction: u in [0, 1), v in [0, 1]. On the poles u = 0.5 (phi = 0).
// `dir` need not be unit length but must be non-zero.
std::pair<double, double> equirect_uv(const Vec3d& dir);
// Exact solid angle (sr) of each pixel in row `row` of a width x height equirect image:
// (2 pi / width) (cos theta0 - cos theta1), evaluated without cancellation. The rows sum to 4 pi.
// Aborts (BRDFKIT_CHECK) unless 0 <= row < height and width, height >= 1.
double equirect_pixel_solid_angle(int row, int width, int height);

}  // namespace brdfkit
