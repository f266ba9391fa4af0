// directional_albedo.cpp — ρ(ωi) = ∫ f cos θo dωo by nested adaptive Gauss–Kronrod quadrature in
// the mirror-aligned (ϑ, φ) coordinates of coords.h (see analytic_brdf.h for the method).
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/check.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

namespace brdfkit {
namespace {

constexpr double kPi = std::numbers::pi;

// Kronrod 15-point nodes on [−1, 1] (non-negative half, descending) and weights; the Gauss 7-point
// rule uses the odd-indexed nodes (QUADPACK qk15).
constexpr double kXgk[8] = {0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
                            0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
                            0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
                            0.207784955007898467600689403773245, 0.0};
constexpr double kWgk[8] = {0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
                            0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
                            0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
                            0.204432940075298892414161999234649, 0.209482141084727828012999174891714};
constexpr double kWg[4] = {0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
                           0.381830050505118944950369775488975, 0.417959183673469387755102040816327};

template <std::size_t N>
using Vals = std::array<double, N>;

template <std::size_t N>
struct Segment {
    double a = 0, b = 0;
    Vals<N> value{};
    double error = 0;  // max over the first `M` channels of |K15 − G7|
};

// One G7/K15 panel on [a, b]. The error estimate is the plain |K15 − G7| (no QUADPACK rescaling):
// pessimistic for smooth integrands, which is what a reference integrator should be.
template <std::size_t N, std::size_t M, typename F>
Segment<N> gk15(F& f, double a, double b) {
    const double c = 0.5 * (a + b), h = 0.5 * (b - a);
    Vals<N> k{}, g{};
    auto add = [&](const Vals<N>& v, double wk, double wg) {
        for (std::size_t j = 0; j < N; ++j) {
            k[j] += wk * v[j];
            g[j] += wg * v[j];
        }
    };
    add(f(c), kWgk[7], kWg[3]);
    for (int i = 0; i < 7; ++i) {
        const double wg = (i % 2 == 1) ? kWg[i / 2] : 0.0;
        add(f(c - h * kXgk[i]), kWgk[i], wg);
        add(f(c + h * kXgk[i]), kWgk[i], wg);
    }
    Segment<N> s;
    s.a = a;
    s.b = b;
    for (std::size_t j = 0; j < N; ++j) s.value[j] = k[j] * h;
    for (std::size_t j = 0; j < M; ++j) s.error = std::max(s.error, std::abs((k[j] - g[j]) * h));
    return s;
}

template <std::size_t N>
struct Integral {
    Vals<N> value{};
    double error = 0;
    bool converged = true;
};

// Globally adaptive: start from `initial` equal panels, bisect the panel with the largest error
// until the summed error is ≤ abs_tol or `max_segments` panels exist. The error criterion covers
// the first M of the N channels; the others are integrated along.
template <std::size_t N, std::size_t M, typename F>
Integral<N> adaptive(F& f, double a, double b, int initial, double abs_tol, std::size_t max_segments) {
    std::vector<Segment<N>> segs;
    segs.reserve(max_segments + 1);
    for (int i = 0; i < initial; ++i) {
        segs.push_back(gk15<N, M>(f, a + (b - a) * i / initial, a + (b - a) * (i + 1) / initial));
    }
    Integral<N> r;
    for (;;) {
        double total = 0;
        std::size_t worst = 0;
        for (std::size_t i = 0; i < segs.size(); ++i) {
            total += segs[i].error;
            if (segs[i].error > segs[worst].error) worst = i;
        }
        if (total <= abs_tol) break;
        if (segs.size() >= max_segments) {
            r.converged = false;
            break;
        }
        const Segment<N> w = segs[worst];
        const double mid = 0.5 * (w.a + w.b);
        if (!(mid > w.a && mid < w.b)) {  // cannot bisect further in double
            r.converged = false;
            break;
        }
        segs[worst] = gk15<N, M>(f, w.a, mid);
        segs.push_back(gk15<N, M>(f, mid, w.b));
    }
    for (const Segment<N>& s : segs) {
        for (std::size_t j = 0; j < N; ++j) r.value[j] += s.value[j];
        r.error += s.error;
    }
    return r;
}

// Below these, the integration caps are handled in closed form or bounded (see header).
constexpr double kMinVartheta = 1e-10;
constexpr double kMinPhi = 1e-10;
constexpr std::size_t kMaxInnerSegments = 400;
constexpr std::size_t kMaxOuterSegments = 400;

}  // namespace

AlbedoResult integrate_directional_albedo(const AnalyticBrdf& brdf, double theta_i, double tolerance) {
    BRDFKIT_CHECK_MSG(theta_i >= 0 && theta_i <= kPi / 2, "theta_i = " << theta_i << " rad");
    BRDFKIT_CHECK_MSG(tolerance > 0 && std::isfinite(tolerance), "tolerance = " << tolerance);

    const double cs = std::cos(theta_i), ss = std::sin(theta_i);
    // coords.h's basis with φi = 0: ωi in the +x half of the xz plane.
    const Vec3d wi{ss, 0, cs};
    const Vec3d r{-ss, 0, cs};
    const Vec3d t1{cs, 0, ss};
    const Vec3d t2{0, 1, 0};  // r × t1

    AlbedoResult out;
    bool all_converged = true;

    // Error budget: the outer integral (two φ halves, ×2 by isotropy) gets tol/2, the inner
    // integrals' errors, integrated over φ ∈ [−π, π], get at most 2π·inner_tol = tol/20.
    const double inner_tol = tolerance / (40 * kPi);
    const double outer_tol = tolerance / 8;

    // I(φ) = ∫_0^{ϑmax(φ)} f cos θo sin ϑ dϑ, with ϑ = e^t. Channel 3 carries the error estimate.
    auto inner = [&](double phi) -> Vals<4> {
        const double cp = std::cos(phi), sp = std::sin(phi);
        // cos θo = cos ϑ cos σ + sin ϑ sin σ cos φ = R cos(ϑ − β), so cos θo > 0 ⇔ ϑ < β + π/2.
        const double vartheta_max = kPi / 2 + std::atan2(ss * cp, cs);
        if (!(vartheta_max > kMinVartheta)) return {0, 0, 0, 0};
        const Vec3d across = t1 * cp + t2 * sp;
        auto g = [&](double t) -> Vals<3> {
            const double vt = std::exp(t);
            const Vec3d wo = r * std::cos(vt) + across * std::sin(vt);
            ++out.evaluations;
            if (!(wo.z > 0)) return {0, 0, 0};
            const Rgb f = brdf.eval(wi, wo);
            const double w = wo.z * std::sin(vt) * vt;  // cos θo · sin ϑ · dϑ/dt
            return {f.r * w, f.g * w, f.b * w};
        };
        const double ta = std::log(kMinVartheta), tb = std::log(vartheta_max);
        const int initial = std::max(2, static_cast<int>(std::ceil((tb - ta) / 3)));
        const Integral<3> in = adaptive<3, 3>(g, ta, tb, initial, inner_tol, kMaxInnerSegments);
        if (!in.converged) all_converged = false;
        return {in.value[0], in.value[1], in.value[2], in.error};
    };

    // Outer: φ = e^s on (0, π/2] and φ = π − e^s on [π/2, π), each weighted by dφ/ds = e^s.
    auto near_zero = [&](double s) -> Vals<4> {
        const double e = std::exp(s);
        Vals<4> v = inner(e);
        for (double& x : v) x *= e;
        return v;
    };
    auto near_pi = [&](double s) -> Vals<4> {
        const double e = std::exp(s);
        Vals<4> v = inner(kPi - e);
        for (double& x : v) x *= e;
        return v;
    };
    const double sa = std::log(kMinPhi), sb = std::log(kPi / 2);
    const int initial = static_cast<int>(std::ceil((sb - sa) / 3));
    const Integral<4> o1 = adaptive<4, 3>(near_zero, sa, sb, initial, outer_tol, kMaxOuterSegments);
    const Integral<4> o2 = adaptive<4, 3>(near_pi, sa, sb, initial, outer_tol, kMaxOuterSegments);
    all_converged = all_converged && o1.converged && o2.converged;

    // Caps. φ ∈ [0, 1e-10) and (π − 1e-10, π]: I there ≈ I at the cap edge.
    const Vals<4> i0 = inner(kMinPhi), ipi = inner(kPi - kMinPhi);
    // ϑ < 1e-10: f·cos θo ≈ its value at the mirror direction over a cap of solid angle
    // 2π(1 − cos ϑmin).
    const Rgb fr = brdf.eval(wi, r);
    ++out.evaluations;
    const double cap = 2 * kPi * (1 - std::cos(kMinVartheta)) * std::max(r.z, 0.0);

    auto total = [&](int j, double fr_j) {
        return 2 * (o1.value[j] + o2.value[j] + kMinPhi * (i0[j] + ipi[j])) + cap * fr_j;
    };
    out.albedo = {total(0, fr.r), total(1, fr.g), total(2, fr.b)};
    // Outer error plus the φ-integrated inner error estimates (channel 3), both halves, ×2.
    out.error_estimate = 2 * (o1.error + o2.error + o1.value[3] + o2.value[3]);
    out.converged = all_converged && out.error_estimate <= tolerance;
    return out;
}

Rgb directional_albedo(const AnalyticBrdf& brdf, double theta_i, double tolerance) {
    return integrate_directional_albedo(brdf, theta_i, tolerance).albedo;
}

std::string AlbedoResult::to_string() const {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "albedo (%.6g, %.6g, %.6g), error estimate %.3g, %ld evaluations, %s", albedo.r,
                  albedo.g, albedo.b, error_estimate, evaluations,
                  converged ? "converged" : "NOT converged");
    return buf;
}

}  // namespace brdfkit
