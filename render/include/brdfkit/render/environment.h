// environment.h — the distant lights: an equirectangular HDRI (or a uniform sky) and
// directional lights (delta or small uniform discs, e.g. the sun).
//
// Environment map: radiance in W/(sr·m²) per linear Rec.709 channel, looked up by nearest
// pixel (piecewise constant, the convention of hdr_image.h / docs/equirect.md, rotated about
// +z and scaled). Sampling picks a pixel with probability ∝ w · Ω_pixel — Ω_pixel the exact
// solid angle of the pixel's row (equirect_pixel_solid_angle, which carries the sin θ
// Jacobian) and w the pixel's luminance — then a direction uniformly in the pixel's solid
// angle (uniform in cos θ and φ), so the solid-angle pdf is P_pixel / Ω_pixel, constant over
// the pixel and exactly what pdf() returns. With MIS compensation (pbrt-v4, Karlík et al.
// 2019) w = max(Y − Ȳ, 0): the light sampler leaves the dim, even part of the sky to BRDF
// sampling, which MIS already handles well; the plain distribution (w = Y) must be used
// when light sampling is the only strategy.
#pragma once
#include <brdfkit/core/color.h>
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/hdr_image.h>

#include <memory>
#include <optional>
#include <string>

namespace brdfkit {

namespace internal {
struct EnvironmentMap;  // an image environment's pixels and alias tables (render/src/environment_map.h)
}  // namespace internal

enum class EnvSampling { Plain, Compensated };

struct LightSample {
    Vec3d direction;   // unit, toward the light
    Rgb radiance;      // incident radiance along it (delta lights: irradiance, see below)
    double pdf = 0;    // solid-angle density; 0 for a delta light
    bool delta = false;
};

class Environment {
  public:
    // No environment (black).
    Environment() = default;
    // The same radiance from every direction.
    static Environment uniform(const Rgb& radiance);
    // An equirect HDRI, rotated by `rotation_rad` about +z (the world direction at azimuth φ
    // sees the image at φ − rotation) and multiplied by `scale`. Errors: InvalidArgument for an
    // invalid image, negative or non-finite pixels (naming the first), or scale < 0.
    [[nodiscard]] static Result<Environment> from_image(const HdrImage& image, double rotation_rad, double scale);

    bool is_black() const { return kind_ == Kind::None; }
    // Radiance arriving from world direction `dir` (unit).
    Rgb eval(const Vec3d& dir) const;
    // u1, u2 in [0, 1). nullopt for a black environment.
    std::optional<LightSample> sample(double u1, double u2, EnvSampling mode) const;
    // Solid-angle pdf of sample() for `dir` (unit).
    double pdf(const Vec3d& dir, EnvSampling mode) const;
    // eval() and pdf() with one lookup (what a BRDF-sampled ray that escapes needs).
    Rgb eval_pdf(const Vec3d& dir, EnvSampling mode, double& pdf) const;
    // A prefetch hint, for a caller that can overlap the memory latency of a sample with other
    // work (the path tracer casts its ray meanwhile): fetches the alias bucket that
    // sample(u1, ·, mode) reads first, at a random place in a table of up to 16 bytes a pixel.
    void prefetch_sample(double u1, EnvSampling mode) const;
    // Mean radiance over the sphere (for tests and logs).
    Rgb mean_radiance() const;
    // Irradiance on an upward-facing surface (normal +z) from the upper hemisphere, W/m² for
    // radiance in W/(sr·m²): exact for the piecewise-constant map (per row ∫cos θ dω), and
    // independent of the rotation about +z. The shadow catcher's unoccluded irradiance.
    Rgb horizontal_irradiance() const;
    std::string to_string() const;

  private:
    enum class Kind { None, Uniform, Image };
    Kind kind_ = Kind::None;
    Rgb uniform_;
    Rgb mean_;
    // Kind::Image (and a black image, Kind::None): the map, immutable once built, so copies of
    // an Environment share it.
    std::shared_ptr<const internal::EnvironmentMap> map_;
};

// A distant light: a delta direction (angular_radius 0) or a uniform disc. `irradiance` is
// in W/m² on a plane perpendicular to the light; a disc's radiance is E / (π sin² r), which
// gives exactly E on that plane. Sampling a disc is uniform in its solid angle
// 2π(1 − cos r); a delta light's sample carries the irradiance in `radiance` and pdf 0.
class DirectionalLight {
  public:
    // Aborts (BRDFKIT_CHECK) on a zero direction, negative irradiance or a radius outside
    // [0, π/2): validated values come from the scene parser.
    DirectionalLight(const Vec3d& direction, const Rgb& irradiance, double angular_radius_rad);

    bool is_delta() const { return cos_radius_ >= 1.0; }
    const Vec3d& direction() const { return dir_; }
    const Rgb& irradiance() const { return irradiance_; }
    // Radiance seen along `dir` (0 outside the disc; always 0 for a delta light).
    Rgb eval(const Vec3d& dir) const;
    LightSample sample(double u1, double u2) const;
    double pdf(const Vec3d& dir) const;  // 1/Ω inside the disc, else 0 (0 for a delta light)
    double solid_angle() const { return solid_angle_; }

  private:
    Vec3d dir_;
    Rgb irradiance_, radiance_;
    double cos_radius_ = 1, one_minus_cos_ = 0, solid_angle_ = 0;
    Vec3d s_, t_;  // basis around dir_
};

}  // namespace brdfkit
