// brdfkit demo [--out DIR] [--quick] — the pipeline as far as it exists, end to end on real and
// synthetic data, with every result written to DIR and a report (report.json, summary.txt).
// Stages now: import a real measured car paint (Cornell, 31 bands) and reduce it to RGB;
// synthesise a MERL file from the colour-shifting analytic paint, resample it into a table,
// measure the table against the ground truth (relative error, ΔE00 at the multi-angle set),
// export it back to MERL; analyse and convert a real HDRI. Capture, fit and render join as
// their modules land.
#include "cli_util.h"
#include "describe.h"

#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/data_formats/sample_set.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

namespace brdfkit::cli {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180;

struct DemoOptions {
    std::string out = "demo-out";
    bool quick = false;
    std::string paint = "pearl-colorshift";
    std::string hdri = "syferfontein_18d_clear_1k.hdr";
};

class StageTimer {
  public:
    explicit StageTimer(nlohmann::json& timings) : timings_(timings) {}
    template <typename F>
    auto run(const std::string& name, F&& f) {
        std::fprintf(stderr, "demo: %s ...\n", name.c_str());
        const auto t0 = std::chrono::steady_clock::now();
        auto result = f();
        timings_[name] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return result;
    }

  private:
    nlohmann::json& timings_;
};

// Colour of π·f as a reflectance factor under D65 (the paint-QA convention: relative to a
// perfect white diffuser), in CIELAB.
Lab lab_of(const Rgb& f) {
    const Xyz xyz = linear_rec709_to_xyz({kPi * f.r, kPi * f.g, kPi * f.b});
    return xyz_to_lab(xyz, d65_white());
}

Rgb table_rgb(const BrdfTable& t, const SpecularCoordsd& c) {
    float v[3];
    t.eval(c, std::span<float>(v, 3));
    return {v[0], v[1], v[2]};
}

nlohmann::json stage_measured_import(const DemoOptions& o, const std::filesystem::path& data) {
    const std::filesystem::path src = data / "brdf" / "cornell_mystique.brdf";
    auto set = read_measured(src);
    if (!set) return {{"error", set.error().message}};
    const std::filesystem::path out = std::filesystem::path(o.out) / "mystique.samples.csv";
    const std::filesystem::path out_rgb = std::filesystem::path(o.out) / "mystique_rgb.samples.csv";
    if (auto w = write_sample_set(*set, out); !w) return {{"error", w.error().message}};
    auto rgb = reduce_bands(*set, BandReduction::Rgb);
    if (!rgb) return {{"error", rgb.error().message}};
    if (auto w = write_sample_set(*rgb, out_rgb); !w) return {{"error", w.error().message}};
    // Colour travel of the measured paint: hue at the smallest and largest aspecular angle
    // seen at 40° incidence.
    const Sample* near = nullptr;
    const Sample* far = nullptr;
    for (const Sample& s : rgb->samples) {
        if (std::abs(s.theta_i_deg - 40) > 0.5) continue;
        if (!near || s.vartheta_deg < near->vartheta_deg) near = &s;
        if (!far || s.vartheta_deg > far->vartheta_deg) far = &s;
    }
    nlohmann::json j = {{"source", src.filename().string()},
                        {"samples", set->samples.size()},
                        {"spectral_bands", set->bands.size()},
                        {"written", {out.filename().string(), out_rgb.filename().string()}}};
    if (near && far) {
        const Lab a = lab_of({near->f[0], near->f[1], near->f[2]}), b = lab_of({far->f[0], far->f[1], far->f[2]});
        j["hue_deg_near_specular"] = std::atan2(a.b, a.a) / kDeg;
        j["hue_deg_far_from_specular"] = std::atan2(b.b, b.a) / kDeg;
        j["aspecular_range_deg"] = {near->vartheta_deg, far->vartheta_deg};
    }
    return j;
}

nlohmann::json stage_merl_table(const DemoOptions& o, StageTimer& timer) {
    auto brdf_result = make_analytic_brdf(o.paint);
    if (!brdf_result) return {{"error", brdf_result.error().message}};
    const AnalyticBrdf& paint = **brdf_result;
    const BrdfFunction f = [&](const Vec3d& wi, const Vec3d& wo) { return paint.eval(wi, wo); };
    const std::filesystem::path dir(o.out);
    const MerlBrdf merl = timer.run("synthesise MERL", [&] { return merl_from_function(f, MerlPositions::Center); });
    if (auto w = write_merl(merl, dir / "paint.binary"); !w) return {{"error", w.error().message}};
    const std::string grid_name = o.quick ? "balanced" : "accurate";
    auto table = timer.run("MERL to table", [&] {
        return merl_to_table(merl, parse_table_grid(grid_name).value(), MerlPositions::Center, progress_bar());
    });
    if (!table) return {{"error", table.error().message}};
    if (auto w = write_brdf_table(*table, dir / "paint.bkt"); !w) return {{"error", w.error().message}};

    // Table against the analytic ground truth at random geometries within 80° of the normal.
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(0, 1);
    auto random_dir = [&] {
        const double z = 1 - u(rng) * (1 - std::cos(80 * kDeg));
        return spherical_direction(std::acos(z), 2 * kPi * u(rng));
    };
    std::vector<double> errors;
    const int n = o.quick ? 20000 : 100000;
    for (int k = 0; k < n; ++k) {
        const Vec3d wi = random_dir(), wo = random_dir();
        const Rgb t = paint.eval(wi, wo), a = table_rgb(*table, to_specular(wi, wo));
        for (auto [tv, av] : {std::pair{t.r, a.r}, {t.g, a.g}, {t.b, a.b}})
            errors.push_back(std::abs(av - tv) / std::max(tv, 1e-6));
    }
    std::sort(errors.begin(), errors.end());

    // ΔE00 at the multi-angle set, and the colour travel itself.
    nlohmann::json angles = nlohmann::json::array();
    std::string csv = "geometry,L_true,a_true,b_true,L_table,a_table,b_table,dE00\n";
    double max_de = 0;
    for (auto [inc, as] : {std::pair{45, -15}, {45, 15}, {45, 25}, {45, 45}, {45, 75}, {45, 110},
                           {15, -45}, {15, -15}, {15, 15}, {15, 45}, {15, 80}}) {
        const SpecularCoordsd c = aspecular_coords(inc * kDeg, as * kDeg);
        const DirectionPair<double> d = from_specular(c);
        const Lab t = lab_of(paint.eval(d.wi, d.wo)), a = lab_of(table_rgb(*table, c));
        const double de = ciede2000(t, a);
        max_de = std::max(max_de, de);
        const std::string name = std::to_string(inc) + "as" + std::to_string(as);
        angles.push_back({{"geometry", name}, {"dE00", de}, {"hue_deg", std::atan2(t.b, t.a) / kDeg}});
        char row[256];
        std::snprintf(row, sizeof row, "%s,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f\n", name.c_str(), t.l, t.a, t.b, a.l,
                      a.a, a.b, de);
        csv += row;
    }
    if (auto w = write_file_atomic(dir / "multiangle.csv", csv); !w) return {{"error", w.error().message}};

    auto back = timer.run("table to MERL", [&] { return table_to_merl(*table, MerlPositions::Center); });
    if (!back) return {{"error", back.error().message}};
    if (auto w = write_merl(*back, dir / "paint_from_table.binary"); !w) return {{"error", w.error().message}};

    return {{"paint", paint.to_string()},
            {"grid", table->grid().to_string()},
            {"table_vs_truth", {{"geometries", n},
                                {"median_relative_error", errors[errors.size() / 2]},
                                {"p95_relative_error", errors[errors.size() * 95 / 100]}}},
            {"multi_angle", angles},
            {"max_dE00_multi_angle", max_de},
            {"written", {"paint.binary", "paint.bkt", "multiangle.csv", "paint_from_table.binary"}}};
}

nlohmann::json stage_hdri(const DemoOptions& o, const std::filesystem::path& data) {
    const std::filesystem::path src = data / "hdri" / o.hdri;
    auto facts = describe_file(src);
    if (!facts) return {{"error", facts.error().message}};
    auto img = read_hdr_image(src);
    if (!img) return {{"error", img.error().message}};
    const std::filesystem::path exr = std::filesystem::path(o.out) / (std::filesystem::path(o.hdri).stem().string() + ".exr");
    ExrWriteOptions w;
    w.pixel_type = ExrPixelType::Half;
    if (auto r = write_exr(*img, exr, w); !r) return {{"error", r.error().message}};
    auto back = read_exr(exr);
    if (!back) return {{"error", back.error().message}};
    const LuminanceStats a = luminance_stats(*img), b = luminance_stats(*back);
    return {{"info", *facts},
            {"exr_round_trip", {{"file", exr.filename().string()},
                                {"pixel_type", back->source.pixel_type},
                                {"mean_luminance_relative_change", (b.mean - a.mean) / a.mean},
                                {"max_luminance_relative_change", (b.max - a.max) / a.max}}}};
}

int run_demo(const DemoOptions& o) {
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec) return fail(o.out + ": cannot create the output folder: " + ec.message());
    const std::filesystem::path data = shared_data_dir();
    if (!std::filesystem::is_directory(data / "hdri"))
        return fail(data.string() + ": shared reference data not found (set BRDFKIT_SHARED_DATA or run from the checkout)");
    nlohmann::json report = {{"tool", std::string("brdfkit ") + BRDFKIT_VERSION}, {"quick", o.quick}};
    nlohmann::json timings = nlohmann::json::object();
    StageTimer timer(timings);
    const auto t0 = std::chrono::steady_clock::now();
    report["measured_import"] = timer.run("import measured paint", [&] { return stage_measured_import(o, data); });
    report["analytic_paint_merl_table"] = stage_merl_table(o, timer);
    report["hdri"] = timer.run("HDRI info and EXR round trip", [&] { return stage_hdri(o, data); });
    timings["total"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report["timings_s"] = timings;
    bool ok = true;
    for (const char* stage : {"measured_import", "analytic_paint_merl_table", "hdri"})
        if (report[stage].contains("error")) {
            ok = false;
            std::fprintf(stderr, "brdfkit: error: demo stage %s: %s\n", stage,
                         report[stage]["error"].get<std::string>().c_str());
        }
    const std::filesystem::path dir(o.out);
    if (auto w = write_file_atomic(dir / "report.json", report.dump(2) + "\n"); !w) return fail(w.error());
    const std::string summary = render_text(report);
    if (auto w = write_file_atomic(dir / "summary.txt", summary); !w) return fail(w.error());
    std::fputs(summary.c_str(), stdout);
    std::printf("\nreport: %s\n", std::filesystem::absolute(dir / "report.json").string().c_str());
    return ok ? kExitOk : kExitRuntimeError;
}

}  // namespace

void add_demo_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<DemoOptions>();
    CLI::App* app = root.add_subcommand("demo", "Run the pipeline end to end and write the results to a folder");
    app->add_option("--out", o->out, "Output folder (default demo-out)");
    app->add_flag("--quick", o->quick, "Smaller tables and fewer test geometries");
    app->add_option("--paint", o->paint, "Analytic paint preset (default pearl-colorshift)");
    app->add_option("--hdri", o->hdri, "HDRI file name in ../shared/data/hdri (default syferfontein_18d_clear_1k.hdr)");
    commands.push_back({app, [o] { return run_demo(*o); }});
}

}  // namespace brdfkit::cli
