// table_metrics.cpp — albedo, reciprocity and colour of a BrdfTable (table_metrics.h).
#include <brdfkit/fitting/table_metrics.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/statistics.h>
#include <brdfkit/core/vec.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace brdfkit {

double table_directional_albedo(const BrdfTable& table, double sigma, int band, int subdivisions, bool cosine_weighted) {
    BRDFKIT_CHECK(band >= 0 && band < table.band_count());
    BRDFKIT_CHECK(subdivisions >= 1 && subdivisions <= 64);
    const TableGrid& g = table.grid();
    const int nu = (g.vartheta.count - 1) * subdivisions;
    const int np = (g.phi.count - 1) * subdivisions;
    const double du = 1.0 / nu, dphi = g.phi.max_rad / np;
    std::vector<float> buf(size_t(table.band_count()));
    double sum = 0;
    for (int i = 0; i < nu; ++i) {
        // ϑ = ϑmax·u² for the square warp, ϑmax·u for linear; the Jacobian dϑ/du accordingly.
        const double u = (i + 0.5) * du;
        const bool square = g.vartheta.warp == AxisWarp::Square;
        const double vartheta = g.vartheta.max_rad * (square ? u * u : u);
        const double dv_du = g.vartheta.max_rad * (square ? 2 * u : 1.0);
        const double sin_v = std::sin(vartheta);
        double row = 0;
        for (int k = 0; k < np; ++k) {
            const SpecularCoordsd c{sigma, vartheta, (k + 0.5) * dphi};
            const double cos_o = cos_theta_o(c);
            if (cos_o <= 0) continue;
            table.eval(c, std::span<float>(buf));
            row += double(buf[size_t(band)]) * (cosine_weighted ? cos_o : 1.0);
        }
        sum += row * sin_v * dv_du;
    }
    // φ ∈ [0, π] covers half the circle about r; isotropy gives the other half.
    return 2 * sum * du * dphi;
}

AlbedoMax table_max_albedo(const BrdfTable& table, int subdivisions) {
    AlbedoMax best;
    std::vector<double> sigmas_deg;
    for (int s = 0; s <= 85; s += 5) sigmas_deg.push_back(s);
    sigmas_deg.push_back(89);
    for (double sd : sigmas_deg)
        for (int b = 0; b < table.band_count(); ++b) {
            const double a = table_directional_albedo(table, sd * kRadPerDeg, b, subdivisions);
            if (a > best.albedo) best = {a, sd, b};
        }
    return best;
}

EnergyBound enforce_energy_bound(const TableGrid& g, const std::vector<TableBand>& bands, std::vector<float>& values,
                                 double max_albedo) {
    EnergyBound out;
    const int nb = int(bands.size());
    std::vector<double> sigmas;
    for (int s = 0; s <= 85; s += 5) sigmas.push_back(s * kRadPerDeg);
    sigmas.push_back(89 * kRadPerDeg);
    for (int i = 0; i < g.sigma.count; ++i) sigmas.push_back(std::min(g.sigma.node(i), kPi / 2));
    const int64_t slice = int64_t(g.vartheta.count) * g.phi.count;
    std::vector<bool> touched(size_t(g.sigma.count) * size_t(nb), false);
    for (int round = 0; round < 3; ++round) {
        auto t = BrdfTable::create(g, bands, values);
        if (!t) return out;  // values were valid before; a scaled-down copy stays valid
        std::vector<double> factor(size_t(g.sigma.count) * size_t(nb), 1.0);
        bool any = false;
        for (double sg : sigmas)
            for (int b = 0; b < nb; ++b) {
                const double a = table_directional_albedo(*t, sg, b, 4);
                if (!(a > max_albedo)) continue;
                const double ci = g.sigma.continuous_index(sg);
                const int i0 = int(std::floor(ci)), i1 = std::min(g.sigma.count - 1, i0 + 1);
                const double f = max_albedo / a * (1 - 1e-6);
                for (int i : {i0, i1}) {
                    double& fi = factor[size_t(i) * size_t(nb) + size_t(b)];
                    fi = std::min(fi, f);
                }
                any = true;
            }
        if (!any) break;
        for (int i = 0; i < g.sigma.count; ++i)
            for (int b = 0; b < nb; ++b) {
                const double f = factor[size_t(i) * size_t(nb) + size_t(b)];
                if (f >= 1) continue;
                for (int64_t n = int64_t(i) * slice; n < int64_t(i + 1) * slice; ++n)
                    values[size_t(n) * size_t(nb) + size_t(b)] = float(double(values[size_t(n) * size_t(nb) + size_t(b)]) * f);
                if (!touched[size_t(i) * size_t(nb) + size_t(b)]) ++out.slices;
                touched[size_t(i) * size_t(nb) + size_t(b)] = true;
                out.min_factor = std::min(out.min_factor, f);
                out.from_sigma_deg = std::min(out.from_sigma_deg, g.sigma.node(i) / kRadPerDeg);
            }
    }
    return out;
}


ReciprocityError table_reciprocity_error(const BrdfTable& table, int pairs, uint64_t seed) {
    const int nb = table.band_count();
    std::vector<double> floor(static_cast<size_t>(nb));
    for (int b = 0; b < nb; ++b) floor[size_t(b)] = std::max(1e-3 * table.stats(b).mean, 1e-12);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const double cos_max = std::cos(80 * kRadPerDeg);
    auto direction = [&] {
        const double z = cos_max + (1 - cos_max) * uni(rng);
        return spherical_direction(std::acos(z), 2 * kPi * uni(rng));
    };
    std::vector<float> a(static_cast<size_t>(nb)), r(static_cast<size_t>(nb));
    std::vector<double> err;
    err.reserve(size_t(pairs) * size_t(nb));
    for (int n = 0; n < pairs; ++n) {
        const Vec3d wi = direction(), wo = direction();
        table.eval(to_specular(wi, wo), std::span<float>(a));
        table.eval(to_specular(wo, wi), std::span<float>(r));
        for (int b = 0; b < nb; ++b) {
            const double m = std::max(0.5 * (double(a[size_t(b)]) + double(r[size_t(b)])), floor[size_t(b)]);
            err.push_back(std::abs(double(a[size_t(b)]) - double(r[size_t(b)])) / m);
        }
    }
    ReciprocityError out;
    if (err.empty()) return out;
    out.max = *std::max_element(err.begin(), err.end());
    out.median = upper_median(err);
    out.p95 = quantile(std::move(err), 0.95);
    return out;
}

Result<BandColor> BandColor::create(std::span<const TableBand> bands) {
    BandColor c;
    auto named = [&](const char* a, const char* b, const char* d) {
        return bands.size() == 3 && bands[0].name == a && bands[1].name == b && bands[2].name == d;
    };
    if (named("r", "g", "b")) {
        c.kind_ = Kind::Rgb;
        c.white_ = d65_white(Observer::Cie1931_2deg);
        return c;
    }
    if (named("x", "y", "z")) {
        c.kind_ = Kind::Xyz;
        c.white_ = d65_white(Observer::Cie1931_2deg);
        return c;
    }
    std::vector<double> wl;
    for (const TableBand& b : bands) {
        if (!(b.center_nm > 0))
            return unexpected(ErrorCode::Unsupported, "colour of bands: '" + b.name + "' is neither r,g,b, x,y,z nor a wavelength");
        wl.push_back(b.center_nm);
    }
    auto w = spectral_to_xyz_weights(wl, Observer::Cie1964_10deg);
    if (!w) return w.error();
    c.kind_ = Kind::Spectral;
    c.weights_ = std::move(*w);
    c.white_ = d65_white(Observer::Cie1964_10deg);
    return c;
}

Lab BandColor::lab(std::span<const double> f) const {
    Xyz xyz;
    if (kind_ == Kind::Spectral) {
        std::vector<double> v(f.begin(), f.end());
        for (double& x : v) x *= kPi;
        xyz = apply(weights_, v);
    } else if (kind_ == Kind::Rgb) {
        BRDFKIT_CHECK(f.size() == 3);
        xyz = linear_rec709_to_xyz({kPi * f[0], kPi * f[1], kPi * f[2]});
    } else {
        BRDFKIT_CHECK(f.size() == 3);
        xyz = {kPi * f[0], kPi * f[1], kPi * f[2]};
    }
    return xyz_to_lab(xyz, white_);
}

Lab BandColor::lab(std::span<const float> f) const {
    std::vector<double> v(f.begin(), f.end());
    return lab(std::span<const double>(v));
}

const char* BandColor::observer_note() const {
    switch (kind_) {
        case Kind::Spectral: return "D65, CIE 1964 10 deg observer";
        case Kind::Rgb: return "D65, Rec.709 RGB via its matrix (CIE 1931 2 deg; 10 deg needs spectral data)";
        case Kind::Xyz: return "D65, CIE 1931 2 deg (XYZ bands as given)";
    }
    return "";
}

std::vector<MultiAngleGeometry> multi_angle_geometries() {
    std::vector<MultiAngleGeometry> out;
    for (int as : {-15, 15, 25, 45, 75, 110})
        out.push_back({"45as" + std::to_string(as), aspecular_coords(45 * kRadPerDeg, as * kRadPerDeg)});
    return out;
}

}  // namespace brdfkit
