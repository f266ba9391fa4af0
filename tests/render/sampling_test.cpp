// Sampling tests in the manner of pbrt-v4's bsdfs_test.cpp: draw many samples, histogram them,
// compare with the expected counts from the pdf by Pearson's chi-square test (bins with an
// expected count below 5 pooled), and check that each pdf integrates to 1.
//
// Bins: the table sampler's and the environment's pdfs are piecewise constant on their cells
// (table cells in (ϑ, φ) about the mirror direction; environment pixels), so each cell is split
// into 2 × 2 (× 2 signs of φ) bins of known solid angle, uniform in solid angle within the
// cell. The expected count of a bin is N · pdf(bin centre) · Ω_bin: it comes from pdf() alone,
// and the split tests that samples are uniform within a cell as well as which cell they fall in.
// Significance: each test rejects at p < 1e-3 (fixed seeds; a correct sampler fails one run in
// a thousand — with the seeds fixed, never).
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/brdf_source.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/render/distribution.h>
#include <brdfkit/render/environment.h>
#include <brdfkit/render/material.h>
#include <brdfkit/render/rng.h>
#include <brdfkit/render/table_sampler.h>

#include "../../render/src/fast_atan2.h"  // internal: the environment lookup's atan2
#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace brdfkit {
namespace {

using internal::fast_atan2;
using internal::kFastAtan2MaxError;

constexpr double kSignificance = 1e-3;

// Regularised upper incomplete gamma Q(a, x) (Numerical Recipes: series below a + 1, Lentz's
// continued fraction above).
double gamma_q(double a, double x) {
    if (x <= 0) return 1;
    const double gln = std::lgamma(a);
    if (x < a + 1) {
        double ap = a, sum = 1 / a, del = sum;
        for (int n = 0; n < 100000; ++n) {
            ap += 1;
            del *= x / ap;
            sum += del;
            if (std::abs(del) < std::abs(sum) * 1e-15) break;
        }
        return 1 - sum * std::exp(-x + a * std::log(x) - gln);
    }
    double b = x + 1 - a, c = 1 / 1e-300, d = 1 / b, h = d;
    for (int i = 1; i < 100000; ++i) {
        const double an = -i * (i - a);
        b += 2;
        d = an * d + b;
        if (std::abs(d) < 1e-300) d = 1e-300;
        c = b + an / c;
        if (std::abs(c) < 1e-300) c = 1e-300;
        d = 1 / d;
        const double del = d * c;
        h *= del;
        if (std::abs(del - 1) < 1e-15) break;
    }
    return std::exp(-x + a * std::log(x) - gln) * h;
}

struct ChiSquare {
    double statistic = 0, p_value = 1;
    int dof = 0;
    double expected_total = 0;  // sum of expected frequencies / N: the pdf's integral over the bins
};

// Pools bins with expected < 5 (in increasing order of expectation) as pbrt does.
ChiSquare chi_square(const std::vector<double>& observed, const std::vector<double>& expected, double n) {
    std::vector<size_t> order(observed.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return expected[a] < expected[b]; });
    ChiSquare r;
    double pooled_o = 0, pooled_e = 0;
    int cells = 0;
    for (size_t i : order) {
        r.expected_total += expected[i];
        if (expected[i] == 0) {
            // A sample where the pdf says none can be is a failure by itself.
            if (observed[i] > 0) r.statistic = INFINITY;
            continue;
        }
        if (expected[i] < 5) {
            pooled_o += observed[i];
            pooled_e += expected[i];
            if (pooled_e >= 5) {
                r.statistic += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
                ++cells;
                pooled_o = pooled_e = 0;
            }
            continue;
        }
        r.statistic += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
        ++cells;
    }
    if (pooled_e > 0) {
        r.statistic += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
        ++cells;
    }
    r.expected_total /= n;
    r.dof = cells - 1;
    r.p_value = std::isinf(r.statistic) ? 0.0 : gamma_q(0.5 * r.dof, 0.5 * r.statistic);
    return r;
}

double one_minus_cos(double a) {
    const double s = std::sin(a / 2);
    return 2 * s * s;
}
double vartheta_of_omc(double omc) { return 2 * std::asin(std::min(1.0, std::sqrt(omc / 2))); }

// ---- the table sampler ---------------------------------------------------------------------

struct TableBins {
    const TableGrid& g;
    int cells_v() const { return g.vartheta.count - 1; }
    int cells_p() const { return g.phi.count - 1; }
    size_t count() const { return size_t(cells_v()) * size_t(cells_p()) * 8; }
    // Sub-bin of a direction given in (ϑ, φ) about the mirror of `known`.
    size_t bin(const SpecularCoordsd& c) const {
        const int iv = std::clamp(int(g.vartheta.continuous_index(c.vartheta)), 0, cells_v() - 1);
        const double ap = std::abs(c.phi);
        const int ip = std::clamp(int(g.phi.continuous_index(ap)), 0, cells_p() - 1);
        const double o0 = one_minus_cos(g.vartheta.node(iv)), o1 = one_minus_cos(g.vartheta.node(iv + 1));
        const int sv = one_minus_cos(c.vartheta) < 0.5 * (o0 + o1) ? 0 : 1;
        const int sp = ap < 0.5 * (g.phi.node(ip) + g.phi.node(ip + 1)) ? 0 : 1;
        const int sign = c.phi < 0 ? 1 : 0;
        return ((size_t(iv) * size_t(cells_p()) + size_t(ip)) * 2 + size_t(sv)) * 4 + size_t(sp) * 2 + size_t(sign);
    }
};

// Expected counts: pdf at each sub-bin centre × its solid angle.
std::vector<double> expected_table_counts(const TableSampler& s, const Vec3d& known, double n) {
    const TableGrid& g = s.grid();
    TableBins bins{g};
    std::vector<double> e(bins.count(), 0.0);
    double cpi, spi;
    incidence_azimuth(known, cpi, spi);
    const double sigma = std::atan2(std::hypot(known.x, known.y), known.z);
    for (int iv = 0; iv < bins.cells_v(); ++iv)
        for (int ip = 0; ip < bins.cells_p(); ++ip) {
            const double o0 = one_minus_cos(g.vartheta.node(iv)), o1 = one_minus_cos(g.vartheta.node(iv + 1));
            const double p0 = g.phi.node(ip), p1 = g.phi.node(ip + 1);
            for (int sv = 0; sv < 2; ++sv)
                for (int sp = 0; sp < 2; ++sp)
                    for (int sign = 0; sign < 2; ++sign) {
                        const double omc = o0 + (sv + 0.5) / 2 * (o1 - o0);
                        const double phi = (p0 + (sp + 0.5) / 2 * (p1 - p0)) * (sign ? -1 : 1);
                        const SpecularCoordsd c{sigma, vartheta_of_omc(omc), phi};
                        const DirectionPair<double> d = from_specular(c, std::atan2(spi, cpi));
                        const double omega = 0.25 * (o1 - o0) * (p1 - p0);
                        const SpecularCoordsd back{sigma, c.vartheta, phi};
                        e[bins.bin(back)] += n * s.pdf(known, d.wo) * omega;
                    }
        }
    return e;
}

void check_table_sampler(const BrdfTable& table, double theta_known, const std::string& label, int n_samples = 2000000) {
    auto sampler = TableSampler::create(table);
    ASSERT_TRUE(sampler) << sampler.error().to_string();
    const Vec3d known = spherical_direction(theta_known, 0.7);
    TableBins bins{sampler->grid()};
    std::vector<double> obs(bins.count(), 0.0);
    Pcg32 rng(12345, 678);
    const double sigma = std::atan2(std::hypot(known.x, known.y), known.z);
    for (int i = 0; i < n_samples; ++i) {
        const double a = rng.uniform(), b = rng.uniform(), c = rng.uniform(), d = rng.uniform();
        const Vec3d dir = sampler->sample(known, a, b, c, d);
        ASSERT_NEAR(length(dir), 1.0, 1e-12);
        SpecularCoordsd sc = to_specular(known, dir);
        sc.sigma = sigma;
        obs[bins.bin(sc)] += 1;
    }
    const std::vector<double> exp = expected_table_counts(*sampler, known, n_samples);
    const ChiSquare r = chi_square(obs, exp, n_samples);
    std::printf("[ table sampler %-28s theta %5.1f deg ] chi2 %.1f, dof %d, p %.3g, pdf integral %.6f\n", label.c_str(),
                theta_known * 180 / kPi, r.statistic, r.dof, r.p_value, r.expected_total);
    EXPECT_GT(r.p_value, kSignificance) << label;
    EXPECT_NEAR(r.expected_total, 1.0, 1e-3) << label;
}

BrdfTable tabulate(const AnalyticBrdf& brdf, const char* grid) {
    auto g = parse_table_grid(grid);
    auto t = tabulate_function([&](const Vec3d& wi, const Vec3d& wo) { return brdf.eval(wi, wo); }, *g);
    EXPECT_TRUE(t) << t.error().to_string();
    return std::move(*t);
}

TEST(TableSampler, ChiSquareAgainstItsPdfAtSeveralSigma) {
    const GgxBrdf glossy(GgxParams{0.2, 1.5, {1, 1, 1}});
    const BrdfTable t = tabulate(glossy, "balanced");
    // Normal incidence (σ = 0: φ meaningless), in between nodes, near and at grazing.
    for (double theta_deg : {0.0, 31.7, 63.0, 85.0, 90.0}) check_table_sampler(t, theta_deg * kPi / 180, "ggx a=0.2 balanced");
    auto paint = make_analytic_brdf("pearl-colorshift");
    ASSERT_TRUE(paint);
    const BrdfTable tp = tabulate(**paint, "fast");
    for (double theta_deg : {12.0, 45.0, 75.0}) check_table_sampler(tp, theta_deg * kPi / 180, "pearl-colorshift fast");
}

TEST(TableSampler, ChiSquareForANearDeltaLobe) {
    // α = 0.005: the lobe is ~0.3° wide, only the first few ϑ cells of the accurate grid.
    const GgxBrdf sharp(GgxParams{0.005, 1.5, {1, 1, 1}});
    const BrdfTable t = tabulate(sharp, "accurate");
    for (double theta_deg : {5.0, 45.0, 80.0}) check_table_sampler(t, theta_deg * kPi / 180, "ggx a=0.005 accurate", 1000000);
}

TEST(TableSampler, PdfIntegratesToOneOverTheSphere) {
    // Midpoint rule in (u, φ), ϑ = π u², with nodes aligned to the ϑ cells (the pdf is constant
    // per cell), independent of the sub-bin code above.
    auto paint = make_analytic_brdf("metallic-blue");
    ASSERT_TRUE(paint);
    const BrdfTable t = tabulate(**paint, "balanced");
    auto s = TableSampler::create(t);
    ASSERT_TRUE(s);
    const int nv = t.grid().vartheta.count - 1, sub = 16, nphi = 720;
    for (double theta_deg : {0.0, 20.0, 47.3, 89.0}) {
        const Vec3d known = spherical_direction(theta_deg * kPi / 180, -1.1);
        double cpi, spi;
        incidence_azimuth(known, cpi, spi);
        double integral = 0;
        for (int i = 0; i < nv * sub; ++i) {
            const double u = (i + 0.5) / (nv * sub);
            const double vt = kPi * u * u, dvt_du = 2 * kPi * u;
            for (int j = 0; j < nphi; ++j) {
                const double phi = -kPi + (j + 0.5) * 2 * kPi / nphi;
                // The direction at (ϑ, φ) about the mirror of `known` (σ = θ of known).
                const SpecularCoordsd c{std::atan2(std::hypot(known.x, known.y), known.z), vt, phi};
                const Vec3d dir = from_specular(c, std::atan2(spi, cpi)).wo;
                integral += s->pdf(known, dir) * std::sin(vt) * dvt_du * (1.0 / (nv * sub)) * (2 * kPi / nphi);
            }
        }
        std::printf("[ table sampler pdf integral, theta %.1f deg ] %.6f\n", theta_deg, integral);
        EXPECT_NEAR(integral, 1.0, 1e-3) << theta_deg;
    }
}

TEST(TableSampler, RejectsATableWithoutTheFullPhiRange) {
    TableGrid g = *parse_table_grid("fast");
    g.phi.max_rad = kPi / 2;
    auto t = BrdfTable::create(g, rgb_bands(), std::vector<float>(size_t(g.node_count()) * 3, 0.1f));
    ASSERT_TRUE(t);
    auto s = TableSampler::create(*t);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, ErrorCode::InvalidArgument);
}

// ---- analytic materials (GGX VNDF + cosine mixtures) --------------------------------------

// Histogram over (cos θ, φ) of the local hemisphere; expected counts by midpoint integration of
// pdf() with 8×8 sub-points per bin (the analytic pdfs are smooth).
void check_material_sampler(const Material& m, const Vec3d& wo, const std::string& label) {
    constexpr int kTheta = 48, kPhi = 96, kSub = 8;
    constexpr int kN = 1000000;
    std::vector<double> obs(kTheta * kPhi, 0.0), exp(kTheta * kPhi, 0.0);
    Pcg32 rng(99, 7);
    int below = 0;
    auto bin_of = [&](const Vec3d& w) {
        // Bins uniform in θ² mapped: t = (θ / (π/2))^(1/2) puts more bins near the normal.
        const double t = std::sqrt(std::clamp(spherical_theta(w) / (kPi / 2), 0.0, 1.0));
        const int it = std::min(int(t * kTheta), kTheta - 1);
        double phi = spherical_phi(w);
        if (phi < 0) phi += 2 * kPi;
        const int ip = std::min(int(phi / (2 * kPi) * kPhi), kPhi - 1);
        return size_t(it) * kPhi + size_t(ip);
    };
    for (int i = 0; i < kN; ++i) {
        auto s = m.sample(wo, rng);
        if (!s) {
            ++below;
            continue;
        }
        ASSERT_GT(s->wi.z, 0);
        ASSERT_NEAR(s->pdf, m.pdf(wo, s->wi), 1e-9 * s->pdf) << "sample() and pdf() disagree";
        obs[bin_of(s->wi)] += 1;
    }
    for (int it = 0; it < kTheta; ++it)
        for (int ip = 0; ip < kPhi; ++ip)
            for (int a = 0; a < kSub; ++a)
                for (int b = 0; b < kSub; ++b) {
                    const double t0 = double(it) / kTheta, t1 = double(it + 1) / kTheta;
                    const double t = t0 + (a + 0.5) / kSub * (t1 - t0);
                    const double theta = t * t * kPi / 2, dtheta = 2 * t * (t1 - t0) / kSub * kPi / 2;
                    const double phi = (ip + (b + 0.5) / kSub) * 2 * kPi / kPhi;
                    const Vec3d w = spherical_direction(theta, phi);
                    exp[size_t(it) * kPhi + size_t(ip)] += kN * m.pdf(wo, w) * std::sin(theta) * dtheta * (2 * kPi / kPhi / kSub);
                }
    // Mass below the horizon is not binned: compare the hemisphere's expected mass with the
    // fraction that was returned.
    const ChiSquare r = chi_square(obs, exp, kN);
    std::printf("[ material %-34s ] chi2 %.1f, dof %d, p %.3g, hemisphere mass %.5f (returned %.5f)\n", label.c_str(),
                r.statistic, r.dof, r.p_value, r.expected_total, 1 - double(below) / kN);
    EXPECT_GT(r.p_value, kSignificance) << label;
    EXPECT_NEAR(r.expected_total, 1 - double(below) / kN, 5 * std::sqrt(0.25 / kN) + 2e-3) << label;
}

TEST(MaterialSampling, ChiSquareForAnalyticMixtures) {
    for (double alpha : {0.05, 0.3, 0.9}) {
        auto m = make_analytic_material(std::make_shared<GgxBrdf>(GgxParams{alpha, 1.5, {1, 1, 1}}));
        check_material_sampler(*m, spherical_direction(0.6, 0.3), str("ggx alpha ", alpha));
        check_material_sampler(*m, spherical_direction(1.45, 2.0), str("ggx alpha ", alpha, " grazing"));
    }
    for (const char* preset : {"metallic-blue", "lambert-grey"}) {
        auto b = make_analytic_brdf(preset);
        ASSERT_TRUE(b);
        auto m = make_analytic_material(std::shared_ptr<const AnalyticBrdf>(std::move(*b)));
        check_material_sampler(*m, spherical_direction(0.8, -1.0), preset);
    }
}

TEST(MaterialSampling, TableMaterialChiSquareAndConsistency) {
    auto paint = make_analytic_brdf("metallic-silver");
    ASSERT_TRUE(paint);
    const BrdfTable t = tabulate(**paint, "balanced");
    auto source = open_brdf_source("analytic:metallic-silver");
    ASSERT_TRUE(source);
    auto m = make_table_material(std::shared_ptr<const BrdfSource>(std::move(*source)), t);
    ASSERT_TRUE(m) << m.error().to_string();
    check_material_sampler(**m, spherical_direction(0.7, 0.0), "table metallic-silver (with cosine)");
}

TEST(MaterialSampling, VndfPdfIntegratesToOneOverTheSphere) {
    for (double alpha : {1e-3, 0.02, 0.5}) {
        const Vec3d wo = spherical_direction(1.0, 0.0);
        // ωi = reflection of ωo about h: integrate over h instead (Jacobian 4 |ωo·h|), with a
        // θh grid warped toward 0 to resolve α = 1e-3.
        double integral = 0;
        const int nt = 4000, np = 400;
        for (int i = 0; i < nt; ++i) {
            const double u = (i + 0.5) / nt, th = kPi / 2 * u * u * u, dth = kPi / 2 * 3 * u * u / nt;
            for (int j = 0; j < np; ++j) {
                const double ph = (j + 0.5) * 2 * kPi / np;
                const Vec3d h = spherical_direction(th, ph);
                const double oh = dot(wo, h);
                if (oh <= 0) continue;
                const Vec3d wi = h * (2 * oh) - wo;
                integral += ggx_vndf_reflection_pdf(wo, wi, alpha) * 4 * oh * std::sin(th) * dth * (2 * kPi / np);
            }
        }
        std::printf("[ GGX VNDF pdf integral alpha %g ] %.6f\n", alpha, integral);
        EXPECT_NEAR(integral, 1.0, 1e-3) << alpha;
    }
}

// ---- the environment sampler ---------------------------------------------------------------

// A test sky: smooth gradient, a bright band and a 1e6× "sun" pixel.
HdrImage test_sky(int w, int h) {
    HdrImage img(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double v = (y + 0.5) / h, u = (x + 0.5) / w;
            const double base = 0.2 + 2 * std::exp(-std::pow((v - 0.3) / 0.1, 2)) * (1 + std::sin(6 * kPi * u));
            img.at(x, y, 0) = float(base);
            img.at(x, y, 1) = float(0.8 * base);
            img.at(x, y, 2) = float(0.5 + 0.3 * u);
        }
    // A "sun" pixel bright enough to take ~half the samples, not all: the chi-square test needs
    // the rest of the map sampled too (the 1e6 case is the renderer test's job).
    for (int c = 0; c < 3; ++c) img.at(w / 3, h / 4, c) = 1e3f;
    return img;
}

void check_environment(const Environment& env, int w, int h, double rotation, EnvSampling mode, const std::string& label) {
    const int n = 1000000;
    std::vector<double> obs(size_t(w) * size_t(h) * 4, 0.0), exp(obs.size(), 0.0);
    // Bins: each pixel (in the image's own frame) split 2×2 in (cos θ, u).
    auto bin_of = [&](const Vec3d& world) {
        const double c = std::cos(rotation), s = std::sin(rotation);
        const Vec3d d{c * world.x + s * world.y, -s * world.x + c * world.y, world.z};
        const auto [u, v] = equirect_uv(d);
        const int x = std::clamp(int(u * w), 0, w - 1), y = std::clamp(int(v * h), 0, h - 1);
        const double c0 = std::cos(kPi * y / h), c1 = std::cos(kPi * (y + 1) / h);
        const int sy = d.z > 0.5 * (c0 + c1) ? 0 : 1;
        const int sx = u * w - x < 0.5 ? 0 : 1;
        return (size_t(y) * size_t(w) + size_t(x)) * 4 + size_t(sy) * 2 + size_t(sx);
    };
    Pcg32 rng(4242, 1);
    for (int i = 0; i < n; ++i) {
        const double a = rng.uniform(), b = rng.uniform();
        auto s = env.sample(a, b, mode);
        ASSERT_TRUE(s);
        ASSERT_NEAR(s->pdf, env.pdf(s->direction, mode), 1e-9 * s->pdf);
        obs[bin_of(s->direction)] += 1;
    }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double c0 = std::cos(kPi * y / h), c1 = std::cos(kPi * (y + 1) / h);
            for (int sy = 0; sy < 2; ++sy)
                for (int sx = 0; sx < 2; ++sx) {
                    const double cz = c0 + (sy + 0.5) / 2 * (c1 - c0);
                    const double u = (x + (sx + 0.5) / 2) / w;
                    const double phi = kPi - 2 * kPi * u + rotation;
                    const double st = std::sqrt(1 - cz * cz);
                    const Vec3d dir{st * std::cos(phi), st * std::sin(phi), cz};
                    const double omega = 0.5 * (c0 - c1) * (kPi / w);
                    exp[bin_of(dir)] += n * env.pdf(dir, mode) * omega;
                }
        }
    const ChiSquare r = chi_square(obs, exp, n);
    std::printf("[ environment %-30s ] chi2 %.1f, dof %d, p %.3g, pdf integral %.6f\n", label.c_str(), r.statistic, r.dof,
                r.p_value, r.expected_total);
    EXPECT_GT(r.p_value, kSignificance) << label;
    EXPECT_NEAR(r.expected_total, 1.0, 1e-3) << label;
}

// The probability an alias table gives item j — its own bucket's threshold plus what every
// bucket aliasing to j passes on, each bucket 1/n — equals its weight's share, for weights
// over 300 decades, runs of zeros, a single item and all zeros (uniform).
TEST(AliasTable, EveryItemGetsItsWeightsShareAndZerosNothing) {
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<std::vector<double>> cases = {{1.0}, {0.0, 0.0, 0.0}, {0.0, 5.0, 0.0}, {1e-300, 1.0, 1e-200, 0.0}};
    std::vector<double> wide, sparse;
    for (int i = 0; i < 20000; ++i) {
        wide.push_back(std::pow(10.0, -250 + 300 * u(rng)));  // 1e-250 … 1e50
        sparse.push_back(u(rng) < 0.9 ? 0.0 : u(rng));
    }
    cases.push_back(wide);
    cases.push_back(sparse);
    for (const std::vector<double>& w : cases) {
        const size_t n = w.size();
        std::vector<double> threshold(n, -1);
        std::vector<uint32_t> alias(n, UINT32_MAX);
        const double total = build_alias_table(
            n, [&](size_t i) { return w[i]; }, [&](size_t i) -> double& { return threshold[i]; },
            [&](size_t i, uint32_t a) { alias[i] = a; });
        double sum = 0;
        for (double x : w) sum += x;
        EXPECT_EQ(total, sum);
        std::vector<double> implied(n, 0);  // n · P(item)
        for (size_t i = 0; i < n; ++i) {
            ASSERT_GE(threshold[i], 0) << i;
            ASSERT_LE(threshold[i], 1) << i;
            ASSERT_LT(alias[i], n) << i;
            implied[i] += threshold[i];
            implied[alias[i]] += 1 - threshold[i];
        }
        for (size_t i = 0; i < n; ++i) {
            const double expected = sum > 0 ? double(n) * (w[i] / sum) : 1.0;
            if (w[i] == 0 && sum > 0) {
                EXPECT_EQ(implied[i], 0) << "item " << i << " of weight 0, n " << n;
            } else {
                EXPECT_NEAR(implied[i], expected, 1e-9 * std::max(1.0, expected)) << "item " << i << ", n " << n;
            }
        }
        // Distribution1D is the same table.
        const Distribution1D d(w);
        for (size_t i = 0; i < n; ++i) {
            EXPECT_EQ(d.threshold(int(i)), threshold[i]);
            EXPECT_EQ(d.alias(int(i)), int(alias[i]));
        }
    }
}

TEST(EnvironmentSampling, ChiSquareAgainstItsPdf) {
    const HdrImage sky = test_sky(64, 32);
    for (double rot : {0.0, 1.0}) {
        auto env = Environment::from_image(sky, rot, 1.0);
        ASSERT_TRUE(env);
        check_environment(*env, 64, 32, rot, EnvSampling::Plain, str("synthetic plain rot ", rot));
        check_environment(*env, 64, 32, rot, EnvSampling::Compensated, str("synthetic compensated rot ", rot));
    }
}

TEST(EnvironmentSampling, RealHdriPdfIntegratesToOneAndMatchesEval) {
    auto img = read_hdr_image(test::shared_data("hdri/syferfontein_18d_clear_1k.hdr"));
    ASSERT_TRUE(img) << img.error().to_string();
    auto env = Environment::from_image(*img, 0.3, 1.0);
    ASSERT_TRUE(env);
    // Midpoint rule, 2×2 points per pixel in (cos θ, u) — exact for a pdf that is constant per
    // pixel, whatever the pdf's values are.
    for (EnvSampling mode : {EnvSampling::Plain, EnvSampling::Compensated}) {
        const int w = img->width, h = img->height;
        double integral = 0;
        for (int y = 0; y < h; ++y) {
            const double c0 = std::cos(kPi * y / h), c1 = std::cos(kPi * (y + 1) / h);
            for (int x = 0; x < w; ++x)
                for (int sy = 0; sy < 2; ++sy)
                    for (int sx = 0; sx < 2; ++sx) {
                        const double cz = c0 + (sy + 0.5) / 2 * (c1 - c0), st = std::sqrt(1 - cz * cz);
                        const double phi = kPi - 2 * kPi * (x + (sx + 0.5) / 2) / w + 0.3;
                        integral += env->pdf({st * std::cos(phi), st * std::sin(phi), cz}, mode) * 0.5 * (c0 - c1) * (kPi / w);
                    }
        }
        std::printf("[ syferfontein pdf integral, %s ] %.6f\n", mode == EnvSampling::Plain ? "plain" : "compensated", integral);
        EXPECT_NEAR(integral, 1.0, 1e-3);
    }
    // The plain pdf is proportional to luminance: pdf(ω) · ∫Y dω = Y(ω) wherever Y > 0.
    const Rgb mean = env->mean_radiance();
    const double total = 4 * kPi * (0.2126 * mean.r + 0.7152 * mean.g + 0.0722 * mean.b);
    Pcg32 rng(5, 5);
    for (int i = 0; i < 1000; ++i) {
        auto s = env->sample(rng.uniform(), rng.uniform(), EnvSampling::Plain);
        ASSERT_TRUE(s);
        const double y = 0.2126 * s->radiance.r + 0.7152 * s->radiance.g + 0.0722 * s->radiance.b;
        EXPECT_NEAR(s->pdf * total, y, 1e-6 * y + 1e-9);
    }
    // The brightest pixel is sampled far more often than its solid angle alone would give.
    const Vec3d sun_image = equirect_direction(614.5 / 1024, 203.5 / 512);
    const Vec3d sun_world{std::cos(0.3) * sun_image.x - std::sin(0.3) * sun_image.y,
                          std::sin(0.3) * sun_image.x + std::cos(0.3) * sun_image.y, sun_image.z};
    EXPECT_GT(env->pdf(sun_world, EnvSampling::Plain), 1e3);
}

TEST(EnvironmentSampling, FastAtan2IsWithinItsBoundEverywhere) {
    // Dense in angle over all four quadrants and at several magnitudes (the polynomial sees
    // only the ratio; the magnitudes check the reduction), plus the axes and signed zeros.
    double worst = 0;
    for (double scale : {1e-300, 1e-20, 1.0, 3.7, 1e20, 1e300})
        for (int i = 0; i <= 400000; ++i) {
            const double a = -kPi + 2 * kPi * i / 400000;
            const double y = scale * std::sin(a), x = scale * std::cos(a);
            worst = std::max(worst, std::abs(fast_atan2(y, x) - std::atan2(y, x)));
        }
    // Ratios near 0 and 1, where the reduction switches octant.
    for (double t = 1e-12; t < 1; t *= 1.01)
        for (double sx : {1.0, -1.0})
            for (double sy : {1.0, -1.0}) {
                worst = std::max(worst, std::abs(fast_atan2(sy * t, sx) - std::atan2(sy * t, sx)));
                worst = std::max(worst, std::abs(fast_atan2(sy, sx * t) - std::atan2(sy, sx * t)));
                worst = std::max(worst, std::abs(fast_atan2(sy * (1 - t), sx) - std::atan2(sy * (1 - t), sx)));
            }
    std::printf("[ fast_atan2 ] largest error %.3g rad (bound %.3g)\n", worst, kFastAtan2MaxError);
    EXPECT_LE(worst, 0.5 * kFastAtan2MaxError);
    EXPECT_GT(worst, 1e-10);  // the polynomial really is approximate: the test can see an error
    for (double x : {0.0, -0.0, 1.0, -1.0, 2.5, -2.5})
        for (double y : {0.0, -0.0, 1.0, -1.0, 2.5, -2.5}) {
            const double f = fast_atan2(y, x), e = std::atan2(y, x);
            EXPECT_NEAR(f, e, kFastAtan2MaxError) << y << ", " << x;
            EXPECT_EQ(std::signbit(f), std::signbit(e)) << y << ", " << x;
        }
    EXPECT_TRUE(std::isnan(fast_atan2(std::nan(""), 1.0)));
}

// The map's lookup (fast_atan2 with the exact fallback near pixel edges) picks exactly the
// pixel of the exact mapping u = (π − φ)/2π, v = θ/π — also for directions within 1e-12 to
// 1e-6 rad of a pixel edge, on both sides, where the polynomial alone would misplace some.
TEST(EnvironmentSampling, LookupPicksTheExactPixelAtPixelEdges) {
    const int w = 64, h = 32;
    HdrImage img(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) img.at(x, y, c) = float(1 + y * w + x);  // the pixel's own number
    auto env = Environment::from_image(img, 0, 1.0);
    ASSERT_TRUE(env);
    // The mapping as the environment evaluates it, operation for operation (a division by π
    // instead of the product with 1/π rounds differently exactly at an edge).
    auto exact_pixel = [&](const Vec3d& d) {
        const double rho = std::sqrt(d.x * d.x + d.y * d.y);
        const double v = std::atan2(rho, d.z) * (1 / kPi);
        double u = rho > 0 ? 0.5 - std::atan2(d.y, d.x) * (0.5 / kPi) : 0.5;
        if (u >= 1) u -= 1;
        return std::clamp(int(v * h), 0, h - 1) * w + std::clamp(int(u * w), 0, w - 1);
    };
    int checked = 0, mismatches = 0, near_edge_differs = 0;
    auto check = [&](double theta, double phi) {
        const Vec3d d{std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)};
        const int want = exact_pixel(d);
        const int got = int(env->eval(d).r) - 1;
        ++checked;
        if (got != want) ++mismatches;
        // Would the polynomial alone have chosen another pixel? (Shows the fallback is exercised.)
        const double rho = std::sqrt(d.x * d.x + d.y * d.y);
        double u = rho > 0 ? 0.5 - fast_atan2(d.y, d.x) * (0.5 / kPi) : 0.5;
        if (u >= 1) u -= 1;
        const int fast = std::clamp(int(fast_atan2(rho, d.z) * (1 / kPi) * h), 0, h - 1) * w + std::clamp(int(u * w), 0, w - 1);
        if (fast != want) ++near_edge_differs;
    };
    for (int k = 0; k <= w; ++k)
        for (double delta : {0.0, 1e-12, -1e-12, 1e-9, -1e-9, 5e-9, -5e-9, 1e-8, -1e-8, 1e-6, -1e-6})
            for (double theta : {0.3, 1.2, 2.9}) check(theta, kPi - 2 * kPi * k / w + delta);
    for (int k = 0; k <= h; ++k)
        for (double delta : {0.0, 1e-12, -1e-12, 1e-9, -1e-9, 5e-9, -5e-9, 1e-8, -1e-8, 1e-6, -1e-6})
            for (double phi : {0.1, 2.0, -2.5}) check(kPi * k / h + delta, phi);
    Pcg32 rng(11, 3);
    for (int i = 0; i < 20000; ++i) check(std::acos(1 - 2 * rng.uniform()), 2 * kPi * rng.uniform());
    std::printf("[ environment lookup ] %d directions, %d differ from the exact mapping; the polynomial alone "
                "would differ at %d\n", checked, mismatches, near_edge_differs);
    EXPECT_EQ(mismatches, 0);
    EXPECT_GT(near_edge_differs, 0);
}

TEST(EnvironmentSampling, DirectionalDiscIsUniformOverItsSolidAngle) {
    const double r = 0.265 * kPi / 180;
    DirectionalLight sun(direction_from_elevation_azimuth(0.4, 1.0), {1000, 1000, 1000}, r);
    EXPECT_NEAR(sun.solid_angle(), 6.72e-5, 0.01e-5);  // docs/design.md#numbers
    Pcg32 rng(1, 2);
    for (int i = 0; i < 10000; ++i) {
        const LightSample s = sun.sample(rng.uniform(), rng.uniform());
        EXPECT_LE(angle_between(s.direction, sun.direction()), r * (1 + 1e-9));
        EXPECT_DOUBLE_EQ(sun.pdf(s.direction), s.pdf);
    }
    // Radiance × solid angle × mean cosine over the disc = irradiance on the perpendicular plane.
    double e = 0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
        const LightSample s = sun.sample(rng.uniform(), rng.uniform());
        e += s.radiance.r * dot(s.direction, sun.direction()) / s.pdf;
    }
    EXPECT_NEAR(e / n, 1000, 1e-6 * 1000);
    EXPECT_EQ(sun.pdf(direction_from_elevation_azimuth(0.4, 1.1)), 0);
}

// --- PathSampler (rng.h): stratification across samples, independence within a sample -------

TEST(PathSampler, EverySlotIsA02NetOverThePowerOfTwoPrefixes) {
    // For m = 8 and 10, the first 2^m samples of a pixel put exactly one point of a 2D slot in
    // every cell of each 2^a × 2^(m−a) grid (a (0, m, 2)-net), in every slot — also when the
    // slot follows a 1D slot — and a 1D slot puts exactly one point in each of 2^m intervals.
    for (int m : {8, 10}) {
        const int n = 1 << m;
        for (uint64_t pixel : {0ull, 12345ull}) {
            std::vector<std::array<double, 5>> pts(static_cast<size_t>(n));
            for (int s = 0; s < n; ++s) {
                PathSampler ps(7, pixel, uint64_t(s));
                auto& p = pts[size_t(s)];
                ps.next_2d(p[0], p[1]);
                p[2] = ps.next_1d();
                ps.next_2d(p[3], p[4]);
            }
            for (int a = 0; a <= m; ++a) {
                const int nx = 1 << a, ny = 1 << (m - a);
                for (int pair : {0, 3}) {
                    std::vector<int> count(size_t(n), 0);
                    for (const auto& p : pts) ++count[size_t(int(p[size_t(pair)] * nx) * ny + int(p[size_t(pair) + 1] * ny))];
                    EXPECT_EQ(*std::min_element(count.begin(), count.end()), 1) << "m " << m << " a " << a << " slot " << pair;
                    EXPECT_EQ(*std::max_element(count.begin(), count.end()), 1) << "m " << m << " a " << a << " slot " << pair;
                }
            }
            std::vector<int> count(size_t(n), 0);
            for (const auto& p : pts) ++count[size_t(p[2] * n)];
            EXPECT_EQ(*std::max_element(count.begin(), count.end()), 1) << "1D slot, m " << m;
        }
    }
}

TEST(PathSampler, OneSampleIsIidUniformAcrossPixelsAndSlots) {
    // For a fixed sample index, over many pixels: each of the first 20 slots (past
    // kSobolSlots, too) is uniform (chi-square over 64 bins), slots are uncorrelated with each
    // other and with the second coordinate of their pair, and the low bits below Sobol's 32
    // are filled (the values resolve probabilities far below 2^-32).
    const int pixels = 65536, bins = 64, slots = 20;
    for (uint64_t sample : {0ull, 5ull, 1000ull}) {
        std::vector<std::vector<double>> v(slots, std::vector<double>(size_t(pixels)));
        int fine = 0;
        for (int p = 0; p < pixels; ++p) {
            PathSampler ps(3, uint64_t(p), sample);
            for (int k = 0; k < slots; k += 2) ps.next_2d(v[size_t(k)][size_t(p)], v[size_t(k) + 1][size_t(p)]);
            const double x = v[0][size_t(p)] * 0x1.0p32;
            fine += x != std::floor(x);
        }
        EXPECT_GT(fine, pixels * 0.99) << "low bits must be random";
        for (int k = 0; k < slots; ++k) {
            std::vector<double> obs(size_t(bins), 0.0), exp(size_t(bins), double(pixels) / bins);
            for (double x : v[size_t(k)]) {
                ASSERT_GE(x, 0.0);
                ASSERT_LT(x, 1.0);
                obs[size_t(x * bins)] += 1;
            }
            const ChiSquare r = chi_square(obs, exp, pixels);
            EXPECT_GT(r.p_value, kSignificance) << "slot dimension " << k << " sample " << sample;
        }
        // |correlation| of independent uniforms is ~N(0, 1/N): 5 / sqrt(N) is a 5-sigma bound.
        for (int k = 0; k + 1 < slots; ++k) {
            double sxy = 0;
            for (int p = 0; p < pixels; ++p) sxy += (v[size_t(k)][size_t(p)] - 0.5) * (v[size_t(k) + 1][size_t(p)] - 0.5);
            const double corr = sxy / pixels * 12;
            EXPECT_LT(std::abs(corr), 5 / std::sqrt(double(pixels))) << "dimensions " << k << ", " << k + 1;
        }
    }
}

TEST(PathSampler, ADiscontinuousIntegrandIsNoNoisierThanWithIndependentSamples) {
    // An alias table's pick is a discontinuous function of u1 at the scale of its buckets:
    // f(u1, u2) = a pseudo-random value per bucket of 1/8192 (and u2 within it). Scrambled nets
    // must not be worse than independent samples here (Owen 1997: at most a small constant;
    // in practice about 1). Without the coordinates' own scrambles — the index shuffle alone —
    // all samples of a pixel share the offset within their strata and this ratio was ~6.
    auto f = [](double u1, double u2) {
        const uint64_t bucket = uint64_t(u1 * 8192);
        const double v = double(splitmix64(bucket) >> 11) * 0x1.0p-53;
        return v < 0.2 ? 10 * u2 : v;
    };
    const int pixels = 4000, spp = 64;
    double var[2] = {0, 0};
    for (bool stratified : {false, true})
        for (int slot_before : {0, 1}) {
            double sum = 0, sum2 = 0;
            for (int p = 0; p < pixels; ++p) {
                double m = 0;
                for (int s = 0; s < spp; ++s) {
                    PathSampler ps(5, uint64_t(p), uint64_t(s), stratified);
                    double a, b;
                    if (slot_before) ps.next_2d(a, b);
                    ps.next_2d(a, b);
                    m += f(a, b);
                }
                m /= spp;
                sum += m;
                sum2 += m * m;
            }
            const double mean = sum / pixels;
            var[stratified] = sum2 / pixels - mean * mean;
            if (stratified) {
                std::printf("[ path sampler, bucketed integrand, slot %d ] variance ratio stratified / independent %.3f\n",
                            slot_before, var[1] / var[0]);
                EXPECT_LT(var[1] / var[0], 1.25) << "slot " << slot_before;
            }
        }
    // The 1D slot: within the 64 strata of 64 samples the offsets differ (uniform: sd 0.29).
    for (uint64_t pixel : {1ull, 99ull}) {
        double s1 = 0, s2 = 0;
        for (int s = 0; s < 64; ++s) {
            PathSampler ps(5, pixel, uint64_t(s));
            const double x = ps.next_1d() * 64, frac = x - std::floor(x);
            s1 += frac;
            s2 += frac * frac;
        }
        EXPECT_GT(std::sqrt(s2 / 64 - (s1 / 64) * (s1 / 64)), 0.2) << "pixel " << pixel;
    }
}

TEST(PathSampler, SobolDimensionOneTablesMatchTheBitLoop) {
    Pcg32 rng(17, 3);
    for (int i = 0; i < 100000; ++i) {
        const uint32_t x = rng.next_u32();
        ASSERT_EQ(sobol_dimension1_fast(x), sobol_dimension1(x)) << x;
    }
    // The first points of dimension 1: 0, 1/2, 3/4, 1/4 (Joe & Kuo's second dimension).
    EXPECT_EQ(sobol_dimension1(1), 0x80000000u);
    EXPECT_EQ(sobol_dimension1(2), 0xc0000000u);
    EXPECT_EQ(sobol_dimension1(3), 0x40000000u);
}

TEST(PathSampler, UnstratifiedIsThePcgStreamAndEverythingDependsOnlyOnItsInputs) {
    PathSampler a(9, 77, 3, false);
    Pcg32 r = Pcg32::for_sample(9, 77, 3);
    for (int i = 0; i < 10; ++i) EXPECT_EQ(a.next_1d(), r.uniform());
    double x, y;
    a.next_2d(x, y);
    EXPECT_EQ(x, r.uniform());
    EXPECT_EQ(y, r.uniform());
    PathSampler b(9, 77, 3), c(9, 77, 3), d(9, 78, 3), e(10, 77, 3);
    const double vb = b.next_1d(), vc = c.next_1d();
    EXPECT_EQ(vb, vc);
    EXPECT_NE(vb, d.next_1d());
    EXPECT_NE(vb, e.next_1d());
}

TEST(PathSampler, StratifiedEstimatesAreUnbiasedAndLessNoisy) {
    // The irradiance-like integral I = ∫∫ f(u1, u2) of a smooth function with a kink (the
    // cosine-weighted visibility of a half-plane occluder): per "pixel" 64 samples; over 4000
    // pixels the stratified means average to I (unbiased) and their spread is far below the
    // independent one (the reason the tracer uses them).
    auto f = [](double u1, double u2) {
        const double r = std::sqrt(u1), phi = 2 * kPi * u2;
        return r * std::cos(phi) > 0.3 ? 0.0 : 1.0 + r * std::sin(phi);
    };
    // Exact: the disc area outside the chord x > 0.3 (the sin term integrates to 0 by symmetry),
    // over π: the cosine-sampled measure.
    const double c = 0.3, exact = 1 - (std::acos(c) - c * std::sqrt(1 - c * c)) / kPi;
    const int pixels = 4000, spp = 64;
    double sd_of[2] = {0, 0};
    for (bool stratified : {true, false}) {
        double sum = 0, sum2 = 0;
        for (int p = 0; p < pixels; ++p) {
            double m = 0;
            for (int s = 0; s < spp; ++s) {
                PathSampler ps(1, uint64_t(p), uint64_t(s), stratified);
                (void)ps.next_1d();  // a slot before, as the tracer's camera jitter
                double u1, u2;
                ps.next_2d(u1, u2);
                m += f(u1, u2);
            }
            m /= spp;
            sum += m;
            sum2 += m * m;
        }
        const double mean = sum / pixels, sd = std::sqrt(std::max(0.0, sum2 / pixels - mean * mean));
        std::printf("[ path sampler %-12s ] mean %.5f (exact %.5f), per-pixel sd %.5f\n",
                    stratified ? "stratified" : "independent", mean, exact, sd);
        EXPECT_NEAR(mean, exact, 4.5 * sd / std::sqrt(double(pixels)));
        sd_of[stratified] = sd;
    }
    // A kinked 2D integrand converges as ~spp^-0.75 with scrambled nets: at 64 spp the
    // standard deviation is about a third of the independent one.
    EXPECT_LT(sd_of[1], 0.5 * sd_of[0]) << "stratification must cut the noise";
}

}  // namespace
}  // namespace brdfkit
