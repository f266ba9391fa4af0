// brdfkit demo [--out DIR] [--quick] — a simulated lab session end to end, through the library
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
#include "report_sections.h"

#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/instruments.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/color.h>
#include <brdfkit/data_formats/brdf_source.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/ldr_image.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/daylight/backplate_alignment.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/hdri_analysis.h>
#include <brdfkit/daylight/sun_correction.h>
#include <brdfkit/daylight/sun_extraction.h>
#include <brdfkit/fitting/fit.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/material.h>
#include <brdfkit/render/mesh.h>
#include <brdfkit/render/render_output.h>
#include <brdfkit/render/render_scene.h>
#include <brdfkit/report/html_report.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>

namespace brdfkit::cli {
namespace {

// E_sun : E_sky the generated sky's clipped sun is left with: the source paper's second case
// (its first is 1:1); the IES clear-day target at the demo's 35° sun is 3.9, so the correction
// has to raise the sun about twentyfold.
constexpr double kClippedSunRatio = 0.2;

struct DemoOptions {
    std::string out = "demo-out";
    bool quick = false;
    std::string paint = "pearl-colorshift";
    std::string hdri = "syferfontein_18d_clear_1k.hdr";
    uint64_t seed = 1;
};

// Sizes of each stage: --quick keeps the whole run under a minute on two loaded cores.
struct DemoSizes {
    int n_sigma, n_vartheta, n_phi;  // uniform plan
    std::string preset;              // fit
    int sky_width;                   // generated CIE sky, px
    int render_width, render_height, spp, mesh_resolution, max_depth;
};

DemoSizes sizes_for(bool quick) {
    if (quick) return {8, 10, 6, "fast", 512, 320, 180, 16, 64, 4};
    return {12, 16, 10, "balanced", 1024, 640, 360, 64, 128, 6};
}

class StageTimer {
  public:
    template <typename F>
    auto run(const std::string& name, F&& f) {
        std::fprintf(stderr, "demo: %s ...\n", name.c_str());
        const auto t0 = std::chrono::steady_clock::now();
        auto result = f();
        stages.push_back({name, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()});
        return result;
    }
    std::vector<StageTiming> stages;
};

// A stage failure: the report still gets written with what worked, and the demo exits 1.
struct DemoState {
    std::vector<std::string> errors;
    nlohmann::json json = nlohmann::json::object();
    bool check(const Result<void>& r, const std::string& stage) {
        if (r) return true;
        errors.push_back(stage + ": " + r.error().message);
        return false;
    }
};

// The render camera: `distance` m from the car's centre, 1.5 m above the ground, looking at the
// car from the side opposite the sun (the sun behind and 40° to the left of the camera, so the
// lit side faces the viewer and the shadow falls beside the car), `hfov_deg` wide.
struct DemoCamera {
    CameraOrientation orientation;
    Vec3d position;
    double hfov_deg = 40;
};

DemoCamera demo_camera(double sun_azimuth_deg) {
    const double yaw = (sun_azimuth_deg + 180 + 40) * kRadPerDeg;
    const Vec3d target{0, 0, 0.6};
    DemoCamera c;
    c.position = Vec3d{0, 0, 1.5} - Vec3d{std::cos(yaw), std::sin(yaw), 0} * 10.0;
    const Vec3d f = normalize(target - c.position);
    c.orientation = CameraOrientation::from_yaw_pitch_roll(std::atan2(f.y, f.x) / kRadPerDeg, std::asin(f.z) / kRadPerDeg, 0);
    return c;
}

struct Lighting {
    std::string name;
    HdrImage map;                          // the environment (original or clipped)
    std::vector<BrightSource> sources;     // extracted lights (none for "HDRI only")
};

struct RenderSetup {
    const HdrImage* original = nullptr;  // for the backplate
    DemoCamera camera;
    DemoSizes sizes;
    uint64_t seed = 1;
};

struct PaintRender {
    RenderResult result;
    nlohmann::json catcher;  // catcher_numbers()
};

Result<PaintRender> render_paint(const RenderSetup& s, const Lighting& light, std::shared_ptr<const Material> material) {
    auto scene = RenderScene::create();
    if (!scene) return scene.error();
    const int m = scene->add_material(std::move(material));
    BRDFKIT_TRY(scene->add_mesh(make_car_body({4.4, 1.8, 1.4}, s.sizes.mesh_resolution), m));
    auto env = Environment::from_image(light.map, 0, 1);
    if (!env) return env.error();
    scene->set_environment(std::move(*env));
    for (const BrightSource& b : light.sources) scene->add_light(DirectionalLight(b.direction, b.irradiance, b.angular_radius_rad));
    scene->set_shadow_catcher(ShadowCatcher{0, 40});
    // No photographed backplate exists in ../shared/data: the plate is the HDRI itself seen
    // through the render camera (reproject_equirect), which is what a plate shot from the
    // HDRI's position with this lens would show, minus the photo's own resolution.
    const int w = s.sizes.render_width, h = s.sizes.render_height;
    const ViewCamera view{s.camera.orientation, s.camera.hfov_deg, w, h};
    BackplateLayer plate;
    plate.image = reproject_equirect(*s.original, view);
    plate.camera = view;
    plate.scale = 1;
    const double vfov = 2 * std::atan(std::tan(0.5 * s.camera.hfov_deg * kRadPerDeg) * h / w);
    const CameraOrientation& o = s.camera.orientation;
    scene->set_camera(PinholeCamera(s.camera.position, s.camera.position + o.forward, o.up, vfov, w, h));
    scene->set_backplate(std::move(plate));
    BRDFKIT_TRY(scene->commit());
    RenderOptions ro;
    ro.spp = s.sizes.spp;
    ro.max_depth = s.sizes.max_depth;
    ro.seed = s.seed;
    ro.threads = 0;
    auto r = render(*scene, ro);
    if (!r) return r.error();
    nlohmann::json catcher = catcher_numbers(*scene, *r);
    return PaintRender{std::move(*r), std::move(catcher)};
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

// The HDRI stage of one map: analysis (with its extraction), overlay, correction.
struct AnalysedMap {
    HdriReportEntry entry;
    ExtractionResult extraction;  // as found (uncorrected)
    ExtractionResult corrected;
};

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

HdrImage abs_difference(const HdrImage& a, const HdrImage& b) {
    HdrImage d = a;
    for (size_t i = 0; i < d.pixels.size(); ++i) d.pixels[i] = std::abs(a.pixels[i] - b.pixels[i]);
    return d;
}

int run_demo(const DemoOptions& o) {
    const auto t_start = std::chrono::steady_clock::now();
    const DemoSizes sz = sizes_for(o.quick);
    const std::filesystem::path dir(o.out);
    if (auto p = prepare_report_folder(dir); !p) return fail(p.error());
    std::error_code ec;
    DemoState st;
    StageTimer timer;
    HtmlReport report("brdfkit demo: a simulated lab session");
    report.set_subtitle(std::string("brdfkit ") + BRDFKIT_VERSION + (o.quick ? ", --quick" : "") + ", " + report_time_utc());

    auto paint = make_analytic_brdf(o.paint);
    if (!paint) return fail(paint.error());
    const std::shared_ptr<const AnalyticBrdf> truth(std::move(*paint));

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
    report.preformatted(std::string("brdfkit demo") + (o.quick ? " --quick" : "") + " --out " + dir.filename().string());

    // ---- plan and capture ------------------------------------------------------------------
    SimInstrumentOptions so;
    so.seed = o.seed;
    so.material = "analytic:" + o.paint;
    so.cooled_sensor = true;
    auto sim = SimInstruments::create(so);
    if (!sim) return fail(sim.error());
    const GonioKinematics kinematics((*sim)->options().gonio.kinematics);
    const PlanMotion motion = plan_motion_from((*sim)->options().gonio);
    PlanOptions po;
    po.kind = PlanKind::Uniform;
    po.n_sigma = sz.n_sigma, po.n_vartheta = sz.n_vartheta, po.n_phi = sz.n_phi;
    auto plan = timer.run("plan", [&] { return make_plan(po, kinematics, motion); });
    if (!plan) return fail(plan.error());
    if (auto w = write_plan(*plan, dir / "plan.csv"); !w) return fail(w.error());

    // The session folder must be new; a previous demo's session (recognised by its
    // session.json) is replaced, anything else is left alone and reported.
    const std::filesystem::path session = dir / "capture-session";
    if (std::filesystem::exists(session / kSessionFileName, ec)) std::filesystem::remove_all(session, ec);
    CaptureOptions co;
    co.session = session;
    co.progress = progress_bar();
    co.extra_metadata = {{"device", "sim"}, {"seed", o.seed}, {"sim_material", so.material}, {"demo", true}};
    CaptureSummary summary;
    auto captured = timer.run("capture (simulated bench)", [&] { return run_capture(**sim, *plan, co, &summary); });
    if (!captured) return fail(captured.error());
    auto samples = read_sample_set(captured->journal);
    if (!samples) return fail(samples.error());
    write_capture_section(report, *plan, &*captured, *samples, (*sim)->describe());
    st.json["capture"] = capture_numbers(*plan, &*captured, *samples);

    // ---- fit -------------------------------------------------------------------------------
    auto fo = fit_options_for_preset(sz.preset);
    if (!fo) return fail(fo.error());
    fo->bands = FitBands::Input;  // the journal is already r, g, b
    fo->ground_truth = truth.get();
    fo->seed = o.seed;
    fo->threads = 2;
    fo->provenance = {{"input_file", "capture.samples.csv"}, {"command", "brdfkit demo"}, {"version", BRDFKIT_VERSION}};
    auto fit = timer.run("fit (" + sz.preset + ")", [&] { return fit_brdf(*samples, *fo); });
    if (!fit) return fail(fit.error());
    const std::filesystem::path table_file = dir / "paint.bkt";
    if (auto w = write_brdf_table(fit->table, table_file); !w) return fail(w.error());
    write_fit_section(report, *samples, *fit, truth.get());
    const FitReport& fr0 = fit->report;
    st.json["fit_summary"] = {{"preset", fr0.preset}, {"grid", fr0.grid}, {"samples", fr0.samples},
                              {"heldout_log_rmse_all", fr0.heldout_log_rmse_all},
                              {"prior_heldout_log_rmse_all", fr0.prior_heldout_log_rmse_all},
                              {"noise_floor_log_rmse_all", fr0.noise_floor_log_rmse_all},
                              {"multi_angle_max_delta_e00", fr0.multi_angle_max_delta_e00},
                              {"seconds", fr0.seconds_total}};
    st.json["fit"] = fr0.to_json();

    // ---- HDRI analysis -----------------------------------------------------------------------
    std::vector<HdriReportEntry> entries;
    const std::filesystem::path hdri_file = shared_data_dir() / "hdri" / o.hdri;
    std::optional<HdrImage> hdri;
    std::optional<AnalysedMap> real_map;
    auto img = read_hdr_image(hdri_file);
    if (!img) {
        const std::string msg = "The real HDRI is missing, so it was not analysed and the renders use the generated sky: " +
                                img.error().message + " (the shared reference data belong in ../shared/data beside the "
                                "checkout, or set BRDFKIT_SHARED_DATA).";
        std::fprintf(stderr, "brdfkit: warning: %s\n", msg.c_str());
        report.warning(msg);
        st.errors.push_back("hdri: " + img.error().message);
    } else {
        hdri = std::move(*img);
        auto m = timer.run("HDRI analysis (" + o.hdri + ")", [&] { return analyse_map(*hdri, o.hdri, "hdri_overlay.png", dir, 172); });
        if (!m) {
            st.errors.push_back("hdri analysis: " + m.error().message);
        } else {
            m->entry.note = "Real HDRI from the shared data (" + o.hdri + "; sources in ../shared/data/hdri/SOURCES.md).";
            entries.push_back(m->entry);
            real_map = std::move(*m);
        }
    }
    auto sky = timer.run("CIE clear sky (generate, clip the sun)", [&] { return make_clipped_sky(sz.sky_width, kClippedSunRatio); });
    if (!sky) return fail(sky.error());
    std::optional<AnalysedMap> sky_map;
    {
        auto m = timer.run("HDRI analysis (CIE sky)", [&] {
            return analyse_map(sky->clipped, "CIE clear sky (type 12, generated, sun clipped)", "cie_sky_overlay.png", dir, 172);
        });
        if (!m) {
            st.errors.push_back("CIE sky analysis: " + m.error().message);
        } else {
            m->entry.note = "Generated: " + sky->sky.to_string() + ", at the IES clear-day levels, so its true E_sun : E_sky is " +
                            format_number(sky->true_ratio, 3) + ". Then every channel was clipped at " +
                            format_number(sky->saturation_cd_m2, 3) + " cd/m², as a camera's shortest exposure clips the sun "
                            "(the source paper's case), which leaves the sun " + format_number(sky->clipped_ratio, 3) +
                            " of the sky's illuminance. The analysis should call it fit only after a sun correction, and "
                            "the correction should bring back the true ratio.";
            entries.push_back(m->entry);
            sky_map = std::move(*m);
        }
    }
    write_hdri_section(report, entries);
    st.json["hdri"] = nlohmann::json::array();
    for (const HdriReportEntry& e : entries) {
        const double factor = e.correction ? e.correction->factor : 1.0;
        st.json["hdri"].push_back({{"name", e.name}, {"dynamic_range", e.analysis.dynamic_range},
                                   {"required_dynamic_range", e.analysis.required_dynamic_range},
                                   {"found_ratio", e.analysis.found_ratio}, {"target_ratio", e.analysis.model.ratio},
                                   {"factor", factor}, {"after_ratio", e.analysis.found_ratio * factor},
                                   {"correction_applied", e.correction && e.correction->applied},
                                   {"fit_for_sunlight", e.analysis.fit_for_sunlight},
                                   {"fit_after_correction", e.analysis.fit_after_correction}, {"verdict", e.analysis.verdict}});
    }
    if (sky_map) {
        nlohmann::json& j = st.json["hdri"].back();
        j["generated"] = {{"true_ratio", sky->true_ratio}, {"clipped_ratio", sky->clipped_ratio},
                          {"saturation_cd_m2", sky->saturation_cd_m2}, {"asked_ratio", kClippedSunRatio}};
    }

    // ---- renders -----------------------------------------------------------------------------
    // Light the renders with a map whose sun needed the correction, so that "extracted" and
    // "corrected" show what it changes: the real HDRI if its sun was raised, else the clipped
    // CIE sky (whose sun always is); the real HDRI when the sky stage failed.
    const bool real_corrected = real_map && real_map->entry.correction && real_map->entry.correction->applied;
    const bool use_sky = sky_map && !real_corrected;
    const AnalysedMap* lit = use_sky ? &*sky_map : real_map ? &*real_map : nullptr;
    const HdrImage* lit_image = use_sky ? &sky->clipped : real_map ? &*hdri : nullptr;
    std::vector<RenderReportImage> images;
    ReportTable rstats{"Render statistics and the shadow catcher",
                       {"render", "size [px]", "samples per pixel", "time [s]", "rays [million]",
                        "sky-only fraction E_sky/(E_sky+E_sun) [–]", "umbra median shadow factor [–]"},
                       {}};
    std::vector<std::string> notes;
    if (!lit) {
        report.section("Renders");
        report.warning("No analysed map to light the scene with: renders skipped.");
    } else {
        auto source = open_brdf_source(table_file.string());
        if (!source) return fail(source.error());
        auto table_material = make_table_material(std::shared_ptr<const BrdfSource>(std::move(*source)), fit->table);
        if (!table_material) return fail(table_material.error());
        const std::shared_ptr<const Material> fitted(std::move(*table_material));
        const std::shared_ptr<const Material> analytic(make_analytic_material(truth));
        RenderSetup rs{lit_image, demo_camera(lit->entry.analysis.has_sun ? lit->entry.analysis.sun_azimuth_deg : 0), sz,
                       o.seed};
        const Lighting only{"HDRI only", *lit_image, {}};
        const Lighting extracted{"extracted", lit->extraction.clipped, lit->extraction.sources};
        const Lighting corrected{"corrected", lit->corrected.clipped, lit->corrected.sources};
        // One exposure for every render: the backplate's median luminance at mid-grey (0.18).
        const HdrImage plate = reproject_equirect(*lit_image, ViewCamera{rs.camera.orientation, rs.camera.hfov_deg,
                                                                          sz.render_width, sz.render_height});
        const double median = luminance_stats(plate).median;
        ToneMapOptions tm;
        tm.exposure_ev = median > 0 ? std::log2(0.18 / median) : 0;
        struct Job {
            std::string file, caption;
            const Lighting* light;
            std::shared_ptr<const Material> material;
        };
        const std::string map_name = lit->entry.name;
        const std::vector<Job> jobs = {
            {"render_hdri_only.png", "Fitted paint lit by the HDRI alone (" + map_name + ", the sun left in the map).", &only,
             fitted},
            {"render_extracted.png", "Fitted paint: the sun extracted as a directional light, the map clipped (energy kept).",
             &extracted, fitted},
            {"render_corrected.png", "Fitted paint: the extracted sun scaled to the daylight model's E_sun : E_sky.",
             &corrected, fitted},
            {"render_truth.png", "Ground truth: the analytic paint, same scene and lighting as the corrected render.",
             &corrected, analytic},
        };
        std::vector<HdrImage> out_images;
        for (const Job& j : jobs) {
            auto r = timer.run("render " + j.file, [&] { return render_paint(rs, *j.light, j.material); });
            if (!r) {
                st.errors.push_back(j.file + ": " + r.error().message);
                break;
            }
            const RenderResult& rr = r->result;
            if (!st.check(write_tonemapped_png(rr.image, tm, dir / j.file), j.file)) break;
            images.push_back({j.file, j.caption});
            rstats.rows.push_back({j.file, std::to_string(rr.image.width) + " × " + std::to_string(rr.image.height),
                                   rr.stats.spp, rr.stats.seconds, double(rr.stats.rays) / 1e6,
                                   r->catcher["sky_only_fraction"].get<double>(),
                                   r->catcher["umbra_median_shadow_factor"].get<double>()});
            st.json["renders"][j.file] = {{"seconds", rr.stats.seconds}, {"spp", rr.stats.spp}, {"catcher", r->catcher}};
            out_images.push_back(std::move(r->result.image));
        }
        if (out_images.size() == jobs.size()) {
            const HdrImage& fit_img = out_images[2];
            const HdrImage& true_img = out_images[3];
            const HdrImage diff = abs_difference(fit_img, true_img);
            ToneMapOptions dm = tm;
            dm.exposure_ev += 2;  // ×4: the differences are small
            dm.curve = ToneCurve::Clamp;
            if (st.check(write_tonemapped_png(diff, dm, dir / "render_difference.png"), "render_difference.png"))
                images.push_back({"render_difference.png",
                                  "|fitted − truth| per channel, 4× brighter than the renders (same tone curve otherwise)."});
            // Relative luminance error where the two renders differ at all: the car and what
            // the paint changes around it (background pixels are identical, same seed and plate).
            std::vector<double> rel;
            for (size_t p = 0; p + 2 < fit_img.pixels.size(); p += size_t(fit_img.channels)) {
                const float* fp = &fit_img.pixels[p];
                const float* tp = &true_img.pixels[p];
                const double a = rec709_luminance(fp[0], fp[1], fp[2]), b = rec709_luminance(tp[0], tp[1], tp[2]);
                if (a != b && b > 0) rel.push_back(std::abs(a - b) / b);
            }
            std::sort(rel.begin(), rel.end());
            if (!rel.empty()) {
                const double med = rel[rel.size() / 2], p95 = rel[rel.size() * 95 / 100];
                notes.push_back("Fitted against true paint under the corrected lighting: relative luminance difference "
                                "median " + format_number(100 * med, 3) + " %, p95 " + format_number(100 * p95, 3) +
                                " % over the " + std::to_string(rel.size()) + " pixels that differ (Monte Carlo noise " +
                                "included: both renders use " + std::to_string(sz.spp) + " samples per pixel).");
                st.json["render"] = {{"relative_luminance_difference_median", med}, {"p95", p95}, {"pixels", rel.size()}};
            }
        }
        if (st.json.contains("renders") && st.json["renders"].contains("render_extracted.png") &&
            st.json["renders"].contains("render_corrected.png") && lit->entry.correction) {
            const nlohmann::json& ex = st.json["renders"]["render_extracted.png"]["catcher"];
            const nlohmann::json& cr = st.json["renders"]["render_corrected.png"]["catcher"];
            notes.insert(notes.begin(),
                         "The correction raised the extracted sun " + format_number(lit->entry.correction->factor, 3) +
                             "×: the sky-only fraction of the light on the catcher fell from " +
                             format_number(ex["sky_only_fraction"].get<double>(), 3) + " to " +
                             format_number(cr["sky_only_fraction"].get<double>(), 3) +
                             ", and the car's shadow deepened from a median shadow factor of " +
                             format_number(ex["umbra_median_shadow_factor"].get<double>(), 3) + " to " +
                             format_number(cr["umbra_median_shadow_factor"].get<double>(), 3) + " (1 = no shadow).");
        }
        notes.insert(notes.begin(),
                     !use_sky ? "Lit by the real HDRI " + map_name + ", whose sun needed the correction."
                     : real_map
                         ? std::string("Lit by the generated clear sky with the clipped sun: it is the map whose sun needed "
                                       "the correction (the real HDRI's sun already meets the model's ratio, so under it the "
                                       "extracted and corrected renders would be the same). The backplate is that sky seen "
                                       "through the camera.")
                         : std::string("Lit by the generated clear sky with the clipped sun (the real HDRI is missing)."));
        notes.insert(notes.begin(), "Car-like body (4.4 × 1.8 × 1.4 m) on a 40 m shadow catcher, camera 10 m away at 1.5 m, " +
                                        format_number(rs.camera.hfov_deg, 3) + "° wide, " + rs.camera.orientation.to_string() +
                                        "; lit by " + map_name + ". Exposure " + format_number(tm.exposure_ev, 3) +
                                        " EV (the backplate's median at 18 % grey), ACES tone curve, sRGB.");
        write_render_section(report, notes, images, rstats);
    }

    // ---- timings and the files ---------------------------------------------------------------
    const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    report.section("Timings");
    report.paragraph("Wall-clock time of every stage on this machine; the whole demo took " + format_number(total, 3) + " s.");
    report.timings(timer.stages);
    for (const std::string& e : st.errors) report.warning("Stage failed: " + e);
    st.json["timings_s"] = nlohmann::json::object();
    for (const StageTiming& t : timer.stages) st.json["timings_s"][t.stage] = t.seconds;
    st.json["timings_s"]["total"] = total;
    st.json["quick"] = o.quick;
    st.json["errors"] = st.errors;
    if (auto w = write_report(ReportTarget{dir, false}, report, "report.json", st.json); !w) return fail(w.error());

    const FitReport& fr = fit->report;
    std::printf("capture: %zu positions (%zu unreachable), %zu samples, motor %.0f s, simulated %.0f s\n",
                plan->positions.size(), plan->unreachable.size(), samples->samples.size(), plan->motor_time_s,
                captured->duration_s);
    std::printf("fit %s: held-out log-RMSE %.4f (noise floor %.4f), max dE00 %.2f at the multi-angle geometries\n",
                fr.preset.c_str(), fr.heldout_log_rmse_all, fr.noise_floor_log_rmse_all, fr.multi_angle_max_delta_e00);
    for (const HdriReportEntry& e : entries) {
        std::printf("hdri %s: %s\n", e.name.c_str(), e.analysis.verdict.c_str());
        if (e.correction && e.correction->applied)
            std::printf("  sun corrected %.2fx: E_sun:E_sky %.3g -> %.3g (target %.3g)\n", e.correction->factor,
                        e.correction->found_ratio, e.correction->found_ratio * e.correction->factor,
                        e.correction->target_ratio);
    }
    std::printf("renders: %zu images\n", images.size());
    std::string stages;
    for (const StageTiming& t : timer.stages)
        stages += (stages.empty() ? "" : ", ") + t.stage + " " + format_number(t.seconds, 2) + " s";
    std::printf("time: %.1f s in all (%s)\n", total, stages.c_str());
    for (const std::string& e : st.errors) std::fprintf(stderr, "brdfkit: error: demo stage %s\n", e.c_str());
    std::printf("report: %s\n", std::filesystem::absolute(dir / "index.html").string().c_str());
    return st.errors.empty() ? kExitOk : kExitRuntimeError;
}

}  // namespace

void add_demo_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<DemoOptions>();
    CLI::App* app = root.add_subcommand("demo", "A simulated lab session end to end, with an HTML report");
    app->add_option("--out", o->out, "Output folder (default demo-out); the report is OUT/index.html");
    app->add_flag("--quick", o->quick, "Smaller plan, fast fit preset, small renders (about a minute)");
    app->add_option("--paint", o->paint, "Analytic paint preset to measure (default pearl-colorshift)");
    app->add_option("--hdri", o->hdri, "HDRI file name in ../shared/data/hdri (default syferfontein_18d_clear_1k.hdr)");
    app->add_option("--seed", o->seed, "Seed of the simulated bench, the held-out split and the renders (default 1)");
    commands.push_back({app, [o] { return run_demo(*o); }});
}

}  // namespace brdfkit::cli
