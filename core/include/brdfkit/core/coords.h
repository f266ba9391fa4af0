// coords.h — the (σ, ϑ, φ) coordinates of docs/design.md and the Rusinkiewicz half/difference angles
// used by MERL files.
//
// Local frame: normal n = +z; ωi points from the surface to the light, ωo to the viewer.
//   r = mirror of ωi about n = (−ωi.x, −ωi.y, ωi.z)
//   σ = ∠(n, r) = θi ∈ [0, π/2]        ϑ = ∠(r, ωo) ∈ [0, π]   (the aspecular angle)
//   t1 = (n − cos σ·r)/sin σ (toward the normal), t2 = r × t1
//   ωo = cos ϑ·r + sin ϑ·(cos φ·t1 + sin φ·t2),  φ ∈ (−π, π]
// φ = 0 tilts the view from the mirror direction toward the normal, φ = π toward grazing.
//
// With ωi = (sin σ cos φi, sin σ sin φi, cos σ) the basis is t1 = (cos σ cos φi, cos σ sin φi,
// sin σ), t2 = (−sin φi, cos φi, 0): both stay defined as σ → 0 once φi is fixed, so the only
// convention needed is φi = 0 when ωi = n exactly. φ is undefined at ϑ = 0 (returned as 0).
//
// Numerics: no acos of a dot product; ϑ = 2·atan2(|ωo − r|, |ωo + r|), φ and σ by atan2, so the
// round trip holds to ~1e-15 rad in double even at σ, ϑ < 1e-7 and θo within 1e-6 of π/2
// (φ's error then scales as 1e-16/sin ϑ, i.e. the direction itself stays exact).
#pragma once
#include <brdfkit/core/vec.h>
#include <cmath>
#include <numbers>
#include <string>

namespace brdfkit {

template <typename T>
struct SpecularCoords {
    T sigma = 0;     // angle of the mirror direction from the normal, [0, π/2] for ωi above
    T vartheta = 0;  // angle between mirror and view directions, [0, π]
    T phi = 0;       // view's rotation about the mirror direction, (−π, π]

    std::string to_string() const;
};
using SpecularCoordsd = SpecularCoords<double>;
using SpecularCoordsf = SpecularCoords<float>;

template <typename T>
struct DirectionPair {
    Vec3<T> wi;  // toward the light
    Vec3<T> wo;  // toward the viewer
};

// Unit (cos φi, sin φi) of ωi's azimuth; (1, 0) when ωi is exactly the normal.
template <typename T>
void incidence_azimuth(const Vec3<T>& wi, T& cos_phi_i, T& sin_phi_i) {
    const T rho = std::hypot(wi.x, wi.y);
    if (rho > T(0)) {
        cos_phi_i = wi.x / rho;
        sin_phi_i = wi.y / rho;
    } else {
        cos_phi_i = T(1);
        sin_phi_i = T(0);
    }
}

// (ωi, ωo) → (σ, ϑ, φ). Inputs must be unit vectors; ωi.z ≥ 0 gives σ ∈ [0, π/2].
template <typename T>
SpecularCoords<T> to_specular(const Vec3<T>& wi, const Vec3<T>& wo) {
    T cos_phi_i, sin_phi_i;
    incidence_azimuth(wi, cos_phi_i, sin_phi_i);
    const T rho = std::hypot(wi.x, wi.y);
    const T sigma = std::atan2(rho, wi.z);
    const Vec3<T> r{-wi.x, -wi.y, wi.z};
    const T vartheta = T(2) * std::atan2(length(wo - r), length(wo + r));
    // Components of ωo across r in (t1, t2); t1 uses ωi's own cos σ = wi.z and sin σ = rho.
    const Vec3<T> t1{wi.z * cos_phi_i, wi.z * sin_phi_i, rho};
    const Vec3<T> t2{-sin_phi_i, cos_phi_i, T(0)};
    const T a = dot(wo, t1), b = dot(wo, t2);
    const T phi = (a == T(0) && b == T(0)) ? T(0) : std::atan2(b, a);
    return {sigma, vartheta, phi};
}

// (σ, ϑ, φ) → (ωi, ωo), with ωi at azimuth `phi_i` (default 0: ωi in the +x half of the xz plane).
template <typename T>
DirectionPair<T> from_specular(const SpecularCoords<T>& c, T phi_i = T(0)) {
    const T cs = std::cos(c.sigma), ss = std::sin(c.sigma);
    const T cpi = std::cos(phi_i), spi = std::sin(phi_i);
    const Vec3<T> wi{ss * cpi, ss * spi, cs};
    const Vec3<T> r{-wi.x, -wi.y, wi.z};
    const Vec3<T> t1{cs * cpi, cs * spi, ss};
    const Vec3<T> t2{-spi, cpi, T(0)};
    const T cv = std::cos(c.vartheta), sv = std::sin(c.vartheta);
    const Vec3<T> wo = r * cv + (t1 * std::cos(c.phi) + t2 * std::sin(c.phi)) * sv;
    return {wi, wo};
}

// n·ωo from the coordinates alone: cos θo = cos ϑ cos σ + sin ϑ sin σ cos φ.
template <typename T>
T cos_theta_o(const SpecularCoords<T>& c) {
    return std::cos(c.vartheta) * std::cos(c.sigma) +
           std::sin(c.vartheta) * std::sin(c.sigma) * std::cos(c.phi);
}

// Isotropy: f(σ, ϑ, φ) = f(σ, ϑ, −φ), so tables keep φ ∈ [0, π].
template <typename T>
T fold_phi(T phi) {
    T p = std::fmod(std::abs(phi), T(2) * std::numbers::pi_v<T>);
    return p > std::numbers::pi_v<T> ? T(2) * std::numbers::pi_v<T> - p : p;
}

// The car-paint industry's multi-angle geometries ("45as15": light at 45°, view 15° from the
// specular direction). Aspecular angles are positive toward the normal / the light (φ = 0) and
// negative toward grazing (φ = π), all in the plane of incidence.
template <typename T>
SpecularCoords<T> aspecular_coords(T incidence, T aspecular) {
    return {incidence, std::abs(aspecular), aspecular >= T(0) ? T(0) : std::numbers::pi_v<T>};
}

// Rusinkiewicz (1998) half/difference angles, the parameterisation of MERL files.
template <typename T>
struct HalfDiffCoords {
    T theta_h = 0;  // half vector from the normal, [0, π/2]
    T theta_d = 0;  // ωi from the half vector, [0, π/2]
    T phi_d = 0;    // ωi's azimuth about the half vector, (−π, π]
};

template <typename T>
HalfDiffCoords<T> to_half_diff(const Vec3<T>& wi, const Vec3<T>& wo) {
    const Vec3<T> sum = wi + wo;
    const T len = length(sum);
    // ωo = −ωi has no half vector; take the normal, which keeps the result finite.
    const Vec3<T> h = len > T(0) ? sum / len : Vec3<T>{0, 0, 1};
    const T theta_h = std::atan2(std::hypot(h.x, h.y), h.z);
    const T phi_h = std::atan2(h.y, h.x);
    // Rotate ωi by −φh about z, then by −θh about y: the half vector becomes +z.
    const T cp = std::cos(phi_h), sp = std::sin(phi_h);
    const Vec3<T> a{cp * wi.x + sp * wi.y, -sp * wi.x + cp * wi.y, wi.z};
    const T ct = std::cos(theta_h), st = std::sin(theta_h);
    const Vec3<T> d{ct * a.x - st * a.z, a.y, st * a.x + ct * a.z};
    return {theta_h, std::atan2(std::hypot(d.x, d.y), d.z), std::atan2(d.y, d.x)};
}

// Inverse of to_half_diff with the half vector at azimuth `phi_h` (isotropic BRDFs ignore it).
template <typename T>
DirectionPair<T> from_half_diff(const HalfDiffCoords<T>& c, T phi_h = T(0)) {
    const Vec3<T> d = spherical_direction(c.theta_d, c.phi_d);
    const T ct = std::cos(c.theta_h), st = std::sin(c.theta_h);
    const Vec3<T> a{ct * d.x + st * d.z, d.y, -st * d.x + ct * d.z};
    const T cp = std::cos(phi_h), sp = std::sin(phi_h);
    const Vec3<T> wi{cp * a.x - sp * a.y, sp * a.x + cp * a.y, a.z};
    const Vec3<T> h = spherical_direction(c.theta_h, phi_h);
    const Vec3<T> wo = h * (T(2) * dot(wi, h)) - wi;
    return {wi, wo};
}

}  // namespace brdfkit
