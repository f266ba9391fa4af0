// sun_extraction.cpp — the three-coefficient bright-source extraction of sun_extraction.h.
#include <brdfkit/daylight/sun_extraction.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/file_io.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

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

std::vector<SegmentStats> segment_stats(const HdrImage& image, const ExtractionOptions& options) {
    BRDFKIT_CHECK(image.validate().has_value());
    const Geometry g(image.width, image.height);
    return compute_segments(image, luminance_of(image), g, options);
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

Result<ExtractionResult> extract_bright_sources(const HdrImage& image, const ExtractionOptions& o) {
    BRDFKIT_TRY(o.validate());
    BRDFKIT_TRY(image.validate());
    const int W = image.width, H = image.height;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            for (int c = 0; c < 3; ++c) {
                const float v = image.at(x, y, c);
                if (!std::isfinite(v) || v < 0)
                    return unexpected(ErrorCode::InvalidArgument,
                                      str("sun extraction: pixel (", x, ", ", y, ") channel ", c, " is ", v,
                                          "; a map with negative or non-finite values has no defined energy"));
            }
    const Geometry g(W, H);
    const std::vector<float> lum = luminance_of(image);
    ExtractionResult res;
    res.segments = compute_segments(image, lum, g, o);
    res.clipped = image;
    for (int y = 0; y < H; ++y) {
        double row = 0;
        for (int x = 0; x < W; ++x) row += lum[size_t(y) * size_t(W) + size_t(x)];
        res.map_power_y += row * g.d_omega[size_t(y)];
    }
    const double energy_floor = o.min_energy_fraction * res.map_power_y;

    // Seeds: upper-hemisphere pixels above their segment's peak threshold, brightest first.
    std::vector<int64_t> seeds;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const int s = g.segment(x, y);
            if (s < 0) continue;
            const float v = lum[size_t(y) * size_t(W) + size_t(x)];
            if (v > 0 && v > res.segments[size_t(s)].peak_threshold) seeds.push_back(int64_t(y) * W + x);
        }
    std::stable_sort(seeds.begin(), seeds.end(), [&](int64_t a, int64_t b) { return lum[size_t(a)] > lum[size_t(b)]; });

    // label: 0 free, > 0 source id + 1, -1 a region below the energy floor.
    std::vector<int32_t> label(image.pixel_count(), 0);
    std::vector<int32_t> stamp(image.pixel_count(), 0);  // ring search marks, per region
    const double cos_r = std::cos(o.max_radius_deg * kRadPerDeg);
    int regions = 0;
    std::vector<int64_t> queue, ring, next, nb, frontier;
    int32_t stamp_id = 0;
    std::vector<std::pair<int, Rgb>> row_fill;  // (row, fill), sorted by row
    for (const int64_t seed : seeds) {
        if (label[size_t(seed)] != 0) continue;
        if (regions >= o.max_regions) {
            res.region_cap_reached = true;
            kLog.warning(str("sun extraction: stopped after ", regions, " regions (max_regions)"));
            break;
        }
        ++regions;
        const int sx = int(seed % W), sy = int(seed / W);
        const int seg = g.segment(sx, sy);
        const Vec3d seed_dir = g.dir(sx, sy);
        const int32_t id = int32_t(res.sources.size()) + 1;
        BrightSource src;
        src.peak_x = sx;
        src.peak_y = sy;
        src.peak_y_value = lum[size_t(seed)];
        src.segment = seg;
        auto iqr_mean = [&](std::vector<int64_t>::iterator first, std::vector<int64_t>::iterator last) {
            std::sort(first, last, [&](int64_t a, int64_t b) { return lum[size_t(a)] < lum[size_t(b)]; });
            const size_t n = size_t(last - first);
            const size_t lo = n >= 4 ? n / 4 : 0, hi = n >= 4 ? n - n / 4 : n;
            double acc[3] = {0, 0, 0};
            for (size_t i = lo; i < hi; ++i) {
                const int x = int(first[ptrdiff_t(i)] % W), y = int(first[ptrdiff_t(i)] / W);
                for (int c = 0; c < 3; ++c) acc[c] += image.at(x, y, c);
            }
            const double k = hi > lo ? double(hi - lo) : 1.0;
            return Rgb{acc[0] / k, acc[1] / k, acc[2] / k};
        };
        // Up to three passes: grow the region over pixels >= m within R of the seed, find the
        // ring around it and its sky level; if member_factor × that local level is above m (a
        // bright circumsolar sky, a sun low in the bright horizon band, a glow), raise m to it and
        // grow again, so the region keeps what stands out of its own surroundings and not the
        // sky around a dim sun that merely stands out of its segment.
        double m = res.segments[size_t(seg)].member_threshold;
        Rgb fill{0, 0, 0};
        queue.clear();
        for (int pass = 0; pass < 3; ++pass) {
            for (const int64_t p : queue) label[size_t(p)] = 0;
            queue.clear();
            queue.push_back(seed);
            label[size_t(seed)] = id;
            src.hit_max_radius = false;
            for (size_t qi = 0; qi < queue.size(); ++qi) {
                const int64_t p = queue[qi];
                g.neighbours(int(p % W), int(p / W), nb);
                for (const int64_t q : nb) {
                    if (label[size_t(q)] != 0 || lum[size_t(q)] < m) continue;
                    if (dot(g.dir(int(q % W), int(q / W)), seed_dir) < cos_r) {
                        src.hit_max_radius = true;
                        continue;
                    }
                    label[size_t(q)] = id;
                    queue.push_back(q);
                }
            }
            // The ring: free (or below-floor) pixels within fill_ring_px neighbour steps.
            ++stamp_id;
            ring.clear();
            frontier = queue;
            for (const int64_t p : queue) stamp[size_t(p)] = stamp_id;
            for (int step = 0; step < o.fill_ring_px && !frontier.empty(); ++step) {
                next.clear();
                for (const int64_t p : frontier) {
                    g.neighbours(int(p % W), int(p / W), nb);
                    for (const int64_t q : nb) {
                        if (stamp[size_t(q)] == stamp_id || label[size_t(q)] > 0) continue;
                        stamp[size_t(q)] = stamp_id;
                        ring.push_back(q);
                        next.push_back(q);
                    }
                }
                frontier.swap(next);
            }
            fill = ring.empty() ? Rgb{0, 0, 0} : iqr_mean(ring.begin(), ring.end());
            const double m_local = o.member_factor * rec709_luminance(fill);
            if (!(m_local > m * (1 + 1e-6))) break;
            m = m_local;
        }
        src.fill = fill;
        // Fill levels: per row from the ring pixels in the same row (the sky's strongest
        // gradient is in elevation, and at the horizon it is the sky/ground edge), else from
        // the whole ring.
        std::sort(ring.begin(), ring.end(), [&](int64_t a, int64_t b) { return a / W < b / W; });
        row_fill.clear();
        for (auto it = ring.begin(); it != ring.end();) {
            auto stop = it;
            while (stop != ring.end() && *stop / W == *it / W) ++stop;
            if (stop - it >= 2) row_fill.emplace_back(int(*it / W), iqr_mean(it, stop));
            it = stop;
        }
        auto fill_of_row = [&](int y) {
            auto f = std::lower_bound(row_fill.begin(), row_fill.end(), y,
                                      [](const std::pair<int, Rgb>& e, int row) { return e.first < row; });
            return f != row_fill.end() && f->first == y ? f->second : fill;
        };
        // Excess above the fill, its vector sums, and the energy test.
        Vec3d v_c[3], v_y;
        double excess_sum = 0, omega = 0;
        for (const int64_t p : queue) {
            const int x = int(p % W), y = int(p / W);
            const double dw = g.d_omega[size_t(y)];
            const Vec3d d = g.dir(x, y);
            const Rgb f = fill_of_row(y);
            const double fill_c[3] = {f.r, f.g, f.b};
            double ex[3];
            for (int c = 0; c < 3; ++c) {
                const double L = image.at(x, y, c);
                ex[c] = L - std::min(L, fill_c[c]);
                v_c[c] += d * (ex[c] * dw);
            }
            const double ey = rec709_luminance(ex[0], ex[1], ex[2]);
            v_y += d * (ey * dw);
            excess_sum += ey * dw;
            omega += dw;
        }
        if (!(excess_sum >= energy_floor) || !(length(v_y) > 0)) {
            for (const int64_t p : queue) label[size_t(p)] = -1;
            ++res.candidates_below_floor;
            kLog.debug(str("sun extraction: region at (", sx, ", ", sy, ") of ", queue.size(), " px carries ", excess_sum,
                           " < floor ", energy_floor));
            continue;
        }
        const Vec3d d = normalize(v_y);
        src.direction = d;
        src.irradiance_y = dot(v_y, d);
        src.irradiance = {dot(v_c[0], d), dot(v_c[1], d), dot(v_c[2], d)};
        src.excess_sum_y = excess_sum;
        src.horizontal_y = src.irradiance_y * std::max(0.0, d.z);
        src.region_solid_angle_sr = omega;
        src.pixel_count = int(queue.size());
        src.elevation_deg = 90.0 - spherical_theta(d) / kRadPerDeg;
        src.azimuth_deg = spherical_phi(d) / kRadPerDeg;
        src.u_deg = 360.0 * equirect_uv(d).first;
        double a2 = 0;
        for (const int64_t p : queue) {
            const int x = int(p % W), y = int(p / W);
            const Rgb f = fill_of_row(y);
            const double fill_c[3] = {f.r, f.g, f.b};
            double ey = 0;
            for (int c = 0; c < 3; ++c) {
                const double L = image.at(x, y, c);
                const double cl = std::min(L, fill_c[c]);
                ey += kRec709LuminanceWeights[c] * (L - cl);
                res.clipped.at(x, y, c) = float(cl);
            }
            const double a = angle_between(g.dir(x, y), d);
            a2 += ey * g.d_omega[size_t(y)] * a * a;
        }
        src.angular_radius_rad = std::max(kSunAngularRadiusDeg * kRadPerDeg, std::sqrt(2.0 * a2 / excess_sum));
        src.pixels = queue;
        res.sources.push_back(std::move(src));
    }
    // Strongest first; the weakest beyond the cap go back into the map.
    std::stable_sort(res.sources.begin(), res.sources.end(),
                     [](const BrightSource& a, const BrightSource& b) { return a.irradiance_y > b.irradiance_y; });
    while (int(res.sources.size()) > o.max_sources) {
        for (const int64_t p : res.sources.back().pixels) {
            const int x = int(p % W), y = int(p / W);
            for (int c = 0; c < 3; ++c) res.clipped.at(x, y, c) = image.at(x, y, c);
        }
        res.sources.pop_back();
        ++res.sources_dropped_by_cap;
    }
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
