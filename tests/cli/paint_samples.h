// Scattered sample sets of an analytic preset for the CLI tests (cli_tests link data_formats
// only, not the acquisition simulator): θi, θo uniform in [0°, 80°], φo uniform, u = 2 % + 1e-4.
#pragma once
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/sample_set.h>

#include <gtest/gtest.h>

#include <cstdint>
#include <numbers>
#include <random>
#include <string>

namespace brdfkit::test {

// `noisy`: each value drawn with its stated uncertainty (otherwise the exact values).
inline SampleSet analytic_samples(const std::string& paint_name, int n, uint64_t seed, bool noisy,
                                  const std::string& source) {
    auto paint = make_analytic_brdf(paint_name);
    EXPECT_TRUE(paint) << paint_name;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::normal_distribution<double> noise(0, 1);
    SampleSet set;
    set.bands = {Band{"r", 0}, Band{"g", 0}, Band{"b", 0}};
    set.metadata = {{"source", source}};
    for (int i = 0; i < n; ++i) {
        Sample s;
        s.index = i;
        s.theta_i_deg = 80 * u(rng);
        s.phi_i_deg = 0;
        s.theta_o_deg = 80 * u(rng);
        s.phi_o_deg = 360 * u(rng) - 180;
        fill_specular_coords(s);
        const Rgb f = (*paint)->eval(spherical_direction(s.theta_i_deg * kRadPerDeg, 0.0),
                                     spherical_direction(s.theta_o_deg * kRadPerDeg, s.phi_o_deg * kRadPerDeg));
        for (double v : {f.r, f.g, f.b}) {
            const double sd = 0.02 * v + 1e-4;
            s.f.push_back(noisy ? v + sd * noise(rng) : v);
            s.u.push_back(sd);
        }
        set.samples.push_back(s);
    }
    return set;
}

}  // namespace brdfkit::test
