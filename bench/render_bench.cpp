// The path tracer's speed: rays per second of the full tracer against bare Embree queries
// (EmbreeScene::intersect/occluded, thin wrappers of rtcIntersect1/rtcOccluded1) on the same
// scene and the same ray set, recorded from the tracer itself — the ratio is the figure of
// merit (how much of the time is ray casting). Two scenes: a sphere on a ground plane under
// the syferfontein HDRI, and a ≥ 1M-triangle one (a 1024-segment sphere and a car body).
// All single-threaded, so the ratio does not depend on the machine's load balance.
//
// A second mode measures RMSE against time for a scene file (the Cycles comparison scene):
//   render_bench --rmse-study=scenes/cycles_comparison.json [--reference-spp=1024] [--threads=2]
// renders a reference at --reference-spp, then renders at 1, 2, 4, ... spp, and prints time,
// relative RMSE (RMS over all pixels and channels of the difference, divided by the mean of
// the reference) and the time to reach 2 % (fitted err = c / sqrt(spp), the reference's own
// noise c² / reference_spp removed in quadrature).
// Results: docs/performance.md.
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/scene.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/mesh.h>
#include <brdfkit/render/render_scene.h>

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace brdfkit {
namespace {

RenderScene build(bool million) {
    auto s = RenderScene::create().value();
    const int white = s.add_material(make_lambert_material({0.8, 0.8, 0.8}));
    const int gloss = s.add_material(make_analytic_material(std::make_shared<GgxBrdf>(GgxParams{0.1, 1.5, {1, 1, 1}})));
    TriangleMesh sphere = make_sphere(0.8, million ? 1024 : 128);
    transform_mesh(sphere, {1, 1, 1}, {0, 0, 0}, {0, 0, 0.8});
    (void)s.add_mesh(std::move(sphere), gloss);
    if (million) {
        TriangleMesh car = make_car_body({4.2, 1.8, 1.4}, 256);
        transform_mesh(car, {0.5, 0.5, 0.5}, {0, 0, 0.4}, {1.8, 0.5, 0});
        (void)s.add_mesh(std::move(car), gloss);
    }
    (void)s.add_mesh(make_plane(40, 40), white);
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

double relative_rmse(const HdrImage& a, const HdrImage& ref) {
    double s = 0, m = 0;
    for (size_t i = 0; i < ref.pixels.size(); ++i) {
        const double d = double(a.pixels[i]) - ref.pixels[i];
        s += d * d;
        m += ref.pixels[i];
    }
    const double n = double(ref.pixels.size());
    return std::sqrt(s / n) / (m / n);
}

int rmse_study(const std::string& file, int reference_spp, int threads) {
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
    RenderOptions o;
    o.max_depth = desc->render.max_depth;
    o.rr_depth = desc->render.rr_depth;
    o.threads = threads;
    o.seed = 1000;
    o.spp = reference_spp;
    auto ref = render(*s, o);
    std::printf("reference: %d spp in %.1f s (%s)\n", reference_spp, ref->stats.seconds, ref->stats.to_string().c_str());
    std::printf("%6s %9s %12s %14s\n", "spp", "time_s", "rel_rmse", "Msamples/s");
    double sum_c2 = 0, sum_t = 0;
    int n = 0;
    for (int spp = 1; spp <= std::max(1, reference_spp / 16); spp *= 2) {
        o.seed = uint64_t(spp);
        o.spp = spp;
        auto r = render(*s, o);
        const double e = relative_rmse(r->image, ref->image);
        std::printf("%6d %9.3f %12.5f %14.3f\n", spp, r->stats.seconds, e,
                    double(r->stats.camera_samples) / r->stats.seconds / 1e6);
        // err² = c²/spp + c²/ref_spp: c² from each point; time per spp from each point.
        sum_c2 += e * e / (1.0 / spp + 1.0 / reference_spp);
        sum_t += r->stats.seconds / spp;
        ++n;
    }
    const double c = std::sqrt(sum_c2 / n), t_spp = sum_t / n;
    const double spp_2 = (c / 0.02) * (c / 0.02);
    std::printf("fit: rel_rmse = %.4f / sqrt(spp); 2 %% at %.1f spp = %.2f s (%.3f s per spp, %d threads)\n", c, spp_2,
                spp_2 * t_spp, t_spp, ref->stats.threads);
    return 0;
}

}  // namespace
}  // namespace brdfkit

int main(int argc, char** argv) {
    std::string study;
    int reference_spp = 1024, threads = 0;
    std::vector<char*> rest;
    for (int i = 0; i < argc; ++i) {
        if (std::strncmp(argv[i], "--rmse-study=", 13) == 0) study = argv[i] + 13;
        else if (std::strncmp(argv[i], "--reference-spp=", 16) == 0) reference_spp = std::atoi(argv[i] + 16);
        else if (std::strncmp(argv[i], "--threads=", 10) == 0) threads = std::atoi(argv[i] + 10);
        else rest.push_back(argv[i]);
    }
    if (!study.empty()) return brdfkit::rmse_study(study, std::max(16, reference_spp), threads);
    int n = int(rest.size());
    benchmark::Initialize(&n, rest.data());
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
