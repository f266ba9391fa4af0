#include <brdfkit/data_formats/merl.h>
#include <brdfkit/data_formats/file_io.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace brdfkit {
namespace {

constexpr Logger kLog("data_formats");
constexpr size_t kMerlFileBytes = 12 + size_t(3 * kMerlBins) * sizeof(double);
static_assert(std::endian::native == std::endian::little, "MERL files are little-endian");

// Highest elevation-from-zenith that table nodes are evaluated at; beyond it (and below the
// horizon) the value at this angle is carried outward.
const double kMaxTabulatedTheta = 89.5 * kPi / 180;

// Fractional bin coordinate of `x` (in bin units) for one axis: returns the lower bin and the
// weight of the upper one. Clamped axes hold their edge values.
struct AxisSpan {
    int lo, hi;
    double t;
};
AxisSpan clamped_span(double x, int n) {
    if (!(x > 0)) return {0, 0, 0};
    if (x >= n - 1) return {n - 1, n - 1, 0};
    const int lo = int(x);
    return {lo, lo + 1, x - lo};
}
AxisSpan periodic_span(double x, int n) {
    double f = std::floor(x);
    const double t = x - f;
    int lo = int(f) % n;
    if (lo < 0) lo += n;
    return {lo, (lo + 1) % n, t};
}

Vec3d lift_above(const Vec3d& w) {
    if (spherical_theta(w) <= kMaxTabulatedTheta) return w;
    return spherical_direction(kMaxTabulatedTheta, spherical_phi(w));
}

}  // namespace

const char* to_string(MerlPositions p) { return p == MerlPositions::Edge ? "edge" : "center"; }

Result<MerlPositions> parse_merl_positions(std::string_view name) {
    if (name == "center" || name == "centre") return MerlPositions::Center;
    if (name == "edge") return MerlPositions::Edge;
    return unexpected(ErrorCode::InvalidArgument,
                      "MERL bin positions '" + std::string(name) + "': expected 'center' or 'edge'");
}

MerlBrdf::MerlBrdf() : stored_(size_t(3 * kMerlBins), -1.0) {}

Result<MerlBrdf> MerlBrdf::from_stored(std::vector<double> stored) {
    if (stored.size() != size_t(3 * kMerlBins))
        return unexpected(ErrorCode::InvalidArgument,
                          "MERL data needs " + std::to_string(3 * kMerlBins) + " values, got " +
                              std::to_string(stored.size()));
    for (size_t k = 0; k < stored.size(); ++k)
        if (!std::isfinite(stored[k]))
            return unexpected(ErrorCode::InvalidArgument,
                              "MERL value " + std::to_string(k) + " (channel " + std::to_string(k / kMerlBins) +
                                  ") is not finite");
    MerlBrdf m;
    m.stored_ = std::move(stored);
    return m;
}

HalfDiffCoords<double> MerlBrdf::bin_position(int i_theta_h, int i_theta_d, int i_phi_d,
                                              MerlPositions positions) {
    const double o = positions == MerlPositions::Center ? 0.5 : 0.0;
    const double uh = (i_theta_h + o) / kMerlThetaH;
    return {kPi / 2 * uh * uh, (i_theta_d + o) * (kPi / 2) / kMerlThetaD,
            (i_phi_d + o) * kPi / kMerlPhiD};
}

Rgb MerlBrdf::eval(const Vec3d& wi, const Vec3d& wo, MerlPositions positions, bool* measured) const {
    const HalfDiffCoords<double> hd = to_half_diff(wi, wo);
    double phi_d = hd.phi_d;
    if (phi_d < 0) phi_d += kPi;  // reciprocity: φd and φd + π are the same geometry
    const double o = positions == MerlPositions::Center ? 0.5 : 0.0;
    const double xh = std::sqrt(std::max(0.0, hd.theta_h) / (kPi / 2)) * kMerlThetaH - o;
    const double xd = hd.theta_d / (kPi / 2) * kMerlThetaD - o;
    const double xp = phi_d / kPi * kMerlPhiD - o;
    const AxisSpan sh = clamped_span(xh, kMerlThetaH), sd = clamped_span(xd, kMerlThetaD),
                   sp = periodic_span(xp, kMerlPhiD);
    double sum[3] = {0, 0, 0}, wsum[3] = {0, 0, 0};
    for (int corner = 0; corner < 8; ++corner) {
        const int dh = corner & 1, dd = (corner >> 1) & 1, dp = (corner >> 2) & 1;
        const double w = (dh ? sh.t : 1 - sh.t) * (dd ? sd.t : 1 - sd.t) * (dp ? sp.t : 1 - sp.t);
        if (w <= 0) continue;
        const int64_t bin = bin_index(dh ? sh.hi : sh.lo, dd ? sd.hi : sd.lo, dp ? sp.hi : sp.lo);
        for (int c = 0; c < 3; ++c) {
            const double v = stored_[size_t(c * kMerlBins + bin)];
            if (v < 0) continue;
            sum[c] += w * v * kMerlScale[c];
            wsum[c] += w;
        }
    }
    bool all = true;
    double f[3];
    for (int c = 0; c < 3; ++c) {
        if (wsum[c] > 0) {
            f[c] = sum[c] / wsum[c];
        } else {
            f[c] = 0;
            all = false;
        }
    }
    if (measured) *measured = all;
    return {f[0], f[1], f[2]};
}

MerlBrdf::Stats MerlBrdf::stats() const {
    Stats s;
    int64_t counted[3] = {0, 0, 0};
    for (int64_t bin = 0; bin < kMerlBins; ++bin) {
        bool all = true;
        for (int c = 0; c < 3; ++c) {
            const double v = bin_value(c, bin);
            if (v < 0) {
                all = false;
                continue;
            }
            s.max[c] = std::max(s.max[c], v);
            s.mean[c] += v;
            ++counted[c];
        }
        if (all) ++s.measured_bins;
    }
    for (int c = 0; c < 3; ++c) s.mean[c] = counted[c] ? s.mean[c] / double(counted[c]) : 0;
    return s;
}

bool looks_like_merl(std::string_view bytes) {
    if (bytes.size() < 12) return false;
    int32_t dims[3];
    std::memcpy(dims, bytes.data(), 12);
    return dims[0] == kMerlThetaH && dims[1] == kMerlThetaD && dims[2] == kMerlPhiD &&
           bytes.size() == kMerlFileBytes;
}

Result<MerlBrdf> parse_merl(std::string_view bytes, std::string_view name) {
    const std::string file(name);
    if (bytes.size() < 12)
        return unexpected(ErrorCode::Malformed, file + ": truncated MERL file (" + std::to_string(bytes.size()) +
                                                    " bytes, the dimension header alone needs 12)");
    int32_t dims[3];
    std::memcpy(dims, bytes.data(), 12);
    if (__builtin_bswap32(uint32_t(dims[0])) == uint32_t(kMerlThetaH) &&
        __builtin_bswap32(uint32_t(dims[1])) == uint32_t(kMerlThetaD) &&
        __builtin_bswap32(uint32_t(dims[2])) == uint32_t(kMerlPhiD))
        return unexpected(ErrorCode::Unsupported,
                          file + ": MERL dimensions are 90x90x180 byte-swapped: a big-endian file; MERL files "
                                 "are little-endian (int32 dimensions and doubles)");
    if (dims[0] != kMerlThetaH || dims[1] != kMerlThetaD || dims[2] != kMerlPhiD) {
        // The same bin count in another shape is a valid but unsupported layout. The product is
        // taken in double: int64 overflows for large int32 dimensions (fuzz finding, UBSan);
        // a double product can equal kMerlBins only when the exact product does.
        const double product = double(dims[0]) * double(dims[1]) * double(dims[2]);
        const ErrorCode code = product == double(kMerlBins) ? ErrorCode::Unsupported : ErrorCode::Malformed;
        return unexpected(code, file + ": MERL dimensions " + std::to_string(dims[0]) + "x" +
                                    std::to_string(dims[1]) + "x" + std::to_string(dims[2]) +
                                    ", expected 90x90x180 (theta_h x theta_d x phi_d)");
    }
    if (bytes.size() != kMerlFileBytes)
        return unexpected(ErrorCode::Malformed,
                          file + ": MERL file is " + std::to_string(bytes.size()) + " bytes, expected " +
                              std::to_string(kMerlFileBytes) + " (12-byte header + 3 x 1458000 doubles)" +
                              (bytes.size() < kMerlFileBytes ? ": truncated" : ": trailing bytes"));
    std::vector<double> stored(size_t(3 * kMerlBins));
    std::memcpy(stored.data(), bytes.data() + 12, stored.size() * sizeof(double));
    for (size_t k = 0; k < stored.size(); ++k)
        if (!std::isfinite(stored[k])) {
            const int64_t bin = int64_t(k) % kMerlBins;
            return unexpected(ErrorCode::Malformed,
                              file + ": value of channel " + std::to_string(k / size_t(kMerlBins)) +
                                  " at bin (theta_h " + std::to_string(bin / (kMerlThetaD * kMerlPhiD)) +
                                  ", theta_d " + std::to_string(bin / kMerlPhiD % kMerlThetaD) + ", phi_d " +
                                  std::to_string(bin % kMerlPhiD) + ") is not finite");
        }
    return MerlBrdf::from_stored(std::move(stored));
}

Result<MerlBrdf> read_merl(const std::filesystem::path& file) {
    auto bytes = read_file_bytes(file, kMerlFileBytes + 1);
    if (!bytes) {
        if (bytes.error().code == ErrorCode::LimitExceeded)
            return unexpected(ErrorCode::Malformed, file.string() + ": larger than a MERL file (" +
                                                        std::to_string(kMerlFileBytes) + " bytes)");
        return bytes.error();
    }
    return parse_merl(*bytes, file.string());
}

Result<void> write_merl(const MerlBrdf& merl, const std::filesystem::path& file) {
    std::string bytes(kMerlFileBytes, '\0');
    const int32_t dims[3] = {kMerlThetaH, kMerlThetaD, kMerlPhiD};
    std::memcpy(bytes.data(), dims, 12);
    std::memcpy(bytes.data() + 12, merl.stored().data(), merl.stored().size() * sizeof(double));
    return write_file_atomic(file, bytes);
}

MerlBrdf merl_from_function(const BrdfFunction& f, MerlPositions positions) {
    MerlBrdf m;
    for (int ih = 0; ih < kMerlThetaH; ++ih)
        for (int id = 0; id < kMerlThetaD; ++id)
            for (int ip = 0; ip < kMerlPhiD; ++ip) {
                const DirectionPair<double> d = from_half_diff(MerlBrdf::bin_position(ih, id, ip, positions));
                const int64_t bin = MerlBrdf::bin_index(ih, id, ip);
                if (d.wi.z <= 0 || d.wo.z <= 0) continue;  // stays unmeasured
                const Rgb v = f(d.wi, d.wo);
                m.set_bin_value(0, bin, v.r);
                m.set_bin_value(1, bin, v.g);
                m.set_bin_value(2, bin, v.b);
            }
    return m;
}

namespace {

// Shared node loop of merl_to_table and tabulate_function: `fn` fills 3 values at a geometry
// and says whether they are valid there.
Result<BrdfTable> tabulate_rgb(const TableGrid& grid, nlohmann::json metadata,
                               const ProgressCallback& progress, TableInterpolation interpolation,
                               const std::function<bool(const Vec3d&, const Vec3d&, Rgb&)>& fn) {
    std::vector<float> values(size_t(grid.node_count() * 3));
    int64_t fallbacks = 0, unfilled = 0;
    for (int is = 0; is < grid.sigma.count; ++is) {
        for (int iv = 0; iv < grid.vartheta.count; ++iv)
            for (int ip = 0; ip < grid.phi.count; ++ip) {
                const SpecularCoordsd c{grid.sigma.node(is), grid.vartheta.node(iv), grid.phi.node(ip)};
                const DirectionPair<double> d = from_specular(c);
                const Vec3d wi = lift_above(d.wi);
                Vec3d wo = lift_above(d.wo);
                Rgb v;
                bool ok = fn(wi, wo, v);
                // Unmeasured near the horizon: step the view up until data is found.
                for (double theta = 85; !ok && theta >= 0; theta -= 5) {
                    const double t = theta * kPi / 180;
                    if (spherical_theta(wo) <= t) continue;
                    wo = spherical_direction(t, spherical_phi(wo));
                    ok = fn(wi, wo, v);
                    ++fallbacks;
                }
                if (!ok) {
                    v = {0, 0, 0};
                    ++unfilled;
                }
                const int64_t k = ((int64_t(is) * grid.vartheta.count + iv) * grid.phi.count + ip) * 3;
                values[size_t(k)] = float(std::max(0.0, v.r));
                values[size_t(k + 1)] = float(std::max(0.0, v.g));
                values[size_t(k + 2)] = float(std::max(0.0, v.b));
            }
        if (progress) progress({"tabulating", is + 1, grid.sigma.count});
    }
    if (unfilled) kLog.warning(str(unfilled, " table nodes had no data anywhere along their view azimuth; set to 0"));
    metadata["nodes_extrapolated_from_higher_view"] = fallbacks;
    metadata["nodes_without_data"] = unfilled;
    return BrdfTable::create(grid, rgb_bands(), std::move(values), std::move(metadata), interpolation);
}

}  // namespace

Result<BrdfTable> merl_to_table(const MerlBrdf& merl, const TableGrid& grid, MerlPositions positions,
                                const ProgressCallback& progress, TableInterpolation interpolation) {
    nlohmann::json meta = {{"source_format", "MERL"}, {"merl_positions", to_string(positions)},
                           {"resampling", "trilinear in (sqrt theta_h, theta_d, phi_d) bin space"}};
    return tabulate_rgb(grid, std::move(meta), progress, interpolation, [&](const Vec3d& wi, const Vec3d& wo, Rgb& v) {
        bool measured = false;
        v = merl.eval(wi, wo, positions, &measured);
        return measured;
    });
}

Result<BrdfTable> tabulate_function(const BrdfFunction& f, const TableGrid& grid, nlohmann::json metadata,
                                    const ProgressCallback& progress, TableInterpolation interpolation) {
    return tabulate_rgb(grid, std::move(metadata), progress, interpolation, [&](const Vec3d& wi, const Vec3d& wo, Rgb& v) {
        v = f(wi, wo);
        return std::isfinite(v.r) && std::isfinite(v.g) && std::isfinite(v.b);
    });
}

Result<MerlBrdf> table_to_merl(const BrdfTable& table, MerlPositions positions) {
    if (table.band_count() != 3)
        return unexpected(ErrorCode::InvalidArgument,
                          "MERL export needs a 3-band (RGB) table; this one has " +
                              std::to_string(table.band_count()) + " bands (reduce it to rgb first)");
    return merl_from_function(
        [&](const Vec3d& wi, const Vec3d& wo) {
            float v[3];
            table.eval(to_specular(wi, wo), std::span<float>(v, 3));
            return Rgb{v[0], v[1], v[2]};
        },
        positions);
}

}  // namespace brdfkit
