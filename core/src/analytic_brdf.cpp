// analytic_brdf.cpp — Lambert, GGX and layered car-paint BRDFs, their parameter checks and the
// named presets (analytic_brdf.h).
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/check.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <utility>

namespace brdfkit {
namespace {

constexpr double kInvPi = std::numbers::inv_pi;

std::string rgb_string(const Rgb& c) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "(%.6g, %.6g, %.6g)", c.r, c.g, c.b);
    return buf;
}

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

Result<void> check_range(const char* what, double v, double lo, double hi) {
    if (!(v >= lo && v <= hi)) {  // also rejects NaN
        return unexpected(ErrorCode::InvalidArgument, std::string(what) + " = " + num(v) +
                                                          " is outside [" + num(lo) + ", " +
                                                          num(hi) + "]");
    }
    return {};
}

Result<void> check_rgb(const char* what, const Rgb& c) {
    const std::string w(what);
    BRDFKIT_TRY(check_range((w + ".r").c_str(), c.r, 0, 1));
    BRDFKIT_TRY(check_range((w + ".g").c_str(), c.g, 0, 1));
    BRDFKIT_TRY(check_range((w + ".b").c_str(), c.b, 0, 1));
    return {};
}

// GGX reflection lobe without tint: F(ωi·h, η) · D(h) · V(ωi, ωo). Both directions above the
// horizon. The half vector exists because ωi.z + ωo.z > 0; the fallback to n only catches a sum
// that underflows (both z below ~1e-300).
double ggx_lobe(const Vec3d& wi, const Vec3d& wo, double alpha, double eta) {
    const Vec3d sum = wi + wo;  // IEEE addition commutes: identical for (wo, wi)
    const double len = length(sum);
    const Vec3d h = len > 1e-300 ? sum / len : Vec3d{0, 0, 1};
    // cos θd = ωi·h = ωo·h for unit vectors; the mean keeps the value symmetric bit for bit.
    const double cos_d = 0.5 * (dot(wi, h) + dot(wo, h));
    return fresnel_dielectric(cos_d, eta) * ggx_distribution(h, alpha) * ggx_visibility(wi.z, wo.z, alpha);
}

// ωi refracted into a medium of index η (η ≥ 1) at the macro surface, still pointing up: the
// tangential part shrinks by 1/η (Snell), z follows from unit length.
Vec3d refract_into(const Vec3d& w, double eta) {
    const double s2 = (w.x * w.x + w.y * w.y) / (eta * eta);
    return {w.x / eta, w.y / eta, std::sqrt(std::max(0.0, 1 - s2))};
}

}  // namespace

// --- parameter checks -------------------------------------------------------------------------

Result<void> validate_lambert_albedo(const Rgb& albedo) { return check_rgb("lambert albedo", albedo); }

Result<void> validate(const GgxParams& p) {
    BRDFKIT_TRY(check_range("ggx alpha", p.alpha, kMinGgxAlpha, kMaxGgxAlpha));
    if (!(p.eta > 0)) {  // +inf is allowed (F ≡ 1)
        return unexpected(ErrorCode::InvalidArgument,
                          "ggx eta = " + num(p.eta) + " must be > 0 (or +inf for F = 1)");
    }
    return check_rgb("ggx tint", p.tint);
}

Result<void> validate(const LayeredPaintParams& p) {
    BRDFKIT_TRY(check_range("layered-paint coat_alpha", p.coat_alpha, kMinGgxAlpha, kMaxGgxAlpha));
    BRDFKIT_TRY(check_range("layered-paint coat_eta", p.coat_eta, 1.0, 3.0));
    BRDFKIT_TRY(check_rgb("layered-paint flake_color", p.flake_color));
    BRDFKIT_TRY(check_rgb("layered-paint flake_color_flop", p.flake_color_flop));
    BRDFKIT_TRY(check_range("layered-paint flake_travel_angle", p.flake_travel_angle, 1e-6,
                            std::numbers::pi / 2));
    BRDFKIT_TRY(check_range("layered-paint flake_alpha", p.flake_alpha, kMinGgxAlpha, kMaxGgxAlpha));
    BRDFKIT_TRY(check_range("layered-paint flake_weight", p.flake_weight, 0.0, 1.0));
    return check_rgb("layered-paint base_color", p.base_color);
}

// --- Lambert ----------------------------------------------------------------------------------

LambertBrdf::LambertBrdf(Rgb albedo, std::string name) : albedo_(albedo), name_(std::move(name)) {
    const Result<void> ok = validate_lambert_albedo(albedo_);
    BRDFKIT_CHECK_MSG(ok.has_value(), ok.error().message);
}

Rgb LambertBrdf::eval(const Vec3d& wi, const Vec3d& wo) const {
    if (!(wi.z > 0) || !(wo.z > 0)) return {};
    return {albedo_.r * kInvPi, albedo_.g * kInvPi, albedo_.b * kInvPi};
}

std::string LambertBrdf::to_string() const {
    return name_ + "{lambert albedo=" + rgb_string(albedo_) + "}";
}

// --- GGX --------------------------------------------------------------------------------------

GgxBrdf::GgxBrdf(GgxParams params, std::string name) : params_(params), name_(std::move(name)) {
    const Result<void> ok = validate(params_);
    BRDFKIT_CHECK_MSG(ok.has_value(), ok.error().message);
}

Rgb GgxBrdf::eval(const Vec3d& wi, const Vec3d& wo) const {
    if (!(wi.z > 0) || !(wo.z > 0)) return {};
    const double v = ggx_lobe(wi, wo, params_.alpha, params_.eta);
    return {params_.tint.r * v, params_.tint.g * v, params_.tint.b * v};
}

std::string GgxBrdf::to_string() const {
    return name_ + "{ggx alpha=" + num(params_.alpha) + ", eta=" + num(params_.eta) +
           ", tint=" + rgb_string(params_.tint) + "}";
}

// --- layered paint ----------------------------------------------------------------------------

LayeredPaintBrdf::LayeredPaintBrdf(LayeredPaintParams params, std::string name)
    : params_(params), name_(std::move(name)) {
    const Result<void> ok = validate(params_);
    BRDFKIT_CHECK_MSG(ok.has_value(), ok.error().message);
}

Rgb LayeredPaintBrdf::eval(const Vec3d& wi, const Vec3d& wo) const {
    if (!(wi.z > 0) || !(wo.z > 0)) return {};
    const LayeredPaintParams& p = params_;
    const double eta = p.coat_eta;

    // Clearcoat reflection at the outer interface.
    const double coat = ggx_lobe(wi, wo, p.coat_alpha, eta);

    // Transmission in and out through the smooth macro interface. F(θo) outside equals F(θo')
    // inside (Fresnel is symmetric for a refracted pair), so both use the outside cosines.
    // 1/η²: radiance L/n² is invariant across the interface, so leaving the denser coat the
    // radiance is compressed by 1/η² (the solid angle widens by η² cos θ'/cos θ).
    const double trans = (1 - fresnel_dielectric(wi.z, eta)) * (1 - fresnel_dielectric(wo.z, eta)) /
                         (eta * eta);

    const Vec3d wi_c = refract_into(wi, eta);
    const Vec3d wo_c = refract_into(wo, eta);

    // Metallic flakes: GGX with F ≡ 1 (a metal's reflectance is its colour), colour travel by the
    // half angle inside the coat. sin²θh' from the tangential components, symmetric in ωi', ωo'.
    double flake = 0;
    double t = 0;
    if (p.flake_weight > 0) {
        const Vec3d sum = wi_c + wo_c;  // z ≥ 2·sqrt(1 − 1/η²) > 0 for η > 1; ≥ 2 z otherwise
        const double len = length(sum);
        const Vec3d h = len > 1e-300 ? sum / len : Vec3d{0, 0, 1};
        flake = ggx_distribution(h, p.flake_alpha) * ggx_visibility(wi_c.z, wo_c.z, p.flake_alpha);
        const double s2 = h.x * h.x + h.y * h.y;
        const double st = std::sin(p.flake_travel_angle);
        t = s2 / (s2 + st * st);
    }
    const double fw = p.flake_weight * flake;
    const double lw = (1 - p.flake_weight) * kInvPi;
    auto base = [&](double face, double flop, double pigment) {
        return fw * ((1 - t) * face + t * flop) + lw * pigment;
    };
    return {coat + trans * base(p.flake_color.r, p.flake_color_flop.r, p.base_color.r),
            coat + trans * base(p.flake_color.g, p.flake_color_flop.g, p.base_color.g),
            coat + trans * base(p.flake_color.b, p.flake_color_flop.b, p.base_color.b)};
}

std::string LayeredPaintBrdf::to_string() const {
    const LayeredPaintParams& p = params_;
    return name_ + "{layered-paint coat_alpha=" + num(p.coat_alpha) + ", coat_eta=" + num(p.coat_eta) +
           ", flake_color=" + rgb_string(p.flake_color) + ", flake_color_flop=" +
           rgb_string(p.flake_color_flop) + ", flake_travel_angle=" + num(p.flake_travel_angle) +
           ", flake_alpha=" + num(p.flake_alpha) + ", flake_weight=" + num(p.flake_weight) +
           ", base_color=" + rgb_string(p.base_color) + "}";
}

// --- presets ----------------------------------------------------------------------------------

namespace {

struct Preset {
    const char* name;
    std::unique_ptr<AnalyticBrdf> (*make)(const char* name);
};

LayeredPaintParams solid(Rgb base, double coat_alpha) {
    LayeredPaintParams p;
    p.coat_alpha = coat_alpha;
    p.flake_weight = 0;
    p.base_color = base;
    return p;
}

LayeredPaintParams metallic(Rgb face, Rgb flop, double travel, double flake_alpha, double weight,
                            Rgb base) {
    LayeredPaintParams p;
    p.coat_alpha = 0.02;
    p.flake_color = face;
    p.flake_color_flop = flop;
    p.flake_travel_angle = travel;
    p.flake_alpha = flake_alpha;
    p.flake_weight = weight;
    p.base_color = base;
    return p;
}

// Values chosen to look like their names; not measured paints.
const Preset kPresets[] = {
    {"lambert-grey", [](const char* n) -> std::unique_ptr<AnalyticBrdf> {
         return std::make_unique<LambertBrdf>(Rgb{0.5, 0.5, 0.5}, n);
     }},
    {"white-reference", [](const char* n) -> std::unique_ptr<AnalyticBrdf> {
         return std::make_unique<LambertBrdf>(Rgb{0.99, 0.99, 0.99}, n);
     }},
    {"ggx-glossy", [](const char* n) -> std::unique_ptr<AnalyticBrdf> {
         return std::make_unique<GgxBrdf>(GgxParams{0.1, 1.5, {1, 1, 1}}, n);
     }},
    {"solid-red", [](const char* n) -> std::unique_ptr<AnalyticBrdf> {
         return std::make_unique<LayeredPaintBrdf>(solid({0.60, 0.035, 0.03}, 0.03), n);
     }},
    {"metallic-silver", [](const char* n) -> std::unique_ptr<AnalyticBrdf> {
         return std::make_unique<LayeredPaintBrdf>(
             metallic({0.88, 0.88, 0.90}, {0.80, 0.80, 0.83}, 0.25, 0.22, 0.8, {0.30, 0.30, 0.31}), n);
     }},
    {"metallic-blue", [](const char* n) -> std::unique_ptr<AnalyticBrdf> {
         return std::make_unique<LayeredPaintBrdf>(
             metallic({0.35, 0.50, 0.90}, {0.10, 0.16, 0.55}, 0.3, 0.28, 0.7, {0.02, 0.05, 0.28}), n);
     }},
    {"pearl-colorshift", [](const char* n) -> std::unique_ptr<AnalyticBrdf> {
         return std::make_unique<LayeredPaintBrdf>(
             metallic({0.15, 0.80, 0.55}, {0.70, 0.15, 0.80}, 0.25, 0.35, 0.9, {0.05, 0.05, 0.08}), n);
     }},
    {"glossy-black", [](const char* n) -> std::unique_ptr<AnalyticBrdf> {
         return std::make_unique<LayeredPaintBrdf>(solid({0.012, 0.012, 0.014}, 0.015), n);
     }},
    {"clearcoat-sharp", [](const char* n) -> std::unique_ptr<AnalyticBrdf> {
         return std::make_unique<LayeredPaintBrdf>(solid({0.45, 0.45, 0.45}, 0.01), n);
     }},
};

}  // namespace

std::vector<std::string> analytic_brdf_names() {
    std::vector<std::string> names;
    for (const Preset& p : kPresets) names.emplace_back(p.name);
    return names;
}

Result<std::unique_ptr<AnalyticBrdf>> make_analytic_brdf(std::string_view preset_name) {
    for (const Preset& p : kPresets) {
        if (preset_name == p.name) return p.make(p.name);
    }
    std::string valid;
    for (const Preset& p : kPresets) valid += (valid.empty() ? "" : ", ") + std::string(p.name);
    return unexpected(ErrorCode::NotFound, "no analytic BRDF preset named '" +
                                               std::string(preset_name) + "'; valid names: " + valid);
}

}  // namespace brdfkit
