// synthetic_samples.cpp — noisy samples of an analytic BRDF (synthetic_samples.h).
#include <brdfkit/fitting/synthetic_samples.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/vec.h>

#include <cmath>
#include <random>
#include <sstream>

namespace brdfkit {
namespace {

constexpr int64_t kMaxSyntheticSamples = 10'000'000;

Result<void> check_options(const SyntheticSampleOptions& o) {
    auto bad = [](const std::string& what) { return unexpected(ErrorCode::InvalidArgument, "synthetic samples: " + what); };
    if (!(o.max_sigma_deg > 0 && o.max_sigma_deg <= 90)) return bad("max_sigma_deg must be in (0, 90]");
    if (!(o.max_theta_o_deg > 0 && o.max_theta_o_deg <= 90)) return bad("max_theta_o_deg must be in (0, 90]");
    if (!(o.noise.relative >= 0 && std::isfinite(o.noise.relative))) return bad("noise.relative must be finite and >= 0");
    if (!(o.noise.floor_per_sr >= 0 && std::isfinite(o.noise.floor_per_sr))) return bad("noise.floor_per_sr must be finite and >= 0");
    if (!(o.outlier_fraction >= 0 && o.outlier_fraction < 1)) return bad("outlier_fraction must be in [0, 1)");
    if (!(o.outlier_factor >= 1 && std::isfinite(o.outlier_factor))) return bad("outlier_factor must be finite and >= 1");
    if (o.layout == SampleLayout::Random) {
        if (o.count < 1) return bad("count must be >= 1");
        if (o.count > kMaxSyntheticSamples)
            return unexpected(ErrorCode::LimitExceeded, "synthetic samples: count " + std::to_string(o.count) +
                                                            " is above the cap of 10^7");
    } else {
        for (int n : {o.n_sigma, o.n_vartheta, o.n_phi})
            if (n < 1 || n > 1024) return bad("uniform lattice sizes must be in 1..1024");
    }
    return {};
}

// One sample at `c` (φ signed) if both directions are inside the requested cone.
bool make_sample(const AnalyticBrdf& truth, const SpecularCoordsd& c, const SyntheticSampleOptions& o,
                 std::mt19937_64& rng, Sample& s) {
    const DirectionPair<double> d = from_specular(c);
    const double theta_o = spherical_theta(d.wo);
    if (!(theta_o <= o.max_theta_o_deg * kRadPerDeg) || d.wo.z <= 0) return false;
    s.theta_i_deg = spherical_theta(d.wi) / kRadPerDeg;
    s.phi_i_deg = spherical_phi(d.wi) / kRadPerDeg;
    s.theta_o_deg = theta_o / kRadPerDeg;
    s.phi_o_deg = spherical_phi(d.wo) / kRadPerDeg;
    fill_specular_coords(s);
    const Rgb f = truth.eval(d.wi, d.wo);
    std::normal_distribution<double> normal(0.0, 1.0);
    s.f.resize(3);
    s.u.resize(3);
    const double v[3] = {f.r, f.g, f.b};
    for (int b = 0; b < 3; ++b) {
        const double u = o.noise.uncertainty(v[b]);
        s.u[size_t(b)] = u;
        s.f[size_t(b)] = v[b] + u * normal(rng);
    }
    return true;
}

}  // namespace

double NoiseModel::uncertainty(double f) const { return std::hypot(relative * f, floor_per_sr); }

std::string NoiseModel::to_string() const {
    std::ostringstream os;
    os << "NoiseModel{relative " << relative << ", floor " << floor_per_sr << " 1/sr}";
    return os.str();
}

Result<SampleSet> synthesize_samples(const AnalyticBrdf& truth, const SyntheticSampleOptions& o) {
    BRDFKIT_TRY(check_options(o));
    std::mt19937_64 rng(o.seed);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    SampleSet set;
    set.bands = {Band{"r", 0}, Band{"g", 0}, Band{"b", 0}};
    const double max_sigma = o.max_sigma_deg * kRadPerDeg;
    auto phi_of = [&](double phi) { return o.in_plane_only ? (std::cos(phi) >= 0 ? 0.0 : kPi) : phi; };
    Sample s;
    if (o.layout == SampleLayout::Uniform) {
        for (int i = 0; i < o.n_sigma; ++i)
            for (int j = 0; j < o.n_vartheta; ++j)
                for (int k = 0; k < o.n_phi; ++k) {
                    const double u = (j + 0.5) / o.n_vartheta;
                    const SpecularCoordsd c{max_sigma * (i + 0.5) / o.n_sigma, kPi * u * u,
                                            phi_of(kPi * (k + 0.5) / o.n_phi)};
                    if (make_sample(truth, c, o, rng, s)) set.samples.push_back(s);
                }
    } else {
        // Rejection of geometries beyond the θo cone; the cone holds a fixed share of the
        // (σ, √ϑ, φ) box, so a bound of 1000 tries per kept sample only trips on a bug.
        const int64_t max_tries = int64_t(o.count) * 1000;
        for (int64_t tries = 0; int64_t(set.samples.size()) < o.count && tries < max_tries; ++tries) {
            const double u = uniform(rng);
            const SpecularCoordsd c{max_sigma * uniform(rng), kPi * u * u, phi_of(kPi * (2 * uniform(rng) - 1))};
            if (make_sample(truth, c, o, rng, s)) set.samples.push_back(s);
        }
    }
    nlohmann::json outliers = nlohmann::json::array();
    for (size_t n = 0; n < set.samples.size(); ++n) {
        Sample& smp = set.samples[n];
        smp.index = int64_t(n);
        if (o.outlier_fraction > 0 && uniform(rng) < o.outlier_fraction) {
            const double factor = uniform(rng) < 0.5 ? o.outlier_factor : 1 / o.outlier_factor;
            for (double& f : smp.f) f *= factor;
            outliers.push_back(n);
        }
    }
    set.metadata = {{"source", "synthetic"},
                    {"material", truth.name()},
                    {"synthetic",
                     {{"brdf", truth.to_string()},
                      {"noise", {{"relative", o.noise.relative}, {"floor_per_sr", o.noise.floor_per_sr}}},
                      {"layout", o.layout == SampleLayout::Uniform ? "uniform" : "random"},
                      {"max_sigma_deg", o.max_sigma_deg},
                      {"max_theta_o_deg", o.max_theta_o_deg},
                      {"in_plane_only", o.in_plane_only},
                      {"seed", o.seed},
                      {"outlier_fraction", o.outlier_fraction},
                      {"outlier_factor", o.outlier_factor},
                      {"outliers", outliers}}}};
    return set;
}

}  // namespace brdfkit
