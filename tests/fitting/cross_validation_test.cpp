// Tests of bench/cross_validation.h, the protocol of the fit's cross-validation bench
// (docs/accuracy.md, "Real paints: k-fold cross-validation against naive interpolation"):
// seeded folds that hold every row out exactly once, and the relative error above 3 ε.
#include "../../bench/cross_validation.h"  // the protocol of bench/fit_cv_bench.cpp

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

namespace brdfkit {
namespace {

TEST(CrossValidation, EveryRowIsHeldOutExactlyOnceInFoldsOfEqualSize) {
    for (size_t rows : {size_t(20), size_t(1439), size_t(7397)}) {
        const int folds = 10;
        const std::vector<int> fold_of = bench::assign_folds(bench::singleton_groups(rows), folds, 1);
        ASSERT_EQ(fold_of.size(), rows);
        std::vector<size_t> held_out_times(rows, 0);
        size_t smallest = rows, largest = 0;
        for (int k = 0; k < folds; ++k) {
            const bench::FoldRows r = bench::fold_rows(fold_of, k);
            EXPECT_EQ(r.training.size() + r.held_out.size(), rows);
            for (size_t i : r.held_out) ++held_out_times[i];
            for (size_t i : r.training) EXPECT_NE(fold_of[i], k);
            smallest = std::min(smallest, r.held_out.size());
            largest = std::max(largest, r.held_out.size());
        }
        EXPECT_TRUE(std::all_of(held_out_times.begin(), held_out_times.end(), [](size_t n) { return n == 1; }));
        EXPECT_LE(largest - smallest, 1u) << rows << " rows";
    }
}

TEST(CrossValidation, FoldsDependOnTheSeedOnly) {
    const std::vector<int> a = bench::assign_folds(bench::singleton_groups(1439), 10, 1);
    EXPECT_EQ(a, bench::assign_folds(bench::singleton_groups(1439), 10, 1));
    const std::vector<int> b = bench::assign_folds(bench::singleton_groups(1439), 10, 2);
    EXPECT_NE(a, b);
    // Shuffled, not striped: of 1439 rows, consecutive ones share a fold about 1 time in 10.
    size_t same_as_next = 0;
    for (size_t i = 0; i + 1 < a.size(); ++i) same_as_next += a[i] == a[i + 1] ? 1 : 0;
    // Binomial(1438, 0.1): mean 144, sd 11.4; 5 sd either side.
    EXPECT_GT(same_as_next, 87u);
    EXPECT_LT(same_as_next, 201u);
}

TEST(CrossValidation, RowsOfOneGroupShareTheirFold) {
    // 3000 rows in pairs (row r in group r / 2, as the ALTA retro file's ±Δφ twins) and 100
    // single rows after them.
    std::vector<int> group;
    for (int r = 0; r < 3000; ++r) group.push_back(r / 2);
    for (int r = 0; r < 100; ++r) group.push_back(1500 + r);
    const std::vector<int> fold_of = bench::assign_folds(group, 10, 1);
    for (int r = 0; r < 3000; r += 2) EXPECT_EQ(fold_of[size_t(r)], fold_of[size_t(r + 1)]) << r;
    std::vector<size_t> size(10, 0);
    for (int f : fold_of) ++size[size_t(f)];
    // 1600 groups over 10 folds: 160 each, of 1 or 2 rows (310 rows per fold on average).
    for (size_t s : size) {
        EXPECT_GE(s, 160u);
        EXPECT_LE(s, 320u);
    }
}

TEST(CrossValidation, RelativeErrorCountsOnlyValuesAboveThreeTimesTheFloor) {
    bench::RelativeErrors e({0.1, 1.0});
    // Band 0 floor 0.1: 0.3 is exactly 3 ε and is left out, 0.31 enters. Band 1 (floor 1): only 4 does.
    e.add(std::vector<double>{0.6, 9}, std::vector<double>{0.3, 3}, 10);
    e.add(std::vector<double>{0.31 * 1.5, 2}, std::vector<double>{0.31, 4}, 30);
    const bench::ErrorSummary s = e.all();
    ASSERT_EQ(s.values, 2);
    // Errors +50 % (ϑ = 30°) and −50 % (ϑ = 30°): median and p90 of |e| both 0.5.
    EXPECT_NEAR(s.median, 0.5, 1e-12);
    EXPECT_NEAR(s.p90, 0.5, 1e-12);
}

TEST(CrossValidation, SummariesMedianP90BiasAndTheSmoothRegion) {
    bench::RelativeErrors e({1e-3});
    // Ten values at ϑ = 5° with signed errors −0.01 … −0.10, ten at ϑ = 40° with +0.01 … +0.10,
    // and one at ϑ = 20° exactly (not in the smooth region, which is ϑ > 20°).
    for (int i = 1; i <= 10; ++i) {
        e.add(std::vector<double>{1 - 0.01 * i}, std::vector<double>{1}, 5);
        e.add(std::vector<double>{1 + 0.01 * i}, std::vector<double>{1}, 40);
    }
    e.add(std::vector<double>{3}, std::vector<double>{1}, 20);
    const bench::ErrorSummary all = e.all();
    EXPECT_EQ(all.values, 21);
    // |e| sorted: 0.01, 0.01, 0.02, 0.02, …, 0.10, 0.10, 2; rank ⌊0.5·21⌋ = 10 → 0.06 (0-based),
    // rank ⌊0.9·21⌋ = 18 → 0.10; signed: −0.10 … −0.01, 0.01 … 0.10, 2; rank 10 → +0.01.
    EXPECT_NEAR(all.median, 0.06, 1e-12);
    EXPECT_NEAR(all.p90, 0.10, 1e-12);
    EXPECT_NEAR(all.signed_median, 0.01, 1e-12);
    const bench::ErrorSummary smooth = e.smooth();
    EXPECT_EQ(smooth.values, 10);
    EXPECT_NEAR(smooth.median, 0.06, 1e-12);  // rank 5 of 0.01 … 0.10
    EXPECT_NEAR(smooth.p90, 0.10, 1e-12);     // rank 9
    EXPECT_GT(smooth.signed_median, 0);       // biased high there, low at ϑ = 5°
    EXPECT_LT(e.between(-1, 10).signed_median, 0);
    EXPECT_EQ(e.between(-1, 10).values, 10);
}

}  // namespace
}  // namespace brdfkit
