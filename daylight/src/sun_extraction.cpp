// sun_extraction.cpp — the three-coefficient bright-source extraction of sun_extraction.h.
#include <brdfkit/daylight/sun_extraction.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/file_io.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <optional>

namespace brdfkit {

namespace {

const Logger kLog("daylight");

double luminance_at(const HdrImage& img, int x, int y) {
    return rec709_luminance(img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2));
}

// Per-row and per-column trigonometry of the pixel centres, so directions cost no sin/cos.
struct Geometry {
    int w = 0, h = 0;
    std::vector<double> sin_t, cos_t, d_omega, elevation_deg;
    std::vector<double> cos_p, sin_p;

    explicit Geometry(int width, int height) : w(width), h(height) {
        sin_t.resize(size_t(h));
        cos_t.resize(size_t(h));
        d_omega.resize(size_t(h));
        elevation_deg.resize(size_t(h));
        for (int y = 0; y < h; ++y) {
            const double theta = kPi * (y + 0.5) / h;
            sin_t[size_t(y)] = std::sin(theta);
            cos_t[size_t(y)] = std::cos(theta);
            d_omega[size_t(y)] = equirect_pixel_solid_angle(y, w, h);
            elevation_deg[size_t(y)] = 90.0 - 180.0 * (y + 0.5) / h;
        }
        cos_p.resize(size_t(w));
        sin_p.resize(size_t(w));
        for (int x = 0; x < w; ++x) {
            const double phi = kPi - 2.0 * kPi * (x + 0.5) / w;
            cos_p[size_t(x)] = std::cos(phi);
            sin_p[size_t(x)] = std::sin(phi);
        }
        init_reach();
    }
    Vec3d dir(int x, int y) const {
        const double s = sin_t[size_t(y)];
        return {s * cos_p[size_t(x)], s * sin_p[size_t(x)], cos_t[size_t(y)]};
    }
    // Segment of an upper-hemisphere pixel, -1 below the horizon.
    int segment(int x, int y) const {
        const double e = elevation_deg[size_t(y)];
        if (!(e > 0)) return -1;
        const int col = std::min(kSegmentsAzimuth - 1, int(kSegmentsAzimuth * (x + 0.5) / w));
        const int row = e >= 45.0 ? 1 : 0;
        return row * kSegmentsAzimuth + col;
    }
    // Neighbours of (x, y): the 8-neighbourhood, widened in azimuth toward the poles so that a
    // neighbour is about one row height (π/H) away in angle whatever the row — near the zenith
    // a pixel is far narrower than it is tall, and a sun there covers whole stretches of a row
    // (8-neighbours alone would split it on a one-pixel gap a few thousandths of a degree wide).
    // Wraps in x and across the poles (the row beyond row 0 is row 0 half a turn of azimuth
    // away). `out` is cleared first.
    void neighbours(int x, int y, std::vector<int64_t>& out) const {
        out.clear();
        const int64_t self = int64_t(y) * w + x;
        bool may_repeat = false;  // windows can overlap only when a reach spans a quarter turn
        for (int dy = -1; dy <= 1; ++dy) {
            int ny = y + dy, shift = 0;
            if (ny < 0 || ny >= h) {
                ny = ny < 0 ? 0 : h - 1;
                shift = w / 2;
            }
            const int k = reach[size_t(ny)];
            may_repeat = may_repeat || 4 * k >= w;
            for (int dx = -k; dx <= k; ++dx) {
                const int nx = (((x + dx + shift) % w) + w) % w;
                const int64_t idx = int64_t(ny) * w + nx;
                if (idx != self) out.push_back(idx);
            }
        }
        if (may_repeat || w < 3 || h < 3) {
            std::sort(out.begin(), out.end());
            out.erase(std::unique(out.begin(), out.end()), out.end());
        }
    }
    std::vector<int> reach;  // per row: columns either side that count as neighbours
    void init_reach() {
        reach.resize(size_t(h));
        for (int y = 0; y < h; ++y) {
            // Row height π/H over pixel width (2π/W) sin θ, at least 1, at most half the row.
            const double r = double(w) / (2.0 * h * std::max(sin_t[size_t(y)], 1e-300));
            reach[size_t(y)] = int(std::clamp(std::floor(r + 0.5), 1.0, double(std::max(1, w / 2))));
        }
    }
};

std::vector<SegmentStats> compute_segments(const HdrImage& img, const std::vector<float>& lum, const Geometry& g,
                                           const ExtractionOptions& o) {
    std::vector<SegmentStats> seg(static_cast<size_t>(kSegmentCount));
    std::vector<double> sum(size_t(kSegmentCount), 0.0);
    for (int s = 0; s < kSegmentCount; ++s) {
        SegmentStats& st = seg[size_t(s)];
        st.index = s;
        st.azimuth_col = s % kSegmentsAzimuth;
        st.elevation_row = s / kSegmentsAzimuth;
        st.u0_deg = 45.0 * st.azimuth_col;
        st.u1_deg = st.u0_deg + 45.0;
        st.elevation0_deg = 45.0 * st.elevation_row;
        st.elevation1_deg = st.elevation0_deg + 45.0;
    }
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const int s = g.segment(x, y);
            if (s < 0) continue;
            SegmentStats& st = seg[size_t(s)];
            const double v = lum[size_t(y) * size_t(img.width) + size_t(x)];
            st.solid_angle_sr += g.d_omega[size_t(y)];
            sum[size_t(s)] += v * g.d_omega[size_t(y)];
            if (v > st.max) {
                st.max = v;
                st.max_x = x;
                st.max_y = y;
            }
        }
    for (SegmentStats& st : seg) {
        st.mean = st.solid_angle_sr > 0 ? sum[size_t(st.index)] / st.solid_angle_sr : 0.0;
        st.peak_threshold = o.peak_factor * st.mean;
    }
    // Second pass: the sky mean without the candidates.
    std::vector<double> sky_sum(size_t(kSegmentCount), 0.0), sky_omega(size_t(kSegmentCount), 0.0);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const int s = g.segment(x, y);
            if (s < 0) continue;
            const double v = lum[size_t(y) * size_t(img.width) + size_t(x)];
            if (v >= seg[size_t(s)].peak_threshold && v > 0) continue;
            sky_sum[size_t(s)] += v * g.d_omega[size_t(y)];
            sky_omega[size_t(s)] += g.d_omega[size_t(y)];
        }
    for (SegmentStats& st : seg) {
        const size_t s = size_t(st.index);
        st.sky_mean = sky_omega[s] > 0 ? sky_sum[s] / sky_omega[s] : st.mean;
        st.member_threshold = o.member_factor * st.sky_mean;
    }
    return seg;
}

std::vector<float> luminance_of(const HdrImage& img) {
    std::vector<float> lum(img.pixel_count());
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const double v = luminance_at(img, x, y);
            lum[size_t(y) * size_t(img.width) + size_t(x)] = std::isfinite(v) && v > 0 ? float(v) : 0.0f;
        }
    return lum;
}

}  // namespace

Result<void> ExtractionOptions::validate() const {
    auto bad = [](const std::string& what) { return unexpected(ErrorCode::InvalidArgument, "sun extraction: " + what); };
    if (!(peak_factor > 1 && std::isfinite(peak_factor))) return bad(str("peak factor ", peak_factor, " must be > 1"));
    if (!(max_radius_deg > 0 && max_radius_deg <= 45)) return bad(str("max radius ", max_radius_deg, "° must be in (0, 45]"));
    if (!(member_factor > 0 && std::isfinite(member_factor))) return bad(str("member factor ", member_factor, " must be > 0"));
    if (!(min_energy_fraction >= 0 && min_energy_fraction < 1))
        return bad(str("min energy fraction ", min_energy_fraction, " must be in [0, 1)"));
    if (fill_ring_px < 1 || fill_ring_px > 64) return bad(str("fill ring ", fill_ring_px, " px must be in [1, 64]"));
    if (max_sources < 1) return bad(str("max sources ", max_sources, " must be >= 1"));
    if (max_regions < 1) return bad(str("max regions ", max_regions, " must be >= 1"));
    return {};
}

std::string ExtractionOptions::to_string() const {
    return str("extraction{peak ", peak_factor, "×M, radius ", max_radius_deg, "°, member ", member_factor,
               "×S, floor ", min_energy_fraction, ", ring ", fill_ring_px, " px}");
}

std::string SegmentStats::to_string() const {
    return str("segment ", index, " (u ", u0_deg, "–", u1_deg, "°, elevation ", elevation0_deg, "–", elevation1_deg,
               "°): mean ", mean, ", sky mean ", sky_mean, ", max ", max);
}

std::string BrightSource::to_string() const {
    return str("source{elevation ", elevation_deg, "°, azimuth ", azimuth_deg, "°, E_Y ", irradiance_y, ", radius ",
               angular_radius_rad / kRadPerDeg, "°, ", pixel_count, " px, fill Y ", rec709_luminance(fill), "}");
}

std::string ExtractionResult::to_string() const {
    return str("extraction{", sources.size(), " sources, ", candidates_below_floor, " below the energy floor, map Σ Y dω ",
               map_power_y, "}");
}

double map_irradiance_y(const HdrImage& image, const Vec3d& normal) {
    const Geometry g(image.width, image.height);
    double e = 0;
    for (int y = 0; y < image.height; ++y) {
        double row = 0;
        for (int x = 0; x < image.width; ++x) {
            const double c = dot(normal, g.dir(x, y));
            if (c > 0) row += luminance_at(image, x, y) * c;
        }
        e += row * g.d_omega[size_t(y)];
    }
    return e;
}

double source_irradiance_y(const BrightSource& s, const Vec3d& normal) {
    return s.irradiance_y * std::max(0.0, dot(normal, s.direction));
}

namespace {

// A map with a negative or non-finite pixel has no defined energy: refused, naming the first.
Result<void> check_pixels_have_energy(const HdrImage& image) {
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x)
            for (int c = 0; c < 3; ++c) {
                const float v = image.at(x, y, c);
                if (!std::isfinite(v) || v < 0)
                    return unexpected(ErrorCode::InvalidArgument,
                                      str("sun extraction: pixel (", x, ", ", y, ") channel ", c, " is ", v,
                                          "; a map with negative or non-finite values has no defined energy"));
            }
    return {};
}

// Σ Y dω over the whole sphere, row by row.
double map_power_y(const std::vector<float>& lum, const Geometry& g) {
    double power = 0;
    for (int y = 0; y < g.h; ++y) {
        double row = 0;
        for (int x = 0; x < g.w; ++x) row += lum[size_t(y) * size_t(g.w) + size_t(x)];
        power += row * g.d_omega[size_t(y)];
    }
    return power;
}

// Seeds: upper-hemisphere pixels above their segment's peak threshold, brightest first.
std::vector<int64_t> seeds_brightest_first(const std::vector<float>& lum, const Geometry& g,
                                           const std::vector<SegmentStats>& segments) {
    std::vector<int64_t> seeds;
    for (int y = 0; y < g.h; ++y)
        for (int x = 0; x < g.w; ++x) {
            const int s = g.segment(x, y);
            if (s < 0) continue;
            const float v = lum[size_t(y) * size_t(g.w) + size_t(x)];
            if (v > 0 && v > segments[size_t(s)].peak_threshold) seeds.push_back(int64_t(y) * g.w + x);
        }
    std::stable_sort(seeds.begin(), seeds.end(), [&](int64_t a, int64_t b) { return lum[size_t(a)] > lum[size_t(b)]; });
    return seeds;
}

// What a region holds above its fill: the vector sums Σ e ω dω per channel (v_c) and in
// luminance (v_y), Σ e_Y dω and the region's solid angle.
struct RegionExcess {
    Vec3d v_c[3], v_y;
    double excess_sum = 0, omega = 0;
};

// The light of a region from its excess (sun_extraction.h, "Light").
void set_light(BrightSource& src, const RegionExcess& e, int pixel_count) {
    const Vec3d d = normalize(e.v_y);
    src.direction = d;
    src.irradiance_y = dot(e.v_y, d);
    src.irradiance = {dot(e.v_c[0], d), dot(e.v_c[1], d), dot(e.v_c[2], d)};
    src.excess_sum_y = e.excess_sum;
    src.horizontal_y = src.irradiance_y * std::max(0.0, d.z);
    src.region_solid_angle_sr = e.omega;
    src.pixel_count = pixel_count;
    src.elevation_deg = 90.0 - spherical_theta(d) / kRadPerDeg;
    src.azimuth_deg = spherical_phi(d) / kRadPerDeg;
    src.u_deg = 360.0 * equirect_uv(d).first;
}

// Grows, measures and clips the regions of one extraction, seed by seed (sun_extraction.h,
// "Region", "Energy floor" and "Clipping"). It owns the per-pixel labels and the scratch lists,
// so a seed allocates nothing once they have grown. label: 0 free, > 0 source id + 1, -1 a
// region below the energy floor.
class SourceFinder {
  public:
    SourceFinder(const HdrImage& image, const std::vector<float>& lum, const Geometry& g, const ExtractionOptions& o)
        : image_(image), lum_(lum), g_(g), o_(o), w_(image.width), label_(image.pixel_count(), 0),
          stamp_(image.pixel_count(), 0), cos_r_(std::cos(o.max_radius_deg * kRadPerDeg)) {}

    // In a source already, or in a region below the energy floor.
    bool taken(int64_t pixel) const { return label_[size_t(pixel)] != 0; }

    // The source grown from `seed` under label `id`, its pixels clipped in res.clipped; nullopt
    // when its excess is below `energy_floor` (its pixels are then marked so they seed nothing
    // more, and res.candidates_below_floor counts it).
    std::optional<BrightSource> find(int64_t seed, int32_t id, double energy_floor, ExtractionResult& res) {
        const int sx = int(seed % w_), sy = int(seed / w_);
        BrightSource src;
        src.peak_x = sx;
        src.peak_y = sy;
        src.peak_y_value = lum_[size_t(seed)];
        src.segment = g_.segment(sx, sy);
        src.fill = grow_against_local_sky(seed, id, res.segments[size_t(src.segment)].member_threshold,
                                          src.hit_max_radius);
        collect_row_fills();
        const RegionExcess e = excess_above_fill(src.fill);
        if (!(e.excess_sum >= energy_floor) || !(length(e.v_y) > 0)) {
            for (const int64_t p : region_) label_[size_t(p)] = -1;
            ++res.candidates_below_floor;
            kLog.debug(str("sun extraction: region at (", sx, ", ", sy, ") of ", region_.size(), " px carries ",
                           e.excess_sum, " < floor ", energy_floor));
            return std::nullopt;
        }
        set_light(src, e, int(region_.size()));
        const double a2 = clip_region(src.direction, src.fill, res.clipped);
        src.angular_radius_rad = std::max(kSunAngularRadiusDeg * kRadPerDeg, std::sqrt(2.0 * a2 / e.excess_sum));
        src.pixels = region_;
        return src;
    }

  private:
    using PixelIt = std::vector<int64_t>::iterator;

    // Up to three passes: grow the region over pixels >= m within R of the seed, find the
    // ring around it and its sky level; if member_factor × that local level is above m (a
    // bright circumsolar sky, a sun low in the bright horizon band, a glow), raise m to it and
    // grow again, so the region keeps what stands out of its own surroundings and not the
    // sky around a dim sun that merely stands out of its segment. Returns the ring's fill.
    Rgb grow_against_local_sky(int64_t seed, int32_t id, double m, bool& hit_max_radius) {
        const Vec3d seed_dir = g_.dir(int(seed % w_), int(seed / w_));
        Rgb fill{0, 0, 0};
        region_.clear();
        for (int pass = 0; pass < 3; ++pass) {
            grow_region(seed, seed_dir, id, m, hit_max_radius);
            collect_ring();
            fill = ring_.empty() ? Rgb{0, 0, 0} : iqr_mean(ring_.begin(), ring_.end());
            const double m_local = o_.member_factor * rec709_luminance(fill);
            if (!(m_local > m * (1 + 1e-6))) break;
            m = m_local;
        }
        return fill;
    }

    // The flood fill from `seed` over pixels >= m within R of it; the previous pass's region
    // is freed first.
    void grow_region(int64_t seed, const Vec3d& seed_dir, int32_t id, double m, bool& hit_max_radius) {
        for (const int64_t p : region_) label_[size_t(p)] = 0;
        region_.clear();
        region_.push_back(seed);
        label_[size_t(seed)] = id;
        hit_max_radius = false;
        for (size_t qi = 0; qi < region_.size(); ++qi) {
            const int64_t p = region_[qi];
            g_.neighbours(int(p % w_), int(p / w_), nb_);
            for (const int64_t q : nb_) {
                if (label_[size_t(q)] != 0 || lum_[size_t(q)] < m) continue;
                if (dot(g_.dir(int(q % w_), int(q / w_)), seed_dir) < cos_r_) {
                    hit_max_radius = true;
                    continue;
                }
                label_[size_t(q)] = id;
                region_.push_back(q);
            }
        }
    }

    // The ring: free (or below-floor) pixels within fill_ring_px neighbour steps of the region.
    void collect_ring() {
        ++stamp_id_;
        ring_.clear();
        frontier_ = region_;
        for (const int64_t p : region_) stamp_[size_t(p)] = stamp_id_;
        for (int step = 0; step < o_.fill_ring_px && !frontier_.empty(); ++step) {
            next_.clear();
            for (const int64_t p : frontier_) {
                g_.neighbours(int(p % w_), int(p / w_), nb_);
                for (const int64_t q : nb_) {
                    if (stamp_[size_t(q)] == stamp_id_ || label_[size_t(q)] > 0) continue;
                    stamp_[size_t(q)] = stamp_id_;
                    ring_.push_back(q);
                    next_.push_back(q);
                }
            }
            frontier_.swap(next_);
        }
    }

    // The mean colour of the pixels [first, last) whose luminance lies in their interquartile
    // range (sorts them by luminance).
    Rgb iqr_mean(PixelIt first, PixelIt last) const {
        std::sort(first, last, [&](int64_t a, int64_t b) { return lum_[size_t(a)] < lum_[size_t(b)]; });
        const size_t n = size_t(last - first);
        const size_t lo = n >= 4 ? n / 4 : 0, hi = n >= 4 ? n - n / 4 : n;
        double acc[3] = {0, 0, 0};
        for (size_t i = lo; i < hi; ++i) {
            const int x = int(first[ptrdiff_t(i)] % w_), y = int(first[ptrdiff_t(i)] / w_);
            for (int c = 0; c < 3; ++c) acc[c] += image_.at(x, y, c);
        }
        const double k = hi > lo ? double(hi - lo) : 1.0;
        return Rgb{acc[0] / k, acc[1] / k, acc[2] / k};
    }

    // Fill levels: per row from the ring pixels in the same row (the sky's strongest
    // gradient is in elevation, and at the horizon it is the sky/ground edge), else from
    // the whole ring (fill_of_row). Sorts the ring by row.
    void collect_row_fills() {
        std::sort(ring_.begin(), ring_.end(), [&](int64_t a, int64_t b) { return a / w_ < b / w_; });
        row_fill_.clear();
        for (auto it = ring_.begin(); it != ring_.end();) {
            auto stop = it;
            while (stop != ring_.end() && *stop / w_ == *it / w_) ++stop;
            if (stop - it >= 2) row_fill_.emplace_back(int(*it / w_), iqr_mean(it, stop));
            it = stop;
        }
    }
    Rgb fill_of_row(int y, const Rgb& ring_fill) const {
        auto f = std::lower_bound(row_fill_.begin(), row_fill_.end(), y,
                                  [](const std::pair<int, Rgb>& e, int row) { return e.first < row; });
        return f != row_fill_.end() && f->first == y ? f->second : ring_fill;
    }

    // Excess above the fill and its vector sums, for the energy test and the light.
    RegionExcess excess_above_fill(const Rgb& ring_fill) const {
        RegionExcess e;
        for (const int64_t p : region_) {
            const int x = int(p % w_), y = int(p / w_);
            const double dw = g_.d_omega[size_t(y)];
            const Vec3d d = g_.dir(x, y);
            const Rgb f = fill_of_row(y, ring_fill);
            const double fill_c[3] = {f.r, f.g, f.b};
            double ex[3];
            for (int c = 0; c < 3; ++c) {
                const double L = image_.at(x, y, c);
                ex[c] = L - std::min(L, fill_c[c]);
                e.v_c[c] += d * (ex[c] * dw);
            }
            const double ey = rec709_luminance(ex[0], ex[1], ex[2]);
            e.v_y += d * (ey * dw);
            e.excess_sum += ey * dw;
            e.omega += dw;
        }
        return e;
    }

    // Lowers the region's pixels in `clipped` to their fill, per channel, and returns
    // Σ e_Y dω α² with α the angle of each pixel centre from `d` (for the angular radius).
    double clip_region(const Vec3d& d, const Rgb& ring_fill, HdrImage& clipped) const {
        double a2 = 0;
        for (const int64_t p : region_) {
            const int x = int(p % w_), y = int(p / w_);
            const Rgb f = fill_of_row(y, ring_fill);
            const double fill_c[3] = {f.r, f.g, f.b};
            double ey = 0;
            for (int c = 0; c < 3; ++c) {
                const double L = image_.at(x, y, c);
                const double cl = std::min(L, fill_c[c]);
                ey += kRec709LuminanceWeights[c] * (L - cl);
                clipped.at(x, y, c) = float(cl);
            }
            const double a = angle_between(g_.dir(x, y), d);
            a2 += ey * g_.d_omega[size_t(y)] * a * a;
        }
        return a2;
    }

    const HdrImage& image_;
    const std::vector<float>& lum_;
    const Geometry& g_;
    const ExtractionOptions& o_;
    const int w_;
    std::vector<int32_t> label_;
    std::vector<int32_t> stamp_;  // ring search marks, one stamp per search
    int32_t stamp_id_ = 0;
    const double cos_r_;
    std::vector<int64_t> region_, ring_, next_, nb_, frontier_;
    std::vector<std::pair<int, Rgb>> row_fill_;  // (row, fill), sorted by row
};

// Strongest first; the weakest beyond the cap go back into the map.
void keep_strongest(ExtractionResult& res, const HdrImage& image, int max_sources) {
    std::stable_sort(res.sources.begin(), res.sources.end(),
                     [](const BrightSource& a, const BrightSource& b) { return a.irradiance_y > b.irradiance_y; });
    while (int(res.sources.size()) > max_sources) {
        for (const int64_t p : res.sources.back().pixels) {
            const int x = int(p % image.width), y = int(p / image.width);
            for (int c = 0; c < 3; ++c) res.clipped.at(x, y, c) = image.at(x, y, c);
        }
        res.sources.pop_back();
        ++res.sources_dropped_by_cap;
    }
}

}  // namespace

Result<ExtractionResult> extract_bright_sources(const HdrImage& image, const ExtractionOptions& o) {
    BRDFKIT_TRY(o.validate());
    BRDFKIT_TRY(image.validate());
    BRDFKIT_TRY(check_pixels_have_energy(image));
    const Geometry g(image.width, image.height);
    const std::vector<float> lum = luminance_of(image);
    ExtractionResult res;
    res.segments = compute_segments(image, lum, g, o);
    res.clipped = image;
    res.map_power_y = map_power_y(lum, g);
    const double energy_floor = o.min_energy_fraction * res.map_power_y;
    SourceFinder finder(image, lum, g, o);
    int regions = 0;
    for (const int64_t seed : seeds_brightest_first(lum, g, res.segments)) {
        if (finder.taken(seed)) continue;
        if (regions >= o.max_regions) {
            res.region_cap_reached = true;
            kLog.warning(str("sun extraction: stopped after ", regions, " regions (max_regions)"));
            break;
        }
        ++regions;
        const int32_t id = int32_t(res.sources.size()) + 1;
        if (auto src = finder.find(seed, id, energy_floor, res)) res.sources.push_back(std::move(*src));
    }
    keep_strongest(res, image, o.max_sources);
    kLog.debug(res.to_string());
    return res;
}

std::string light_json(const BrightSource& s) {
    nlohmann::json j{{"type", "directional"},
                     {"direction", {s.direction.x, s.direction.y, s.direction.z}},
                     {"irradiance", {s.irradiance.r, s.irradiance.g, s.irradiance.b}},
                     {"angular_radius_deg", s.angular_radius_rad / kRadPerDeg}};
    return j.dump();
}

Result<void> write_lights_json(const std::vector<BrightSource>& sources, const std::filesystem::path& file,
                               const std::string& extra_json_object) {
    nlohmann::json j = nlohmann::json::object();
    try {
        j = nlohmann::json::parse(extra_json_object);
    } catch (const nlohmann::json::exception& e) {
        return unexpected(ErrorCode::InvalidArgument, str(file.string(), ": extra JSON: ", e.what()));
    }
    if (!j.is_object()) return unexpected(ErrorCode::InvalidArgument, file.string() + ": extra JSON must be an object");
    j["lights"] = nlohmann::json::array();
    j["sources"] = nlohmann::json::array();
    for (const BrightSource& s : sources) {
        j["lights"].push_back(nlohmann::json::parse(light_json(s)));
        j["sources"].push_back({{"elevation_deg", s.elevation_deg},
                                {"azimuth_deg", s.azimuth_deg},
                                {"u_deg", s.u_deg},
                                {"irradiance_y", s.irradiance_y},
                                {"horizontal_y", s.horizontal_y},
                                {"excess_sum_y", s.excess_sum_y},
                                {"angular_radius_deg", s.angular_radius_rad / kRadPerDeg},
                                {"region_solid_angle_sr", s.region_solid_angle_sr},
                                {"pixels", s.pixel_count},
                                {"peak", {s.peak_x, s.peak_y}},
                                {"peak_luminance", s.peak_y_value},
                                {"segment", s.segment},
                                {"fill", {s.fill.r, s.fill.g, s.fill.b}},
                                {"hit_max_radius", s.hit_max_radius}});
    }
    return write_file_atomic(file, j.dump(2) + "\n");
}

}  // namespace brdfkit
