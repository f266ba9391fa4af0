// Tests of bench/naive_interpolation.h, the naive baseline of the fit's cross-validation
// (docs/accuracy.md, "Real paints: k-fold cross-validation against naive interpolation"):
// the isotropic direction space, exact hits, and the inverse-distance weights of the 4 nearest.
#include "../../bench/naive_interpolation.h"  // the baseline of bench/fit_cv_bench.cpp

#include <brdfkit/core/angles.h>

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <vector>

namespace brdfkit {
namespace {

using bench::NaiveInterpolation;

Sample sample_at(double theta_i_deg, double phi_i_deg, double theta_o_deg, double phi_o_deg, std::vector<double> f) {
    Sample s;
    s.theta_i_deg = theta_i_deg;
    s.phi_i_deg = phi_i_deg;
    s.theta_o_deg = theta_o_deg;
    s.phi_o_deg = phi_o_deg;
    s.u.assign(f.size(), std::nan(""));
    s.f = std::move(f);
    fill_specular_coords(s);
    return s;
}

SampleSet set_of(std::vector<Sample> samples, int bands) {
    SampleSet set;
    for (int b = 0; b < bands; ++b) set.bands.push_back({std::string(1, "rgb"[b]), 0});
    set.samples = std::move(samples);
    return set;
}

std::vector<size_t> all_of(const SampleSet& set) {
    std::vector<size_t> all(set.samples.size());
    std::iota(all.begin(), all.end(), size_t(0));
    return all;
}

TEST(NaiveInterpolation, FoldsTheAzimuthDifferenceIntoZeroToPi) {
    EXPECT_NEAR(bench::folded_azimuth_difference(0, 0.3), 0.3, 1e-15);
    EXPECT_NEAR(bench::folded_azimuth_difference(0.3, 0), 0.3, 1e-15);
    EXPECT_NEAR(bench::folded_azimuth_difference(0, 1.5 * kPi), 0.5 * kPi, 1e-15);
    EXPECT_NEAR(bench::folded_azimuth_difference(0, -1.5 * kPi), 0.5 * kPi, 1e-15);
    EXPECT_NEAR(bench::folded_azimuth_difference(0, 2 * kPi + 0.2), 0.2, 1e-14);
    EXPECT_NEAR(bench::folded_azimuth_difference(-kPi, kPi), 0, 1e-15);
    EXPECT_NEAR(bench::folded_azimuth_difference(0, kPi), kPi, 1e-15);
}

TEST(NaiveInterpolation, RotatedAndMirroredGeometriesAreTheSamePoint) {
    // Isotropy: turning both directions about the normal, or mirroring the view across the plane
    // of incidence, changes nothing.
    const Sample a = sample_at(35, 0, 50, 70, {1});
    for (const Sample& b : {sample_at(35, 40, 50, 110, {1}), sample_at(35, 0, 50, -70, {1}),
                            sample_at(35, 200, 50, 130, {1}), sample_at(35, -170, 50, 260, {1})})
        EXPECT_LT(bench::squared_distance(bench::isotropic_geometry(a), bench::isotropic_geometry(b)), 1e-28)
            << b.to_string();
    // And a different view is not the same point: |ωo − ωo'| = 2 sin θo sin(Δ/2) for Δφ 70° → 80°.
    const double d2 = bench::squared_distance(bench::isotropic_geometry(a),
                                              bench::isotropic_geometry(sample_at(35, 0, 50, 80, {1})));
    EXPECT_NEAR(std::sqrt(d2), 2 * std::sin(50 * kRadPerDeg) * std::sin(5 * kRadPerDeg), 1e-14);
}

TEST(NaiveInterpolation, GroupsTheRowsThatMeasureOneGeometry) {
    const std::vector<Sample> rows = {sample_at(15, 0, 20, 30, {1}), sample_at(15, 0, 20, -30, {1}),
                                      sample_at(15, 0, 20, 31, {1}), sample_at(15, 90, 20, 120, {1}),
                                      sample_at(16, 0, 20, 30, {1})};
    std::vector<bench::IsotropicGeometry> points;
    for (const Sample& r : rows) points.push_back(bench::isotropic_geometry(r));
    // The mirror (−30°) and the rotated copy (φi = 90°) are the first row's geometry; 1° off in
    // Δφ or θi is not.
    EXPECT_EQ(bench::same_geometry_groups(points), (std::vector<int>{0, 0, 1, 0, 2}));
}

TEST(NaiveInterpolation, AnExactHitReturnsThatSample) {
    const SampleSet set = set_of({sample_at(30, 0, 30, 180, {0.5, 0.25, -0.01}), sample_at(30, 0, 40, 180, {9, 9, 9}),
                                  sample_at(40, 0, 30, 180, {7, 7, 7})},
                                 3);
    const NaiveInterpolation naive(set, all_of(set));
    std::vector<double> out(3);
    naive.eval(sample_at(30, 25, 30, 205, {0, 0, 0}), out);  // the first geometry, rotated by 25°
    EXPECT_EQ(out, (std::vector<double>{0.5, 0.25, -0.01}));  // negative values kept as measured
}

TEST(NaiveInterpolation, WeighsTheFourNearestByInverseDistance) {
    // One incidence and one view zenith, views at azimuth differences 80°, 100°, 70°, 120° and
    // 0°, asked at 90°: the distances are 2 sin θo sin(|Δ|/2) (θi equal, so ωi adds nothing), the
    // 4 nearest are all but the 0° one (whose value, 100, must not enter), weights 1/d.
    const SampleSet set = set_of({sample_at(30, 0, 45, 80, {1}), sample_at(30, 0, 45, 100, {2}),
                                  sample_at(30, 0, 45, 70, {3}), sample_at(30, 0, 45, 120, {4}),
                                  sample_at(30, 0, 45, 0, {100})},
                                 1);
    const NaiveInterpolation naive(set, all_of(set));
    std::vector<double> out(1);
    naive.eval(sample_at(30, 0, 45, 90, {0}), out);
    const double w5 = 1 / std::sin(5 * kRadPerDeg), w10 = 1 / std::sin(10 * kRadPerDeg),
                 w15 = 1 / std::sin(15 * kRadPerDeg);
    EXPECT_NEAR(out[0], (1 * w5 + 2 * w5 + 3 * w10 + 4 * w15) / (2 * w5 + w10 + w15), 1e-12);
    // Only the training rows given count: without the first two, the 0° sample is among the 4.
    const std::vector<size_t> some = {2, 3, 4};
    NaiveInterpolation fewer(set, some);
    fewer.eval(sample_at(30, 0, 45, 90, {0}), out);
    const double w45 = 1 / std::sin(45 * kRadPerDeg);
    EXPECT_NEAR(out[0], (3 * w10 + 4 * w15 + 100 * w45) / (w10 + w15 + w45), 1e-12);
}

TEST(NaiveInterpolation, AConstantBrdfIsReproducedEverywhere) {
    std::vector<Sample> samples;
    for (int ti = 5; ti < 90; ti += 20)
        for (int to = 0; to < 90; to += 15)
            for (int po = -180; po < 180; po += 45) samples.push_back(sample_at(ti, 0, to, po, {0.3, 0.2}));
    const SampleSet set = set_of(samples, 2);
    const NaiveInterpolation naive(set, all_of(set));
    std::vector<double> out(2);
    for (const Sample& q : {sample_at(17, 33, 61, -99, {}), sample_at(80, 0, 5, 10, {}), sample_at(1, 0, 89, 0, {})}) {
        naive.eval(q, out);
        EXPECT_NEAR(out[0], 0.3, 1e-15) << q.to_string();
        EXPECT_NEAR(out[1], 0.2, 1e-15) << q.to_string();
    }
}

}  // namespace
}  // namespace brdfkit
