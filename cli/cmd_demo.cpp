// brdfkit demo [--out DIR] [--quick] [--json] — a simulated lab session end to end, through the library
// APIs: plan → capture of the colour-shifting paint on the simulated gonio and camera → fit →
// HDRI analysis of a real HDRI (../shared/data/hdri) and of a generated CIE clear sky whose sun
// was clipped the way a camera clips it (the source paper's case: E_sun : E_sky about 1:5) →
// sun extraction and correction → renders of the fitted paint on the car-like body, on the
// shadow catcher, in front of a backplate — lit by the map whose sun needed the correction, so
// "extracted" and "corrected" differ — and of the analytic ground truth the same way with a
// difference image. Everything goes to DIR with the report DIR/index.html (report/html_report.h:
// one static file, images beside it, no network) and DIR/report.json (the numbers for scripts).
// Budget on the 2-core machine: ≤ 5 min, --quick ≤ 1 min (docs/report.md has the measurements).
#include "cli_util.h"
#include "demo_run.h"
#include "report_sections.h"

#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/acquisition/sim_instruments.h>
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/hdri_analysis.h>
#include <brdfkit/daylight/sun_correction.h>
#include <brdfkit/daylight/sun_extraction.h>
#include <brdfkit/fitting/fit.h>
#include <brdfkit/report/html_report.h>

#include <chrono>
#include <cstdio>
#include <optional>

namespace brdfkit::cli {
namespace {

// E_sun : E_sky the generated sky's clipped sun is left with: the source paper's second case
// (its first is 1:1); the IES clear-day target at the demo's 35° sun is 3.9, so the correction
// has to raise the sun about twentyfold.
constexpr double kClippedSunRatio = 0.2;

DemoSizes sizes_for(bool quick) {
    if (quick) return {8, 10, 6, "fast", 512, 320, 180, 16, 64, 4};
    return {12, 16, 10, "balanced", 1024, 640, 360, 64, 128, 6};
}

// The paper's case, generated: a type-12 clear sky at the IES clear-day levels (so its true
// E_sun : E_sky is the model's) whose every channel is then clipped at one saturation level, as
// a camera's shortest exposure clips the sun, chosen so that the sun the extraction finds is
// left with `ratio` of the sky's horizontal illuminance (sun_correction.h).
struct ClippedSky {
    CieSkyImage sky;             // unclipped
    HdrImage clipped;
    double saturation_cd_m2 = 0; // the clipping level × the efficacy
    double true_ratio = 0;       // E_sun : E_sky of the unclipped sky
    double clipped_ratio = 0;    // what the extraction finds in the clipped one
};

Result<ClippedSky> make_clipped_sky(int width, double ratio) {
    CieSkyOptions o;
    o.type = 12;  // CIE standard clear sky, low luminance turbidity
    o.sun_elevation_rad = 35 * kRadPerDeg;
    o.sun_azimuth_rad = 200 * kRadPerDeg;
    o.width = width;
    o.ies_levels = true;
    auto sky = make_cie_sky(o);
    if (!sky) return sky.error();
    ClippedSky c{std::move(*sky), {}, 0, 0, 0};
    c.true_ratio = c.sky.sky_horizontal_lux > 0 ? c.sky.sun_horizontal_lux / c.sky.sky_horizontal_lux : 0;
    auto level = saturation_level_for_ratio(c.sky.image, ratio);
    if (!level) return level.error();
    c.clipped = saturate_channels(c.sky.image, *level);
    c.saturation_cd_m2 = double(*level) * o.efficacy_lm_per_w;
    auto x = extract_bright_sources(c.clipped);
    if (!x) return x.error();
    c.clipped_ratio = extracted_sun_ratio(*x);
    return c;
}

// One map's analysis (with its extraction), its overlay DIR/<overlay> and its sun corrected.
Result<AnalysedMap> analyse_map(const HdrImage& image, const std::string& name, const std::string& overlay,
                                const std::filesystem::path& dir, int day_of_year) {
    AnalysedMap out;
    HdriAnalysisOptions ao;
    ao.day_of_year = day_of_year;
    ao.view = ViewSpec{};  // a 60° × 45° background at 2000 × 1500
    auto a = analyze_hdri(image, ao, &out.extraction);
    if (!a) return unexpected(a.error().code, name + ": " + a.error().message);
    BRDFKIT_TRY(write_analysis_overlay(image, *a, dir / overlay, 1024));
    out.corrected = out.extraction;
    std::optional<SkyClass> sky_class;
    if (a->sky) sky_class = a->sky->sky_class;
    SunCorrectionOptions co;
    co.day_of_year = day_of_year;
    auto c = correct_sun(out.corrected, sky_class, co);
    if (!c) return unexpected(c.error().code, name + ": " + c.error().message);
    out.entry = {name, std::move(*a), overlay, *c, ""};
    return out;
}

constexpr const char* kPlanFile = "plan.csv";
constexpr const char* kSessionFolder = "capture-session";

// The report's opening: what is measured on what, and where the backplate comes from.
void write_introduction(DemoRun& run) {
    const DemoOptions& o = run.options;
    HtmlReport& report = run.report;
    report.section("What this is");
    report.paragraph("A measurement of the analytic colour-shifting paint '" + o.paint +
                     "' on the simulated gonioreflectometer and camera (their drivers run against device simulators over "
                     "the in-process USB transport), fitted into a tabulated BRDF, checked against the ground truth, and "
                     "rendered on a car-like body standing on a shadow catcher in front of a backplate. A real HDRI and a "
                     "generated clear sky whose sun was clipped like a camera clips it are analysed; the renders use the one "
                     "whose sun needed correcting, with the HDRI alone, the sun extracted, and the sun corrected. Every number "
                     "here is recomputed on each run.");
    report.paragraph("Backplate: no photographed backplate exists in the shared data, so the backplate is made by "
                     "reprojecting the HDRI itself at the render camera (reproject_equirect). A real shoot would use a "
                     "photo from the HDRI's position, aligned with `brdfkit backplate`.");
    report.preformatted(std::string("brdfkit demo") + (o.quick ? " --quick" : "") + " --out " + run.dir.filename().string());
}

// ---- plan ------------------------------------------------------------------------------------

// The simulated bench that measures the paint, and the plan made on its kinematics.
struct DemoBench {
    std::unique_ptr<SimInstruments> instruments;
    std::string material;  // the bench's ground truth: analytic:NAME
    MeasurementPlan plan;
};

// Makes the bench and the plan, and writes DIR/plan.csv.
Result<DemoBench> plan_stage(DemoRun& run) {
    SimInstrumentOptions so;
    so.seed = run.options.seed;
    so.material = "analytic:" + run.options.paint;
    so.cooled_sensor = true;
    auto sim = SimInstruments::create(so);
    if (!sim) return sim.error();
    const GonioKinematics kinematics((*sim)->options().gonio.kinematics);
    const PlanMotion motion = plan_motion_from((*sim)->options().gonio);
    PlanOptions po;
    po.kind = PlanKind::Uniform;
    po.n_sigma = run.sizes.n_sigma, po.n_vartheta = run.sizes.n_vartheta, po.n_phi = run.sizes.n_phi;
    auto plan = run.timer.run("plan", [&] { return make_plan(po, kinematics, motion); });
    if (!plan) return plan.error();
    BRDFKIT_TRY(write_plan(*plan, run.dir / kPlanFile));
    return DemoBench{std::move(*sim), so.material, std::move(*plan)};
}

// ---- capture ---------------------------------------------------------------------------------

struct DemoCapture {
    CaptureSummary summary;
    SampleSet samples;  // the journal as read back
};

// Runs the plan on the bench into DIR/capture-session; the capture section and its numbers.
Result<DemoCapture> capture_stage(DemoRun& run, DemoBench& bench) {
    // The session folder must be new; a previous demo's session (recognised by its
    // session.json) is replaced, anything else is left alone and reported.
    const std::filesystem::path session = run.dir / kSessionFolder;
    std::error_code ec;
    if (std::filesystem::exists(session / kSessionFileName, ec)) std::filesystem::remove_all(session, ec);
    CaptureOptions co;
    co.session = session;
    co.progress = progress_bar(ProgressClock::Simulated);
    co.extra_metadata = {{"device", "sim"}, {"seed", run.options.seed}, {"sim_material", bench.material}, {"demo", true}};
    CaptureSummary summary;
    auto captured =
        run.timer.run("capture (simulated bench)", [&] { return run_capture(*bench.instruments, bench.plan, co, &summary); });
    if (!captured) return captured.error();
    auto samples = read_sample_set(captured->journal);
    if (!samples) return samples.error();
    write_capture_section(run.report, bench.plan, &*captured, *samples, bench.instruments->describe());
    run.json["capture"] = capture_numbers(bench.plan, &*captured, *samples);
    return DemoCapture{std::move(*captured), std::move(*samples)};
}

// ---- fit -------------------------------------------------------------------------------------

nlohmann::json fit_summary_numbers(const FitReport& r) {
    return {{"preset", r.preset},
            {"grid", r.grid},
            {"samples", r.samples},
            {"heldout_log_rmse_all", r.heldout_log_rmse_all},
            {"prior_heldout_log_rmse_all", r.prior_heldout_log_rmse_all},
            {"noise_floor_log_rmse_all", r.noise_floor_log_rmse_all},
            {"multi_angle_max_delta_e00", r.multi_angle_max_delta_e00},
            {"seconds", r.seconds_total}};
}

// Fits the captured samples (the truth known, so the report compares against it) and writes
// DIR/paint.bkt; the fit section and its numbers.
Result<FitResult> fit_stage(DemoRun& run, const SampleSet& samples, const AnalyticBrdf& truth) {
    auto fo = fit_options_for_preset(run.sizes.preset);
    if (!fo) return fo.error();
    fo->bands = FitBands::Input;  // the journal is already r, g, b
    fo->ground_truth = &truth;
    fo->seed = run.options.seed;
    fo->threads = 2;
    fo->provenance = {{"input_file", "capture.samples.csv"}, {"command", "brdfkit demo"}, {"version", BRDFKIT_VERSION}};
    auto fit = run.timer.run("fit (" + run.sizes.preset + ")", [&] { return fit_brdf(samples, *fo); });
    if (!fit) return fit.error();
    BRDFKIT_TRY(write_brdf_table(fit->table, run.dir / kDemoTableFile));
    write_fit_section(run.report, samples, *fit, &truth);
    run.json["fit_summary"] = fit_summary_numbers(fit->report);
    run.json["fit"] = fit->report.to_json();
    return fit;
}

// ---- HDRI analysis ---------------------------------------------------------------------------

struct RealHdri {
    std::optional<HdrImage> image;   // as read
    std::optional<AnalysedMap> map;  // when the analysis succeeded
};

// The real HDRI of the shared data, analysed. Missing or failing, it is a stage error, not the
// end of the demo: the renders then use the generated sky.
RealHdri real_hdri_stage(DemoRun& run) {
    const std::string& name = run.options.hdri;
    RealHdri real;
    auto img = read_hdr_image(shared_data_dir() / "hdri" / name);
    if (!img) {
        const std::string msg = "The real HDRI is missing, so it was not analysed and the renders use the generated sky: " +
                                img.error().message + " (the shared reference data belong in ../shared/data beside the "
                                "checkout, or set BRDFKIT_SHARED_DATA).";
        std::fprintf(stderr, "brdfkit: warning: %s\n", msg.c_str());
        run.report.warning(msg);
        run.errors.push_back("hdri: " + img.error().message);
        return real;
    }
    real.image = std::move(*img);
    auto m = run.timer.run("HDRI analysis (" + name + ")",
                           [&] { return analyse_map(*real.image, name, "hdri_overlay.png", run.dir, 172); });
    if (!m) {
        run.errors.push_back("hdri analysis: " + m.error().message);
        return real;
    }
    m->entry.note = "Real HDRI from the shared data (" + name + "; sources in ../shared/data/hdri/SOURCES.md).";
    real.map = std::move(*m);
    return real;
}

// ---- CIE sky ---------------------------------------------------------------------------------

struct SkyMap {
    ClippedSky sky;
    std::optional<AnalysedMap> map;  // when the analysis succeeded
};

// The generated clear sky with its sun clipped (failing to make it ends the demo), analysed
// like the real map (failing, a stage error).
Result<SkyMap> sky_stage(DemoRun& run) {
    auto sky = run.timer.run("CIE clear sky (generate, clip the sun)",
                             [&] { return make_clipped_sky(run.sizes.sky_width, kClippedSunRatio); });
    if (!sky) return sky.error();
    SkyMap out{std::move(*sky), std::nullopt};
    auto m = run.timer.run("HDRI analysis (CIE sky)", [&] {
        return analyse_map(out.sky.clipped, "CIE clear sky (type 12, generated, sun clipped)", "cie_sky_overlay.png",
                           run.dir, 172);
    });
    if (!m) {
        run.errors.push_back("CIE sky analysis: " + m.error().message);
        return out;
    }
    const ClippedSky& c = out.sky;
    m->entry.note = "Generated: " + c.sky.to_string() + ", at the IES clear-day levels, so its true E_sun : E_sky is " +
                    format_number(c.true_ratio, 3) + ". Then every channel was clipped at " +
                    format_number(c.saturation_cd_m2, 3) + " cd/m², as a camera's shortest exposure clips the sun "
                    "(the source paper's case), which leaves the sun " + format_number(c.clipped_ratio, 3) +
                    " of the sky's illuminance. The analysis should call it fit only after a sun correction, and "
                    "the correction should bring back the true ratio.";
    out.map = std::move(*m);
    return out;
}

nlohmann::json hdri_numbers(const HdriReportEntry& e) {
    const double factor = e.correction ? e.correction->factor : 1.0;
    return {{"name", e.name},
            {"dynamic_range", e.analysis.dynamic_range},
            {"required_dynamic_range", e.analysis.required_dynamic_range},
            {"found_ratio", e.analysis.found_ratio},
            {"target_ratio", e.analysis.model.ratio},
            {"factor", factor},
            {"after_ratio", e.analysis.found_ratio * factor},
            {"correction_applied", e.correction && e.correction->applied},
            {"fit_for_sunlight", e.analysis.fit_for_sunlight},
            {"fit_after_correction", e.analysis.fit_after_correction},
            {"verdict", e.analysis.verdict}};
}

// The HDRI section of the maps analysed (the real one first) and their numbers, the generated
// sky's with how it was made. Returns the maps' entries.
std::vector<HdriReportEntry> write_hdri_stage(DemoRun& run, const RealHdri& real, const SkyMap& sky) {
    std::vector<HdriReportEntry> entries;
    if (real.map) entries.push_back(real.map->entry);
    if (sky.map) entries.push_back(sky.map->entry);
    write_hdri_section(run.report, entries);
    run.json["hdri"] = nlohmann::json::array();
    for (const HdriReportEntry& e : entries) run.json["hdri"].push_back(hdri_numbers(e));
    if (sky.map) {
        nlohmann::json& j = run.json["hdri"].back();
        j["generated"] = {{"true_ratio", sky.sky.true_ratio}, {"clipped_ratio", sky.sky.clipped_ratio},
                          {"saturation_cd_m2", sky.sky.saturation_cd_m2}, {"asked_ratio", kClippedSunRatio}};
    }
    return entries;
}

// ---- renders ---------------------------------------------------------------------------------

// Light the renders with a map whose sun needed the correction, so that "extracted" and
// "corrected" show what it changes: the real HDRI if its sun was raised, else the clipped
// CIE sky (whose sun always is); the real HDRI when the sky stage failed.
DemoLight choose_light(const RealHdri& real, const SkyMap& sky) {
    const bool real_corrected = real.map && real.map->entry.correction && real.map->entry.correction->applied;
    const bool use_sky = sky.map && !real_corrected;
    DemoLight light;
    light.map = use_sky ? &*sky.map : real.map ? &*real.map : nullptr;
    light.image = use_sky ? &sky.sky.clipped : real.map ? &*real.image : nullptr;
    light.generated_sky = use_sky;
    light.real_analysed = real.map.has_value();
    return light;
}

// ---- the report ------------------------------------------------------------------------------

// The timings section and report.json's last numbers; then DIR/index.html and DIR/report.json.
Result<void> write_demo_report(DemoRun& run, double total_s) {
    run.report.section("Timings");
    run.report.paragraph("Wall-clock time of every stage on this machine; the whole demo took " + format_number(total_s, 3) +
                         " s.");
    run.report.timings(run.timer.stages);
    for (const std::string& e : run.errors) run.report.warning("Stage failed: " + e);
    run.json["timings_s"] = nlohmann::json::object();
    for (const StageTiming& t : run.timer.stages) run.json["timings_s"][t.stage] = t.seconds;
    run.json["timings_s"]["total"] = total_s;
    run.json["quick"] = run.options.quick;
    run.json["errors"] = run.errors;
    return write_report(ReportTarget{run.dir, false}, run.report, "report.json", run.json);
}

// What the run made, for the closing summary.
struct DemoOutcome {
    const MeasurementPlan& plan;
    const DemoCapture& capture;
    const FitReport& fit;
    const std::vector<HdriReportEntry>& hdri;
    const std::vector<RenderReportImage>& images;
    double total_s = 0;
};

std::string index_html(const DemoRun& run) { return std::filesystem::absolute(run.dir / "index.html").string(); }

void print_stage_errors(const DemoRun& run) {
    for (const std::string& e : run.errors) std::fprintf(stderr, "brdfkit: error: demo stage %s\n", e.c_str());
}

void print_text_summary(const DemoRun& run, const DemoOutcome& d) {
    const FitReport& fr = d.fit;
    std::printf("capture: %zu positions (%zu unreachable), %zu samples, motor %.0f s, simulated %.0f s\n",
                d.plan.positions.size(), d.plan.unreachable.size(), d.capture.samples.samples.size(), d.plan.motor_time_s,
                d.capture.summary.duration_s);
    std::printf("fit %s: held-out log-RMSE %.4f (noise floor %.4f), max dE00 %.2f at the multi-angle geometries\n",
                fr.preset.c_str(), fr.heldout_log_rmse_all, fr.noise_floor_log_rmse_all, fr.multi_angle_max_delta_e00);
    for (const HdriReportEntry& e : d.hdri) {
        std::printf("hdri %s: %s\n", e.name.c_str(), e.analysis.verdict.c_str());
        if (e.correction && e.correction->applied)
            std::printf("  sun corrected %.2fx: E_sun:E_sky %.3g -> %.3g (target %.3g)\n", e.correction->factor,
                        e.correction->found_ratio, e.correction->found_ratio * e.correction->factor,
                        e.correction->target_ratio);
    }
    std::printf("renders: %zu images\n", d.images.size());
    std::string stages;
    for (const StageTiming& t : run.timer.stages)
        stages += (stages.empty() ? "" : ", ") + t.stage + " " + format_number(t.seconds, 2) + " s";
    std::printf("time: %.1f s in all (%s)\n", d.total_s, stages.c_str());
    print_stage_errors(run);
    std::printf("report: %s\n", index_html(run).c_str());
}

// `--json`: the same facts as the text, and every file written (paths as DIR/...).
void print_json_summary(const DemoRun& run, const DemoOutcome& d) {
    auto path = [&](const std::string& name) { return (run.dir / name).string(); };
    nlohmann::json hdri = nlohmann::json::array();
    std::vector<std::string> overlays, renders;
    for (const HdriReportEntry& e : d.hdri) {
        nlohmann::json h = {{"name", e.name}, {"verdict", e.analysis.verdict}, {"fit_for_sunlight", e.analysis.fit_for_sunlight},
                            {"correction_applied", e.correction && e.correction->applied}};
        if (e.correction)
            h["correction"] = {{"factor", e.correction->factor}, {"found_ratio", e.correction->found_ratio},
                               {"after_ratio", e.correction->found_ratio * e.correction->factor},
                               {"target_ratio", e.correction->target_ratio}};
        hdri.push_back(h);
        if (!e.overlay_png.empty()) overlays.push_back(path(e.overlay_png));
    }
    for (const RenderReportImage& i : d.images) renders.push_back(path(i.file));
    nlohmann::json stages = nlohmann::json::array();
    for (const StageTiming& t : run.timer.stages) stages.push_back({{"stage", t.stage}, {"seconds", t.seconds}});
    const FitReport& fr = d.fit;
    const nlohmann::json j = {
        {"out", run.dir.string()},
        {"report", index_html(run)},
        {"files", {{"plan", path(kPlanFile)}, {"session", path(kSessionFolder)}, {"journal", d.capture.summary.journal.string()},
                   {"table", path(kDemoTableFile)}, {"overlays", overlays}, {"renders", renders},
                   {"report_html", path("index.html")}, {"report_json", path("report.json")}}},
        {"capture", {{"positions", d.plan.positions.size()}, {"unreachable", d.plan.unreachable.size()},
                     {"samples", d.capture.samples.samples.size()}, {"motor_time_s", d.plan.motor_time_s},
                     {"simulated_s", d.capture.summary.duration_s}}},
        {"fit", {{"preset", fr.preset}, {"heldout_log_rmse_all", fr.heldout_log_rmse_all},
                 {"noise_floor_log_rmse_all", fr.noise_floor_log_rmse_all},
                 {"multi_angle_max_delta_e00", fr.multi_angle_max_delta_e00}}},
        {"hdri", hdri},
        {"renders", d.images.size()},
        {"seconds", d.total_s},
        {"stages", stages},
        {"errors", run.errors}};
    print_stage_errors(run);
    std::printf("%s\n", j.dump(2).c_str());
}

int run_demo(const DemoOptions& o) {
    const auto t_start = std::chrono::steady_clock::now();
    DemoRun run(o, sizes_for(o.quick));
    if (auto p = prepare_report_folder(run.dir); !p) return fail(p.error());
    run.report.set_subtitle(std::string("brdfkit ") + BRDFKIT_VERSION + (o.quick ? ", --quick" : "") + ", " +
                            report_time_utc());
    auto paint = make_analytic_brdf(o.paint);
    if (!paint) return fail(paint.error());
    const std::shared_ptr<const AnalyticBrdf> truth(std::move(*paint));
    write_introduction(run);

    auto bench = plan_stage(run);
    if (!bench) return fail(bench.error());
    auto captured = capture_stage(run, *bench);
    if (!captured) return fail(captured.error());
    auto fit = fit_stage(run, captured->samples, *truth);
    if (!fit) return fail(fit.error());
    const RealHdri real = real_hdri_stage(run);
    auto sky = sky_stage(run);
    if (!sky) return fail(sky.error());
    const std::vector<HdriReportEntry> entries = write_hdri_stage(run, real, *sky);
    auto images = render_stage(run, choose_light(real, *sky), fit->table, truth);
    if (!images) return fail(images.error());

    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    if (auto w = write_demo_report(run, total); !w) return fail(w.error());
    const DemoOutcome outcome{bench->plan, *captured, fit->report, entries, *images, total};
    if (o.json)
        print_json_summary(run, outcome);
    else
        print_text_summary(run, outcome);
    return run.errors.empty() ? kExitOk : kExitRuntimeError;
}

}  // namespace

void add_demo_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<DemoOptions>();
    CLI::App* app = root.add_subcommand("demo", "A simulated lab session end to end, with an HTML report");
    app->add_option("--out", o->out, "Output folder (default demo-out); the report is OUT/index.html");
    app->add_flag("--quick", o->quick, "Smaller plan, fast fit preset, small renders (seconds instead of half a minute)");
    app->add_option("--paint", o->paint, "Analytic paint preset to measure (default pearl-colorshift)")
        ->check(CLI::IsMember(analytic_brdf_names()));
    app->add_option("--hdri", o->hdri, "HDRI file name in ../shared/data/hdri (default syferfontein_18d_clear_1k.hdr)");
    app->add_option("--seed", o->seed, "Seed of the simulated bench, the held-out split and the renders (default 1)");
    app->add_flag("--json", o->json,
                  "Print the summary as JSON instead of text: out, report, files {plan, session, journal, table, "
                  "overlays, renders, report_html, report_json}, capture {positions, unreachable, samples, motor_time_s, "
                  "simulated_s}, fit {preset, heldout_log_rmse_all, noise_floor_log_rmse_all, multi_angle_max_delta_e00}, "
                  "hdri [{name, verdict, fit_for_sunlight, correction_applied, correction}], renders, seconds, stages, "
                  "errors");
    commands.push_back({app, [o] { return run_demo(*o); }});
}

}  // namespace brdfkit::cli
