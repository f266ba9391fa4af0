// environment.cpp — the environment map and directional lights of environment.h.
#include <brdfkit/render/environment.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/frame.h>
#include <brdfkit/core/log.h>

#include "environment_map.h"
#include "fast_atan2.h"

#include <algorithm>
#include <cmath>

namespace brdfkit {

using internal::EnvironmentMap;

namespace {

// A hint that cannot be optimised away: GCC 12 deletes __builtin_prefetch in some
// conditional blocks (it counts as having no effect), so x86-64 issues the instruction.
void prefetch(const void* p) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    asm volatile("prefetcht0 (%0)" : : "r"(p));
#else
    __builtin_prefetch(p, 0, 3);
#endif
}

}  // namespace

Rgb Environment::horizontal_irradiance() const {
    if (kind_ == Kind::None) return {};
    if (kind_ == Kind::Uniform) return {kPi * uniform_.r, kPi * uniform_.g, kPi * uniform_.b};
    const EnvironmentMap& m = *map_;
    double e[3] = {0, 0, 0};
    for (int y = 0; y < m.height; ++y) {
        // ∫cos θ dω over the row's part above the horizon: (2π/W)·(sin²θ1 − sin²θ0)/2.
        const double t0 = kPi * y / m.height, t1 = std::min(kPi * (y + 1) / m.height, kPi / 2);
        if (t0 >= kPi / 2) break;
        const double s0 = std::sin(t0), s1 = std::sin(t1);
        const double w = (2 * kPi / m.width) * 0.5 * (s1 * s1 - s0 * s0);
        for (int x = 0; x < m.width; ++x) {
            const EnvironmentMap::Texel& t = m.texels[size_t(y) * size_t(m.width) + size_t(x)];
            e[0] += w * t.r;
            e[1] += w * t.g;
            e[2] += w * t.b;
        }
    }
    return {e[0], e[1], e[2]};
}

Environment Environment::uniform(const Rgb& radiance) {
    Environment e;
    e.kind_ = Kind::Uniform;
    e.uniform_ = radiance;
    e.mean_ = radiance;
    return e;
}

namespace {

// The map's size, rotation and per-row tables.
void set_rows(EnvironmentMap& m, const HdrImage& image, double rotation_rad) {
    m.width = image.width;
    m.height = image.height;
    m.rotation = rotation_rad;
    m.cos_rot = std::cos(rotation_rad);
    m.sin_rot = std::sin(rotation_rad);
    m.row_solid_angle.resize(size_t(image.height));
    for (int y = 0; y < image.height; ++y) m.row_solid_angle[size_t(y)] = equirect_pixel_solid_angle(y, image.width, image.height);
    m.row_cos.resize(size_t(image.height) + 1);
    for (int y = 0; y <= image.height; ++y) m.row_cos[size_t(y)] = std::cos(kPi * y / image.height);
}

// Σ Y dω and Σ L_c dω of the scaled map.
struct MapSums {
    double omega_y = 0;
    double rgb[3] = {0, 0, 0};
};

// The scaled pixels into the texels. No full-size temporaries: the texels are the only
// per-pixel copy (16 B), the weights are computed from them where needed, and each alias table
// is built in its own buckets — an 8k map (33 M pixels) took 3.3 GB with a float copy and two
// double weight arrays beside. Errors: InvalidArgument naming the first negative or non-finite
// pixel.
Result<MapSums> fill_texels(EnvironmentMap& m, const HdrImage& image, double scale) {
    m.texels.resize(image.pixel_count());
    MapSums sums;
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            const size_t p = size_t(y) * size_t(image.width) + size_t(x);
            float scaled[3];
            for (int c = 0; c < 3; ++c) {
                const float v = image.at(x, y, c);
                if (!std::isfinite(v) || v < 0)
                    return unexpected(ErrorCode::InvalidArgument,
                                      str("environment pixel (", x, ", ", y, ") channel ", c, " is ", v,
                                          "; radiance must be finite and >= 0"));
                scaled[c] = float(double(v) * scale);
                sums.rgb[c] += double(v) * scale * m.row_solid_angle[size_t(y)];
            }
            m.texels[p] = {scaled[0], scaled[1], scaled[2], 0};
            sums.omega_y += EnvironmentMap::texel_luminance(m.texels[p]) * m.row_solid_angle[size_t(y)];
        }
    return sums;
}

// Each mode's alias table over its pixels of positive weight (the others can never be
// picked); the pmf is the same as over all pixels (the sum of the same non-zero weights).
// `mean_y`: the map's mean luminance, which the compensated weights subtract.
void build_alias_tables(EnvironmentMap& m, double mean_y) {
    const size_t width = size_t(m.width);
    // The weight of pixel p in row `row` under a mode that subtracts `offset` from its luminance.
    auto weight = [&](size_t p, size_t row, double offset) {
        return std::max(EnvironmentMap::texel_luminance(m.texels[p]) - offset, 0.0) * m.row_solid_angle[row];
    };
    // The row of pixel p without a division per call: the reciprocal's guess, corrected by one
    // either way. For an 8k map's 33 M buckets `p / width` cost ~0.5 s more user time of ~4.5 s
    // (2026-12-14, 8192 × 4096 sky, 96 × 72 px at 8 spp; docs/scaling.md).
    const double inv_width = 1.0 / double(width);
    auto row_of = [&](size_t p) {
        size_t row = size_t(double(p) * inv_width);
        if (row * width > p) --row;
        else if ((row + 1) * width <= p) ++row;
        return row;
    };
    bool any = false;
    for (size_t p = 0; p < m.texels.size() && !any; ++p) any = weight(p, p / width, mean_y) > 0;
    auto build = [&](double offset, int mode, EnvironmentMap::BucketVector& out) {
        size_t count = 0;
        for (size_t row = 0, p = 0; row < size_t(m.height); ++row)
            for (size_t x = 0; x < width; ++x, ++p) count += weight(p, row, offset) > 0;
        out.resize(count);
        size_t k = 0;
        for (size_t row = 0, p = 0; row < size_t(m.height); ++row)
            for (size_t x = 0; x < width; ++x, ++p)
                if (weight(p, row, offset) > 0) out[k++].pixel = uint32_t(p);
        const double total = build_alias_table(
            count, [&](size_t i) { return weight(out[i].pixel, row_of(out[i].pixel), offset); },
            [&](size_t i) -> double& { return out[i].threshold; }, [&](size_t i, uint32_t a) { out[i].alias = a; });
        // texel_pdf() = max(Y − offset, 0) / Σw: the pmf w/Σw over Ω_row, with the same sum.
        m.pdf_offset[mode] = offset;
        m.pdf_scale[mode] = total > 0 ? 1 / total : 0.0;
    };
    build(0.0, EnvironmentMap::mode_index(EnvSampling::Plain), m.plain_buckets);
    // A constant map has nothing above its mean: compensation would leave no distribution.
    build(any ? mean_y : 0.0, EnvironmentMap::mode_index(EnvSampling::Compensated), m.compensated_buckets);
}

}  // namespace

Result<Environment> Environment::from_image(const HdrImage& image, double rotation_rad, double scale) {
    BRDFKIT_TRY(image.validate());
    if (!(scale >= 0) || !std::isfinite(scale))
        return unexpected(ErrorCode::InvalidArgument, str("environment scale ", scale, " must be finite and >= 0"));
    auto map = std::make_shared<EnvironmentMap>();
    set_rows(*map, image, rotation_rad);
    auto sums = fill_texels(*map, image, scale);
    if (!sums) return sums.error();
    const double mean_y = sums->omega_y / (4 * kPi);
    Environment e;
    e.kind_ = Kind::Image;
    e.mean_ = {sums->rgb[0] / (4 * kPi), sums->rgb[1] / (4 * kPi), sums->rgb[2] / (4 * kPi)};
    build_alias_tables(*map, mean_y);
    if (sums->omega_y <= 0) e.kind_ = Kind::None;  // all black: nothing to sample or see
    e.map_ = std::move(map);
    return e;
}

namespace {
// floor(f) when every value within `margin` of f has the same floor, else -1 (undecided).
int floor_if_clear(double f, double margin) {
    const double lo = std::floor(f - margin);
    return lo == std::floor(f + margin) && lo >= 0 && lo < 2147483647.0 ? int(lo) : -1;
}
}  // namespace

int EnvironmentMap::pixel_of(const Vec3d& dir) const {
    // World azimuth φ sees image azimuth φ − rotation: rotate the direction by −rotation.
    const double x = cos_rot * dir.x + sin_rot * dir.y, y = -sin_rot * dir.x + cos_rot * dir.y;
    // equirect_uv's mapping (u = (π − φ)/2π, v = θ/π) inlined with sqrt instead of hypot: the
    // lookup runs several times per path vertex. Exact agreement at pixel edges is not needed
    // (sample() and pdf() both go through here).
    const double rho = std::sqrt(x * x + y * y);
    // The pixel coordinates from fast_atan2 first: off by at most kFastAtan2MaxError·(size/π)
    // (plus the rounding of a few operations, far below the 1e-7 pixel added); where that
    // margin crosses no pixel edge the exact formula below gives the same pixel, and only
    // otherwise (a few directions in a million) is it evaluated.
    const double margin_v = kFastAtan2MaxError * (1 / kPi) * height + 1e-7;
    const double margin_u = kFastAtan2MaxError * (0.5 / kPi) * width + 1e-7;
    int py = floor_if_clear(fast_atan2(rho, dir.z) * (1 / kPi) * height, margin_v);
    if (py < 0 || py >= height) {
        const double v = std::atan2(rho, dir.z) * (1 / kPi);
        py = std::clamp(int(v * height), 0, height - 1);
    }
    if (!(rho > 0)) return py * width + std::clamp(int(0.5 * width), 0, width - 1);
    int px = floor_if_clear((0.5 - fast_atan2(y, x) * (0.5 / kPi)) * width, margin_u);
    if (px < 0 || px >= width) {
        double u = 0.5 - std::atan2(y, x) * (0.5 / kPi);
        if (u >= 1) u -= 1;
        px = std::clamp(int(u * width), 0, width - 1);
    }
    return py * width + px;
}

Rgb Environment::eval_pdf(const Vec3d& dir, EnvSampling mode, double& pdf) const {
    switch (kind_) {
        case Kind::None: pdf = 0; return {};
        case Kind::Uniform: pdf = 1 / (4 * kPi); return uniform_;
        case Kind::Image: {
            const EnvironmentMap& m = *map_;
            const EnvironmentMap::Texel& t = m.texels[size_t(m.pixel_of(dir))];
            pdf = m.texel_pdf(t, EnvironmentMap::mode_index(mode));
            return {t.r, t.g, t.b};
        }
    }
    pdf = 0;
    return {};
}

Rgb Environment::eval(const Vec3d& dir) const {
    switch (kind_) {
        case Kind::None: return {};
        case Kind::Uniform: return uniform_;
        case Kind::Image: {
            const EnvironmentMap& m = *map_;
            const EnvironmentMap::Texel& t = m.texels[size_t(m.pixel_of(dir))];
            return {t.r, t.g, t.b};
        }
    }
    return {};
}

void Environment::prefetch_sample(double u1, EnvSampling mode) const {
    if (!map_) return;  // uniform or no environment: nothing to fetch
    const EnvironmentMap::BucketVector& b = map_->buckets(mode);
    prefetch(b.data() + size_t(u1 * double(b.size())));  // at most one past the end: cannot fault
}

std::optional<LightSample> Environment::sample(double u1, double u2, EnvSampling mode) const {
    if (kind_ == Kind::None) return std::nullopt;
    if (kind_ == Kind::Uniform) {
        const double z = 1 - 2 * u1, r = std::sqrt(std::max(0.0, 1 - z * z)), phi = 2 * kPi * u2;
        return LightSample{{r * std::cos(phi), r * std::sin(phi), z}, uniform_, 1 / (4 * kPi), false};
    }
    const EnvironmentMap& m = *map_;
    const int mode_index = EnvironmentMap::mode_index(mode);
    const EnvironmentMap::BucketVector& b = m.buckets(mode);
    const Distribution1D::Pick pick = alias_sample(EnvironmentMap::BucketTable{b.data(), &m, mode_index}, b.size(), u1);
    const int pixel = int(b[size_t(pick.index)].pixel);
    const int y = pixel / m.width, x = pixel % m.width;
    // Uniform in solid angle within the pixel: cos θ uniform between the row's edges, u uniform.
    const double c0 = m.row_cos[size_t(y)], c1 = m.row_cos[size_t(y) + 1];
    const double cos_t = std::clamp(c0 + pick.remapped * (c1 - c0), -1.0, 1.0);
    const double sin_t = std::sqrt(std::max(0.0, 1 - cos_t * cos_t));
    const double u = (x + u2) / m.width;
    const double phi = kPi - 2 * kPi * u + m.rotation;  // image azimuth + rotation = world azimuth
    LightSample s;
    s.direction = {sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t};
    // The picked pixel's radiance and density: the direction lies inside it by construction
    // (a neighbour only through rounding within ~1e-16 of an edge).
    const EnvironmentMap::Texel& t = m.texels[size_t(pixel)];
    s.pdf = m.texel_pdf(t, mode_index);
    s.radiance = {t.r, t.g, t.b};
    if (!(s.pdf > 0)) return std::nullopt;
    return s;
}

double Environment::pdf(const Vec3d& dir, EnvSampling mode) const {
    switch (kind_) {
        case Kind::None: return 0;
        case Kind::Uniform: return 1 / (4 * kPi);
        case Kind::Image: {
            const EnvironmentMap& m = *map_;
            return m.texel_pdf(m.texels[size_t(m.pixel_of(dir))], EnvironmentMap::mode_index(mode));
        }
    }
    return 0;
}

Rgb Environment::mean_radiance() const { return mean_; }

std::string Environment::to_string() const {
    switch (kind_) {
        case Kind::None: return "environment{black}";
        case Kind::Uniform: return "environment{uniform " + uniform_.to_string() + "}";
        case Kind::Image:
            return str("environment{", map_->width, "x", map_->height, " equirect, rotation ", map_->rotation * 180 / kPi,
                       " deg, mean radiance ", mean_.to_string(), "}");
    }
    return "environment{?}";
}

DirectionalLight::DirectionalLight(const Vec3d& direction, const Rgb& irradiance, double r)
    : irradiance_(irradiance) {
    BRDFKIT_CHECK_MSG(length(direction) > 0, "directional light with a zero direction");
    BRDFKIT_CHECK_MSG(irradiance.r >= 0 && irradiance.g >= 0 && irradiance.b >= 0, "negative irradiance");
    BRDFKIT_CHECK_MSG(r >= 0 && r < kPi / 2, "angular radius " << r);
    dir_ = normalize(direction);
    const Framed f = Framed::from_normal(dir_);
    s_ = f.s;
    t_ = f.t;
    if (r > 0) {
        cos_radius_ = std::cos(r);
        // 1 − cos r = 2 sin²(r/2) without cancellation for the sun's 0.265°.
        const double sh = std::sin(r / 2);
        one_minus_cos_ = 2 * sh * sh;
        solid_angle_ = 2 * kPi * one_minus_cos_;
        const double sr = std::sin(r);
        const double k = 1 / (kPi * sr * sr);
        radiance_ = {irradiance.r * k, irradiance.g * k, irradiance.b * k};
    }
}

Rgb DirectionalLight::eval(const Vec3d& dir) const {
    if (is_delta()) return {};
    // Inside the disc: 1 − cos(angle) <= 1 − cos r, in the cancellation-free form
    // 1 − cos(angle) = |dir − dir_|²/2 (|dir − dir_| = 2 sin(angle/2)).
    return 0.5 * length_squared(dir - dir_) <= one_minus_cos_ ? radiance_ : Rgb{};
}

LightSample DirectionalLight::sample(double u1, double u2) const {
    if (is_delta()) return {dir_, irradiance_, 0, true};
    // Uniform in the cap: 1 − cos θ uniform in [0, 1 − cos r].
    const double omc = u1 * one_minus_cos_;
    const double sin_t = std::sqrt(std::max(0.0, omc * (2 - omc)));
    const double cos_t = 1 - omc;
    const double phi = 2 * kPi * u2;
    const Vec3d d = s_ * (sin_t * std::cos(phi)) + t_ * (sin_t * std::sin(phi)) + dir_ * cos_t;
    return {d, radiance_, 1 / solid_angle_, false};
}

double DirectionalLight::pdf(const Vec3d& dir) const {
    if (is_delta()) return 0;
    return 0.5 * length_squared(dir - dir_) <= one_minus_cos_ ? 1 / solid_angle_ : 0;
}

}  // namespace brdfkit
