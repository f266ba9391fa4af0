// Tests of fitting/hue_travel.h: which samples form the in-plane path, the signed aspecular
// convention, hue unwrapping, the comparison, and the hue travel in the real Mystique data.
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/fitting/fit.h>
#include <brdfkit/fitting/hue_travel.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace brdfkit {
namespace {


Sample sample_at(double sigma_deg, double vartheta_deg, double phi_deg, std::vector<double> f) {
    const DirectionPair<double> d = from_specular(SpecularCoordsd{sigma_deg * kRadPerDeg, vartheta_deg * kRadPerDeg, phi_deg * kRadPerDeg});
    Sample s;
    s.theta_i_deg = std::acos(d.wi.z) / kRadPerDeg;
    s.phi_i_deg = std::atan2(d.wi.y, d.wi.x) / kRadPerDeg;
    s.theta_o_deg = std::acos(std::clamp(d.wo.z, -1.0, 1.0)) / kRadPerDeg;
    s.phi_o_deg = std::atan2(d.wo.y, d.wo.x) / kRadPerDeg;
    fill_specular_coords(s);
    s.u.assign(f.size(), std::nan(""));
    s.f = std::move(f);
    return s;
}

BandColor rgb_color() {
    auto c = BandColor::create(rgb_bands());
    EXPECT_TRUE(c) << c.error().message;
    return *c;
}

HuePathPoint point_with_hue(double hue_deg, double chroma) {
    HuePathPoint p;
    p.lab = {50, chroma * std::cos(hue_deg * kRadPerDeg), chroma * std::sin(hue_deg * kRadPerDeg)};
    return p;
}

TEST(HueTravel, MeasuredPathKeepsInPlaneSamplesSortedBySignedAspecular) {
    SampleSet set;
    set.bands = {{"r", 0}, {"g", 0}, {"b", 0}};
    set.samples = {sample_at(40, 20, 0, {0.2, 0.1, 0.05}),     // +20: toward the normal
                   sample_at(40, 10, 180, {0.05, 0.1, 0.2}),   // −10: toward grazing
                   sample_at(40, 30, 90, {0.1, 0.1, 0.1}),     // out of the plane: not on the path
                   sample_at(50, 15, 0, {0.1, 0.1, 0.1}),      // another incidence
                   sample_at(40.3, 5, 0.3, {0.1, 0.2, 0.1})};  // within 0.5° of both: on the path
    const BandColor color = rgb_color();
    const auto path = measured_hue_path(set, color, 40);
    ASSERT_EQ(path.size(), 3u);
    EXPECT_NEAR(path[0].aspecular_deg, -10, 1e-9);
    EXPECT_EQ(path[0].sample, 1u);
    EXPECT_NEAR(path[1].aspecular_deg, 5, 1e-9);
    EXPECT_EQ(path[1].sample, 4u);
    EXPECT_NEAR(path[2].aspecular_deg, 20, 1e-9);
    EXPECT_EQ(path[2].sample, 0u);
    const Lab expected = color.lab(std::span<const double>(set.samples[0].f));
    EXPECT_DOUBLE_EQ(path[2].lab.a, expected.a);
    EXPECT_DOUBLE_EQ(path[2].lab.b, expected.b);
    // A reddish value has a* > 0, a bluish one b* < 0: the colour is the sample's.
    EXPECT_GT(path[2].lab.a, 0);
    EXPECT_LT(path[0].lab.b, 0);
    EXPECT_TRUE(measured_hue_path(set, color, 60).empty());
}

TEST(HueTravel, ModelPathEvaluatesAtTheSignedAspecularGeometry) {
    std::vector<SpecularCoordsd> seen;
    const BandEvaluator eval = [&](const SpecularCoordsd& c, std::span<double> f) {
        seen.push_back(c);
        f[0] = f[1] = f[2] = 0.1;
    };
    const double gammas[] = {-20, 0, 45};
    const auto path = model_hue_path(eval, 3, rgb_color(), 45, gammas);
    ASSERT_EQ(path.size(), 3u);
    ASSERT_EQ(seen.size(), 3u);
    EXPECT_NEAR(seen[0].vartheta, 20 * kRadPerDeg, 1e-12);
    EXPECT_NEAR(seen[0].phi, kPi, 1e-12);  // toward grazing
    EXPECT_NEAR(seen[2].vartheta, 45 * kRadPerDeg, 1e-12);
    EXPECT_NEAR(seen[2].phi, 0, 1e-12);  // toward the normal: 45as45 looks along the normal
    EXPECT_NEAR(cos_theta_o(seen[2]), 1, 1e-12);
    // Grey: no chroma (up to the Rec.709 matrix's rounded white, ~0.015), hence no hue travel.
    EXPECT_NEAR(path[1].chroma(), 0, 0.05);
    EXPECT_EQ(hue_range_deg(path), 0);
}

TEST(HueTravel, HueRangeUnwrapsAcrossTheNegativeAxisAndSkipsGreys) {
    // 170° → 179° → −175° → −160° is a 30° turn through 180°, not a 345° one.
    std::vector<HuePathPoint> p = {point_with_hue(170, 10), point_with_hue(179, 10), point_with_hue(-175, 10),
                                   point_with_hue(-160, 10)};
    EXPECT_NEAR(hue_range_deg(p), 30, 1e-9);
    // A grey point (C* < 5) in the middle has no meaningful hue and is skipped.
    p.insert(p.begin() + 2, point_with_hue(0, 0.5));
    EXPECT_NEAR(hue_range_deg(p), 30, 1e-9);
    // A path that turns back: range is max − min, not the arc length.
    std::vector<HuePathPoint> q = {point_with_hue(0, 10), point_with_hue(60, 10), point_with_hue(20, 10)};
    EXPECT_NEAR(hue_range_deg(q), 60, 1e-9);
    EXPECT_EQ(hue_range_deg(std::vector<HuePathPoint>{point_with_hue(10, 10)}), 0);
}

TEST(HueTravel, ComparisonOfPaths) {
    const std::vector<HuePathPoint> ref = {point_with_hue(-60, 20), point_with_hue(0, 20), point_with_hue(90, 20)};
    const HueTravelComparison same = compare_hue_paths(ref, ref);
    EXPECT_EQ(same.points, 3);
    EXPECT_NEAR(same.mean_delta_e00, 0, 1e-12);
    EXPECT_NEAR(same.mean_abs_hue_difference_deg, 0, 1e-9);
    EXPECT_NEAR(same.reference_hue_range_deg, 150, 1e-9);
    // A model with one fixed colour: no travel, and its hue is off by 60°, 0°, 90° → mean 50°.
    const std::vector<HuePathPoint> fixed(3, point_with_hue(0, 20));
    const HueTravelComparison c = compare_hue_paths(ref, fixed);
    EXPECT_EQ(c.model_hue_range_deg, 0);
    EXPECT_NEAR(c.mean_abs_hue_difference_deg, 50, 1e-9);
    EXPECT_GT(c.mean_delta_e00, 5);
    EXPECT_NEAR(c.max_delta_e00, std::max(ciede2000(fixed[0].lab, ref[0].lab), ciede2000(fixed[2].lab, ref[2].lab)), 1e-12);
}

// The measured Mystic lacquer itself: its in-plane colour turns through a wide hue range at the
// incidences that bracket the multi-angle 45° (the Cornell files measure σ = 10°, 20°, ..., 80°),
// while the garnet red paint stays within a narrow one. This is what a fit has to reproduce.
TEST(HueTravel, MystiqueMeasurementsTravelInHueGarnetRedDoesNot) {
    double range[2][2] = {{0, 0}, {0, 0}};
    int k = 0;
    for (const char* file : {"brdf/cornell_mystique.brdf", "brdf/cornell_garnet_red.brdf"}) {
        auto raw = read_cornell_brdf(test::shared_data(file));
        ASSERT_TRUE(raw) << raw.error().message;
        auto set = reduce_bands(*raw, BandReduction::Rgb);
        ASSERT_TRUE(set) << set.error().message;
        int j = 0;
        for (double sigma : {40.0, 50.0}) {
            const auto path = measured_hue_path(*set, rgb_color(), sigma);
            EXPECT_GE(path.size(), 14u) << file << " sigma " << sigma;
            range[k][j++] = hue_range_deg(path);
        }
        std::printf("%s: measured in-plane h_ab range %.1f deg (sigma 40), %.1f deg (sigma 50)\n", file, range[k][0],
                    range[k][1]);
        ++k;
    }
    for (int j = 0; j < 2; ++j) {
        EXPECT_GT(range[0][j], 90) << "mystique";
        EXPECT_LT(range[1][j], 45) << "garnet red";
    }
}


// docs/fitting.md: the hue travel of the colour-shifting Mystic lacquer reproduced, where the peer's
// single lobe "loses the hue travel entirely". The in-plane samples at σ = 40° and 50° (the
// measured incidences around the multi-angle 45°) are taken out of the input, so the fit never
// sees them; the table and the single-lobe baseline, fitted on the rest, predict their colours.
struct HueStudy {
    HueTravelComparison table, single, prior;
};

std::vector<HueStudy> mystique_hue_study(const std::string& preset, const std::vector<double>& sigmas,
                                         BandReduction bands) {
    std::vector<HueStudy> out;
    auto raw = read_cornell_brdf(test::shared_data("brdf/cornell_mystique.brdf"));
    EXPECT_TRUE(raw) << raw.error().message;
    if (!raw) return out;
    auto set = reduce_bands(*raw, bands);
    EXPECT_TRUE(set) << set.error().message;
    if (!set) return out;
    std::vector<TableBand> tb;
    for (const Band& b : set->bands) tb.push_back({b.name, b.center_nm});
    auto made = BandColor::create(tb);
    EXPECT_TRUE(made);
    if (!made) return out;
    const BandColor color = *made;
    std::vector<std::vector<HuePathPoint>> paths;
    std::vector<bool> on_path(set->samples.size(), false);
    for (double s : sigmas) {
        paths.push_back(measured_hue_path(*set, color, s));
        for (const HuePathPoint& h : paths.back()) on_path[h.sample] = true;
    }
    SampleSet input = *set;
    input.samples.clear();
    for (size_t i = 0; i < set->samples.size(); ++i)
        if (!on_path[i]) input.samples.push_back(set->samples[i]);
    auto o = fit_options_for_preset(preset);
    o->bands = FitBands::Input;  // reduced above
    o->single_lobe_baseline = true;
    auto fit = fit_brdf(input, *o);
    EXPECT_TRUE(fit) << fit.error().message;
    if (!fit) return out;
    std::vector<float> tv(3);
    const BandEvaluator table = [&](const SpecularCoordsd& c, std::span<double> f) {
        fit->table.eval(c, std::span<float>(tv));
        for (int b = 0; b < 3; ++b) f[size_t(b)] = tv[size_t(b)];
    };
    const BandEvaluator single = [&](const SpecularCoordsd& c, std::span<double> f) { fit->single_lobe->eval(c, f); };
    const BandEvaluator prior = [&](const SpecularCoordsd& c, std::span<double> f) { fit->prior.eval(c, f); };
    for (size_t k = 0; k < sigmas.size(); ++k) {
        HueStudy h;
        h.table = compare_hue_paths(paths[k], model_hue_path(table, 3, color, paths[k]));
        h.single = compare_hue_paths(paths[k], model_hue_path(single, 3, color, paths[k]));
        h.prior = compare_hue_paths(paths[k], model_hue_path(prior, 3, color, paths[k]));
        std::printf("mystique %s (%s), sigma %.0f deg, %d held-out in-plane samples: measured h_ab range %.0f deg\n"
                    "  table:       %s\n  single lobe: %s\n  prior:       %s\n",
                    preset.c_str(), bands == BandReduction::Xyz ? "xyz" : "rgb", sigmas[k], h.table.points, h.table.reference_hue_range_deg,
                    h.table.to_string().c_str(), h.single.to_string().c_str(), h.prior.to_string().c_str());
        out.push_back(h);
    }
    const FitReport& r = fit->report;
    std::printf("  held-out relative error (f > 3 eps): table median %.1f %% p95 %.1f %%, single lobe %.1f %% / %.1f %%; "
                "held-out dE00 median table %.2f, single lobe %.2f\n",
                100 * r.heldout_relative.median, 100 * r.heldout_relative.p95, 100 * r.single_lobe.heldout_relative.median,
                100 * r.single_lobe.heldout_relative.p95, r.heldout_delta_e00_median, r.single_lobe.heldout_delta_e00_median);
    return out;
}

// A fast fit of 1408 samples (~10–20 s): cheap enough for the unit suite, and it guards the two
// things that made the table follow the path — XYZ bands (the Mystique's saturated colours lie
// outside the Rec.709 gamut, and an RGB fit clips the negative channel at its log offset) and
// the sparse-data smoothness scaling (table_fit.h). Measured (fast, xyz, σ = 40° / 50°): median
// ΔE00 along the path 1.10 / 1.82 (single lobe 27.6 / 13.1), mean |Δh_ab| 15° / 5° (single lobe
// 122° / 106°), h_ab range 223° / 126° of the measured 229° / 123° (single lobe 5.7° / 3.7°).
// With rgb bands: 4.9 / 4.0, 25° / 5°, 83° / 106° (single lobe 11.2 / 8.3, 70° / 38°, 0.6° / 0°).
TEST(HueTravel, MystiqueFollowedByTheTableLostByASingleLobe) {
    for (BandReduction bands : {BandReduction::Xyz, BandReduction::Rgb}) {
        const auto study = mystique_hue_study("fast", {40, 50}, bands);
        ASSERT_EQ(study.size(), 2u);
        const bool xyz = bands == BandReduction::Xyz;
        for (const HueStudy& h : study) {
            // The paint travels; the single lobe (one colour for its diffuse term, one for its
            // lobe) hardly at all: "loses the hue travel entirely".
            EXPECT_GT(h.single.reference_hue_range_deg, 90);
            EXPECT_LT(h.single.model_hue_range_deg, 10);
            // The table follows it (predicting these samples from off-plane neighbours).
            EXPECT_GT(h.table.model_hue_range_deg, (xyz ? 0.75 : 0.25) * h.table.reference_hue_range_deg);
            EXPECT_LT(h.table.median_delta_e00, (xyz ? 0.25 : 0.6) * h.single.median_delta_e00);
            EXPECT_LT(h.table.mean_abs_hue_difference_deg, (xyz ? 0.25 : 0.5) * h.single.mean_abs_hue_difference_deg);
            EXPECT_LT(h.table.mean_delta_e00, (xyz ? 0.5 : 1.0) * h.single.mean_delta_e00);
            if (xyz) {
                EXPECT_LT(h.table.median_delta_e00, 3);
            }
        }
    }
}

}  // namespace
}  // namespace brdfkit
