// exr_io.cpp — OpenEXR reading and writing through the OpenEXR 3.1 C++ library. Every OpenEXR
// header stays in this file; every exception it throws is caught here and returned as an Error
// naming the file. Files are read whole through read_file_bytes (bounded, consistent NotFound /
// Io codes) and parsed from memory; writes go to memory and then through write_file_atomic.
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/hdr_image.h>

#include "exr_header_check.h"

#include <Imath/half.h>
#include <OpenEXR/ImfBoxAttribute.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfChromaticitiesAttribute.h>
#include <OpenEXR/ImfCompression.h>
#include <OpenEXR/ImfCompressionAttribute.h>
#include <OpenEXR/ImfDoubleAttribute.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIO.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfRgbaFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfTileDescriptionAttribute.h>
#include <OpenEXR/ImfVecAttribute.h>
#include <OpenEXR/Iex.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <mutex>
#include <sstream>

namespace brdfkit {
namespace {

constexpr Logger kLog("data_formats");
constexpr float kHalfMax = 65504.0f;

std::string quoted(const std::filesystem::path& file) { return "'" + file.string() + "'"; }

// OpenEXR checks a header's data window against these process-wide limits before it sizes any
// table from it, so a crafted header cannot make the library allocate gigabytes. Setting them is
// a process-wide side effect; brdfkit has no other OpenEXR user and the values are our own caps.
void set_library_limits() {
    static std::once_flag once;
    std::call_once(once, [] {
        Imf::Header::setMaxImageSize(kMaxHdrSide, kMaxHdrSide);
        Imf::Header::setMaxTileSize(kMaxHdrSide, kMaxHdrSide);
    });
}

// An Imf::IStream over bytes already in memory.
class MemoryIStream final : public Imf::IStream {
  public:
    MemoryIStream(const std::string& name, std::string& bytes) : Imf::IStream(name.c_str()), bytes_(bytes) {}
    bool isMemoryMapped() const override { return true; }
    bool read(char c[], int n) override {
        if (n < 0 || pos_ > bytes_.size() || bytes_.size() - pos_ < size_t(n))
            throw Iex::InputExc("unexpected end of file");
        std::memcpy(c, bytes_.data() + pos_, size_t(n));
        pos_ += size_t(n);
        return pos_ < bytes_.size();
    }
    char* readMemoryMapped(int n) override {
        if (n < 0 || pos_ > bytes_.size() || bytes_.size() - pos_ < size_t(n))
            throw Iex::InputExc("unexpected end of file");
        char* p = bytes_.data() + pos_;
        pos_ += size_t(n);
        return p;
    }
    uint64_t tellg() override { return pos_; }
    void seekg(uint64_t pos) override { pos_ = pos; }  // checked on the next read

  private:
    std::string& bytes_;
    uint64_t pos_ = 0;
};

// An Imf::OStream into a growing string (OpenEXR seeks back to patch the offset table).
class MemoryOStream final : public Imf::OStream {
  public:
    explicit MemoryOStream(const std::string& name) : Imf::OStream(name.c_str()) {}
    void write(const char c[], int n) override {
        if (n <= 0) return;
        if (bytes_.size() < pos_ + size_t(n)) bytes_.resize(pos_ + size_t(n));
        std::memcpy(bytes_.data() + pos_, c, size_t(n));
        pos_ += size_t(n);
    }
    uint64_t tellp() override { return pos_; }
    void seekp(uint64_t pos) override { pos_ = pos; }
    std::string take_bytes() { return std::move(bytes_); }

  private:
    std::string bytes_;
    uint64_t pos_ = 0;
};

struct CompressionName {
    const char* name;
    Imf::Compression value;
};
constexpr CompressionName kCompressions[] = {
    {"none", Imf::NO_COMPRESSION},     {"rle", Imf::RLE_COMPRESSION},
    {"zips", Imf::ZIPS_COMPRESSION},   {"zip", Imf::ZIP_COMPRESSION},
    {"piz", Imf::PIZ_COMPRESSION},     {"pxr24", Imf::PXR24_COMPRESSION},
    {"b44", Imf::B44_COMPRESSION},     {"b44a", Imf::B44A_COMPRESSION},
    {"dwaa", Imf::DWAA_COMPRESSION},   {"dwab", Imf::DWAB_COMPRESSION},
};

std::string compression_name(Imf::Compression c) {
    for (const auto& e : kCompressions)
        if (e.value == c) return e.name;
    return "unknown(" + std::to_string(int(c)) + ")";
}

const char* pixel_type_name(Imf::PixelType t) {
    switch (t) {
        case Imf::HALF: return "half";
        case Imf::FLOAT: return "float";
        case Imf::UINT: return "uint";
        default: return "unknown";
    }
}

std::string box_string(const Imath::Box2i& b) {
    return str("(", b.min.x, ",", b.min.y, ")-(", b.max.x, ",", b.max.y, ")");
}

std::string attribute_line(const std::string& name, const Imf::Attribute& a) {
    std::ostringstream os;
    os << name << " (" << a.typeName() << ")";
    if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&a)) {
        os << " = " << s->value().substr(0, 200);
    } else if (const auto* f = dynamic_cast<const Imf::FloatAttribute*>(&a)) {
        os << " = " << f->value();
    } else if (const auto* d = dynamic_cast<const Imf::DoubleAttribute*>(&a)) {
        os << " = " << d->value();
    } else if (const auto* i = dynamic_cast<const Imf::IntAttribute*>(&a)) {
        os << " = " << i->value();
    } else if (const auto* b = dynamic_cast<const Imf::Box2iAttribute*>(&a)) {
        os << " = " << box_string(b->value());
    } else if (const auto* v = dynamic_cast<const Imf::V2fAttribute*>(&a)) {
        os << " = (" << v->value().x << ", " << v->value().y << ")";
    } else if (const auto* c = dynamic_cast<const Imf::CompressionAttribute*>(&a)) {
        os << " = " << compression_name(c->value());
    } else if (const auto* ch = dynamic_cast<const Imf::ChromaticitiesAttribute*>(&a)) {
        const auto& chroma = ch->value();
        os << " = r(" << chroma.red.x << "," << chroma.red.y << ") g(" << chroma.green.x << "," << chroma.green.y
           << ") b(" << chroma.blue.x << "," << chroma.blue.y << ") w(" << chroma.white.x << "," << chroma.white.y << ")";
    }
    return os.str();
}

int64_t box_width(const Imath::Box2i& b) { return int64_t(b.max.x) - b.min.x + 1; }
int64_t box_height(const Imath::Box2i& b) { return int64_t(b.max.y) - b.min.y + 1; }

// The image buffer grows only as pixel data decodes (never from the header alone): before a
// decoded block is copied in, rows up to the block's last one are allocated (zero-filled: display
// rows above the data window come with the first block). decode_exr allocates the rows below the
// data window after all data have decoded. `rows` counts from the display window's top.
void grow_rows(HdrImage& image, int64_t rows) {
    const size_t need = size_t(rows) * size_t(image.width) * size_t(image.channels);
    if (image.pixels.size() < need) image.pixels.resize(need, 0.0f);
}

// Reads rows [y0, y1] of the data window intersected with the display window into `image`, in
// blocks of rows so that a data window wider than the display window never costs more than
// one block of temporary memory.
void read_channels(Imf::InputFile& in, const Imath::Box2i& dw, const Imath::Box2i& disp,
                   const std::vector<const char*>& names, bool grey, HdrImage& image) {
    const int64_t dw_w = box_width(dw);
    const int x0 = std::max(dw.min.x, disp.min.x), x1 = std::min(dw.max.x, disp.max.x);
    const int y0 = std::max(dw.min.y, disp.min.y), y1 = std::min(dw.max.y, disp.max.y);
    if (x0 > x1 || y0 > y1) return;  // no data inside the display window
    const int nch = int(names.size());
    const int64_t rows_per_block = std::clamp<int64_t>((int64_t(1) << 22) / (dw_w * nch), 1, 64);
    std::vector<float> block(size_t(rows_per_block * dw_w * nch));
    for (int by = y0; by <= y1; by += int(rows_per_block)) {
        const int ey = int(std::min<int64_t>(y1, by + rows_per_block - 1));
        Imf::FrameBuffer fb;
        for (int c = 0; c < nch; ++c) {
            fb.insert(names[size_t(c)],
                      Imf::Slice::Make(Imf::FLOAT, block.data() + c, Imath::V2i(dw.min.x, by), dw_w,
                                       ey - by + 1, sizeof(float) * size_t(nch),
                                       sizeof(float) * size_t(nch) * size_t(dw_w), 1, 1,
                                       /*fillValue=*/0.0));
        }
        in.setFrameBuffer(fb);
        in.readPixels(by, ey);
        grow_rows(image, int64_t(ey) - disp.min.y + 1);
        for (int y = by; y <= ey; ++y) {
            const float* row = block.data() + size_t(y - by) * size_t(dw_w) * size_t(nch);
            for (int x = x0; x <= x1; ++x) {
                const float* src = row + size_t(x - dw.min.x) * size_t(nch);
                float* dst = &image.pixels[image.index(x - disp.min.x, y - disp.min.y, 0)];
                if (grey) {
                    dst[0] = dst[1] = dst[2] = src[0];
                    if (nch == 2) dst[3] = src[1];
                } else {
                    for (int c = 0; c < nch; ++c) dst[c] = src[c];
                }
            }
        }
    }
}

// Luminance/chroma (Y, RY, BY) files: the library converts them to RGB at half precision.
void read_luminance_chroma(Imf::IStream& stream, const Imath::Box2i& dw, const Imath::Box2i& disp,
                           HdrImage& image) {
    Imf::RgbaInputFile in(stream);
    const int64_t dw_w = box_width(dw);
    const int x0 = std::max(dw.min.x, disp.min.x), x1 = std::min(dw.max.x, disp.max.x);
    const int y0 = std::max(dw.min.y, disp.min.y), y1 = std::min(dw.max.y, disp.max.y);
    if (x0 > x1 || y0 > y1) return;
    const int64_t rows_per_block = std::clamp<int64_t>((int64_t(1) << 20) / dw_w, 1, 64);
    std::vector<Imf::Rgba> block(size_t(rows_per_block * dw_w));
    for (int by = y0; by <= y1; by += int(rows_per_block)) {
        const int ey = int(std::min<int64_t>(y1, by + rows_per_block - 1));
        // Base pointer for pixel (0, 0), computed in integers as Slice::Make does, because
        // the data window origin may lie far from zero.
        const intptr_t base = reinterpret_cast<intptr_t>(block.data()) -
                              (intptr_t(by) * intptr_t(dw_w) + intptr_t(dw.min.x)) *
                                  intptr_t(sizeof(Imf::Rgba));
        in.setFrameBuffer(reinterpret_cast<Imf::Rgba*>(base), 1, size_t(dw_w));
        in.readPixels(by, ey);
        grow_rows(image, int64_t(ey) - disp.min.y + 1);
        for (int y = by; y <= ey; ++y)
            for (int x = x0; x <= x1; ++x) {
                const Imf::Rgba& p = block[size_t(y - by) * size_t(dw_w) + size_t(x - dw.min.x)];
                float* dst = &image.pixels[image.index(x - disp.min.x, y - disp.min.y, 0)];
                dst[0] = float(p.r);
                dst[1] = float(p.g);
                dst[2] = float(p.b);
                if (image.channels == 4) dst[3] = float(p.a);
            }
    }
}

// One level of a tiled file: its index (level x, level y), its size in pixels and its tile grid.
struct TileLevel {
    int lx, ly;
    int64_t w, h, nx, ny;
};

// The levels of a tiled file in the order of its tile offset table, by OpenEXR's rules
// (ImfTiledMisc): a mip-map has floor/ceil(log2 max(w, h)) + 1 levels of size
// max(1, ⌊size / 2^l⌋) (rounded up with ROUND_UP), a rip-map every (lx, ly) pair with lx
// fastest. Empty for an unknown level mode or a grid of more than `max_tiles` tiles.
std::vector<TileLevel> tile_levels(int64_t w, int64_t h, const Imf::TileDescription& t, int64_t max_tiles) {
    const bool up = t.roundingMode == Imf::ROUND_UP;
    auto levels_of = [&](int64_t size) {
        int n = 0;
        while ((int64_t(1) << n) < size && n < 62) ++n;              // ceil(log2 size)
        if (!up && n > 0 && (int64_t(1) << n) > size) --n;           // floor(log2 size)
        return n + 1;
    };
    auto level_size = [&](int64_t size, int l) {
        const int64_t b = int64_t(1) << l;
        int64_t s = size / b;
        if (up && s * b < size) ++s;
        return std::max<int64_t>(s, 1);
    };
    std::vector<std::pair<int, int>> order;
    switch (t.mode) {
        case Imf::ONE_LEVEL: order = {{0, 0}}; break;
        case Imf::MIPMAP_LEVELS:
            for (int l = 0; l < levels_of(std::max(w, h)); ++l) order.push_back({l, l});
            break;
        case Imf::RIPMAP_LEVELS:
            for (int ly = 0; ly < levels_of(h); ++ly)
                for (int lx = 0; lx < levels_of(w); ++lx) order.push_back({lx, ly});
            break;
        default: return {};
    }
    std::vector<TileLevel> levels;
    int64_t tiles = 0;
    for (const auto& [lx, ly] : order) {
        const int64_t lw = level_size(w, lx), lh = level_size(h, ly);
        const TileLevel level{lx, ly, lw, lh, (lw + t.xSize - 1) / t.xSize, (lh + t.ySize - 1) / t.ySize};
        tiles += level.nx * level.ny;
        if (tiles > max_tiles) return {};
        levels.push_back(level);
    }
    return levels;
}

// The tiled counterpart of check_uncompressed_chunks below, for single-part files of one level,
// mip-mapped or rip-mapped: every tile chunk must lie in the file, name a tile of a level of the
// file and declare exactly that tile's size (edge tiles are smaller).
std::string check_uncompressed_tiles(std::string_view bytes, size_t table_at, const Imath::Box2i& dw,
                                     const Imf::TileDescription& tiles, const Imf::ChannelList& channels) {
    if (table_at == 0 || tiles.xSize < 1 || tiles.ySize < 1) return {};
    if (tiles.mode != Imf::ONE_LEVEL && tiles.mode != Imf::MIPMAP_LEVELS && tiles.mode != Imf::RIPMAP_LEVELS)
        return "unknown tile level mode " + std::to_string(int(tiles.mode));
    const int64_t tw = tiles.xSize, th = tiles.ySize;
    const int64_t table_room = int64_t((bytes.size() - std::min(bytes.size(), table_at)) / 8);
    const std::vector<TileLevel> levels = tile_levels(box_width(dw), box_height(dw), tiles, table_room);
    if (levels.empty()) return "the tile offset table runs past the end of the file";
    int64_t pixel_bytes = 0;
    for (auto c = channels.begin(); c != channels.end(); ++c) pixel_bytes += c.channel().type == Imf::HALF ? 2 : 4;
    size_t entry = 0;
    for (size_t li = 0; li < levels.size(); ++li)
        for (int64_t i = 0; i < levels[li].nx * levels[li].ny; ++i, ++entry) {
            uint64_t offset;
            std::memcpy(&offset, bytes.data() + table_at + entry * 8, 8);
            if (offset > bytes.size() || bytes.size() - offset < 20)
                return "tile " + std::to_string(entry) + " starts at offset " + std::to_string(offset) +
                       ", outside the file of " + std::to_string(bytes.size()) + " bytes";
            int32_t head[5];  // tile x, tile y, level x, level y, data size
            std::memcpy(head, bytes.data() + offset, 20);
            const auto named = std::find_if(levels.begin(), levels.end(), [&](const TileLevel& l) {
                return l.lx == head[2] && l.ly == head[3];
            });
            if (named == levels.end() || head[0] < 0 || head[0] >= named->nx || head[1] < 0 || head[1] >= named->ny)
                return "chunk at offset " + std::to_string(offset) + " names tile (" + std::to_string(head[0]) + ", " +
                       std::to_string(head[1]) + ") of level (" + std::to_string(head[2]) + ", " +
                       std::to_string(head[3]) + "), which the file's " + std::to_string(levels.size()) +
                       "-level tile grid (level 0: " + std::to_string(levels[0].nx) + "x" +
                       std::to_string(levels[0].ny) + " tiles) does not have";
            const int64_t expected = std::min(tw, named->w - head[0] * tw) * std::min(th, named->h - head[1] * th) *
                                     pixel_bytes;
            if (int64_t(head[4]) != expected || uint64_t(std::max(head[4], 0)) > bytes.size() - offset - 20)
                return "uncompressed tile (" + std::to_string(head[0]) + ", " + std::to_string(head[1]) + ") of level (" +
                       std::to_string(head[2]) + ", " + std::to_string(head[3]) + ") declares " +
                       std::to_string(head[4]) + " bytes of pixel data, its channels need " + std::to_string(expected);
        }
    return {};
}

// Number of integers x in [lo, hi] with x mod s == 0 (floor division: windows may be negative).
int64_t multiples_in(int64_t lo, int64_t hi, int64_t s) {
    auto floor_div = [](int64_t a, int64_t b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0))); };
    return floor_div(hi, s) - floor_div(lo - 1, s);
}

// An uncompressed scan-line chunk is copied into the frame buffer by the size its line should
// have, not by the size its chunk header declares: OpenEXR 3.1 reads past the chunk when the
// declared size is smaller (fuzz finding: a SEGV in copyIntoFrameBuffer for a 32784-pixel-wide
// data window in a 1 KB file). So every chunk of an uncompressed single-part scan-line file must
// declare exactly its line's size and lie inside the file. Returns what is wrong, or "".
std::string check_uncompressed_chunks(std::string_view bytes, size_t table_at, const Imath::Box2i& dw,
                                      const Imf::ChannelList& channels) {
    const int64_t lines = box_height(dw);
    if (lines <= 0 || table_at == 0) return {};
    if (uint64_t(lines) > (bytes.size() - std::min(bytes.size(), table_at)) / 8)
        return "the line offset table of " + std::to_string(lines) + " lines runs past the end of the file";
    for (int64_t i = 0; i < lines; ++i) {
        uint64_t offset;
        std::memcpy(&offset, bytes.data() + table_at + size_t(i) * 8, 8);
        if (offset > bytes.size() || bytes.size() - offset < 8)
            return "line " + std::to_string(i) + " starts at offset " + std::to_string(offset) +
                   ", outside the file of " + std::to_string(bytes.size()) + " bytes";
        int32_t y, declared;
        std::memcpy(&y, bytes.data() + offset, 4);
        std::memcpy(&declared, bytes.data() + offset + 4, 4);
        if (y < dw.min.y || y > dw.max.y)
            return "chunk at offset " + std::to_string(offset) + " is for line " + std::to_string(y) +
                   ", outside the data window";
        int64_t expected = 0;
        for (auto c = channels.begin(); c != channels.end(); ++c) {
            const Imf::Channel& ch = c.channel();
            if (ch.xSampling < 1 || ch.ySampling < 1 || multiples_in(y, y, ch.ySampling) == 0) continue;
            expected += multiples_in(dw.min.x, dw.max.x, ch.xSampling) * (ch.type == Imf::HALF ? 2 : 4);
        }
        if (int64_t(declared) != expected || uint64_t(declared) > bytes.size() - offset - 8)
            return "uncompressed line " + std::to_string(y) + " declares " + std::to_string(declared) +
                   " bytes of pixel data, its channels need " + std::to_string(expected) +
                   (uint64_t(std::max(declared, 0)) > bytes.size() - offset - 8 ? " (and the file ends first)" : "");
    }
    return {};
}

Result<void> check_magic(std::string_view bytes, const std::string& name) {
    if (bytes.size() >= 4 && uint8_t(bytes[0]) == 0x76 && uint8_t(bytes[1]) == 0x2f && uint8_t(bytes[2]) == 0x31 &&
        uint8_t(bytes[3]) == 0x01)
        return {};
    const bool swapped = bytes.size() >= 4 && uint8_t(bytes[0]) == 0x01 && uint8_t(bytes[1]) == 0x31 &&
                         uint8_t(bytes[2]) == 0x2f && uint8_t(bytes[3]) == 0x76;
    return unexpected(ErrorCode::Malformed,
                      name + (bytes.empty() ? ": empty file, not an OpenEXR image"
                              : swapped     ? ": bad magic number (the OpenEXR magic byte-swapped: a big-endian "
                                              "writer; OpenEXR files are little-endian)"
                                            : ": not an OpenEXR image (bad magic number)"));
}

Result<void> check_windows(const std::string& name, const Imath::Box2i& disp, const Imath::Box2i& dw) {
    const int64_t w = box_width(disp), h = box_height(disp);
    if (w < 1 || h < 1 || box_width(dw) < 1 || box_height(dw) < 1)
        return unexpected(ErrorCode::Malformed, name + ": empty display or data window");
    if (w > kMaxHdrSide || h > kMaxHdrSide || w * h > kMaxHdrPixels || box_width(dw) > kMaxHdrSide ||
        box_height(dw) > kMaxHdrSide)
        return unexpected(ErrorCode::LimitExceeded,
                          str(name, ": display window ", w, "x", h, " / data window ", box_width(dw), "x",
                              box_height(dw), " is above the reader's limit of ", kMaxHdrSide,
                              " per side and ", kMaxHdrPixels, " pixels"));
    return {};
}

// Display-window pixels outside the data window are zeros the file does not pay for; a header
// may ask for at most kMaxExrPaddingBytes of them (hdr_image.h).
Result<void> check_padding(const std::string& name, const Imath::Box2i& disp, const Imath::Box2i& dw, int channels) {
    const int64_t w = box_width(disp), h = box_height(disp);
    const int64_t ix = std::max<int64_t>(0, int64_t(std::min(dw.max.x, disp.max.x)) - std::max(dw.min.x, disp.min.x) + 1);
    const int64_t iy = std::max<int64_t>(0, int64_t(std::min(dw.max.y, disp.max.y)) - std::max(dw.min.y, disp.min.y) + 1);
    const int64_t padding = (w * h - ix * iy) * channels * int64_t(sizeof(float));
    if (padding > kMaxExrPaddingBytes)
        return unexpected(ErrorCode::LimitExceeded,
                          str(name, ": display window ", w, "x", h, " around data window ", box_width(dw), "x",
                              box_height(dw), " would need ", padding >> 20, " MiB of zero padding, above the ",
                              kMaxExrPaddingBytes >> 20, " MiB limit"));
    return {};
}

// The header's compression, attributes (as text, and the string ones as such) into `info`.
void describe_header(const Imf::Header& header, HdrSourceInfo& info) {
    info.format = HdrFormat::OpenExr;
    info.compression = compression_name(header.compression());
    for (auto it = header.begin(); it != header.end(); ++it) {
        info.header_lines.push_back(attribute_line(it.name(), it.attribute()));
        if (const auto* text = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
            info.string_attributes.emplace_back(it.name(), text->value());
    }
}

// Which channels to read: R, G, B (the missing ones read as 0) or else Y (grey, and luminance/
// chroma when RY or BY are there too), and A when present.
struct ChannelChoice {
    std::vector<const char*> names;
    bool grey = false, alpha = false, chroma = false;
};

Result<ChannelChoice> choose_channels(const std::string& name, const Imf::ChannelList& channels, HdrSourceInfo& info) {
    bool has[6] = {};
    const char* const wanted[6] = {"R", "G", "B", "A", "Y", "RY"};
    bool has_by = false;
    for (auto it = channels.begin(); it != channels.end(); ++it) {
        info.file_channels.emplace_back(it.name());
        for (int k = 0; k < 6; ++k)
            if (std::strcmp(it.name(), wanted[k]) == 0) has[k] = true;
        if (std::strcmp(it.name(), "BY") == 0) has_by = true;
    }
    ChannelChoice choice;
    choice.alpha = has[3];
    if (has[0] || has[1] || has[2]) {
        choice.names = {"R", "G", "B"};
        if (!(has[0] && has[1] && has[2])) kLog.warning(name + ": not all of R, G, B present; the missing ones read as 0");
    } else if (has[4]) {
        choice.grey = true;
        choice.names = {"Y"};
    } else {
        std::string list;
        for (const auto& c : info.file_channels) list += (list.empty() ? "" : ", ") + c;
        return unexpected(ErrorCode::Unsupported,
                          name + ": no R, G, B or Y channel (channels: " + (list.empty() ? "none" : list) + ")");
    }
    if (choice.alpha) choice.names.push_back("A");
    choice.chroma = choice.grey && (has[5] || has_by);
    return choice;
}

// The pixel type of the channels read ("half", "float", "mixed"; missing ones are filled, not
// read). Errors: Unsupported for a subsampled channel.
Result<std::string> pixel_type_of(const std::string& name, const Imf::ChannelList& channels,
                                  const std::vector<const char*>& names) {
    std::string type;
    for (const char* n : names)
        if (const Imf::Channel* c = channels.findChannel(n)) {
            const std::string t = pixel_type_name(c->type);
            type = type.empty() || type == t ? t : "mixed";
            if (c->xSampling != 1 || c->ySampling != 1)
                return unexpected(ErrorCode::Unsupported,
                                  str(name, ": channel ", n, " is subsampled (", c->xSampling, "x", c->ySampling, ")"));
        }
    return type;
}

// The chunks of an uncompressed file must declare their true sizes (check_uncompressed_*).
Result<void> check_uncompressed(const std::string& name, std::string_view bytes, size_t header_end,
                                const Imf::Header& header) {
    if (header.compression() != Imf::NO_COMPRESSION) return {};
    const Imath::Box2i dw = header.dataWindow();
    const std::string problem =
        header.hasTileDescription()
            ? check_uncompressed_tiles(bytes, header_end, dw, header.tileDescription(), header.channels())
            : check_uncompressed_chunks(bytes, header_end, dw, header.channels());
    if (!problem.empty()) return unexpected(ErrorCode::Malformed, name + ": corrupt OpenEXR pixel data: " + problem);
    return {};
}

Result<HdrImage> decode_exr(std::string& bytes, const std::filesystem::path& file) {
    const std::string name = quoted(file);
    BRDFKIT_TRY(check_magic(bytes, name));
    size_t header_end = 0;
    if (const std::string problem = internal::check_exr_header_fits(bytes, header_end); !problem.empty())
        return unexpected(ErrorCode::Malformed, name + ": corrupt OpenEXR header: " + problem);
    set_library_limits();
    MemoryIStream stream(file.string(), bytes);
    Imf::InputFile in(stream);
    const Imf::Header& header = in.header();
    if (header.hasType() && Imf::isDeepData(header.type()))
        return unexpected(ErrorCode::Unsupported, name + ": deep OpenEXR data is not supported");
    const Imath::Box2i disp = header.displayWindow();
    const Imath::Box2i dw = header.dataWindow();
    BRDFKIT_TRY(check_windows(name, disp, dw));

    HdrImage image;
    describe_header(header, image.source);
    auto choice = choose_channels(name, header.channels(), image.source);
    if (!choice) return choice.error();
    auto type = pixel_type_of(name, header.channels(), choice->names);
    if (!type) return type.error();
    image.source.pixel_type = *type;
    image.width = int(box_width(disp));
    image.height = int(box_height(disp));
    image.channels = choice->alpha ? 4 : 3;
    BRDFKIT_TRY(check_padding(name, disp, dw, image.channels));
    BRDFKIT_TRY(check_uncompressed(name, bytes, header_end, header));
    if (choice->chroma) {
        MemoryIStream chroma_stream(file.string(), bytes);
        read_luminance_chroma(chroma_stream, dw, disp, image);
    } else {
        read_channels(in, dw, disp, choice->names, choice->grey, image);
    }
    grow_rows(image, image.height);  // the display rows below the data window
    return image;
}

// The entry of kCompressions named (case-insensitively) by `options.compression`.
Result<const CompressionName*> compression_named(const std::string& name, const ExrWriteOptions& options) {
    std::string wanted = options.compression;
    std::transform(wanted.begin(), wanted.end(), wanted.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    for (const auto& e : kCompressions)
        if (wanted == e.name) return &e;
    std::string valid;
    for (const auto& e : kCompressions) valid += std::string(valid.empty() ? "" : ", ") + e.name;
    return unexpected(ErrorCode::InvalidArgument, "cannot write " + name + ": unknown EXR compression '" +
                                                      options.compression + "' (valid: " + valid + ")");
}

// How the pixels are written: the pixel type after the half-overflow policy, and whether finite
// values beyond half's range are clamped.
struct ExrPixelPlan {
    ExrPixelType type = ExrPixelType::Half;
    bool clamp_half = false;
};

Result<ExrPixelPlan> pixel_plan(const std::string& name, const HdrImage& image, const ExrWriteOptions& options) {
    ExrPixelPlan plan{options.pixel_type, false};
    if (plan.type != ExrPixelType::Half) return plan;
    int64_t overflow = 0;
    float largest = 0;
    for (float v : image.pixels)
        if (std::isfinite(v) && std::abs(v) > kHalfMax) {
            ++overflow;
            largest = std::max(largest, std::abs(v));
        }
    if (overflow == 0) return plan;
    const std::string what = str(overflow, " finite values exceed half's range of 65504 (largest ", largest, ")");
    switch (options.half_overflow) {
        case HalfOverflow::Error:
            return unexpected(ErrorCode::InvalidArgument, "cannot write " + name + " as half: " + what + "; write float instead");
        case HalfOverflow::Clamp:
            kLog.warning(name + ": " + what + "; clamped to 65504");
            plan.clamp_half = true;
            break;
        case HalfOverflow::PromoteToFloat:
            kLog.warning(name + ": " + what + "; writing float instead of half");
            plan.type = ExrPixelType::Float;
            break;
    }
    return plan;
}

// The file's bytes through OpenEXR (which may throw; the caller catches).
std::string encode_exr(const HdrImage& image, const std::filesystem::path& file, const ExrWriteOptions& options,
                       Imf::Compression compression, const ExrPixelPlan& plan) {
    const int nch = image.channels;
    const char* const names[4] = {"R", "G", "B", "A"};
    set_library_limits();
    Imf::Header header(image.width, image.height);
    header.compression() = compression;
    header.insert("software", Imf::StringAttribute("brdfkit"));
    for (const auto& [key, value] : options.string_attributes) header.insert(key, Imf::StringAttribute(value));
    const Imf::PixelType type = plan.type == ExrPixelType::Half ? Imf::HALF : Imf::FLOAT;
    for (int c = 0; c < nch; ++c) header.channels().insert(names[c], Imf::Channel(type));

    std::vector<half> halves;
    Imf::FrameBuffer fb;
    const size_t row = size_t(image.width) * size_t(nch);
    if (type == Imf::HALF) {
        halves.resize(image.pixels.size());
        for (size_t i = 0; i < halves.size(); ++i) {
            float v = image.pixels[i];
            if (plan.clamp_half && std::isfinite(v)) v = std::clamp(v, -kHalfMax, kHalfMax);
            halves[i] = half(v);
        }
        for (int c = 0; c < nch; ++c)
            fb.insert(names[c], Imf::Slice(Imf::HALF, reinterpret_cast<char*>(halves.data() + c),
                                           sizeof(half) * size_t(nch), sizeof(half) * row));
    } else {
        // OpenEXR's Slice takes a non-const pointer for reading and writing alike; it only
        // reads through it here.
        char* base = reinterpret_cast<char*>(const_cast<float*>(image.pixels.data()));
        for (int c = 0; c < nch; ++c)
            fb.insert(names[c], Imf::Slice(Imf::FLOAT, base + sizeof(float) * size_t(c), sizeof(float) * size_t(nch),
                                           sizeof(float) * row));
    }
    MemoryOStream stream(file.string());
    {
        Imf::OutputFile out(stream, header);
        out.setFrameBuffer(fb);
        out.writePixels(image.height);
    }  // the destructor writes the line offset table
    return stream.take_bytes();
}

}  // namespace

Result<HdrImage> read_exr(const std::filesystem::path& file) {
    auto bytes = read_file_bytes(file);
    if (!bytes) return bytes.error();
    return parse_exr(std::move(*bytes), file.string());
}

Result<HdrImage> parse_exr(std::string bytes, std::string_view name) {
    const std::filesystem::path file(name);
    try {
        return decode_exr(bytes, file);
    } catch (const std::bad_alloc&) {
        return unexpected(ErrorCode::LimitExceeded, quoted(file) + ": out of memory while reading");
    } catch (const std::exception& e) {
        return unexpected(ErrorCode::Malformed, quoted(file) + ": corrupt or unreadable OpenEXR file: " + e.what());
    } catch (...) {
        return unexpected(ErrorCode::Malformed, quoted(file) + ": corrupt or unreadable OpenEXR file");
    }
}

Result<void> write_exr(const HdrImage& image, const std::filesystem::path& file,
                       const ExrWriteOptions& options) {
    const std::string name = quoted(file);
    if (auto ok = image.validate(); !ok)
        return unexpected(ErrorCode::InvalidArgument, "cannot write " + name + ": " + ok.error().message);
    auto compression = compression_named(name, options);
    if (!compression) return compression.error();
    auto plan = pixel_plan(name, image, options);
    if (!plan) return plan.error();
    try {
        return write_file_atomic(file, encode_exr(image, file, options, (*compression)->value, *plan));
    } catch (const std::bad_alloc&) {
        return unexpected(ErrorCode::LimitExceeded, "cannot write " + name + ": out of memory");
    } catch (const std::exception& e) {
        return unexpected(ErrorCode::Io, "cannot write " + name + ": OpenEXR: " + e.what());
    } catch (...) {
        return unexpected(ErrorCode::Io, "cannot write " + name + ": unknown OpenEXR error");
    }
}

}  // namespace brdfkit
