// Comparing two journals row by row, for the resume tests (library and CLI).
#pragma once
#include <brdfkit/data_formats/sample_set.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

namespace brdfkit::test {

// Same rows in any order: equal indices, geometry, values, uncertainties, exposures and flags.
// t_s is not compared: it records when a row was measured.
inline void expect_same_rows(const SampleSet& a, const SampleSet& b) {
    ASSERT_EQ(a.samples.size(), b.samples.size());
    std::vector<Sample> x = a.samples, y = b.samples;
    auto by_index = [](const Sample& p, const Sample& q) { return p.index < q.index; };
    std::sort(x.begin(), x.end(), by_index);
    std::sort(y.begin(), y.end(), by_index);
    for (size_t i = 0; i < x.size(); ++i) {
        ASSERT_EQ(x[i].index, y[i].index) << "same indices, none lost or repeated";
        EXPECT_EQ(x[i].theta_i_deg, y[i].theta_i_deg);
        EXPECT_EQ(x[i].phi_i_deg, y[i].phi_i_deg);
        EXPECT_EQ(x[i].theta_o_deg, y[i].theta_o_deg);
        EXPECT_EQ(x[i].phi_o_deg, y[i].phi_o_deg);
        EXPECT_EQ(x[i].f, y[i].f) << "row " << x[i].index;
        EXPECT_EQ(x[i].u, y[i].u) << "row " << x[i].index;
        EXPECT_EQ(x[i].exposure_us, y[i].exposure_us) << "row " << x[i].index;
        EXPECT_EQ(x[i].saturated, y[i].saturated) << "row " << x[i].index;
    }
}

}  // namespace brdfkit::test
