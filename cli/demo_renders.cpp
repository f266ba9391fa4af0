// demo_renders.cpp — the render stage of `brdfkit demo` (demo_run.h): the fitted paint and the
// analytic truth on the car-like body, on the shadow catcher, in front of the backplate, lit by
// one analysed map three ways; the difference image and the numbers of the render section.
#include "demo_run.h"

#include <brdfkit/core/angles.h>
#include <brdfkit/core/color.h>
#include <brdfkit/data_formats/brdf_source.h>
#include <brdfkit/data_formats/ldr_image.h>
#include <brdfkit/daylight/backplate_alignment.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/material.h>
#include <brdfkit/render/mesh.h>
#include <brdfkit/render/render_output.h>
#include <brdfkit/render/render_scene.h>

#include <algorithm>
#include <cmath>
#include <optional>

namespace brdfkit::cli {
namespace {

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

HdrImage abs_difference(const HdrImage& a, const HdrImage& b) {
    HdrImage d = a;
    for (size_t i = 0; i < d.pixels.size(); ++i) d.pixels[i] = std::abs(a.pixels[i] - b.pixels[i]);
    return d;
}

struct DemoMaterials {
    std::shared_ptr<const Material> fitted, analytic;
};

// The fitted paint as a scene file would name it (DIR/paint.bkt, read back), and the truth.
Result<DemoMaterials> demo_materials(const std::filesystem::path& table_file, const BrdfTable& table,
                                     const std::shared_ptr<const AnalyticBrdf>& truth) {
    auto source = open_brdf_source(table_file.string());
    if (!source) return source.error();
    auto table_material = make_table_material(std::shared_ptr<const BrdfSource>(std::move(*source)), table);
    if (!table_material) return table_material.error();
    return DemoMaterials{std::shared_ptr<const Material>(std::move(*table_material)),
                         std::shared_ptr<const Material>(make_analytic_material(truth))};
}

// The three lightings: the map alone (its sun left in), and its clipped map with the sun
// extracted, and with the sun corrected.
struct DemoLightings {
    Lighting only, extracted, corrected;
};

DemoLightings demo_lightings(const DemoLight& light) {
    return {Lighting{"HDRI only", *light.image, {}},
            Lighting{"extracted", light.map->extraction.clipped, light.map->extraction.sources},
            Lighting{"corrected", light.map->corrected.clipped, light.map->corrected.sources}};
}

// One exposure for every render: the backplate's median luminance at mid-grey (0.18).
ToneMapOptions backplate_exposure(const RenderSetup& rs) {
    const HdrImage plate = reproject_equirect(*rs.original, ViewCamera{rs.camera.orientation, rs.camera.hfov_deg,
                                                                      rs.sizes.render_width, rs.sizes.render_height});
    const double median = luminance_stats(plate).median;
    ToneMapOptions tm;
    tm.exposure_ev = median > 0 ? std::log2(0.18 / median) : 0;
    return tm;
}

struct RenderJob {
    std::string file, caption;
    const Lighting* light;
    std::shared_ptr<const Material> material;
};

// The four renders, in order: the fitted paint under each lighting, then the truth under the
// corrected one (the difference image compares the last two).
std::vector<RenderJob> render_jobs(const std::string& map_name, const DemoLightings& l, const DemoMaterials& m) {
    return {
        {"render_hdri_only.png", "Fitted paint lit by the HDRI alone (" + map_name + ", the sun left in the map).", &l.only,
         m.fitted},
        {"render_extracted.png", "Fitted paint: the sun extracted as a directional light, the map clipped (energy kept).",
         &l.extracted, m.fitted},
        {"render_corrected.png", "Fitted paint: the extracted sun scaled to the daylight model's E_sun : E_sky.",
         &l.corrected, m.fitted},
        {"render_truth.png", "Ground truth: the analytic paint, same scene and lighting as the corrected render.",
         &l.corrected, m.analytic},
    };
}

// Renders the jobs in order, each written as DIR/<file> and counted in the statistics table and
// report.json; the first failure is a stage error and ends the loop. Returns the images rendered.
std::vector<HdrImage> run_render_jobs(DemoRun& run, const RenderSetup& rs, const ToneMapOptions& tm,
                                      const std::vector<RenderJob>& jobs, std::vector<RenderReportImage>& images,
                                      ReportTable& stats) {
    std::vector<HdrImage> rendered;
    for (const RenderJob& j : jobs) {
        auto r = run.timer.run("render " + j.file, [&] { return render_paint(rs, *j.light, j.material); });
        if (!r) {
            run.errors.push_back(j.file + ": " + r.error().message);
            break;
        }
        const RenderResult& rr = r->result;
        if (!run.check(write_tonemapped_png(rr.image, tm, run.dir / j.file), j.file)) break;
        images.push_back({j.file, j.caption});
        stats.rows.push_back({j.file, std::to_string(rr.image.width) + " × " + std::to_string(rr.image.height),
                              rr.stats.spp, rr.stats.seconds, double(rr.stats.rays) / 1e6,
                              r->catcher["sky_only_fraction"].get<double>(),
                              r->catcher["umbra_median_shadow_factor"].get<double>()});
        run.json["renders"][j.file] = {{"seconds", rr.stats.seconds}, {"spp", rr.stats.spp}, {"catcher", r->catcher}};
        rendered.push_back(std::move(r->result.image));
    }
    return rendered;
}

// Relative luminance error where the two renders differ at all: the car and what the paint
// changes around it (background pixels are identical, same seed and plate). Sorted.
std::vector<double> relative_luminance_differences(const HdrImage& fitted, const HdrImage& truth) {
    std::vector<double> rel;
    for (size_t p = 0; p + 2 < fitted.pixels.size(); p += size_t(fitted.channels)) {
        const float* fp = &fitted.pixels[p];
        const float* tp = &truth.pixels[p];
        const double a = rec709_luminance(fp[0], fp[1], fp[2]), b = rec709_luminance(tp[0], tp[1], tp[2]);
        if (a != b && b > 0) rel.push_back(std::abs(a - b) / b);
    }
    std::sort(rel.begin(), rel.end());
    return rel;
}

// The fitted paint's render against the truth's under the same lighting: the difference image,
// and the relative luminance difference as a note and in report.json.
void compare_with_truth(DemoRun& run, const HdrImage& fitted, const HdrImage& truth, const ToneMapOptions& tm,
                        std::vector<RenderReportImage>& images, std::vector<std::string>& notes) {
    const HdrImage diff = abs_difference(fitted, truth);
    ToneMapOptions dm = tm;
    dm.exposure_ev += 2;  // ×4: the differences are small
    dm.curve = ToneCurve::Clamp;
    if (run.check(write_tonemapped_png(diff, dm, run.dir / "render_difference.png"), "render_difference.png"))
        images.push_back({"render_difference.png",
                          "|fitted − truth| per channel, 4× brighter than the renders (same tone curve otherwise)."});
    const std::vector<double> rel = relative_luminance_differences(fitted, truth);
    if (rel.empty()) return;
    const double med = rel[rel.size() / 2], p95 = rel[rel.size() * 95 / 100];
    notes.push_back("Fitted against true paint under the corrected lighting: relative luminance difference "
                    "median " + format_number(100 * med, 3) + " %, p95 " + format_number(100 * p95, 3) +
                    " % over the " + std::to_string(rel.size()) + " pixels that differ (Monte Carlo noise " +
                    "included: both renders use " + std::to_string(run.sizes.spp) + " samples per pixel).");
    run.json["render"] = {{"relative_luminance_difference_median", med}, {"p95", p95}, {"pixels", rel.size()}};
}

// What the correction did to the light on the catcher, from the extracted and corrected
// renders' numbers; none unless both were rendered and the map has a correction.
std::optional<std::string> correction_note(const nlohmann::json& report_numbers, const HdriReportEntry& lit) {
    if (!report_numbers.contains("renders") || !report_numbers["renders"].contains("render_extracted.png") ||
        !report_numbers["renders"].contains("render_corrected.png") || !lit.correction)
        return std::nullopt;
    const nlohmann::json& ex = report_numbers["renders"]["render_extracted.png"]["catcher"];
    const nlohmann::json& cr = report_numbers["renders"]["render_corrected.png"]["catcher"];
    return "The correction raised the extracted sun " + format_number(lit.correction->factor, 3) +
           "×: the sky-only fraction of the light on the catcher fell from " +
           format_number(ex["sky_only_fraction"].get<double>(), 3) + " to " +
           format_number(cr["sky_only_fraction"].get<double>(), 3) +
           ", and the car's shadow deepened from a median shadow factor of " +
           format_number(ex["umbra_median_shadow_factor"].get<double>(), 3) + " to " +
           format_number(cr["umbra_median_shadow_factor"].get<double>(), 3) + " (1 = no shadow).";
}

// Which map lights the renders, and why that one.
std::string lighting_note(const DemoLight& light) {
    if (!light.generated_sky) return "Lit by the real HDRI " + light.map->entry.name + ", whose sun needed the correction.";
    if (light.real_analysed)
        return "Lit by the generated clear sky with the clipped sun: it is the map whose sun needed the correction (the "
               "real HDRI's sun already meets the model's ratio, so under it the extracted and corrected renders would "
               "be the same). The backplate is that sky seen through the camera.";
    return "Lit by the generated clear sky with the clipped sun (the real HDRI is missing).";
}

std::string scene_note(const RenderSetup& rs, const std::string& map_name, const ToneMapOptions& tm) {
    return "Car-like body (4.4 × 1.8 × 1.4 m) on a 40 m shadow catcher, camera 10 m away at 1.5 m, " +
           format_number(rs.camera.hfov_deg, 3) + "° wide, " + rs.camera.orientation.to_string() + "; lit by " + map_name +
           ". Exposure " + format_number(tm.exposure_ev, 3) + " EV (the backplate's median at 18 % grey), ACES tone curve, "
           "sRGB.";
}

}  // namespace

Result<std::vector<RenderReportImage>> render_stage(DemoRun& run, const DemoLight& light, const BrdfTable& table,
                                                    const std::shared_ptr<const AnalyticBrdf>& truth) {
    std::vector<RenderReportImage> images;
    ReportTable stats{"Render statistics and the shadow catcher",
                      {"render", "size [px]", "samples per pixel", "time [s]", "rays [million]",
                       "sky-only fraction E_sky/(E_sky+E_sun) [–]", "umbra median shadow factor [–]"},
                      {}};
    if (!light.map) {
        run.report.section("Renders");
        run.report.warning("No analysed map to light the scene with: renders skipped.");
        return images;
    }
    auto materials = demo_materials(run.dir / kDemoTableFile, table, truth);
    if (!materials) return materials.error();
    const HdriAnalysis& analysis = light.map->entry.analysis;
    const RenderSetup rs{light.image, demo_camera(analysis.has_sun ? analysis.sun_azimuth_deg : 0), run.sizes,
                         run.options.seed};
    const DemoLightings lightings = demo_lightings(light);
    const ToneMapOptions tm = backplate_exposure(rs);
    const std::string& map_name = light.map->entry.name;
    const std::vector<RenderJob> jobs = render_jobs(map_name, lightings, *materials);
    const std::vector<HdrImage> rendered = run_render_jobs(run, rs, tm, jobs, images, stats);
    std::vector<std::string> notes;
    if (rendered.size() == jobs.size()) compare_with_truth(run, rendered[2], rendered[3], tm, images, notes);
    if (auto note = correction_note(run.json, light.map->entry)) notes.insert(notes.begin(), *note);
    notes.insert(notes.begin(), lighting_note(light));
    notes.insert(notes.begin(), scene_note(rs, map_name, tm));
    write_render_section(run.report, notes, images, stats);
    return images;
}

}  // namespace brdfkit::cli
