// brdfkit render SCENE.json --out IMG.exr [--spp N | --time SECONDS] [--png IMG.png]
// [--threads N] [--report DIR|R.json] — path-traces a scene file (data_formats/scene.h) with the
// Embree tracer of render/, writes a linear float EXR with the render's metadata and optionally
// a tone-mapped sRGB PNG (docs/rendering.md), with a progress bar and ETA on stderr. --report
// writes the render section of the lab report (the PNG, the statistics, the shadow catcher's
// numbers; report_sections.h) with DIR/render_report.json.
#include "cli_util.h"
#include "render_mpi.h"
#include "report_sections.h"

#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/ldr_image.h>
#include <brdfkit/data_formats/scene.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/render_output.h>
#include <brdfkit/render/render_scene.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>

namespace brdfkit::cli {
namespace {

struct RenderCliOptions {
    std::string scene, out, png, shadow_out, report;
    int spp = 0;
    double time_s = 0;
    int threads = -1;
    int64_t seed = -1;
    int max_depth = 0;
    double exposure_ev = 0;
    bool exposure_given = false;
    std::string tonemap = "aces";
    std::string strategy = "mis";
    bool json = false;
    bool mpi = false;         // --mpi (also implied by a launch under mpirun/srun)
    std::string checkpoint;   // --checkpoint DIR
};

// `--report`: the render section for this one image — the PNG (the --png tone mapping), the
// shadow factor as a picture when the scene has a catcher, the statistics and the catcher's
// numbers (`numbers` is the --json object, also written as render_report.json).
Result<void> write_render_report(const ReportTarget& target, const RenderCliOptions& o, const RenderMetadata& meta,
                                 const ToneMapOptions& tm, const RenderResult& result, const nlohmann::json& numbers) {
    HtmlReport report("brdfkit render: " + meta.scene_file);
    if (!target.json_only) {
        report.set_subtitle(command_report_subtitle("render " + meta.scene_file));
        std::vector<RenderReportImage> images;
        BRDFKIT_TRY(write_tonemapped_png(result.image, tm, target.file("render.png")));
        images.push_back({"render.png", meta.scene_file + ", " + std::to_string(meta.spp) + " samples per pixel; " +
                                            (tm.curve == ToneCurve::Clamp ? "clamped" : "ACES") + " tone curve at " +
                                            format_number(tm.exposure_ev, 3) + " EV, sRGB."});
        const bool catcher = numbers.contains("catcher");
        if (catcher) {
            ToneMapOptions sm;
            sm.curve = ToneCurve::Clamp;  // S itself in [0, 1], as --shadow-out X.png writes it
            BRDFKIT_TRY(write_tonemapped_png(result.shadow_factor, sm, target.file("shadow_factor.png")));
            images.push_back({"shadow_factor.png", "The shadow catcher's shadow factor S (1 = unshadowed, white where the "
                                                   "camera does not see the catcher), sRGB-encoded."});
        }
        const RenderStats& s = result.stats;
        ReportTable t{"Render statistics", {"quantity", "value", "unit"}, {}};
        t.rows.push_back({"size", std::to_string(result.image.width) + " × " + std::to_string(result.image.height), "px"});
        t.rows.push_back({"samples per pixel", s.spp, ""});
        t.rows.push_back({"time", ReportCell(s.seconds, 4), "s"});
        t.rows.push_back({"camera samples", ReportCell(double(s.camera_samples) / 1e6, 4), "million"});
        t.rows.push_back({"rays", ReportCell(double(s.rays) / 1e6, 4), "million"});
        t.rows.push_back({"rays per second", ReportCell(s.seconds > 0 ? double(s.rays) / s.seconds / 1e6 : 0.0, 4),
                          "million/s"});
        t.rows.push_back({"threads", s.threads, ""});
        t.rows.push_back({"seed", std::to_string(meta.seed), ""});
        t.rows.push_back({"max depth (surface interactions)", meta.max_depth, ""});
        t.rows.push_back({"light transport", meta.strategy, ""});
        t.rows.push_back({"scene hash", meta.scene_hash, ""});
        if (catcher) {
            const nlohmann::json& c = numbers["catcher"];
            t.rows.push_back({"catcher: E_sky (horizontal, luminance)", c["sky_horizontal_irradiance"].get<double>(),
                              "W/m² (Y)"});
            t.rows.push_back({"catcher: E_sun (horizontal, luminance)", c["sun_horizontal_irradiance"].get<double>(),
                              "W/m² (Y)"});
            t.rows.push_back({"catcher: sky-only fraction E_sky / (E_sky + E_sun)", c["sky_only_fraction"].get<double>(), "–"});
            t.rows.push_back({"catcher: pixels wholly on it / in the umbra",
                              std::to_string(c["catcher_pixels"].get<long long>()) + " / " +
                                  std::to_string(c["umbra_pixels"].get<long long>()),
                              "px"});
            t.rows.push_back({"catcher: umbra median shadow factor", c["umbra_median_shadow_factor"].get<double>(), "–"});
        }
        std::vector<std::string> notes = {
            "Scene " + meta.scene_file + " rendered to " + std::filesystem::path(o.out).filename().string() +
            " (linear float EXR). The picture here is tone-mapped; the EXR holds the radiance."};
        if (catcher)
            notes.push_back("Catcher irradiances are Rec.709 Y of the lighting's horizontal irradiance, in W/m² when "
                            "the environment stores W/(sr·m²) (× 179 lm/W gives lux).");
        write_render_section(report, notes, images, t);
        if (catcher)
            report.paragraph("An umbra that hides the whole sun but no sky has a shadow factor equal to the sky-only "
                             "fraction; the umbra's median is close to it when the catcher sees most of the sky.");
    }
    return write_report(target, report, "render_report.json", numbers);
}

// The processes of this render (render_mpi.h): MPI ranks with --mpi or when a launcher started
// several of us (N copies each writing the same file would be wrong); with --checkpoint also
// in one process. None for a plain render, which never initialises MPI.
Result<std::unique_ptr<RenderRanks>> start_ranks(const RenderCliOptions& o) {
    const int launched_ranks = mpi_launch_size();
    const bool use_mpi = o.mpi || launched_ranks > 1;
    if (use_mpi && !mpi_built())
        return unexpected(ErrorCode::Unsupported,
                          launched_ranks > 1 ? "started as " + std::to_string(launched_ranks) +
                                                   " MPI ranks, but this brdfkit was " + kBuiltWithoutMpi
                                             : std::string("--mpi: ") + kBuiltWithoutMpi);
    if (!use_mpi && o.checkpoint.empty()) return std::unique_ptr<RenderRanks>();
    return RenderRanks::start(use_mpi);
}

// The scene's render settings; the command line overrides them.
RenderOptions render_options(const SceneDescription& desc, const RenderCliOptions& o) {
    RenderOptions ro;
    ro.spp = desc.render.spp;
    ro.time_budget_s = desc.render.time_s;
    ro.max_depth = desc.render.max_depth;
    ro.rr_depth = desc.render.rr_depth;
    ro.seed = desc.render.seed;
    ro.threads = desc.render.threads;
    if (o.spp > 0) {
        ro.spp = o.spp;
        ro.time_budget_s = 0;
    }
    if (o.time_s > 0) ro.time_budget_s = o.time_s;
    if (o.threads >= 0) ro.threads = o.threads;
    if (o.seed >= 0) ro.seed = uint64_t(o.seed);
    if (o.max_depth > 0) ro.max_depth = o.max_depth;
    ro.strategy = o.strategy == "brdf" ? LightStrategy::BrdfOnly
                  : o.strategy == "light" ? LightStrategy::LightOnly
                                          : LightStrategy::Mis;
    return ro;
}

// The image, rendered over `ranks` (all of them take part; rank 0 gets the merged film) or in
// this process alone.
struct RenderedImage {
    bool root = true;           // false: another rank, which writes nothing
    RenderResult result;        // rank 0
    RankRenderOutcome ranked;   // over ranks: their count, times and resumed spp (the film emptied)
};

Result<RenderedImage> render_image(const RenderScene& scene, const RenderOptions& ro, const std::string& scene_hash,
                                   const RenderCliOptions& o, RenderRanks* ranks) {
    RenderedImage out;
    if (!ranks) {
        auto result = render(scene, ro, progress_bar());
        if (!result) return result.error();
        out.result = std::move(*result);
        return out;
    }
    RankRenderOptions job;
    job.checkpoint_dir = o.checkpoint;
    job.key.scene_hash = scene_hash;
    job.key.seed = ro.seed;
    auto outcome = ranks->render(scene, ro, job, progress_bar());
    if (!outcome) return outcome.error();
    out.root = outcome->root;
    if (!out.root) return out;
    out.ranked = std::move(*outcome);
    out.result = resolve_film(out.ranked.film);
    out.result.stats.seconds = out.ranked.render_seconds + out.ranked.reduce_seconds;
    out.ranked.film = Film{};  // the sums are no longer needed
    return out;
}

RenderMetadata render_metadata(const RenderedImage& image, const RenderOptions& ro, const SceneDescription& desc,
                               const RenderCliOptions& o, bool over_ranks) {
    RenderMetadata meta;
    meta.spp = image.result.stats.spp;
    meta.seconds = image.result.stats.seconds;
    meta.seed = ro.seed;
    meta.scene_hash = desc.hash;
    meta.scene_file = std::filesystem::path(o.scene).filename().string();
    meta.threads = image.result.stats.threads;
    meta.ranks = over_ranks ? image.ranked.ranks : 1;
    meta.max_depth = ro.max_depth;
    meta.strategy = to_string(ro.strategy);
    return meta;
}

// The PNG's tone mapping: --exposure over the camera's exposure_ev, and --tonemap.
ToneMapOptions png_tone_map(const RenderCliOptions& o, const SceneDescription& desc) {
    ToneMapOptions tm;
    tm.exposure_ev = o.exposure_given ? o.exposure_ev : desc.camera.exposure_ev;
    tm.curve = o.tonemap == "clamp" ? ToneCurve::Clamp : ToneCurve::Aces;
    return tm;
}

// The EXR, and the PNG and the shadow factor when asked.
Result<void> write_render_outputs(const RenderResult& result, const RenderMetadata& meta, const ToneMapOptions& tm,
                                  const RenderCliOptions& o) {
    BRDFKIT_TRY(write_render_exr(result.image, meta, o.out));
    if (!o.png.empty()) BRDFKIT_TRY(write_tonemapped_png(result.image, tm, o.png));
    if (o.shadow_out.empty()) return {};
    // The catcher's shadow factor alone (1 where the camera does not see the catcher).
    if (std::filesystem::path(o.shadow_out).extension() == ".png") {
        // A picture of the factor: S itself, sRGB-encoded, clipped to [0, 1].
        ToneMapOptions sm;
        sm.curve = ToneCurve::Clamp;
        return write_tonemapped_png(result.shadow_factor, sm, o.shadow_out);
    }
    RenderMetadata shadow_meta = meta;
    shadow_meta.strategy += ", shadow factor";
    return write_render_exr(result.shadow_factor, shadow_meta, o.shadow_out);
}

// The numbers of --json and render_report.json.
nlohmann::json render_numbers(const RenderCliOptions& o, const RenderedImage& image, const RenderOptions& ro,
                              const SceneDescription& desc, const RenderScene& scene, bool over_ranks) {
    const RenderResult& result = image.result;
    const RenderStats& s = result.stats;
    nlohmann::json j{{"out", o.out},
                     {"png", o.png},
                     {"shadow_out", o.shadow_out},
                     {"width", result.image.width},
                     {"height", result.image.height},
                     {"spp", s.spp},
                     {"seconds", s.seconds},
                     {"camera_samples", s.camera_samples},
                     {"rays", s.rays},
                     {"rays_per_second", s.seconds > 0 ? double(s.rays) / s.seconds : 0.0},
                     {"threads", s.threads},
                     {"seed", ro.seed},
                     {"scene_hash", desc.hash}};
    if (over_ranks) {
        // Over ranks: seconds is the wall time of the passes and the reduction; threads the sum.
        j["ranks"] = image.ranked.ranks;
        j["reduce_seconds"] = image.ranked.reduce_seconds;
        j["render_seconds"] = image.ranked.render_seconds;
        if (!o.checkpoint.empty()) j["resumed_spp"] = image.ranked.resumed_spp;
    }
    if (scene.shadow_catcher()) j["catcher"] = catcher_numbers(scene, result);
    return j;
}

void print_render_summary(const RenderCliOptions& o, const RenderResult& result, const nlohmann::json& j,
                          const std::optional<ReportTarget>& report_target) {
    const RenderStats& s = result.stats;
    if (o.json) {
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("rendered %dx%d, %d spp in %.2f s (%.2f M camera samples/s, %.2f M rays/s, %d threads)\n",
                    result.image.width, result.image.height, s.spp, s.seconds,
                    s.seconds > 0 ? double(s.camera_samples) / s.seconds / 1e6 : 0.0,
                    s.seconds > 0 ? double(s.rays) / s.seconds / 1e6 : 0.0, s.threads);
        std::printf("wrote %s%s%s\n", o.out.c_str(), o.png.empty() ? "" : " and ", o.png.c_str());
        if (!o.shadow_out.empty()) std::printf("wrote %s (shadow factor)\n", o.shadow_out.c_str());
    }
    if (report_target) std::fprintf(o.json ? stderr : stdout, "wrote %s\n", report_target->main_file().c_str());
}

int run_render(const RenderCliOptions& o) {
    if (o.time_s > 0 && (o.mpi || !o.checkpoint.empty() || mpi_launch_size() > 1))
        return usage_error("brdfkit render", "--time cannot be split over MPI ranks or checkpointed: give --spp");
    auto started = start_ranks(o);
    if (!started) return fail(started.error());
    const std::unique_ptr<RenderRanks> ranks = std::move(*started);
    // Every error of a rank ends all ranks, naming the rank (RenderRanks::fail).
    auto failed = [&](const std::string& message) {
        if (ranks && ranks->uses_mpi()) ranks->fail(message);
        return fail(message);
    };
    const bool root = !ranks || ranks->root();
    // The other ranks load the same scene and would repeat every info line: they report
    // warnings and errors only (an error names its rank through RenderRanks::fail).
    if (!root && log_level() < LogLevel::Warning) set_log_level(LogLevel::Warning);
    auto desc = read_scene(o.scene);
    if (!desc) return failed(desc.error().message);
    auto scene = build_render_scene(*desc, root ? progress_bar() : ProgressCallback{});
    if (!scene) return failed(o.scene + ": " + scene.error().message);
    const RenderOptions ro = render_options(*desc, o);
    if (!o.shadow_out.empty() && !scene->shadow_catcher())
        return failed(o.scene + ": --shadow-out needs a \"shadow_catcher\" in the scene");
    // The report folder is made (and checked) before the render, not after it.
    std::optional<ReportTarget> report_target;
    if (root) {
        auto opened = open_report_target(o.report);
        if (!opened) return failed(opened.error().message);
        report_target = std::move(*opened);
    }

    auto image = render_image(*scene, ro, desc->hash, o, ranks.get());
    if (!image) return failed(image.error().message);
    if (!image->root) return kExitOk;  // rank 0 writes the outputs
    const RenderMetadata meta = render_metadata(*image, ro, *desc, o, ranks != nullptr);
    const ToneMapOptions tm = png_tone_map(o, *desc);
    if (auto w = write_render_outputs(image->result, meta, tm, o); !w) return failed(w.error().message);
    const nlohmann::json j = render_numbers(o, *image, ro, *desc, *scene, ranks != nullptr);
    if (report_target)
        if (auto w = write_render_report(*report_target, o, meta, tm, image->result, j); !w)
            return failed(w.error().message);
    print_render_summary(o, image->result, j, report_target);
    return kExitOk;
}

}  // namespace

void add_render_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<RenderCliOptions>();
    CLI::App* app = root.add_subcommand("render", "Path-trace a scene file to an EXR (and a tone-mapped PNG)");
    app->add_option("scene", o->scene, "Scene file (JSON, see docs/rendering.md)")->required();
    app->add_option("--out", o->out, "Linear float EXR to write")->required();
    auto* spp = app->add_option("--spp", o->spp, "Samples per pixel (overrides the scene)")->check(CLI::Range(1, kMaxSceneSpp));
    auto* time = app->add_option("--time", o->time_s, "Render for this many seconds instead of a fixed spp")
                     ->check(CLI::Range(0.001, 1e7));
    spp->excludes(time);
    app->add_option("--png", o->png, "Also write a tone-mapped sRGB PNG");
    app->add_option("--shadow-out", o->shadow_out, "Also write the shadow catcher's shadow factor (.exr, or .png for a picture; the scene needs a shadow_catcher)");
    app->add_option("--threads", o->threads, "Worker threads (0 = all cores; default: the scene's)")->check(CLI::Range(0, 1024));
    app->add_option("--seed", o->seed, "Random seed (overrides the scene)")->check(CLI::NonNegativeNumber);
    app->add_option("--max-depth", o->max_depth, "Surface interactions per path (overrides the scene)")
        ->check(CLI::Range(1, kMaxSceneDepth));
    app->add_option("--exposure", o->exposure_ev, "PNG exposure in EV (overrides the camera's exposure_ev)")
        ->check(CLI::Range(-64.0, 64.0))
        ->each([o](const std::string&) { o->exposure_given = true; });
    app->add_option("--tonemap", o->tonemap, "PNG tone curve: aces (default) or clamp")->check(CLI::IsMember({"aces", "clamp"}));
    app->add_option("--strategy", o->strategy, "Light transport: mis (default), brdf or light (for checks)")
        ->check(CLI::IsMember({"mis", "brdf", "light"}));
    app->add_flag("--json", o->json, "Print the render statistics as JSON");
    app->add_flag("--mpi", o->mpi,
                  "Split the render over MPI ranks (run under mpirun; implied when mpirun starts several ranks)");
    app->add_option("--checkpoint", o->checkpoint,
                    "Keep each rank's finished passes in DIR and reuse them when rerun (needs --spp, not --time)");
    app->add_option("--report", o->report,
                    "Also write the render report: a folder DIR (DIR/index.html with the PNG, DIR/render_report.json) "
                    "or R.json");
    commands.push_back({app, [o] { return run_render(*o); }});
}

}  // namespace brdfkit::cli
