// material.h — what the path tracer asks of a surface: f, a sampled direction with its pdf,
// and the pdf of a given direction (for MIS), all in the local shading frame (normal +z, the
// convention of coords.h and analytic_brdf.h: ωi toward the light, ωo toward the viewer).
//
// Implementations:
//  - analytic BRDFs (Lambert, GGX, the layered paints): f is the analytic model itself;
//    sampling is a one-sample mixture of cosine-weighted hemisphere sampling and GGX
//    visible-normal sampling (Heitz 2018, "Sampling the GGX Distribution of Visible Normals")
//    for each microfacet lobe, with mixture weights that depend on ωo only — so the pdf is
//    the exact mixture density.
//  - tabulated BRDFs (.bkt, and MERL files through a tabulation): f from the file's own
//    interpolation (brdf_source.h), sampling by TableSampler (table_sampler.h) mixed with 10 %
//    cosine sampling, which keeps the pdf positive wherever f·cos θ can be.
#pragma once
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/brdf_source.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/scene.h>
#include <brdfkit/render/rng.h>

#include <memory>
#include <optional>
#include <string>

namespace brdfkit {

struct BsdfSample {
    Vec3d wi;        // unit, local frame, z > 0
    Rgb f;           // f(ωi, ωo) in 1/sr
    double pdf = 0;  // solid-angle density of the sampler at ωi, > 0
};

// The uniforms in [0, 1) one BRDF sample consumes: `select` picks a lobe (or strategy), (u1, u2)
// place the direction — the pair the path tracer stratifies (PathSampler) — and (v1, v2) are
// extra dimensions some samplers need (the tabulated sampler's slice and in-cell position).
struct BsdfUniforms {
    double select = 0;
    double u1 = 0, u2 = 0;
    double v1 = 0, v2 = 0;
};

class Material {
  public:
    virtual ~Material() = default;
    // f(ωi, ωo) in 1/sr, cosine not included; 0 when either z <= 0. Thread-safe.
    virtual Rgb eval(const Vec3d& wi, const Vec3d& wo) const = 0;
    // A direction ωi for the given ωo (z > 0); nullopt when the sampled direction is at or below
    // the horizon (the sampler's mass there is lost, which keeps the estimator unbiased).
    virtual std::optional<BsdfSample> sample(const Vec3d& wo, const BsdfUniforms& u) const = 0;
    // The same with the five uniforms drawn from `rng` (select, u1, u2, v1, v2 in that order).
    std::optional<BsdfSample> sample(const Vec3d& wo, Pcg32& rng) const {
        BsdfUniforms u;
        u.select = rng.uniform();
        u.u1 = rng.uniform();
        u.u2 = rng.uniform();
        u.v1 = rng.uniform();
        u.v2 = rng.uniform();
        return sample(wo, u);
    }
    // Density of sample() at ωi given ωo (over the whole sphere; it integrates to 1).
    virtual double pdf(const Vec3d& wo, const Vec3d& wi) const = 0;
    virtual std::string to_string() const = 0;
};

// GGX visible-normal sampling, exposed for tests: for unit `wo` (z > 0) and u1, u2 in [0, 1),
// the reflected direction about a visible microfacet normal, and its density
//   pdf(ωi) = G1(ωo) D(h) / (4 cos θo),  h = normalize(ωo + ωi),  0 if ωo·h <= 0.
Vec3d sample_ggx_vndf_reflection(const Vec3d& wo, double alpha, double u1, double u2);
double ggx_vndf_reflection_pdf(const Vec3d& wo, const Vec3d& wi, double alpha);

std::unique_ptr<Material> make_analytic_material(std::shared_ptr<const AnalyticBrdf> brdf);
std::unique_ptr<Material> make_lambert_material(const Rgb& albedo);
// `source` evaluates f; `sampling_table` (usually the same data) drives the sampler.
// Errors: those of TableSampler::create; Unsupported unless the source has bands r, g, b.
[[nodiscard]] Result<std::unique_ptr<Material>> make_table_material(std::shared_ptr<const BrdfSource> source,
                                                                    const BrdfTable& sampling_table);
// A scene material: analytic models directly; a .bkt table; a MERL file (tabulated on the
// accurate grid for sampling, evaluated from the MERL data). Errors name the file.
[[nodiscard]] Result<std::unique_ptr<Material>> make_material(const SceneMaterial& material);

}  // namespace brdfkit
