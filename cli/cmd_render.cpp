// brdfkit render SCENE.json --out IMG.exr [--spp N | --time SECONDS] [--png IMG.png]
// [--threads N] — path-traces a scene file (data_formats/scene.h) with the Embree tracer of
// render/, writes a linear float EXR with the render's metadata and optionally a tone-mapped
// sRGB PNG (docs/rendering.md), with a progress bar and ETA on stderr.
#include "cli_util.h"

#include <brdfkit/data_formats/scene.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/render_output.h>
#include <brdfkit/render/render_scene.h>

#include <nlohmann/json.hpp>

#include <cstdio>

namespace brdfkit::cli {
namespace {

struct RenderCliOptions {
    std::string scene, out, png;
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
};

int run_render(const RenderCliOptions& o) {
    auto desc = read_scene(o.scene);
    if (!desc) return fail(desc.error());
    auto scene = build_render_scene(*desc, progress_bar());
    if (!scene) return fail(o.scene + ": " + scene.error().message);

    RenderOptions ro;
    ro.spp = desc->render.spp;
    ro.time_budget_s = desc->render.time_s;
    ro.max_depth = desc->render.max_depth;
    ro.rr_depth = desc->render.rr_depth;
    ro.seed = desc->render.seed;
    ro.threads = desc->render.threads;
    // The command line overrides the scene's render settings.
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
    auto result = render(*scene, ro, progress_bar());
    if (!result) return fail(result.error());

    RenderMetadata meta;
    meta.spp = result->stats.spp;
    meta.seconds = result->stats.seconds;
    meta.seed = ro.seed;
    meta.scene_hash = desc->hash;
    meta.scene_file = std::filesystem::path(o.scene).filename().string();
    meta.threads = result->stats.threads;
    meta.max_depth = ro.max_depth;
    meta.strategy = to_string(ro.strategy);
    if (auto w = write_render_exr(result->image, meta, o.out); !w) return fail(w.error());
    if (!o.png.empty()) {
        ToneMapOptions tm;
        tm.exposure_ev = o.exposure_given ? o.exposure_ev : desc->camera.exposure_ev;
        tm.curve = o.tonemap == "clamp" ? ToneCurve::Clamp : ToneCurve::Aces;
        if (auto w = write_tonemapped_png(result->image, tm, o.png); !w) return fail(w.error());
    }
    const RenderStats& s = result->stats;
    if (o.json) {
        nlohmann::json j{{"out", o.out},
                         {"png", o.png},
                         {"width", result->image.width},
                         {"height", result->image.height},
                         {"spp", s.spp},
                         {"seconds", s.seconds},
                         {"camera_samples", s.camera_samples},
                         {"rays", s.rays},
                         {"rays_per_second", s.seconds > 0 ? double(s.rays) / s.seconds : 0.0},
                         {"threads", s.threads},
                         {"seed", ro.seed},
                         {"scene_hash", desc->hash}};
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("rendered %dx%d, %d spp in %.2f s (%.2f M camera samples/s, %.2f M rays/s, %d threads)\n",
                    result->image.width, result->image.height, s.spp, s.seconds,
                    s.seconds > 0 ? double(s.camera_samples) / s.seconds / 1e6 : 0.0,
                    s.seconds > 0 ? double(s.rays) / s.seconds / 1e6 : 0.0, s.threads);
        std::printf("wrote %s%s%s\n", o.out.c_str(), o.png.empty() ? "" : " and ", o.png.c_str());
    }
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
    commands.push_back({app, [o] { return run_render(*o); }});
}

}  // namespace brdfkit::cli
