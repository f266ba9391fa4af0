// brdfkit eval FILE --geometries IN.csv [--out OUT.csv [--json]] — evaluate any BRDF (table,
// MERL, analytic:NAME) at listed geometries. IN.csv: a header row with columns theta_i, phi_i,
// theta_o, phi_o (degrees, sample frame, normal +z; other columns are carried through), plain
// comma-separated values without quoting. OUT adds sigma, vartheta, phi (degrees) and one column
// per band (1/sr); geometries below the horizon get f = 0.
#include "cli_util.h"

#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/text.h>
#include <brdfkit/data_formats/file_io.h>

#include <nlohmann/json.hpp>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace brdfkit::cli {
namespace {

// The fields of one IN.csv line. Owned strings: the header row outlives the getline buffer.
// Only spaces are trimmed, plus the '\r' a CRLF file leaves at the end of a line (hence '\r'
// only on the right); a tab stays part of its field, so "\t45" is reported as not a number.
std::vector<std::string> split_csv_line(std::string_view line) {
    std::vector<std::string> fields;
    for (std::string_view f : split(line, ','))
        fields.emplace_back(trim_left(trim_right(f, " \r"), " "));
    return fields;
}

std::string format_double(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
}

struct EvalOptions {
    std::string brdf, geometries, out, merl_positions = "center";
    bool json = false;
};

int run_eval(const EvalOptions& o) {
    auto source = open_brdf_source(o.brdf, parse_merl_positions(o.merl_positions).value());
    if (!source) return fail(source.error());
    auto text = read_file_bytes(o.geometries, uint64_t(1) << 30);
    if (!text) return fail(text.error());
    std::istringstream in(*text);
    std::string line;
    if (!std::getline(in, line)) return fail(o.geometries + ": empty file, expected a header row");
    const std::vector<std::string> header = split_csv_line(line);
    int col[4] = {-1, -1, -1, -1};
    const char* names[4] = {"theta_i", "phi_i", "theta_o", "phi_o"};
    for (int k = 0; k < 4; ++k) {
        for (size_t c = 0; c < header.size(); ++c)
            if (header[c] == names[k]) col[k] = int(c);
        if (col[k] < 0)
            return fail(o.geometries + ": header row has no column '" + names[k] +
                        "' (needs theta_i,phi_i,theta_o,phi_o in degrees)");
    }
    const std::vector<std::string> bands = (*source)->band_names();
    std::string out = line;
    while (!out.empty() && out.back() == '\r') out.pop_back();
    out += ",sigma,vartheta,phi";
    for (const std::string& b : bands) out += "," + b;
    out += "\n";
    std::vector<double> f(bands.size());
    int64_t line_no = 1, rows = 0;
    while (std::getline(in, line)) {
        ++line_no;
        if (line.empty() || line == "\r") continue;
        const std::vector<std::string> fields = split_csv_line(line);
        if (fields.size() != header.size())
            return fail(o.geometries + " line " + std::to_string(line_no) + ": " + std::to_string(fields.size()) +
                        " fields, the header has " + std::to_string(header.size()));
        double deg[4];
        for (int k = 0; k < 4; ++k) {
            const std::string& s = fields[size_t(col[k])];
            auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), deg[k]);
            if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(deg[k]))
                return fail(o.geometries + " line " + std::to_string(line_no) + ": column " + names[k] + ": '" +
                            s + "' is not a finite number");
        }
        if (deg[0] < 0 || deg[0] > 90 || deg[2] < 0 || deg[2] > 90)
            return fail(o.geometries + " line " + std::to_string(line_no) +
                        ": theta_i and theta_o must lie in [0, 90] degrees");
        const Vec3d wi = spherical_direction(deg[0] * kRadPerDeg, deg[1] * kRadPerDeg);
        const Vec3d wo = spherical_direction(deg[2] * kRadPerDeg, deg[3] * kRadPerDeg);
        const SpecularCoordsd c = to_specular(wi, wo);
        if (wi.z > 0 && wo.z > 0) {
            (*source)->eval(wi, wo, f);
        } else {
            std::fill(f.begin(), f.end(), 0.0);
        }
        // Angles are reported to 1e-9° (far below any goniometer's resolution), so the round
        // trip through radians does not print 45,0,45,180 as ϑ = 4.96e-15°; φ is undefined at
        // ϑ = 0 and then reported as 0, as to_specular() does for the exact mirror direction.
        auto snap = [](double angle_deg) { return std::round(angle_deg * 1e9) / 1e9 + 0.0; };
        const double vartheta_deg = snap(c.vartheta / kRadPerDeg);
        const double phi_deg = vartheta_deg == 0 ? 0.0 : snap(c.phi / kRadPerDeg);
        std::string row = line;
        while (!row.empty() && row.back() == '\r') row.pop_back();
        row += "," + format_double(snap(c.sigma / kRadPerDeg)) + "," + format_double(vartheta_deg) + "," +
               format_double(phi_deg);
        for (double v : f) row += "," + format_double(v);
        out += row + "\n";
        ++rows;
    }
    if (o.out.empty()) {
        std::fputs(out.c_str(), stdout);
        return kExitOk;
    }
    if (auto w = write_file_atomic(o.out, out); !w) return fail(w.error());
    if (o.json) {
        const nlohmann::json j = {{"brdf", o.brdf},   {"source", (*source)->describe()}, {"geometries_file", o.geometries},
                                  {"out", o.out},     {"geometries", rows},             {"bands", bands}};
        std::printf("%s\n", j.dump(2).c_str());
        return kExitOk;
    }
    std::fprintf(stderr, "wrote %s: %lld geometries, bands %zu (%s)\n", o.out.c_str(), static_cast<long long>(rows),
                 bands.size(), (*source)->describe().c_str());
    return kExitOk;
}

}  // namespace

void add_eval_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<EvalOptions>();
    CLI::App* app = root.add_subcommand("eval", "Evaluate a BRDF (table, MERL or analytic:NAME) at given geometries");
    app->add_option("brdf", o->brdf, "A .bkt table, a MERL .binary file, or analytic:NAME")->required();
    app->add_option("--geometries", o->geometries, "CSV with theta_i,phi_i,theta_o,phi_o in degrees")->required();
    auto* out = app->add_option("--out", o->out, "Output CSV (default: standard output)");
    app->add_option("--merl-positions", o->merl_positions, "MERL bin positions: center (default) or edge")
        ->check(CLI::IsMember({"center", "edge"}));
    app->add_flag("--json", o->json,
                  "With --out: print JSON on standard output: brdf, source, geometries_file, out, geometries (rows "
                  "written) and bands")
        ->needs(out);
    commands.push_back({app, [o] { return run_eval(*o); }});
}

}  // namespace brdfkit::cli
