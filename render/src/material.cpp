// material.cpp — analytic and tabulated materials with importance sampling (material.h).
#include <brdfkit/render/material.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/render/table_sampler.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace brdfkit {

namespace {


Vec3d sample_cosine(double u1, double u2) {
    const double r = std::sqrt(u1), phi = 2 * kPi * u2;
    return {r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0, 1 - u1))};
}
double cosine_pdf(const Vec3d& wi) { return wi.z > 0 ? wi.z / kPi : 0.0; }

double ggx_g1(double cos_theta, double alpha) {
    const double a2 = alpha * alpha;
    return 2 * cos_theta / (cos_theta + std::sqrt(a2 + (1 - a2) * cos_theta * cos_theta));
}

double luminance(const Rgb& c) { return rec709_luminance(c.r, c.g, c.b); }

// A mixture of up to three lobes: cosine (alpha 0) or GGX VNDF with the given alpha.
struct Lobe {
    double alpha = 0;  // 0: cosine
    double weight = 0;
};

class AnalyticMaterial final : public Material {
  public:
    explicit AnalyticMaterial(std::shared_ptr<const AnalyticBrdf> brdf) : brdf_(std::move(brdf)) {
        if (const auto* g = dynamic_cast<const GgxBrdf*>(brdf_.get())) {
            kind_ = Kind::Ggx;
            ggx_ = g->params();
        } else if (const auto* p = dynamic_cast<const LayeredPaintBrdf*>(brdf_.get())) {
            kind_ = Kind::Paint;
            paint_ = p->params();
        } else {
            kind_ = Kind::Cosine;  // Lambert, or any other model: cosine sampling is always valid
        }
    }

    Rgb eval(const Vec3d& wi, const Vec3d& wo) const override {
        if (wi.z <= 0 || wo.z <= 0) return {};
        return brdf_->eval(wi, wo);
    }

    using Material::sample;
    std::optional<BsdfSample> sample(const Vec3d& wo, const BsdfUniforms& uniforms) const override {
        const std::array<Lobe, 3> lobes = lobes_for(wo);
        const double u = uniforms.select, u1 = uniforms.u1, u2 = uniforms.u2;
        // The lobe whose CDF interval holds u; the last lobe with weight catches rounding.
        const Lobe* chosen = nullptr;
        double acc = 0;
        for (const Lobe& l : lobes) {
            if (l.weight <= 0) continue;
            chosen = &l;
            acc += l.weight;
            if (u < acc) break;
        }
        const Vec3d wi = chosen->alpha > 0 ? sample_ggx_vndf_reflection(wo, chosen->alpha, u1, u2) : sample_cosine(u1, u2);
        if (wi.z <= 0) return std::nullopt;
        const double p = mixture_pdf(lobes, wo, wi);
        if (!(p > 0) || !std::isfinite(p)) return std::nullopt;
        return BsdfSample{wi, brdf_->eval(wi, wo), p};
    }

    double pdf(const Vec3d& wo, const Vec3d& wi) const override { return mixture_pdf(lobes_for(wo), wo, wi); }

    std::string to_string() const override { return "material{" + brdf_->to_string() + "}"; }

  private:
    enum class Kind { Cosine, Ggx, Paint };
    std::shared_ptr<const AnalyticBrdf> brdf_;
    Kind kind_ = Kind::Cosine;
    GgxParams ggx_;
    LayeredPaintParams paint_;

    // Lobe weights from ωo only (so the pdf is the exact mixture): rough estimates of each
    // layer's share of the reflected energy, with floors so no lobe is starved.
    std::array<Lobe, 3> lobes_for(const Vec3d& wo) const {
        switch (kind_) {
            case Kind::Cosine: return {Lobe{0, 1}, Lobe{}, Lobe{}};
            case Kind::Ggx: return {Lobe{ggx_.alpha, 1}, Lobe{}, Lobe{}};
            case Kind::Paint: {
                const double F = fresnel_dielectric(wo.z, paint_.coat_eta);
                const double flake_colour = 0.5 * (luminance(paint_.flake_color) + luminance(paint_.flake_color_flop));
                double wc = std::max(F, 0.02);
                double wf = paint_.flake_weight > 0 ? std::max((1 - F) * paint_.flake_weight * flake_colour, 0.05) : 0.0;
                double wd = std::max((1 - F) * (1 - paint_.flake_weight) * luminance(paint_.base_color), 0.05);
                const double sum = wc + wf + wd;
                // The flake lobe lives inside the coat; refraction widens it outside by about η.
                const double flake_alpha = std::min(1.0, paint_.flake_alpha * paint_.coat_eta);
                return {Lobe{paint_.coat_alpha, wc / sum}, Lobe{flake_alpha, wf / sum}, Lobe{0, wd / sum}};
            }
        }
        return {Lobe{0, 1}, Lobe{}, Lobe{}};
    }

    static double mixture_pdf(const std::array<Lobe, 3>& lobes, const Vec3d& wo, const Vec3d& wi) {
        double p = 0;
        for (const Lobe& l : lobes) {
            if (l.weight <= 0) continue;
            p += l.weight * (l.alpha > 0 ? ggx_vndf_reflection_pdf(wo, wi, l.alpha) : cosine_pdf(wi));
        }
        return p;
    }
};

class TableMaterial final : public Material {
  public:
    TableMaterial(std::shared_ptr<const BrdfSource> source, TableSampler sampler)
        : source_(std::move(source)), sampler_(std::move(sampler)) {}

    Rgb eval(const Vec3d& wi, const Vec3d& wo) const override {
        if (wi.z <= 0 || wo.z <= 0) return {};
        double v[3];
        source_->eval(wi, wo, std::span<double>(v, 3));
        return {v[0], v[1], v[2]};
    }

    using Material::sample;
    std::optional<BsdfSample> sample(const Vec3d& wo, const BsdfUniforms& u) const override {
        // The stratified pair places the cosine direction, or picks the table cell and the
        // position in ϑ within it; the slice and φ within the cell take the extra pair.
        const Vec3d wi = u.select < kCosineShare ? sample_cosine(u.u1, u.u2) : sampler_.sample(wo, u.v1, u.u1, u.u2, u.v2);
        if (wi.z <= 0) return std::nullopt;
        const double p = pdf(wo, wi);
        if (!(p > 0) || !std::isfinite(p)) return std::nullopt;
        return BsdfSample{wi, eval(wi, wo), p};
    }

    double pdf(const Vec3d& wo, const Vec3d& wi) const override {
        return kCosineShare * cosine_pdf(wi) + (1 - kCosineShare) * sampler_.pdf(wo, wi);
    }

    std::string to_string() const override { return "material{table sampler " + sampler_.grid().to_string() + ", " + source_->describe() + "}"; }

  private:
    static constexpr double kCosineShare = 0.1;
    std::shared_ptr<const BrdfSource> source_;
    TableSampler sampler_;
};

}  // namespace

Vec3d sample_ggx_vndf_reflection(const Vec3d& wo, double alpha, double u1, double u2) {
    // Heitz 2018: stretch the view, sample the projected hemisphere, unstretch.
    // Unit-scale vectors here and below: sqrt(a·a) cannot overflow (normalize_fast).
    const Vec3d vh = normalize_fast(Vec3d{alpha * wo.x, alpha * wo.y, wo.z});
    const double lensq = vh.x * vh.x + vh.y * vh.y;
    const Vec3d t1 = lensq > 0 ? Vec3d{-vh.y, vh.x, 0} / std::sqrt(lensq) : Vec3d{1, 0, 0};
    const Vec3d t2 = cross(vh, t1);
    const double r = std::sqrt(u1), phi = 2 * kPi * u2;
    const double p1 = r * std::cos(phi);
    double p2 = r * std::sin(phi);
    const double s = 0.5 * (1 + vh.z);
    p2 = (1 - s) * std::sqrt(std::max(0.0, 1 - p1 * p1)) + s * p2;
    const Vec3d nh = t1 * p1 + t2 * p2 + vh * std::sqrt(std::max(0.0, 1 - p1 * p1 - p2 * p2));
    const Vec3d h = normalize_fast(Vec3d{alpha * nh.x, alpha * nh.y, std::max(0.0, nh.z)});
    return h * (2 * dot(wo, h)) - wo;
}

double ggx_vndf_reflection_pdf(const Vec3d& wo, const Vec3d& wi, double alpha) {
    const Vec3d sum = wo + wi;
    const double len = length_fast(sum);
    if (!(len > 0) || wo.z <= 0) return 0;
    const Vec3d h = sum / len;
    if (dot(wo, h) <= 0) return 0;
    return ggx_g1(wo.z, alpha) * ggx_distribution(h, alpha) / (4 * wo.z);
}

std::unique_ptr<Material> make_analytic_material(std::shared_ptr<const AnalyticBrdf> brdf) {
    return std::make_unique<AnalyticMaterial>(std::move(brdf));
}

std::unique_ptr<Material> make_lambert_material(const Rgb& albedo) {
    return make_analytic_material(std::make_shared<LambertBrdf>(albedo));
}

Result<std::unique_ptr<Material>> make_table_material(std::shared_ptr<const BrdfSource> source,
                                                      const BrdfTable& sampling_table) {
    const std::vector<std::string> bands = source->band_names();
    if (bands != std::vector<std::string>{"r", "g", "b"})
        return unexpected(ErrorCode::Unsupported,
                          str(source->describe(), ": the renderer needs bands r, g, b; this BRDF has ", bands.size(),
                              " bands"));
    auto sampler = TableSampler::create(sampling_table);
    if (!sampler) return sampler.error();
    return std::unique_ptr<Material>(new TableMaterial(std::move(source), std::move(*sampler)));
}

Result<std::unique_ptr<Material>> make_material(const SceneMaterial& m) {
    switch (m.type) {
        case SceneMaterialType::Lambert:
            BRDFKIT_TRY(validate_lambert_albedo(m.albedo));
            return make_lambert_material(m.albedo);
        case SceneMaterialType::Ggx:
            BRDFKIT_TRY(validate(m.ggx));
            return make_analytic_material(std::make_shared<GgxBrdf>(m.ggx));
        case SceneMaterialType::Analytic: {
            auto b = make_analytic_brdf(m.preset);
            if (!b) return b.error();
            return make_analytic_material(std::shared_ptr<const AnalyticBrdf>(std::move(*b)));
        }
        case SceneMaterialType::Table: {
            auto table = read_brdf_table(m.file);
            if (!table) return table.error();
            auto source = open_brdf_source(m.file.string());
            if (!source) return source.error();
            auto mat = make_table_material(std::shared_ptr<const BrdfSource>(std::move(*source)), *table);
            if (!mat) return unexpected(mat.error().code, m.file.string() + ": " + mat.error().message);
            return mat;
        }
        case SceneMaterialType::Merl: {
            const MerlPositions pos = m.merl_edge_positions ? MerlPositions::Edge : MerlPositions::Center;
            auto merl = read_merl(m.file);
            if (!merl) return merl.error();
            auto grid = parse_table_grid("accurate");
            auto table = merl_to_table(*merl, *grid, pos);
            if (!table) return table.error();
            auto source = open_brdf_source(m.file.string(), pos);
            if (!source) return source.error();
            return make_table_material(std::shared_ptr<const BrdfSource>(std::move(*source)), *table);
        }
    }
    return unexpected(ErrorCode::InvalidArgument, "unknown material type");
}

}  // namespace brdfkit
