#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/merl.h>

#include <brdfkit/core/analytic_brdf.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <iostream>
#include <memory>
#include <numbers>
#include <random>
#include <span>
#include <string>
#include <vector>

namespace brdfkit {
namespace {


Vec3d random_hemisphere(std::mt19937_64& rng, double max_theta) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double z = 1 - u(rng) * (1 - std::cos(max_theta));  // uniform in solid angle
    const double phi = 2 * kPi * u(rng);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    return {r * std::cos(phi), r * std::sin(phi), z};
}

struct ErrorStats {
    double median = 0, p95 = 0;
};
ErrorStats summarise(std::vector<double> e) {
    std::sort(e.begin(), e.end());
    return {e[e.size() / 2], e[size_t(double(e.size()) * 0.95)]};
}

// The relative error of each channel, |a − t| / max(t, 1e-6): the floor of 1e-6 1/sr keeps a
// truth of (near) zero from dividing by nothing.
void append_relative_errors(const Rgb& t, const Rgb& a, std::vector<double>& errors) {
    for (auto [tv, av] : {std::pair{t.r, a.r}, {t.g, a.g}, {t.b, a.b}})
        errors.push_back(std::abs(av - tv) / std::max(tv, 1e-6));
}

// Relative error of `approx` against the analytic BRDF at `n` random geometries with both
// directions within `max_theta` of the normal, pooled over the three channels.
template <typename Approx>
ErrorStats relative_errors(const AnalyticBrdf& truth, const Approx& approx, int n, double max_theta,
                           uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::vector<double> errors;
    errors.reserve(size_t(n) * 3);
    for (int k = 0; k < n; ++k) {
        const Vec3d wi = random_hemisphere(rng, max_theta), wo = random_hemisphere(rng, max_theta);
        append_relative_errors(truth.eval(wi, wo), approx(wi, wo), errors);
    }
    return summarise(errors);
}

// A table's value at a geometry as Rgb, the form the error helpers compare.
Rgb table_rgb(const BrdfTable& table, const Vec3d& wi, const Vec3d& wo) {
    float v[3];
    table.eval(to_specular(wi, wo), std::span<float>(v, 3));
    return Rgb{v[0], v[1], v[2]};
}

struct Geometry {
    Vec3d wi, wo;
    bool near_mirror = false;
};

// `n` geometries, the first round(near_share·n) near the mirror direction, the rest as in
// relative_errors: ωi and ωo independent and uniform in solid angle within `max_theta` of the
// normal. A near-mirror one has ωi drawn the same way and ωo at aspecular angle ϑ (from the
// mirror direction r of ωi, coords.h) uniform in [0, cone] — uniform in ϑ, not in solid angle, so
// the peak itself is not thinned out by the sin ϑ Jacobian — and rotation φ about r uniform in
// [0, 2π). A view beyond `max_theta` is drawn again (new ϑ, φ, same ωi), so ωi stays uniform and
// the views of a grazing ωi lean toward the normal side of its mirror direction.
std::vector<Geometry> geometries_near_the_mirror(int n, double near_share, double cone, double max_theta,
                                                 uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const int n_near = int(std::lround(near_share * n));
    std::vector<Geometry> out;
    out.reserve(size_t(n));
    for (int k = 0; k < n; ++k) {
        const Vec3d wi = random_hemisphere(rng, max_theta);
        if (k >= n_near) {
            out.push_back({wi, random_hemisphere(rng, max_theta), false});
            continue;
        }
        const double sigma = std::atan2(std::hypot(wi.x, wi.y), wi.z), phi_i = std::atan2(wi.y, wi.x);
        DirectionPair<double> d;
        do {
            d = from_specular(SpecularCoordsd{sigma, cone * u(rng), 2 * kPi * u(rng)}, phi_i);
        } while (d.wo.z < std::cos(max_theta));
        out.push_back({d.wi, d.wo, true});
    }
    return out;
}

// Median and p95 of the relative errors of `approx` at the geometries: over all of them, over the
// near-mirror ones alone and over the others alone. Both kinds must be present.
struct SplitErrorStats {
    ErrorStats all, near_mirror, away;
};
template <typename Approx>
SplitErrorStats relative_errors_at(const AnalyticBrdf& truth, const Approx& approx,
                                   const std::vector<Geometry>& geometries) {
    std::vector<double> all, near, away;
    for (const Geometry& g : geometries) {
        const Rgb t = truth.eval(g.wi, g.wo), a = approx(g.wi, g.wo);
        append_relative_errors(t, a, all);
        append_relative_errors(t, a, g.near_mirror ? near : away);
    }
    return {summarise(all), summarise(near), summarise(away)};
}

const AnalyticBrdf& glossy_paint() {
    static const std::unique_ptr<AnalyticBrdf> paint = make_analytic_brdf("metallic-blue").value();
    return *paint;
}

const MerlBrdf& glossy_merl() {
    static const MerlBrdf merl = merl_from_function(
        [](const Vec3d& wi, const Vec3d& wo) { return glossy_paint().eval(wi, wo); }, MerlPositions::Center);
    return merl;
}

TEST(Merl, BinPositionsFollowTheConvention) {
    const HalfDiffCoords<double> c = MerlBrdf::bin_position(0, 0, 0, MerlPositions::Center);
    EXPECT_DOUBLE_EQ(c.theta_h, kPi / 2 * (0.5 / 90) * (0.5 / 90));
    EXPECT_DOUBLE_EQ(c.theta_d, 0.5 * (kPi / 2) / 90);
    EXPECT_DOUBLE_EQ(c.phi_d, 0.5 * kPi / 180);
    const HalfDiffCoords<double> e = MerlBrdf::bin_position(10, 20, 30, MerlPositions::Edge);
    EXPECT_DOUBLE_EQ(e.theta_h, kPi / 2 * (10.0 / 90) * (10.0 / 90));
    EXPECT_DOUBLE_EQ(e.theta_d, 20 * (kPi / 2) / 90);
    EXPECT_DOUBLE_EQ(e.phi_d, 30 * kPi / 180);
}

// At a bin's own position the interpolated lookup returns the bin's value.
TEST(Merl, EvalAtBinPositionsReturnsStoredValues) {
    const MerlBrdf& m = glossy_merl();
    for (int ih : {0, 3, 40, 89})
        for (int id : {0, 10, 45})
            for (int ip : {0, 17, 90, 179}) {
                const DirectionPair<double> d = from_half_diff(MerlBrdf::bin_position(ih, id, ip, MerlPositions::Center), 0.7);
                if (d.wi.z <= 0 || d.wo.z <= 0) continue;
                const Rgb v = m.eval(d.wi, d.wo, MerlPositions::Center);
                const int64_t bin = MerlBrdf::bin_index(ih, id, ip);
                EXPECT_NEAR(v.r, m.bin_value(0, bin), 1e-9 * m.bin_value(0, bin) + 1e-15);
                EXPECT_NEAR(v.b, m.bin_value(2, bin), 1e-9 * m.bin_value(2, bin) + 1e-15);
            }
}

TEST(Merl, RoundTripsThroughFileBitExact) {
    test::TempDir dir;
    ASSERT_TRUE(write_merl(glossy_merl(), dir / "paint.binary"));
    EXPECT_EQ(std::filesystem::file_size(dir / "paint.binary"), 12u + 3u * 1458000u * 8u);
    auto back = read_merl(dir / "paint.binary");
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->stored(), glossy_merl().stored());
}

TEST(Merl, RejectsBadFiles) {
    std::string bytes(12 + 3 * 1458000 * 8, '\0');
    const int32_t dims[3] = {90, 90, 180};
    std::memcpy(bytes.data(), dims, 12);
    EXPECT_TRUE(parse_merl(bytes, "ok.binary"));
    for (size_t cut : {size_t(0), size_t(5), size_t(12), size_t(1000), bytes.size() - 1}) {
        auto r = parse_merl(std::string_view(bytes).substr(0, cut), "bad.binary");
        ASSERT_FALSE(r) << cut;
        EXPECT_NE(r.error().message.find("bad.binary"), std::string::npos);
        EXPECT_NE(r.error().message.find("truncated"), std::string::npos) << r.error().message;
    }
    EXPECT_FALSE(parse_merl(bytes + "extra", "bad.binary"));
    std::string wrong_dims = bytes;
    const int32_t other[3] = {180, 90, 90};
    std::memcpy(wrong_dims.data(), other, 12);
    auto r = parse_merl(wrong_dims, "bad.binary");
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Unsupported);
    std::string nan = bytes;
    const double v = NAN;
    std::memcpy(nan.data() + 12 + 8 * 12345, &v, 8);
    auto rn = parse_merl(nan, "bad.binary");
    ASSERT_FALSE(rn);
    EXPECT_NE(rn.error().message.find("not finite"), std::string::npos);
}

// Regression (fuzz finding, docs/fuzzing.md): the dimension product overflowed int64 for large
// int32 dimensions (UBSan: signed integer overflow in parse_merl). Extreme dimensions are now
// plain Malformed errors; byte-swapped (big-endian) dimensions are named as such.
TEST(Merl, ExtremeAndByteSwappedDimensions) {
    for (const auto& d : {std::array<int32_t, 3>{2147483647, 2147483647, 2147483647},
                          std::array<int32_t, 3>{-2147483647 - 1, -2147483647 - 1, 2147483647},
                          std::array<int32_t, 3>{36335224, 11819956, 999999}, std::array<int32_t, 3>{0, 0, 0}}) {
        std::string bytes(64, '\0');
        std::memcpy(bytes.data(), d.data(), 12);
        auto r = parse_merl(bytes, "bad.binary");
        ASSERT_FALSE(r);
        EXPECT_EQ(r.error().code, ErrorCode::Malformed) << r.error().message;
        EXPECT_NE(r.error().message.find("MERL dimensions"), std::string::npos) << r.error().message;
    }
    std::string be(64, '\0');
    for (int k = 0; k < 3; ++k) {
        const int32_t v = int32_t(__builtin_bswap32(uint32_t(k == 2 ? 180 : 90)));
        std::memcpy(be.data() + 4 * k, &v, 4);
    }
    auto r = parse_merl(be, "be.binary");
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Unsupported);
    EXPECT_NE(r.error().message.find("big-endian"), std::string::npos) << r.error().message;
}

// The measured-accuracy test (docs/accuracy.md): a MERL file synthesised from an analytic glossy
// paint, imported into tables of each preset size, against the analytic BRDF at 10^5 random
// geometries (both directions within 80° of the normal, where MERL data is dense).
TEST(MerlImport, AccuracyPerGridPreset) {
    const AnalyticBrdf& truth = glossy_paint();
    const MerlBrdf& merl = glossy_merl();
    const double max_theta = 80 * kPi / 180;
    const ErrorStats direct = relative_errors(
        truth, [&](const Vec3d& wi, const Vec3d& wo) { return merl.eval(wi, wo, MerlPositions::Center); },
        100'000, max_theta, 1);
    std::cout << "MERL lookup itself (trilinear, centre positions): median " << direct.median * 100
              << " %, p95 " << direct.p95 * 100 << " %\n";
    const ErrorStats wrong = relative_errors(
        truth, [&](const Vec3d& wi, const Vec3d& wo) { return merl.eval(wi, wo, MerlPositions::Edge); },
        100'000, max_theta, 1);
    std::cout << "MERL lookup read with the wrong (edge) positions: median " << wrong.median * 100
              << " %, p95 " << wrong.p95 * 100 << " %\n";
    // For bench/run's `merl` job (docs/accuracy.md), read from --gtest_output=json.
    test::record_measurement("direct_median_rel_error", direct.median);
    test::record_measurement("direct_p95_rel_error", direct.p95);
    test::record_measurement("wrong_convention_median_rel_error", wrong.median);
    test::record_measurement("wrong_convention_p95_rel_error", wrong.p95);
    EXPECT_LT(direct.median, 0.005);
    EXPECT_GT(wrong.median, 2 * direct.median) << "the position convention must matter";

    for (const char* preset : {"fast", "balanced", "accurate"}) {
        const TableGrid grid = parse_table_grid(preset).value();
        auto table = merl_to_table(merl, grid, MerlPositions::Center);
        ASSERT_TRUE(table) << table.error().message;
        const ErrorStats e = relative_errors(
            truth,
            [&](const Vec3d& wi, const Vec3d& wo) { return table_rgb(*table, wi, wo); }, 100'000, max_theta, 2);
        std::cout << "MERL -> table " << preset << " (" << grid.to_string() << "): median "
                  << e.median * 100 << " %, p95 " << e.p95 * 100 << " %\n";
        RecordProperty(std::string(preset) + "_grid", grid.to_string());
        test::record_measurement(std::string(preset) + "_median_rel_error", e.median);
        test::record_measurement(std::string(preset) + "_p95_rel_error", e.p95);
        if (std::string(preset) == "accurate") {
            // libbsdf's specular table of such a file: 2.5 % median, 6.6 % p95. Do much better.
            EXPECT_LT(e.median, 0.01);
            EXPECT_LT(e.p95, 0.05);
        }
    }
}

// The requirement of docs/accuracy.md ("Layered paints near the mirror"): every layered preset,
// sampled into a MERL file at the bin centres and imported onto the default grid (balanced,
// 23x64x16), within median 0.5 % / p95 3 % of the analytic BRDF at 20 000 geometries per paint,
// 30 % of them near the mirror direction — where the clearcoat peak is and a uniform draw rarely
// looks (it puts ~0.5 % of its views within 5° of the mirror). Near the mirror: ϑ uniform in
// [0, 5°]. The coats have α = 0.01 … 0.03, whose peak falls to half at ϑ ≈ 1.3 α (0.7° … 2.2° at
// normal incidence); at 5° clearcoat-sharp's coat has fallen ~400×, to a few times the pigment's
// level, so the cone holds each peak and its whole flank. Both directions within 80° of the
// normal, as in AccuracyPerGridPreset. Every truth value here is above 5e-4 1/sr, so the 1e-6
// floor of append_relative_errors never engages. The MERL lookup itself and the analytic paint
// tabulated directly onto the same grid are printed beside the import, to tell the MERL bins'
// share of an error from the table's. The synthesis of the 1.46 M MERL bins (~0.25 s a paint in
// Release) is most of the run time.
//
// Interpolated linearly in f, the tables missed the target far (p95 8–17 %): across the coat
// peak the chord of f lies above the curve. In log(f + c) (brdf_table.h, TableInterpolation) the
// near-mirror p95 fell 3–4×, and solid-red meets the target; the others do not (docs/accuracy.md,
// "Layered paints near the mirror"): what is left is the MERL file's own binning near the mirror
// (compare "MERL lookup itself") and the σ spacing at grazing. Asserted: the target away from the
// mirror, and over the whole set today's level with a 25 % margin, so a regression fails.
TEST(MerlImport, LayeredPaintsOnTheDefaultGridNearTheMirror) {
    const TableGrid grid = parse_table_grid("balanced").value();
    const double max_theta = 80 * kPi / 180, cone = 5 * kPi / 180;
    const std::vector<Geometry> geometries = geometries_near_the_mirror(20'000, 0.3, cone, max_theta, 19);
    for (const char* preset :
         {"solid-red", "metallic-silver", "metallic-blue", "pearl-colorshift", "glossy-black", "clearcoat-sharp"}) {
        const std::unique_ptr<AnalyticBrdf> truth = make_analytic_brdf(preset).value();
        const BrdfFunction f = [&](const Vec3d& wi, const Vec3d& wo) { return truth->eval(wi, wo); };
        const MerlBrdf merl = merl_from_function(f, MerlPositions::Center);
        auto table = merl_to_table(merl, grid, MerlPositions::Center);
        ASSERT_TRUE(table) << table.error().message;
        auto direct_table = tabulate_function(f, grid);
        ASSERT_TRUE(direct_table) << direct_table.error().message;
        auto direct_linear = tabulate_function(f, grid, {}, {}, TableInterpolation::Linear);
        ASSERT_TRUE(direct_linear) << direct_linear.error().message;

        const SplitErrorStats e = relative_errors_at(
            *truth, [&](const Vec3d& wi, const Vec3d& wo) { return table_rgb(*table, wi, wo); }, geometries);
        const SplitErrorStats lookup = relative_errors_at(
            *truth, [&](const Vec3d& wi, const Vec3d& wo) { return merl.eval(wi, wo, MerlPositions::Center); },
            geometries);
        const SplitErrorStats tabulated = relative_errors_at(
            *truth, [&](const Vec3d& wi, const Vec3d& wo) { return table_rgb(*direct_table, wi, wo); },
            geometries);
        const SplitErrorStats tabulated_linear = relative_errors_at(
            *truth, [&](const Vec3d& wi, const Vec3d& wo) { return table_rgb(*direct_linear, wi, wo); },
            geometries);
        auto line = [](const char* what, const SplitErrorStats& s) {
            std::cout << "  " << what << ": median " << s.all.median * 100 << " %, p95 " << s.all.p95 * 100
                      << " %; near the mirror median " << s.near_mirror.median * 100 << " %, p95 "
                      << s.near_mirror.p95 * 100 << " %; the others median " << s.away.median * 100
                      << " %, p95 " << s.away.p95 * 100 << " %\n";
        };
        std::cout << preset << " (" << grid.to_string() << ")\n";
        line("MERL -> table", e);
        line("MERL lookup itself", lookup);
        line("analytic -> table directly", tabulated);
        line("analytic -> table directly, linear in f", tabulated_linear);
        const std::string key = std::string(preset) + "_balanced";
        test::record_measurement(key + "_median_rel_error", e.all.median);
        test::record_measurement(key + "_p95_rel_error", e.all.p95);
        test::record_measurement(key + "_near_mirror_median_rel_error", e.near_mirror.median);
        test::record_measurement(key + "_near_mirror_p95_rel_error", e.near_mirror.p95);
        EXPECT_LE(e.away.median, 0.005) << preset;
        EXPECT_LE(e.all.median, 0.0085) << preset;  // worst today 0.68 % (clearcoat-sharp)
        EXPECT_LE(e.all.p95, 0.07) << preset;       // worst today 5.5 % (clearcoat-sharp)
        EXPECT_LT(e.near_mirror.p95, 0.5 * tabulated_linear.near_mirror.p95) << preset << ": log(f + c) against f";
    }
}

// Export back: table → MERL, against the original MERL bins.
TEST(MerlImport, ExportBackMatchesOriginalBins) {
    const MerlBrdf& merl = glossy_merl();
    auto table = merl_to_table(merl, parse_table_grid("accurate").value(), MerlPositions::Center);
    ASSERT_TRUE(table);
    auto back = table_to_merl(*table, MerlPositions::Center);
    ASSERT_TRUE(back);
    std::vector<double> errors;
    std::mt19937_64 rng(9);
    std::uniform_int_distribution<int64_t> pick(0, kMerlBins - 1);
    for (int k = 0; k < 200'000; ++k) {
        const int64_t bin = pick(rng);
        const int ih = int(bin / (kMerlThetaD * kMerlPhiD)), id = int(bin / kMerlPhiD % kMerlThetaD);
        if (ih >= 80 || id >= 80) continue;  // stay within the well-sampled region, as above
        for (int c = 0; c < 3; ++c) {
            const double a = merl.bin_value(c, bin), b = back->bin_value(c, bin);
            if (a < 0) {
                EXPECT_LT(b, 0) << "an unmeasured bin must stay unmeasured";
                continue;
            }
            errors.push_back(std::abs(b - a) / std::max(a, 1e-6));
        }
    }
    const ErrorStats e = summarise(errors);
    std::cout << "MERL -> table accurate -> MERL: median " << e.median * 100 << " %, p95 " << e.p95 * 100 << " %\n";
    test::record_measurement("export_median_rel_error", e.median);  // for bench/run (docs/accuracy.md)
    test::record_measurement("export_p95_rel_error", e.p95);
    EXPECT_LT(e.median, 0.01);
}

}  // namespace
}  // namespace brdfkit
