// film.cpp — films, tile shares and film files of film.h.
#include <brdfkit/render/film.h>

#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/text.h>
#include <brdfkit/data_formats/file_io.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace brdfkit {

namespace {

constexpr char kMagic[8] = {'B', 'K', 'F', 'I', 'L', 'M', '1', '\n'};
constexpr uint32_t kFlagVariance = 1, kFlagCatcher = 2;
constexpr size_t kMaxHashChars = 64;

// Little-endian scalars (the machines we target are little-endian; a static_assert would not
// cover a cross-endian reader, so the bytes are written explicitly).
template <typename T>
void put(std::string& out, T value) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &value, sizeof(T));
    if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
    out.append(reinterpret_cast<const char*>(b), sizeof(T));
}

struct Reader {
    std::string_view bytes;
    size_t pos = 0;
    bool ok = true;
    template <typename T>
    T get() {
        T value{};
        if (bytes.size() - pos < sizeof(T)) {
            ok = false;
            return value;
        }
        unsigned char b[sizeof(T)];
        std::memcpy(b, bytes.data() + pos, sizeof(T));
        if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
        std::memcpy(&value, b, sizeof(T));
        pos += sizeof(T);
        return value;
    }
};

}  // namespace

std::string TileShare::to_string() const { return str("tile share ", index, " of ", count); }

Film Film::create(int width, int height, int tile_size, bool keep_variance, bool catcher, TileShare share) {
    BRDFKIT_CHECK(width >= 1 && height >= 1 && tile_size >= 1);
    BRDFKIT_CHECK(share.count >= 1 && share.index >= 0 && share.index < share.count);
    Film f;
    f.width = width;
    f.height = height;
    f.tile_size = tile_size;
    f.share = share;
    const size_t n = f.pixel_count();
    f.radiance_sum.assign(3 * n, 0.0);
    if (keep_variance) f.luminance_sq_sum.assign(n, 0.0);
    if (catcher) {
        f.shadow_sum.assign(3 * n, 0.0);
        f.catcher_hits.assign(n, 0);
    }
    return f;
}

std::string Film::to_string() const {
    return str("film{", width, "x", height, ", ", spp, " spp, tile ", tile_size, ", ", share.to_string(),
               keeps_variance() ? ", variance" : "", has_catcher() ? ", catcher" : "", "}");
}

std::string FilmKey::to_string() const {
    return str("scene ", scene_hash, " seed ", seed, " settings ", hex(settings_hash, 16));
}

std::vector<uint32_t> owned_pixels(int width, int height, int tile_size, TileShare share) {
    BRDFKIT_CHECK(width >= 1 && height >= 1 && tile_size >= 1 && share.count >= 1);
    const int tiles_x = (width + tile_size - 1) / tile_size, tiles_y = (height + tile_size - 1) / tile_size;
    std::vector<uint32_t> out;
    out.reserve(size_t(width) * size_t(height) / size_t(share.count) + size_t(tile_size) * size_t(tile_size));
    for (int tile = share.index; tile < tiles_x * tiles_y; tile += share.count) {
        const int x0 = (tile % tiles_x) * tile_size, y0 = (tile / tiles_x) * tile_size;
        for (int y = y0; y < std::min(y0 + tile_size, height); ++y)
            for (int x = x0; x < std::min(x0 + tile_size, width); ++x)
                out.push_back(uint32_t(size_t(y) * size_t(width) + size_t(x)));
    }
    return out;
}

Result<void> merge_film(Film& total, const Film& part) {
    if (total.width != part.width || total.height != part.height || total.tile_size != part.tile_size)
        return unexpected(ErrorCode::InvalidArgument, str("cannot merge ", part.to_string(), " into ", total.to_string(),
                                                          ": size or tiling differ"));
    if (total.keeps_variance() != part.keeps_variance() || total.has_catcher() != part.has_catcher())
        return unexpected(ErrorCode::InvalidArgument, str("cannot merge ", part.to_string(), " into ", total.to_string(),
                                                          ": channels differ"));
    if (total.spp != part.spp)
        return unexpected(ErrorCode::InvalidArgument, str("cannot merge ", part.to_string(), " into ", total.to_string(),
                                                          ": sample counts differ"));
    for (size_t i = 0; i < total.radiance_sum.size(); ++i) total.radiance_sum[i] += part.radiance_sum[i];
    for (size_t i = 0; i < total.luminance_sq_sum.size(); ++i) total.luminance_sq_sum[i] += part.luminance_sq_sum[i];
    for (size_t i = 0; i < total.shadow_sum.size(); ++i) total.shadow_sum[i] += part.shadow_sum[i];
    for (size_t i = 0; i < total.catcher_hits.size(); ++i) total.catcher_hits[i] += part.catcher_hits[i];
    total.rays += part.rays;
    total.seconds = std::max(total.seconds, part.seconds);
    total.threads += part.threads;
    return {};
}

Result<void> write_film_file(const Film& film, const FilmKey& key, const std::filesystem::path& file) {
    BRDFKIT_CHECK(key.scene_hash.size() <= kMaxHashChars);
    const std::vector<uint32_t> pixels = owned_pixels(film.width, film.height, film.tile_size, film.share);
    std::string out;
    const size_t per_pixel = 3 + (film.keeps_variance() ? 1 : 0) + (film.has_catcher() ? 4 : 0);
    out.reserve(128 + pixels.size() * per_pixel * 8);
    out.append(kMagic, sizeof kMagic);
    put<uint32_t>(out, uint32_t(key.scene_hash.size()));
    out.append(key.scene_hash);
    put<uint64_t>(out, key.seed);
    put<uint64_t>(out, key.settings_hash);
    put<int32_t>(out, film.width);
    put<int32_t>(out, film.height);
    put<int32_t>(out, film.tile_size);
    put<int32_t>(out, film.share.index);
    put<int32_t>(out, film.share.count);
    put<int32_t>(out, 0);         // first sample: films always hold samples [0, spp)
    put<int32_t>(out, film.spp);  // end of the sample range
    put<uint32_t>(out, (film.keeps_variance() ? kFlagVariance : 0) | (film.has_catcher() ? kFlagCatcher : 0));
    put<int64_t>(out, film.rays);
    put<double>(out, film.seconds);
    put<uint64_t>(out, uint64_t(pixels.size()));
    for (uint32_t p : pixels)
        for (int c = 0; c < 3; ++c) put<double>(out, film.radiance_sum[3 * size_t(p) + size_t(c)]);
    if (film.keeps_variance())
        for (uint32_t p : pixels) put<double>(out, film.luminance_sq_sum[p]);
    if (film.has_catcher()) {
        for (uint32_t p : pixels)
            for (int c = 0; c < 3; ++c) put<double>(out, film.shadow_sum[3 * size_t(p) + size_t(c)]);
        for (uint32_t p : pixels) put<int32_t>(out, film.catcher_hits[p]);
    }
    return write_file_atomic(file, out);
}

namespace {

Unexpected malformed(const std::string& name, const std::string& what) {
    return unexpected(ErrorCode::Malformed, name + ": " + what);
}

// A film file's header: the key, the film's shape and statistics (sums not yet allocated),
// the start of its sample range, its flags and how many pixels it stores.
struct FilmHeader {
    FilmKey key;
    Film film;
    int32_t first_sample = 0;
    uint32_t flags = 0;
    uint64_t stored_pixels = 0;
};

// The header after the magic, in file order; false when the bytes end first.
bool read_header(Reader& r, FilmHeader& h) {
    const uint32_t hash_len = r.get<uint32_t>();
    if (!r.ok || hash_len > kMaxHashChars || r.bytes.size() - r.pos < hash_len) return false;
    h.key.scene_hash.assign(r.bytes.data() + r.pos, hash_len);
    r.pos += hash_len;
    h.key.seed = r.get<uint64_t>();
    h.key.settings_hash = r.get<uint64_t>();
    Film& f = h.film;
    f.width = r.get<int32_t>();
    f.height = r.get<int32_t>();
    f.tile_size = r.get<int32_t>();
    f.share.index = r.get<int32_t>();
    f.share.count = r.get<int32_t>();
    h.first_sample = r.get<int32_t>();
    f.spp = r.get<int32_t>();
    h.flags = r.get<uint32_t>();
    f.rays = r.get<int64_t>();
    f.seconds = r.get<double>();
    h.stored_pixels = r.get<uint64_t>();
    return r.ok;
}

// The header's key against the render's, and its values against the format's bounds.
Result<void> check_header(const FilmHeader& h, const FilmKey& expected, const std::string& name) {
    const FilmKey& key = h.key;
    const Film& f = h.film;
    if (key.scene_hash != expected.scene_hash || key.seed != expected.seed)
        return malformed(name, str("checkpoint of scene ", key.scene_hash, " seed ", key.seed, ", this render is scene ",
                                   expected.scene_hash, " seed ", expected.seed,
                                   " (remove the checkpoint folder or use another)"));
    if (key.settings_hash != expected.settings_hash)
        return malformed(name, str("checkpoint rendered with other settings (", hex(key.settings_hash, 16),
                                   ", this render ", hex(expected.settings_hash, 16),
                                   ": image size, depth, light strategy, tiling or ranks differ)"));
    if (f.width < 1 || f.height < 1 || f.width > kMaxFileSide || f.height > kMaxFileSide)
        return unexpected(ErrorCode::LimitExceeded, str(name, ": image ", f.width, "x", f.height, " outside 1..", kMaxFileSide));
    if (f.tile_size < 1 || f.tile_size > kMaxFileSide) return malformed(name, str("tile size ", f.tile_size));
    if (f.share.count < 1 || f.share.count > kMaxFileTileShares || f.share.index < 0 || f.share.index >= f.share.count)
        return malformed(name, str("share ", f.share.index, " of ", f.share.count));
    if (h.first_sample != 0 || f.spp < 0) return malformed(name, str("sample range [", h.first_sample, ", ", f.spp, ")"));
    if (h.flags & ~(kFlagVariance | kFlagCatcher)) return malformed(name, str("unknown flags ", hex(h.flags)));
    if (f.rays < 0 || !(f.seconds >= 0) || !std::isfinite(f.seconds)) return malformed(name, "negative statistics");
    return {};
}

// The sums of the owned `pixels`, in file order: radiance, then luminance² (variance), then
// shadow factor and catcher hits (catcher). Malformed for a hit count outside [0, spp] or a
// non-finite sum. `r` holds exactly the payload (checked before).
Result<Film> read_sums(Reader& r, const FilmHeader& h, const std::vector<uint32_t>& pixels, const std::string& name) {
    const Film& f = h.film;
    const bool variance = h.flags & kFlagVariance, catcher = h.flags & kFlagCatcher;
    Film out = Film::create(f.width, f.height, f.tile_size, variance, catcher, f.share);
    out.spp = f.spp;
    out.rays = f.rays;
    out.seconds = f.seconds;
    auto finite_sum = [&](double v) { return std::isfinite(v); };
    for (uint32_t p : pixels)
        for (int c = 0; c < 3; ++c) out.radiance_sum[3 * size_t(p) + size_t(c)] = r.get<double>();
    if (variance)
        for (uint32_t p : pixels) out.luminance_sq_sum[p] = r.get<double>();
    if (catcher) {
        for (uint32_t p : pixels)
            for (int c = 0; c < 3; ++c) out.shadow_sum[3 * size_t(p) + size_t(c)] = r.get<double>();
        for (uint32_t p : pixels) {
            out.catcher_hits[p] = r.get<int32_t>();
            if (out.catcher_hits[p] < 0 || out.catcher_hits[p] > out.spp)
                return malformed(name, str("pixel ", p, ": ", out.catcher_hits[p], " catcher hits of ", out.spp, " samples"));
        }
    }
    BRDFKIT_CHECK(r.ok && r.pos == r.bytes.size());
    if (!std::all_of(out.radiance_sum.begin(), out.radiance_sum.end(), finite_sum) ||
        !std::all_of(out.luminance_sq_sum.begin(), out.luminance_sq_sum.end(), finite_sum) ||
        !std::all_of(out.shadow_sum.begin(), out.shadow_sum.end(), finite_sum))
        return malformed(name, "non-finite sums");
    return out;
}

}  // namespace

Result<Film> read_film_file(const std::filesystem::path& file, const FilmKey& expected) {
    const std::string name = file.string();
    // The largest legal film: 16384² pixels × 8 doubles — within the 2 GiB whole-file cap only
    // for smaller images, which read_file_bytes reports as LimitExceeded naming the file.
    auto bytes = read_file_bytes(file);
    if (!bytes) return unexpected(bytes.error());
    Reader r{*bytes};
    if (bytes->size() < sizeof kMagic || std::memcmp(bytes->data(), kMagic, sizeof kMagic) != 0)
        return malformed(name, "not a brdfkit film file (no BKFILM1 magic)");
    r.pos = sizeof kMagic;
    FilmHeader h;
    if (!read_header(r, h)) return malformed(name, "truncated header");
    BRDFKIT_TRY(check_header(h, expected, name));
    const bool variance = h.flags & kFlagVariance, catcher = h.flags & kFlagCatcher;
    // The owned pixels (a list bounded by the side caps above); the payload size is checked
    // against them before the film is allocated.
    const Film& f = h.film;
    const std::vector<uint32_t> pixels = owned_pixels(f.width, f.height, f.tile_size, f.share);
    if (h.stored_pixels != pixels.size())
        return malformed(name, str(h.stored_pixels, " pixels stored, the share owns ", pixels.size()));
    const uint64_t per_pixel = 24 + (variance ? 8 : 0) + (catcher ? 28 : 0);
    if (uint64_t(bytes->size() - r.pos) != per_pixel * h.stored_pixels)
        return malformed(name, str("payload of ", bytes->size() - r.pos, " bytes, expected ", per_pixel * h.stored_pixels,
                                   " (truncated or trailing data)"));
    return read_sums(r, h, pixels, name);
}

}  // namespace brdfkit
