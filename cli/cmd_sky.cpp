// brdfkit sky --type N (--sun-elevation E --sun-azimuth A | --date YYYY-MM-DD --time HH:MM[:SS]
// --lat L --lon L [--utc-offset H]) [--zenith-luminance CD | --turbidity T] [--sun-illuminance LX]
// [--ground-albedo A] --width W --out FILE(.exr|.hdr) — a CIE standard general sky in absolute
// units (daylight/cie_sky.h), the sun placed by angles or by date, time and place
// (daylight/solar_position.h). Prints where the sun is and what the file holds. --report DIR|R.json
// analyses the sky it made as `brdfkit hdri analyze` would and writes that HDRI section, with
// the sky's true E_sun : E_sky beside what the analysis found.
#include "cli_util.h"
#include "report_sections.h"

#include <brdfkit/core/angles.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/hdri_analysis.h>
#include <brdfkit/daylight/solar_position.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

namespace brdfkit::cli {
namespace {

struct SkyCliOptions {
    int type = 0;
    std::optional<double> sun_elevation_deg, sun_azimuth_deg;
    std::string date, time;
    std::optional<double> lat, lon;
    double utc_offset = 0;
    std::optional<double> zenith_luminance, turbidity;
    std::optional<double> sun_illuminance;
    double ground_albedo = 0.2;
    double efficacy = kRadianceEfficacyLmPerW;
    int width = 0;
    std::string out;
    bool json = false;
    std::string report;
};

int usage(const std::string& message) { return usage_error("brdfkit sky", message); }

// The HDRI section for the sky just made: its analysis (the same as `hdri analyze` of the file),
// the overlay, and a note with how it was made and its true E_sun : E_sky.
Result<void> write_sky_report(const ReportTarget& target, const SkyCliOptions& o, const CieSkyOptions& sky,
                              const CieSkyImage& made, double true_ratio, nlohmann::json numbers) {
    HdriAnalysisOptions ao;
    ao.nits_scale = o.efficacy;  // the pixels are luminance / efficacy
    ao.day_of_year = sky.day_of_year;
    auto analysis = analyze_hdri(made.image, ao);
    if (!analysis) return unexpected(analysis.error().code, o.out + ": " + analysis.error().message);
    numbers["analysis"] = nlohmann::json::parse(analysis->to_json());
    const std::string name = std::filesystem::path(o.out).filename().string();
    HtmlReport report("brdfkit sky: " + name);
    if (!target.json_only) {
        report.set_subtitle(command_report_subtitle("sky --type " + std::to_string(o.type)));
        const std::string overlay = "sky_overlay.png";
        BRDFKIT_TRY(write_analysis_overlay(made.image, *analysis, target.file(overlay), std::min(2048, made.image.width)));
        const std::string note =
            "Generated: CIE type " + std::to_string(o.type) + " (" + cie_sky_description(o.type) + "), sun at " +
            format_number(sky.sun_elevation_rad / kRadPerDeg, 4) + "° elevation, " + format_number(sky.sun_azimuth_rad / kRadPerDeg, 4) +
            "° azimuth; zenith " + format_number(made.zenith_luminance_cd_m2, 4) + " cd/m². Its true E_sun : E_sky is " +
            format_number(true_ratio, 4) + (made.has_sun_disc ? "" : " (no sun disc)") + ", which the analysis should find.";
        write_hdri_section(report, {HdriReportEntry{name, std::move(*analysis), overlay, std::nullopt, note}});
    }
    return write_report(target, report, "sky_report.json", numbers);
}

// "2003-10-17" and "12:30" / "12:30:30.5"; false on anything else (the ranges are checked by
// solar_position, which names the field).
bool parse_date(const std::string& s, DateTime& t) {
    char tail = 0;
    return std::sscanf(s.c_str(), "%d-%d-%d%c", &t.year, &t.month, &t.day, &tail) == 3;
}
bool parse_time(const std::string& s, DateTime& t) {
    char tail = 0;
    t.second = 0;
    const auto colons = std::count(s.begin(), s.end(), ':');
    if (colons == 1) return std::sscanf(s.c_str(), "%d:%d%c", &t.hour, &t.minute, &tail) == 2;
    if (colons == 2) return std::sscanf(s.c_str(), "%d:%d:%lf%c", &t.hour, &t.minute, &t.second, &tail) == 3;
    return false;
}

// The usage error in how the sun is given, if any: by angles or by date, time and place, not
// both, and each way complete.
std::optional<std::string> sun_usage_error(const SkyCliOptions& o) {
    const bool by_angles = o.sun_elevation_deg || o.sun_azimuth_deg;
    const bool by_date = !o.date.empty() || !o.time.empty() || o.lat || o.lon;
    if (by_angles && by_date)
        return "give the sun either as --sun-elevation/--sun-azimuth or as --date/--time/--lat/--lon, not both";
    if (!by_angles && !by_date)
        return "the sun's position is missing: --sun-elevation E --sun-azimuth A, or --date --time --lat --lon";
    if (by_angles && !(o.sun_elevation_deg && o.sun_azimuth_deg)) return "--sun-elevation and --sun-azimuth go together";
    if (by_date && (o.date.empty() || o.time.empty() || !o.lat || !o.lon))
        return "--date, --time, --lat and --lon go together";
    return std::nullopt;
}

// The sky's options from the command line, the sun not placed yet.
CieSkyOptions sky_options(const SkyCliOptions& o) {
    CieSkyOptions sky;
    sky.type = o.type;
    sky.width = o.width;
    sky.ground_albedo = o.ground_albedo;
    sky.efficacy_lm_per_w = o.efficacy;
    sky.zenith_luminance_cd_m2 = o.zenith_luminance;
    if (o.turbidity) sky.turbidity = *o.turbidity;
    sky.sun_normal_illuminance_lux = o.sun_illuminance;
    return sky;
}

// Places the sun at the solar position of --date, --time, --lat and --lon (and sets the day of
// year). Returns kExitOk, or the exit code of the error it printed: a usage error for a date
// or time that is not one, a runtime error for a sun below the horizon.
int place_sun_by_date(const SkyCliOptions& o, CieSkyOptions& sky, std::optional<SolarPosition>& solar) {
    DateTime t;
    if (!parse_date(o.date, t)) return usage("--date '" + o.date + "' is not YYYY-MM-DD");
    if (!parse_time(o.time, t)) return usage("--time '" + o.time + "' is not HH:MM or HH:MM:SS");
    t.utc_offset_hours = o.utc_offset;
    SolarSite where;
    where.latitude_deg = *o.lat;
    where.longitude_deg = *o.lon;
    auto p = solar_position(t, where);
    if (!p) return usage(p.error().message);
    if (p->elevation_deg < 0)
        return fail(str("at ", t.to_string(), " the sun is below the horizon (elevation ", p->elevation_deg,
                        " deg, azimuth ", p->azimuth_deg, " deg): no daylight sky to make"));
    solar = *p;
    sky.sun_elevation_rad = p->elevation_deg * kRadPerDeg;
    sky.sun_azimuth_rad = p->azimuth_deg * kRadPerDeg;
    sky.day_of_year = day_of_year(t.year, t.month, t.day);
    return kExitOk;
}

Result<void> write_sky_image(const HdrImage& image, const std::string& out) {
    if (std::filesystem::path(out).extension() == ".exr") {
        ExrWriteOptions w;
        w.pixel_type = ExrPixelType::Float;  // the sun is far above half's 65504
        return write_exr(image, out, w);
    }
    return write_rgbe(image, out);
}

// E_sun : E_sky of the sky made (0 without sky light).
double sun_to_sky_ratio(const CieSkyImage& made) {
    return made.sky_horizontal_lux > 0 ? made.sun_horizontal_lux / made.sky_horizontal_lux : 0;
}

// The numbers of --json and sky_report.json.
nlohmann::json sky_numbers(const SkyCliOptions& o, const CieSkyImage& made, const std::optional<SolarPosition>& solar) {
    const HorizonAngles a = horizon_angles(made.sun_dir);
    const auto [u, v] = equirect_uv(made.sun_dir);
    nlohmann::json j{{"out", o.out},
                     {"type", o.type},
                     {"class", to_string(cie_sky_class(o.type))},
                     {"width", made.image.width},
                     {"height", made.image.height},
                     {"sun_elevation_deg", a.elevation_rad / kRadPerDeg},
                     {"sun_azimuth_deg", a.azimuth_rad / kRadPerDeg},
                     {"sun_pixel", {u * made.image.width, v * made.image.height}},
                     {"zenith_luminance_cd_m2", made.zenith_luminance_cd_m2},
                     {"sun_disc", made.has_sun_disc},
                     {"sun_luminance_cd_m2", made.sun_luminance_cd_m2},
                     {"sun_normal_lux", made.sun_normal_lux},
                     {"sun_horizontal_lux", made.sun_horizontal_lux},
                     {"sky_horizontal_lux", made.sky_horizontal_lux},
                     {"sun_to_sky_ratio", sun_to_sky_ratio(made)},
                     {"ground_luminance_cd_m2", made.ground_luminance_cd_m2},
                     {"min_luminance_cd_m2", made.min_luminance_cd_m2},
                     {"max_luminance_cd_m2", made.max_luminance_cd_m2},
                     {"dynamic_range", made.dynamic_range},
                     {"efficacy_lm_per_w", o.efficacy}};
    if (solar) {
        j["solar_position"] = {{"algorithm", "Meeus ch. 25 (NOAA), SPA refraction; ~0.01 deg"},
                               {"elevation_deg", solar->elevation_deg},
                               {"azimuth_deg", solar->azimuth_deg},
                               {"declination_deg", solar->declination_deg},
                               {"equation_of_time_min", solar->equation_of_time_min}};
    }
    return j;
}

void print_sky_text(const SkyCliOptions& o, const CieSkyImage& made, const std::optional<SolarPosition>& solar) {
    const HorizonAngles a = horizon_angles(made.sun_dir);
    const auto [u, v] = equirect_uv(made.sun_dir);
    std::printf("wrote %s: %dx%d, CIE type %d (%s; %s)\n", o.out.c_str(), made.image.width, made.image.height,
                o.type, to_string(cie_sky_class(o.type)), cie_sky_description(o.type));
    if (solar)
        std::printf("solar position (Meeus/NOAA, ~0.01 deg): %s\n", solar->to_string().c_str());
    std::printf("sun: elevation %.4f deg, azimuth %.4f deg from north clockwise; image pixel (%.1f, %.1f)\n",
                a.elevation_rad / kRadPerDeg, a.azimuth_rad / kRadPerDeg, u * made.image.width, v * made.image.height);
    std::printf("zenith luminance: %.6g cd/m2\n", made.zenith_luminance_cd_m2);
    if (made.has_sun_disc)
        std::printf("sun disc: 0.53 deg, %.6g cd/m2; E_sun %.6g lx normal, %.6g lx horizontal\n",
                    made.sun_luminance_cd_m2, made.sun_normal_lux, made.sun_horizontal_lux);
    else
        std::printf("sun disc: none (type %d shows no sun)\n", o.type);
    std::printf("E_sky: %.6g lx horizontal; E_sun : E_sky = %.4g\n", made.sky_horizontal_lux, sun_to_sky_ratio(made));
    std::printf("ground: albedo %.3g, %.6g cd/m2\n", o.ground_albedo, made.ground_luminance_cd_m2);
    std::printf("luminance: min %.6g, max %.6g cd/m2; dynamic range %.6g (values below 1 cd/m2 count as 1)\n",
                made.min_luminance_cd_m2, made.max_luminance_cd_m2, made.dynamic_range);
    std::printf("pixels: luminance / %.6g lm/W (R = G = B)\n", o.efficacy);
}

int run_sky(const SkyCliOptions& o) {
    if (auto bad = sun_usage_error(o)) return usage(*bad);
    const std::string ext = std::filesystem::path(o.out).extension().string();
    if (ext != ".exr" && ext != ".hdr") return usage("--out must end in .exr or .hdr, not '" + o.out + "'");
    auto report_target = open_report_target(o.report);  // made (and checked) before the work
    if (!report_target) return fail(report_target.error());

    CieSkyOptions sky = sky_options(o);
    std::optional<SolarPosition> solar;
    if (o.sun_elevation_deg) {
        sky.sun_elevation_rad = *o.sun_elevation_deg * kRadPerDeg;
        sky.sun_azimuth_rad = *o.sun_azimuth_deg * kRadPerDeg;
    } else if (const int placed = place_sun_by_date(o, sky, solar); placed != kExitOk) {
        return placed;
    }
    auto made = make_cie_sky(sky);
    // Every make_cie_sky error is a value the user typed: a usage error.
    if (!made) return usage(made.error().message);
    if (auto w = write_sky_image(made->image, o.out); !w) return fail(w.error());

    const nlohmann::json j = sky_numbers(o, *made, solar);
    if (*report_target)
        if (auto w = write_sky_report(**report_target, o, sky, *made, sun_to_sky_ratio(*made), j); !w)
            return fail(w.error());
    if (o.json) {
        std::printf("%s\n", j.dump(2).c_str());
        if (*report_target) std::fprintf(stderr, "wrote %s\n", (*report_target)->main_file().c_str());
        return kExitOk;
    }
    print_sky_text(o, *made, solar);
    if (*report_target) std::printf("wrote %s\n", (*report_target)->main_file().c_str());
    return kExitOk;
}

}  // namespace

void add_sky_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<SkyCliOptions>();
    CLI::App* app = root.add_subcommand("sky", "Write a CIE standard general sky (ISO 15469) as an HDRI in absolute units");
    app->add_option("--type", o->type, "CIE sky type 1-15 (1-5 overcast, 6-10 partly cloudy, 11-15 clear)")
        ->required()
        ->check(CLI::Range(1, 15));
    app->add_option("--sun-elevation", o->sun_elevation_deg, "Sun elevation above the horizon, degrees [0, 90]");
    app->add_option("--sun-azimuth", o->sun_azimuth_deg, "Sun azimuth, degrees from north, clockwise (east 90)");
    app->add_option("--date", o->date, "Date YYYY-MM-DD (with --time, --lat, --lon)");
    app->add_option("--time", o->time, "Local time HH:MM[:SS] (zone given by --utc-offset)");
    app->add_option("--lat", o->lat, "Latitude, degrees north")->check(CLI::Range(-90.0, 90.0));
    app->add_option("--lon", o->lon, "Longitude, degrees east (west negative)")->check(CLI::Range(-180.0, 180.0));
    app->add_option("--utc-offset", o->utc_offset, "Zone offset from UTC in hours (default 0: --time is UTC)");
    auto* zl = app->add_option("--zenith-luminance", o->zenith_luminance, "Zenith luminance, cd/m2");
    auto* tb = app->add_option("--turbidity", o->turbidity,
                               "Turbidity of the clear-sky zenith luminance formula (default 2.45)");
    zl->excludes(tb);
    app->add_option("--sun-illuminance", o->sun_illuminance,
                    "Direct-NORMAL illuminance of the sun, lux (default: IES daylight model for the type's class)");
    app->add_option("--ground-albedo", o->ground_albedo, "Lambertian ground albedo below the horizon (default 0.2)")
        ->check(CLI::Range(0.0, 1.0));
    app->add_option("--efficacy", o->efficacy, "Luminous efficacy for the pixels, lm/W (default 179, Radiance's)");
    app->add_option("--width", o->width, "Image width (even); height = width / 2")->required();
    app->add_option("--out", o->out, "Output file, .exr (float) or .hdr (RGBE)")->required();
    app->add_flag("--json", o->json, "Print JSON instead of text");
    app->add_option("--report", o->report,
                    "Also analyse the sky and write its HDRI report: a folder DIR (DIR/index.html with the overlay, "
                    "DIR/sky_report.json) or R.json");
    commands.push_back({app, [o] { return run_sky(*o); }});
}

}  // namespace brdfkit::cli
