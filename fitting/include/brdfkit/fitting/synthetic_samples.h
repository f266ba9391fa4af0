// synthetic_samples.h — BRDF samples synthesised from an analytic model (core's analytic_brdf.h)
// through a realistic noise model, as a data_formats SampleSet: the ground-truth input of the
// fitting tests, the benchmarks and `brdfkit demo`.
//
// Noise model (shot-noise-like, per band, independent): the standard uncertainty of a value f is
//   u = sqrt((a·f)² + b²)   [1/sr],
// a the relative noise (photon shot noise and flat-field error at high signal), b the absolute
// floor (read noise and dark-frame subtraction at low signal). The measured value is
// f + u·N(0, 1); it may come out negative where f ≲ b, as dark-subtracted measurements do (the
// sample-set format keeps negative values). `u` is written to the set beside each value.
//
// Geometry: σ ≤ max_sigma_deg and θo ≤ max_theta_o_deg, drawn either on a regular lattice in
// (σ, √(ϑ/π), φ) — the "uniform plan", dense near the mirror direction like the table's warped ϑ
// axis — or at random with the same densities. Directions are built with coords.h's
// from_specular at φi = 0, so θi, φi, θo, φo and σ, ϑ, φ in each sample are consistent.
//
// Deterministic for a given seed (std::mt19937_64; the normal deviates come from libstdc++'s
// std::normal_distribution, so a seed reproduces the same set with the same standard library).
#pragma once
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/sample_set.h>

#include <cstdint>
#include <string>

namespace brdfkit {

struct NoiseModel {
    double relative = 0.02;      // a: relative standard uncertainty at high signal, ≥ 0
    double floor_per_sr = 1e-3;  // b: absolute standard uncertainty floor in 1/sr, ≥ 0

    double uncertainty(double f) const;  // sqrt((a f)² + b²)
    std::string to_string() const;
};

enum class SampleLayout {
    Uniform,  // a lattice of n_sigma × n_vartheta × n_phi cell centres in (σ, √(ϑ/π), φ ∈ [0, π])
    Random,   // `count` points, σ and √(ϑ/π) uniform, φ uniform in (−π, π]
};

struct SyntheticSampleOptions {
    SampleLayout layout = SampleLayout::Random;
    int count = 5000;                               // Random: samples kept (≤ 10^7)
    int n_sigma = 12, n_vartheta = 24, n_phi = 16;  // Uniform: lattice size (each 1..1024)
    double max_sigma_deg = 85;    // largest incidence angle σ = θi, (0, 90]
    double max_theta_o_deg = 85;  // largest view angle θo, (0, 90]
    bool in_plane_only = false;   // every sample in the plane of incidence (φ ∈ {0, π}): a
                                  // degenerate set for the fit's warning test
    NoiseModel noise;
    double outlier_fraction = 0;  // share of samples made gross outliers, [0, 1)
    double outlier_factor = 10;   // an outlier's values are multiplied or divided (50:50) by this
    uint64_t seed = 1;
};

// Samples of `truth` (bands r, g, b: analytic models are Rec.709 RGB), metadata recording the
// model, noise, layout and seed ("synthetic"). Outliers' indices are listed in
// metadata["synthetic"]["outliers"]. Errors: InvalidArgument naming the option out of range;
// LimitExceeded for more than 10^7 samples.
[[nodiscard]] Result<SampleSet> synthesize_samples(const AnalyticBrdf& truth,
                                                   const SyntheticSampleOptions& options);

}  // namespace brdfkit
