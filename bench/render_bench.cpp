// The path tracer's speed: rays per second of the full tracer against bare Embree queries
// (EmbreeScene::intersect/occluded, thin wrappers of rtcIntersect1/rtcOccluded1) on the same
// scene and the same ray set, recorded from the tracer itself — the ratio is the figure of
// merit (how much of the time is ray casting). Two scenes: a sphere on a ground plane under
// the syferfontein HDRI, and a ≥ 1M-triangle one (a 1024-segment sphere and a car body).
// All single-threaded, so the ratio does not depend on the machine's load balance.
// On a shared machine use `render_bench --ratio=ROUNDS`: the two timed alternately in thread
// CPU time, the median ratio of the rounds (ratio_study below).
//
// A second mode measures RMSE against time for a scene file (the Cycles comparison scene):
//   render_bench --rmse-study=scenes/cycles_comparison.json [--reference-spp=1024] [--threads=2]
//                [--max-spp=N (default reference/4)] [--independent]
// renders a reference at --reference-spp (two independent halves, which measure its own
// noise), then renders at 1, 2, 4, ..., max spp, and prints wall and CPU time, relative RMSE
// (RMS over all pixels and channels of the difference, divided by the mean of the reference;
// rmse_study.h), the same with the reference's own noise removed in quadrature, and the time
// to reach 2 % interpolated between the points that bracket it. --independent renders with
// independent PCG32 numbers instead of the stratified PathSampler (RenderOptions::stratified).
// Both modes take --json=FILE: the printed numbers, machine-readable, for bench/run (which writes
// the tables of docs/performance.md).
// Results: docs/performance.md.
#include <brdfkit/core/statistics.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/scene.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/mesh.h>
#include <brdfkit/render/render_scene.h>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include "../render/src/ray_recording.h"  // internal: the tracer's rays, for the bare-Embree run
#include "rmse_study.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace brdfkit {
namespace {

using internal::record_rays;
using internal::RecordedRay;

// Triangles of each benchmark scene (reported, not measured).
size_t g_triangles[2] = {0, 0};

RenderScene build(bool million) {
    auto s = RenderScene::create().value();
    size_t& triangles = g_triangles[million ? 1 : 0];
    const int white = s.add_material(make_lambert_material({0.8, 0.8, 0.8}));
    const int gloss = s.add_material(make_analytic_material(std::make_shared<GgxBrdf>(GgxParams{0.1, 1.5, {1, 1, 1}})));
    TriangleMesh sphere = make_sphere(0.8, million ? 1024 : 128);
    transform_mesh(sphere, {1, 1, 1}, {0, 0, 0}, {0, 0, 0.8});
    triangles += sphere.triangle_count();
    (void)s.add_mesh(std::move(sphere), gloss);
    if (million) {
        TriangleMesh car = make_car_body({4.2, 1.8, 1.4}, 256);
        transform_mesh(car, {0.5, 0.5, 0.5}, {0, 0, 0.4}, {1.8, 0.5, 0});
        triangles += car.triangle_count();
        (void)s.add_mesh(std::move(car), gloss);
    }
    TriangleMesh ground = make_plane(40, 40);
    triangles += ground.triangle_count();
    (void)s.add_mesh(std::move(ground), white);
    auto img = read_hdr_image(std::string(BRDFKIT_SHARED_DATA_DIR) + "/hdri/syferfontein_18d_clear_1k.hdr");
    if (img) s.set_environment(Environment::from_image(*img, 0, 1).value());
    s.set_camera(PinholeCamera({0, -6, 2}, {0, 0, 0.8}, {0, 0, 1}, 0.53, 160, 120));
    (void)s.commit();
    return s;
}

const RenderScene& scene(bool million) {
    static const RenderScene small = build(false);
    static const RenderScene big = build(true);
    return million ? big : small;
}

void BM_Tracer(benchmark::State& state) {
    const RenderScene& s = scene(state.range(0) != 0);
    RenderOptions o;
    o.spp = 2;
    o.threads = 1;
    int64_t rays = 0;
    for (auto _ : state) {
        auto r = render(s, o);
        rays += r->stats.rays;
        benchmark::DoNotOptimize(r->image.pixels.data());
    }
    state.counters["rays_per_s"] = benchmark::Counter(double(rays), benchmark::Counter::kIsRate);
    state.SetLabel(state.range(0) ? "sphere 1M + car + ground" : "sphere + ground");
}
BENCHMARK(BM_Tracer)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_BareEmbree(benchmark::State& state) {
    const RenderScene& s = scene(state.range(0) != 0);
    RenderOptions o;
    o.spp = 2;
    // The rays the tracer casts for 2 samples of every pixel, in its order.
    static std::vector<RecordedRay> recorded[2];
    auto& rays = recorded[state.range(0) != 0];
    if (rays.empty()) rays = record_rays(s, o, int64_t(s.camera().width()) * s.camera().height() * 2);
    int64_t n = 0;
    for (auto _ : state) {
        for (const RecordedRay& r : rays) {
            if (r.shadow) {
                benchmark::DoNotOptimize(s.embree().occluded(r.origin, r.direction, r.t_near, r.t_far));
            } else {
                benchmark::DoNotOptimize(s.embree().intersect(r.origin, r.direction, r.t_near, r.t_far));
            }
        }
        n += int64_t(rays.size());
    }
    state.counters["rays_per_s"] = benchmark::Counter(double(n), benchmark::Counter::kIsRate);
    state.counters["rays"] = double(rays.size());
    state.SetLabel(state.range(0) ? "sphere 1M + car + ground" : "sphere + ground");
}
BENCHMARK(BM_BareEmbree)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

using bench::cpu_seconds;

std::string load_average() {
    std::string s;
    if (FILE* f = std::fopen("/proc/loadavg", "r")) {
        char buf[128] = {};
        if (std::fgets(buf, sizeof buf, f)) s = buf;
        std::fclose(f);
    }
    while (!s.empty() && s.back() == '\n') s.pop_back();
    return s.empty() ? "?" : s;
}

// --json=FILE: false (with a message) when it cannot be written.
bool write_json(const nlohmann::json& j, const std::string& path) {
    if (path.empty()) return true;
    std::ofstream out(path);
    out << j.dump(1) << '\n';
    if (!out) std::fprintf(stderr, "render_bench: could not write %s\n", path.c_str());
    return bool(out);
}

double thread_cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// The figure of merit on a shared machine: the tracer and bare Embree timed alternately on
// the calling thread (threads = 1 runs the tiles there), `rounds` times, in thread CPU
// seconds; the median of the per-round ratios (bare rays/s ÷ tracer rays/s) is robust to the
// other processes' load, which slows both alike within a round.
int ratio_study(int rounds, const std::string& json_path) {
    nlohmann::json j = {{"mode", "ratio"}, {"rounds", rounds}, {"load_start", load_average()}, {"scenes", nlohmann::json::array()}};
    std::printf("load average at start: %s\n", load_average().c_str());
    for (int big = 0; big < 2; ++big) {
        const RenderScene& s = scene(big != 0);
        RenderOptions o;
        o.spp = 2;
        o.threads = 1;
        const std::vector<RecordedRay> rays = record_rays(s, o, int64_t(s.camera().width()) * s.camera().height() * 2);
        std::vector<double> ratios, tracer_rate, bare_rate;
        for (int k = 0; k < rounds; ++k) {
            double t0 = thread_cpu_seconds();
            auto r = render(s, o);
            const double t_tracer = thread_cpu_seconds() - t0;
            const int64_t n_tracer = r->stats.rays;
            t0 = thread_cpu_seconds();
            int hits = 0;
            for (int rep = 0; rep < 3; ++rep)
                for (const RecordedRay& q : rays)
                    hits += q.shadow ? int(s.embree().occluded(q.origin, q.direction, q.t_near, q.t_far))
                                     : int(s.embree().intersect(q.origin, q.direction, q.t_near, q.t_far).hit);
            const double t_bare = (thread_cpu_seconds() - t0) / 3;
            benchmark::DoNotOptimize(hits);
            tracer_rate.push_back(double(n_tracer) / t_tracer);
            bare_rate.push_back(double(rays.size()) / t_bare);
            ratios.push_back(tracer_rate.back() / bare_rate.back());
        }
        std::printf("%-26s %zu rays: tracer %.3f M rays/s, bare Embree %.3f M rays/s (CPU-time medians); ratio median %.3f "
                    "(min %.3f, max %.3f, %d rounds)\n",
                    big ? "sphere 1M + car + ground" : "sphere + ground", rays.size(), upper_median(tracer_rate) / 1e6,
                    upper_median(bare_rate) / 1e6, upper_median(ratios), *std::min_element(ratios.begin(), ratios.end()),
                    *std::max_element(ratios.begin(), ratios.end()), rounds);
        j["scenes"].push_back({{"scene", big ? "sphere 1M + car + ground" : "sphere + ground"},
                               {"triangles", g_triangles[big]},
                               {"rays", rays.size()},
                               {"tracer_rays_per_cpu_s", upper_median(tracer_rate)},
                               {"bare_embree_rays_per_cpu_s", upper_median(bare_rate)},
                               {"ratio_median", upper_median(ratios)},
                               {"ratio_min", *std::min_element(ratios.begin(), ratios.end())},
                               {"ratio_max", *std::max_element(ratios.begin(), ratios.end())}});
    }
    std::printf("load average at end: %s\n", load_average().c_str());
    j["load_end"] = load_average();
    return write_json(j, json_path) ? 0 : 1;
}

struct TimedRender {
    RenderResult result;
    double cpu_s = 0;
};

TimedRender timed_render(const RenderScene& s, const RenderOptions& o) {
    const double c0 = cpu_seconds();
    auto r = render(s, o);
    const double c1 = cpu_seconds();
    if (!r) {
        std::fprintf(stderr, "render failed: %s\n", r.error().to_string().c_str());
        std::exit(1);
    }
    return {std::move(*r), c1 - c0};
}

// The reference is the mean of two independent halves (seeds 1000 and 2000), so its own noise
// is measured rather than assumed: E|A − B|² = 2 e_half², and the mean's error is e_half/√2.
// Each study render's own error is then sqrt(err² − e_ref²), whatever the convergence rate
// (stratified samples converge faster than 1/sqrt(spp), so a c/sqrt(spp) fit would be wrong).
// The time to 2 % is interpolated (log-log) between the study points that bracket it.
int rmse_study(const std::string& file, int reference_spp, int max_spp, int threads, bool stratified,
               const std::string& json_path) {
    auto desc = read_scene(file);
    if (!desc) {
        std::fprintf(stderr, "%s\n", desc.error().to_string().c_str());
        return 1;
    }
    auto s = build_render_scene(*desc);
    if (!s) {
        std::fprintf(stderr, "%s\n", s.error().to_string().c_str());
        return 1;
    }
    std::printf("%s: %s samples, load average at start: %s\n", file.c_str(),
                stratified ? "stratified (PathSampler Sobol')" : "independent (PCG32)", load_average().c_str());
    RenderOptions o;
    o.max_depth = desc->render.max_depth;
    o.rr_depth = desc->render.rr_depth;
    o.threads = threads;
    o.stratified = stratified;
    o.spp = reference_spp / 2;
    o.seed = 1000;
    const TimedRender a = timed_render(*s, o);
    o.seed = 2000;
    const TimedRender b = timed_render(*s, o);
    HdrImage ref = a.result.image;
    for (size_t i = 0; i < ref.pixels.size(); ++i) ref.pixels[i] = 0.5f * (a.result.image.pixels[i] + b.result.image.pixels[i]);
    const double e_ref = bench::relative_rmse(a.result.image, b.result.image) / 2;
    std::printf("reference: 2 x %d spp, %.1f s wall, %.1f s CPU; its own rel. RMSE %.5f (%s)\n", reference_spp / 2,
                a.result.stats.seconds + b.result.stats.seconds, a.cpu_s + b.cpu_s, e_ref, a.result.stats.to_string().c_str());
    nlohmann::json j = {{"mode", "rmse-study"},
                        {"scene", std::filesystem::path(file).filename().string()},
                        {"samples", stratified ? "stratified" : "independent"},
                        {"load_start", load_average()},
                        {"reference_spp", 2 * (reference_spp / 2)},
                        {"reference_wall_s", a.result.stats.seconds + b.result.stats.seconds},
                        {"reference_cpu_s", a.cpu_s + b.cpu_s},
                        {"reference_own_rel_rmse", e_ref},
                        {"threads", a.result.stats.threads},
                        {"width", ref.width},
                        {"height", ref.height},
                        {"points", nlohmann::json::array()}};
    std::printf("%6s %9s %9s %12s %12s %14s\n", "spp", "wall_s", "cpu_s", "rel_rmse", "own_rmse", "Msamples/s");
    std::vector<bench::RmsePoint> wall, cpu;
    for (int spp = 1; spp <= max_spp; spp *= 2) {
        o.seed = uint64_t(spp);
        o.spp = spp;
        const TimedRender r = timed_render(*s, o);
        const double e = bench::relative_rmse(r.result.image, ref);
        const double own = std::sqrt(std::max(e * e - e_ref * e_ref, 0.0));
        std::printf("%6d %9.3f %9.3f %12.5f %12.5f %14.3f\n", spp, r.result.stats.seconds, r.cpu_s, e, own,
                    double(r.result.stats.camera_samples) / r.result.stats.seconds / 1e6);
        j["points"].push_back({{"spp", spp}, {"wall_s", r.result.stats.seconds}, {"cpu_s", r.cpu_s}, {"rel_rmse", e},
                               {"own_rel_rmse", own}});
        wall.push_back({spp, r.result.stats.seconds, e});
        cpu.push_back({spp, r.cpu_s, e});
    }
    // interpolate_seconds_at removes fit.c² / reference_spp from each point: set c so that this
    // is the measured e_ref².
    bench::RmseFit share;
    share.c = e_ref * std::sqrt(double(reference_spp));
    const auto t_wall = bench::interpolate_seconds_at(wall, share, reference_spp, 0.02);
    const auto t_cpu = bench::interpolate_seconds_at(cpu, share, reference_spp, 0.02);
    const int n = a.result.stats.threads;
    j["load_end"] = load_average();
    j["to_2_percent"] = nullptr;
    if (t_wall && t_cpu) {
        // The spp at 2 % by the same log-log interpolation, with spp as the cost.
        std::vector<bench::RmsePoint> by_spp = wall;
        for (auto& p : by_spp) p.seconds = p.spp;
        const auto spp_2 = bench::interpolate_seconds_at(by_spp, share, reference_spp, 0.02);
        j["to_2_percent"] = {{"spp", spp_2 ? *spp_2 : 0.0}, {"wall_s", *t_wall}, {"cpu_s", *t_cpu}, {"cores", n}};
    }
    if (t_wall && t_cpu)
        std::printf("2 %% rel. RMSE: %.2f s wall (%d threads, load average now %s); %.2f s CPU = %.2f s on %d cores\n", *t_wall, n,
                    load_average().c_str(), *t_cpu, *t_cpu / n, n);
    else
        std::printf("2 %% rel. RMSE not bracketed by the study (raise --max-spp)\n");
    return write_json(j, json_path) ? 0 : 1;
}

}  // namespace
}  // namespace brdfkit

int main(int argc, char** argv) {
    std::string study, json_path;
    int reference_spp = 1024, threads = 0, max_spp = 0, ratio_rounds = 0;
    bool stratified = true;
    std::vector<char*> rest;
    for (int i = 0; i < argc; ++i) {
        if (std::strncmp(argv[i], "--rmse-study=", 13) == 0) study = argv[i] + 13;
        else if (std::strncmp(argv[i], "--reference-spp=", 16) == 0) reference_spp = std::atoi(argv[i] + 16);
        else if (std::strncmp(argv[i], "--threads=", 10) == 0) threads = std::atoi(argv[i] + 10);
        else if (std::strncmp(argv[i], "--max-spp=", 10) == 0) max_spp = std::atoi(argv[i] + 10);
        else if (std::strcmp(argv[i], "--independent") == 0) stratified = false;
        else if (std::strncmp(argv[i], "--ratio=", 8) == 0) ratio_rounds = std::atoi(argv[i] + 8);
        else if (std::strncmp(argv[i], "--json=", 7) == 0) json_path = argv[i] + 7;
        else rest.push_back(argv[i]);
    }
    if (ratio_rounds > 0) return brdfkit::ratio_study(ratio_rounds, json_path);
    if (!study.empty()) {
        reference_spp = std::max(16, reference_spp);
        return brdfkit::rmse_study(study, reference_spp, max_spp > 0 ? max_spp : reference_spp / 4, threads, stratified,
                                   json_path);
    }
    int n = int(rest.size());
    benchmark::Initialize(&n, rest.data());
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
