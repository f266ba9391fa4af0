// integrator.cpp — the path tracer of integrator.h.
#include <brdfkit/render/integrator.h>

#include <brdfkit/core/check.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/frame.h>
#include <brdfkit/core/log.h>
#include <brdfkit/render/rng.h>

#include "ray_recording.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cfloat>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>

namespace brdfkit {

namespace {

const Logger kLog("render");
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kOffsetUlps = 32;

// Colours as Vec3d inside the tracer (Rgb has no arithmetic).
Vec3d v3(const Rgb& c) { return {c.r, c.g, c.b}; }
Vec3d mul(const Vec3d& a, const Vec3d& b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
double max3(const Vec3d& a) { return std::max({a.x, a.y, a.z}); }
bool finite3(const Vec3d& a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }
double lum(const Vec3d& c) { return rec709_luminance(c.x, c.y, c.z); }

double power_heuristic(double pa, double pb) {
    if (std::isinf(pa)) return 1;
    const double a = pa * pa, b = pb * pb;
    return a + b > 0 ? a / (a + b) : 0;
}

struct Tracer {
    const RenderScene& scene;
    const RenderOptions& opt;
    EnvSampling env_mode;
    std::vector<internal::RecordedRay>* record = nullptr;
    Vec3d catcher_irradiance{0, 0, 0};  // unoccluded irradiance on the catcher (catcher_irradiance())
    int64_t rays = 0;

    RayHit intersect(const Vec3d& o, const Vec3d& d) {
        ++rays;
        const Vec3f of(o), df(d);
        if (record) record->push_back({of, df, 0.0f, kInf, false});
        return scene.embree().intersect(of, df, 0.0f, kInf);
    }
    bool occluded(const Vec3d& o, const Vec3d& d) {
        ++rays;
        const Vec3f of(o), df(d);
        if (record) record->push_back({of, df, 0.0f, kInf, true});
        return scene.embree().occluded(of, df, 0.0f, kInf);
    }

    // Emission arriving along an escaped ray `d`, MIS-weighted against the BRDF pdf that chose
    // it (brdf_pdf < 0: a camera ray, always counted in full).
    Vec3d escaped(const Vec3d& d, double brdf_pdf) const {
        const Environment& env = scene.environment();
        Vec3d L{0, 0, 0};
        const bool full = brdf_pdf < 0 || opt.strategy == LightStrategy::BrdfOnly;
        if (!full && opt.strategy == LightStrategy::LightOnly) return L;
        if (!env.is_black()) {
            double env_pdf = 0;
            const Vec3d le = v3(env.eval_pdf(d, env_mode, env_pdf));
            L += full ? le : le * power_heuristic(brdf_pdf, env_pdf);
        }
        for (const DirectionalLight& light : scene.lights()) {
            if (light.is_delta()) continue;
            const double p = light.pdf(d);
            if (p <= 0) continue;
            L += v3(light.eval(d)) * (full ? 1.0 : power_heuristic(brdf_pdf, p));
        }
        return L;
    }

    // What the camera sees behind everything: the backplate where its frame covers `d`, else
    // the environment (and any disc light seen directly).
    Vec3d background(const Vec3d& d) const {
        if (const auto& plate = scene.backplate())
            if (auto c = plate->lookup(d)) return v3(*c);
        return escaped(d, -1);
    }

    // The shadow catcher's shadow factor at its point `x`, per channel, from one sample of each
    // light: S = 1 − (irradiance the objects block) / (unoccluded irradiance). Unbiased (the
    // unoccluded irradiance of distant lights is the same everywhere on the plane and is known
    // exactly, `catcher_irradiance`), and exactly 1 where nothing is in the way — so with no
    // object the catcher shows the background untouched. The environment is sampled plainly
    // (not compensated): this estimator needs a pdf that covers every lit direction. Disc
    // lights' unoccluded share uses the cosine at their centre (an approximation below 1e-5 for
    // the sun's 0.265°).
    Vec3d shadow_factor(const Vec3d& x, PathSampler& rng) {
        const double extent = std::max({std::abs(x.x), std::abs(x.y), std::abs(x.z), 1e-3});
        const Vec3d origin{x.x, x.y, x.z + kOffsetUlps * double(FLT_EPSILON) * extent};
        Vec3d blocked{0, 0, 0};
        double ue1, ue2;
        rng.next_2d(ue1, ue2);
        if (auto ls = scene.environment().sample(ue1, ue2, EnvSampling::Plain); ls && ls->direction.z > 0 && ls->pdf > 0)
            if (occluded(origin, ls->direction)) blocked += v3(ls->radiance) * (ls->direction.z / ls->pdf);
        for (const DirectionalLight& light : scene.lights()) {
            double ul1, ul2;
            rng.next_2d(ul1, ul2);
            const LightSample ls = light.sample(ul1, ul2);
            if (ls.direction.z <= 0 || !occluded(origin, ls.direction)) continue;
            blocked += v3(ls.radiance) * (ls.delta ? ls.direction.z : ls.direction.z / ls.pdf);
        }
        auto ratio = [](double b, double e) { return e > 0 ? 1 - b / e : 1.0; };
        return {ratio(blocked.x, catcher_irradiance.x), ratio(blocked.y, catcher_irradiance.y),
                ratio(blocked.z, catcher_irradiance.z)};
    }

    // Light along a ray that left a surface toward `d` and reached the catcher: the photograph
    // there (the environment below the horizon: the HDRI's own ground), darkened by the
    // catcher's shadow factor at that point — so a glossy object reflects its own shadow.
    // 1 when the ray does not cross the catcher before `t_max`.
    Vec3d catcher_transmittance(const Vec3d& o, const Vec3d& d, double t_max, PathSampler& rng) {
        const auto& catcher = scene.shadow_catcher();
        double t = 0;
        if (!catcher || !catcher->intersect(o, d, t_max, t)) return {1, 1, 1};
        return shadow_factor(o + d * t, rng);
    }

    // A path's state between vertices: the ray to cast next, what it has gathered and what it
    // carries.
    struct PathState {
        Vec3d o, d;
        Vec3d L{0, 0, 0}, beta{1, 1, 1};
        double brdf_pdf = -1;  // the pdf of the BRDF sample that chose d; -1: the camera ray
    };

    // Where a path left a surface: the shading frame (the interpolated normal's, or the
    // geometric one's where the viewer is below the former's horizon), the geometric normal
    // facing the viewer, the direction to the viewer in the frame, the material, and the
    // origin of the rays that leave.
    struct Shading {
        Framed frame;
        Vec3d ng, wo_l, origin;
        const Material* mat = nullptr;
    };

    struct TriangleIndices {
        uint32_t i0, i1, i2;
    };
    static TriangleIndices triangle_of(const TriangleMesh& mesh, uint32_t primitive) {
        const size_t t = size_t(primitive) * 3;
        return {mesh.indices[t], mesh.indices[t + 1], mesh.indices[t + 2]};
    }

    // A ray that crosses the shadow catcher before its hit ends there: at the camera it shows
    // the background × the shadow factor (reported in `catcher_factor`), later the light it
    // would have seen escaping × the factor. False when the ray misses the catcher.
    bool ends_on_catcher(PathState& path, const RayHit& hit, int vertex, PathSampler& rng, Vec3d* catcher_factor) {
        const auto& catcher = scene.shadow_catcher();
        double tc = 0;
        if (!catcher || !catcher->intersect(path.o, path.d, hit.hit ? double(hit.t) : double(kInf), tc)) return false;
        const Vec3d S = shadow_factor(path.o + path.d * tc, rng);
        if (vertex == 1) {
            if (catcher_factor) *catcher_factor = S;
            path.L = mul(background(path.d), S);
        } else {
            path.L += mul(path.beta, mul(escaped(path.d, path.brdf_pdf), S));
        }
        return true;
    }

    // The shading at `hit` of a ray along `d` (its triangle's indices `tri` already loaded).
    // False where nothing can be shaded: a degenerate triangle, or a viewer below the surface.
    bool shade(const TriangleMesh& mesh, const TriangleIndices& tri, const RayHit& hit, const Vec3d& d, Shading& s) const {
        const uint32_t i0 = tri.i0, i1 = tri.i1, i2 = tri.i2;
        const double b1 = hit.u, b2 = hit.v, b0 = 1 - b1 - b2;
        const Vec3d p0(mesh.positions[i0]), p1(mesh.positions[i1]), p2(mesh.positions[i2]);
        // The hit point from barycentrics lies on the triangle's plane (up to double
        // rounding), unlike o + t·d, whose error grows with t.
        const Vec3d p = p0 * b0 + p1 * b1 + p2 * b2;
        const Vec3d wo = -d;
        Vec3d ng = cross(p1 - p0, p2 - p0);
        const double ng_len = length_fast(ng);  // a cross product of float edges: no overflow
        if (!(ng_len > 0)) return false;  // degenerate triangle: Embree should not report it
        ng = ng / ng_len;
        if (dot(ng, wo) < 0) ng = -ng;  // two-sided: face the viewer
        Vec3d ns = ng;
        if (!mesh.normals.empty()) {
            const Vec3d n = Vec3d(mesh.normals[i0]) * b0 + Vec3d(mesh.normals[i1]) * b1 + Vec3d(mesh.normals[i2]) * b2;
            const double nl = length_fast(n);
            if (nl > 0) ns = n / nl;
            if (dot(ns, ng) < 0) ns = -ns;
        }
        Framed frame = Framed::from_normal(ns);
        Vec3d wo_l = frame.to_local(wo);
        if (wo_l.z <= 1e-7) {
            // The viewer is below the interpolated normal's horizon (silhouettes of coarse
            // meshes): shade with the geometric normal instead.
            frame = Framed::from_normal(ng);
            wo_l = frame.to_local(wo);
        }
        if (wo_l.z <= 0) return false;
        s.frame = frame;
        s.ng = ng;
        s.wo_l = wo_l;
        s.mat = &scene.material_of(hit.geometry);
        // Offset along the geometric normal toward the side the new ray leaves on (always
        // the viewer's side here: reflection only), 32 float ulps of the point's largest
        // coordinate: Embree's float intersection and the float vertices are accurate to a
        // few ulps, and the offset stays far below the gap of thin geometry (1e-4 m at 5 m
        // is ~200 ulps).
        const double extent = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z), 1e-3});
        s.origin = p + ng * (kOffsetUlps * double(FLT_EPSILON) * extent);
        return true;
    }

    // One light sample's contribution at the surface `s`, for the path's throughput.
    void add_light_sample(const Shading& s, const LightSample& ls, PathSampler& rng, PathState& path) {
        if (dot(ls.direction, s.ng) <= 0) return;
        const Vec3d wi_l = s.frame.to_local(ls.direction);
        if (wi_l.z <= 0) return;
        const Vec3d f = v3(s.mat->eval(wi_l, s.wo_l));
        if (max3(f) <= 0) return;
        if (occluded(s.origin, ls.direction)) return;
        // Through the catcher the same as a BRDF-sampled ray would see it, so the
        // two strategies MIS combines estimate the same light.
        const Vec3d through = catcher_transmittance(s.origin, ls.direction, kInf, rng);
        if (ls.delta) {
            path.L += mul(path.beta, mul(mul(f, v3(ls.radiance)), through)) * wi_l.z;  // radiance holds E
            return;
        }
        const double w = opt.strategy == LightStrategy::Mis ? power_heuristic(ls.pdf, s.mat->pdf(s.wo_l, wi_l)) : 1.0;
        path.L += mul(path.beta, mul(mul(f, v3(ls.radiance)), through)) * (wi_l.z * w / ls.pdf);
    }

    // Next-event estimation: the environment's sample (taken before, see trace) and one
    // sample of each directional light.
    void add_direct_light(const Shading& s, const std::optional<LightSample>& env_ls, PathSampler& rng, PathState& path) {
        if (env_ls) add_light_sample(s, *env_ls, rng, path);
        for (const DirectionalLight& light : scene.lights()) {
            double ul1, ul2;
            rng.next_2d(ul1, ul2);
            add_light_sample(s, light.sample(ul1, ul2), rng, path);
        }
    }

    // Continues the path by sampling the BRDF (then Russian roulette from rr_depth on). False
    // when the path ends: no sample, a direction below the geometric surface (it would pass
    // through it), or a throughput that is zero, not finite or lost to the roulette.
    bool continue_path(const Shading& s, int vertex, PathSampler& rng, PathState& path) {
        BsdfUniforms bu;
        bu.select = rng.next_1d();
        rng.next_2d(bu.u1, bu.u2);
        bu.v1 = rng.uniform();
        bu.v2 = rng.uniform();
        const auto bs = s.mat->sample(s.wo_l, bu);
        if (!bs) return false;
        const Vec3d wi = s.frame.from_local(bs->wi);
        if (dot(wi, s.ng) <= 0) return false;
        path.beta = mul(path.beta, v3(bs->f)) * (bs->wi.z / bs->pdf);
        if (!finite3(path.beta) || max3(path.beta) <= 0) return false;
        path.brdf_pdf = bs->pdf;
        path.o = s.origin;
        path.d = wi;
        if (vertex >= opt.rr_depth) {
            const double q = std::min(0.95, max3(path.beta));
            if (rng.next_1d() >= q) return false;
            path.beta = path.beta / q;
        }
        return true;
    }

    // The radiance along the camera ray (o, d). `catcher_factor` (camera rays): set to the
    // sample's shadow factor when the camera ray sees the catcher; left alone otherwise.
    Vec3d trace(Vec3d o, Vec3d d, PathSampler& rng, Vec3d* catcher_factor = nullptr) {
        PathState path{o, d};
        const Environment& env = scene.environment();
        const bool nee = opt.strategy != LightStrategy::BrdfOnly;
        for (int vertex = 1;; ++vertex) {
            // Before the ray cast, draw this vertex's light-sample numbers and start fetching
            // the alias bucket they pick, so the cache miss overlaps the traversal (it was the
            // largest cost outside Embree). The pixel an escaping ray will see is not prefetched:
            // that costs a miss on every ray, most of which hit something.
            double ue1 = 0, ue2 = 0;
            if (nee && vertex <= opt.max_depth) {
                rng.next_2d(ue1, ue2);
                env.prefetch_sample(ue1, env_mode);
            }
            const RayHit hit = intersect(path.o, path.d);
            if (ends_on_catcher(path, hit, vertex, rng, catcher_factor)) break;
            if (!hit.hit) {
                path.L += mul(path.beta, vertex == 1 ? background(path.d) : escaped(path.d, path.brdf_pdf));
                break;
            }
            if (vertex > opt.max_depth) break;
            const TriangleMesh& mesh = scene.mesh(hit.geometry);
            const TriangleIndices tri = triangle_of(mesh, hit.primitive);
            // The environment's light sample needs nothing of the hit point (its numbers were
            // drawn before the ray cast), so it is taken here, where it overlaps the cache
            // misses on the triangle's indices and then its vertices (a 1M-triangle mesh is
            // cold) instead of waiting behind them. The same sample as in the NEE step below.
            const std::optional<LightSample> env_ls = nee ? env.sample(ue1, ue2, env_mode) : std::nullopt;
            Shading s;
            if (!shade(mesh, tri, hit, path.d, s)) break;
            if (nee) add_direct_light(s, env_ls, rng, path);
            if (!continue_path(s, vertex, rng, path)) break;
        }
        return finite3(path.L) ? path.L : Vec3d{0, 0, 0};
    }

    // Camera sample `s` of pixel (x, y): the pixel jitter is the sample's first (stratified)
    // slot, the path takes the rest. All numbers come from (seed, pixel, s) alone.
    Vec3d trace_camera_sample(int x, int y, int s, Vec3d* catcher_factor = nullptr) {
        const PinholeCamera& cam = scene.camera();
        const uint64_t pix = uint64_t(y) * uint64_t(cam.width()) + uint64_t(x);
        PathSampler rng(opt.seed, pix, uint64_t(s), opt.stratified);
        double jx, jy;
        rng.next_2d(jx, jy);
        return trace(cam.position(), cam.direction(x + jx, y + jy), rng, catcher_factor);
    }
};

// The unoccluded irradiance of an upward surface: environment (upper hemisphere) plus every
// directional light above the horizon (E_⊥ · sin of its elevation).
Vec3d catcher_irradiance(const RenderScene& scene) {
    Vec3d e = v3(scene.environment().horizontal_irradiance());
    for (const DirectionalLight& light : scene.lights())
        if (light.direction().z > 0) e += v3(light.irradiance()) * light.direction().z;
    return e;
}

Result<void> check_options(const RenderOptions& o) {
    if (o.spp < 1 && o.time_budget_s <= 0) return unexpected(ErrorCode::InvalidArgument, str("spp ", o.spp, " must be >= 1"));
    if (o.max_depth < 1) return unexpected(ErrorCode::InvalidArgument, str("max_depth ", o.max_depth, " must be >= 1"));
    if (o.rr_depth < 1) return unexpected(ErrorCode::InvalidArgument, str("rr_depth ", o.rr_depth, " must be >= 1"));
    if (o.tile_size < 1) return unexpected(ErrorCode::InvalidArgument, str("tile_size ", o.tile_size, " must be >= 1"));
    if (o.threads < 0) return unexpected(ErrorCode::InvalidArgument, str("threads ", o.threads, " must be >= 0"));
    if (!(o.time_budget_s >= 0) || !std::isfinite(o.time_budget_s))
        return unexpected(ErrorCode::InvalidArgument, str("time budget ", o.time_budget_s, " s"));
    return {};
}

EnvSampling env_mode_for(const RenderOptions& o) {
    return o.strategy == LightStrategy::Mis && o.env_compensation ? EnvSampling::Compensated : EnvSampling::Plain;
}

}  // namespace

const char* to_string(LightStrategy s) {
    switch (s) {
        case LightStrategy::Mis: return "mis";
        case LightStrategy::BrdfOnly: return "brdf-only";
        case LightStrategy::LightOnly: return "light-only";
    }
    return "?";
}

std::string RenderStats::to_string() const {
    return str("render stats{", spp, " spp, ", seconds, " s, ", camera_samples, " camera samples, ", rays, " rays, ",
               threads, " threads}");
}

Film make_film(const RenderScene& scene, const RenderOptions& options, TileShare share) {
    return Film::create(scene.camera().width(), scene.camera().height(), std::max(1, options.tile_size),
                        options.keep_variance, scene.shadow_catcher().has_value(), share);
}

namespace {

// Errors of render_samples(): options out of range, a film of another size, tiling or
// channels, or samples that do not continue it.
Result<void> check_pass(const RenderScene& scene, const RenderOptions& options, int first_sample, int end_sample,
                        const Film& film) {
    BRDFKIT_TRY(check_options(options));
    const PinholeCamera& cam = scene.camera();
    const int W = cam.width(), H = cam.height();
    const bool catcher = scene.shadow_catcher().has_value();
    if (film.width != W || film.height != H || film.tile_size != options.tile_size ||
        film.keeps_variance() != options.keep_variance || film.has_catcher() != catcher)
        return unexpected(ErrorCode::InvalidArgument, str(film.to_string(), " does not fit the ", W, "x", H,
                                                          " camera, tile size ", options.tile_size, " and channels"));
    // Each pixel's sums continue in sample order (render_pixel), which is what makes any pass
    // split give the same bits; a pass that does not start where the film ends would break that.
    if (first_sample != film.spp || end_sample <= first_sample)
        return unexpected(ErrorCode::InvalidArgument,
                          str("samples [", first_sample, ", ", end_sample, ") do not continue ", film.to_string()));
    return {};
}

// Samples [s0, s1) of pixel (x, y) added to the film's sums. They continue the pixel's sums
// (not a pass-local sum added to them): the float64 additions then run in sample order
// whatever the pass split, so the result is bit-identical for any split.
void render_pixel(Tracer& tracer, Film& film, int x, int y, int s0, int s1) {
    const bool catcher = film.has_catcher(), keep_variance = film.keeps_variance();
    std::vector<double>& sum = film.radiance_sum;
    std::vector<double>& sum_y2 = film.luminance_sq_sum;
    std::vector<double>& sum_shadow = film.shadow_sum;
    const size_t pix = size_t(y) * size_t(film.width) + size_t(x);
    Vec3d acc{sum[3 * pix], sum[3 * pix + 1], sum[3 * pix + 2]};
    Vec3d acc_shadow = catcher ? Vec3d{sum_shadow[3 * pix], sum_shadow[3 * pix + 1], sum_shadow[3 * pix + 2]}
                               : Vec3d{0, 0, 0};
    double acc_y2 = keep_variance ? sum_y2[pix] : 0.0;
    int hits = 0;
    for (int s = s0; s < s1; ++s) {
        Vec3d shadow{-1, -1, -1};
        const Vec3d L = tracer.trace_camera_sample(x, y, s, &shadow);
        acc += L;
        acc_y2 += lum(L) * lum(L);
        if (shadow.x != -1) {
            acc_shadow += shadow;
            ++hits;
        }
    }
    sum[3 * pix] = acc.x;
    sum[3 * pix + 1] = acc.y;
    sum[3 * pix + 2] = acc.z;
    if (catcher) {
        sum_shadow[3 * pix] = acc_shadow.x;
        sum_shadow[3 * pix + 1] = acc_shadow.y;
        sum_shadow[3 * pix + 2] = acc_shadow.z;
        film.catcher_hits[pix] += hits;
    }
    if (keep_variance) sum_y2[pix] = acc_y2;
}

// The progress of one pass, counted in tiles, from any thread. One caller at a time reaches
// the callback (it need not be thread-safe); a busy lock skips an update, except the last,
// which waits for it.
class TileProgress {
  public:
    TileProgress(const ProgressCallback& progress, int64_t tiles) : progress_(progress), tiles_(tiles) {}
    void tile_done() {
        const int64_t done = ++done_;
        if (!progress_) return;
        std::unique_lock lock(mutex_, std::defer_lock);
        if (done == tiles_) lock.lock();
        else (void)lock.try_lock();
        if (lock.owns_lock()) progress_(Progress{"rendering", done, tiles_});
    }

  private:
    const ProgressCallback& progress_;
    const int64_t tiles_;
    std::mutex mutex_;
    std::atomic<int64_t> done_{0};
};

}  // namespace

Result<void> render_samples(const RenderScene& scene, const RenderOptions& options, int first_sample,
                            int end_sample, Film& film, const ProgressCallback& progress) {
    BRDFKIT_TRY(check_pass(scene, options, first_sample, end_sample, film));
    const int W = film.width, H = film.height;
    const Vec3d catcher_e = film.has_catcher() ? catcher_irradiance(scene) : Vec3d{0, 0, 0};
    const int ts = options.tile_size;
    const int tiles_x = (W + ts - 1) / ts, tiles_y = (H + ts - 1) / ts, tiles = tiles_x * tiles_y;
    // This film's tiles (every tile for the whole share {0, 1}).
    std::vector<int> my_tiles;
    for (int t = film.share.index; t < tiles; t += film.share.count) my_tiles.push_back(t);
    const int64_t n_tiles = int64_t(my_tiles.size());
    const EnvSampling env_mode = env_mode_for(options);
    std::atomic<int64_t> rays{0};
    TileProgress tile_progress(progress, n_tiles);

    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    const auto start = std::chrono::steady_clock::now();
    // Samples [first_sample, end_sample) of every pixel of the film's tiles.
    arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<int64_t>(0, n_tiles, 1), [&](const tbb::blocked_range<int64_t>& r) {
            for (int64_t k = r.begin(); k < r.end(); ++k) {
                const int tile = my_tiles[size_t(k)];
                Tracer tracer{scene, options, env_mode};
                tracer.catcher_irradiance = catcher_e;
                const int x0 = (tile % tiles_x) * ts, y0 = (tile / tiles_x) * ts;
                for (int y = y0; y < std::min(y0 + ts, H); ++y)
                    for (int x = x0; x < std::min(x0 + ts, W); ++x) render_pixel(tracer, film, x, y, first_sample, end_sample);
                rays += tracer.rays;
                tile_progress.tile_done();
            }
        });
    });
    film.spp = end_sample;
    film.rays += rays.load();
    film.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    film.threads = arena.max_concurrency();
    return {};
}

RenderResult resolve_film(const Film& film) {
    const size_t n = film.pixel_count();
    const int spp_done = film.spp;
    BRDFKIT_CHECK(spp_done >= 1);
    const std::vector<double>& sum = film.radiance_sum;
    RenderResult result;
    result.image = HdrImage(film.width, film.height, 3);
    for (size_t i = 0; i < 3 * n; ++i) result.image.pixels[i] = float(sum[i] / spp_done);
    if (film.keeps_variance()) {
        result.luminance_variance.resize(n);
        for (size_t i = 0; i < n; ++i) {
            const double mean = lum({sum[3 * i], sum[3 * i + 1], sum[3 * i + 2]}) / spp_done;
            const double var = std::max(0.0, film.luminance_sq_sum[i] / spp_done - mean * mean);
            result.luminance_variance[i] = float(spp_done > 1 ? var / (spp_done - 1) : var);
        }
    }
    if (film.has_catcher()) {
        result.shadow_factor = HdrImage(film.width, film.height, 3);
        result.catcher_coverage.resize(n);
        for (size_t i = 0; i < n; ++i) {
            const int k = film.catcher_hits[i];
            for (int c = 0; c < 3; ++c)
                result.shadow_factor.pixels[3 * i + size_t(c)] = k > 0 ? float(film.shadow_sum[3 * i + size_t(c)] / k) : 1.0f;
            result.catcher_coverage[i] = float(double(k) / spp_done);
        }
    }
    result.stats.spp = spp_done;
    result.stats.seconds = film.seconds;
    result.stats.camera_samples = int64_t(n) * spp_done;
    result.stats.rays = film.rays;
    result.stats.threads = film.threads;
    return result;
}

Result<RenderResult> render(const RenderScene& scene, const RenderOptions& options, const ProgressCallback& progress) {
    BRDFKIT_TRY(check_options(options));
    Film film = make_film(scene, options);
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    if (options.time_budget_s <= 0) {
        BRDFKIT_TRY(render_samples(scene, options, 0, options.spp, film, progress));
    } else {
        // Passes that double up to 64 spp, sized by the measured time per sample, stopping
        // before the budget would be exceeded.
        int pass = 1;
        while (film.spp < kMaxSceneSpp) {
            const double t_before = elapsed();
            BRDFKIT_TRY(render_samples(scene, options, film.spp, film.spp + pass, film));
            const double now = elapsed();
            if (progress) progress(Progress{"rendering", std::min<int64_t>(1000, int64_t(1000 * now / options.time_budget_s)), 1000});
            const double per_spp = (now - t_before) / pass;
            const double left = options.time_budget_s - now;
            if (left <= per_spp * 0.5) break;
            pass = std::clamp(int(left / std::max(per_spp, 1e-9)), 1, std::min(64, 2 * pass));
        }
        if (progress) progress(Progress{"rendering", 1000, 1000});
    }
    film.seconds = elapsed();
    RenderResult result = resolve_film(film);
    kLog.debug(result.stats.to_string());
    return result;
}

namespace internal {

std::vector<RecordedRay> record_rays(const RenderScene& scene, const RenderOptions& options, int64_t max_samples) {
    std::vector<RecordedRay> out;
    Tracer tracer{scene, options, env_mode_for(options), &out};
    if (scene.shadow_catcher()) tracer.catcher_irradiance = catcher_irradiance(scene);
    const PinholeCamera& cam = scene.camera();
    const int64_t n = int64_t(cam.width()) * cam.height();
    for (int64_t k = 0; k < max_samples; ++k) {
        const int64_t pix = k % n, s = k / n;
        tracer.trace_camera_sample(int(pix % cam.width()), int(pix / cam.width()), int(s));
    }
    return out;
}

}  // namespace internal

}  // namespace brdfkit
