// sample_set.cpp — the *.samples.csv format (sample_set.h): formatting with round-trip doubles,
// a strict reader that tolerates only a torn last row, the fsync-per-row journal, and band
// reduction to XYZ / linear Rec.709.
#include <brdfkit/data_formats/sample_set.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/file_io.h>

#include "message_text.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <numeric>
#include <utility>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace brdfkit {
namespace {

constexpr Logger kLog("data_formats");
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::array<std::string_view, 8> kGeometryColumns = {
    "index", "theta_i", "phi_i", "theta_o", "phi_o", "sigma", "vartheta", "phi"};
constexpr std::array<std::string_view, 3> kTrailingColumns = {"exposure_us", "saturated", "t_s"};

// Shortest decimal form that reads back to the same double.
void append_double(std::string& out, double v) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}
// NaN ("unknown") is written as an empty field.
void append_optional(std::string& out, double v) {
    if (!std::isnan(v)) append_double(out, v);
}

std::string format_double(double v) {
    std::string s;
    append_double(s, v);
    return s;
}

bool parse_double(std::string_view s, double& v) {
    if (s.empty()) return false;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}
bool parse_int64(std::string_view s, int64_t& v) {
    if (s.empty()) return false;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

// A garbage field can be long and binary: show its start only, escaped.
std::string quoted(std::string_view s) { return internal::quote_excerpt(s); }

std::vector<std::string_view> split(std::string_view line, char sep) {
    std::vector<std::string_view> out;
    size_t start = 0;
    while (true) {
        const size_t pos = line.find(sep, start);
        if (pos == std::string_view::npos) {
            out.push_back(line.substr(start));
            return out;
        }
        out.push_back(line.substr(start, pos - start));
        start = pos + 1;
    }
}

std::string os_error(const std::string& what, const std::filesystem::path& file) {
    return what + " '" + file.string() + "': " + std::strerror(errno);
}

Result<void> write_all(int fd, std::string_view bytes, const std::filesystem::path& file) {
    size_t put = 0;
    while (put < bytes.size()) {
        const ssize_t n = ::write(fd, bytes.data() + put, bytes.size() - put);
        if (n < 0) {
            if (errno == EINTR) continue;
            return unexpected(ErrorCode::Io, os_error("cannot write", file));
        }
        put += size_t(n);
    }
    return {};
}

void sync_parent_folder(const std::filesystem::path& file) {
    std::filesystem::path dir = file.parent_path();
    if (dir.empty()) dir = ".";
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);  // best effort: some file systems refuse it
        ::close(dfd);
    }
}

// --- validation -----------------------------------------------------------------------------

Result<void> validate_bands(const std::vector<Band>& bands) {
    if (bands.empty()) return unexpected(ErrorCode::InvalidArgument, "a sample set needs at least one band");
    if (bands.size() > size_t(kMaxSampleBands))
        return unexpected(ErrorCode::InvalidArgument,
                          str("a sample set has at most ", kMaxSampleBands, " bands, not ", bands.size()));
    for (size_t i = 0; i < bands.size(); ++i) {
        auto parsed = parse_band_name(bands[i].name);
        if (!parsed) return unexpected(ErrorCode::InvalidArgument, parsed.error().message);
        if (!(parsed->center_nm == bands[i].center_nm))
            return unexpected(ErrorCode::InvalidArgument,
                              str("band '", bands[i].name, "' has centre ", bands[i].center_nm,
                                  " nm but its name says ", parsed->center_nm, " nm"));
        for (size_t j = 0; j < i; ++j)
            if (bands[j].name == bands[i].name)
                return unexpected(ErrorCode::InvalidArgument, "band '" + bands[i].name + "' appears twice");
    }
    return {};
}

Result<void> validate_sample(const Sample& s, size_t band_count) {
    auto fail = [&](const std::string& what) {
        return unexpected(ErrorCode::InvalidArgument, str("sample ", s.index, ": ", what));
    };
    if (s.f.size() != band_count || s.u.size() != band_count)
        return fail(str("has ", s.f.size(), " values and ", s.u.size(), " uncertainties for ",
                        band_count, " bands"));
    const std::array<std::pair<const char*, double>, 7> angles = {{{"theta_i", s.theta_i_deg},
                                                                  {"phi_i", s.phi_i_deg},
                                                                  {"theta_o", s.theta_o_deg},
                                                                  {"phi_o", s.phi_o_deg},
                                                                  {"sigma", s.sigma_deg},
                                                                  {"vartheta", s.vartheta_deg},
                                                                  {"phi", s.phi_deg}}};
    for (const auto& [name, v] : angles)
        if (!std::isfinite(v)) return fail(str(name, " is ", v));
    if (!(s.theta_i_deg >= 0 && s.theta_i_deg <= 90)) return fail(str("theta_i ", s.theta_i_deg, " is outside [0, 90] deg"));
    if (!(s.theta_o_deg >= 0 && s.theta_o_deg <= 90)) return fail(str("theta_o ", s.theta_o_deg, " is outside [0, 90] deg"));
    for (size_t b = 0; b < band_count; ++b) {
        if (!std::isfinite(s.f[b])) return fail(str("f[", b, "] is ", s.f[b]));
        if (!(std::isnan(s.u[b]) || (std::isfinite(s.u[b]) && s.u[b] >= 0)))
            return fail(str("u[", b, "] is ", s.u[b], " (must be >= 0, or NaN for unknown)"));
    }
    if (!(std::isnan(s.exposure_us) || (std::isfinite(s.exposure_us) && s.exposure_us >= 0)))
        return fail(str("exposure_us is ", s.exposure_us));
    if (!(std::isnan(s.t_s) || std::isfinite(s.t_s))) return fail(str("t_s is ", s.t_s));
    return {};
}

nlohmann::json bands_json(const std::vector<Band>& bands) {
    nlohmann::json a = nlohmann::json::array();
    for (const Band& b : bands) a.push_back({{"name", b.name}, {"center_nm", b.center_nm}});
    return a;
}

// Line 1: magic + metadata (with "units" and "bands" set from the set itself).
Result<std::string> first_line(const nlohmann::json& metadata, const std::vector<Band>& bands) {
    if (!metadata.is_object())
        return unexpected(ErrorCode::InvalidArgument, "sample set metadata must be a JSON object");
    nlohmann::json m = metadata;
    m["units"] = "1/sr";
    m["bands"] = bands_json(bands);
    std::string line(kSampleSetMagic);
    line += ' ';
    // dump() escapes control characters, so the JSON stays on one line; invalid UTF-8 is
    // replaced instead of throwing.
    line += m.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    line += '\n';
    return line;
}

std::string header_row_for(const std::vector<Band>& bands) {
    std::string h;
    for (std::string_view c : kGeometryColumns) {
        if (!h.empty()) h += ',';
        h += c;
    }
    for (const Band& b : bands) h += ",f_" + b.name + ",u_" + b.name;
    for (std::string_view c : kTrailingColumns) {
        h += ',';
        h += c;
    }
    return h;
}

void append_row(std::string& out, const Sample& s) {
    out += std::to_string(s.index);
    for (double v : {s.theta_i_deg, s.phi_i_deg, s.theta_o_deg, s.phi_o_deg, s.sigma_deg,
                     s.vartheta_deg, s.phi_deg}) {
        out += ',';
        append_double(out, v);
    }
    for (size_t b = 0; b < s.f.size(); ++b) {
        out += ',';
        append_double(out, s.f[b]);
        out += ',';
        append_optional(out, s.u[b]);
    }
    out += ',';
    append_optional(out, s.exposure_us);
    out += s.saturated ? ",1," : ",0,";
    append_optional(out, s.t_s);
    out += '\n';
}

// --- parsing --------------------------------------------------------------------------------

struct Header {
    nlohmann::json metadata;
    std::vector<Band> bands;
    size_t rows_start = 0;  // byte offset of line 3
};

Result<Header> parse_header(std::string_view text, std::string_view name) {
    auto malformed = [&](const std::string& what) {
        return unexpected(ErrorCode::Malformed, str(name, ": ", what));
    };
    if (text.empty()) return malformed("the file is empty (expected a '# brdfkit-samples v1' line)");
    const size_t eol1 = text.find('\n');
    if (eol1 == std::string_view::npos)
        return malformed("line 1 does not end (the file stops inside the '# brdfkit-samples' line)");
    const std::string_view line1 = text.substr(0, eol1);
    constexpr std::string_view kPrefix = "# brdfkit-samples v";
    if (line1.substr(0, kPrefix.size()) != kPrefix)
        return malformed("line 1 does not start with '# brdfkit-samples v1': not a brdfkit sample set");
    size_t p = kPrefix.size();
    size_t q = p;
    while (q < line1.size() && line1[q] >= '0' && line1[q] <= '9') ++q;
    const std::string_view version = line1.substr(p, q - p);
    if (version.empty()) return malformed("line 1 has no version number after '# brdfkit-samples v'");
    if (version != "1")
        return unexpected(ErrorCode::Unsupported,
                          str(name, ": sample set version v", version, " is not supported (this reader knows v1)"));
    if (q >= line1.size() || line1[q] != ' ')
        return malformed("line 1 must be '# brdfkit-samples v1 ' followed by the JSON metadata");
    Header h;
    try {
        h.metadata = nlohmann::json::parse(line1.substr(q + 1));
    } catch (const nlohmann::json::exception& e) {
        return malformed(str("line 1: the metadata is not valid JSON (", e.what(), ")"));
    }
    if (!h.metadata.is_object()) return malformed("line 1: the metadata must be a JSON object");
    if (h.metadata.contains("units") && h.metadata["units"] != "1/sr")
        return unexpected(ErrorCode::Unsupported, str(name, ": line 1: units ", h.metadata["units"].dump(),
                                                      " are not supported (sample sets hold f in 1/sr)"));

    const size_t eol2 = text.find('\n', eol1 + 1);
    if (eol2 == std::string_view::npos) return malformed("line 2 (the header row) is missing or does not end");
    std::string_view header = text.substr(eol1 + 1, eol2 - eol1 - 1);
    if (!header.empty() && header.back() == '\r') header.remove_suffix(1);
    const auto cols = split(header, ',');
    const size_t fixed = kGeometryColumns.size() + kTrailingColumns.size();
    if (cols.size() < fixed + 2 || (cols.size() - fixed) % 2 != 0)
        return malformed(str("line 2: the header row has ", cols.size(),
                             " columns; expected index,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi, "
                             "f_B,u_B per band, then exposure_us,saturated,t_s"));
    for (size_t i = 0; i < kGeometryColumns.size(); ++i)
        if (cols[i] != kGeometryColumns[i])
            return malformed(str("line 2: column ", i + 1, " is ", quoted(cols[i]), ", expected '",
                                 kGeometryColumns[i], "'"));
    const size_t band_count = (cols.size() - fixed) / 2;
    if (band_count > size_t(kMaxSampleBands))
        return unexpected(ErrorCode::LimitExceeded, str(name, ": line 2 declares ", band_count,
                                                        " bands, above the limit of ", kMaxSampleBands));
    for (size_t b = 0; b < band_count; ++b) {
        const std::string_view fc = cols[8 + 2 * b], uc = cols[9 + 2 * b];
        if (fc.substr(0, 2) != "f_")
            return malformed(str("line 2: column ", 9 + 2 * b, " is ", quoted(fc), ", expected f_<band>"));
        const std::string_view bname = fc.substr(2);
        if (uc != "u_" + std::string(bname))
            return malformed(str("line 2: column ", 10 + 2 * b, " is ", quoted(uc), ", expected 'u_",
                                 bname, "'"));
        auto band = parse_band_name(bname);
        if (!band) return malformed(str("line 2: column ", 9 + 2 * b, ": ", band.error().message));
        for (const Band& prev : h.bands)
            if (prev.name == band->name) return malformed(str("line 2: band '", bname, "' appears twice"));
        h.bands.push_back(*band);
    }
    for (size_t i = 0; i < kTrailingColumns.size(); ++i) {
        const size_t c = 8 + 2 * band_count + i;
        if (cols[c] != kTrailingColumns[i])
            return malformed(str("line 2: column ", c + 1, " is ", quoted(cols[c]), ", expected '",
                                 kTrailingColumns[i], "'"));
    }
    // The metadata's band list, if present, must agree with the header row.
    if (h.metadata.contains("bands")) {
        const nlohmann::json& mb = h.metadata["bands"];
        if (!mb.is_array() || mb.size() != band_count)
            return malformed(str("line 1: metadata \"bands\" must list the ", band_count, " bands of the header row"));
        for (size_t b = 0; b < band_count; ++b) {
            const nlohmann::json& e = mb[b];
            if (!e.is_object() || !e.contains("name") || !e["name"].is_string() ||
                e["name"].get<std::string>() != h.bands[b].name)
                return malformed(str("line 1: metadata band ", b, " does not name '", h.bands[b].name,
                                     "' as the header row does"));
            if (e.contains("center_nm")) {
                if (!e["center_nm"].is_number() || e["center_nm"].get<double>() != h.bands[b].center_nm)
                    return malformed(str("line 1: metadata band '", h.bands[b].name,
                                         "' has a center_nm that disagrees with its name"));
            }
        }
    }
    h.rows_start = eol2 + 1;
    return h;
}

// Parses one data row; errors name the column (the caller adds file and line).
Result<Sample> parse_row(std::string_view line, const std::vector<Band>& bands) {
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const auto fields = split(line, ',');
    const size_t nb = bands.size();
    const size_t expected = 8 + 2 * nb + 3;
    if (fields.size() != expected)
        return unexpected(ErrorCode::Malformed, str("has ", fields.size(), " fields, expected ", expected));
    auto bad = [&](std::string_view column, std::string_view field, const char* why) {
        return unexpected(ErrorCode::Malformed,
                          str("column '", column, "': ", quoted(field), " ", why));
    };
    Sample s;
    if (!parse_int64(fields[0], s.index)) return bad("index", fields[0], "is not an integer");
    double* const angle_out[7] = {&s.theta_i_deg, &s.phi_i_deg, &s.theta_o_deg, &s.phi_o_deg,
                                  &s.sigma_deg, &s.vartheta_deg, &s.phi_deg};
    for (int i = 0; i < 7; ++i) {
        const std::string_view fv = fields[size_t(1 + i)];
        double v;
        if (!parse_double(fv, v)) return bad(kGeometryColumns[size_t(1 + i)], fv, "is not a number");
        if (!std::isfinite(v)) return bad(kGeometryColumns[size_t(1 + i)], fv, "is not finite");
        *angle_out[i] = v;
    }
    if (!(s.theta_i_deg >= 0 && s.theta_i_deg <= 90)) return bad("theta_i", fields[1], "is outside [0, 90] deg");
    if (!(s.theta_o_deg >= 0 && s.theta_o_deg <= 90)) return bad("theta_o", fields[3], "is outside [0, 90] deg");
    s.f.resize(nb);
    s.u.resize(nb);
    for (size_t b = 0; b < nb; ++b) {
        const std::string_view fv = fields[8 + 2 * b], uv = fields[9 + 2 * b];
        const std::string fcol = "f_" + bands[b].name, ucol = "u_" + bands[b].name;
        if (!parse_double(fv, s.f[b])) return bad(fcol, fv, "is not a number");
        // NaN f is refused: a measurement that failed is not journaled, and a fit cannot use it.
        if (!std::isfinite(s.f[b])) return bad(fcol, fv, "is not finite (NaN/Inf BRDF values are refused)");
        if (uv.empty()) {
            s.u[b] = kNaN;
        } else {
            if (!parse_double(uv, s.u[b])) return bad(ucol, uv, "is not a number");
            if (!std::isfinite(s.u[b]) || s.u[b] < 0)
                return bad(ucol, uv, "must be a finite uncertainty >= 0, or empty for unknown");
        }
    }
    const size_t t = 8 + 2 * nb;
    if (!fields[t].empty()) {
        if (!parse_double(fields[t], s.exposure_us)) return bad("exposure_us", fields[t], "is not a number");
        if (!std::isfinite(s.exposure_us) || s.exposure_us < 0)
            return bad("exposure_us", fields[t], "must be finite and >= 0 (or empty)");
    }
    if (fields[t + 1] == "0") s.saturated = false;
    else if (fields[t + 1] == "1") s.saturated = true;
    else return bad("saturated", fields[t + 1], "must be 0 or 1");
    if (!fields[t + 2].empty()) {
        if (!parse_double(fields[t + 2], s.t_s)) return bad("t_s", fields[t + 2], "is not a number");
        if (!std::isfinite(s.t_s)) return bad("t_s", fields[t + 2], "is not finite");
    }
    return s;
}

}  // namespace

// --- public API -------------------------------------------------------------------------------

std::string Band::to_string() const {
    return center_nm > 0 ? str(name, " (", center_nm, " nm)") : name;
}

Band spectral_band(double center_nm) { return Band{format_double(center_nm) + "nm", center_nm}; }

Result<Band> parse_band_name(std::string_view name) {
    static constexpr std::array<std::string_view, 6> kColour = {"r", "g", "b", "x", "y", "z"};
    for (std::string_view c : kColour)
        if (name == c) return Band{std::string(name), 0.0};
    if (name.size() > 2 && name.substr(name.size() - 2) == "nm") {
        double nm;
        if (parse_double(name.substr(0, name.size() - 2), nm) && std::isfinite(nm) && nm > 0)
            return Band{std::string(name), nm};
    }
    return unexpected(ErrorCode::Malformed, "band name " + quoted(name) +
                                                " is not r, g, b, x, y, z or a wavelength like '550nm'");
}

std::string Sample::to_string() const {
    std::string s = str("Sample{index ", index, ", theta_i ", theta_i_deg, ", phi_i ", phi_i_deg,
                        ", theta_o ", theta_o_deg, ", phi_o ", phi_o_deg, ", sigma ", sigma_deg,
                        ", vartheta ", vartheta_deg, ", phi ", phi_deg, " deg, f [");
    for (size_t i = 0; i < f.size(); ++i) s += (i ? ", " : "") + format_double(f[i]);
    s += "], u [";
    for (size_t i = 0; i < u.size(); ++i) s += (i ? ", " : "") + format_double(u[i]);
    s += str("], exposure_us ", exposure_us, ", saturated ", saturated, ", t_s ", t_s, "}");
    return s;
}

std::string SampleSet::to_string() const {
    std::string s = str("SampleSet{", samples.size(), " samples, bands [");
    for (size_t i = 0; i < bands.size(); ++i) s += (i ? "," : "") + bands[i].name;
    s += "], metadata keys [";
    if (metadata.is_object()) {
        bool first = true;
        for (auto it = metadata.begin(); it != metadata.end(); ++it) {
            s += (first ? "" : ",") + it.key();
            first = false;
        }
    }
    return s + "]}";
}

std::string SampleSet::header_row() const { return header_row_for(bands); }

void fill_specular_coords(Sample& s) {
    const Vec3d wi = spherical_direction(s.theta_i_deg / kDegPerRad, s.phi_i_deg / kDegPerRad);
    const Vec3d wo = spherical_direction(s.theta_o_deg / kDegPerRad, s.phi_o_deg / kDegPerRad);
    const SpecularCoordsd c = to_specular(wi, wo);
    s.sigma_deg = c.sigma * kDegPerRad;
    s.vartheta_deg = c.vartheta * kDegPerRad;
    s.phi_deg = c.phi * kDegPerRad;
}

Result<SampleSet> parse_sample_set(std::string_view text, std::string_view name,
                                   SampleReadReport* report) {
    auto header = parse_header(text, name);
    if (!header) return header.error();
    SampleSet set;
    set.metadata = std::move(header->metadata);
    set.bands = std::move(header->bands);
    SampleReadReport rep;
    size_t pos = header->rows_start;
    int64_t line_no = 3;
    rep.valid_bytes = pos;
    while (pos < text.size()) {
        const size_t eol = text.find('\n', pos);
        const bool has_newline = eol != std::string_view::npos;
        const size_t end = has_newline ? eol : text.size();
        const bool is_last = !has_newline || eol + 1 == text.size();
        const std::string_view line = text.substr(pos, end - pos);
        if (!has_newline) {
            // Only the last row can lack its newline; a journal writes the newline in the same
            // write(2) as the row, so without it the row is incomplete, whatever it parses to.
            rep.dropped_torn_row = true;
            rep.torn_row_reason = str("line ", line_no, " has no newline (", line.size(), " bytes of a torn row)");
            break;
        }
        auto sample = parse_row(line, set.bands);
        if (!sample) {
            if (is_last) {
                rep.dropped_torn_row = true;
                rep.torn_row_reason = str("line ", line_no, " ", sample.error().message);
                break;
            }
            return unexpected(ErrorCode::Malformed, str(name, ": line ", line_no, " ", sample.error().message));
        }
        set.samples.push_back(std::move(*sample));
        pos = eol + 1;
        rep.valid_bytes = pos;
        ++line_no;
    }
    rep.rows = int64_t(set.samples.size());
    if (rep.dropped_torn_row)
        kLog.warning(str(name, ": dropped a torn last row: ", rep.torn_row_reason));
    if (report) *report = rep;
    return set;
}

Result<SampleSet> read_sample_set(const std::filesystem::path& file, SampleReadReport* report) {
    auto bytes = read_file_bytes(file);
    if (!bytes) return bytes.error();
    return parse_sample_set(*bytes, file.string(), report);
}

Result<void> validate_sample_set(const SampleSet& set) {
    if (!set.metadata.is_object())
        return unexpected(ErrorCode::InvalidArgument, "sample set metadata must be a JSON object");
    BRDFKIT_TRY(validate_bands(set.bands));
    for (const Sample& s : set.samples) BRDFKIT_TRY(validate_sample(s, set.bands.size()));
    return {};
}

Result<std::string> format_sample_set(const SampleSet& set) {
    BRDFKIT_TRY(validate_sample_set(set));
    auto line1 = first_line(set.metadata, set.bands);
    if (!line1) return line1.error();
    std::string out = std::move(*line1);
    out += header_row_for(set.bands);
    out += '\n';
    out.reserve(out.size() + set.samples.size() * (24 * (8 + 2 * set.bands.size() + 3)));
    for (const Sample& s : set.samples) append_row(out, s);
    return out;
}

Result<void> write_sample_set(const SampleSet& set, const std::filesystem::path& file) {
    auto text = format_sample_set(set);
    if (!text) return unexpected(text.error().code, file.string() + ": " + text.error().message);
    return write_file_atomic(file, *text);
}

// --- journal ----------------------------------------------------------------------------------

SampleJournal::SampleJournal(SampleJournal&& o) noexcept
    : path_(std::move(o.path_)),
      metadata_(std::move(o.metadata_)),
      bands_(std::move(o.bands_)),
      fd_(std::exchange(o.fd_, -1)),
      count_(o.count_),
      next_index_(o.next_index_),
      size_bytes_(o.size_bytes_),
      broken_(o.broken_) {}

SampleJournal& SampleJournal::operator=(SampleJournal&& o) noexcept {
    if (this != &o) {
        if (fd_ >= 0) ::close(fd_);
        path_ = std::move(o.path_);
        metadata_ = std::move(o.metadata_);
        bands_ = std::move(o.bands_);
        fd_ = std::exchange(o.fd_, -1);
        count_ = o.count_;
        next_index_ = o.next_index_;
        size_bytes_ = o.size_bytes_;
        broken_ = o.broken_;
    }
    return *this;
}

SampleJournal::~SampleJournal() {
    if (fd_ >= 0) ::close(fd_);  // closing releases the flock
}

Result<SampleJournal> SampleJournal::create(const std::filesystem::path& file, nlohmann::json metadata,
                                            std::vector<Band> bands) {
    auto valid = validate_bands(bands);
    if (!valid) return unexpected(valid.error().code, file.string() + ": " + valid.error().message);
    auto line1 = first_line(metadata, bands);
    if (!line1) return unexpected(line1.error().code, file.string() + ": " + line1.error().message);
    const std::string head = *line1 + header_row_for(bands) + "\n";

    SampleJournal j;
    j.fd_ = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_APPEND | O_CLOEXEC, 0644);
    if (j.fd_ < 0) {
        if (errno == EEXIST)
            return unexpected(ErrorCode::Io, "cannot create journal '" + file.string() +
                                                 "': it already exists (resume it with open_append)");
        return unexpected(ErrorCode::Io, os_error("cannot create journal", file));
    }
    // From here on a failure removes the file again, so a half-written head never blocks the
    // next create() nor poses as a journal.
    auto fail = [&](const std::string& what) {
        const Error e{ErrorCode::Io, os_error(what, file)};
        ::unlink(file.c_str());
        return e;
    };
    if (::flock(j.fd_, LOCK_EX | LOCK_NB) != 0) return fail("cannot lock journal");
    if (!write_all(j.fd_, head, file)) return fail("cannot write journal");
    if (::fsync(j.fd_) != 0) return fail("cannot sync journal");
    sync_parent_folder(file);  // the new name must survive a crash too
    j.path_ = file;
    j.metadata_ = std::move(metadata);
    j.metadata_["units"] = "1/sr";
    j.metadata_["bands"] = bands_json(bands);
    j.bands_ = std::move(bands);
    j.size_bytes_ = head.size();
    return j;
}

Result<SampleJournal> SampleJournal::open_append(const std::filesystem::path& file,
                                                 SampleReadReport* report, SampleSet* existing) {
    SampleJournal j;
    j.fd_ = ::open(file.c_str(), O_RDWR | O_APPEND | O_CLOEXEC);
    if (j.fd_ < 0) {
        const ErrorCode code = errno == ENOENT ? ErrorCode::NotFound : ErrorCode::Io;
        return unexpected(code, os_error("cannot open journal", file));
    }
    // Lock before reading, so a journal still being appended by another run is refused rather
    // than read half-written.
    if (::flock(j.fd_, LOCK_EX | LOCK_NB) != 0)
        return unexpected(ErrorCode::Io, os_error("cannot lock journal (is another run using it?)", file));
    struct stat st {};
    if (::fstat(j.fd_, &st) != 0) return unexpected(ErrorCode::Io, os_error("cannot stat journal", file));
    if (!S_ISREG(st.st_mode))
        return unexpected(ErrorCode::InvalidArgument, "'" + file.string() + "' is not a regular file");
    if (uint64_t(st.st_size) > kMaxFileBytes)
        return unexpected(ErrorCode::LimitExceeded, str(file.string(), ": journal is ", st.st_size,
                                                        " bytes, above the limit of ", kMaxFileBytes));
    std::string text(size_t(st.st_size), '\0');
    size_t got = 0;
    while (got < text.size()) {
        const ssize_t n = ::pread(j.fd_, text.data() + got, text.size() - got, off_t(got));
        if (n < 0) {
            if (errno == EINTR) continue;
            return unexpected(ErrorCode::Io, os_error("cannot read journal", file));
        }
        if (n == 0) break;
        got += size_t(n);
    }
    text.resize(got);
    SampleReadReport rep;
    auto set = parse_sample_set(text, file.string(), &rep);
    if (!set) return set.error();
    if (rep.dropped_torn_row) {
        // Cut the torn tail so the next row starts on a line of its own.
        if (::ftruncate(j.fd_, off_t(rep.valid_bytes)) != 0 || ::fsync(j.fd_) != 0)
            return unexpected(ErrorCode::Io, os_error("cannot truncate the torn last row of journal", file));
        kLog.info(str(file.string(), ": truncated the torn last row to ", rep.valid_bytes, " bytes"));
    }
    j.path_ = file;
    j.metadata_ = set->metadata;
    j.bands_ = set->bands;
    j.count_ = int64_t(set->samples.size());
    for (const Sample& s : set->samples) j.next_index_ = std::max(j.next_index_, s.index + 1);
    j.size_bytes_ = rep.valid_bytes;
    if (report) *report = rep;
    if (existing) *existing = std::move(*set);
    return j;
}

Result<void> SampleJournal::append(const Sample& sample) {
    if (fd_ < 0) return unexpected(ErrorCode::InvalidArgument, "append on a closed (moved-from) journal");
    if (broken_)
        return unexpected(ErrorCode::Io, path_.string() + ": an earlier append failed and could not be "
                                                          "undone; reopen the journal with open_append");
    auto valid = validate_sample(sample, bands_.size());
    if (!valid) return unexpected(valid.error().code, path_.string() + ": " + valid.error().message);
    std::string row;
    append_row(row, sample);
    // One write(2) for the whole line on an O_APPEND descriptor; a short write is continued, and a
    // failure cuts the file back so no partial row is left for the next append to run into.
    auto written = write_all(fd_, row, path_);
    if (!written || ::fsync(fd_) != 0) {
        const Error err = written ? Error{ErrorCode::Io, os_error("cannot sync journal", path_)} : written.error();
        if (::ftruncate(fd_, off_t(size_bytes_)) != 0 || ::fsync(fd_) != 0) broken_ = true;
        return err;
    }
    size_bytes_ += row.size();
    ++count_;
    next_index_ = std::max(next_index_, sample.index + 1);
    return {};
}

// --- band reduction ---------------------------------------------------------------------------

namespace {

using Matrix3 = std::array<std::array<double, 3>, 3>;

// The matrix of a linear map between colour triples (Rgb, Xyz), from its action on the unit
// vectors.
template <typename In, typename Map>
Matrix3 matrix_of(Map map) {
    Matrix3 m{};
    for (size_t c = 0; c < 3; ++c) {
        const auto [v0, v1, v2] = map(In{c == 0 ? 1.0 : 0.0, c == 1 ? 1.0 : 0.0, c == 2 ? 1.0 : 0.0});
        m[0][c] = v0;
        m[1][c] = v1;
        m[2][c] = v2;
    }
    return m;
}
Matrix3 rgb_to_xyz_matrix() { return matrix_of<Rgb>(linear_rec709_to_xyz); }
Matrix3 xyz_to_rgb_matrix() { return matrix_of<Xyz>(xyz_to_linear_rec709); }

bool names_are(const std::vector<Band>& bands, std::string_view a, std::string_view b, std::string_view c) {
    return bands.size() == 3 && bands[0].name == a && bands[1].name == b && bands[2].name == c;
}

}  // namespace

Result<SampleSet> reduce_bands(const SampleSet& set, BandReduction to) {
    const size_t n = set.bands.size();
    // weights[j][k]: output j from input band k.
    std::array<std::vector<double>, 3> w;
    std::string method;
    auto compose = [&](const Matrix3& m, const std::array<std::vector<double>, 3>& in) {
        std::array<std::vector<double>, 3> out;
        for (size_t j = 0; j < 3; ++j) {
            out[j].assign(in[0].size(), 0.0);
            for (size_t k = 0; k < in[0].size(); ++k)
                for (size_t i = 0; i < 3; ++i) out[j][k] += m[j][i] * in[i][k];
        }
        return out;
    };
    auto identity = [](size_t) {
        std::array<std::vector<double>, 3> id;
        for (size_t j = 0; j < 3; ++j) {
            id[j].assign(3, 0.0);
            id[j][j] = 1.0;
        }
        return id;
    };
    const bool all_spectral =
        n > 0 && std::all_of(set.bands.begin(), set.bands.end(), [](const Band& b) { return b.spectral(); });
    if (all_spectral) {
        // The colour code wants increasing wavelengths; keep a permutation back to our order.
        std::vector<size_t> order(n);
        std::iota(order.begin(), order.end(), size_t(0));
        std::sort(order.begin(), order.end(),
                  [&](size_t a, size_t b) { return set.bands[a].center_nm < set.bands[b].center_nm; });
        std::vector<double> wl(n);
        for (size_t k = 0; k < n; ++k) wl[k] = set.bands[order[k]].center_nm;
        auto sw = spectral_to_xyz_weights(wl, Observer::Cie1931_2deg);
        if (!sw) return unexpected(ErrorCode::InvalidArgument, "cannot reduce bands: " + sw.error().message);
        std::array<std::vector<double>, 3> xyz;
        for (auto& v : xyz) v.assign(n, 0.0);
        for (size_t k = 0; k < n; ++k) {
            xyz[0][order[k]] = sw->x[k];
            xyz[1][order[k]] = sw->y[k];
            xyz[2][order[k]] = sw->z[k];
        }
        method = str("spectral (", n, " bands) to CIE 1931 2 deg XYZ under D65, f=1 gives Y=1");
        if (to == BandReduction::Xyz) {
            w = std::move(xyz);
        } else {
            w = compose(xyz_to_rgb_matrix(), xyz);
            method += ", then linear Rec.709 RGB (D65 white)";
        }
    } else if (names_are(set.bands, "r", "g", "b")) {
        w = to == BandReduction::Rgb ? identity(3) : compose(rgb_to_xyz_matrix(), identity(3));
        method = to == BandReduction::Rgb ? "identity" : "linear Rec.709 RGB to CIE XYZ (D65)";
    } else if (names_are(set.bands, "x", "y", "z")) {
        w = to == BandReduction::Xyz ? identity(3) : compose(xyz_to_rgb_matrix(), identity(3));
        method = to == BandReduction::Xyz ? "identity" : "CIE XYZ to linear Rec.709 RGB (D65)";
    } else {
        std::string names;
        for (const Band& b : set.bands) names += (names.empty() ? "" : ",") + b.name;
        return unexpected(ErrorCode::InvalidArgument,
                          "cannot reduce bands [" + names + "]: need all spectral bands, r,g,b or x,y,z");
    }

    SampleSet out;
    out.metadata = set.metadata;
    if (!out.metadata.is_object()) out.metadata = nlohmann::json::object();
    out.metadata["band_reduction"] = {{"to", to == BandReduction::Rgb ? "rgb" : "xyz"},
                                      {"from_bands", bands_json(set.bands)},
                                      {"method", method},
                                      {"uncertainty", "propagated as independent: u^2 = sum w^2 u^2"}};
    out.bands = to == BandReduction::Rgb
                    ? std::vector<Band>{{"r", 0}, {"g", 0}, {"b", 0}}
                    : std::vector<Band>{{"x", 0}, {"y", 0}, {"z", 0}};
    out.samples.reserve(set.samples.size());
    for (const Sample& s : set.samples) {
        if (s.f.size() != n || s.u.size() != n)
            return unexpected(ErrorCode::InvalidArgument,
                              str("cannot reduce bands: sample ", s.index, " has ", s.f.size(),
                                  " values for ", n, " bands"));
        Sample r = s;
        r.f.assign(3, 0.0);
        r.u.assign(3, 0.0);
        for (size_t j = 0; j < 3; ++j) {
            double f = 0, u2 = 0;
            for (size_t k = 0; k < n; ++k) {
                if (w[j][k] == 0) continue;  // an unknown u of an unused band stays out
                f += w[j][k] * s.f[k];
                u2 += w[j][k] * w[j][k] * s.u[k] * s.u[k];  // NaN (unknown) propagates
            }
            r.f[j] = f;
            r.u[j] = std::sqrt(u2);
        }
        out.samples.push_back(std::move(r));
    }
    return out;
}

}  // namespace brdfkit
