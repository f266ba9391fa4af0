// rgbe_io.cpp — our own Radiance RGBE (.hdr) codec.
//
// Why not OpenCV's imread/imwrite (already a dependency of render/): its HDR reader returns an
// empty Mat with no reason on any failure, ignores EXPOSURE (so absolute radiance is off by the
// header's factor), and allocates from the resolution line without checking that the file can
// hold the image. The format is small enough to do right: Greg Ward, "Real Pixels", Graphics
// Gems II (1991), and Radiance's src/common/color.c and header.c for the scanline encodings.
//
// Layout: "#?RADIANCE" or "#?RGBE", header lines, a blank line, the resolution line, then one
// scanline per major-axis step. A scanline is either
//   new-style RLE  (8 <= length <= 32767): bytes 2, 2, length>>8, length&255, then the four byte
//                  planes (R, G, B, E) each as runs (code > 128: code-128 copies of one byte)
//                  and literals (code 1..128: that many bytes);
//   flat           4 bytes per pixel;
//   old-style RLE  flat pixels where (1, 1, 1, n) repeats the previous pixel n << shift times,
//                  shift growing by 8 for each consecutive repeat record.
#include <brdfkit/core/log.h>
#include <brdfkit/core/text.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/hdr_image.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string_view>

namespace brdfkit {
namespace {

constexpr Logger kLog("data_formats");

constexpr int kMinRleLength = 8;       // Radiance's MINELEN
constexpr int kMaxRleLength = 0x7fff;  // Radiance's MAXELEN
// The largest value RGBE holds: mantissa 255 with exponent byte 255 (decoded as bin centre
// 255.5 * 2^119, but we clamp writes to the bin's lower edge so encoding stays in range).
const double kMaxRgbeValue = std::ldexp(255.0, 255 - 136);

std::string quoted(const std::filesystem::path& file) { return "'" + file.string() + "'"; }

// Parses a finite positive double that fills all of `text` (after trimming).
bool parse_positive(const std::string& text, double& out) {
    if (text.empty()) return false;
    char* end = nullptr;
    out = std::strtod(text.c_str(), &end);
    return end == text.c_str() + text.size() && std::isfinite(out) && out > 0;
}

// One axis token of the resolution line: sign, axis letter, count.
struct AxisToken {
    char sign = 0, axis = 0;
    int64_t count = 0;
};

// Parses "[+-][XY] N [+-][XY] M" (whitespace-separated). Returns false on any deviation.
bool parse_resolution(std::string_view line, AxisToken& first, AxisToken& second) {
    size_t p = 0;
    auto skip_space = [&] {
        while (p < line.size() && (line[p] == ' ' || line[p] == '\t')) ++p;
    };
    auto axis = [&](AxisToken& t) {
        skip_space();
        if (p + 2 > line.size()) return false;
        t.sign = line[p];
        t.axis = line[p + 1];
        if ((t.sign != '+' && t.sign != '-') || (t.axis != 'X' && t.axis != 'Y')) return false;
        p += 2;
        if (p >= line.size() || (line[p] != ' ' && line[p] != '\t')) return false;
        skip_space();
        const size_t start = p;
        t.count = 0;
        while (p < line.size() && std::isdigit(static_cast<unsigned char>(line[p]))) {
            if (t.count > int64_t(1) << 40) return false;  // absurd; reported as malformed
            t.count = t.count * 10 + (line[p] - '0');
            ++p;
        }
        return p > start;
    };
    if (!axis(first) || !axis(second)) return false;
    skip_space();
    if (p != line.size()) return false;
    return first.axis != second.axis;
}

// Decodes one scanline of `length` pixels starting at bytes[pos] into out[0 .. 4*length).
// On success advances pos and returns "" ; otherwise returns what is wrong.
enum class ScanlineKind { NewRle, Flat, OldRle };

std::string decode_scanline(std::string_view bytes, size_t& pos, int length, uint8_t* out,
                            ScanlineKind& kind) {
    const size_t n = bytes.size();
    auto byte = [&](size_t i) { return static_cast<uint8_t>(bytes[i]); };
    if (length >= kMinRleLength && length <= kMaxRleLength && pos + 4 <= n && byte(pos) == 2 &&
        byte(pos + 1) == 2 && (byte(pos + 2) & 0x80) == 0) {
        kind = ScanlineKind::NewRle;
        const int declared = (int(byte(pos + 2)) << 8) | int(byte(pos + 3));
        if (declared != length)
            return str("run-length scanline declares length ", declared, ", the image's is ", length);
        pos += 4;
        for (int c = 0; c < 4; ++c) {
            int i = 0;
            while (i < length) {
                if (pos >= n) return str("file ends in channel ", c, " at pixel ", i);
                int code = byte(pos++);
                if (code > 128) {
                    code -= 128;
                    if (code > length - i)
                        return str("run of ", code, " at pixel ", i, " (channel ", c,
                                   ") overruns the line of ", length);
                    if (pos >= n) return str("file ends in a run in channel ", c, " at pixel ", i);
                    const uint8_t value = byte(pos++);
                    for (int k = 0; k < code; ++k) out[4 * (i + k) + c] = value;
                    i += code;
                } else {
                    if (code == 0) return str("zero-length literal in channel ", c, " at pixel ", i);
                    if (code > length - i)
                        return str("literal of ", code, " at pixel ", i, " (channel ", c,
                                   ") overruns the line of ", length);
                    if (n - pos < size_t(code))
                        return str("file ends in a literal in channel ", c, " at pixel ", i);
                    for (int k = 0; k < code; ++k) out[4 * (i + k) + c] = byte(pos + size_t(k));
                    pos += size_t(code);
                    i += code;
                }
            }
        }
        return {};
    }
    // Flat, possibly with old-style repeat records.
    kind = ScanlineKind::Flat;
    int i = 0;
    int shift = 0;
    while (i < length) {
        if (n - pos < 4) return str("file ends at pixel ", i, " of ", length);
        const uint8_t r = byte(pos), g = byte(pos + 1), b = byte(pos + 2), e = byte(pos + 3);
        pos += 4;
        if (r == 1 && g == 1 && b == 1) {
            kind = ScanlineKind::OldRle;
            if (i == 0) return "old-style repeat record before any pixel";
            if (shift > 24) return str("more than 4 consecutive repeat records at pixel ", i);
            const uint64_t count = uint64_t(e) << shift;
            if (count > uint64_t(length - i))
                return str("repeat of ", count, " at pixel ", i, " overruns the line of ", length);
            for (uint64_t k = 0; k < count; ++k) std::memcpy(out + 4 * (i + int(k)), out + 4 * (i - 1), 4);
            i += int(count);
            shift += 8;
        } else {
            out[4 * i + 0] = r;
            out[4 * i + 1] = g;
            out[4 * i + 2] = b;
            out[4 * i + 3] = e;
            ++i;
            shift = 0;
        }
    }
    return {};
}

// Lines of the text part of a Radiance file, read from `pos` on.
struct RgbeCursor {
    std::string_view bytes;
    size_t pos = 0;

    // The next line without its '\n' (and a '\r' before it); false when no '\n' follows.
    bool next_line(std::string_view& line) {
        const size_t eol = bytes.find('\n', pos);
        if (eol == std::string_view::npos) return false;
        line = bytes.substr(pos, eol - pos);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        pos = eol + 1;
        return true;
    }
};

// One header line after the magic (line number `line_no`) into `info`.
Result<void> read_rgbe_header_line(const std::string& name, const std::string& text, int line_no, HdrSourceInfo& info,
                                   bool& have_format) {
    auto malformed = [&](const std::string& what) { return unexpected(ErrorCode::Malformed, name + ": " + what); };
    if (text.rfind("FORMAT=", 0) == 0) {
        const std::string value(trim(std::string_view(text).substr(7)));
        if (value == "32-bit_rle_xyze")
            return unexpected(ErrorCode::Unsupported, name + ": FORMAT=32-bit_rle_xyze (CIE XYZ pixels) is not supported; "
                                                             "convert it to RGB first (Radiance: ra_xyze -r)");
        if (value != "32-bit_rle_rgbe")
            return unexpected(ErrorCode::Unsupported, name + ": unknown FORMAT='" + value.substr(0, 60) + "'");
        have_format = true;
    } else if (text.rfind("EXPOSURE=", 0) == 0) {
        double e = 0;
        if (!parse_positive(std::string(trim(std::string_view(text).substr(9))), e))
            return malformed(str("header line ", line_no, ": EXPOSURE must be a positive number, got '", text.substr(0, 60),
                                 "'"));
        info.exposure *= e;  // Radiance: exposures accumulate multiplicatively
    } else if (text.rfind("COLORCORR=", 0) == 0) {
        const std::string rest = text.substr(10);
        const char* p = rest.c_str();
        for (double& cc : info.color_correction) {
            char* end = nullptr;
            const double v = std::strtod(p, &end);
            if (end == p || !std::isfinite(v) || v <= 0)
                return malformed(str("header line ", line_no, ": COLORCORR needs three positive numbers, got '",
                                     text.substr(0, 60), "'"));
            cc *= v;
            p = end;
        }
    } else {
        info.header_lines.push_back(text);
    }
    return {};
}

// The magic line and the header up to its blank line, into `info`.
Result<void> read_rgbe_header(const std::string& name, RgbeCursor& cursor, HdrSourceInfo& info) {
    auto malformed = [&](const std::string& what) { return unexpected(ErrorCode::Malformed, name + ": " + what); };
    const std::string_view bytes = cursor.bytes;
    std::string_view line;
    if (bytes.size() < 2 || bytes[0] != '#' || bytes[1] != '?')
        return malformed("not a Radiance picture (no '#?RADIANCE' or '#?RGBE' magic)");
    if (!cursor.next_line(line)) return malformed("file ends inside the magic line");
    const std::string magic(trim(line));
    if (magic != "#?RADIANCE" && magic != "#?RGBE")
        return malformed("unknown magic '" + magic.substr(0, 40) + "', expected #?RADIANCE or #?RGBE");
    info.format = HdrFormat::Radiance;
    info.pixel_type = "rgbe";
    bool have_format = false;
    int line_no = 1;
    while (true) {
        if (!cursor.next_line(line)) return malformed("file ends inside the header (no blank line after it)");
        ++line_no;
        if (trim(line).empty()) break;
        BRDFKIT_TRY(read_rgbe_header_line(name, std::string(line), line_no, info, have_format));
    }
    // Radiance itself assumes rgbe when FORMAT is absent (old files lack it); so do we.
    if (!have_format) kLog.debug(name + ": no FORMAT line; assuming 32-bit_rle_rgbe as Radiance does");
    return {};
}

// The resolution line: which axis the scanlines run along, and in which directions.
struct RgbeLayout {
    AxisToken major, minor;
    int width = 0, height = 0;
    int scanlines = 0, length = 0;  // scanline count and pixels per scanline
};

Result<RgbeLayout> read_resolution(const std::string& name, RgbeCursor& cursor, HdrSourceInfo& info) {
    auto malformed = [&](const std::string& what) { return unexpected(ErrorCode::Malformed, name + ": " + what); };
    std::string_view line;
    if (!cursor.next_line(line)) return malformed("file ends before the resolution line ends");
    RgbeLayout l;
    if (!parse_resolution(line, l.major, l.minor))
        return malformed("bad resolution line '" + std::string(line.substr(0, 60)) + "', expected e.g. '-Y 512 +X 1024'");
    info.orientation = std::string(line);
    const AxisToken& ty = l.major.axis == 'Y' ? l.major : l.minor;
    const AxisToken& tx = l.major.axis == 'X' ? l.major : l.minor;
    if (tx.count < 1 || ty.count < 1) return malformed("resolution line '" + info.orientation + "' has a zero size");
    if (tx.count > kMaxHdrSide || ty.count > kMaxHdrSide || tx.count * ty.count > kMaxHdrPixels)
        return unexpected(ErrorCode::LimitExceeded, str(name, ": image ", tx.count, "x", ty.count,
                                                        " is above the reader's limit of ", kMaxHdrSide, " per side and ",
                                                        kMaxHdrPixels, " pixels"));
    l.width = int(tx.count), l.height = int(ty.count);
    l.scanlines = int(l.major.count), l.length = int(l.minor.count);
    return l;
}

// Every scanline's RGBE bytes in file order; the compression seen into `info`.
Result<std::vector<uint8_t>> decode_scanlines(const std::string& name, RgbeCursor& cursor, const RgbeLayout& l,
                                              HdrSourceInfo& info) {
    auto malformed = [&](const std::string& what) { return unexpected(ErrorCode::Malformed, name + ": " + what); };
    const std::string_view bytes = cursor.bytes;
    // Every scanline needs at least 4 bytes in any encoding (one pixel, or the RLE header).
    // Checked before anything is allocated; the pixel buffer then grows only with data that
    // actually decodes, so a lying header costs at most what the file really holds.
    const size_t payload = bytes.size() - cursor.pos;
    if (payload < size_t(l.scanlines) * 4)
        return malformed(str("truncated: ", payload, " bytes after the resolution line cannot hold ", l.scanlines,
                             " scanlines (at least ", size_t(l.scanlines) * 4, " bytes)"));
    std::vector<uint8_t> rgbe;
    rgbe.reserve(std::min(size_t(l.scanlines) * size_t(l.length) * 4, payload * 4));
    int counts[3] = {0, 0, 0};  // NewRle, Flat, OldRle
    for (int s = 0; s < l.scanlines; ++s) {
        const size_t at = rgbe.size();
        rgbe.resize(at + size_t(l.length) * 4);
        ScanlineKind kind = ScanlineKind::Flat;
        const std::string problem = decode_scanline(bytes, cursor.pos, l.length, rgbe.data() + at, kind);
        if (!problem.empty()) return malformed(str("scanline ", s, ": ", problem));
        ++counts[int(kind)];
    }
    if (cursor.pos != bytes.size())
        kLog.debug(str(name, ": ", bytes.size() - cursor.pos, " bytes after the last scanline ignored"));
    const int kinds = (counts[0] > 0) + (counts[1] > 0) + (counts[2] > 0);
    info.compression = kinds > 1 ? "mixed" : counts[0] ? "rle" : counts[2] ? "old-rle" : "flat";
    return rgbe;
}

// Bytes → floats, placing each scanline per the orientation (+Y is up, +X is right).
Result<void> rgbe_to_pixels(const std::string& name, const std::vector<uint8_t>& rgbe, const RgbeLayout& l,
                            HdrImage& image) {
    auto malformed = [&](const std::string& what) { return unexpected(ErrorCode::Malformed, name + ": " + what); };
    const HdrSourceInfo& info = image.source;
    // The products of several EXPOSURE/COLORCORR lines can leave float's range even when every
    // line is a finite positive number.
    for (const double d : {info.exposure, info.color_correction[0], info.color_correction[1], info.color_correction[2]})
        if (!(std::isfinite(d) && d > 0))
            return malformed(str("the product of the EXPOSURE/COLORCORR lines is ", d, ", not a finite positive factor"));
    double scale[3][256];
    for (int c = 0; c < 3; ++c) {
        const double divisor = info.exposure * info.color_correction[c];
        for (int m = 0; m < 256; ++m) scale[c][m] = (m + 0.5) / divisor;
    }
    image.width = l.width;
    image.height = l.height;
    image.channels = 3;
    image.pixels.assign(size_t(l.width) * size_t(l.height) * 3, 0.0f);
    const AxisToken& ty = l.major.axis == 'Y' ? l.major : l.minor;
    const AxisToken& tx = l.major.axis == 'X' ? l.major : l.minor;
    const bool rows_are_scanlines = l.major.axis == 'Y';
    const bool top_first = ty.sign == '-';
    const bool left_first = tx.sign == '+';
    for (int s = 0; s < l.scanlines; ++s) {
        const uint8_t* src = rgbe.data() + size_t(s) * size_t(l.length) * 4;
        for (int i = 0; i < l.length; ++i, src += 4) {
            const int sx = rows_are_scanlines ? i : s;
            const int sy = rows_are_scanlines ? s : i;
            const int x = left_first ? sx : l.width - 1 - sx;
            const int y = top_first ? sy : l.height - 1 - sy;
            float* dst = &image.pixels[image.index(x, y, 0)];
            if (src[3] == 0) continue;  // exponent 0 is black
            const double f = std::ldexp(1.0, int(src[3]) - 136);
            for (int c = 0; c < 3; ++c) {
                dst[c] = float(scale[c][src[c]] * f);
                // A tiny EXPOSURE (or COLORCORR) divides a large stored value past float's
                // range: refuse rather than hand Inf to the renderer.
                if (!std::isfinite(dst[c]))
                    return malformed(str("pixel ", x, ",", y, " channel ", c, " is ", double(scale[c][src[c]] * f),
                                         " after dividing by EXPOSURE ", info.exposure, " and COLORCORR ",
                                         info.color_correction[c], ": beyond float range"));
            }
        }
    }
    return {};
}

Result<HdrImage> decode_rgbe(std::string_view bytes, const std::filesystem::path& file) {
    const std::string name = quoted(file);
    if (bytes.empty()) return unexpected(ErrorCode::Malformed, name + ": empty file, not a Radiance picture");
    RgbeCursor cursor{bytes, 0};
    HdrImage image;
    BRDFKIT_TRY(read_rgbe_header(name, cursor, image.source));
    auto layout = read_resolution(name, cursor, image.source);
    if (!layout) return layout.error();
    auto rgbe = decode_scanlines(name, cursor, *layout, image.source);
    if (!rgbe) return rgbe.error();
    BRDFKIT_TRY(rgbe_to_pixels(name, *rgbe, *layout, image));
    return image;
}

// Ward's float → RGBE: the largest channel's frexp exponent is shared, mantissas truncated.
// Inputs are finite and >= 0 here, and <= kMaxRgbeValue.
std::array<uint8_t, 4> to_rgbe(double r, double g, double b) {
    const double mx = std::max({r, g, b});
    int e = 0;
    (void)std::frexp(mx, &e);  // mx = f * 2^e, f in [0.5, 1)
    if (!(mx > 0) || e + 128 < 1) return {0, 0, 0, 0};  // zero, or below the smallest exponent
    const double s = std::ldexp(1.0, 8 - e);               // exact power of two
    return {uint8_t(r * s), uint8_t(g * s), uint8_t(b * s), uint8_t(e + 128)};
}

void encode_plane_rle(const uint8_t* plane, int length, std::string& out) {
    // Runs of >= 3 equal bytes become (128 + n, byte), n <= 127; the rest literals of <= 128.
    auto run_at = [&](int i) {
        int n = 1;
        while (n < 127 && i + n < length && plane[i + n] == plane[i]) ++n;
        return n;
    };
    int i = 0;
    while (i < length) {
        const int run = run_at(i);
        if (run >= 3) {
            out.push_back(char(128 + run));
            out.push_back(char(plane[i]));
            i += run;
            continue;
        }
        const int start = i;
        while (i < length && i - start < 128) {
            if (i + 2 < length && plane[i] == plane[i + 1] && plane[i] == plane[i + 2]) break;
            ++i;
        }
        out.push_back(char(i - start));
        out.append(reinterpret_cast<const char*>(plane + start), size_t(i - start));
    }
}

}  // namespace

Result<HdrImage> read_rgbe(const std::filesystem::path& file) {
    auto bytes = read_file_bytes(file);
    if (!bytes) return bytes.error();
    return decode_rgbe(*bytes, file);
}

Result<HdrImage> parse_rgbe(std::string_view bytes, std::string_view name) {
    return decode_rgbe(bytes, std::filesystem::path(name));
}

Result<void> write_rgbe(const HdrImage& image, const std::filesystem::path& file,
                        RgbeEncoding encoding) {
    auto bytes = encode_rgbe(image, encoding, file.string());
    if (!bytes) return bytes.error();
    return write_file_atomic(file, *bytes);
}

Result<std::string> encode_rgbe(const HdrImage& image, RgbeEncoding encoding, std::string_view file) {
    const std::string name = quoted(std::filesystem::path(file));
    if (auto ok = image.validate(); !ok)
        return unexpected(ErrorCode::InvalidArgument, "cannot write " + name + ": " + ok.error().message);
    const int w = image.width, h = image.height;

    // Refuse NaN/Inf; clamp negatives and overflow (counted, warned).
    int64_t nonfinite = 0, negative = 0, overflow = 0;
    int bad_x = -1, bad_y = -1;
    double most_negative = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) {
                const float v = image.at(x, y, c);
                if (!std::isfinite(v)) {
                    if (nonfinite++ == 0) bad_x = x, bad_y = y;
                } else if (v < 0) {
                    ++negative;
                    most_negative = std::min(most_negative, double(v));
                } else if (double(v) > kMaxRgbeValue) {
                    ++overflow;
                }
            }
    if (nonfinite > 0)
        return unexpected(ErrorCode::InvalidArgument,
                          str("cannot write ", name, ": ", nonfinite,
                              " channel values are NaN or infinite (first at pixel ", bad_x, ",", bad_y,
                              "); RGBE cannot store them"));
    if (negative > 0)
        kLog.warning(str(name, ": ", negative, " negative channel values (down to ", most_negative,
                         ") written as 0; RGBE has no sign"));
    if (overflow > 0)
        kLog.warning(str(name, ": ", overflow, " channel values above ", kMaxRgbeValue,
                         " clamped to the largest RGBE value"));

    std::string out = "#?RADIANCE\n# Written by brdfkit\nSOFTWARE=brdfkit\nFORMAT=32-bit_rle_rgbe\n\n";
    out += str("-Y ", h, " +X ", w, "\n");
    const bool rle = encoding == RgbeEncoding::RunLength && w >= kMinRleLength && w <= kMaxRleLength;
    out.reserve(out.size() + size_t(w) * size_t(h) * (rle ? 3 : 4));
    std::vector<uint8_t> planes(size_t(w) * 4);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const auto clamp = [&](int c) {
                return std::clamp(double(image.at(x, y, c)), 0.0, kMaxRgbeValue);
            };
            const auto px = to_rgbe(clamp(0), clamp(1), clamp(2));
            if (rle) {
                for (int c = 0; c < 4; ++c) planes[size_t(c) * size_t(w) + size_t(x)] = px[size_t(c)];
            } else {
                // Ward's normalisation puts the largest mantissa in [128, 255], so a flat pixel
                // is never (1,1,1,n) (an old-RLE repeat) nor starts like an RLE header (2,2,<128).
                out.append(reinterpret_cast<const char*>(px.data()), 4);
            }
        }
        if (rle) {
            out.push_back(2);
            out.push_back(2);
            out.push_back(char(w >> 8));
            out.push_back(char(w & 0xff));
            for (int c = 0; c < 4; ++c) encode_plane_rle(planes.data() + size_t(c) * size_t(w), w, out);
        }
    }
    return out;
}

}  // namespace brdfkit
