// sky_classify.cpp — fits the 15 CIE standard general skies to an HDRI's sky luminance (see
// sky_classify.h for the method and its error measure).
#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/log.h>
#include <brdfkit/daylight/sky_classify.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <vector>

namespace brdfkit {
namespace {

constexpr Logger kLog("daylight");
constexpr int kMinCells = 30;

// One bin of the sky: solid-angle-weighted mean luminance, its solid angle, mean direction.
struct Cell {
    Vec3d dir;
    double weight = 0;  // sr
    double log_y = 0;   // ln of the mean luminance (image units)
};

Unexpected invalid(const std::string& what) { return unexpected(ErrorCode::InvalidArgument, "sky classification: " + what); }

// Bins the upper hemisphere above `min_elevation` into bands of `cell` radians in elevation,
// each cut into round(2π cos(mid) / cell) azimuth cells, leaving out pixels within `exclude`
// of `sun` (if given) and pixels whose luminance is not a positive finite number.
std::vector<Cell> bin_sky(const HdrImage& img, const std::optional<Vec3d>& sun, double exclude, double min_elevation,
                          double cell) {
    const int bands = std::max(1, int(std::ceil((kPi / 2 - min_elevation) / cell - 1e-9)));
    const double band_height = (kPi / 2 - min_elevation) / bands;
    std::vector<int> first(size_t(bands) + 1, 0), per_band(size_t(bands), 1);
    for (int b = 0; b < bands; ++b) {
        const double mid = min_elevation + (b + 0.5) * band_height;
        per_band[size_t(b)] = std::max(1, int(std::lround(2 * kPi * std::cos(mid) / cell)));
        first[size_t(b) + 1] = first[size_t(b)] + per_band[size_t(b)];
    }
    struct Acc {
        double wy = 0, w = 0;
        Vec3d wd{0, 0, 0};
    };
    std::vector<Acc> acc(size_t(first.back()));
    const double cos_exclude = std::cos(exclude);
    for (int y = 0; y < img.height; ++y) {
        const double v = (y + 0.5) / img.height;
        const double elevation = kPi / 2 - kPi * v;
        if (elevation < min_elevation) break;  // rows go downward from the zenith
        const int b = std::min(bands - 1, int((elevation - min_elevation) / band_height));
        const double omega = equirect_pixel_solid_angle(y, img.width, img.height);
        const int n = per_band[size_t(b)];
        for (int x = 0; x < img.width; ++x) {
            const Vec3d d = equirect_direction((x + 0.5) / img.width, v);
            if (sun && dot(d, *sun) > cos_exclude) continue;
            const double lum = rec709_luminance(img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2));
            if (!(lum > 0) || !std::isfinite(lum)) continue;
            double phi = std::atan2(d.y, d.x);
            if (phi < 0) phi += 2 * kPi;
            const int a = std::min(n - 1, int(phi / (2 * kPi) * n));
            Acc& c = acc[size_t(first[size_t(b)] + a)];
            c.wy += omega * lum;
            c.w += omega;
            c.wd += omega * d;
        }
    }
    std::vector<Cell> cells;
    for (const Acc& c : acc) {
        if (c.w <= 0) continue;
        cells.push_back({normalize(c.wd), c.w, std::log(c.wy / c.w)});
    }
    return cells;
}

// The fitting problem: cells, and per type the sun-independent part ln φ(Z).
class SkyFitter {
  public:
    SkyFitter(std::vector<Cell> cells, double trial_exclude) : cells_(std::move(cells)) {
        // No exclusion: a threshold above any cosine (cos 0 = 1 would still drop a cell exactly
        // on the trial sun).
        cos_trial_exclude_ = trial_exclude > 0 ? std::cos(trial_exclude) : 2.0;
        for (int t = 1; t <= kCieSkyTypes; ++t) {
            coeffs_[size_t(t - 1)] = cie_sky_coefficients(t).value();
            auto& g = log_gradation_[size_t(t - 1)];
            g.resize(cells_.size());
            for (size_t i = 0; i < cells_.size(); ++i) g[i] = std::log(cie_gradation(coeffs_[size_t(t - 1)], cells_[i].dir.z));
            // The distinct indicatrices (c, d, e) of the sun-dependent types.
            const CieSkyCoefficients& k = coeffs_[size_t(t - 1)];
            set_of_[size_t(t - 1)] = -1;
            if (sun_independent(k)) continue;
            for (size_t j = 0; j < sets_.size() && set_of_[size_t(t - 1)] < 0; ++j)
                if (sets_[j].c == k.c && sets_[j].d == k.d && sets_[j].e == k.e) set_of_[size_t(t - 1)] = int(j);
            if (set_of_[size_t(t - 1)] < 0) {
                set_of_[size_t(t - 1)] = int(sets_.size());
                sets_.push_back(k);
                set_exp_half_.push_back(std::exp(k.d * kPi / 2));
            }
        }
    }

    static bool sun_independent(const CieSkyCoefficients& k) { return k.c == 0 && k.e == 0; }
    const CieSkyCoefficients& coeffs(int type) const { return coeffs_[size_t(type - 1)]; }

    // Weighted rms of ln Y − ln model − ln k with the best ln k, for type `type` and sun `sun`
    // (nullopt: no exclusion, only for sun-independent types). `exclude_cells`: leave out the
    // cells near the trial sun (sun searched) or not (sun given: pixels were excluded already).
    // Returns {rms, ln k}.
    std::pair<double, double> score(int type, const std::optional<Vec3d>& sun, bool exclude_cells) const {
        const CieSkyCoefficients& k = coeffs(type);
        const auto& g = log_gradation_[size_t(type - 1)];
        const double exp_half = std::exp(k.d * kPi / 2);
        double sw = 0, swr = 0, swr2 = 0;
        for (size_t i = 0; i < cells_.size(); ++i) {
            const Cell& c = cells_[i];
            double lf = 0;
            if (sun) {
                const double cs = dot(c.dir, *sun);
                if (exclude_cells && cs > cos_trial_exclude_) continue;
                if (!sun_independent(k)) {
                    const Vec3d m = c.dir - *sun, p = c.dir + *sun;
                    const double chi = 2 * std::atan2(std::sqrt(dot(m, m)), std::sqrt(dot(p, p)));
                    lf = std::log(1 + k.c * (std::exp(k.d * chi) - exp_half) + k.e * cs * cs);
                }
            }
            const double r = c.log_y - g[i] - lf;
            sw += c.weight;
            swr += c.weight * r;
            swr2 += c.weight * r * r;
        }
        if (sw <= 0) return {std::numeric_limits<double>::infinity(), 0};
        const double mean = swr / sw;
        return {std::sqrt(std::max(0.0, swr2 / sw - mean * mean)), mean};
    }

    // score() for every sun-dependent type at once (the others get +inf): the angle to the sun
    // is computed once per cell and ln f once per distinct indicatrix (6 sets for 12 types).
    void score_all(const Vec3d& sun, std::array<double, kCieSkyTypes>& rms) const {
        constexpr int kMaxSets = kCieSkyTypes;
        std::array<double, kCieSkyTypes> sw{}, swr{}, swr2{};
        std::array<double, kMaxSets> lf{};
        for (size_t i = 0; i < cells_.size(); ++i) {
            const Cell& c = cells_[i];
            const double cs = dot(c.dir, sun);
            if (cs > cos_trial_exclude_) continue;
            const Vec3d m = c.dir - sun, p = c.dir + sun;
            const double chi = 2 * std::atan2(std::sqrt(dot(m, m)), std::sqrt(dot(p, p)));
            for (size_t k = 0; k < sets_.size(); ++k) {
                const CieSkyCoefficients& q = sets_[k];
                lf[k] = std::log(1 + q.c * (std::exp(q.d * chi) - set_exp_half_[k]) + q.e * cs * cs);
            }
            for (int t = 0; t < kCieSkyTypes; ++t) {
                if (set_of_[size_t(t)] < 0) continue;
                const double r = c.log_y - log_gradation_[size_t(t)][i] - lf[size_t(set_of_[size_t(t)])];
                sw[size_t(t)] += c.weight;
                swr[size_t(t)] += c.weight * r;
                swr2[size_t(t)] += c.weight * r * r;
            }
        }
        for (int t = 0; t < kCieSkyTypes; ++t) {
            const size_t ti = size_t(t);
            if (set_of_[ti] < 0 || sw[ti] <= 0) {
                rms[ti] = std::numeric_limits<double>::infinity();
                continue;
            }
            const double mean = swr[ti] / sw[ti];
            rms[ti] = std::sqrt(std::max(0.0, swr2[ti] / sw[ti] - mean * mean));
        }
    }

    size_t size() const { return cells_.size(); }
    double solid_angle() const {
        return std::accumulate(cells_.begin(), cells_.end(), 0.0, [](double s, const Cell& c) { return s + c.weight; });
    }

  private:
    std::vector<Cell> cells_;
    double cos_trial_exclude_ = 1;
    std::array<CieSkyCoefficients, kCieSkyTypes> coeffs_;
    std::array<std::vector<double>, kCieSkyTypes> log_gradation_;
    std::vector<CieSkyCoefficients> sets_;  // distinct indicatrices
    std::vector<double> set_exp_half_;      // exp(d pi / 2) of each
    std::array<int, kCieSkyTypes> set_of_{};  // index into sets_, −1 for sun-independent types
};

Vec3d sun_at(double elevation, double phi) {
    return {std::cos(elevation) * std::cos(phi), std::cos(elevation) * std::sin(phi), std::sin(elevation)};
}

// The arguments' domains (sky_classify.h); returns the given sun, if any, as a unit vector.
Result<std::optional<Vec3d>> check_inputs(const HdrImage& image, double nits_scale, std::optional<Vec3d> sun_dir,
                                          double exclude_deg, const SkyClassifyOptions& options) {
    if (auto v = image.validate(); !v) return invalid(v.error().message);
    if (image.width < 16 || image.height < 8) return invalid(str("image ", image.width, "x", image.height, " is smaller than 16x8"));
    if (!(nits_scale > 0 && std::isfinite(nits_scale)))
        return invalid(str("nits scale ", nits_scale, " must be positive (cd/m2 per image unit)"));
    if (!(exclude_deg >= 0 && exclude_deg <= 45)) return invalid(str("sun exclusion ", exclude_deg, " deg is not in [0, 45]"));
    if (!(options.min_elevation_deg >= 0 && options.min_elevation_deg <= 60))
        return invalid(str("minimum elevation ", options.min_elevation_deg, " deg is not in [0, 60]"));
    if (!(options.cell_deg >= 0.5 && options.cell_deg <= 15))
        return invalid(str("cell size ", options.cell_deg, " deg is not in [0.5, 15]"));
    if (!(options.search_grid_deg >= 1 && options.search_grid_deg <= 30))
        return invalid(str("search grid ", options.search_grid_deg, " deg is not in [1, 30]"));
    if (sun_dir) {
        const double len = length(*sun_dir);
        if (!(len > 0) || !std::isfinite(len)) return invalid("the sun direction is zero or not finite");
        sun_dir = *sun_dir / len;
        // A sun on the horizon may be found a fraction of a degree below it (its centroid, the
        // horizon row); the formulas are smooth there, so up to 1° below is accepted.
        if (sun_dir->z < -std::sin(1.0 * kRadPerDeg))
            return invalid(str("the given sun is ", -std::asin(sun_dir->z) / kRadPerDeg,
                               " deg below the horizon (at most 1 deg below is accepted)"));
    }
    return sun_dir;
}

// Per type: the fit's error, its sun (sun-dependent types only) and its ln k.
struct TypeScores {
    std::array<double, kCieSkyTypes> error{};
    std::array<std::optional<Vec3d>, kCieSkyTypes> sun_of{};
    std::array<double, kCieSkyTypes> log_k{};
};

// Every type against the given sun.
TypeScores score_with_given_sun(const SkyFitter& fitter, const Vec3d& sun) {
    TypeScores s;
    for (int t = 1; t <= kCieSkyTypes; ++t) {
        const bool indep = SkyFitter::sun_independent(fitter.coeffs(t));
        auto [e, lk] = fitter.score(t, sun, false);
        s.error[size_t(t - 1)] = e;
        s.log_k[size_t(t - 1)] = lk;
        if (!indep) s.sun_of[size_t(t - 1)] = sun;
    }
    return s;
}

// A trial sun and the error of one type under it.
struct TrialSun {
    double error = std::numeric_limits<double>::infinity();
    double elevation = 0, phi = 0;
};

// The coarse grid over the upper hemisphere (search_grid_deg apart, one point at the zenith),
// scored for every sun-dependent type at once: per type, the grid's best sun. The rows are
// scored in parallel, each into its own slot, and reduced in row order.
std::array<TrialSun, kCieSkyTypes> coarse_grid_best(const SkyFitter& coarse, const SkyClassifyOptions& options) {
    const double step = options.search_grid_deg * kRadPerDeg;
    const int n_el = int(std::lround(90.0 / options.search_grid_deg));
    const int n_az = int(std::lround(360.0 / options.search_grid_deg));
    std::vector<std::array<TrialSun, kCieSkyTypes>> grid(size_t(n_el) + 1);  // grid[el][type]
    tbb::parallel_for(tbb::blocked_range<int>(0, n_el + 1), [&](const tbb::blocked_range<int>& r) {
        for (int i = r.begin(); i != r.end(); ++i) {
            const double el = std::min(kPi / 2, i * step);
            const int azs = i == n_el ? 1 : n_az;
            std::array<double, kCieSkyTypes> e{};
            for (int j = 0; j < azs; ++j) {
                const double phi = j * 2 * kPi / n_az;
                coarse.score_all(sun_at(el, phi), e);
                for (size_t t = 0; t < size_t(kCieSkyTypes); ++t) {
                    TrialSun& b = grid[size_t(i)][t];
                    if (e[t] < b.error) b = {e[t], el, phi};
                }
            }
        }
    });
    std::array<TrialSun, kCieSkyTypes> best{};
    for (size_t t = 0; t < size_t(kCieSkyTypes); ++t)
        for (const auto& row : grid)
            if (row[t].error < best[t].error) best[t] = row[t];
    return best;
}

// Pattern search in (elevation, azimuth) from the grid's best sun `start` of type `type`, on
// the full cells; the azimuth step widened by 1/cos(el) so both move the sun by about `s`;
// halve the step when no neighbour improves, down to 0.05°.
TrialSun refine_sun(const SkyFitter& fitter, int type, TrialSun start, double step) {
    TrialSun best = start;
    // The grid's error is on the coarse cells; continue on the full ones.
    best.error = fitter.score(type, sun_at(best.elevation, best.phi), true).first;
    for (double s = step / 2; s >= 0.05 * kRadPerDeg;) {
        bool moved = false;
        const double s_az = s / std::max(std::cos(best.elevation), 0.05);
        for (int di = -1; di <= 1; ++di)
            for (int dj = -1; dj <= 1; ++dj) {
                if (di == 0 && dj == 0) continue;
                const double el = std::clamp(best.elevation + di * s, 0.0, kPi / 2);
                const double phi = best.phi + dj * s_az;
                const double e = fitter.score(type, sun_at(el, phi), true).first;
                if (e < best.error - 1e-12) {
                    best = {e, el, phi};
                    moved = true;
                }
            }
        if (!moved) s /= 2;
    }
    return best;
}

// Every type with its own sun: the coarse grid on `coarse`, then the pattern search on
// `fitter` (types in parallel); sun-independent types are scored once, without a sun.
TypeScores score_with_searched_sun(const SkyFitter& fitter, const SkyFitter& coarse, const SkyClassifyOptions& options) {
    TypeScores s;
    const std::array<TrialSun, kCieSkyTypes> grid_best = coarse_grid_best(coarse, options);
    const double step = options.search_grid_deg * kRadPerDeg;
    tbb::parallel_for(tbb::blocked_range<int>(1, kCieSkyTypes + 1), [&](const tbb::blocked_range<int>& r) {
        for (int t = r.begin(); t != r.end(); ++t) {
            const size_t ti = size_t(t - 1);
            if (SkyFitter::sun_independent(fitter.coeffs(t))) {
                auto [e, lk] = fitter.score(t, std::nullopt, false);
                s.error[ti] = e;
                s.log_k[ti] = lk;
                continue;
            }
            const TrialSun best = refine_sun(fitter, t, grid_best[ti], step);
            const Vec3d sun = sun_at(best.elevation, best.phi);
            auto [e, lk] = fitter.score(t, sun, true);
            s.error[ti] = e;
            s.log_k[ti] = lk;
            s.sun_of[ti] = sun;
        }
    });
    return s;
}

// The per-type fits of `out` from the scores, with each type's zenith luminance.
void set_fits(SkyClassification& out, const TypeScores& s, const SkyFitter& fitter, double nits_scale) {
    for (int t = 1; t <= kCieSkyTypes; ++t) {
        const size_t ti = size_t(t - 1);
        SkyTypeFit& f = out.fits[ti];
        f.type = t;
        f.rms_log_error = s.error[ti];
        f.sun_dir = s.sun_of[ti];
        // L = k f(chi) phi(Z)  =>  Lz = k f(Zs) phi(0); without a sun f is 1 (c = e = 0).
        const CieSkyCoefficients& k = fitter.coeffs(t);
        const double f_zs = f.sun_dir ? cie_indicatrix(k, angle_between(*f.sun_dir, Vec3d{0, 0, 1})) : 1.0;
        f.zenith_luminance = std::exp(s.log_k[ti]) * f_zs * cie_gradation(k, 1.0) * nits_scale;
    }
}

// The best and runner-up types by error (ties to the lower type), the best type's class and sun.
void rank_types(SkyClassification& out, const TypeScores& s, const std::optional<Vec3d>& given_sun) {
    std::array<int, kCieSkyTypes> order{};
    std::iota(order.begin(), order.end(), 1);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return s.error[size_t(a - 1)] < s.error[size_t(b - 1)]; });
    out.best_type = order[0];
    out.runner_up_type = order[1];
    out.best_error = s.error[size_t(order[0] - 1)];
    out.runner_up_error = s.error[size_t(order[1] - 1)];
    out.sky_class = cie_sky_class(out.best_type);
    out.sun_dir = out.fits[size_t(out.best_type - 1)].sun_dir;
    if (!out.sun_dir && given_sun) out.sun_dir = given_sun;
}

}  // namespace

std::string SkyClassification::to_string() const {
    char buf[256];
    std::snprintf(buf, sizeof buf, "CIE type %d (%s), error %.4f; runner-up type %d (%s), error %.4f; %d cells%s",
                  best_type, brdfkit::to_string(sky_class), best_error, runner_up_type,
                  runner_up_type ? brdfkit::to_string(cie_sky_class(runner_up_type)) : "-", runner_up_error,
                  cells_used, sun_searched ? ", sun searched" : ", sun given");
    return buf;
}

Result<SkyClassification> classify_sky(const HdrImage& image, double nits_scale, std::optional<Vec3d> sun_dir,
                                       double exclude_deg, const SkyClassifyOptions& options) {
    auto checked_sun = check_inputs(image, nits_scale, sun_dir, exclude_deg, options);
    if (!checked_sun) return checked_sun.error();
    sun_dir = *checked_sun;
    std::vector<Cell> cells = bin_sky(image, sun_dir, exclude_deg * kRadPerDeg, options.min_elevation_deg * kRadPerDeg,
                                      options.cell_deg * kRadPerDeg);
    if (int(cells.size()) < kMinCells)
        return unexpected(ErrorCode::Unsupported,
                          str("sky classification: only ", cells.size(), " sky cells of ", options.cell_deg,
                              " deg hold positive finite luminance (need ", kMinCells,
                              "); the image's upper hemisphere is mostly black, negative or NaN"));
    // With a trial sun the exclusion works on whole cells: at least a cell's size, so the
    // cell that holds the trial sun is always left out.
    const double trial_exclude = exclude_deg > 0 ? std::max(exclude_deg, options.cell_deg) : 0.0;
    const SkyFitter fitter(std::move(cells), trial_exclude * kRadPerDeg);

    SkyClassification out;
    out.sun_searched = !sun_dir;
    out.cells_used = int(fitter.size());
    out.solid_angle_used_sr = fitter.solid_angle();
    TypeScores scores;
    if (sun_dir) {
        scores = score_with_given_sun(fitter, *sun_dir);
    } else {
        // The coarse sun grid is scored on cells twice as large (4× fewer): it only has to land
        // in the right basin; the pattern search then works on the full cells.
        const double coarse_cell = std::min(2 * options.cell_deg, 15.0);
        const SkyFitter coarse(bin_sky(image, std::nullopt, 0.0, options.min_elevation_deg * kRadPerDeg,
                                       coarse_cell * kRadPerDeg),
                               (exclude_deg > 0 ? std::max(exclude_deg, coarse_cell) : 0.0) * kRadPerDeg);
        scores = score_with_searched_sun(fitter, coarse, options);
    }
    set_fits(out, scores, fitter, nits_scale);
    rank_types(out, scores, sun_dir);
    kLog.debug(out.to_string());
    return out;
}

}  // namespace brdfkit
