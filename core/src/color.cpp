// color.cpp — spectra → XYZ under D65, XYZ ⇄ linear Rec.709, CIELAB and CIEDE2000.
#include <brdfkit/core/check.h>
#include <brdfkit/core/color.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace brdfkit {
namespace {

#include "cie_tables.inc"

using Table = std::array<CieSample, kCieTableSize>;

constexpr Table make_table(const double (&cmf)[kCieTableSize][3]) {
    Table t{};
    for (int i = 0; i < kCieTableSize; ++i)
        t[i] = {kCieFirstNm + i * kCieStepNm, cmf[i][0], cmf[i][1], cmf[i][2], kCieD65[i]};
    return t;
}
constexpr Table kTable2deg = make_table(kCie1931_2deg);
constexpr Table kTable10deg = make_table(kCie1964_10deg);

const Table& table_of(Observer observer) {
    return observer == Observer::Cie1964_10deg ? kTable10deg : kTable2deg;
}

constexpr double kMinNm = 300, kMaxNm = 830;  // the range D65 is defined on

// Observer × D65 at `nm` inside table interval i, unnormalised: the product x̄·S is formed at
// the 5 nm nodes and interpolated linearly. Why the product and not each factor: for a constant
// spectrum this is the trapezoid on the 5 nm grid, i.e. CIE 15's 5 nm summation, which lands
// within 1.2e-5 in (x, y) of the 1 nm sum; the product of interpolated factors is 3x further off
// (x̄ is curved between nodes and D65 is jagged, and the two errors add).
Xyz weighted_cmf(const Table& t, int i, double nm) {
    const CieSample& a = t[i];
    const CieSample& b = t[i + 1];
    const double u = (nm - a.wavelength_nm) / kCieStepNm;
    auto lerp = [u](double p, double q) { return p + u * (q - p); };
    return {lerp(a.xbar * a.d65, b.xbar * b.d65), lerp(a.ybar * a.d65, b.ybar * b.d65),
            lerp(a.zbar * a.d65, b.zbar * b.d65)};
}

// ∫ (x̄, ȳ, z̄)·S dλ over the table, unnormalised: the same quadrature as the weights (Simpson,
// exact here because the integrand is linear between table nodes).
Xyz integrate_d65(const Table& t) {
    Xyz sum;
    for (int i = 0; i + 1 < kCieTableSize; ++i) {
        const double a = t[i].wavelength_nm, m = a + kCieStepNm / 2, b = a + kCieStepNm;
        const Xyz fa = weighted_cmf(t, i, a), fm = weighted_cmf(t, i, m),
                  fb = weighted_cmf(t, i, b);
        sum.x += kCieStepNm / 6 * (fa.x + 4 * fm.x + fb.x);
        sum.y += kCieStepNm / 6 * (fa.y + 4 * fm.y + fb.y);
        sum.z += kCieStepNm / 6 * (fa.z + 4 * fm.z + fb.z);
    }
    return sum;
}

struct Mat3 {
    double m[3][3];
};
constexpr Mat3 inverse(const Mat3& a) {
    const auto& m = a.m;
    const double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    const double c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    const double c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    const double det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    return {{{c00 / det, (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det,
              (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det},
             {c01 / det, (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det,
              (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det},
             {c02 / det, (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det,
              (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det}}};
}
// IEC 61966-2-1:1999, linear sRGB (Rec.709 primaries, D65) → XYZ, as the standard prints it.
constexpr Mat3 kRgbToXyz = {{{0.4124, 0.3576, 0.1805},  //
                             {0.2126, 0.7152, 0.0722},
                             {0.0193, 0.1192, 0.9505}}};
// Its inverse in double (≈ 3.2410 −1.5374 −0.4986 / −0.9692 1.8760 0.0416 / 0.0556 −0.2040
// 1.0570); the standard's own 4-decimal inverse would break round trips at the 1e-4 level.
constexpr Mat3 kXyzToRgb = inverse(kRgbToXyz);

// CIELAB constants (CIE 15:2004 in exact rational form).
constexpr double kLabEpsilon = 216.0 / 24389.0;  // (6/29)^3
constexpr double kLabKappa = 24389.0 / 27.0;     // (29/3)^3

double lab_f(double t) { return t > kLabEpsilon ? std::cbrt(t) : (kLabKappa * t + 16) / 116; }
double lab_f_inverse(double f) {
    const double f3 = f * f * f;
    return f3 > kLabEpsilon ? f3 : (116 * f - 16) / kLabKappa;
}

constexpr double kDegToRad = std::numbers::pi / 180;
double deg(double rad) { return rad / kDegToRad; }
double cos_deg(double d) { return std::cos(d * kDegToRad); }
double sin_deg(double d) { return std::sin(d * kDegToRad); }

// sqrt(C^7 / (C^7 + 25^7)), written without C^7 so huge chroma cannot overflow to inf/inf.
double chroma_factor(double c) {
    if (!(c > 0)) return 0;
    const double r = 25 / c;
    const double r7 = r * r * r * r * r * r * r;
    return std::sqrt(1 / (1 + r7));
}

// Hue angle in degrees, [0, 360); 0 for the achromatic case as Sharma et al. specify.
double hue_deg(double b, double a_prime) {
    if (b == 0 && a_prime == 0) return 0;
    const double h = deg(std::atan2(b, a_prime));
    return h < 0 ? h + 360 : h;
}

}  // namespace

std::string Xyz::to_string() const {
    char buf[96];
    std::snprintf(buf, sizeof buf, "XYZ(%.9g, %.9g, %.9g)", x, y, z);
    return buf;
}
std::string Rgb::to_string() const {
    char buf[96];
    std::snprintf(buf, sizeof buf, "RGB709(%.9g, %.9g, %.9g)", r, g, b);
    return buf;
}
std::string Lab::to_string() const {
    char buf[96];
    std::snprintf(buf, sizeof buf, "Lab(%.9g, %.9g, %.9g)", l, a, b);
    return buf;
}

std::span<const CieSample> cie_table_5nm(Observer observer) { return table_of(observer); }

Result<SpectralWeights> spectral_to_xyz_weights(std::span<const double> wavelengths_nm,
                                                Observer observer) {
    const std::size_t n = wavelengths_nm.size();
    if (n == 0)
        return unexpected(ErrorCode::InvalidArgument,
                          "spectral_to_xyz_weights: no wavelengths given");
    for (std::size_t k = 0; k < n; ++k) {
        const double nm = wavelengths_nm[k];
        char buf[160];
        if (!(nm >= kMinNm && nm <= kMaxNm)) {  // also rejects NaN
            std::snprintf(buf, sizeof buf,
                          "spectral_to_xyz_weights: wavelength[%zu] = %g nm is outside %g–%g nm", k,
                          nm, kMinNm, kMaxNm);
            return unexpected(ErrorCode::InvalidArgument, buf);
        }
        if (k > 0 && !(nm > wavelengths_nm[k - 1])) {
            std::snprintf(buf, sizeof buf,
                          "spectral_to_xyz_weights: wavelengths not strictly increasing: "
                          "wavelength[%zu] = %g nm after %g nm",
                          k, nm, wavelengths_nm[k - 1]);
            return unexpected(ErrorCode::InvalidArgument, buf);
        }
    }

    const Table& t = table_of(observer);
    SpectralWeights w;
    w.observer = observer;
    w.x.assign(n, 0.0);
    w.y.assign(n, 0.0);
    w.z.assign(n, 0.0);

    // March over the merged grid of table nodes and input wavelengths. On each sub-interval
    // [a, b] the product x̄·S is linear (one table interval i) and at most two hat functions are
    // non-zero (input interval k..k+1), so hat × x̄S is a quadratic and Simpson is exact.
    const double lo = t.front().wavelength_nm;
    std::size_t k = 0;  // first input wavelength > a (k == n: beyond the last)
    while (k < n && wavelengths_nm[k] <= lo) ++k;
    double a = lo;
    for (int i = 0; i + 1 < kCieTableSize; ++i) {
        const double table_end = t[i + 1].wavelength_nm;
        while (a < table_end) {
            const double b =
                (k < n && wavelengths_nm[k] < table_end) ? wavelengths_nm[k] : table_end;
            const double m = 0.5 * (a + b);
            const Xyz fa = weighted_cmf(t, i, a), fm = weighted_cmf(t, i, m),
                      fb = weighted_cmf(t, i, b);
            const double h = (b - a) / 6;
            // Weight of the left/right hat at λ; flat extrapolation puts all weight on one end.
            auto add = [&](std::size_t j, double ua, double um, double ub) {
                w.x[j] += h * (ua * fa.x + 4 * um * fm.x + ub * fb.x);
                w.y[j] += h * (ua * fa.y + 4 * um * fm.y + ub * fb.y);
                w.z[j] += h * (ua * fa.z + 4 * um * fm.z + ub * fb.z);
            };
            if (k == 0) {
                add(0, 1, 1, 1);
            } else if (k == n) {
                add(n - 1, 1, 1, 1);
            } else {
                const double l0 = wavelengths_nm[k - 1], l1 = wavelengths_nm[k];
                auto right = [&](double nm) { return (nm - l0) / (l1 - l0); };
                add(k - 1, 1 - right(a), 1 - right(m), 1 - right(b));
                add(k, right(a), right(m), right(b));
            }
            a = b;
            while (k < n && wavelengths_nm[k] <= a) ++k;
        }
    }

    const double norm = integrate_d65(t).y;
    for (std::size_t j = 0; j < n; ++j) {
        w.x[j] /= norm;
        w.y[j] /= norm;
        w.z[j] /= norm;
    }
    return w;
}

Xyz apply(const SpectralWeights& w, std::span<const double> values) {
    BRDFKIT_CHECK_MSG(values.size() == w.y.size(),
                      "apply: " << values.size() << " values for " << w.y.size() << " weights");
    Xyz c;
    for (std::size_t k = 0; k < values.size(); ++k) {
        c.x += w.x[k] * values[k];
        c.y += w.y[k] * values[k];
        c.z += w.z[k] * values[k];
    }
    return c;
}

Xyz d65_white(Observer observer) {
    const Xyz sum = integrate_d65(table_of(observer));
    return {sum.x / sum.y, 1.0, sum.z / sum.y};
}

Rgb xyz_to_linear_rec709(const Xyz& c) {
    const auto& m = kXyzToRgb.m;
    return {m[0][0] * c.x + m[0][1] * c.y + m[0][2] * c.z,
            m[1][0] * c.x + m[1][1] * c.y + m[1][2] * c.z,
            m[2][0] * c.x + m[2][1] * c.y + m[2][2] * c.z};
}

Xyz linear_rec709_to_xyz(const Rgb& c) {
    const auto& m = kRgbToXyz.m;
    return {m[0][0] * c.r + m[0][1] * c.g + m[0][2] * c.b,
            m[1][0] * c.r + m[1][1] * c.g + m[1][2] * c.b,
            m[2][0] * c.r + m[2][1] * c.g + m[2][2] * c.b};
}

double rec709_luminance(const Rgb& c) { return rec709_luminance(c.r, c.g, c.b); }

Lab xyz_to_lab(const Xyz& c, const Xyz& white) {
    BRDFKIT_CHECK_MSG(white.x > 0 && white.y > 0 && white.z > 0, "white " << white.to_string());
    const double fx = lab_f(c.x / white.x), fy = lab_f(c.y / white.y), fz = lab_f(c.z / white.z);
    return {116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz)};
}

Xyz lab_to_xyz(const Lab& c, const Xyz& white) {
    BRDFKIT_CHECK_MSG(white.x > 0 && white.y > 0 && white.z > 0, "white " << white.to_string());
    const double fy = (c.l + 16) / 116;
    const double fx = fy + c.a / 500, fz = fy - c.b / 200;
    // Y straight from L* (not via f⁻¹(fy)) so the branch switches at L* = κε = 8 exactly.
    const double yr = c.l > kLabKappa * kLabEpsilon ? fy * fy * fy : c.l / kLabKappa;
    return {white.x * lab_f_inverse(fx), white.y * yr, white.z * lab_f_inverse(fz)};
}

double ciede2000(const Lab& p, const Lab& q, double kL, double kC, double kH) {
    BRDFKIT_CHECK_MSG(kL > 0 && kC > 0 && kH > 0, "kL " << kL << ", kC " << kC << ", kH " << kH);
    // Step 1: C'_i, h'_i (Sharma, Wu, Dalal 2005, eqs. 2–7).
    const double c1 = std::hypot(p.a, p.b), c2 = std::hypot(q.a, q.b);
    const double g = 0.5 * (1 - chroma_factor(0.5 * (c1 + c2)));
    const double a1 = (1 + g) * p.a, a2 = (1 + g) * q.a;
    const double cp1 = std::hypot(a1, p.b), cp2 = std::hypot(a2, q.b);
    const double hp1 = hue_deg(p.b, a1), hp2 = hue_deg(q.b, a2);

    // Step 2: ΔL', ΔC', ΔH' (eqs. 8–11). Δh' is 0 when either colour is achromatic.
    const double dl = q.l - p.l, dc = cp2 - cp1;
    const bool chromatic = cp1 * cp2 != 0;
    double dh = 0;
    if (chromatic) {
        dh = hp2 - hp1;
        if (dh > 180) dh -= 360;
        else if (dh < -180) dh += 360;
    }
    const double dH = 2 * std::sqrt(cp1 * cp2) * sin_deg(dh / 2);

    // Step 3: means, weights and rotation (eqs. 12–22).
    const double lbar = 0.5 * (p.l + q.l), cbar = 0.5 * (cp1 + cp2);
    double hbar = hp1 + hp2;  // the achromatic case: the sum, as the paper specifies
    if (chromatic) {
        if (std::abs(hp1 - hp2) <= 180) hbar = 0.5 * (hp1 + hp2);
        else if (hp1 + hp2 < 360) hbar = 0.5 * (hp1 + hp2 + 360);
        else hbar = 0.5 * (hp1 + hp2 - 360);
    }
    const double t = 1 - 0.17 * cos_deg(hbar - 30) + 0.24 * cos_deg(2 * hbar) +
                     0.32 * cos_deg(3 * hbar + 6) - 0.20 * cos_deg(4 * hbar - 63);
    const double dtheta = 30 * std::exp(-std::pow((hbar - 275) / 25, 2));
    const double rc = 2 * chroma_factor(cbar);
    const double l50 = (lbar - 50) * (lbar - 50);
    const double sl = 1 + 0.015 * l50 / std::sqrt(20 + l50);
    const double sc = 1 + 0.045 * cbar;
    const double sh = 1 + 0.015 * cbar * t;
    const double rt = -sin_deg(2 * dtheta) * rc;

    const double tl = dl / (kL * sl), tc = dc / (kC * sc), th = dH / (kH * sh);
    // The sum is ≥ 0 in exact arithmetic (|RT| < 2); max() only guards the last rounding bit.
    return std::sqrt(std::max(0.0, tl * tl + tc * tc + th * th + rt * tc * th));
}

}  // namespace brdfkit
