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
#include <brdfkit/render/distribution.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace brdfkit {

enum class EnvSampling { Plain, Compensated };

// atan2(y, x) from a polynomial: atan on [0, 1] as t·P(t²), P of degree 8 interpolating
// atan(√s)/√s at the Chebyshev nodes of s ∈ [0, 1] (its largest error, 9.7e-9 rad, at the
// ends), with the octant reduction of std::atan2 and its conventions (the result's sign is
// y's, ±π for y = ±0 and x < 0; std::atan2 itself for x = y = 0 and NaNs). For finite
// arguments |fast_atan2(y, x) − atan2(y, x)| <= kFastAtan2MaxError (2× the measured error,
// checked by sampling_test). A fraction of the cost of glibc's correctly rounded atan2; the
// environment's lookups use it and decide with std::atan2 wherever the bound could put the
// direction in another pixel, so they pick exactly the pixels std::atan2 would.
inline constexpr double kFastAtan2MaxError = 2e-8;
double fast_atan2(double y, double x);

// Storage for large tables read at random addresses (the environment's per-pixel records):
// 2 MB-aligned and, on Linux, advised for transparent huge pages (MADV_HUGEPAGE), so a random
// lookup misses the cache but not also the TLB — with 4 kB pages every lookup into a 16 MB table
// was a page walk, which not even a prefetch hides. Throws std::bad_alloc like operator new.
void* allocate_large_table(size_t bytes);
void free_large_table(void* p) noexcept;
template <class T>
struct LargeTableAllocator {
    using value_type = T;
    LargeTableAllocator() = default;
    template <class U>
    LargeTableAllocator(const LargeTableAllocator<U>&) noexcept {}
    T* allocate(size_t n) { return static_cast<T*>(allocate_large_table(n * sizeof(T))); }
    void deallocate(T* p, size_t) noexcept { free_large_table(p); }
    template <class U>
    bool operator==(const LargeTableAllocator<U>&) const noexcept { return true; }
};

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
    void prefetch_sample(double u1, EnvSampling mode) const {
        const BucketVector& b = buckets(mode);
        prefetch(b.data() + size_t(u1 * double(b.size())));  // at most one past the end: cannot fault
    }
    // Mean radiance over the sphere (for tests and logs).
    Rgb mean_radiance() const;
    // Irradiance on an upward-facing surface (normal +z) from the upper hemisphere, W/m² for
    // radiance in W/(sr·m²): exact for the piecewise-constant map (per row ∫cos θ dω), and
    // independent of the rotation about +z. The shadow catcher's unoccluded irradiance.
    Rgb horizontal_irradiance() const;
    std::string to_string() const;

  private:
    // One pixel of the map in one aligned 16-byte record, its radiance: a lookup — eval_pdf(),
    // what every escaped BRDF-sampled ray needs, a cache miss in a table of 8 MB for a 1k map —
    // reads one line. The solid-angle density of each sampling mode is not stored but computed
    // from the radiance (texel_pdf): the pixel's weight is w = max(Y − offset, 0)·Ω_row, so
    // P / Ω_row = max(Y − offset, 0) / Σw, the same number as the stored density up to the
    // rounding of one division (it had 32 bytes with two double densities: twice the table).
    struct alignas(16) Texel {
        float r = 0, g = 0, b = 0;
        float unused = 0;
    };
    static_assert(sizeof(Texel) == 16);
    // Rec.709 luminance of a texel, in double exactly as from_image() weighted it.
    static double texel_luminance(const Texel& t) {
        return rec709_luminance(double(t.r), double(t.g), double(t.b));
    }
    // Solid-angle density of mode `mode` (0 Plain, 1 Compensated) at a direction in texel `t`:
    // exactly 0 for the pixels that mode's alias table does not hold, positive for the others.
    double texel_pdf(const Texel& t, int mode) const {
        return std::max(texel_luminance(t) - pdf_offset_[mode], 0.0) * pdf_scale_[mode];
    }
    // The alias table of one mode over the pixels it can pick (weight > 0) only — under MIS
    // compensation that is the part of the map brighter than its mean (for syferfontein a few
    // per cent of the pixels), so the table a light sample reads at a random place is a small
    // fraction of the map and mostly stays in cache; 16 bytes a bucket.
    struct Bucket {
        double threshold = 1;  // keep this bucket's pixel when the fraction of u·n is below this
        uint32_t pixel = 0;    // the bucket's own pixel
        uint32_t alias = 0;    // the bucket whose pixel is taken otherwise
    };
    struct BucketTable {  // the view alias_sample() (distribution.h) reads
        const Bucket* b;
        const Environment* env;
        int mode;
        double threshold(int i) const { return b[i].threshold; }
        int alias(int i) const { return int(b[i].alias); }
        double probability(int i) const {
            const uint32_t p = b[i].pixel;
            return env->texel_pdf(env->texels_[p], mode) * env->row_solid_angle_[p / uint32_t(env->width_)];
        }
    };

    enum class Kind { None, Uniform, Image };
    Kind kind_ = Kind::None;
    Rgb uniform_;
    int width_ = 0, height_ = 0;
    double rotation_ = 0, cos_rot_ = 1, sin_rot_ = 0;
    std::vector<double> row_solid_angle_;
    std::vector<double> row_cos_;              // cos θ at the row edges, height + 1
    using TexelVector = std::vector<Texel, LargeTableAllocator<Texel>>;
    using BucketVector = std::vector<Bucket, LargeTableAllocator<Bucket>>;
    TexelVector texels_;                         // width·height
    BucketVector plain_buckets_, compensated_buckets_;
    // texel_pdf() per mode: the luminance the weights subtract (0, or the map's mean Ȳ under
    // compensation) and 1 / Σw.
    double pdf_offset_[2] = {0, 0}, pdf_scale_[2] = {0, 0};
    Rgb mean_;

    int pixel_of(const Vec3d& dir) const;
    // A hint that cannot be optimised away: GCC 12 deletes __builtin_prefetch in some
    // conditional blocks (it counts as having no effect), so x86-64 issues the instruction.
    static void prefetch(const void* p) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
        asm volatile("prefetcht0 (%0)" : : "r"(p));
#else
        __builtin_prefetch(p, 0, 3);
#endif
    }
    const BucketVector& buckets(EnvSampling mode) const { return mode == EnvSampling::Plain ? plain_buckets_ : compensated_buckets_; }
    static int mode_index(EnvSampling mode) { return mode == EnvSampling::Plain ? 0 : 1; }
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
