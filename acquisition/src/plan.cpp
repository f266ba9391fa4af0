// plan.cpp — measurement planner: geometry sets, reachability, ordering, plan file I/O.
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/text.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

namespace brdfkit {
namespace {

double path_time(const std::vector<GonioPose>& poses, const std::vector<size_t>& order, const PlanMotion& m) {
    double t = 0;
    GonioPose prev = m.home;
    for (size_t i : order) {
        t += move_time_s(prev, poses[i], m);
        prev = poses[i];
    }
    return t;
}

// Nearest neighbour from home, then 2-opt on the open path with home fixed in front.
std::vector<size_t> optimise_order(const std::vector<GonioPose>& poses, const PlanMotion& m, int max_passes) {
    const size_t n = poses.size();
    std::vector<size_t> order;
    order.reserve(n);
    std::vector<char> used(n, 0);
    GonioPose cur = m.home;
    for (size_t k = 0; k < n; ++k) {
        size_t best = n;
        double best_t = std::numeric_limits<double>::infinity();
        for (size_t j = 0; j < n; ++j) {
            if (used[j]) continue;
            const double t = move_time_s(cur, poses[j], m);
            if (t < best_t) best_t = t, best = j;  // strict <: ties keep the earlier index (deterministic)
        }
        used[best] = 1;
        order.push_back(best);
        cur = poses[best];
    }
    // Node p of the path: 0 = home, p ≥ 1 = poses[order[p − 1]].
    auto pose_at = [&](size_t p) -> const GonioPose& { return p == 0 ? m.home : poses[order[p - 1]]; };
    for (int pass = 0; pass < max_passes; ++pass) {
        bool improved = false;
        for (size_t i = 1; i + 1 <= n; ++i) {
            for (size_t j = i + 1; j <= n; ++j) {
                // Reverse path nodes i..j: edges (i−1, i) and (j, j+1) become (i−1, j) and (i, j+1).
                const GonioPose& a = pose_at(i - 1);
                const GonioPose& b = pose_at(i);
                const GonioPose& c = pose_at(j);
                double before = move_time_s(a, b, m), after = move_time_s(a, c, m);
                if (j < n) {
                    const GonioPose& d = pose_at(j + 1);
                    before += move_time_s(c, d, m);
                    after += move_time_s(b, d, m);
                }
                if (after < before - 1e-9) {
                    std::reverse(order.begin() + static_cast<std::ptrdiff_t>(i - 1),
                                 order.begin() + static_cast<std::ptrdiff_t>(j));
                    improved = true;
                }
            }
        }
        if (!improved) break;
    }
    return order;
}

bool label_ok(const std::string& label) {
    return label.find_first_of(",\"\r\n") == std::string::npos;
}

std::string fmt_deg(double rad) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.9f", rad * kDegPerRad);
    return buf;
}

// A finite decimal number, the whole field. Not core's parse_double, which also accepts a
// leading '+': serialize_plan never writes one, and plan files with one have always been refused.
bool parse_finite(std::string_view s, double& v) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(v);
}

double angle_between(const Vec3d& a, const Vec3d& b) {
    return 2 * std::atan2(length(a - b), length(a + b));
}

}  // namespace

PlanMotion plan_motion_from(const GonioSimOptions& sim) {
    PlanMotion m;
    m.axes[static_cast<int>(GonioAxis::Light)] = sim.arm;
    m.axes[static_cast<int>(GonioAxis::Detector)] = sim.arm;
    m.axes[static_cast<int>(GonioAxis::Tilt)] = sim.tilt;
    m.axes[static_cast<int>(GonioAxis::Rotation)] = sim.rotation;
    m.home = sim.home;
    return m;
}

PlanMotion default_plan_motion() { return plan_motion_from(GonioSimOptions{}); }

double move_time_s(const GonioPose& a, const GonioPose& b, const PlanMotion& motion) {
    double t = 0;
    for (GonioAxis axis : kGonioAxes)
        t = std::max(t, trapezoidal_move_time(std::abs(b[axis] - a[axis]), motion.axes[static_cast<int>(axis)]));
    return t;
}

double MeasurementPlan::coverage() const {
    const size_t total = positions.size() + unreachable.size();
    return total == 0 ? 1.0 : double(positions.size()) / double(total);
}

const char* to_string(PlanKind kind) {
    switch (kind) {
        case PlanKind::Uniform: return "uniform";
        case PlanKind::MultiAngle: return "multiangle";
        case PlanKind::MirrorDense: return "mirror-dense";
    }
    return "?";
}

Result<PlanKind> parse_plan_kind(std::string_view name) {
    for (PlanKind k : {PlanKind::Uniform, PlanKind::MultiAngle, PlanKind::MirrorDense})
        if (name == to_string(k)) return k;
    return unexpected(ErrorCode::InvalidArgument, "unknown plan kind '" + std::string(name) +
                                                      "' (expected uniform, multiangle or mirror-dense)");
}

std::vector<GeometryRequest> multiangle_geometries() {
    struct Entry {
        double incidence, aspecular;
    };
    static constexpr Entry kSet[] = {{45, -15}, {45, 15}, {45, 25}, {45, 45}, {45, 75}, {45, 110},
                                     {15, -45}, {15, -15}, {15, 15}, {15, 45}, {15, 80}};
    std::vector<GeometryRequest> out;
    for (const Entry& e : kSet) {
        char label[32];
        std::snprintf(label, sizeof label, "%gas%g", e.incidence, e.aspecular);
        out.push_back({aspecular_coords(e.incidence * kRadPerDeg, e.aspecular * kRadPerDeg), label});
    }
    return out;
}

Result<std::vector<GeometryRequest>> grid_geometries(const PlanOptions& o) {
    const bool mirror = o.kind == PlanKind::MirrorDense;
    if (o.kind == PlanKind::MultiAngle)
        return unexpected(ErrorCode::InvalidArgument, "plan kind multiangle has no grid");
    if (o.n_sigma < 2 || o.n_sigma > kMaxPlanAxisNodes || o.n_vartheta < 2 || o.n_vartheta > kMaxPlanAxisNodes ||
        o.n_phi < 1 || o.n_phi > kMaxPlanAxisNodes)
        return unexpected(ErrorCode::InvalidArgument,
                          "plan grid " + std::to_string(o.n_sigma) + "x" + std::to_string(o.n_vartheta) + "x" +
                              std::to_string(o.n_phi) + " is outside [2, " + std::to_string(kMaxPlanAxisNodes) +
                              "] nodes per axis (phi: [1, ...])");
    if (!(o.max_sigma > 0 && o.max_sigma < kPi / 2) || !(o.max_theta_o > 0 && o.max_theta_o < kPi / 2) ||
        (mirror && !(o.mirror_max_vartheta > 0 && o.mirror_max_vartheta <= kPi)))
        return unexpected(ErrorCode::InvalidArgument,
                          "plan grid limits out of range: max sigma and max theta_o must be in (0°, 90°), the "
                          "mirror-dense vartheta range in (0°, 180°]");
    // The same node maps as the BRDF tables: the square warp puts ϑ nodes densely near the mirror.
    const TableAxis sig{o.n_sigma, o.max_sigma, AxisWarp::Linear};
    const TableAxis var{o.n_vartheta, mirror ? o.mirror_max_vartheta : kPi, AxisWarp::Square};
    const TableAxis phi{std::max(o.n_phi, 2), kPi, AxisWarp::Linear};
    const double cos_max = std::cos(o.max_theta_o);
    const char prefix = mirror ? 'm' : 'u';
    std::vector<GeometryRequest> out;
    for (int is = 0; is < sig.count; ++is) {
        for (int iv = 0; iv < var.count; ++iv) {
            // σ = 0 (ωi on the normal) and ϑ = 0 (the mirror direction): φ does not change the
            // geometry (isotropy about the normal / φ undefined), so one φ only.
            const bool singular = is == 0 || iv == 0;
            const int np = singular ? 1 : o.n_phi;
            for (int ip = 0; ip < np; ++ip) {
                const SpecularCoordsd c{sig.node(is), var.node(iv), o.n_phi == 1 ? 0.0 : phi.node(ip)};
                if (!(cos_theta_o(c) > cos_max)) continue;  // outside the reflection domain
                char label[48];
                std::snprintf(label, sizeof label, "%c-s%d-v%d-p%d", prefix, is, iv, ip);
                out.push_back({c, label});
            }
        }
    }
    return out;
}

double motor_time_lower_bound_s(const std::vector<GonioPose>& poses, const PlanMotion& motion) {
    // Prim's algorithm on the complete graph {home} ∪ poses, O(n²) time and O(n) memory.
    const size_t n = poses.size() + 1;
    auto node = [&](size_t i) -> const GonioPose& { return i == 0 ? motion.home : poses[i - 1]; };
    std::vector<double> dist(n, std::numeric_limits<double>::infinity());
    std::vector<char> in_tree(n, 0);
    dist[0] = 0;
    double total = 0;
    for (size_t k = 0; k < n; ++k) {
        size_t u = n;
        for (size_t i = 0; i < n; ++i)
            if (!in_tree[i] && (u == n || dist[i] < dist[u])) u = i;
        in_tree[u] = 1;
        total += dist[u];
        for (size_t i = 0; i < n; ++i)
            if (!in_tree[i]) dist[i] = std::min(dist[i], move_time_s(node(u), node(i), motion));
    }
    return total;
}

Result<MeasurementPlan> plan_from_geometries(const std::vector<GeometryRequest>& geometries,
                                             const GonioKinematics& kinematics, const PlanMotion& motion,
                                             const PlanOptions& options) {
    if (geometries.size() > kMaxPlanPositions)
        return unexpected(ErrorCode::InvalidArgument, "plan has " + std::to_string(geometries.size()) +
                                                          " geometries, more than the limit of " +
                                                          std::to_string(kMaxPlanPositions));
    MeasurementPlan plan;
    plan.kind = "custom";
    std::vector<GonioPose> poses;
    for (const GeometryRequest& g : geometries) {
        if (!label_ok(g.label))
            return unexpected(ErrorCode::InvalidArgument,
                              "plan geometry label '" + g.label + "' contains a comma, quote or line break");
        const SpecularCoordsd& c = g.coords;
        if (!std::isfinite(c.sigma) || !std::isfinite(c.vartheta) || !std::isfinite(c.phi))
            return unexpected(ErrorCode::InvalidArgument, "plan geometry '" + g.label + "' has non-finite coordinates");
        const DirectionPair<double> want = from_specular(c);
        if (!(want.wi.z > 0) || !(want.wo.z > 0)) {
            plan.unreachable.push_back({c, g.label, "below or on the horizon (θi or θo ≥ 90°)"});
            continue;
        }
        auto pose = kinematics.inverse(want, motion.home, options.azimuth);
        if (!pose) {
            plan.unreachable.push_back({c, g.label, pose.error().message});
            continue;
        }
        poses.push_back(*pose);
        plan.positions.push_back({c, kinematics.forward(*pose), *pose, 0.0, g.label});
    }
    std::vector<size_t> given(poses.size());
    for (size_t i = 0; i < given.size(); ++i) given[i] = i;
    plan.motor_time_given_order_s = path_time(poses, given, motion);
    plan.motor_time_lower_bound_s = motor_time_lower_bound_s(poses, motion);
    if (options.optimise_order && !poses.empty()) {
        const std::vector<size_t> order = optimise_order(poses, motion, options.max_2opt_passes);
        // Keep the given order if the heuristic did not beat it (cannot happen often, but cheap).
        if (path_time(poses, order, motion) < plan.motor_time_given_order_s) {
            std::vector<PlannedGeometry> reordered;
            reordered.reserve(order.size());
            for (size_t i : order) reordered.push_back(plan.positions[i]);
            plan.positions = std::move(reordered);
        }
    }
    GonioPose prev = motion.home;
    for (PlannedGeometry& p : plan.positions) {
        p.move_s = move_time_s(prev, p.pose, motion);
        plan.motor_time_s += p.move_s;
        prev = p.pose;
    }
    return plan;
}

Result<MeasurementPlan> make_plan(const PlanOptions& options, const GonioKinematics& kinematics,
                                  const PlanMotion& motion) {
    std::vector<GeometryRequest> geoms;
    if (options.kind == PlanKind::MultiAngle) {
        geoms = multiangle_geometries();
    } else {
        auto grid = grid_geometries(options);
        if (!grid) return unexpected(grid.error());
        geoms = std::move(*grid);
    }
    auto plan = plan_from_geometries(geoms, kinematics, motion, options);
    if (plan) plan->kind = to_string(options.kind);
    return plan;
}

std::string serialize_plan(const MeasurementPlan& plan) {
    nlohmann::json h;
    h["kind"] = plan.kind;
    h["positions"] = plan.positions.size();
    h["unreachable"] = plan.unreachable.size();
    h["motor_time_s"] = plan.motor_time_s;
    h["motor_time_given_order_s"] = plan.motor_time_given_order_s;
    h["motor_time_lower_bound_s"] = plan.motor_time_lower_bound_s;
    std::string out = "# brdfkit-plan v1 " + h.dump() + "\n";
    out += "index,label,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi,light,detector,tilt,rotation,move_s\n";
    size_t index = 0;
    for (const PlannedGeometry& p : plan.positions) {
        const auto& wi = p.dirs.wi;
        const auto& wo = p.dirs.wo;
        const double vals[] = {std::atan2(std::hypot(wi.x, wi.y), wi.z), std::atan2(wi.y, wi.x),
                               std::atan2(std::hypot(wo.x, wo.y), wo.z), std::atan2(wo.y, wo.x),
                               p.coords.sigma, p.coords.vartheta, p.coords.phi,
                               p.pose.light, p.pose.detector, p.pose.tilt, p.pose.rotation};
        out += std::to_string(index++) + "," + p.label;
        for (double v : vals) out += "," + fmt_deg(v);
        char buf[48];
        std::snprintf(buf, sizeof buf, ",%.9f\n", p.move_s);
        out += buf;
    }
    for (const UnreachableGeometry& u : plan.unreachable) {
        std::string reason = u.reason;
        std::replace(reason.begin(), reason.end(), '\n', ' ');
        std::replace(reason.begin(), reason.end(), '\r', ' ');
        out += "# unreachable," + u.label + "," + fmt_deg(u.coords.sigma) + "," + fmt_deg(u.coords.vartheta) + "," +
               fmt_deg(u.coords.phi) + "," + reason + "\n";
    }
    return out;
}

Result<void> write_plan(const MeasurementPlan& plan, const std::filesystem::path& file) {
    for (const auto& p : plan.positions)
        if (!label_ok(p.label))
            return unexpected(ErrorCode::InvalidArgument, "cannot write plan " + file.string() + ": label '" +
                                                              p.label + "' contains a comma, quote or line break");
    return write_file_atomic(file, serialize_plan(plan));
}

namespace {

// "plan NAME line N: WHAT", for a line that breaks the format.
Error malformed_line(const std::string& name, size_t line_no, const std::string& what) {
    return Error{ErrorCode::Malformed, "plan " + name + " line " + std::to_string(line_no) + ": " + what};
}

struct PlanCounts {
    size_t positions = 0, unreachable = 0;
};

// Line 1, "# brdfkit-plan v1 {...}": the plan's kind and given-order motor time go into `plan`;
// returns the counts the rest of the file must have.
Result<PlanCounts> parse_plan_header(std::string_view first, const std::string& name, MeasurementPlan& plan) {
    auto bad = [&](const std::string& what) { return malformed_line(name, 1, what); };
    constexpr std::string_view kMagic = "# brdfkit-plan ";
    if (!first.empty() && first.back() == '\r') first.remove_suffix(1);
    if (first.substr(0, kMagic.size()) != kMagic) return bad("not a brdfkit plan (expected '# brdfkit-plan v1 {...}')");
    first.remove_prefix(kMagic.size());
    if (first.substr(0, 3) != "v1 ") return bad("unsupported plan version (this build reads v1)");
    first.remove_prefix(3);
    const nlohmann::json h = nlohmann::json::parse(first, nullptr, /*allow_exceptions=*/false);
    if (h.is_discarded() || !h.is_object()) return bad("header is not a JSON object");
    if (!h.contains("kind") || !h["kind"].is_string()) return bad("header lacks a string 'kind'");
    if (!h.contains("positions") || !h["positions"].is_number_unsigned() || !h.contains("unreachable") ||
        !h["unreachable"].is_number_unsigned())
        return bad("header lacks non-negative integer 'positions' and 'unreachable' counts");
    if (!h.contains("motor_time_given_order_s") || !h["motor_time_given_order_s"].is_number())
        return bad("header lacks a number 'motor_time_given_order_s'");
    plan.kind = h["kind"].get<std::string>();
    PlanCounts want{h["positions"].get<size_t>(), h["unreachable"].get<size_t>()};
    plan.motor_time_given_order_s = h["motor_time_given_order_s"].get<double>();
    if (want.positions > kMaxPlanPositions || want.unreachable > kMaxPlanPositions)
        return unexpected(ErrorCode::LimitExceeded, "plan " + name + " line 1: header counts exceed the limit of " +
                                                        std::to_string(kMaxPlanPositions));
    return want;
}

constexpr std::string_view kUnreachablePrefix = "# unreachable,";

// "# unreachable,LABEL,SIGMA,VARTHETA,PHI,REASON" (degrees; the reason runs to the line's end).
Result<UnreachableGeometry> parse_unreachable_line(std::string_view line, const std::string& name, size_t line_no) {
    auto bad = [&](const std::string& what) { return malformed_line(name, line_no, what); };
    const std::vector<std::string_view> f = split(line.substr(kUnreachablePrefix.size()), ',');
    if (f.size() < 5) return bad("unreachable line needs label,sigma,vartheta,phi,reason");
    UnreachableGeometry u;
    u.label = std::string(f[0]);
    double v[3];
    for (int k = 0; k < 3; ++k)
        if (!parse_finite(f[size_t(k) + 1], v[k])) return bad("unreachable line: bad number '" + std::string(f[size_t(k) + 1]) + "'");
    u.coords = {v[0] * kRadPerDeg, v[1] * kRadPerDeg, v[2] * kRadPerDeg};
    // The reason runs to the end of the line and may itself contain commas.
    const size_t reason_at = kUnreachablePrefix.size() + f[0].size() + f[1].size() + f[2].size() + f[3].size() + 4;
    u.reason = std::string(line.substr(reason_at));
    if (u.reason.empty()) return bad("unreachable line has an empty reason");
    return u;
}

// Position row `index`: its 14 columns, a pose the machine accepts, and directions and (σ, ϑ, φ)
// that agree with the pose (move_s is the caller's: it depends on the row before).
Result<PlannedGeometry> parse_position_row(std::string_view line, size_t index, const std::string& name,
                                           size_t line_no, const GonioKinematics& kinematics) {
    auto bad = [&](const std::string& what) { return malformed_line(name, line_no, what); };
    constexpr double kTol = 1e-6;  // rad; the file holds 1e-9° ≈ 2e-11 rad
    const std::vector<std::string_view> f = split(line, ',');
    if (f.size() != 14) return bad("expected 14 columns, found " + std::to_string(f.size()));
    if (f[0] != std::to_string(index)) return bad("index '" + std::string(f[0]) + "', expected " + std::to_string(index));
    if (f[1].find('"') != std::string_view::npos) return bad("label contains a quote");
    double v[12];
    static constexpr const char* kCols[] = {"theta_i", "phi_i",  "theta_o",  "phi_o", "sigma",    "vartheta",
                                            "phi",     "light",  "detector", "tilt",  "rotation", "move_s"};
    for (int k = 0; k < 12; ++k)
        if (!parse_finite(f[size_t(k) + 2], v[k]))
            return bad(std::string("column ") + kCols[k] + ": '" + std::string(f[size_t(k) + 2]) + "' is not a finite number");
    PlannedGeometry p;
    p.label = std::string(f[1]);
    const DirectionPair<double> dirs{spherical_direction(v[0] * kRadPerDeg, v[1] * kRadPerDeg),
                                     spherical_direction(v[2] * kRadPerDeg, v[3] * kRadPerDeg)};
    p.coords = {v[4] * kRadPerDeg, v[5] * kRadPerDeg, v[6] * kRadPerDeg};
    p.pose = {v[7] * kRadPerDeg, v[8] * kRadPerDeg, v[9] * kRadPerDeg, v[10] * kRadPerDeg};
    if (auto ok = kinematics.check_pose(p.pose); !ok) return bad("pose refused: " + ok.error().message);
    p.dirs = kinematics.forward(p.pose);
    const double err_dirs = std::max(angle_between(p.dirs.wi, dirs.wi), angle_between(p.dirs.wo, dirs.wo));
    if (!(err_dirs <= kTol))
        return bad("the pose does not produce the stored directions (off by " + fmt_deg(err_dirs) + "°)");
    // The stored directions must be the stored (σ, ϑ, φ) (up to the isotropy φ → −φ; φ is
    // meaningless on the singular lines σ = 0 and ϑ = 0).
    const SpecularCoordsd got = to_specular(p.dirs.wi, p.dirs.wo);
    double err = std::max(std::abs(got.sigma - p.coords.sigma), std::abs(got.vartheta - p.coords.vartheta));
    if (std::sin(got.sigma) * std::sin(got.vartheta) > 1e-6)
        err = std::max(err, std::abs(fold_phi(got.phi) - fold_phi(p.coords.phi)) * std::sin(got.vartheta));
    if (!(err <= kTol)) return bad("directions and (sigma, vartheta, phi) disagree (off by " + fmt_deg(err) + "°)");
    return p;
}

}  // namespace

Result<MeasurementPlan> parse_plan(std::string_view text, const std::string& name, const GonioKinematics& kinematics,
                                   const PlanMotion& motion) {
    // Count before splitting so a file of empty lines cannot make us allocate per byte.
    const auto newlines = size_t(std::count(text.begin(), text.end(), '\n'));
    if (newlines > kMaxPlanPositions * 2 + 2)
        return unexpected(ErrorCode::LimitExceeded, "plan " + name + " has " + std::to_string(newlines) +
                                                        " lines, more than the limit for " +
                                                        std::to_string(kMaxPlanPositions) + " positions");
    std::vector<std::string_view> lines = split(text, '\n');
    if (!lines.empty() && lines.back().empty()) lines.pop_back();
    MeasurementPlan plan;
    if (lines.empty()) return malformed_line(name, 1, "empty file (expected '# brdfkit-plan v1 {...}')");
    auto want = parse_plan_header(lines[0], name, plan);
    if (!want) return want.error();
    constexpr std::string_view kHeader =
        "index,label,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi,light,detector,tilt,rotation,move_s";
    if (lines.size() < 2) return malformed_line(name, 2, "missing the column header line");
    std::string_view hdr = lines[1];
    if (!hdr.empty() && hdr.back() == '\r') hdr.remove_suffix(1);
    if (hdr != kHeader) return malformed_line(name, 2, "column header must be '" + std::string(kHeader) + "'");
    GonioPose prev = motion.home;
    std::vector<GonioPose> poses;
    for (size_t li = 2; li < lines.size(); ++li) {
        const size_t line_no = li + 1;
        std::string_view line = lines[li];
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (line.substr(0, kUnreachablePrefix.size()) == kUnreachablePrefix) {
            auto u = parse_unreachable_line(line, name, line_no);
            if (!u) return u.error();
            plan.unreachable.push_back(std::move(*u));
            continue;
        }
        if (line.empty()) return malformed_line(name, line_no, "empty line");
        if (line[0] == '#') continue;  // other comments are allowed
        if (!plan.unreachable.empty()) return malformed_line(name, line_no, "position row after the unreachable lines");
        auto p = parse_position_row(line, poses.size(), name, line_no, kinematics);
        if (!p) return p.error();
        p->move_s = move_time_s(prev, p->pose, motion);
        plan.motor_time_s += p->move_s;
        prev = p->pose;
        poses.push_back(p->pose);
        plan.positions.push_back(std::move(*p));
        if (plan.positions.size() > kMaxPlanPositions)
            return unexpected(ErrorCode::LimitExceeded, "plan " + name + " has more than " +
                                                            std::to_string(kMaxPlanPositions) + " positions");
    }
    if (plan.positions.size() != want->positions || plan.unreachable.size() != want->unreachable)
        return malformed_line(name, lines.size(),
                              "header announces " + std::to_string(want->positions) + " positions and " +
                                  std::to_string(want->unreachable) + " unreachable, the file has " +
                                  std::to_string(plan.positions.size()) + " and " +
                                  std::to_string(plan.unreachable.size()));
    plan.motor_time_lower_bound_s = motor_time_lower_bound_s(poses, motion);
    return plan;
}

Result<MeasurementPlan> read_plan(const std::filesystem::path& file, const GonioKinematics& kinematics,
                                  const PlanMotion& motion) {
    // A v1 row is < 300 bytes; 64 MiB holds far more than kMaxPlanPositions of them.
    auto bytes = read_file_bytes(file, uint64_t(64) << 20);
    if (!bytes) return unexpected(bytes.error());
    return parse_plan(*bytes, file.string(), kinematics, motion);
}

}  // namespace brdfkit
