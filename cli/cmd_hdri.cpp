// brdfkit hdri analyze FILE [--nits-scale K] [--view-fov 60x45 --view-res 2000x1500] [--json]
//                           [--overlay OUT.png] [--report DIR|R.json] [extraction options]
// brdfkit hdri extract FILE --out-hdri CLIPPED.exr --out-lights LIGHTS.json [--sun-ratio SPEC]
//                           [--json] [--report DIR|R.json] [extraction options]
// Analyses an equirect HDRI for sunlight simulation (daylight/hdri_analysis.h), or extracts its
// sun and bright sources as directional lights with the sun corrected against the daylight model
// (daylight/sun_extraction.h, sun_correction.h). docs/daylight.md explains the numbers. --report
// writes the HDRI section of the lab report for the map (report_sections.h), its overlay PNG
// beside DIR/index.html, and the numbers as DIR/hdri_report.json.
#include "cli_util.h"
#include "report_sections.h"

#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/daylight/hdri_analysis.h>
#include <brdfkit/daylight/sun_correction.h>
#include <brdfkit/daylight/sun_extraction.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>

namespace brdfkit::cli {
namespace {

struct HdriCliOptions {
    std::string file;
    double nits_scale = kRadianceEfficacyLmPerW;
    int day_of_year = 172;
    ExtractionOptions extraction;
    bool json = false;
    std::string report;  // --report DIR|R.json (both subcommands)
    // analyze
    std::string view_fov, view_res, overlay;
    int overlay_width = 2048;
    // extract
    std::string out_hdri, out_lights, sun_ratio = "model";
};

// "AxB" with two positive numbers.
bool parse_pair(const std::string& s, double& a, double& b) {
    const size_t x = s.find_first_of("xX");
    if (x == std::string::npos) return false;
    try {
        size_t n1 = 0, n2 = 0;
        a = std::stod(s.substr(0, x), &n1);
        b = std::stod(s.substr(x + 1), &n2);
        return n1 == x && n2 == s.size() - x - 1 && a > 0 && b > 0;
    } catch (const std::exception&) {
        return false;
    }
}

// "AxB" with 0 < A <= max_a and 0 < B <= max_b, whole numbers when `whole` (the view
// check_resolution accepts): `what` names the form in the help, `limits` the ranges too.
CLI::Validator pair_validator(const char* what, const char* limits, double max_a, double max_b, bool whole) {
    return CLI::Validator(
        [=](std::string& s) -> std::string {
            double a = 0, b = 0;
            const bool ok = parse_pair(s, a, b) && a <= max_a && b <= max_b &&
                            (!whole || (a == std::floor(a) && b == std::floor(b)));
            return ok ? std::string() : std::string("expected ") + limits + ", got '" + s + "'";
        },
        what);
}

void add_common(CLI::App* app, HdriCliOptions& o) {
    app->add_option("file", o.file, "Equirect HDRI (.hdr or .exr, docs/equirect.md)")->required();
    app->add_option("--nits-scale", o.nits_scale,
                    "cd/m² per stored unit of Rec.709 Y (default 179: pixels read as W/(sr·m²))")
        ->check(CLI::Range(1e-12, 1e12));
    app->add_option("--day", o.day_of_year, "Day of year for the daylight model (default 172)")->check(CLI::Range(1, 366));
    app->add_option("--peak-factor", o.extraction.peak_factor,
                    "Coefficient 1: a source's brightest pixel exceeds this × its segment's mean (default 20)")
        ->check(CLI::Range(1.000001, 1e12));
    app->add_option("--max-radius", o.extraction.max_radius_deg,
                    "Coefficient 2: source pixels lie within this many degrees of the brightest (default 3)")
        ->check(CLI::Range(0.01, 45.0));
    app->add_option("--member-factor", o.extraction.member_factor,
                    "Coefficient 3: source pixels exceed this × the segment's (and the local) sky level (default 3)")
        ->check(CLI::Range(1e-6, 1e12));
    app->add_option("--min-energy", o.extraction.min_energy_fraction,
                    "Energy floor: a source carries at least this fraction of the map's Σ L dω (default 2e-4)")
        ->check(CLI::Range(0.0, 0.999999));
    app->add_flag("--json", o.json, "Print the result as JSON");
    app->add_option("--report", o.report,
                    "Also write the HDRI report: a folder DIR (DIR/index.html with the overlay beside it, "
                    "DIR/hdri_report.json) or R.json");
}

// The HDRI section of this one map: the overlay (written beside index.html), the analysis
// tables and plots, and for extract the correction's numbers.
Result<void> write_hdri_report(const ReportTarget& target, const HdriCliOptions& o, const std::string& command,
                               const HdrImage& image, const HdriAnalysis& analysis,
                               const std::optional<SunCorrectionReport>& correction, const nlohmann::json& numbers) {
    const std::string name = std::filesystem::path(o.file).filename().string();
    HtmlReport report("brdfkit hdri " + command + ": " + name);
    if (!target.json_only) {
        report.set_subtitle(command_report_subtitle("hdri " + command + " " + name));
        const std::string overlay = "hdri_overlay.png";
        BRDFKIT_TRY(write_analysis_overlay(image, analysis, target.file(overlay), o.overlay_width));
        std::string note = "Luminance scale " + format_number(o.nits_scale, 4) + " cd/m² per stored unit of Y; extraction " +
                           o.extraction.to_string() + "; day of year " + std::to_string(o.day_of_year) + ".";
        if (correction) note += " Sun correction: " + correction->ratio_spec + ".";
        write_hdri_section(report, {HdriReportEntry{name, analysis, overlay, correction, note}});
    }
    return write_report(target, report, "hdri_report.json", numbers);
}

HdriAnalysisOptions analysis_options(const HdriCliOptions& o) {
    HdriAnalysisOptions ao;
    ao.nits_scale = o.nits_scale;
    ao.day_of_year = o.day_of_year;
    ao.extraction = o.extraction;
    return ao;
}

int run_analyze(const HdriCliOptions& o) {
    auto report_target = open_report_target(o.report);  // made (and checked) before the work
    if (!report_target) return fail(report_target.error());
    auto img = read_hdr_image(o.file);
    if (!img) return fail(img.error());
    HdriAnalysisOptions ao = analysis_options(o);
    if (!o.view_fov.empty() || !o.view_res.empty()) {
        ViewSpec v;
        double w = 0, h = 0;
        if (!o.view_fov.empty()) parse_pair(o.view_fov, v.fov_h_deg, v.fov_v_deg);
        if (!o.view_res.empty() && parse_pair(o.view_res, w, h)) {
            v.width = int(w);
            v.height = int(h);
        }
        ao.view = v;
    }
    auto a = analyze_hdri(*img, ao);
    if (!a) return fail(o.file + ": " + a.error().message);
    if (!o.overlay.empty())
        if (auto w = write_analysis_overlay(*img, *a, o.overlay, o.overlay_width); !w) return fail(w.error());
    nlohmann::json j = nlohmann::json::parse(a->to_json());
    j["file"] = std::filesystem::path(o.file).filename().string();
    if (*report_target)
        if (auto w = write_hdri_report(**report_target, o, "analyze", *img, *a, std::nullopt, j); !w) return fail(w.error());
    if (!o.overlay.empty()) j["overlay"] = o.overlay;
    if (o.json) {
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("%s: %s", std::filesystem::path(o.file).filename().string().c_str(), a->to_text().c_str());
        if (!o.overlay.empty()) std::printf("wrote %s\n", o.overlay.c_str());
    }
    if (*report_target) std::fprintf(o.json ? stderr : stdout, "wrote %s\n", (*report_target)->main_file().c_str());
    return kExitOk;
}

int run_extract(const HdriCliOptions& o) {
    const SunRatioSpec spec = parse_sun_ratio(o.sun_ratio).value();  // checked while parsing
    auto report_target = open_report_target(o.report);  // made (and checked) before the work
    if (!report_target) return fail(report_target.error());
    auto img = read_hdr_image(o.file);
    if (!img) return fail(img.error());
    HdriAnalysisOptions ao = analysis_options(o);
    // Only the model needs the sky's class.
    ao.classify = spec.mode == SunRatioMode::Model;
    ExtractionResult x;
    auto a = analyze_hdri(*img, ao, &x);
    if (!a) return fail(o.file + ": " + a.error().message);
    SunCorrectionOptions co;
    co.ratio = spec;
    co.day_of_year = o.day_of_year;
    std::optional<SkyClass> cls;
    if (a->sky) cls = a->sky->sky_class;
    auto r = correct_sun(x, cls, co);
    if (!r) return fail(r.error());
    if (auto w = write_hdr_image(x.clipped, o.out_hdri); !w) return fail(w.error());
    nlohmann::json extra{{"source_file", std::filesystem::path(o.file).filename().string()},
                         {"nits_scale", o.nits_scale},
                         {"units", "irradiance in the HDRI's units × sr (W/m² for pixels in W/(sr·m²)); "
                                   "lux = irradiance_y × nits_scale"},
                         {"extraction", o.extraction.to_string()},
                         {"sun_correction", nlohmann::json::parse(r->to_json())}};
    if (a->sky) extra["sky"] = {{"best_type", a->sky->best_type}, {"class", to_string(a->sky->sky_class)}};
    if (auto w = write_lights_json(x.sources, o.out_lights, extra.dump()); !w) return fail(w.error());
    nlohmann::json j = extra;
    j["lights"] = nlohmann::json::array();
    for (const BrightSource& s : x.sources) j["lights"].push_back(nlohmann::json::parse(light_json(s)));
    j["sources_below_floor"] = x.candidates_below_floor;
    j["seconds"] = a->seconds;
    if (*report_target) {
        nlohmann::json numbers = j;
        numbers["analysis"] = nlohmann::json::parse(a->to_json());
        if (auto w = write_hdri_report(**report_target, o, "extract", *img, *a, *r, numbers); !w) return fail(w.error());
    }
    if (o.json) {
        j["out_hdri"] = o.out_hdri;
        j["out_lights"] = o.out_lights;
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("%s: %zu source%s extracted (%d candidate regions below the energy floor)\n",
                    std::filesystem::path(o.file).filename().string().c_str(), x.sources.size(),
                    x.sources.size() == 1 ? "" : "s", x.candidates_below_floor);
        for (size_t i = 0; i < x.sources.size(); ++i)
            std::printf("  #%zu: %s\n", i, x.sources[i].to_string().c_str());
        std::printf("%s\n", r->to_string().c_str());
        std::printf("wrote %s and %s\n", o.out_hdri.c_str(), o.out_lights.c_str());
    }
    if (*report_target) std::fprintf(o.json ? stderr : stdout, "wrote %s\n", (*report_target)->main_file().c_str());
    return kExitOk;
}

}  // namespace

void add_hdri_command(CLI::App& root, CommandList& commands) {
    CLI::App* hdri = root.add_subcommand("hdri", "Analyse an HDRI, or extract its sun and bright sources as lights");
    hdri->require_subcommand(1);

    auto a = std::make_shared<HdriCliOptions>();
    CLI::App* analyze = hdri->add_subcommand("analyze", "Dynamic range, sun, E_sun:E_sky vs the daylight model, sky class, "
                                                        "resolution for a view, and a verdict");
    add_common(analyze, *a);
    auto* fov = analyze->add_option("--view-fov", a->view_fov, "Background view field of view, degrees (e.g. 60x45)")
                    ->check(pair_validator("HxV degrees", "HxV degrees with H in (0, 360] and V in (0, 180]", 360, 180, false));
    auto* res = analyze->add_option("--view-res", a->view_res, "Background view resolution (e.g. 2000x1500)")
                    ->check(pair_validator("WxH pixels", "WxH whole pixels, each in [1, 1000000]", 1e6, 1e6, true));
    fov->needs(res);
    res->needs(fov);
    analyze->add_option("--overlay", a->overlay, "Write the HDRI with segments and sources drawn (PNG)");
    analyze->add_option("--overlay-width", a->overlay_width, "Overlay width limit in pixels (default 2048, 0 = full)")
        ->check(CLI::Range(0, 65536));
    commands.push_back({analyze, [a] { return run_analyze(*a); }});

    auto e = std::make_shared<HdriCliOptions>();
    CLI::App* extract = hdri->add_subcommand("extract", "Extract the sun and bright sources as directional lights, "
                                                        "clip them in the HDRI, correct the sun");
    add_common(extract, *e);
    extract->add_option("--out-hdri", e->out_hdri, "The clipped HDRI to write (.exr or .hdr)")->required();
    extract->add_option("--out-lights", e->out_lights, "The lights to write (JSON)")->required();
    extract->add_option("--sun-ratio", e->sun_ratio,
                        "Sun correction: model (default), fixed:K, measured:DNI,DHI, or none")
        ->check(checked_by([](const std::string& text) { return parse_sun_ratio(text); }));
    commands.push_back({extract, [e] { return run_extract(*e); }});
}

}  // namespace brdfkit::cli
