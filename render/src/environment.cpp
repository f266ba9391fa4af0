// environment.cpp — the environment map and directional lights of environment.h.
#include <brdfkit/render/environment.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/frame.h>
#include <brdfkit/core/log.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>

#ifdef __linux__
#include <sys/mman.h>
#endif

namespace brdfkit {

void* allocate_large_table(size_t bytes) {
    constexpr size_t kHuge = size_t(2) << 20, kLine = 64;
    // aligned_alloc needs a size that is a multiple of the alignment.
    const size_t align = bytes >= kHuge ? kHuge : kLine;
    const size_t size = std::max<size_t>((bytes + align - 1) / align * align, align);
    void* p = std::aligned_alloc(align, size);
    if (!p) throw std::bad_alloc();
#ifdef __linux__
    // Advice only: without transparent huge pages (or when refused) it is 4 kB pages as before.
    if (align == kHuge) (void)madvise(p, size, MADV_HUGEPAGE);
#endif
    return p;
}

void free_large_table(void* p) noexcept { std::free(p); }

Rgb Environment::horizontal_irradiance() const {
    if (kind_ == Kind::None) return {};
    if (kind_ == Kind::Uniform) return {kPi * uniform_.r, kPi * uniform_.g, kPi * uniform_.b};
    double e[3] = {0, 0, 0};
    for (int y = 0; y < height_; ++y) {
        // ∫cos θ dω over the row's part above the horizon: (2π/W)·(sin²θ1 − sin²θ0)/2.
        const double t0 = kPi * y / height_, t1 = std::min(kPi * (y + 1) / height_, kPi / 2);
        if (t0 >= kPi / 2) break;
        const double s0 = std::sin(t0), s1 = std::sin(t1);
        const double w = (2 * kPi / width_) * 0.5 * (s1 * s1 - s0 * s0);
        for (int x = 0; x < width_; ++x) {
            const Texel& t = texels_[size_t(y) * size_t(width_) + size_t(x)];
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

Result<Environment> Environment::from_image(const HdrImage& image, double rotation_rad, double scale) {
    BRDFKIT_TRY(image.validate());
    if (!(scale >= 0) || !std::isfinite(scale))
        return unexpected(ErrorCode::InvalidArgument, str("environment scale ", scale, " must be finite and >= 0"));
    Environment e;
    e.kind_ = Kind::Image;
    e.width_ = image.width;
    e.height_ = image.height;
    e.rotation_ = rotation_rad;
    e.cos_rot_ = std::cos(rotation_rad);
    e.sin_rot_ = std::sin(rotation_rad);
    e.row_solid_angle_.resize(size_t(image.height));
    for (int y = 0; y < image.height; ++y) e.row_solid_angle_[size_t(y)] = equirect_pixel_solid_angle(y, image.width, image.height);
    e.row_cos_.resize(size_t(image.height) + 1);
    for (int y = 0; y <= image.height; ++y) e.row_cos_[size_t(y)] = std::cos(kPi * y / image.height);
    // No full-size temporaries: the texels are the only per-pixel copy (16 B), the weights are
    // computed from them where needed, and each alias table is built in its own buckets — an
    // 8k map (33 M pixels) took 3.3 GB with a float copy and two double weight arrays beside.
    e.texels_.resize(image.pixel_count());
    double sum_omega_y = 0, sum[3] = {0, 0, 0};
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
                sum[c] += double(v) * scale * e.row_solid_angle_[size_t(y)];
            }
            e.texels_[p] = {scaled[0], scaled[1], scaled[2], 0};
            sum_omega_y += texel_luminance(e.texels_[p]) * e.row_solid_angle_[size_t(y)];
        }
    const double mean_y = sum_omega_y / (4 * kPi);
    e.mean_ = {sum[0] / (4 * kPi), sum[1] / (4 * kPi), sum[2] / (4 * kPi)};
    const size_t width = size_t(image.width);
    // The weight of pixel p in row `row` under a mode that subtracts `offset` from its luminance.
    auto weight = [&](size_t p, size_t row, double offset) {
        return std::max(texel_luminance(e.texels_[p]) - offset, 0.0) * e.row_solid_angle_[row];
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
    for (size_t p = 0; p < e.texels_.size() && !any; ++p) any = weight(p, p / width, mean_y) > 0;
    // Each mode's alias table over its pixels of positive weight (the others can never be
    // picked); the pmf is the same as over all pixels (the sum of the same non-zero weights).
    auto build = [&](double offset, int mode, BucketVector& out) {
        size_t count = 0;
        for (size_t row = 0, p = 0; row < size_t(image.height); ++row)
            for (size_t x = 0; x < width; ++x, ++p) count += weight(p, row, offset) > 0;
        out.resize(count);
        size_t k = 0;
        for (size_t row = 0, p = 0; row < size_t(image.height); ++row)
            for (size_t x = 0; x < width; ++x, ++p)
                if (weight(p, row, offset) > 0) out[k++].pixel = uint32_t(p);
        const double total = build_alias_table(
            count, [&](size_t i) { return weight(out[i].pixel, row_of(out[i].pixel), offset); },
            [&](size_t i) -> double& { return out[i].threshold; }, [&](size_t i, uint32_t a) { out[i].alias = a; });
        // texel_pdf() = max(Y − offset, 0) / Σw: the pmf w/Σw over Ω_row, with the same sum.
        e.pdf_offset_[mode] = offset;
        e.pdf_scale_[mode] = total > 0 ? 1 / total : 0.0;
    };
    build(0.0, mode_index(EnvSampling::Plain), e.plain_buckets_);
    // A constant map has nothing above its mean: compensation would leave no distribution.
    build(any ? mean_y : 0.0, mode_index(EnvSampling::Compensated), e.compensated_buckets_);
    if (sum_omega_y <= 0) e.kind_ = Kind::None;  // all black: nothing to sample or see
    return e;
}

double fast_atan2(double y, double x) {
    const double ax = std::abs(x), ay = std::abs(y);
    const double hi = std::max(ax, ay), lo = std::min(ax, ay);
    // Zeros, infinities and NaNs (ax + ay is NaN when either is: std::max drops a NaN) as std::atan2.
    if (!(hi > 0) || !(hi < std::numeric_limits<double>::infinity()) || std::isnan(ax + ay)) return std::atan2(y, x);
    // atan(t) for t = lo/hi in [0, 1] as t·P(t²) (coefficients: environment.h's fit).
    const double t = lo / hi, s = t * t;
    double p = 0.002766283501762026;
    p = p * s - 0.01573124912218365;
    p = p * s + 0.04213762358919304;
    p = p * s - 0.07456854826004547;
    p = p * s + 0.10618370636953849;
    p = p * s - 0.14197797794085124;
    p = p * s + 0.19991872029109073;
    p = p * s - 0.33333036709286273;
    p = p * s + 0.9999999817886557;
    double a = t * p;
    if (ay > ax) a = kPi / 2 - a;
    if (std::signbit(x)) a = kPi - a;
    return std::copysign(a, y);
}

namespace {
// floor(f) when every value within `margin` of f has the same floor, else -1 (undecided).
int floor_if_clear(double f, double margin) {
    const double lo = std::floor(f - margin);
    return lo == std::floor(f + margin) && lo >= 0 && lo < 2147483647.0 ? int(lo) : -1;
}
}  // namespace

int Environment::pixel_of(const Vec3d& dir) const {
    // World azimuth φ sees image azimuth φ − rotation: rotate the direction by −rotation.
    const double x = cos_rot_ * dir.x + sin_rot_ * dir.y, y = -sin_rot_ * dir.x + cos_rot_ * dir.y;
    // equirect_uv's mapping (u = (π − φ)/2π, v = θ/π) inlined with sqrt instead of hypot: the
    // lookup runs several times per path vertex. Exact agreement at pixel edges is not needed
    // (sample() and pdf() both go through here).
    const double rho = std::sqrt(x * x + y * y);
    // The pixel coordinates from fast_atan2 first: off by at most kFastAtan2MaxError·(size/π)
    // (plus the rounding of a few operations, far below the 1e-7 pixel added); where that
    // margin crosses no pixel edge the exact formula below gives the same pixel, and only
    // otherwise (a few directions in a million) is it evaluated.
    const double margin_v = kFastAtan2MaxError * (1 / kPi) * height_ + 1e-7;
    const double margin_u = kFastAtan2MaxError * (0.5 / kPi) * width_ + 1e-7;
    int py = floor_if_clear(fast_atan2(rho, dir.z) * (1 / kPi) * height_, margin_v);
    if (py < 0 || py >= height_) {
        const double v = std::atan2(rho, dir.z) * (1 / kPi);
        py = std::clamp(int(v * height_), 0, height_ - 1);
    }
    if (!(rho > 0)) return py * width_ + std::clamp(int(0.5 * width_), 0, width_ - 1);
    int px = floor_if_clear((0.5 - fast_atan2(y, x) * (0.5 / kPi)) * width_, margin_u);
    if (px < 0 || px >= width_) {
        double u = 0.5 - std::atan2(y, x) * (0.5 / kPi);
        if (u >= 1) u -= 1;
        px = std::clamp(int(u * width_), 0, width_ - 1);
    }
    return py * width_ + px;
}

Rgb Environment::eval_pdf(const Vec3d& dir, EnvSampling mode, double& pdf) const {
    switch (kind_) {
        case Kind::None: pdf = 0; return {};
        case Kind::Uniform: pdf = 1 / (4 * kPi); return uniform_;
        case Kind::Image: {
            const Texel& t = texels_[size_t(pixel_of(dir))];
            pdf = texel_pdf(t, mode_index(mode));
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
            const Texel& t = texels_[size_t(pixel_of(dir))];
            return {t.r, t.g, t.b};
        }
    }
    return {};
}

std::optional<LightSample> Environment::sample(double u1, double u2, EnvSampling mode) const {
    if (kind_ == Kind::None) return std::nullopt;
    if (kind_ == Kind::Uniform) {
        const double z = 1 - 2 * u1, r = std::sqrt(std::max(0.0, 1 - z * z)), phi = 2 * kPi * u2;
        return LightSample{{r * std::cos(phi), r * std::sin(phi), z}, uniform_, 1 / (4 * kPi), false};
    }
    const BucketVector& b = buckets(mode);
    const Distribution1D::Pick pick =
        alias_sample(BucketTable{b.data(), this, mode_index(mode)}, b.size(), u1);
    const int pixel = int(b[size_t(pick.index)].pixel);
    const int y = pixel / width_, x = pixel % width_;
    // Uniform in solid angle within the pixel: cos θ uniform between the row's edges, u uniform.
    const double c0 = row_cos_[size_t(y)], c1 = row_cos_[size_t(y) + 1];
    const double cos_t = std::clamp(c0 + pick.remapped * (c1 - c0), -1.0, 1.0);
    const double sin_t = std::sqrt(std::max(0.0, 1 - cos_t * cos_t));
    const double u = (x + u2) / width_;
    const double phi = kPi - 2 * kPi * u + rotation_;  // image azimuth + rotation = world azimuth
    LightSample s;
    s.direction = {sin_t * std::cos(phi), sin_t * std::sin(phi), cos_t};
    // The picked pixel's radiance and density: the direction lies inside it by construction
    // (a neighbour only through rounding within ~1e-16 of an edge).
    const Texel& t = texels_[size_t(pixel)];
    s.pdf = texel_pdf(t, mode_index(mode));
    s.radiance = {t.r, t.g, t.b};
    if (!(s.pdf > 0)) return std::nullopt;
    return s;
}

double Environment::pdf(const Vec3d& dir, EnvSampling mode) const {
    switch (kind_) {
        case Kind::None: return 0;
        case Kind::Uniform: return 1 / (4 * kPi);
        case Kind::Image: {
            return texel_pdf(texels_[size_t(pixel_of(dir))], mode_index(mode));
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
            return str("environment{", width_, "x", height_, " equirect, rotation ", rotation_ * 180 / kPi,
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
