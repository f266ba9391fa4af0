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
#include <numbers>
#include <random>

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
        const Rgb t = truth.eval(wi, wo), a = approx(wi, wo);
        for (auto [tv, av] : {std::pair{t.r, a.r}, {t.g, a.g}, {t.b, a.b}})
            errors.push_back(std::abs(av - tv) / std::max(tv, 1e-6));
    }
    return summarise(errors);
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
            [&](const Vec3d& wi, const Vec3d& wo) {
                float v[3];
                table->eval(to_specular(wi, wo), std::span<float>(v, 3));
                return Rgb{v[0], v[1], v[2]};
            },
            100'000, max_theta, 2);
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
