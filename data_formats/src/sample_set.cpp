// sample_set.cpp — the *.samples.csv format (sample_set.h): formatting with round-trip doubles
// and a strict reader that tolerates only a torn last row. The journal is in
// sample_journal.cpp, band reduction in band_reduction.cpp.
#include <brdfkit/data_formats/sample_set.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/file_io.h>

#include "message_text.h"
#include "sample_set_rows.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <utility>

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

}  // namespace

// --- rows and lines shared with the journal and band reduction (sample_set_rows.h) -----------

namespace internal {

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

}  // namespace internal

namespace {

using internal::bands_json;
using internal::first_line;
using internal::header_row_for;
using internal::append_row;
using internal::validate_bands;
using internal::validate_sample;

// --- parsing --------------------------------------------------------------------------------

struct Header {
    nlohmann::json metadata;
    std::vector<Band> bands;
    size_t rows_start = 0;  // byte offset of line 3
};

Unexpected malformed_in(std::string_view name, const std::string& what) {
    return unexpected(ErrorCode::Malformed, str(name, ": ", what));
}

// Line 1: "# brdfkit-samples v1 " and the JSON metadata object.
Result<nlohmann::json> parse_first_line(std::string_view line1, std::string_view name) {
    constexpr std::string_view kPrefix = "# brdfkit-samples v";
    if (line1.substr(0, kPrefix.size()) != kPrefix)
        return malformed_in(name, "line 1 does not start with '# brdfkit-samples v1': not a brdfkit sample set");
    size_t p = kPrefix.size();
    size_t q = p;
    while (q < line1.size() && line1[q] >= '0' && line1[q] <= '9') ++q;
    const std::string_view version = line1.substr(p, q - p);
    if (version.empty()) return malformed_in(name, "line 1 has no version number after '# brdfkit-samples v'");
    if (version != "1")
        return unexpected(ErrorCode::Unsupported,
                          str(name, ": sample set version v", version, " is not supported (this reader knows v1)"));
    if (q >= line1.size() || line1[q] != ' ')
        return malformed_in(name, "line 1 must be '# brdfkit-samples v1 ' followed by the JSON metadata");
    nlohmann::json metadata;
    try {
        metadata = nlohmann::json::parse(line1.substr(q + 1));
    } catch (const nlohmann::json::exception& e) {
        return malformed_in(name, str("line 1: the metadata is not valid JSON (", e.what(), ")"));
    }
    if (!metadata.is_object()) return malformed_in(name, "line 1: the metadata must be a JSON object");
    if (metadata.contains("units") && metadata["units"] != "1/sr")
        return unexpected(ErrorCode::Unsupported, str(name, ": line 1: units ", metadata["units"].dump(),
                                                      " are not supported (sample sets hold f in 1/sr)"));
    return metadata;
}

// Line 2, the header row: the geometry columns, f_B,u_B per band, the trailing columns.
Result<std::vector<Band>> parse_header_row(std::string_view header, std::string_view name) {
    const auto cols = split(header, ',');
    const size_t fixed = kGeometryColumns.size() + kTrailingColumns.size();
    if (cols.size() < fixed + 2 || (cols.size() - fixed) % 2 != 0)
        return malformed_in(name, str("line 2: the header row has ", cols.size(),
                                      " columns; expected index,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi, "
                                      "f_B,u_B per band, then exposure_us,saturated,t_s"));
    for (size_t i = 0; i < kGeometryColumns.size(); ++i)
        if (cols[i] != kGeometryColumns[i])
            return malformed_in(name, str("line 2: column ", i + 1, " is ", quoted(cols[i]), ", expected '",
                                          kGeometryColumns[i], "'"));
    const size_t band_count = (cols.size() - fixed) / 2;
    if (band_count > size_t(kMaxSampleBands))
        return unexpected(ErrorCode::LimitExceeded, str(name, ": line 2 declares ", band_count,
                                                        " bands, above the limit of ", kMaxSampleBands));
    std::vector<Band> bands;
    for (size_t b = 0; b < band_count; ++b) {
        const std::string_view fc = cols[8 + 2 * b], uc = cols[9 + 2 * b];
        if (fc.substr(0, 2) != "f_")
            return malformed_in(name, str("line 2: column ", 9 + 2 * b, " is ", quoted(fc), ", expected f_<band>"));
        const std::string_view bname = fc.substr(2);
        if (uc != "u_" + std::string(bname))
            return malformed_in(name, str("line 2: column ", 10 + 2 * b, " is ", quoted(uc), ", expected 'u_", bname, "'"));
        auto band = parse_band_name(bname);
        if (!band) return malformed_in(name, str("line 2: column ", 9 + 2 * b, ": ", band.error().message));
        for (const Band& prev : bands)
            if (prev.name == band->name) return malformed_in(name, str("line 2: band '", bname, "' appears twice"));
        bands.push_back(*band);
    }
    for (size_t i = 0; i < kTrailingColumns.size(); ++i) {
        const size_t c = 8 + 2 * band_count + i;
        if (cols[c] != kTrailingColumns[i])
            return malformed_in(name, str("line 2: column ", c + 1, " is ", quoted(cols[c]), ", expected '",
                                          kTrailingColumns[i], "'"));
    }
    return bands;
}

// The metadata's band list, if present, must agree with the header row.
Result<void> check_metadata_bands(const nlohmann::json& metadata, const std::vector<Band>& bands, std::string_view name) {
    if (!metadata.contains("bands")) return {};
    const nlohmann::json& mb = metadata["bands"];
    if (!mb.is_array() || mb.size() != bands.size())
        return malformed_in(name, str("line 1: metadata \"bands\" must list the ", bands.size(), " bands of the header row"));
    for (size_t b = 0; b < bands.size(); ++b) {
        const nlohmann::json& e = mb[b];
        if (!e.is_object() || !e.contains("name") || !e["name"].is_string() || e["name"].get<std::string>() != bands[b].name)
            return malformed_in(name, str("line 1: metadata band ", b, " does not name '", bands[b].name,
                                          "' as the header row does"));
        if (e.contains("center_nm")) {
            if (!e["center_nm"].is_number() || e["center_nm"].get<double>() != bands[b].center_nm)
                return malformed_in(name, str("line 1: metadata band '", bands[b].name,
                                              "' has a center_nm that disagrees with its name"));
        }
    }
    return {};
}

Result<Header> parse_header(std::string_view text, std::string_view name) {
    if (text.empty()) return malformed_in(name, "the file is empty (expected a '# brdfkit-samples v1' line)");
    const size_t eol1 = text.find('\n');
    if (eol1 == std::string_view::npos)
        return malformed_in(name, "line 1 does not end (the file stops inside the '# brdfkit-samples' line)");
    Header h;
    auto metadata = parse_first_line(text.substr(0, eol1), name);
    if (!metadata) return metadata.error();
    h.metadata = std::move(*metadata);
    const size_t eol2 = text.find('\n', eol1 + 1);
    if (eol2 == std::string_view::npos) return malformed_in(name, "line 2 (the header row) is missing or does not end");
    std::string_view header = text.substr(eol1 + 1, eol2 - eol1 - 1);
    if (!header.empty() && header.back() == '\r') header.remove_suffix(1);
    auto bands = parse_header_row(header, name);
    if (!bands) return bands.error();
    h.bands = std::move(*bands);
    BRDFKIT_TRY(check_metadata_bands(h.metadata, h.bands, name));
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

}  // namespace brdfkit
