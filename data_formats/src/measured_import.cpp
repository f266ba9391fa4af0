// measured_import.cpp — Cornell (pbrt-v2 irregular isotropic), ALTA text and ASTM E1392 readers
// (measured_import.h). All three share one line scanner that keeps line numbers for the errors.
#include <brdfkit/data_formats/measured_import.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/text.h>
#include <brdfkit/data_formats/file_io.h>

#include "message_text.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {
namespace {

constexpr Logger kLog("data_formats");
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Angles a hair beyond the horizon (90.00000000000001° from a radians→degrees round trip in the
// source) are rounding, not data: clamp within this, refuse beyond it.
constexpr double kHorizonSlackDeg = 1e-6;

std::string upper(std::string_view s) {
    std::string u(s);
    std::transform(u.begin(), u.end(), u.begin(), [](unsigned char c) { return char(std::toupper(c)); });
    return u;
}

std::string shown(std::string_view s) { return internal::quote_excerpt(s); }

bool to_int(std::string_view t, long long& v) {
    if (t.empty()) return false;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
    return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

// Lines of a text file with 1-based numbers; '\r' of CRLF files is removed.
struct Line {
    int64_t number;
    std::string_view text;
};
std::vector<Line> lines_of(std::string_view text) {
    std::vector<Line> out;
    size_t pos = 0;
    int64_t n = 1;
    while (pos < text.size()) {
        size_t eol = text.find('\n', pos);
        if (eol == std::string_view::npos) eol = text.size();
        std::string_view l = text.substr(pos, eol - pos);
        if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
        out.push_back({n++, l});
        pos = eol + 1;
    }
    return out;
}

class Context {
  public:
    explicit Context(const std::filesystem::path& file) : name_(file.string()) {}
    Unexpected malformed(int64_t line, const std::string& what) const {
        return unexpected(ErrorCode::Malformed, str(name_, ": line ", line, ": ", what));
    }
    Unexpected malformed(const std::string& what) const {
        return unexpected(ErrorCode::Malformed, str(name_, ": ", what));
    }
    Unexpected unsupported(int64_t line, const std::string& what) const {
        return unexpected(ErrorCode::Unsupported, str(name_, ": line ", line, ": ", what));
    }
    const std::string& name() const { return name_; }

  private:
    std::string name_;
};

Sample make_sample(int64_t index, double ti, double pi, double to, double po, size_t bands) {
    Sample s;
    s.index = index;
    s.theta_i_deg = ti;
    s.phi_i_deg = pi;
    s.theta_o_deg = to;
    s.phi_o_deg = po;
    s.f.assign(bands, 0.0);
    s.u.assign(bands, kNaN);
    fill_specular_coords(s);
    return s;
}

// θ in degrees within [0, 90] after clamping rounding slack; false if it is really outside.
bool polar_ok(double& theta_deg) {
    if (theta_deg < 0 && theta_deg > -kHorizonSlackDeg) theta_deg = 0;
    if (theta_deg > 90 && theta_deg < 90 + kHorizonSlackDeg) theta_deg = 90;
    return theta_deg >= 0 && theta_deg <= 90;
}

nlohmann::json base_metadata(const std::filesystem::path& file, const char* format) {
    return nlohmann::json{{"source_file", file.filename().string()}, {"source_format", format},
                          {"units", "1/sr"}};
}

Result<void> check_not_empty(std::string_view text, std::string_view name) {
    if (trim(text).empty()) return unexpected(ErrorCode::Malformed, std::string(name) + ": the file is empty");
    return {};
}

}  // namespace

// --- Cornell ------------------------------------------------------------------------------------

Result<SampleSet> read_cornell_brdf(const std::filesystem::path& file) {
    auto bytes = read_file_bytes(file);
    if (!bytes) return bytes.error();
    return parse_cornell_brdf(*bytes, file.string());
}

namespace {

// The band count and wavelength lines of a Cornell file (`count` < 0 until the count is read).
struct CornellHeader {
    std::vector<std::string> comments;  // before the band count: they describe the material
    std::vector<double> wavelengths;
    long long count = -1;

    bool complete() const { return count >= 0 && wavelengths.size() == size_t(count); }
};

// A line of the band count and/or wavelengths; the bands of `set` once all are read.
Result<void> read_cornell_header_line(const Context& ctx, const Line& line, const std::vector<std::string_view>& tokens,
                                      CornellHeader& h, SampleSet& set) {
    size_t k = 0;
    if (h.count < 0) {
        if (!to_int(tokens[0], h.count) || h.count < 1 || h.count > kMaxSampleBands)
            return ctx.malformed(line.number, str("the band count ", shown(tokens[0]), " is not an integer in [1, ",
                                                  kMaxSampleBands, "]"));
        k = 1;
    }
    for (; k < tokens.size() && h.wavelengths.size() < size_t(h.count); ++k) {
        double wl;
        if (!parse_double(tokens[k], wl) || wl <= 0)
            return ctx.malformed(line.number, "wavelength " + shown(tokens[k]) + " is not a positive number");
        if (!h.wavelengths.empty() && wl <= h.wavelengths.back())
            return ctx.malformed(line.number, str("wavelengths must increase: ", wl, " nm after ", h.wavelengths.back(), " nm"));
        h.wavelengths.push_back(wl);
    }
    if (k < tokens.size()) return ctx.malformed(line.number, str("more wavelengths than the declared ", h.count));
    if (h.wavelengths.size() == size_t(h.count))
        for (double wl : h.wavelengths) set.bands.push_back(spectral_band(wl));
    return {};
}

// A sample: theta_i phi_i theta_s phi_s v_1..v_N, angles in radians.
Result<void> read_cornell_row(const Context& ctx, const Line& line, const std::vector<std::string_view>& tokens,
                              size_t count, SampleSet& set) {
    const size_t expected = 4 + count;
    if (tokens.size() != expected)
        return ctx.malformed(line.number, str("the row has ", tokens.size(), " values, expected ", expected,
                                              " (theta_i phi_i theta_s phi_s and ", count, " spectral values)"));
    double v[4];
    static constexpr const char* kNames[4] = {"theta_i", "phi_i", "theta_s", "phi_s"};
    for (size_t i = 0; i < 4; ++i)
        if (!parse_double(tokens[i], v[i]))
            return ctx.malformed(line.number, str(kNames[i], " ", shown(tokens[i]), " is not a finite number"));
    double ti = v[0] * kDegPerRad, to = v[2] * kDegPerRad;
    if (!polar_ok(ti)) return ctx.malformed(line.number, str("theta_i ", v[0], " rad is outside [0, pi/2]"));
    if (!polar_ok(to)) return ctx.malformed(line.number, str("theta_s ", v[2], " rad is outside [0, pi/2]"));
    Sample s = make_sample(int64_t(set.samples.size()), ti, v[1] * kDegPerRad, to, v[3] * kDegPerRad, count);
    for (size_t b = 0; b < count; ++b)
        if (!parse_double(tokens[4 + b], s.f[b]))
            return ctx.malformed(line.number, str("value ", b + 1, " (", set.bands[b].name, ") ", shown(tokens[4 + b]),
                                                  " is not a finite number"));
    set.samples.push_back(std::move(s));
    return {};
}

nlohmann::json cornell_metadata(const std::filesystem::path& file, const std::vector<std::string>& comments,
                                size_t rows) {
    nlohmann::json m = base_metadata(file, "cornell-brdf (pbrt-v2 irregular isotropic)");
    m["units_note"] = "the file does not state units; 1/sr is inferred from pbrt-v2's use of these values";
    m["angles_note"] = "source angles in radians, converted to degrees";
    m["header_comments"] = comments;
    // The first comment line credits the lab; the lines after it name the material. With a single
    // line (no separate credit) that line is the material.
    std::string material;
    for (size_t i = comments.size() > 1 ? 1 : 0; i < comments.size(); ++i) {
        // Section labels such as "theta i, phi i, ..." are not part of the description.
        if (comments[i].rfind("wls", 0) == 0 || comments[i].rfind("theta", 0) == 0) continue;
        material += (material.empty() ? "" : "; ") + comments[i];
    }
    if (!material.empty()) m["material"] = material;
    if (comments.size() > 1) m["credit"] = comments[0];
    m["import"] = {{"rows_read", rows}};
    return m;
}

}  // namespace

Result<SampleSet> parse_cornell_brdf(std::string_view text, std::string_view name) {
    if (auto ok = check_not_empty(text, name); !ok) return ok.error();
    const std::filesystem::path file(name);
    const Context ctx(file);
    CornellHeader header;
    SampleSet set;
    for (const Line& line : lines_of(text)) {
        const std::string_view t = trim(line.text);
        if (t.empty()) continue;
        if (t.front() == '#') {
            // Comments before the band count describe the material; later ones label sections.
            if (header.count < 0) {
                const std::string c(trim(t.substr(1)));
                if (!c.empty() && c != "num wls") header.comments.push_back(c);
            }
            continue;
        }
        const auto tokens = split_whitespace(t);
        if (!header.complete()) BRDFKIT_TRY(read_cornell_header_line(ctx, line, tokens, header, set));
        else BRDFKIT_TRY(read_cornell_row(ctx, line, tokens, size_t(header.count), set));
    }
    if (header.count < 0) return ctx.malformed("no band count found (expected '# num wls' then a number)");
    if (header.wavelengths.size() < size_t(header.count))
        return ctx.malformed(str("the file ends after ", header.wavelengths.size(), " of ", header.count, " wavelengths"));
    if (set.samples.empty()) return ctx.malformed("the file has no samples after the wavelengths");
    set.metadata = cornell_metadata(file, header.comments, set.samples.size());
    return set;
}

// --- ALTA ---------------------------------------------------------------------------------------

namespace {

enum class AltaIn { IsotropicTlTvProjDphi, CosTh };
enum class AltaOut { InvSteradian, InvSteradianCosine, Rgb, Xyz };

// What the '#' lines of an ALTA file say, and where.
struct AltaHeader {
    nlohmann::json fields = nlohmann::json::object();  // every "#KEY value", KEY upper case
    std::vector<std::string> comments;                 // "# text" lines before the data
    long long nin = -1, nout = -1, vs = 0;
    std::string param_in, param_out;
    int64_t in_line = 0, out_line = 0;
    // Set by finish_alta_header, once the header is complete:
    AltaIn pin{};
    AltaOut pout{};
    size_t extra = 0;  // confidence columns per row
};

// One "#KEY value" line (`body` without the '#') into `h`.
Result<void> read_alta_header_line(const Context& ctx, const Line& line, std::string_view body, AltaHeader& h) {
    const auto parts = split_whitespace(body);
    const std::string key = upper(parts[0]);
    const std::string_view value = trim(body.substr(parts[0].size()));
    h.fields[key] = std::string(value);
    if (key == "DIM") {
        if (parts.size() != 3 || !to_int(parts[1], h.nin) || !to_int(parts[2], h.nout) || h.nin < 1 || h.nin > 6 ||
            h.nout < 1 || h.nout > kMaxSampleBands)
            return ctx.malformed(line.number, "#DIM must be two integers 'nin nout' (nin 1..6, nout 1.." +
                                                  std::to_string(kMaxSampleBands) + "), got " + shown(value));
    } else if (key == "VS") {
        if (parts.size() != 2 || !to_int(parts[1], h.vs) || h.vs < 0 || h.vs > 2)
            return ctx.malformed(line.number, "#VS must be 0, 1 or 2, got " + shown(value));
    } else if (key == "PARAM_IN") {
        h.param_in = upper(value);
        h.in_line = line.number;
    } else if (key == "PARAM_OUT") {
        h.param_out = upper(value);
        h.out_line = line.number;
    } else if (key == "FORMAT" && upper(value) != "TEXT") {
        return ctx.unsupported(line.number, "ALTA #FORMAT " + shown(value) + " is not supported (text only)");
    }
    return {};
}

// The header is complete: check it once, before the first data row (at `line`), and name the
// bands.
Result<void> finish_alta_header(const Context& ctx, int64_t line, AltaHeader& h, std::vector<Band>& bands) {
    if (h.nin < 0) return ctx.malformed(line, "data before a '#DIM nin nout' line");
    if (h.param_in.empty()) return ctx.malformed(line, "data before a '#PARAM_IN' line");
    if (h.param_out.empty()) return ctx.malformed(line, "data before a '#PARAM_OUT' line");
    long long want_in = 0;
    if (h.param_in == "ISOTROPIC_TL_TV_PROJ_DPHI") {
        h.pin = AltaIn::IsotropicTlTvProjDphi;
        want_in = 3;
    } else if (h.param_in == "COS_TH") {
        h.pin = AltaIn::CosTh;
        want_in = 1;
    } else {
        return ctx.unsupported(h.in_line, "ALTA #PARAM_IN " + shown(h.param_in) +
                                              " is not supported (ISOTROPIC_TL_TV_PROJ_DPHI, COS_TH)");
    }
    long long want_out = 0;
    if (h.param_out == "INV_STERADIAN") {
        h.pout = AltaOut::InvSteradian;
        want_out = 1;
        bands = {{"y", 0}};
    } else if (h.param_out == "INV_STERADIAN_COSINE_FACTOR") {
        h.pout = AltaOut::InvSteradianCosine;
        want_out = 1;
        bands = {{"y", 0}};
    } else if (h.param_out == "RGB_COLOR") {
        h.pout = AltaOut::Rgb;
        want_out = 3;
        bands = {{"r", 0}, {"g", 0}, {"b", 0}};
    } else if (h.param_out == "XYZ_COLOR") {
        h.pout = AltaOut::Xyz;
        want_out = 3;
        bands = {{"x", 0}, {"y", 0}, {"z", 0}};
    } else {
        return ctx.unsupported(h.out_line, "ALTA #PARAM_OUT " + shown(h.param_out) +
                                               " is not supported (INV_STERADIAN, INV_STERADIAN_COSINE_FACTOR, "
                                               "RGB_COLOR, XYZ_COLOR)");
    }
    if (h.nin != want_in || h.nout != want_out)
        return ctx.malformed(line, str("#DIM ", h.nin, " ", h.nout, " does not fit #PARAM_IN ", h.param_in, " (", want_in,
                                       " inputs) and #PARAM_OUT ", h.param_out, " (", want_out, " outputs)"));
    h.extra = size_t(h.vs) * size_t(h.nout);
    return {};
}

// The geometry of a row in degrees, φi = 0: θi, θo, φo.
struct AltaGeometry {
    double ti = 0, to = 0, po = 0;
};

Result<AltaGeometry> alta_geometry(const Context& ctx, const Line& line, const AltaHeader& h, const std::vector<double>& v) {
    AltaGeometry g;
    if (h.pin == AltaIn::IsotropicTlTvProjDphi) {
        g.ti = v[0] * kDegPerRad;
        g.to = std::hypot(v[1], v[2]) * kDegPerRad;
        g.po = (v[1] == 0 && v[2] == 0) ? 0.0 : std::atan2(v[2], v[1]) * kDegPerRad;
    } else {
        if (v[0] < 0 || v[0] > 1) return ctx.malformed(line.number, str("COS_TH ", v[0], " is outside [0, 1]"));
        // θh from its cosine without acos's loss near 1: atan2(sin, cos).
        const double theta_h = std::atan2(std::sqrt((1 - v[0]) * (1 + v[0])), v[0]) * kDegPerRad;
        g.ti = g.to = theta_h;
        g.po = 0;
    }
    if (!polar_ok(g.ti)) return ctx.malformed(line.number, str("theta_l ", g.ti, " deg is outside [0, 90]"));
    if (!polar_ok(g.to)) return ctx.malformed(line.number, str("theta_v ", g.to, " deg is outside [0, 90]"));
    return g;
}

// One data row appended to `set`, or counted in `dropped_grazing` when its view is too
// grazing to divide the cosine factor out.
Result<void> read_alta_row(const Context& ctx, const Line& line, std::string_view t, const AltaHeader& h, SampleSet& set,
                           int64_t& rows_read, int64_t& dropped_grazing) {
    const auto tokens = split_whitespace(t);
    const size_t expected = size_t(h.nin + h.nout) + h.extra;
    if (tokens.size() != expected)
        return ctx.malformed(line.number, str("the row has ", tokens.size(), " values, expected ", expected, " (", h.nin,
                                              " inputs, ", h.nout, " outputs, ", h.extra, " #VS ", h.vs, " columns)"));
    std::vector<double> v(expected);
    for (size_t i = 0; i < expected; ++i)
        if (!parse_double(tokens[i], v[i]))
            return ctx.malformed(line.number, str("value ", i + 1, " ", shown(tokens[i]), " is not a finite number"));
    ++rows_read;
    auto g = alta_geometry(ctx, line, h, v);
    if (!g) return g.error();
    double scale = 1;
    if (h.pout == AltaOut::InvSteradianCosine) {
        const double cos_o = std::cos(g->to / kDegPerRad);
        if (cos_o < kAltaMinCosThetaO) {
            ++dropped_grazing;
            return {};
        }
        scale = 1 / cos_o;
    }
    const size_t nin = size_t(h.nin), nout = size_t(h.nout);
    Sample s = make_sample(int64_t(set.samples.size()), g->ti, 0, g->to, g->po, nout);
    for (size_t b = 0; b < nout; ++b) {
        const double y = v[nin + b];
        s.f[b] = y * scale;
        if (h.vs == 1) {
            const double half = v[nin + nout + b];
            if (half < 0) return ctx.malformed(line.number, str("#VS 1 half-width ", half, " is negative"));
            s.u[b] = half * scale;
        } else if (h.vs == 2) {
            const double lo = v[nin + nout + 2 * b], hi = v[nin + nout + 2 * b + 1];
            if (hi < lo) return ctx.malformed(line.number, str("#VS 2 interval [", lo, ", ", hi, "] is reversed"));
            s.u[b] = 0.5 * (hi - lo) * scale;
        }
    }
    set.samples.push_back(std::move(s));
    return {};
}

nlohmann::json alta_metadata(const std::filesystem::path& file, const AltaHeader& h, int64_t rows_read,
                             int64_t dropped_grazing) {
    nlohmann::json m = base_metadata(file, "alta");
    m["alta_header"] = h.fields;
    if (!h.comments.empty()) m["header_comments"] = h.comments;
    if (h.fields.contains("SAMPLE")) {
        std::string sample = h.fields["SAMPLE"].get<std::string>();
        if (sample.size() >= 2 && sample.front() == '"' && sample.back() == '"') sample = sample.substr(1, sample.size() - 2);
        m["material"] = sample;
    }
    if (h.pout == AltaOut::InvSteradianCosine)
        m["units_note"] = "ALTA INV_STERADIAN_COSINE_FACTOR values (f*cos theta_o) divided by cos theta_o";
    else if (h.pout == AltaOut::InvSteradian)
        m["units_note"] = "ALTA INV_STERADIAN; single unspecified channel stored as band y";
    else
        m["units_note"] = "ALTA " + h.param_out + " values taken as f in 1/sr";
    if (h.pin == AltaIn::CosTh)
        m["geometry_note"] = "COS_TH slice read as theta_d = 0 (ALTA's conversion): theta_i = theta_o = theta_h, phi 0";
    else
        m["geometry_note"] = "ISOTROPIC_TL_TV_PROJ_DPHI: light at phi_i = 0, view azimuth atan2(y, x), radians in";
    if (h.vs == 0) m["uncertainty_note"] = "#VS 0: no uncertainties (u unknown)";
    else m["uncertainty_note"] = "#VS interval half-width taken as one standard uncertainty (coverage not stated)";
    m["import"] = {{"rows_read", rows_read}, {"rows_dropped_grazing", dropped_grazing}};
    return m;
}

}  // namespace

Result<SampleSet> read_alta(const std::filesystem::path& file) {
    auto bytes = read_file_bytes(file);
    if (!bytes) return bytes.error();
    return parse_alta(*bytes, file.string());
}

Result<SampleSet> parse_alta(std::string_view text, std::string_view name) {
    if (auto ok = check_not_empty(text, name); !ok) return ok.error();
    const std::filesystem::path file(name);
    const Context ctx(file);
    AltaHeader header;
    bool data_started = false;
    SampleSet set;
    int64_t rows_read = 0, dropped_grazing = 0;
    for (const Line& line : lines_of(text)) {
        const std::string_view t = trim(line.text);
        if (t.empty()) continue;
        if (t.front() == '#') {
            const std::string_view body = t.substr(1);
            if (body.empty() || std::isspace(static_cast<unsigned char>(body.front()))) {
                if (!data_started) header.comments.emplace_back(trim(body));
                continue;
            }
            if (data_started) continue;  // ALTA skips '#' lines inside the data too
            BRDFKIT_TRY(read_alta_header_line(ctx, line, body, header));
            continue;
        }
        if (!data_started) {
            BRDFKIT_TRY(finish_alta_header(ctx, line.number, header, set.bands));
            data_started = true;
        }
        BRDFKIT_TRY(read_alta_row(ctx, line, t, header, set, rows_read, dropped_grazing));
    }
    if (!data_started) return ctx.malformed("the file has a header but no data rows");
    if (set.samples.empty())
        return ctx.malformed(str("all ", rows_read, " rows are at grazing view (cos theta_o < ", kAltaMinCosThetaO, ")"));
    if (dropped_grazing > 0)
        kLog.warning(str(ctx.name(), ": dropped ", dropped_grazing, " of ", rows_read,
                         " rows at grazing view (cos theta_o < ", kAltaMinCosThetaO,
                         "), where f*cos(theta_o) cannot be divided back to f"));
    set.metadata = alta_metadata(file, header, rows_read, dropped_grazing);
    return set;
}

// --- ASTM E1392 ---------------------------------------------------------------------------------

Result<SampleSet> read_astm(const std::filesystem::path& file, const AstmOptions& options) {
    auto bytes = read_file_bytes(file);
    if (!bytes) return bytes.error();
    return parse_astm(*bytes, file.string(), options);
}

namespace {

// The band of one VARS channel name: R, G, B, X, Y, Z, BRDF (the only channel) or a wavelength.
Result<Band> astm_band(const Context& ctx, const Line& line, std::string_view channel, size_t channels) {
    const std::string v = upper(channel);
    if (v == "R" || v == "G" || v == "B" || v == "X" || v == "Y" || v == "Z")
        return Band{std::string(1, char(std::tolower(static_cast<unsigned char>(v[0])))), 0};
    if (v == "BRDF" && channels == 1) return Band{"y", 0};
    std::string_view num = channel;
    if (num.size() > 2 && upper(num.substr(num.size() - 2)) == "NM") num = trim(num.substr(0, num.size() - 2));
    double nm;
    if (!parse_double(num, nm) || nm <= 0)
        return ctx.unsupported(line.number, "channel " + shown(channel) +
                                                " is not R, G, B, X, Y, Z, BRDF or a wavelength like 550nm");
    return spectral_band(nm);
}

// "VARS theta_i,phi_i,theta_s,phi_s,CH1,...": the bands of `set` from the channels.
Result<void> read_astm_vars(const Context& ctx, const Line& line, std::string_view value, SampleSet& set) {
    const auto vars = split_trimmed(value, ',');
    static constexpr const char* kAngles[4] = {"THETA_I", "PHI_I", "THETA_S", "PHI_S"};
    if (vars.size() < 5)
        return ctx.malformed(line.number, "VARS needs theta_i,phi_i,theta_s,phi_s and at least one channel, got " +
                                              shown(value));
    for (size_t i = 0; i < 4; ++i)
        if (upper(vars[i]) != kAngles[i])
            return ctx.malformed(line.number, str("VARS column ", i + 1, " is ", shown(vars[i]), ", expected ", kAngles[i]));
    const size_t channels = vars.size() - 4;
    if (channels > size_t(kMaxSampleBands))
        return unexpected(ErrorCode::LimitExceeded, str(ctx.name(), ": line ", line.number, ": ", channels,
                                                        " channels, above the limit of ", kMaxSampleBands));
    for (size_t c = 0; c < channels; ++c) {
        auto band = astm_band(ctx, line, vars[4 + c], channels);
        if (!band) return band.error();
        for (const Band& prev : set.bands)
            if (prev.name == band->name)
                return ctx.malformed(line.number, "channel " + shown(vars[4 + c]) + " appears twice");
        set.bands.push_back(*band);
    }
    return {};
}

// The header lines before VARS: every "KEY value" is kept; NUM_POINTS is checked.
struct AstmHeader {
    nlohmann::json fields = nlohmann::json::object();
    long long num_points = -1;
    int64_t num_points_line = 0;
};

// One header line: VARS (sets the bands; `have_vars` becomes true) or any other key.
Result<void> read_astm_header_line(const Context& ctx, const Line& line, std::string_view t, AstmHeader& h,
                                   SampleSet& set, bool& have_vars) {
    const auto parts = split_whitespace(t);
    const std::string key = upper(parts[0]);
    const std::string_view value = trim(t.substr(parts[0].size()));
    if (key == "VARS") {
        BRDFKIT_TRY(read_astm_vars(ctx, line, value, set));
        have_vars = true;
        return {};
    }
    if (std::isdigit(static_cast<unsigned char>(t.front())) || t.front() == '-' || t.front() == '.')
        return ctx.malformed(line.number, "data before the 'VARS theta_i,phi_i,theta_s,phi_s,...' line");
    if (key == "NUM_POINTS") {
        if (!to_int(value, h.num_points) || h.num_points < 0)
            return ctx.malformed(line.number, "NUM_POINTS " + shown(value) + " is not a count");
        h.num_points_line = line.number;
    }
    h.fields[key] = std::string(value);
    return {};
}

Result<void> read_astm_row(const Context& ctx, const Line& line, std::string_view t, const AstmOptions& options,
                           SampleSet& set) {
    const size_t channels = set.bands.size();
    const double to_deg = options.angle_unit == AngleUnit::Degrees ? 1.0 : kDegPerRad;
    const auto fields = split_trimmed(t, ',');
    const size_t expected = 4 + channels;
    if (fields.size() != expected)
        return ctx.malformed(line.number, str("the row has ", fields.size(), " comma-separated values, expected ", expected));
    std::vector<double> v(expected);
    for (size_t i = 0; i < expected; ++i)
        if (!parse_double(fields[i], v[i]))
            return ctx.malformed(line.number, str("value ", i + 1, " ", shown(fields[i]), " is not a finite number"));
    double ti = v[0] * to_deg, pi = v[1] * to_deg, to = v[2] * to_deg, po = v[3] * to_deg;
    // In-plane scans write the far side as negative θ: the same direction as (|θ|, φ + 180°).
    if (ti < 0) ti = -ti, pi += 180;
    if (to < 0) to = -to, po += 180;
    if (!polar_ok(ti) || !polar_ok(to))
        return ctx.unsupported(line.number, str("theta_i ", v[0], " / theta_s ", v[2],
                                                " is beyond 90 deg (transmission is not supported; are the angles ",
                                                options.angle_unit == AngleUnit::Degrees ? "in radians?)" : "in degrees?)"));
    Sample s = make_sample(int64_t(set.samples.size()), ti, pi, to, po, channels);
    for (size_t c = 0; c < channels; ++c) s.f[c] = v[4 + c];
    set.samples.push_back(std::move(s));
    return {};
}

nlohmann::json astm_metadata(const std::filesystem::path& file, const AstmHeader& h, const AstmOptions& options,
                             size_t rows) {
    nlohmann::json m = base_metadata(file, "astm-e1392");
    m["astm_header"] = h.fields;
    if (h.fields.contains("SAMPLE")) m["material"] = h.fields["SAMPLE"];
    m["angles_note"] = options.angle_unit == AngleUnit::Degrees ? "source angles read as degrees"
                                                                 : "source angles read as radians, converted to degrees";
    m["units_note"] = "values taken as f in 1/sr";
    m["import"] = {{"rows_read", rows}};
    return m;
}

}  // namespace

Result<SampleSet> parse_astm(std::string_view text, std::string_view name, const AstmOptions& options) {
    if (auto ok = check_not_empty(text, name); !ok) return ok.error();
    const std::filesystem::path file(name);
    const Context ctx(file);
    AstmHeader header;
    bool have_vars = false;
    SampleSet set;
    for (const Line& line : lines_of(text)) {
        const std::string_view t = trim(line.text);
        if (t.empty() || t.front() == '#') continue;
        if (!have_vars) BRDFKIT_TRY(read_astm_header_line(ctx, line, t, header, set, have_vars));
        else BRDFKIT_TRY(read_astm_row(ctx, line, t, options, set));
    }
    if (!have_vars) return ctx.malformed("no 'VARS theta_i,phi_i,theta_s,phi_s,...' line");
    if (set.samples.empty()) return ctx.malformed("no data rows after the VARS line");
    if (header.num_points >= 0 && size_t(header.num_points) != set.samples.size())
        return ctx.malformed(header.num_points_line, str("NUM_POINTS says ", header.num_points, " but the file has ",
                                                         set.samples.size(), " rows (truncated?)"));
    set.metadata = astm_metadata(file, header, options, set.samples.size());
    return set;
}

// --- dispatch -----------------------------------------------------------------------------------

Result<SampleSet> read_measured(const std::filesystem::path& file) {
    const std::string name = file.filename().string();
    auto ends_with = [&](std::string_view suffix) {
        if (name.size() < suffix.size()) return false;
        return upper(std::string_view(name).substr(name.size() - suffix.size())) == upper(suffix);
    };
    // read_sample_set logs a dropped torn row itself.
    auto read_samples = [&]() -> Result<SampleSet> { return read_sample_set(file); };
    if (ends_with(".samples.csv")) return read_samples();
    const std::string ext = lower_extension(file);
    if (ext == "brdf") return read_cornell_brdf(file);
    if (ext == "alta" || ext == "dat") return read_alta(file);
    if (ext == "astm") return read_astm(file);

    // Unknown name: look at the first lines (64 KiB is plenty for any of the headers).
    auto head = read_file_bytes(file);
    if (!head) return head.error();
    const std::string_view h = std::string_view(*head).substr(0, 64 * 1024);
    if (h.substr(0, kSampleSetMagic.size()) == kSampleSetMagic) return read_samples();
    for (const Line& line : lines_of(h)) {
        const std::string_view t = trim(line.text);
        if (t.rfind("#DIM", 0) == 0) return read_alta(file);
        if (upper(t.substr(0, 5)) == "VARS ") return read_astm(file);
        if (t == "# num wls") return read_cornell_brdf(file);
        if (line.number > 200) break;
    }
    return unexpected(ErrorCode::Unsupported,
                      file.string() + ": not a recognised measured-BRDF file (.samples.csv, Cornell .brdf, "
                                      "ALTA .alta/.dat, ASTM .astm)");
}

}  // namespace brdfkit
