#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>

namespace brdfkit {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool finite_non_negative(const Rgb& c) {
    return std::isfinite(c.r) && std::isfinite(c.g) && std::isfinite(c.b) && c.r >= 0 && c.g >= 0 &&
           c.b >= 0;
}
double max_channel(const Rgb& c) { return std::max({c.r, c.g, c.b}); }

std::vector<std::unique_ptr<AnalyticBrdf>> all_presets() {
    std::vector<std::unique_ptr<AnalyticBrdf>> v;
    for (const std::string& n : analytic_brdf_names()) v.push_back(std::move(make_analytic_brdf(n).value()));
    return v;
}

std::vector<std::unique_ptr<AnalyticBrdf>> ggx_family() {
    std::vector<std::unique_ptr<AnalyticBrdf>> v;
    for (double a : {1e-4, 1e-3, 1e-2, 0.1, 0.3, 0.6, 1.0}) {
        for (double eta : {1.5, kInf}) v.push_back(std::make_unique<GgxBrdf>(GgxParams{a, eta, {1, 1, 1}}));
    }
    return v;
}

// Independent cross-check formula for the Fresnel term: Rs = sin²(θi−θt)/sin²(θi+θt),
// Rp = tan²(θi−θt)/tan²(θi+θt) (Born & Wolf), valid for 0 < θi < critical.
double fresnel_sin_tan(double theta_i, double eta) {
    const double theta_t = std::asin(std::sin(theta_i) / eta);
    const double rs = std::sin(theta_i - theta_t) / std::sin(theta_i + theta_t);
    const double rp = std::tan(theta_i - theta_t) / std::tan(theta_i + theta_t);
    return 0.5 * (rs * rs + rp * rp);
}

// Composite Simpson rule with n (even) panels.
template <typename F>
double simpson(F f, double a, double b, int n) {
    const double h = (b - a) / n;
    double s = f(a) + f(b);
    for (int i = 1; i < n; ++i) s += f(a + i * h) * (i % 2 ? 4 : 2);
    return s * h / 3;
}

// --- Fresnel ------------------------------------------------------------------------------------

TEST(Fresnel, NormalIncidenceMatchesClosedForm) {
    for (double eta : {1.0, 1.33, 1.5, 2.0, 2.42}) {
        const double f0 = std::pow((eta - 1) / (eta + 1), 2);
        EXPECT_NEAR(fresnel_dielectric(1.0, eta), f0, 1e-15) << "eta " << eta;
        EXPECT_NEAR(fresnel_dielectric(1.0, 1 / eta), f0, 1e-15) << "inside, eta " << eta;
    }
}

TEST(Fresnel, MatchesExactFormulaAtTabulatedAngles) {
    // Textbook value for glass: F(45°, 1.5) = (0.0920 + 0.00847) / 2 = 0.0502.
    EXPECT_NEAR(fresnel_dielectric(std::cos(45 * kRadPerDeg), 1.5), 0.05023, 5e-5);
    for (double eta : {1.33, 1.5, 2.0}) {
        for (double deg : {5.0, 10.0, 30.0, 45.0, 60.0, 75.0, 80.0, 85.0, 89.0}) {
            const double t = deg * kRadPerDeg;
            EXPECT_NEAR(fresnel_dielectric(std::cos(t), eta), fresnel_sin_tan(t, eta), 1e-13)
                << "eta " << eta << " at " << deg << " deg";
        }
        // Brewster's angle: Rp = 0, so F = Rs/2.
        const double tb = std::atan(eta), tt = kPi / 2 - tb;
        const double rs = std::sin(tb - tt) / std::sin(tb + tt);
        EXPECT_NEAR(fresnel_dielectric(std::cos(tb), eta), 0.5 * rs * rs, 1e-14);
    }
}

TEST(Fresnel, TotalInternalReflectionInside) {
    const double eta = 1 / 1.5;
    const double critical = std::asin(eta);
    EXPECT_NEAR(fresnel_dielectric(std::cos(critical), eta), 1.0, 1e-6);
    EXPECT_LT(fresnel_dielectric(std::cos(critical - 1e-3), eta), 1.0);
    for (double d : {1e-9, 1e-3, 0.1, 0.5}) {
        EXPECT_EQ(fresnel_dielectric(std::cos(critical + d), eta), 1.0) << "critical + " << d;
    }
    EXPECT_EQ(fresnel_dielectric(0.0, eta), 1.0);
}

TEST(Fresnel, GrazingInfiniteEtaAndSchlick) {
    EXPECT_NEAR(fresnel_dielectric(1e-9, 1.5), 1.0, 1e-8);
    EXPECT_EQ(fresnel_dielectric(0.0, 1.5), 1.0);
    EXPECT_EQ(fresnel_dielectric(0.3, kInf), 1.0);
    // Schlick's approximation is loose: within 0.04 (worst near 80°) of the exact value for glass at every angle.
    const double f0 = 0.04;
    double worst = 0;
    for (double deg = 0; deg <= 90; deg += 0.25) {
        const double c = std::cos(deg * kRadPerDeg);
        const double schlick = f0 + (1 - f0) * std::pow(1 - c, 5);
        worst = std::max(worst, std::abs(fresnel_dielectric(c, 1.5) - schlick));
    }
    std::printf("max |exact - Schlick| for eta 1.5: %.4f\n", worst);
    EXPECT_LT(worst, 0.04);
    EXPECT_GT(worst, 1e-3);  // and they are really different formulas
}

// --- GGX building blocks ----------------------------------------------------------------------

TEST(GgxDistribution, IsNormalised) {
    for (double alpha : {0.01, 0.03, 0.1, 0.3, 0.6, 1.0}) {
        // ∫ D cos θh dωh = 2π ∫ D cos θ sin θ dθ, in u = ln θ so narrow lobes are resolved.
        auto integrand = [&](double u) {
            const double t = std::exp(u);
            const Vec3d h{std::sin(t), 0, std::cos(t)};
            return 2 * kPi * ggx_distribution(h, alpha) * std::cos(t) * std::sin(t) * t;
        };
        const double coarse = simpson(integrand, std::log(1e-9), std::log(kPi / 2), 4000);
        const double fine = simpson(integrand, std::log(1e-9), std::log(kPi / 2), 8000);
        std::printf("alpha %.3g: int D cos = %.12f (coarse %.12f)\n", alpha, fine, coarse);
        EXPECT_NEAR(fine, 1.0, 1e-7) << "alpha " << alpha;
        EXPECT_NEAR(fine, coarse, 1e-9);
    }
    EXPECT_DOUBLE_EQ(ggx_distribution({0, 0, 1}, 1e-4), 1 / (kPi * 1e-8));
    EXPECT_EQ(ggx_distribution({1, 0, 0}, 0.5), 0.0);
}

TEST(GgxVisibility, SymmetricAndFiniteAtGrazing) {
    for (double a : {1e-4, 0.1, 1.0}) {
        for (double ci : {1e-300, 1e-12, 1e-6, 0.3, 1.0}) {
            for (double co : {1e-300, 1e-9, 0.5, 1.0}) {
                const double v = ggx_visibility(ci, co, a);
                EXPECT_TRUE(std::isfinite(v) && v > 0) << a << " " << ci << " " << co;
                EXPECT_EQ(v, ggx_visibility(co, ci, a));
            }
        }
        // At normal incidence both ways, G2 = 1: V = 1/4.
        EXPECT_DOUBLE_EQ(ggx_visibility(1, 1, a), 0.25);
    }
}

// --- the models ---------------------------------------------------------------------------------

TEST(GgxBrdf, MirrorValueAtSmallestAlphaIsExact) {
    const GgxBrdf g(GgxParams{1e-4, 1.5, {1, 1, 1}});
    const Rgb f = g.eval({0, 0, 1}, {0, 0, 1});
    const double expected = 1 / (kPi * 1e-8) * 0.25 * 0.04;  // D(n) · V(n, n) · F(0)
    EXPECT_NEAR(f.r / expected, 1.0, 1e-12);
    EXPECT_EQ(f.r, f.g);
}

TEST(GgxBrdf, ZeroBelowHorizon) {
    const GgxBrdf g(GgxParams{});
    EXPECT_EQ(max_channel(g.eval({0.6, 0, -0.8}, {0, 0, 1})), 0.0);
    EXPECT_EQ(max_channel(g.eval({0, 0, 1}, {1, 0, 0})), 0.0);
    for (const auto& b : all_presets()) {
        EXPECT_EQ(max_channel(b->eval({0, 0.6, -0.8}, {0, 0, 1})), 0.0) << b->name();
        EXPECT_EQ(max_channel(b->eval({0, 0, 1}, {0.8, 0, -0.6})), 0.0) << b->name();
    }
}

// Random pairs plus pairs concentrated around the mirror direction (log-uniform ϑ down to 1e-9),
// where the narrow lobes live.
std::vector<DirectionPair<double>> test_pairs(int n) {
    std::mt19937_64 rng(4242);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<DirectionPair<double>> pairs;
    for (int k = 0; k < n; ++k) {
        const double sigma = std::acos(u(rng));
        const double vartheta = k % 2 ? kPi * u(rng) : std::exp(std::log(1e-9) + u(rng) * -std::log(1e-9));
        const double phi = 2 * kPi * u(rng) - kPi;
        DirectionPair<double> p = from_specular(SpecularCoordsd{sigma, vartheta, phi}, 2 * kPi * u(rng));
        if (p.wo.z > 0) pairs.push_back(p);
    }
    return pairs;
}

double worst_reciprocity(const AnalyticBrdf& b, const std::vector<DirectionPair<double>>& pairs) {
    double worst = 0;
    for (const auto& p : pairs) {
        const Rgb a = b.eval(p.wi, p.wo), c = b.eval(p.wo, p.wi);
        EXPECT_TRUE(finite_non_negative(a)) << b.to_string() << " at " << p.wi.to_string() << " "
                                            << p.wo.to_string();
        for (auto [x, y] : {std::pair{a.r, c.r}, {a.g, c.g}, {a.b, c.b}}) {
            const double scale = std::max(std::abs(x), std::abs(y));
            if (scale > 0) worst = std::max(worst, std::abs(x - y) / scale);
        }
    }
    return worst;
}

TEST(GgxBrdf, IsReciprocal) {
    const auto pairs = test_pairs(20000);
    for (const auto& b : ggx_family()) {
        const double worst = worst_reciprocity(*b, pairs);
        EXPECT_LE(worst, 1e-12) << b->to_string();
    }
}

TEST(AnalyticPresets, AreReciprocal) {
    const auto pairs = test_pairs(20000);
    for (const auto& b : all_presets()) {
        const double worst = worst_reciprocity(*b, pairs);
        std::printf("%-18s worst relative reciprocity error %.3g\n", b->name().c_str(), worst);
        EXPECT_LE(worst, 1e-12) << b->to_string();
    }
}

TEST(AnalyticPresets, FiniteAtExtremeGeometries) {
    std::vector<DirectionPair<double>> pairs;
    const double grazing = kPi / 2 - 1e-6;
    for (double sigma : {0.0, 1e-12, 5e-8, 1e-7, 0.3, 1.0, 1.5, grazing}) {
        for (double vartheta : {0.0, 1e-12, 1e-9, 1e-7, 1e-3}) {
            for (double phi : {0.0, kPi / 2, kPi}) {
                const DirectionPair<double> p = from_specular(SpecularCoordsd{sigma, vartheta, phi});
                if (p.wo.z > 0) pairs.push_back(p);
            }
        }
        const Vec3d w = spherical_direction(sigma, 0.7);
        pairs.push_back({w, w});                          // retro-reflection
        pairs.push_back({w, spherical_direction(grazing, 0.7 + kPi)});  // grazing, far from mirror
    }
    pairs.push_back({{0, 0, 1}, {0, 0, 1}});
    const Vec3d g1 = spherical_direction(grazing, 0.0), g2 = spherical_direction(grazing, kPi);
    pairs.push_back({g1, g2});  // both grazing, mirror pair
    pairs.push_back({g1, g1});  // both grazing, retro
    pairs.push_back({{1, 0, 1e-300}, {-1, 0, 1e-300}});  // z barely above 0, ωi + ωo ≈ 0
    pairs.push_back({{1, 0, 1e-300}, {1, 0, 1e-300}});

    auto brdfs = all_presets();
    for (auto& g : ggx_family()) brdfs.push_back(std::move(g));
    LayeredPaintParams rough;
    rough.coat_alpha = 1e-4;
    rough.flake_alpha = 1e-4;
    rough.flake_weight = 1;
    brdfs.push_back(std::make_unique<LayeredPaintBrdf>(rough));
    for (const auto& b : brdfs) {
        for (const auto& p : pairs) {
            const Rgb f = b->eval(p.wi, p.wo);
            EXPECT_TRUE(finite_non_negative(f))
                << b->to_string() << " at wi " << p.wi.to_string() << " wo " << p.wo.to_string()
                << " -> " << f.r;
        }
    }
}

TEST(LambertBrdf, IsConstant) {
    const LambertBrdf l({0.2, 0.5, 0.9});
    const Rgb f = l.eval(spherical_direction(1.2, 0.1), spherical_direction(0.2, 2.0));
    EXPECT_DOUBLE_EQ(f.r, 0.2 / kPi);
    EXPECT_DOUBLE_EQ(f.b, 0.9 / kPi);
}

TEST(LayeredPaintBrdf, IsCoatPlusAttenuatedBase) {
    // Without flakes the base term is (1 − F(θi))(1 − F(θo))/η² · base/π on top of the coat lobe.
    LayeredPaintParams p;
    p.coat_alpha = 0.05;
    p.coat_eta = 1.5;
    p.flake_weight = 0;
    p.base_color = {0.7, 0.3, 0.1};
    const LayeredPaintBrdf paint(p);
    const GgxBrdf coat(GgxParams{p.coat_alpha, p.coat_eta, {1, 1, 1}});
    const Vec3d wi = spherical_direction(0.4, 0.0), wo = spherical_direction(1.1, 2.0);
    const double trans = (1 - fresnel_dielectric(wi.z, 1.5)) * (1 - fresnel_dielectric(wo.z, 1.5)) / 2.25;
    const Rgb f = paint.eval(wi, wo), c = coat.eval(wi, wo);
    EXPECT_NEAR(f.r - c.r, trans * 0.7 / kPi, 1e-15);
    EXPECT_NEAR(f.b - c.b, trans * 0.1 / kPi, 1e-15);
}

// --- presets, validation --------------------------------------------------------------------------

TEST(AnalyticPresets, MakeByNameAndRejectUnknown) {
    const auto names = analytic_brdf_names();
    ASSERT_GE(names.size(), 7u);
    for (const char* required : {"lambert-grey", "ggx-glossy", "solid-red", "metallic-silver",
                                 "metallic-blue", "pearl-colorshift", "glossy-black"}) {
        EXPECT_NE(std::find(names.begin(), names.end(), required), names.end()) << required;
    }
    for (const std::string& n : names) {
        auto b = make_analytic_brdf(n);
        ASSERT_TRUE(b.has_value()) << n;
        EXPECT_EQ((*b)->name(), n);
        EXPECT_NE((*b)->to_string().find(n), std::string::npos);
    }
    auto bad = make_analytic_brdf("metallic-purple");
    ASSERT_FALSE(bad.has_value());
    EXPECT_EQ(bad.error().code, ErrorCode::NotFound);
    EXPECT_NE(bad.error().message.find("metallic-purple"), std::string::npos);
    EXPECT_NE(bad.error().message.find("pearl-colorshift"), std::string::npos);
}

TEST(AnalyticPresets, ValidationNamesTheField) {
    GgxParams g;
    g.alpha = 0;
    ASSERT_FALSE(validate(g).has_value());
    EXPECT_NE(validate(g).error().message.find("alpha"), std::string::npos);
    g.alpha = std::nan("");
    EXPECT_FALSE(validate(g).has_value());
    g = {};
    g.eta = -1;
    EXPECT_FALSE(validate(g).has_value());
    g = {};
    g.eta = kInf;
    EXPECT_TRUE(validate(g).has_value());
    g.tint = {1.5, 0, 0};
    EXPECT_NE(validate(g).error().message.find("tint.r"), std::string::npos);

    LayeredPaintParams p;
    EXPECT_TRUE(validate(p).has_value());
    p.flake_weight = 2;
    EXPECT_NE(validate(p).error().message.find("flake_weight"), std::string::npos);
    p = {};
    p.coat_eta = 0.5;
    EXPECT_EQ(validate(p).error().code, ErrorCode::InvalidArgument);
    EXPECT_FALSE(validate_lambert_albedo({0.5, -0.1, 0.5}).has_value());
}

// Hue angle (degrees) of a linear RGB colour, hexcone model.
double hue_deg(const Rgb& c) {
    const double mx = max_channel(c), mn = std::min({c.r, c.g, c.b}), d = mx - mn;
    if (d <= 0) return 0;
    double h;
    if (mx == c.r) h = std::fmod((c.g - c.b) / d, 6.0);
    else if (mx == c.g) h = (c.b - c.r) / d + 2;
    else h = (c.r - c.g) / d + 4;
    h *= 60;
    return h < 0 ? h + 360 : h;
}
double hue_difference(double a, double b) {
    const double d = std::abs(a - b);
    return std::min(d, 360 - d);
}

TEST(AnalyticPresets, PearlShiftsHueBetweenFaceAndFlop) {
    // The industry's aspecular angles at 45° incidence, in the plane of incidence toward the normal.
    auto at = [](const AnalyticBrdf& b, double aspecular_deg) {
        const DirectionPair<double> p = from_specular(SpecularCoordsd{45 * kRadPerDeg, aspecular_deg * kRadPerDeg, 0});
        return b.eval(p.wi, p.wo);
    };
    auto pearl = make_analytic_brdf("pearl-colorshift").value();
    const Rgb face = at(*pearl, 15), flop = at(*pearl, 110);
    const double dh = hue_difference(hue_deg(face), hue_deg(flop));
    std::printf("pearl 15 deg: (%.4g %.4g %.4g) hue %.1f; 110 deg: (%.4g %.4g %.4g) hue %.1f\n", face.r,
                face.g, face.b, hue_deg(face), flop.r, flop.g, flop.b, hue_deg(flop));
    EXPECT_GT(dh, 60.0);
    EXPECT_GT(face.g, face.r);  // green-cyan face
    EXPECT_GT(flop.r, flop.g);  // violet flop
    // Control: the silver metallic keeps its (near-neutral) chromaticity.
    auto silver = make_analytic_brdf("metallic-silver").value();
    const Rgb s15 = at(*silver, 15), s110 = at(*silver, 110);
    const double c15 = s15.b / (s15.r + s15.g + s15.b), c110 = s110.b / (s110.r + s110.g + s110.b);
    EXPECT_NEAR(c15, c110, 0.01);
}

// --- directional albedo ---------------------------------------------------------------------------

TEST(DirectionalAlbedo, LambertEqualsAlbedo) {
    const LambertBrdf l({0.2, 0.5, 0.99});
    for (double deg : {0.0, 30.0, 60.0, 85.0, 89.9}) {
        const AlbedoResult r = integrate_directional_albedo(l, deg * kRadPerDeg, 1e-4);
        std::printf("lambert at %5.1f deg: %s\n", deg, r.to_string().c_str());
        EXPECT_TRUE(r.converged);
        EXPECT_NEAR(r.albedo.r, 0.2, 1e-4);
        EXPECT_NEAR(r.albedo.g, 0.5, 1e-4);
        EXPECT_NEAR(r.albedo.b, 0.99, 1e-4);
    }
}

TEST(DirectionalAlbedo, GgxWhiteFurnaceAtNormalIncidence) {
    // F ≡ 1 (η = ∞): single-scatter albedo at normal incidence is ~1 for a smooth lobe and falls as
    // masking-shadowing removes the multiply scattered energy of rough surfaces.
    double previous = 2;
    for (double alpha : {1e-4, 1e-2, 0.1, 0.3, 0.6, 1.0}) {
        const GgxBrdf g(GgxParams{alpha, kInf, {1, 1, 1}});
        const AlbedoResult r = integrate_directional_albedo(g, 0.0, 1e-4);
        std::printf("ggx F=1 alpha %.4g at 0 deg: %s\n", alpha, r.to_string().c_str());
        EXPECT_TRUE(r.converged);
        EXPECT_LE(r.albedo.r, 1 + 1e-4);
        EXPECT_LT(r.albedo.r, previous + 1e-4);
        if (alpha <= 0.01) {
            EXPECT_NEAR(r.albedo.r, 1.0, 1e-3);
        }
        previous = r.albedo.r;
    }
    // Closed form at α = 1, θi = 0: D = 1/π, G2 = cos 2θh / cos²θh, only θh < 45° reflects above
    // the horizon: ρ = 2 ∫ (2c² − 1)/c dc over c = cos θh ∈ [1/√2, 1] = 1 − ln 2.
    EXPECT_NEAR(previous, 1 - std::log(2.0), 1e-6);
}

// Independent integrator: over half vectors h (θh = e^u, φh uniform), dωo = 4 (ωo·h) dωh. At
// normal incidence the horizon is exactly θh = π/4, so a tensor rule converges spectrally.
Rgb albedo_over_half_vectors(const AnalyticBrdf& b, int n) {
    const Vec3d wi{0, 0, 1};
    const int nphi = 8;  // isotropic at normal incidence: a few φh suffice (and test the claim)
    Rgb acc;
    auto integrand = [&](double u) {
        const double t = std::exp(u);
        Rgb s;
        for (int k = 0; k < nphi; ++k) {
            const Vec3d h = spherical_direction(t, 2 * kPi * (k + 0.5) / nphi);
            const Vec3d wo = h * (2 * dot(wi, h)) - wi;
            const Rgb f = b.eval(wi, wo);
            const double w = wo.z * 4 * dot(wo, h) * std::sin(t) * t * 2 * kPi / nphi;
            s.r += f.r * w;
            s.g += f.g * w;
            s.b += f.b * w;
        }
        return s;
    };
    const double a = std::log(1e-9), c = std::log(kPi / 4 * (1 - 1e-12)), hstep = (c - a) / n;
    for (int i = 0; i <= n; ++i) {
        const double w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
        const Rgb v = integrand(a + i * hstep);
        acc.r += w * v.r;
        acc.g += w * v.g;
        acc.b += w * v.b;
    }
    return {acc.r * hstep / 3, acc.g * hstep / 3, acc.b * hstep / 3};
}

TEST(DirectionalAlbedo, AgreesWithHalfVectorQuadratureUnderDoubling) {
    std::vector<std::unique_ptr<AnalyticBrdf>> brdfs;
    for (double a : {1e-3, 0.05, 0.3, 1.0}) brdfs.push_back(std::make_unique<GgxBrdf>(GgxParams{a, 1.5, {1, 1, 1}}));
    brdfs.push_back(make_analytic_brdf("pearl-colorshift").value());
    brdfs.push_back(make_analytic_brdf("solid-red").value());
    for (const auto& b : brdfs) {
        const Rgb coarse = albedo_over_half_vectors(*b, 400), fine = albedo_over_half_vectors(*b, 800);
        const AlbedoResult adaptive = integrate_directional_albedo(*b, 0.0, 1e-4);
        std::printf("%-40s half-vector n=400 %.6f n=800 %.6f | adaptive %.6f\n", b->to_string().substr(0, 40).c_str(),
                    coarse.r, fine.r, adaptive.albedo.r);
        EXPECT_NEAR(coarse.r, fine.r, 1e-4) << b->to_string();
        EXPECT_NEAR(fine.r, adaptive.albedo.r, 2e-4) << b->to_string();
        EXPECT_NEAR(fine.b, adaptive.albedo.b, 2e-4) << b->to_string();
    }
}

TEST(DirectionalAlbedo, ConvergesWhenToleranceTightens) {
    // The hard cases: near-delta lobes at grazing incidence, colour-travel flakes.
    std::vector<std::pair<std::unique_ptr<AnalyticBrdf>, double>> cases;
    cases.emplace_back(std::make_unique<GgxBrdf>(GgxParams{1e-4, 1.5, {1, 1, 1}}), 89.9);
    cases.emplace_back(std::make_unique<GgxBrdf>(GgxParams{1e-4, kInf, {1, 1, 1}}), 60.0);
    cases.emplace_back(std::make_unique<GgxBrdf>(GgxParams{0.3, kInf, {1, 1, 1}}), 89.9);
    cases.emplace_back(make_analytic_brdf("pearl-colorshift").value(), 70.0);
    cases.emplace_back(make_analytic_brdf("glossy-black").value(), 89.9);
    for (const auto& [b, deg] : cases) {
        const AlbedoResult loose = integrate_directional_albedo(*b, deg * kRadPerDeg, 1e-3);
        const AlbedoResult tight = integrate_directional_albedo(*b, deg * kRadPerDeg, 1.25e-4);
        std::printf("%s at %.1f deg:\n  tol 1e-3:    %s\n  tol 1.25e-4: %s\n", b->to_string().c_str(), deg,
                    loose.to_string().c_str(), tight.to_string().c_str());
        EXPECT_TRUE(loose.converged);
        EXPECT_TRUE(tight.converged);
        EXPECT_NEAR(loose.albedo.r, tight.albedo.r, 1e-3);
        EXPECT_NEAR(loose.albedo.g, tight.albedo.g, 1e-3);
        EXPECT_LE(max_channel(tight.albedo), 1 + 1.25e-4);
    }
    // F ≡ 1, α = 1e-4 at 60°: almost no masking for a near-mirror, so ρ ≈ 1.
    const AlbedoResult mirror = integrate_directional_albedo(*cases[1].first, 60 * kRadPerDeg, 1e-4);
    EXPECT_NEAR(mirror.albedo.r, 1.0, 1e-3);
}

TEST(DirectionalAlbedo, NearDeltaGgxMatchesFresnelTimesMasking) {
    // For α → 0, ρ(θi) → F(θi) · G2(ωi, r) with the height-correlated G2 = 1/(1 + 2Λ(θi)),
    // Λ = (sqrt(1 + α² tan²θ) − 1)/2: an independent closed form that exercises the mirror lobe
    // at grazing, where it is only ~2α cos σ wide across the plane of incidence. The closed form
    // ignores the lobe's tail reflected below the horizon (lost in single scattering); at 89.9°
    // that is 3.5e-4 of ρ (stable under tolerance tightening to 1e-6), below 2e-5 elsewhere.
    const double alpha = 1e-4;
    const GgxBrdf g(GgxParams{alpha, 1.5, {1, 1, 1}});
    for (double deg : {0.0, 30.0, 60.0, 85.0, 89.0, 89.9}) {
        const double t = deg * kRadPerDeg;
        const double lambda = 0.5 * (std::sqrt(1 + alpha * alpha * std::tan(t) * std::tan(t)) - 1);
        const double expected = fresnel_dielectric(std::cos(t), 1.5) / (1 + 2 * lambda);
        const AlbedoResult r = integrate_directional_albedo(g, t, 1e-4);
        std::printf("ggx alpha 1e-4 at %4.1f deg: %.6f, F*G2 %.6f (%ld evaluations)\n", deg, r.albedo.r,
                    expected, r.evaluations);
        EXPECT_NEAR(r.albedo.r, expected, 5e-4) << deg;
    }
}

TEST(DirectionalAlbedo, LayeredEnergyMatchesClosedForm) {
    // White pigment, no flakes: ρ(0) = ρ_coat(0) + (1 − F(0)) (1 − F_dr)/η², with F_dr the
    // hemispherical (cosine-weighted) Fresnel reflectance seen from outside: the light that leaves
    // the pigment escapes through the exit cone with (1 − F), the rest is lost (header).
    LayeredPaintParams p;
    p.coat_alpha = 0.02;
    p.coat_eta = 1.5;
    p.flake_weight = 0;
    p.base_color = {1, 1, 1};
    const double f_dr = simpson([](double t) { return fresnel_dielectric(std::cos(t), 1.5) * std::sin(2 * t); },
                                0, kPi / 2, 20000);
    const double coat = directional_albedo(GgxBrdf(GgxParams{p.coat_alpha, p.coat_eta, {1, 1, 1}}), 0.0, 1e-5).r;
    const double expected = coat + (1 - 0.04) * (1 - f_dr) / 2.25;
    const double got = directional_albedo(LayeredPaintBrdf(p), 0.0, 1e-5).r;
    std::printf("F_dr %.5f, coat albedo %.5f, layered white albedo %.5f (expected %.5f)\n", f_dr, coat, got, expected);
    EXPECT_NEAR(f_dr, 0.0918, 5e-4);  // the classic value for n = 1.5
    EXPECT_NEAR(got, expected, 5e-5);
}

void expect_energy_bounded(const AnalyticBrdf& b, const std::vector<double>& degs, double tol) {
    for (double deg : degs) {
        const AlbedoResult r = integrate_directional_albedo(b, deg * kRadPerDeg, tol);
        EXPECT_TRUE(r.converged) << b.to_string() << " at " << deg << ": " << r.to_string();
        EXPECT_LE(max_channel(r.albedo), 1 + tol) << b.to_string() << " at " << deg << ": " << r.to_string();
        EXPECT_TRUE(finite_non_negative(r.albedo));
    }
}

TEST(DirectionalAlbedo, PresetsBoundedFastSubset) {
    for (const auto& b : all_presets()) {
        expect_energy_bounded(*b, {0.0, 60.0, 89.9}, 1e-3);
        std::printf("%-18s albedo at 0/60/89.9 deg: %.4f %.4f %.4f (green)\n", b->name().c_str(),
                    directional_albedo(*b, 0.0).g, directional_albedo(*b, 60 * kRadPerDeg).g,
                    directional_albedo(*b, 89.9 * kRadPerDeg).g);
    }
}

// ~1.5 s in RelWithDebInfo (~3.5 s under ASan): cheap enough to stay in the unit label.
TEST(DirectionalAlbedo, EveryPresetAndGgxBoundedForAllSigma) {
    std::vector<double> degs;
    for (double d = 0; d <= 85; d += 5) degs.push_back(d);
    for (double d : {87.5, 89.0, 89.5, 89.9}) degs.push_back(d);
    for (const auto& b : all_presets()) expect_energy_bounded(*b, degs, 1e-3);
    for (const auto& b : ggx_family()) expect_energy_bounded(*b, degs, 1e-3);
}

// The header's claim that the layered model keeps ρ ≤ 1 for every valid parameter set, checked
// on random parameters biased to the extremes (white pigment, full flakes, α at both ends, η up to
// 3). About 4 s in RelWithDebInfo, 10 s under ASan.
TEST(DirectionalAlbedoSlow, RandomLayeredParamsBounded) {
    std::mt19937_64 rng(777);
    std::uniform_real_distribution<double> u(0, 1);
    auto pick = [&](double lo, double hi) {
        const double x = u(rng);
        return x < 0.2 ? lo : (x > 0.8 ? hi : lo + (hi - lo) * u(rng));
    };
    auto alpha = [&] { return std::exp(pick(std::log(1e-4), 0.0)); };
    auto colour = [&] { const double c = pick(0, 1); return Rgb{c, pick(0, 1), 1.0}; };
    const std::vector<double> degs = {0, 20, 40, 60, 75, 85, 89, 89.9};
    double worst = 0;
    std::string worst_case;
    for (int k = 0; k < 100; ++k) {
        LayeredPaintParams p;
        p.coat_alpha = alpha();
        p.coat_eta = pick(1.0, 3.0);
        p.flake_color = colour();
        p.flake_color_flop = colour();
        p.flake_travel_angle = pick(0.05, kPi / 2);
        p.flake_alpha = alpha();
        p.flake_weight = pick(0, 1);
        p.base_color = colour();
        const LayeredPaintBrdf b(p);
        for (double deg : degs) {
            const AlbedoResult r = integrate_directional_albedo(b, deg * kRadPerDeg, 1e-3);
            if (max_channel(r.albedo) > worst) {
                worst = max_channel(r.albedo);
                worst_case = b.to_string() + " at " + std::to_string(deg) + " deg";
            }
            EXPECT_TRUE(r.converged) << b.to_string() << " at " << deg << ": " << r.to_string();
            EXPECT_LE(max_channel(r.albedo), 1 + 1e-3) << b.to_string() << " at " << deg;
        }
    }
    std::printf("largest albedo over 100 random layered paints x 8 angles: %.7f, %s\n", worst,
                worst_case.c_str());
}

}  // namespace
}  // namespace brdfkit
