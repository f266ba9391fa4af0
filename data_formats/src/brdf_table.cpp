#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

namespace brdfkit {
namespace {

constexpr Logger kLog("data_formats");
constexpr char kMagic[8] = {'\x89', 'B', 'K', 'T', '\r', '\n', '\x1a', '\n'};
// The version says how to interpolate (TableInterpolation): a reader that knows only version 1
// refuses a Log table instead of interpolating it wrongly.
constexpr uint32_t kVersionLinear = 1, kVersionLog = 2;
constexpr const char* kInterpolationLinear = "trilinear in node index";
constexpr const char* kInterpolationLog = "trilinear in log(f + log_offset), node index";
constexpr uint32_t kMaxHeaderBytes = 16u << 20;

static_assert(std::endian::native == std::endian::little,
              "the .bkt reader and writer assume a little-endian host");

template <typename T>
void put(std::string& out, T v) {
    char buf[sizeof(T)];
    std::memcpy(buf, &v, sizeof(T));
    out.append(buf, sizeof(T));
}
template <typename T>
T get(std::string_view bytes, size_t offset) {
    T v;
    std::memcpy(&v, bytes.data() + offset, sizeof(T));
    return v;
}

uint32_t crc32_of(std::string_view bytes) {
    uLong crc = ::crc32(0L, Z_NULL, 0);
    // zlib takes uInt lengths; feed large buffers in pieces.
    size_t offset = 0;
    while (offset < bytes.size()) {
        const size_t n = std::min<size_t>(bytes.size() - offset, 1u << 30);
        crc = ::crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + offset), uInt(n));
        offset += n;
    }
    return uint32_t(crc);
}

const char* warp_name(AxisWarp w) { return w == AxisWarp::Square ? "square" : "linear"; }

nlohmann::json axis_json(const TableAxis& a) {
    return {{"count", a.count},
            {"max_deg", a.max_rad * kDegPerRad},
            {"warp", warp_name(a.warp)},
            {"node_formula", a.warp == AxisWarp::Square ? "angle = max * (i/(count-1))^2"
                                                        : "angle = max * i/(count-1)"}};
}

Result<TableAxis> axis_from_json(const nlohmann::json& header, const char* name,
                                 std::string_view file) {
    auto fail = [&](const std::string& what) {
        return unexpected(ErrorCode::Malformed,
                          std::string(file) + ": header axis '" + name + "' " + what);
    };
    if (!header.contains("axes") || !header["axes"].is_object() || !header["axes"].contains(name))
        return fail("is missing");
    const nlohmann::json& a = header["axes"][name];
    if (!a.is_object() || !a.contains("count") || !a["count"].is_number_integer() ||
        !a.contains("max_deg") || !a["max_deg"].is_number() || !a.contains("warp") ||
        !a["warp"].is_string())
        return fail("needs integer 'count', number 'max_deg' and string 'warp'");
    const int64_t count = a["count"].get<int64_t>();
    if (count < 2 || count > kMaxAxisNodes)
        return unexpected(ErrorCode::LimitExceeded,
                          std::string(file) + ": header axis '" + name + "' has " +
                              std::to_string(count) + " nodes; allowed 2.." +
                              std::to_string(kMaxAxisNodes));
    const double max_deg = a["max_deg"].get<double>();
    if (!(max_deg > 0 && max_deg <= 360)) return fail("has max_deg outside (0, 360]");
    const std::string warp = a["warp"].get<std::string>();
    if (warp != "linear" && warp != "square")
        return unexpected(ErrorCode::Unsupported, std::string(file) + ": header axis '" + name +
                                                      "' has unknown warp '" + warp + "'");
    return TableAxis{int(count), max_deg / kDegPerRad,
                     warp == "square" ? AxisWarp::Square : AxisWarp::Linear};
}

Result<void> validate(const TableGrid& g, const std::vector<TableBand>& bands, size_t values) {
    for (const TableAxis* a : {&g.sigma, &g.vartheta, &g.phi}) {
        if (a->count < 2 || a->count > kMaxAxisNodes)
            return unexpected(ErrorCode::InvalidArgument,
                              "table axis with " + std::to_string(a->count) + " nodes; allowed 2.." +
                                  std::to_string(kMaxAxisNodes));
        if (!(a->max_rad > 0) || !std::isfinite(a->max_rad))
            return unexpected(ErrorCode::InvalidArgument, "table axis with a non-positive extent");
    }
    if (bands.empty() || int(bands.size()) > kMaxTableBands)
        return unexpected(ErrorCode::InvalidArgument,
                          "table with " + std::to_string(bands.size()) + " bands; allowed 1.." +
                              std::to_string(kMaxTableBands));
    const int64_t expected = g.node_count() * int64_t(bands.size());
    if (expected > kMaxTableValues)
        return unexpected(ErrorCode::InvalidArgument, "table of " + std::to_string(expected) +
                                                          " values exceeds the cap of " +
                                                          std::to_string(kMaxTableValues));
    if (int64_t(values) != expected)
        return unexpected(ErrorCode::InvalidArgument,
                          "table grid " + g.to_string() + " with " + std::to_string(bands.size()) +
                              " bands needs " + std::to_string(expected) + " values, got " +
                              std::to_string(values));
    return {};
}

// The grid cell around a point and the point's place in it: the lower corner (iσ, iϑ, iφ) and
// the fractions (tσ, tϑ, tφ) in [0, 1], with φ folded by isotropy and σ, ϑ clamped to the grid.
// Corner k (0..7) is the lower corner plus (k & 1, k >> 1 & 1, k >> 2 & 1); its trilinear
// weight the product of t or 1 − t per axis. The one home of that arithmetic: eval() and
// TableGrid::corners() (the fitter's weights) both use it.
struct TableCell {
    int is = 0, iv = 0, ip = 0;
    double ts = 0, tv = 0, tp = 0;

    double weight(int corner) const {
        const int ds = corner & 1, dv = (corner >> 1) & 1, dp = (corner >> 2) & 1;
        return (ds ? ts : 1 - ts) * (dv ? tv : 1 - tv) * (dp ? tp : 1 - tp);
    }
    int64_t node(const TableGrid& g, int corner) const {
        const int ds = corner & 1, dv = (corner >> 1) & 1, dp = (corner >> 2) & 1;
        return g.node_id(is + ds, iv + dv, ip + dp);
    }
};

TableCell cell_of(const TableGrid& g, const SpecularCoordsd& c) {
    const double fs = g.sigma.continuous_index(c.sigma);
    const double fv = g.vartheta.continuous_index(c.vartheta);
    const double fp = g.phi.continuous_index(fold_phi(c.phi));
    TableCell cell;
    cell.is = std::min(int(fs), g.sigma.count - 2);
    cell.iv = std::min(int(fv), g.vartheta.count - 2);
    cell.ip = std::min(int(fp), g.phi.count - 2);
    cell.ts = fs - cell.is, cell.tv = fv - cell.iv, cell.tp = fp - cell.ip;
    return cell;
}

}  // namespace

double TableAxis::node(int i) const {
    const double u = double(i) / double(count - 1);
    return warp == AxisWarp::Square ? max_rad * u * u : max_rad * u;
}

double TableAxis::continuous_index(double angle) const {
    const double t = std::clamp(angle / max_rad, 0.0, 1.0);
    const double u = warp == AxisWarp::Square ? std::sqrt(t) : t;
    return u * double(count - 1);
}

TableCorners TableGrid::corners(const SpecularCoordsd& c) const {
    const TableCell cell = cell_of(*this, c);
    TableCorners out;
    for (int corner = 0; corner < 8; ++corner) {
        out.weight[size_t(corner)] = cell.weight(corner);
        out.node[size_t(corner)] = cell.node(*this, corner);
    }
    return out;
}

std::string TableGrid::to_string() const {
    std::string s = std::to_string(sigma.count) + "x" + std::to_string(vartheta.count) + "x" +
                    std::to_string(phi.count);
    s += std::string(" (sigma ") + warp_name(sigma.warp) + ", vartheta " + warp_name(vartheta.warp) +
         ", phi " + warp_name(phi.warp) + ")";
    return s;
}

namespace {
TableGrid grid_of(int ns, int nv, int np) {
    return {TableAxis{ns, kPi / 2, AxisWarp::Linear},
            TableAxis{nv, kPi, AxisWarp::Square},
            TableAxis{np, kPi, AxisWarp::Linear}};
}
}  // namespace

// The named grids are the fit presets' (fitting/fit.cpp, docs/fitting.md "Choosing the grids"):
// one table of sizes for `convert` and `fit`. ϑ, the axis of the specular peak, gets the nodes:
// MERL import of a layered paint gave 0.61 % / 6.5 % (median / p95) on 45×32×16 against 0.28 % /
// 3.09 % on 23×64×16 (the same node count), and 45×96×24 beat 90×64×32 with half its nodes.
TableGrid table_grid_preset_balanced() { return grid_of(23, 64, 16); }

Result<TableGrid> parse_table_grid(std::string_view spec) {
    if (spec == "fast") return grid_of(16, 48, 8);
    if (spec == "balanced") return grid_of(23, 64, 16);
    if (spec == "accurate") return grid_of(45, 96, 24);
    int n[3] = {0, 0, 0};
    const char* p = spec.data();
    const char* end = spec.data() + spec.size();
    for (int k = 0; k < 3; ++k) {
        auto [next, ec] = std::from_chars(p, end, n[k]);
        if (ec != std::errc() || (k < 2 && (next == end || *next != 'x')) || (k == 2 && next != end))
            return unexpected(ErrorCode::InvalidArgument,
                              "grid '" + std::string(spec) +
                                  "' is neither fast, balanced, accurate nor NsigmaxNvarthetaxNphi");
        p = next + 1;
    }
    for (int k = 0; k < 3; ++k)
        if (n[k] < 2 || n[k] > kMaxAxisNodes)
            return unexpected(ErrorCode::InvalidArgument,
                              "grid '" + std::string(spec) + "': each axis needs 2.." +
                                  std::to_string(kMaxAxisNodes) + " nodes");
    return grid_of(n[0], n[1], n[2]);
}

std::vector<TableBand> rgb_bands() { return {{"r", 0}, {"g", 0}, {"b", 0}}; }

const char* to_string(TableInterpolation interpolation) {
    return interpolation == TableInterpolation::Log ? kInterpolationLog : kInterpolationLinear;
}

Result<BrdfTable> BrdfTable::create(TableGrid grid, std::vector<TableBand> bands, std::vector<float> values,
                                    nlohmann::json metadata, TableInterpolation interpolation) {
    BRDFKIT_TRY(validate(grid, bands, values.size()));
    for (const TableBand& b : bands) {
        if (b.log_offset && interpolation != TableInterpolation::Log)
            return unexpected(ErrorCode::InvalidArgument,
                              "band '" + b.name + "' has a log offset, but the table interpolates f linearly");
        if (b.log_offset && !(std::isfinite(*b.log_offset) && *b.log_offset >= 0))
            return unexpected(ErrorCode::InvalidArgument, "band '" + b.name + "' has log offset " +
                                                              std::to_string(*b.log_offset) + "; it must be finite and >= 0");
    }
    for (size_t k = 0; k < values.size(); ++k) {
        if (!std::isfinite(values[k]) || values[k] < 0) {
            const size_t nb = bands.size();
            const size_t node = k / nb;
            const size_t ip = node % size_t(grid.phi.count);
            const size_t iv = (node / size_t(grid.phi.count)) % size_t(grid.vartheta.count);
            const size_t is = node / (size_t(grid.phi.count) * size_t(grid.vartheta.count));
            return unexpected(ErrorCode::InvalidArgument,
                              "table value at node (sigma " + std::to_string(is) + ", vartheta " +
                                  std::to_string(iv) + ", phi " + std::to_string(ip) + ") band '" +
                                  bands[k % nb].name + "' is " + std::to_string(values[k]) +
                                  "; a BRDF value must be finite and >= 0");
        }
    }
    BrdfTable t;
    t.grid_ = grid;
    t.bands_ = std::move(bands);
    t.values_ = std::move(values);
    t.metadata_ = metadata.is_null() ? nlohmann::json::object() : std::move(metadata);
    t.interpolation_ = interpolation;
    if (interpolation == TableInterpolation::Log) t.prepare_log_values();
    return t;
}

void BrdfTable::prepare_log_values() {
    const size_t nb = bands_.size();
    log_offsets_.assign(nb, 0.0f);
    std::vector<float> floor(nb, 0.0f), band_values;
    for (size_t b = 0; b < nb; ++b) {
        band_values.clear();
        for (size_t k = b; k < values_.size(); k += nb) band_values.push_back(values_[k]);
        if (!bands_[b].log_offset) {
            // The median node value: near a paint's diffuse level, below which log(f + c) is
            // nearly linear (docs/formats.md, "Evaluation").
            std::nth_element(band_values.begin(), band_values.begin() + ptrdiff_t(band_values.size() / 2),
                             band_values.end());
            bands_[b].log_offset = double(band_values[band_values.size() / 2]);
        }
        log_offsets_[b] = float(*bands_[b].log_offset);
        const float largest = *std::max_element(band_values.begin(), band_values.end());
        floor[b] = std::max(float(largest * kLogInterpolationFloor), std::numeric_limits<float>::min());
    }
    log_values_.resize(values_.size());
    for (size_t k = 0; k < values_.size(); ++k)
        log_values_[k] = float(std::log(std::max(double(values_[k]) + log_offsets_[k % nb], double(floor[k % nb]))));
}

void BrdfTable::eval(const SpecularCoordsd& c, std::span<float> out) const {
    BRDFKIT_CHECK(int(out.size()) == band_count());
    // TableGrid::corners' weights, the node of a corner computed only where its weight is not
    // 0: this is the renderer's hot path, and listing all 8 first cost a third more time.
    const TableCell cell = cell_of(grid_, c);
    const int nb = band_count();
    const bool log = interpolation_ == TableInterpolation::Log;
    const float* nodes = log ? log_values_.data() : values_.data();
    for (int b = 0; b < nb; ++b) out[size_t(b)] = 0;
    for (int corner = 0; corner < 8; ++corner) {
        const double w = cell.weight(corner);
        if (w == 0) continue;
        const float* v = nodes + cell.node(grid_, corner) * nb;
        for (int b = 0; b < nb; ++b) out[size_t(b)] += float(w * v[b]);
    }
    if (log)
        for (int b = 0; b < nb; ++b)
            // In double and clamped: near FLT_MAX, value + offset and its exp overflow a float.
            out[size_t(b)] = float(std::clamp(std::exp(double(out[size_t(b)])) - log_offsets_[size_t(b)], 0.0,
                                              double(std::numeric_limits<float>::max())));
}

float BrdfTable::eval(const SpecularCoordsd& c, int band) const {
    BRDFKIT_CHECK(band >= 0 && band < band_count());
    float buf[kMaxTableBands];
    eval(c, std::span<float>(buf, size_t(band_count())));
    return buf[band];
}

BrdfTable::Stats BrdfTable::stats(int band) const {
    Stats s;
    s.min = INFINITY;
    s.max = -INFINITY;
    double sum = 0;
    for (int is = 0; is < grid_.sigma.count; ++is)
        for (int iv = 0; iv < grid_.vartheta.count; ++iv)
            for (int ip = 0; ip < grid_.phi.count; ++ip) {
                const SpecularCoordsd c{grid_.sigma.node(is), grid_.vartheta.node(iv),
                                        grid_.phi.node(ip)};
                if (cos_theta_o(c) < 0) continue;
                const double v = at(is, iv, ip, band);
                s.min = std::min(s.min, v);
                s.max = std::max(s.max, v);
                sum += v;
                ++s.nodes_in_domain;
            }
    s.mean = s.nodes_in_domain ? sum / double(s.nodes_in_domain) : 0;
    if (!s.nodes_in_domain) s.min = s.max = 0;
    return s;
}

std::string BrdfTable::to_string() const {
    std::string s = "BrdfTable " + grid_.to_string() + ", bands [";
    for (size_t b = 0; b < bands_.size(); ++b) s += (b ? "," : "") + bands_[b].name;
    return s + "], 1/sr" + (interpolation_ == TableInterpolation::Log ? ", log-interpolated" : "");
}

bool looks_like_brdf_table(std::string_view bytes) {
    return bytes.size() >= sizeof kMagic && std::memcmp(bytes.data(), kMagic, sizeof kMagic) == 0;
}

std::string serialize_brdf_table(const BrdfTable& table) {
    nlohmann::json bands = nlohmann::json::array();
    for (const TableBand& b : table.bands()) {
        nlohmann::json band = {{"name", b.name}, {"center_nm", b.center_nm}};
        if (b.log_offset) band["log_offset"] = *b.log_offset;
        bands.push_back(band);
    }
    const nlohmann::json header = {
        {"format", "brdfkit-table"},
        {"axes",
         {{"sigma", axis_json(table.grid().sigma)},
          {"vartheta", axis_json(table.grid().vartheta)},
          {"phi", axis_json(table.grid().phi)}}},
        {"order", "sigma,vartheta,phi,band"},
        {"bands", bands},
        {"units", "1/sr"},
        {"cosine_factor", false},
        {"interpolation", to_string(table.interpolation())},
        {"domain", "cos(theta_o) = cos(vartheta) cos(sigma) + sin(vartheta) sin(sigma) cos(phi) >= 0;"
                   " values outside are extrapolated, not measured"},
        {"provenance", table.metadata()}};
    const std::string json = header.dump();
    std::string out;
    out.reserve(32 + json.size() + table.values().size() * 4);
    out.append(kMagic, sizeof kMagic);
    put<uint32_t>(out, table.interpolation() == TableInterpolation::Log ? kVersionLog : kVersionLinear);
    put<uint32_t>(out, uint32_t(json.size()));
    out += json;
    put<uint64_t>(out, uint64_t(table.values().size()));
    out.append(reinterpret_cast<const char*>(table.values().data()), table.values().size() * 4);
    put<uint32_t>(out, crc32_of(out));
    return out;
}

namespace {

// The bytes of a .bkt file being parsed, and how its errors are worded.
class TableParser {
  public:
    TableParser(std::string_view bytes, std::string_view name) : bytes_(bytes), file_(name) {}

    std::string_view bytes() const { return bytes_; }
    const std::string& file() const { return file_; }
    Unexpected malformed(const std::string& what) const {
        return unexpected(ErrorCode::Malformed, file_ + ": " + what + checksum_note_);
    }
    Unexpected fail(ErrorCode code, const std::string& what) const { return unexpected(code, file_ + ": " + what); }
    // Set once the preamble is read: whether the trailing CRC-32 covers the file as it is. A
    // damaged header usually fails a structure check before the checksum would be compared, so
    // such errors also say that the checksum fails — which tells corruption from a writer's bug.
    void note_checksum() {
        if (get<uint32_t>(bytes_, bytes_.size() - 4) != crc32_of(bytes_.substr(0, bytes_.size() - 4)))
            checksum_note_ = " (and the file's checksum does not match: it is corrupt or truncated)";
    }
    void clear_checksum_note() { checksum_note_.clear(); }
    const std::string& checksum_note() const { return checksum_note_; }

  private:
    std::string_view bytes_;
    std::string file_;
    std::string checksum_note_;
};

struct Preamble {
    uint32_t version = 0, header_len = 0;
};

// Magic, version and header length, once the file holds the header and the value count after it.
Result<Preamble> read_preamble(TableParser& p) {
    const std::string_view bytes = p.bytes();
    if (bytes.empty()) return p.malformed("empty file, not a brdfkit table");
    if (bytes.size() < 16) {
        if (std::memcmp(bytes.data(), kMagic, std::min<size_t>(8, bytes.size())) != 0)
            return p.malformed("not a brdfkit table (bad magic)");
        return p.malformed("truncated: " + std::to_string(bytes.size()) + " bytes, shorter than the 16-byte preamble");
    }
    if (!looks_like_brdf_table(bytes)) return p.malformed("not a brdfkit table (bad magic)");
    p.note_checksum();
    const uint32_t version = get<uint32_t>(bytes, 8);
    const bool known = version == kVersionLinear || version == kVersionLog;
    const uint32_t swapped = __builtin_bswap32(version);
    if (!known && (swapped == kVersionLinear || swapped == kVersionLog))
        return p.fail(ErrorCode::Unsupported, "table format version field reads " + std::to_string(version) +
                                                  ", which is version " + std::to_string(swapped) +
                                                  " byte-swapped: a big-endian file; tables are little-endian");
    if (!known)
        return p.fail(ErrorCode::Unsupported, "table format version " + std::to_string(version) +
                                                  ", this build reads versions 1 and 2" + p.checksum_note());
    const uint32_t header_len = get<uint32_t>(bytes, 12);
    if (header_len > kMaxHeaderBytes)
        return p.fail(ErrorCode::LimitExceeded, "header length " + std::to_string(header_len) + " exceeds the cap of " +
                                                    std::to_string(kMaxHeaderBytes) + p.checksum_note());
    if (bytes.size() < 16 + size_t(header_len) + 8)
        return p.malformed("truncated: the header needs " + std::to_string(header_len) +
                           " bytes and the value count 8 more, file holds " + std::to_string(bytes.size()));
    return Preamble{version, header_len};
}

// The interpolation the version defines; a header that names another is refused, not reinterpreted.
Result<TableInterpolation> interpolation_from_header(const TableParser& p, const nlohmann::json& header,
                                                     uint32_t version) {
    const TableInterpolation interpolation =
        version == kVersionLog ? TableInterpolation::Log : TableInterpolation::Linear;
    const bool has = header.contains("interpolation");
    if (version == kVersionLog && !has)
        return p.malformed("a version-2 table must declare its 'interpolation' (\"" + std::string(kInterpolationLog) +
                           "\")");
    if (has && header["interpolation"] != to_string(interpolation))
        return p.fail(ErrorCode::Unsupported, "header 'interpolation' " + header["interpolation"].dump() +
                                                  " is not what format version " + std::to_string(version) +
                                                  " defines (\"" + to_string(interpolation) + "\")");
    return interpolation;
}

// The JSON header: an object of format brdfkit-table in 1/sr.
Result<nlohmann::json> read_header(const TableParser& p, uint32_t header_len) {
    nlohmann::json header = nlohmann::json::parse(p.bytes().substr(16, header_len), nullptr, false);
    if (header.is_discarded() || !header.is_object()) return p.malformed("header is not a JSON object");
    // Not header.value("format", ""): nlohmann throws type_error when "format" holds a non-string.
    if (!header.contains("format") || header["format"] != "brdfkit-table")
        return p.malformed("header 'format' is not 'brdfkit-table'");
    if (header.contains("units") && header["units"] != "1/sr")
        return p.fail(ErrorCode::Unsupported, "units " + header["units"].dump() + ", expected \"1/sr\"");
    return header;
}

Result<TableGrid> grid_from_header(const nlohmann::json& header, const std::string& file) {
    auto s = axis_from_json(header, "sigma", file);
    if (!s) return s.error();
    auto v = axis_from_json(header, "vartheta", file);
    if (!v) return v.error();
    auto p = axis_from_json(header, "phi", file);
    if (!p) return p.error();
    return TableGrid{*s, *v, *p};
}

Result<std::vector<TableBand>> bands_from_header(const TableParser& p, const nlohmann::json& header,
                                                 TableInterpolation interpolation) {
    if (!header.contains("bands") || !header["bands"].is_array() || header["bands"].empty())
        return p.malformed("header 'bands' must be a non-empty array");
    if (header["bands"].size() > size_t(kMaxTableBands))
        return p.fail(ErrorCode::LimitExceeded, "header lists " + std::to_string(header["bands"].size()) + " bands, cap " +
                                                    std::to_string(kMaxTableBands));
    std::vector<TableBand> bands;
    for (const nlohmann::json& b : header["bands"]) {
        if (!b.is_object() || !b.contains("name") || !b["name"].is_string())
            return p.malformed("header band without a string 'name'");
        const double c = b.contains("center_nm") && b["center_nm"].is_number() ? b["center_nm"].get<double>() : 0.0;
        TableBand band{b["name"].get<std::string>(), c, std::nullopt};
        if (interpolation == TableInterpolation::Log) {
            // Required: a reader that chose its own offset would interpolate another function.
            if (!b.contains("log_offset") || !b["log_offset"].is_number() || !(b["log_offset"].get<double>() >= 0) ||
                !std::isfinite(b["log_offset"].get<double>()))
                return p.malformed("header band '" + band.name + "' of a version-2 table needs a number 'log_offset' >= 0");
            band.log_offset = b["log_offset"].get<double>();
        }
        bands.push_back(band);
    }
    return bands;
}

// The value count after the header, the file's size and its checksum; the values.
Result<std::vector<float>> read_values(TableParser& p, size_t header_end, const TableGrid& grid, size_t band_count) {
    const std::string_view bytes = p.bytes();
    const int64_t expected = grid.node_count() * int64_t(band_count);
    if (expected > kMaxTableValues)
        return p.fail(ErrorCode::LimitExceeded, "header describes " + std::to_string(expected) + " values, cap " +
                                                    std::to_string(kMaxTableValues));
    const uint64_t count = get<uint64_t>(bytes, header_end);
    if (count != uint64_t(expected))
        return p.malformed("value count " + std::to_string(count) + " disagrees with the header's grid " +
                           grid.to_string() + " x " + std::to_string(band_count) + " bands = " + std::to_string(expected));
    const size_t values_begin = header_end + 8;
    const size_t total = values_begin + size_t(expected) * 4 + 4;
    if (bytes.size() < total)
        return p.malformed("truncated: header says " + std::to_string(expected) + " values (" + std::to_string(total) +
                           " bytes in all), file holds " + std::to_string(bytes.size()));
    if (bytes.size() > total) return p.malformed(std::to_string(bytes.size() - total) + " unexpected bytes after the checksum");
    const uint32_t stored_crc = get<uint32_t>(bytes, total - 4);
    const uint32_t crc = crc32_of(bytes.substr(0, total - 4));
    if (crc != stored_crc) {
        p.clear_checksum_note();  // this error is the checksum itself
        char buf[96];
        std::snprintf(buf, sizeof buf, "checksum mismatch (stored %08x, computed %08x): the file is corrupt", stored_crc,
                      crc);
        return p.malformed(buf);
    }
    std::vector<float> values(static_cast<size_t>(expected));
    std::memcpy(values.data(), bytes.data() + values_begin, values.size() * 4);
    return values;
}

}  // namespace

Result<BrdfTable> parse_brdf_table(std::string_view bytes, std::string_view name) {
    TableParser p(bytes, name);
    auto preamble = read_preamble(p);
    if (!preamble) return preamble.error();
    auto header = read_header(p, preamble->header_len);
    if (!header) return header.error();
    auto interpolation = interpolation_from_header(p, *header, preamble->version);
    if (!interpolation) return interpolation.error();
    auto grid = grid_from_header(*header, p.file());
    if (!grid) return grid.error();
    auto bands = bands_from_header(p, *header, *interpolation);
    if (!bands) return bands.error();
    auto values = read_values(p, 16 + size_t(preamble->header_len), *grid, bands->size());
    if (!values) return values.error();
    nlohmann::json provenance = header->contains("provenance") ? (*header)["provenance"] : nlohmann::json::object();
    auto table =
        BrdfTable::create(*grid, std::move(*bands), std::move(*values), std::move(provenance), *interpolation);
    if (!table) return p.malformed(table.error().message);
    return table;
}

Result<BrdfTable> read_brdf_table(const std::filesystem::path& file) {
    // A table is at most kMaxTableValues floats plus a bounded header.
    auto bytes = read_file_bytes(file, uint64_t(kMaxTableValues) * 4 + kMaxHeaderBytes + 64);
    if (!bytes) return bytes.error();
    auto table = parse_brdf_table(*bytes, file.string());
    if (table) kLog.debug(str("read ", file.string(), ": ", table->to_string()));
    return table;
}

Result<void> write_brdf_table(const BrdfTable& table, const std::filesystem::path& file) {
    return write_file_atomic(file, serialize_brdf_table(table));
}

}  // namespace brdfkit
