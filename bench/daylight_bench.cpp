// The daylight renders of docs/daylight.md ("Renders"): a layered paint (pearl-colorshift)
// on a sphere standing on a plane and on the car-like body, lit by
//   (a) the HDRI only, (b) the HDRI with bright-source extraction (the sun becomes a disc
//   light, its pixels are clipped), (c) extraction and the model sun correction,
// under syferfontein_18d_clear_1k.hdr and under a generated CIE clear sky (type 12, levels of
// the IES clear-day model) whose sun was clipped at a camera-like saturation level so that
// E_sun : E_sky drops to --clip-ratio; the unclipped sky's render is the ground truth there.
// A plain main (no Google Benchmark):
//   daylight_bench --scenes-dir=scenes --out-dir=DIR [--png-dir=DIR]
//                  [--cases=syf-sphere,clip-sphere,syf-car,clip-car]
//                  [--reference-spp=256] [--max-spp=32] [--width=320] [--threads=1] [--clip-ratio=0.2]
// Per configuration it renders a reference at --reference-spp (seed 1000) and a study at 1, 2,
// 4, ..., --max-spp spp (seed = spp), and prints:
//  - noise: relative RMSE of each study render against the reference (rmse_study.h), the fit
//    c / sqrt(spp) and the CPU time to reach 2 % (fit, and interpolated where the points
//    bracket it); and c from the reference's own per-pixel variance of the luminance
//    (RenderOptions::keep_variance; c² = mean one-sample variance / mean², per region), which
//    uses every sample of the reference and is far steadier when rare bright paths (the
//    paint's caustics on the ground, sun glints) carry the noise — the tables use it, times
//    2 % = (c / 0.02)² × CPU s per spp of the reference. CPU time is the process's
//    (CLOCK_PROCESS_CPUTIME_ID) around render() alone, so the other engineers' load on the
//    shared machine enters as contention only, not as waiting time; scene building
//    (reading the HDRI, extraction, correction, Embree build) is reported separately;
//  - shadow contrast: mean Rec.709 luminance of the ground pixels in the object's umbra over
//    that of unshadowed ground nearby, from the reference (linear radiance). Umbra pixels: the
//    camera ray through the pixel centre and four points ±0.35 px around it all hit the ground
//    plane, and from each hit the sun's centre and four points on its rim (the extracted
//    source's radius) are all blocked. Lit pixels: the same rays hit the ground at a horizontal
//    distance from the object's centre in [r_in, r_out] and see all five sun points;
//  - for the clipped sky: the relative RMSE of each reference against the truth's reference,
//    over the image and over the umbra pixels, once against the truth rendered with the same
//    seed (1000: common random numbers, so most of the noise cancels and the difference is the
//    bias) and once against the truth rendered with seed 2000 (noise included; the truth's own
//    row then is the noise floor of two independent references).
// It writes each reference as DIR/daylight_CASE_CONFIG.exr and, with --png-dir, one labelled
// montage per case, PNG_DIR/daylight_render_CASE.png (the same exposure for every panel).
#include "rmse_study.h"

#include <brdfkit/core/angles.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/statistics.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/ldr_image.h>
#include <brdfkit/data_formats/scene.h>
#include <brdfkit/daylight/cie_sky.h>
#include <brdfkit/daylight/sun_correction.h>
#include <brdfkit/daylight/sun_extraction.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/render_output.h>
#include <brdfkit/render/render_scene.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace brdfkit {
namespace {

namespace fs = std::filesystem;
constexpr double kNoiseTarget = 0.02;  // "the same noise level": 2 % relative RMSE

using bench::cpu_seconds;

double luminance(const HdrImage& img, size_t p) {
    const size_t i = p * size_t(img.channels);
    return rec709_luminance({img.pixels[i], img.pixels[i + 1], img.pixels[i + 2]});
}

struct Options {
    fs::path scenes_dir = "scenes", out_dir, png_dir;
    std::vector<std::string> cases{"syf-sphere", "clip-sphere", "syf-car", "clip-car"};
    int reference_spp = 256, max_spp = 32, width = 320, threads = 1;
    double clip_ratio = 0.2;
};

// One lighting configuration of a case.
struct Config {
    std::string key, label;
    bool extract = false;
    std::string sun_ratio = "none";
    bool truth = false;  // clipped cases: the unclipped sky (rendered with extraction, no correction)
};

struct Case {
    std::string name, title;
    fs::path scene_file;
    fs::path hdri;        // the map (a, b, c)
    fs::path truth_hdri;  // clipped cases: the unclipped map
    Vec3d object_center;  // on the ground, for the "nearby" ring
    double r_in = 0, r_out = 0;
};

struct ConfigResult {
    Config config;
    HdrImage reference;
    HdrImage independent;  // the truth only: a second reference with another seed
    double build_cpu_s = 0;
    double reference_cpu_s = 0;
    // Noise per region (kRegions): the whole image, the umbra, the lit ground, the object.
    std::array<std::vector<bench::RmsePoint>, 4> points;
    std::array<bench::RmseFit, 4> fit;
    // The same c from the reference's own per-pixel sample variance (luminance): far steadier
    // than the study when a few very bright paths (caustics, sun glints) carry the noise.
    std::array<double, 4> c_var{};
    double cpu_per_spp = 0;  // from the reference
    std::optional<double> measured_s;  // the image's, interpolated
    double contrast = 0;
    std::string lights;  // what the scene's directional lights are
    std::string ratio;   // their E_sun : E_sky, or "in the map"
};

// A clear sky whose levels follow the IES clear-day model (so its true E_sun : E_sky is the
// model's ratio, which the model correction then restores; CieSkyOptions::ies_levels).
Result<CieSkyImage> model_clear_sky(double elevation_deg, double compass_azimuth_deg, int width) {
    CieSkyOptions o;
    o.type = 12;
    o.sun_elevation_rad = elevation_deg * kRadPerDeg;
    o.sun_azimuth_rad = compass_azimuth_deg * kRadPerDeg;
    o.width = width;
    o.ground_albedo = 0.2;
    o.ies_levels = true;
    return make_cie_sky(o);
}

double found_ratio(const HdrImage& img) {
    auto x = extract_bright_sources(img);
    return x ? extracted_sun_ratio(*x) : 0;
}

Result<SceneDescription> describe(const Case& c, const Config& cfg, const Options& opt) {
    auto d = read_scene(c.scene_file);
    if (!d) return d.error();
    d->environment.file = cfg.truth ? c.truth_hdri : c.hdri;
    d->environment.extract.enabled = cfg.extract;
    d->environment.extract.sun_ratio = cfg.sun_ratio;
    const double aspect = double(d->camera.height) / d->camera.width;
    d->camera.width = opt.width;
    d->camera.height = std::max(1, int(std::lround(opt.width * aspect)));
    return d;
}

Result<RenderResult> timed_render(const RenderScene& s, const SceneDescription& d, int spp, uint64_t seed, int threads,
                                  double& cpu_s, bool keep_variance = false) {
    RenderOptions o;
    o.keep_variance = keep_variance;
    o.spp = spp;
    o.seed = seed;
    o.threads = threads;
    o.max_depth = d.render.max_depth;
    o.rr_depth = d.render.rr_depth;
    const double t0 = cpu_seconds();
    auto r = render(s, o);
    cpu_s = cpu_seconds() - t0;
    return r;
}

// Umbra and lit-ground masks (file comment) for the scene's camera and the sun `light`.
struct Masks {
    std::vector<uint8_t> umbra, lit, object;  // object: all five camera rays hit something else than the ground
    size_t umbra_count = 0, lit_count = 0, object_count = 0;
    const std::vector<uint8_t>& region(int i) const {
        static const std::vector<uint8_t> all;
        return i == 1 ? umbra : i == 2 ? lit : i == 3 ? object : all;
    }
};
constexpr const char* kRegions[4] = {"image", "umbra", "lit ground", "object"};

Masks shadow_masks(const RenderScene& s, uint32_t ground, const DirectionalLight& sun, const Case& c) {
    const PinholeCamera& cam = s.camera();
    const Vec3d d = sun.direction();
    const double radius = std::acos(std::clamp(1.0 - sun.solid_angle() / (2 * kPi), -1.0, 1.0));
    const Vec3d t1 = normalize(std::abs(d.z) < 0.9 ? cross(d, Vec3d{0, 0, 1}) : cross(d, Vec3d{1, 0, 0}));
    const Vec3d t2 = cross(d, t1);
    const double tan_radius = std::tan(std::max(radius, kSunAngularRadiusDeg * kRadPerDeg));
    const Vec3d sun_points[5] = {d, normalize(d + t1 * tan_radius), normalize(d - t1 * tan_radius),
                                 normalize(d + t2 * tan_radius), normalize(d - t2 * tan_radius)};
    const double offsets[5][2] = {{0.5, 0.5}, {0.15, 0.15}, {0.85, 0.15}, {0.15, 0.85}, {0.85, 0.85}};
    Masks m;
    const size_t n = size_t(cam.width()) * size_t(cam.height());
    m.umbra.assign(n, 0);
    m.lit.assign(n, 0);
    m.object.assign(n, 0);
    const Vec3d o = cam.position();
    for (int y = 0; y < cam.height(); ++y)
        for (int x = 0; x < cam.width(); ++x) {
            int blocked = 0, open = 0, near = 0, object = 0;
            bool all_ground = true;
            const size_t i = size_t(y) * size_t(cam.width()) + size_t(x);
            for (const auto& off : offsets) {
                const Vec3d w = cam.direction(x + off[0], y + off[1]);
                const RayHit h = s.embree().intersect(Vec3f(o), Vec3f(w), 0.0f, 1e30f);
                object += h.hit && h.geometry != ground;
                if (!h.hit || h.geometry != ground) {
                    all_ground = false;
                    continue;
                }
                Vec3d p = o + w * double(h.t);
                const double r = std::hypot(p.x - c.object_center.x, p.y - c.object_center.y);
                near += r >= c.r_in && r <= c.r_out;
                p.z += 1e-3;  // off the plane (it is at z = 0 in both scenes)
                int b = 0;
                for (const Vec3d& sp : sun_points) b += s.embree().occluded(Vec3f(p), Vec3f(sp), 0.0f, 1e30f);
                blocked += b == 5;
                open += b == 0;
            }
            if (object == 5) m.object[i] = 1, ++m.object_count;
            if (!all_ground) continue;
            if (blocked == 5) m.umbra[i] = 1, ++m.umbra_count;
            if (open == 5 && near == 5) m.lit[i] = 1, ++m.lit_count;
        }
    return m;
}

double shadow_contrast(const HdrImage& img, const Masks& m) {
    double u = 0, l = 0;
    for (size_t p = 0; p < img.pixel_count(); ++p) {
        if (m.umbra[p]) u += luminance(img, p);
        if (m.lit[p]) l += luminance(img, p);
    }
    if (m.umbra_count == 0 || m.lit_count == 0 || l <= 0) return 0;
    return (u / double(m.umbra_count)) / (l / double(m.lit_count));
}

// E_sun : E_sky of the extracted lights against the (clipped) map, both horizontal.
std::string lights_ratio(const RenderScene& s) {
    if (s.lights().empty()) return "(sun in the map)";
    double sun = 0;
    for (const DirectionalLight& l : s.lights()) sun += rec709_luminance(l.irradiance()) * std::max(0.0, l.direction().z);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", sun / rec709_luminance(s.environment().horizontal_irradiance()));
    return buf;
}

Result<ConfigResult> run_config(const Case& c, const Config& cfg, const Options& opt, std::optional<Masks>& masks) {
    ConfigResult r;
    r.config = cfg;
    auto d = describe(c, cfg, opt);
    if (!d) return d.error();
    const double t0 = cpu_seconds();
    auto s = build_render_scene(*d);
    if (!s) return s.error();
    r.build_cpu_s = cpu_seconds() - t0;
    r.ratio = lights_ratio(*s);
    r.lights = s->lights().empty() ? std::string("no lights (the sun stays in the map)")
                                   : std::to_string(s->lights().size()) + " light(s), E_sun:E_sky (horizontal) " + r.ratio;
    // The masks come from the first configuration with an extracted sun (its direction and
    // radius); every configuration of the case shares them.
    if (!masks && !s->lights().empty()) {
        uint32_t ground = 0;
        for (size_t i = 0; i < d->objects.size(); ++i)
            if (d->objects[i].name == "ground") ground = uint32_t(i);
        masks = shadow_masks(*s, ground, s->lights()[0], c);
    }
    auto ref = timed_render(*s, *d, opt.reference_spp, 1000, opt.threads, r.reference_cpu_s, true);
    if (!ref) return ref.error();
    r.cpu_per_spp = r.reference_cpu_s / opt.reference_spp;
    // c² = (mean over the region of one sample's variance) / (mean luminance)²: the expected
    // squared relative error of a 1-spp render, so rel. RMSE = c / sqrt(spp).
    for (int k = 0; k < 4; ++k) {
        const std::vector<uint8_t>& m = masks ? masks->region(k) : std::vector<uint8_t>{};
        double v = 0, y = 0, n = 0;
        for (size_t p = 0; p < ref->image.pixel_count(); ++p) {
            if (!m.empty() && !m[p]) continue;
            v += double(ref->luminance_variance[p]) * opt.reference_spp;
            y += luminance(ref->image, p);
            n += 1;
        }
        r.c_var[size_t(k)] = n > 0 && y > 0 ? std::sqrt(v / n) / (y / n) : 0;
    }
    r.reference = std::move(ref->image);
    if (cfg.truth) {
        double cpu = 0;
        auto other = timed_render(*s, *d, opt.reference_spp, 2000, opt.threads, cpu);
        if (!other) return other.error();
        r.independent = std::move(other->image);
    }
    for (int spp = 1; spp <= opt.max_spp; spp *= 2) {
        double cpu = 0;
        auto img = timed_render(*s, *d, spp, uint64_t(spp), opt.threads, cpu);
        if (!img) return img.error();
        for (int k = 0; k < 4; ++k)
            r.points[size_t(k)].push_back({spp, cpu, bench::relative_rmse(img->image, r.reference, masks ? masks->region(k) : std::vector<uint8_t>{})});
    }
    for (size_t k = 0; k < 4; ++k) r.fit[k] = bench::fit_inverse_sqrt(r.points[k], opt.reference_spp);
    r.measured_s = bench::interpolate_seconds_at(r.points[0], r.fit[0], opt.reference_spp, kNoiseTarget);
    RenderMetadata meta;
    meta.spp = opt.reference_spp;
    meta.seconds = r.reference_cpu_s;
    meta.seed = 1000;
    meta.scene_hash = d->hash;
    meta.scene_file = c.scene_file.filename().string();
    meta.threads = opt.threads;
    meta.max_depth = d->render.max_depth;
    meta.strategy = "mis";
    const fs::path exr = opt.out_dir / ("daylight_" + c.name + "_" + cfg.key + ".exr");
    if (auto ok = write_render_exr(r.reference, meta, exr); !ok) return ok.error();
    return r;
}

// Side-by-side panels with a label strip above each, the same exposure for all: the one that
// puts the median luminance of the last panel (c, or the truth) at 0.18.
Result<void> write_montage(const std::vector<ConfigResult>& rs, const fs::path& file) {
    if (rs.empty()) return {};
    const HdrImage& key = rs.back().reference;
    std::vector<double> y(key.pixel_count());
    for (size_t p = 0; p < y.size(); ++p) y[p] = luminance(key, p);
    const double median = std::max(upper_median(std::move(y)), 1e-12);
    ToneMapOptions tm;
    tm.exposure_ev = std::log2(0.18 / median);
    const int w = key.width, h = key.height, strip = 22;
    cv::Mat out(h + strip, w * int(rs.size()), CV_8UC3, cv::Scalar(32, 32, 32));
    for (size_t i = 0; i < rs.size(); ++i) {
        const std::vector<uint8_t> rgb = tone_map_srgb8(rs[i].reference, tm);
        cv::Mat panel(h, w, CV_8UC3, const_cast<uint8_t*>(rgb.data()));
        cv::Mat bgr;
        cv::cvtColor(panel, bgr, cv::COLOR_RGB2BGR);
        bgr.copyTo(out(cv::Rect(int(i) * w, strip, w, h)));
        cv::putText(out, rs[i].config.label, cv::Point(int(i) * w + 6, strip - 7), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                    cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    }
    if (!cv::imwrite(file.string(), out)) return unexpected(ErrorCode::Io, file.string() + ": could not write the montage PNG");
    return {};
}

// The generated sky of the clipped cases: type 12, sun at 30° in syferfontein's direction
// (φ = −35.9° from +x, compass 125.9°), so the same cameras see the shadow; 1024×512 like the
// 1k HDRIs. Writes the sky (the truth) and the sky clipped so that E_sun : E_sky drops to
// --clip-ratio into --out-dir; nullopt (with a message) when that fails.
struct GeneratedSky {
    fs::path clipped, truth;
};

std::optional<GeneratedSky> write_generated_sky(const Options& opt) {
    auto sky = model_clear_sky(30, 125.87, 1024);
    if (!sky) {
        std::fprintf(stderr, "generated sky: %s\n", sky.error().to_string().c_str());
        return std::nullopt;
    }
    auto level_or = saturation_level_for_ratio(sky->image, opt.clip_ratio);
    if (!level_or) {
        std::fprintf(stderr, "generated sky: %s\n", level_or.error().to_string().c_str());
        return std::nullopt;
    }
    const float level = *level_or;
    const HdrImage clipped = saturate_channels(sky->image, level);
    GeneratedSky out{opt.out_dir / "daylight_sky_clipped.exr", opt.out_dir / "daylight_sky_truth.exr"};
    ExrWriteOptions exact;
    exact.pixel_type = ExrPixelType::Float;  // half would round the sky to 3 digits
    for (const auto& [img, f] : {std::pair<const HdrImage*, fs::path>{&sky->image, out.truth},
                                 std::pair<const HdrImage*, fs::path>{&clipped, out.clipped}})
        if (auto ok = write_exr(*img, f, exact); !ok) {
            std::fprintf(stderr, "%s\n", ok.error().to_string().c_str());
            return std::nullopt;
        }
    const DaylightAvailability m = ies_daylight_availability(SkyClass::Clear, 30 * kRadPerDeg, 172);
    std::printf("generated sky: CIE type 12, sun h 30°, compass azimuth 125.87°, 1024x512; E_sun:E_sky true %.4f "
                "(IES clear-day model %.4f), clipped at %.4g (map units, every channel, the sun's disc is %.4g) -> "
                "found %.4f\n",
                found_ratio(sky->image), m.ratio(), double(level), sky->sun_luminance_cd_m2 / kRadianceEfficacyLmPerW,
                found_ratio(clipped));
    return out;
}

// The case called `name` (syf-sphere, syf-car, clip-sphere, clip-car) and its configurations:
// (a), (b), (c), and for the clipped sky the truth. nullopt for another name.
std::optional<Case> make_case(const std::string& name, const Options& opt, const GeneratedSky& sky,
                              std::vector<Config>& configs) {
    const Config a{"a", "(a) HDRI only", false, "none", false};
    const Config b{"b", "(b) extraction", true, "none", false};
    const Config cc{"c", "(c) extraction + correction", true, "model", false};
    const Config t{"truth", "unclipped sky (truth)", true, "none", true};
    Case c;
    c.name = name;
    const bool car = name.find("car") != std::string::npos;
    c.scene_file = opt.scenes_dir / (car ? "daylight_car.json" : "daylight_sphere.json");
    c.object_center = {0, 0, 0};
    c.r_in = car ? 3.0 : 1.5;
    c.r_out = car ? 7.0 : 4.0;
    configs = {a, b, cc};
    if (name.rfind("syf", 0) == 0) {
        c.hdri = fs::path(BRDFKIT_SHARED_DATA_DIR) / "hdri" / "syferfontein_18d_clear_1k.hdr";
        c.title = std::string(car ? "car" : "sphere") + " under syferfontein_18d_clear_1k";
    } else if (name.rfind("clip", 0) == 0) {
        c.hdri = sky.clipped;
        c.truth_hdri = sky.truth;
        c.title = std::string(car ? "car" : "sphere") + " under the clipped CIE type-12 sky";
        configs.push_back(t);
    } else {
        return std::nullopt;
    }
    return c;
}

// One configuration's noise study, times to 2 % and shadow contrast, as printed lines.
void print_config_result(const ConfigResult& r) {
    std::printf("-- %s: %s; build %.2f s CPU; reference %.1f s CPU\n", r.config.label.c_str(), r.lights.c_str(),
                r.build_cpu_s, r.reference_cpu_s);
    std::printf("   %6s %10s %10s %10s %10s %10s\n", "spp", "cpu_s", kRegions[0], kRegions[1], "lit", kRegions[3]);
    for (size_t j = 0; j < r.points[0].size(); ++j)
        std::printf("   %6d %10.3f %10.5f %10.5f %10.5f %10.5f\n", r.points[0][j].spp, r.points[0][j].seconds,
                    r.points[0][j].rel_rmse, r.points[1][j].rel_rmse, r.points[2][j].rel_rmse, r.points[3][j].rel_rmse);
    std::printf("   fit %.4f/sqrt(spp); 2 %% at %.1f spp = %.2f s CPU", r.fit[0].c, r.fit[0].spp_at(kNoiseTarget),
                r.fit[0].seconds_at(kNoiseTarget));
    if (r.measured_s) std::printf(" (interpolated %.2f s)", *r.measured_s);
    std::printf("; shadow contrast %.4f\n   2 %% in CPU s by region:", r.contrast);
    for (size_t k = 0; k < 4; ++k) std::printf(" %s %.2f (c %.3f)", kRegions[k], r.fit[k].seconds_at(kNoiseTarget), r.fit[k].c);
    std::printf("\n   2 %% in CPU s from the reference's variance (%.4f s/spp):", r.cpu_per_spp);
    for (size_t k = 0; k < 4; ++k)
        std::printf(" %s %.2f (c %.3f)", kRegions[k], std::pow(r.c_var[k] / kNoiseTarget, 2) * r.cpu_per_spp, r.c_var[k]);
    std::printf("\n");
}

// The case's table (docs/daylight.md): times to 2 %, CPU s from the reference's variance
// (c_var), relative to (b), then the study's fit for the image; for the clipped sky also the
// error of each reference against the truth's.
void print_case_table(const Case& c, const std::vector<ConfigResult>& rs, const Masks& masks) {
    const ConfigResult& ref_b = rs[1];
    std::printf("| %s | config | E_sun:E_sky | CPU s/spp | 2 %%: image | umbra | lit ground | object | image (study fit) | shadow contrast |",
                c.name.c_str());
    const bool clip = c.name.rfind("clip", 0) == 0;
    if (clip) std::printf(" error vs truth, same seed: image | umbra | other seed: image | umbra |");
    std::printf("\n");
    for (const ConfigResult& r : rs) {
        auto t2 = [&](const ConfigResult& x, size_t k) { return std::pow(x.c_var[k] / kNoiseTarget, 2) * x.cpu_per_spp; };
        std::printf("| | %s | %s | %.4f | %.1f (%.2fx) | %.1f (%.2fx) | %.1f (%.2fx) | %.1f (%.2fx) | %.1f | %.4f |",
                    r.config.label.c_str(), r.ratio.c_str(), r.cpu_per_spp, t2(r, 0), t2(r, 0) / t2(ref_b, 0), t2(r, 1),
                    t2(r, 1) / t2(ref_b, 1), t2(r, 2), t2(r, 2) / t2(ref_b, 2), t2(r, 3), t2(r, 3) / t2(ref_b, 3),
                    r.fit[0].seconds_at(kNoiseTarget), r.contrast);
        if (clip) {
            const HdrImage& truth = rs.back().reference;
            const HdrImage& other = rs.back().independent;
            std::printf(" %.4f | %.4f | %.4f | %.4f |", bench::relative_rmse(r.reference, truth),
                        bench::relative_rmse(r.reference, truth, masks.umbra), bench::relative_rmse(r.reference, other),
                        bench::relative_rmse(r.reference, other, masks.umbra));
        }
        std::printf("\n");
    }
    std::fflush(stdout);
}

// A case's configurations ((b) first: the masks come from its extracted sun; then in display
// order), their results and table, and with --png-dir the montage. 0, or the exit code.
int run_case(const Case& c, const std::vector<Config>& configs, const Options& opt) {
    std::printf("\n== %s: %s, %dx? px, reference %d spp, study 1..%d spp, %d thread(s)\n", c.name.c_str(),
                c.title.c_str(), opt.width, opt.reference_spp, opt.max_spp, opt.threads);
    std::optional<Masks> masks;
    std::vector<ConfigResult> rs(configs.size());
    const size_t order_b_first[] = {1, 0, 2, 3};
    for (size_t k = 0; k < configs.size(); ++k) {
        const size_t i = order_b_first[k];
        auto r = run_config(c, configs[i], opt, masks);
        if (!r) {
            std::fprintf(stderr, "%s %s: %s\n", c.name.c_str(), configs[i].key.c_str(), r.error().to_string().c_str());
            return 1;
        }
        rs[i] = std::move(*r);
    }
    if (!masks || masks->umbra_count == 0 || masks->lit_count == 0) {
        std::fprintf(stderr, "%s: no umbra or no lit ground in view (umbra %zu px, lit %zu px)\n", c.name.c_str(),
                     masks ? masks->umbra_count : size_t(0), masks ? masks->lit_count : size_t(0));
        return 1;
    }
    std::printf("masks: umbra %zu px, lit ground %zu px (ring %.1f-%.1f m)\n", masks->umbra_count, masks->lit_count,
                c.r_in, c.r_out);
    for (ConfigResult& r : rs) {
        r.contrast = shadow_contrast(r.reference, *masks);
        print_config_result(r);
    }
    print_case_table(c, rs, *masks);
    if (!opt.png_dir.empty()) {
        const fs::path png = opt.png_dir / ("daylight_render_" + c.name + ".png");
        if (auto ok = write_montage(rs, png); !ok) {
            std::fprintf(stderr, "%s\n", ok.error().to_string().c_str());
            return 1;
        }
        std::printf("wrote %s\n", png.string().c_str());
    }
    return 0;
}

int run(const Options& opt) {
    std::error_code ec;
    fs::create_directories(opt.out_dir, ec);
    if (!opt.png_dir.empty()) fs::create_directories(opt.png_dir, ec);
    GeneratedSky sky;
    const bool need_clip = std::any_of(opt.cases.begin(), opt.cases.end(), [](const std::string& n) { return n.rfind("clip", 0) == 0; });
    if (need_clip) {
        auto written = write_generated_sky(opt);
        if (!written) return 1;
        sky = *written;
    }
    for (const std::string& name : opt.cases) {
        std::vector<Config> configs;
        const std::optional<Case> c = make_case(name, opt, sky, configs);
        if (!c) {
            std::fprintf(stderr, "unknown case '%s' (syf-sphere, syf-car, clip-sphere, clip-car)\n", name.c_str());
            return 2;
        }
        if (const int status = run_case(*c, configs, opt); status != 0) return status;
    }
    return 0;
}

}  // namespace
}  // namespace brdfkit

int main(int argc, char** argv) {
    std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress through a pipe, line by line
    brdfkit::Options o;
    auto value = [&](const char* arg, const char* key) -> const char* {
        const size_t n = std::strlen(key);
        return std::strncmp(arg, key, n) == 0 ? arg + n : nullptr;
    };
    for (int i = 1; i < argc; ++i) {
        const char* v = nullptr;
        if ((v = value(argv[i], "--out-dir="))) o.out_dir = v;
        else if ((v = value(argv[i], "--scenes-dir="))) o.scenes_dir = v;
        else if ((v = value(argv[i], "--png-dir="))) o.png_dir = v;
        else if ((v = value(argv[i], "--reference-spp="))) o.reference_spp = std::atoi(v);
        else if ((v = value(argv[i], "--max-spp="))) o.max_spp = std::atoi(v);
        else if ((v = value(argv[i], "--width="))) o.width = std::atoi(v);
        else if ((v = value(argv[i], "--threads="))) o.threads = std::atoi(v);
        else if ((v = value(argv[i], "--clip-ratio="))) o.clip_ratio = std::atof(v);
        else if ((v = value(argv[i], "--cases="))) {
            o.cases.clear();
            std::stringstream ss(v);
            for (std::string s; std::getline(ss, s, ',');)
                if (!s.empty()) o.cases.push_back(s);
        } else if (std::strncmp(argv[i], "--benchmark_", 12) == 0) {
            // scripts/bench.sh passes Google Benchmark's options to every bench: not ours.
        } else {
            std::fprintf(stderr, "daylight_bench: unknown argument '%s' (see the comment at the top of bench/daylight_bench.cpp)\n",
                         argv[i]);
            return 2;
        }
    }
    if (o.out_dir.empty()) {
        // scripts/bench.sh runs every bench without arguments; the study is ~15 CPU minutes and
        // runs from scripts/daylight_renders.sh instead.
        std::printf("daylight_bench: the renders of docs/daylight.md; run scripts/daylight_renders.sh (needs --out-dir=DIR)\n");
        return 0;
    }
    if (o.reference_spp < 16 || o.max_spp < 1 || o.max_spp > o.reference_spp || o.width < 16 || o.width > 4096 ||
        o.threads < 0 || !(o.clip_ratio > 0 && o.clip_ratio < 100) || o.cases.empty()) {
        std::fprintf(stderr, "daylight_bench: need --reference-spp >= 16, 1 <= --max-spp <= reference, 16 <= --width <= 4096, "
                             "--threads >= 0, 0 < --clip-ratio < 100 and at least one case\n");
        return 2;
    }
    return brdfkit::run(o);
}
