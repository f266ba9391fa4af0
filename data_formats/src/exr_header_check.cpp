// exr_header_check.cpp — the OpenEXR header walk of exr_header_check.h.
#include "exr_header_check.h"

#include <cstdint>
#include <cstring>

namespace brdfkit::internal {
namespace {

// The value size of the attribute types OpenEXR reads with a fixed length; -1 for the others.
int fixed_attribute_size(const std::string& type) {
    struct Fixed {
        const char* type;
        int size;
    };
    static constexpr Fixed kFixed[] = {
        {"box2i", 16},   {"box2f", 16},        {"v2i", 8},      {"v2f", 8},          {"v2d", 16},
        {"v3i", 12},     {"v3f", 12},          {"v3d", 24},     {"int", 4},          {"float", 4},
        {"double", 8},   {"compression", 1},   {"lineOrder", 1}, {"envmap", 1},      {"deepImageState", 1},
        {"chromaticities", 32}, {"keycode", 28}, {"timecode", 8}, {"rational", 8},    {"m33f", 36},
        {"m33d", 72},    {"m44f", 64},         {"m44d", 128},   {"tiledesc", 9},
    };
    for (const Fixed& f : kFixed)
        if (type == f.type) return f.size;
    return -1;
}

// The header bytes and the walk's position in them.
struct HeaderWalk {
    std::string_view bytes;
    size_t pos = 8;
    size_t max_name = 32;  // 256 with the long-names flag

    // A NUL-terminated name shorter than max_name; false when it overruns.
    bool read_cstr(std::string& out) {
        const size_t end = bytes.find('\0', pos);
        if (end == std::string_view::npos || end - pos >= max_name) return false;
        out.assign(bytes.substr(pos, end - pos));
        pos = end + 1;
        return true;
    }
};

// OpenEXR reads fixed-size types by their own size, a channel list up to its empty name and a
// preview by its width and height, not by the size field: any mismatch would desynchronise this
// walk from the library's, so it is refused. "" when the value `v` of `size` bytes fits.
std::string check_attribute_value(const std::string& name, const std::string& type, int32_t size, const char* v,
                                  size_t max_name) {
    if (const int fixed = fixed_attribute_size(type); fixed >= 0 && size != fixed)
        return "attribute '" + name + "' of type " + type + " has size " + std::to_string(size) + ", expected " +
               std::to_string(fixed);
    if (type == "chlist") {
        size_t at = 0;
        for (;;) {
            const size_t end = std::string_view(v, size_t(size)).find('\0', at);
            if (end == std::string_view::npos || end - at >= max_name)
                return "channel list of attribute '" + name + "' overruns its size";
            if (end == at) {
                if (end + 1 != size_t(size)) return "channel list of attribute '" + name + "' ends before its size";
                break;
            }
            at = end + 1 + 16;  // pixel type, pLinear + reserved, x and y sampling
            if (at > size_t(size)) return "channel list of attribute '" + name + "' overruns its size";
        }
    } else if (type == "preview") {
        uint32_t wh[2] = {0, 0};
        if (size >= 8) std::memcpy(wh, v, 8);
        if (size < 8 || uint64_t(wh[0]) * wh[1] * 4 + 8 != uint64_t(size))
            return "preview image of " + std::to_string(wh[0]) + "x" + std::to_string(wh[1]) +
                   " pixels does not match its attribute size " + std::to_string(size);
    }
    return {};
}

// What a part's header says about its tile offset table.
struct PartWindows {
    int64_t data_w = 0, data_h = 0, tile_w = 0, tile_h = 0;

    void note(const std::string& name, const std::string& type, int32_t size, const char* v) {
        if (name == "dataWindow" && type == "box2i" && size == 16) {
            int32_t b[4];
            std::memcpy(b, v, 16);
            data_w = int64_t(b[2]) - b[0] + 1;
            data_h = int64_t(b[3]) - b[1] + 1;
        } else if (name == "tiles" && type == "tiledesc" && size >= 8) {
            uint32_t t[2];
            std::memcpy(t, v, 8);
            tile_w = t[0];
            tile_h = t[1];
        }
    }
    // "" when the file of `file_bytes` can hold the level-0 tile offsets (8 bytes each).
    std::string check_tile_table(size_t file_bytes) const {
        if (!(tile_w > 0 && tile_h > 0 && data_w > 0 && data_h > 0)) return {};
        const int64_t tiles = ((data_w + tile_w - 1) / tile_w) * ((data_h + tile_h - 1) / tile_h);
        if (tiles > int64_t(file_bytes / 8))
            return "the tiled data window " + std::to_string(data_w) + "x" + std::to_string(data_h) + " in " +
                   std::to_string(tile_w) + "x" + std::to_string(tile_h) + " tiles needs " + std::to_string(tiles) +
                   " tile offsets (8 bytes each); the file holds " + std::to_string(file_bytes) + " bytes";
        return {};
    }
};

// The attributes of header `part` up to its terminating NUL (not consumed).
std::string walk_attributes(HeaderWalk& w, int part, PartWindows& windows) {
    const std::string_view bytes = w.bytes;
    while (w.pos < bytes.size() && bytes[w.pos] != '\0') {
        std::string name, type;
        if (!w.read_cstr(name) || !w.read_cstr(type))
            return "header " + std::to_string(part) + ": unterminated attribute name or type";
        if (bytes.size() - w.pos < 4) return "truncated inside attribute '" + name + "'";
        int32_t size;
        std::memcpy(&size, bytes.data() + w.pos, 4);
        w.pos += 4;
        if (size < 0 || size_t(size) > bytes.size() - w.pos)
            return "attribute '" + name + "' (" + type + ") claims " + std::to_string(size) + " bytes, the file holds " +
                   std::to_string(bytes.size() - w.pos) + " more";
        const char* v = bytes.data() + w.pos;
        if (std::string problem = check_attribute_value(name, type, size, v, w.max_name); !problem.empty())
            return problem;
        windows.note(name, type, size, v);
        w.pos += size_t(size);
    }
    return {};
}

}  // namespace

std::string check_exr_header_fits(std::string_view bytes, size_t& header_end) {
    header_end = 0;
    if (bytes.size() < 8) return "truncated: " + std::to_string(bytes.size()) + " bytes, no version field";
    uint32_t version;
    std::memcpy(&version, bytes.data() + 4, 4);
    const bool multipart = (version & 0x1000) != 0;
    HeaderWalk w{bytes, 8, (version & 0x400) ? size_t(256) : size_t(32)};  // long-names flag
    for (int part = 0;; ++part) {
        if (w.pos >= bytes.size()) return "truncated: the file ends inside header " + std::to_string(part);
        if (bytes[w.pos] == '\0') {  // end of this header (single part) or of the header list
            ++w.pos;
            if (!multipart || part > 0) break;
            return "multi-part file with an empty first header";
        }
        PartWindows windows;
        if (std::string problem = walk_attributes(w, part, windows); !problem.empty()) return problem;
        if (w.pos >= bytes.size()) return "truncated: the file ends inside header " + std::to_string(part);
        ++w.pos;  // the header's terminating NUL
        if (std::string problem = windows.check_tile_table(bytes.size()); !problem.empty()) return problem;
        if (!multipart) {
            header_end = w.pos;
            break;
        }
    }
    return {};
}

}  // namespace brdfkit::internal
