// Speed of the per-sample hot paths: the (σ, ϑ, φ) mapping, table lookups per grid preset, MERL
// lookups and analytic paint evaluation. Run: scripts/bench.sh (results in docs/performance.md).
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/merl.h>

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

namespace brdfkit {
namespace {

std::vector<DirectionPair<double>> random_pairs(size_t n) {
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<DirectionPair<double>> pairs(n);
    for (auto& p : pairs) {
        p.wi = spherical_direction(std::acos(u(rng)), 2 * kPi * u(rng));
        p.wo = spherical_direction(std::acos(u(rng)), 2 * kPi * u(rng));
    }
    return pairs;
}

const std::vector<DirectionPair<double>>& pairs() {
    static const auto p = random_pairs(4096);
    return p;
}

void BM_ToSpecular(benchmark::State& state) {
    size_t k = 0;
    for (auto _ : state) {
        const auto& p = pairs()[k++ & 4095];
        benchmark::DoNotOptimize(to_specular(p.wi, p.wo));
    }
}
BENCHMARK(BM_ToSpecular);

void BM_FromSpecular(benchmark::State& state) {
    std::vector<SpecularCoordsd> coords;
    for (const auto& p : pairs()) coords.push_back(to_specular(p.wi, p.wo));
    size_t k = 0;
    for (auto _ : state) benchmark::DoNotOptimize(from_specular(coords[k++ & 4095]));
}
BENCHMARK(BM_FromSpecular);

const AnalyticBrdf& paint() {
    static const auto p = make_analytic_brdf("pearl-colorshift").value();
    return *p;
}

void BM_AnalyticPaintEval(benchmark::State& state) {
    size_t k = 0;
    for (auto _ : state) {
        const auto& p = pairs()[k++ & 4095];
        benchmark::DoNotOptimize(paint().eval(p.wi, p.wo));
    }
}
BENCHMARK(BM_AnalyticPaintEval);

// Arguments: the grid preset, and the interpolation (0 linear in f, 1 in log f: one exp a band more).
void BM_TableEval(benchmark::State& state) {
    const char* presets[] = {"fast", "balanced", "accurate"};
    const TableInterpolation interpolation = state.range(1) ? TableInterpolation::Log : TableInterpolation::Linear;
    const BrdfTable table =
        tabulate_function([](const Vec3d& wi, const Vec3d& wo) { return paint().eval(wi, wo); },
                          parse_table_grid(presets[state.range(0)]).value(), {}, {}, interpolation)
            .value();
    std::vector<SpecularCoordsd> coords;
    for (const auto& p : pairs()) coords.push_back(to_specular(p.wi, p.wo));
    float out[3];
    size_t k = 0;
    for (auto _ : state) {
        table.eval(coords[k++ & 4095], std::span<float>(out, 3));
        benchmark::DoNotOptimize(out);
    }
    state.SetLabel(std::string(presets[state.range(0)]) + (state.range(1) ? " log" : " linear"));
}
BENCHMARK(BM_TableEval)->ArgsProduct({{0, 1, 2}, {0, 1}});

void BM_MerlEval(benchmark::State& state) {
    static const MerlBrdf merl = merl_from_function(
        [](const Vec3d& wi, const Vec3d& wo) { return paint().eval(wi, wo); }, MerlPositions::Center);
    size_t k = 0;
    for (auto _ : state) {
        const auto& p = pairs()[k++ & 4095];
        benchmark::DoNotOptimize(merl.eval(p.wi, p.wo, MerlPositions::Center));
    }
}
BENCHMARK(BM_MerlEval);

void BM_MerlToTable(benchmark::State& state) {
    static const MerlBrdf merl = merl_from_function(
        [](const Vec3d& wi, const Vec3d& wo) { return paint().eval(wi, wo); }, MerlPositions::Center);
    const char* presets[] = {"fast", "balanced", "accurate"};
    const TableGrid grid = parse_table_grid(presets[state.range(0)]).value();
    for (auto _ : state) benchmark::DoNotOptimize(merl_to_table(merl, grid, MerlPositions::Center));
    state.SetLabel(presets[state.range(0)]);
}
BENCHMARK(BM_MerlToTable)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace brdfkit

BENCHMARK_MAIN();
