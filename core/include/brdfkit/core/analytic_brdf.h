// analytic_brdf.h — analytic reference BRDFs: Lambert, a GGX microfacet lobe with exact dielectric
// Fresnel, and a layered car-paint model (clearcoat over metallic flakes and pigment). They are the
// ground truth of the acquisition simulator, the fits, the MERL import tests and the renderer.
//
// Conventions (coords.h): local frame with the normal n = +z; ωi points from the surface to the
// light, ωo from the surface to the viewer; both are unit vectors (a precondition, not checked in
// eval for speed). eval() returns the BRDF f in 1/sr per linear Rec.709 RGB channel, WITHOUT the
// cosine factor, and 0 when either direction is at or below the horizon (z <= 0). Every model is
// isotropic and reciprocal (f(ωi, ωo) = f(ωo, ωi) holds bit for bit: the formulas are written
// symmetrically), finite for every z > 0 — including α = 1e-4 exactly at the mirror direction,
// grazing angles and ωi = ωo = n — thread-safe, and eval() does not allocate.
//
// Roughness convention: α is the GGX width parameter itself (α = "roughness", not roughness²),
// α ∈ [1e-4, 1]. D(h) = α² / (π (α² cos²θh + sin²θh)²), so D(n) = 1/(π α²) ≈ 3.2e7 at α = 1e-4.
#pragma once
#include <brdfkit/core/color.h>
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>

#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

// ---------------------------------------------------------------------------------------------
// Microfacet building blocks (exposed for tests, the fits and the renderer's sampling code).

// Smallest / largest GGX α the models accept.
inline constexpr double kMinGgxAlpha = 1e-4;
inline constexpr double kMaxGgxAlpha = 1.0;

// GGX (Trowbridge–Reitz) normal distribution D(h) in 1/sr for a unit half vector `h` in the local
// frame, `alpha` in [kMinGgxAlpha, kMaxGgxAlpha]. Normalised so that ∫ D(h) cos θh dωh = 1 over
// the upper hemisphere. Returns 0 for h.z <= 0. sin²θh is taken from h.x² + h.y², so D stays
// accurate (no cancellation) right at the peak.
double ggx_distribution(const Vec3d& h, double alpha);

// Height-correlated Smith visibility V = G2(ωi, ωo) / (4 cos θi cos θo) for GGX, in the form
//   V = 0.5 / (cos θo · sqrt(α² + (1−α²) cos²θi) + cos θi · sqrt(α² + (1−α²) cos²θo))
// (Heitz 2014; Filament), which stays finite at grazing. Cosines are clamped from below at 1e-12
// so that even z = 1e-300 gives a finite (if huge) value; that only alters directions within
// 1e-12 rad of the horizon. Symmetric in its two cosine arguments bit for bit.
double ggx_visibility(double cos_theta_i, double cos_theta_o, double alpha);

// Exact unpolarised Fresnel reflectance of a smooth dielectric interface, (Rs + Rp)/2.
// `cos_theta_i` is the cosine of the incidence angle on the incident side (its absolute value is
// used, clamped to 1); `eta` = n_transmitted / n_incident > 0. eta > 1: outside a denser medium
// (F(0) = ((η−1)/(η+1))², F → 1 at grazing); eta < 1: inside it, with F = 1 at and beyond the
// critical angle asin(η) (total internal reflection). eta = +inf gives F ≡ 1 (the limit of the
// formula; used as a "perfect mirror" Fresnel for metallic flakes and white-furnace tests).
double fresnel_dielectric(double cos_theta_i, double eta);

// ---------------------------------------------------------------------------------------------
// The interface.

// An isotropic BRDF in the local frame (normal +z). eval() returns f in 1/sr, linear Rec.709 RGB,
// cosine NOT included; 0 when either direction is below the horizon (z <= 0). Thread-safe, no
// allocation in eval(). Directions must be unit vectors.
class AnalyticBrdf {
  public:
    virtual ~AnalyticBrdf() = default;
    virtual Rgb eval(const Vec3d& wi, const Vec3d& wo) const = 0;
    // A short identifier: the model ("lambert", "ggx", "layered-paint") or the preset's name.
    virtual std::string name() const = 0;
    // The name and every parameter, for logs and test failure messages.
    virtual std::string to_string() const = 0;
};

// f = albedo / π. Albedo components in [0, 1].
class LambertBrdf : public AnalyticBrdf {
  public:
    // Aborts (BRDFKIT_CHECK) on a component outside [0, 1] or not finite; validate untrusted
    // values with validate_lambert_albedo() first.
    explicit LambertBrdf(Rgb albedo, std::string name = "lambert");
    Rgb eval(const Vec3d& wi, const Vec3d& wo) const override;
    std::string name() const override { return name_; }
    std::string to_string() const override;
    const Rgb& albedo() const { return albedo_; }

  private:
    Rgb albedo_;
    std::string name_;
};

// GGX (Trowbridge–Reitz) microfacet lobe with height-correlated Smith masking-shadowing and the
// exact unpolarised dielectric Fresnel for the relative index `eta` (no Schlick):
//   f = tint · F(ωi·h, η) · D(h) · V(ωi, ωo),   h = normalize(ωi + ωo).
// alpha ∈ [1e-4, 1] (α itself, not roughness²); eta > 0 or +inf (F ≡ 1, a perfect conductor);
// tint components in [0, 1] multiply the lobe (metallic flake colour). Single scattering only:
// light scattered more than once between microfacets is lost — with F ≡ 1 at normal incidence
// ρ = 0.99 at α = 0.1, 0.88 at α = 0.3 and 1 − ln 2 ≈ 0.31 at α = 1 (where half the microfacets
// face more than 45° away and send normal light below the horizon).
struct GgxParams {
    double alpha = 0.1;
    double eta = 1.5;
    Rgb tint{1, 1, 1};
};

class GgxBrdf : public AnalyticBrdf {
  public:
    // Aborts (BRDFKIT_CHECK) on invalid parameters; check untrusted ones with validate() first.
    explicit GgxBrdf(GgxParams params, std::string name = "ggx");
    Rgb eval(const Vec3d& wi, const Vec3d& wo) const override;
    std::string name() const override { return name_; }
    std::string to_string() const override;
    const GgxParams& params() const { return params_; }

  private:
    GgxParams params_;
    std::string name_;
};

// Layered car paint: a dielectric clearcoat (GGX lobe, index coat_eta ≈ 1.5, small coat_alpha)
// over a base seen through the coat. The base is
//   base(ωi', ωo') = flake_weight · flake(ωi', ωo') + (1 − flake_weight) · base_color / π,
// where flake is a GGX lobe of width flake_alpha with F ≡ 1 (metal flakes), coloured by a blend
// from flake_color at the face (half vector h' inside the coat near the normal) to
// flake_color_flop at larger half angles (colour travel, the goniochromatic pearl effect):
//   t = sin²θh' / (sin²θh' + sin²(flake_travel_angle)),  colour = (1−t)·face + t·flop.
// ωi', ωo' are ωi, ωo refracted into the coat at the (smooth) macro surface. The total is
//   f = coat(ωi, ωo) + (1 − F(θi)) (1 − F(θo)) / η² · base(ωi', ωo').
// Approximations: single scattering through the coat (no inter-reflection between coat and
// base), refraction at the macro normal (the coat's roughness ignored for transmission), and the
// light the coat reflects back down to the base — including all of it beyond the critical angle
// (total internal reflection) — is lost, not returned. This keeps reciprocity exact and the
// directional albedo ≤ 1.
struct LayeredPaintParams {
    double coat_alpha = 0.02;           // clearcoat GGX α, [1e-4, 1]
    double coat_eta = 1.5;              // clearcoat refractive index (outside is air), [1, 3]
    Rgb flake_color{0.8, 0.8, 0.8};     // flake reflectance at the face, components in [0, 1]
    Rgb flake_color_flop{0.8, 0.8, 0.8};  // flake reflectance at large half angles, [0, 1]
    double flake_travel_angle = 0.25;   // half angle in the coat (rad) where t = 1/2, (0, π/2]
    double flake_alpha = 0.3;           // flake GGX α, [1e-4, 1]
    double flake_weight = 0.0;          // share of the base covered by flakes, [0, 1]
    Rgb base_color{0.5, 0.5, 0.5};      // pigment (Lambert) albedo under the coat, [0, 1]
};

class LayeredPaintBrdf : public AnalyticBrdf {
  public:
    // Aborts (BRDFKIT_CHECK) on invalid parameters; check untrusted ones with validate() first.
    explicit LayeredPaintBrdf(LayeredPaintParams params, std::string name = "layered-paint");
    Rgb eval(const Vec3d& wi, const Vec3d& wo) const override;
    std::string name() const override { return name_; }
    std::string to_string() const override;
    const LayeredPaintParams& params() const { return params_; }

  private:
    LayeredPaintParams params_;
    std::string name_;
};

// Parameter checks for values from files or the command line. Errors: InvalidArgument naming the
// field, its value and the accepted range.
[[nodiscard]] Result<void> validate_lambert_albedo(const Rgb& albedo);
[[nodiscard]] Result<void> validate(const GgxParams& params);
[[nodiscard]] Result<void> validate(const LayeredPaintParams& params);

// ---------------------------------------------------------------------------------------------
// Presets. `analytic:NAME` on the CLI maps to these:
//   lambert-grey      Lambert, albedo 0.5
//   white-reference   Lambert, albedo 0.99 (the lab's white standard, docs/capture.md)
//   ggx-glossy        bare GGX dielectric lobe, α = 0.1, η = 1.5
//   solid-red         layered, no flakes, red pigment
//   metallic-silver   layered, neutral flakes
//   metallic-blue     layered, blue flakes darkening toward the flop
//   pearl-colorshift  layered, strong flake colour travel green-cyan → violet (the demo's paint)
//   glossy-black      layered, near-black pigment under a very smooth coat
//   clearcoat-sharp   layered, grey pigment under a clearcoat of α = 0.01 (a mirror peak about
//                     10³ above the diffuse level: the bracketing test case)

// Errors: NotFound, whose message lists the valid names.
[[nodiscard]] Result<std::unique_ptr<AnalyticBrdf>> make_analytic_brdf(std::string_view preset_name);
std::vector<std::string> analytic_brdf_names();

// ---------------------------------------------------------------------------------------------
// Directional albedo ρ(ωi) = ∫ f(ωi, ωo) cos θo dωo per channel (dimensionless).
//
// Integrated in the (ϑ, φ) coordinates about the mirror direction (coords.h) with the sin ϑ
// Jacobian; for each φ the ϑ range is cut exactly at the horizon (cos θo = 0), so the integrand is
// smooth on its domain. Both axes use logarithmic variables (ϑ = e^t; φ = e^s near 0 and
// π − e^s near π) so that lobes from 1e-7 rad to π wide — GGX α = 1e-4 seen at 89.9°, where the
// lobe is only ~2α cos σ wide across the plane of incidence — become smooth bumps, and nested
// globally adaptive Gauss–Kronrod (7/15) quadrature refines until the estimated absolute error
// is below `tolerance`. Isotropy (f symmetric in φ) halves the φ range. The neglected caps
// ϑ < 1e-10 and φ < 1e-10 are accounted for analytically or bounded far below 1e-6.
struct AlbedoResult {
    Rgb albedo;                 // ρ per channel
    double error_estimate = 0;  // estimated absolute error bound (max over channels)
    long evaluations = 0;       // BRDF evaluations used
    bool converged = false;     // false if the interval budget ran out before `tolerance`

    std::string to_string() const;
};

// `theta_i` ∈ [0, π/2] (aborts otherwise: a caller bug), `tolerance` > 0 absolute.
AlbedoResult integrate_directional_albedo(const AnalyticBrdf& brdf, double theta_i,
                                          double tolerance = 1e-3);
Rgb directional_albedo(const AnalyticBrdf& brdf, double theta_i, double tolerance = 1e-3);

}  // namespace brdfkit
