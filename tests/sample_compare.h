// Comparing two journals row by row: for the resume tests (library and CLI), bit for bit; for
// captures of one plan on two benches, within the journals' own uncertainties.
#pragma once
#include <brdfkit/data_formats/sample_set.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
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

// Every row of a plan of `plan_size` rows exactly once: none lost, none journaled twice.
inline void expect_each_index_once(const SampleSet& set, size_t plan_size) {
    std::set<int64_t> seen;
    for (const Sample& s : set.samples) EXPECT_TRUE(seen.insert(s.index).second) << "row " << s.index << " twice";
    EXPECT_EQ(seen.size(), plan_size);
}

// z = Δf / sqrt(u_a² + u_b²) over every band of every row of `b`, against the same row of `a`.
struct UncertaintyAgreement {
    int values = 0, beyond_3 = 0, identical = 0;
    double rms_z = 0, max_relative = 0;
};

inline UncertaintyAgreement agreement_within_uncertainty(const SampleSet& a, const SampleSet& b) {
    std::map<int64_t, const Sample*> by_index;
    for (const Sample& s : a.samples) by_index[s.index] = &s;
    UncertaintyAgreement g;
    double sum_z2 = 0;
    for (const Sample& s : b.samples) {
        const auto it = by_index.find(s.index);
        if (it == by_index.end()) {
            ADD_FAILURE() << "row " << s.index << " is in one journal only";
            continue;
        }
        const Sample& t = *it->second;
        for (size_t band = 0; band < s.f.size(); ++band) {
            const double z = (s.f[band] - t.f[band]) / std::hypot(s.u[band], t.u[band]);
            ++g.values;
            sum_z2 += z * z;
            g.beyond_3 += std::abs(z) >= 3;
            g.identical += s.f[band] == t.f[band];
            g.max_relative =
                std::max(g.max_relative, std::abs(s.f[band] - t.f[band]) / std::max(1e-12, std::abs(t.f[band])));
        }
    }
    g.rms_z = g.values ? std::sqrt(sum_z2 / g.values) : 0;
    std::printf("%d values: rms z %.3f, |z| >= 3 for %d, %d identical, largest relative difference %.4f %%\n",
                g.values, g.rms_z, g.beyond_3, g.identical, 100 * g.max_relative);
    return g;
}

}  // namespace brdfkit::test
