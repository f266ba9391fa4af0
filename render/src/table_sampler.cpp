// table_sampler.cpp — per-σ-slice cell distributions of a BRDF table (table_sampler.h).
#include <brdfkit/render/table_sampler.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/coords.h>

#include <algorithm>
#include <cmath>

namespace brdfkit {

namespace {
double one_minus_cos(double a) {
    const double s = std::sin(a / 2);
    return 2 * s * s;
}
int cell_of(const TableAxis& axis, double angle) {
    return std::clamp(int(axis.continuous_index(angle)), 0, axis.count - 2);
}
}  // namespace

Result<TableSampler> TableSampler::create(const BrdfTable& table) {
    const TableGrid& g = table.grid();
    if (std::abs(g.vartheta.max_rad - kPi) > 1e-9 || std::abs(g.phi.max_rad - kPi) > 1e-9)
        return unexpected(ErrorCode::InvalidArgument,
                          "table grid " + g.to_string() + ": importance sampling needs vartheta and phi axes ending at pi");
    TableSampler s;
    s.grid_ = g;
    s.cells_phi_ = g.phi.count - 1;
    for (int i = 0; i < g.vartheta.count; ++i) s.omc_.push_back(one_minus_cos(g.vartheta.node(i)));
    for (int j = 0; j < g.phi.count; ++j) s.phi_.push_back(g.phi.node(j));
    const int nb = table.band_count();
    const bool rgb = nb == 3;
    std::vector<float> f(static_cast<size_t>(nb));
    std::vector<double> w(size_t(g.vartheta.count - 1) * size_t(s.cells_phi_));
    constexpr int kQ = 4;  // quadrature points per cell and axis
    for (int k = 0; k < g.sigma.count; ++k) {
        const double sigma = g.sigma.node(k);
        for (int iv = 0; iv + 1 < g.vartheta.count; ++iv)
            for (int ip = 0; ip < s.cells_phi_; ++ip) {
                const double o0 = s.omc_[size_t(iv)], o1 = s.omc_[size_t(iv) + 1];
                const double p0 = s.phi_[size_t(ip)], p1 = s.phi_[size_t(ip) + 1];
                double acc = 0;
                for (int a = 0; a < kQ; ++a)
                    for (int b = 0; b < kQ; ++b) {
                        const double omc = o0 + (a + 0.5) / kQ * (o1 - o0);
                        const double vt = 2 * std::asin(std::min(1.0, std::sqrt(omc / 2)));
                        const SpecularCoordsd c{sigma, vt, p0 + (b + 0.5) / kQ * (p1 - p0)};
                        const double cos_o = cos_theta_o(c);
                        if (cos_o <= 0) continue;
                        table.eval(c, f);
                        double y = rgb ? rec709_luminance(f[0], f[1], f[2]) : 0.0;
                        if (!rgb) {
                            for (float v : f) y += v;
                            y /= nb;
                        }
                        acc += std::max(y, 0.0) * cos_o;
                    }
                const double omega = (p1 - p0) * (o1 - o0);
                w[size_t(iv) * size_t(s.cells_phi_) + size_t(ip)] = acc / (kQ * kQ) * omega;
            }
        s.slices_.emplace_back(w);
    }
    return s;
}

Vec3d TableSampler::sample(const Vec3d& known, double u_slice, double u_cell, double u1, double u2) const {
    const double sigma = std::atan2(std::hypot(known.x, known.y), known.z);
    const double fs = grid_.sigma.continuous_index(sigma);
    const int k0 = std::min(int(fs), grid_.sigma.count - 2);
    const double t = fs - k0;
    const int k = u_slice < t ? k0 + 1 : k0;
    const Distribution1D::Pick pick = slices_[size_t(k)].sample(u_cell);
    const int iv = pick.index / cells_phi_, ip = pick.index % cells_phi_;
    const double omc = omc_[size_t(iv)] + u1 * (omc_[size_t(iv) + 1] - omc_[size_t(iv)]);
    const double vt = 2 * std::asin(std::min(1.0, std::sqrt(omc / 2)));
    const bool negative = u2 >= 0.5;
    const double v = negative ? 2 * u2 - 1 : 2 * u2;
    double phi = phi_[size_t(ip)] + v * (phi_[size_t(ip) + 1] - phi_[size_t(ip)]);
    if (negative) phi = -phi;
    // The basis of coords.h about the mirror of `known`.
    double cpi, spi;
    incidence_azimuth(known, cpi, spi);
    const double cs = known.z, ss = std::hypot(known.x, known.y);
    const Vec3d r{-known.x, -known.y, known.z};
    const Vec3d t1{cs * cpi, cs * spi, ss};
    const Vec3d t2{-spi, cpi, 0};
    const double sin_vt = std::sin(vt), cos_vt = std::cos(vt);
    return normalize(r * cos_vt + (t1 * std::cos(phi) + t2 * std::sin(phi)) * sin_vt);
}

double TableSampler::slice_pdf(int k, int iv, int ip) const {
    const double omega = (phi_[size_t(ip) + 1] - phi_[size_t(ip)]) * (omc_[size_t(iv) + 1] - omc_[size_t(iv)]);
    return slices_[size_t(k)].probability(iv * cells_phi_ + ip) / (2 * omega);
}

double TableSampler::pdf(const Vec3d& known, const Vec3d& dir) const {
    const SpecularCoordsd c = to_specular(known, dir);
    const double fs = grid_.sigma.continuous_index(c.sigma);
    const int k0 = std::min(int(fs), grid_.sigma.count - 2);
    const double t = fs - k0;
    const int iv = cell_of(grid_.vartheta, c.vartheta);
    const int ip = cell_of(grid_.phi, std::abs(c.phi));
    double p = 0;
    if (t < 1) p += (1 - t) * slice_pdf(k0, iv, ip);
    if (t > 0) p += t * slice_pdf(k0 + 1, iv, ip);
    return p;
}

}  // namespace brdfkit
