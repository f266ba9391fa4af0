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

#include <algorithm>
#include <cstdio>

namespace brdfkit::cli {
namespace {

struct RenderCliOptions {
    std::string scene, out, png, shadow_out;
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

double luminance(const Rgb& c) { return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b; }

// The catcher's numbers: the horizontal irradiance of the sky (the environment's upper
// hemisphere) and of the directional lights (the sun), the sky-only fraction E_sky/(E_sky + E_sun)
// — the shadow factor of an umbra that hides no sky — and the median shadow factor of the umbra
// pixels (catcher pixels whose factor is below the midpoint between that fraction and 1).
nlohmann::json catcher_summary(const RenderScene& scene, const RenderResult& r) {
    const double e_sky = luminance(scene.environment().horizontal_irradiance());
    double e_sun = 0;
    for (const DirectionalLight& l : scene.lights())
        if (l.direction().z > 0) e_sun += luminance(l.irradiance()) * l.direction().z;
    const double fraction = e_sky + e_sun > 0 ? e_sky / (e_sky + e_sun) : 1;
    std::vector<double> umbra;
    int64_t on_catcher = 0;
    for (size_t i = 0; i < r.catcher_coverage.size(); ++i) {
        if (r.catcher_coverage[i] < 0.99f) continue;  // pixels wholly on the catcher
        ++on_catcher;
        const float* p = &r.shadow_factor.pixels[3 * i];
        const double y = 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
        if (y < 0.5 * (1 + fraction)) umbra.push_back(y);
    }
    double median = 0;
    if (!umbra.empty()) {
        std::nth_element(umbra.begin(), umbra.begin() + std::ptrdiff_t(umbra.size() / 2), umbra.end());
        median = umbra[umbra.size() / 2];
    }
    return {{"sky_horizontal_irradiance", e_sky},
            {"sun_horizontal_irradiance", e_sun},
            {"sky_only_fraction", fraction},
            {"catcher_pixels", on_catcher},
            {"umbra_pixels", umbra.size()},
            {"umbra_median_shadow_factor", median}};
}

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
    if (!o.shadow_out.empty() && !scene->shadow_catcher())
        return fail(o.scene + ": --shadow-out needs a \"shadow_catcher\" in the scene");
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
    if (!o.shadow_out.empty()) {
        // The catcher's shadow factor alone (1 where the camera does not see the catcher).
        if (std::filesystem::path(o.shadow_out).extension() == ".png") {
            // A picture of the factor: S itself, sRGB-encoded, clipped to [0, 1].
            ToneMapOptions tm;
            tm.curve = ToneCurve::Clamp;
            if (auto w = write_tonemapped_png(result->shadow_factor, tm, o.shadow_out); !w) return fail(w.error());
        } else {
            RenderMetadata shadow_meta = meta;
            shadow_meta.strategy += ", shadow factor";
            if (auto w = write_render_exr(result->shadow_factor, shadow_meta, o.shadow_out); !w) return fail(w.error());
        }
    }
    const RenderStats& s = result->stats;
    nlohmann::json catcher_json;
    if (scene->shadow_catcher()) catcher_json = catcher_summary(*scene, *result);
    if (o.json) {
        nlohmann::json j{{"out", o.out},
                         {"png", o.png},
                         {"shadow_out", o.shadow_out},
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
        if (!catcher_json.is_null()) j["catcher"] = catcher_json;
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("rendered %dx%d, %d spp in %.2f s (%.2f M camera samples/s, %.2f M rays/s, %d threads)\n",
                    result->image.width, result->image.height, s.spp, s.seconds,
                    s.seconds > 0 ? double(s.camera_samples) / s.seconds / 1e6 : 0.0,
                    s.seconds > 0 ? double(s.rays) / s.seconds / 1e6 : 0.0, s.threads);
        std::printf("wrote %s%s%s\n", o.out.c_str(), o.png.empty() ? "" : " and ", o.png.c_str());
        if (!o.shadow_out.empty()) std::printf("wrote %s (shadow factor)\n", o.shadow_out.c_str());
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
    commands.push_back({app, [o] { return run_render(*o); }});
}

}  // namespace brdfkit::cli
