// plan.h — measurement plans for the gonioreflectometer: which geometries to measure (a uniform
// grid in (σ, ϑ, φ), the car-paint multi-angle set, a grid dense near the mirror direction, or a
// caller's list), the gonio pose for each, which ones the machine cannot reach and why, and an
// order of the positions that keeps the motor time short. Plans are written to and read from a
// small CSV text file so `brdfkit plan` and `brdfkit capture` can hand them over.
//
// Units: angles in radians in memory, degrees in the file; times in seconds.
//
// Motor time model (move_time_s): all four axes start together and each runs its own
// rest-to-rest trapezoidal profile (trapezoidal_move_time), so a move lasts as long as its
// slowest axis: T(a, b) = max over axes of T_axis(|b_axis − a_axis|). T is symmetric, zero for
// identical poses, and a metric (each T_axis is increasing and subadditive in distance).
//
// Ordering: the capture starts at the home pose. The planner builds a path home → p1 → … → pn by
// nearest neighbour under T, then improves it with 2-opt segment reversals (the first position
// after home stays a free choice; home stays first), bounded by PlanOptions::max_2opt_passes.
//
// Lower bound on the motor time: every visiting order is a Hamiltonian path through
// {home} ∪ positions, and every such path is a spanning tree of the complete graph on those
// nodes weighted by T. So no order can take less than the minimum spanning tree's weight
// (Prim, O(n²) time, O(n) memory). The bound needs no triangle inequality. It is the number
// against which the ordered motor time is judged (ordered ≤ given order, ordered ≥ bound).
//
// Plan file (text, UTF-8, '\n' line ends):
//   # brdfkit-plan v1 {"kind":"uniform","positions":N,"unreachable":M,"motor_time_s":...,
//                      "motor_time_given_order_s":...,"motor_time_lower_bound_s":...}
//   index,label,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi,light,detector,tilt,rotation,move_s
//   0,45as15,45.000000000,...                        (N rows in capture order; angles in degrees)
//   # unreachable,LABEL,SIGMA,VARTHETA,PHI,REASON    (M lines; degrees; REASON runs to line end)
// theta/phi_i/o are the spherical angles (sample frame) of the directions the pose produces;
// sigma/vartheta/phi the requested coordinates; move_s the time from the previous position (from
// home for row 0). Labels must not contain ',', '"' or line breaks.
#pragma once
#include <brdfkit/acquisition/gonio_kinematics.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/result.h>

#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace brdfkit {

struct GonioSimOptions;

// The dynamics of the four axes (indexed by GonioAxis) and where a capture starts.
struct PlanMotion {
    std::array<AxisDynamics, kGonioAxisCount> axes{};
    GonioPose home{};
};
// The simulator's dynamics and home pose (what the plan is ordered for by default).
PlanMotion plan_motion_from(const GonioSimOptions& sim);
PlanMotion default_plan_motion();  // plan_motion_from(GonioSimOptions{})

// Time of a simultaneous move of all axes from a to b, seconds (max over axes; see above).
double move_time_s(const GonioPose& a, const GonioPose& b, const PlanMotion& motion);

struct PlannedGeometry {
    SpecularCoordsd coords;      // requested (σ, ϑ, φ)
    DirectionPair<double> dirs;  // what the pose produces: forward(pose), sample frame
    GonioPose pose;
    double move_s = 0;  // motor time from the previous position (from home for the first)
    std::string label;
};

struct UnreachableGeometry {
    SpecularCoordsd coords;
    std::string label;
    std::string reason;  // the kinematics' message (separation zone, travel limit, ...)
};

struct MeasurementPlan {
    std::string kind;                        // "uniform", "multiangle", "mirror-dense", "file", ...
    std::vector<PlannedGeometry> positions;  // in capture order
    std::vector<UnreachableGeometry> unreachable;
    double motor_time_s = 0;              // sum of move_s in the stored order
    double motor_time_given_order_s = 0;  // the same in the order the geometries were generated
    double motor_time_lower_bound_s = 0;  // MST weight over home + positions (see above)

    // Fraction of requested geometries that are reachable, in [0, 1] (1 for an empty plan).
    double coverage() const;
};

enum class PlanKind { Uniform, MultiAngle, MirrorDense };
const char* to_string(PlanKind kind);  // "uniform", "multiangle", "mirror-dense"
[[nodiscard]] Result<PlanKind> parse_plan_kind(std::string_view name);

inline constexpr int kMaxPlanAxisNodes = 512;
inline constexpr size_t kMaxPlanPositions = 100000;

struct PlanOptions {
    PlanKind kind = PlanKind::Uniform;
    // Uniform grid: σ linear in [0, max_sigma], ϑ = π·u² (square warp, dense near the mirror),
    // φ linear in [0, π]. MirrorDense: the same but ϑ = mirror_max_vartheta·u².
    // Only geometries with θo < max_theta_o are kept (the reflection domain); σ = 0 and ϑ = 0
    // are singular lines where φ does not change the geometry, so they get a single φ = 0.
    int n_sigma = 10, n_vartheta = 12, n_phi = 8;
    double max_sigma = 85 * kRadPerDeg;
    double max_theta_o = 85 * kRadPerDeg;
    double mirror_max_vartheta = 10 * kRadPerDeg;
    // Isotropic: the sample rotation stays at home (any azimuth of the plane of incidence).
    AzimuthMode azimuth = AzimuthMode::Isotropic;
    bool optimise_order = true;
    int max_2opt_passes = 50;
};

// A geometry a caller wants measured.
struct GeometryRequest {
    SpecularCoordsd coords;
    std::string label;
};

// The car-paint multi-angle set: 45as-15, 45as15, 45as25, 45as45, 45as75, 45as110, 15as-45,
// 15as-15, 15as15, 15as45, 15as80 (aspecular_coords), labelled by those names.
std::vector<GeometryRequest> multiangle_geometries();

// The grid of PlanOptions (Uniform or MirrorDense), before reachability. Errors: InvalidArgument
// for counts outside [2, kMaxPlanAxisNodes] (n_phi ≥ 1) or angles out of range.
[[nodiscard]] Result<std::vector<GeometryRequest>> grid_geometries(const PlanOptions& options);

// Poses, unreachable list, order and motor times for the given geometries. Errors:
// InvalidArgument for more than kMaxPlanPositions geometries, non-finite coordinates or bad labels.
[[nodiscard]] Result<MeasurementPlan> plan_from_geometries(const std::vector<GeometryRequest>& geometries,
                                                           const GonioKinematics& kinematics,
                                                           const PlanMotion& motion, const PlanOptions& options);

[[nodiscard]] Result<MeasurementPlan> make_plan(const PlanOptions& options, const GonioKinematics& kinematics,
                                                const PlanMotion& motion);

// The weight of the minimum spanning tree over home + poses under move_time_s.
double motor_time_lower_bound_s(const std::vector<GonioPose>& poses, const PlanMotion& motion);

// Serialises as described above (full double precision is not needed: 1e-9° resolution).
std::string serialize_plan(const MeasurementPlan& plan);
[[nodiscard]] Result<void> write_plan(const MeasurementPlan& plan, const std::filesystem::path& file);

// Parses and validates a plan: every pose inside the travel limits and outside the separation
// zone (check_pose), forward(pose) equal to the stored directions and those to the stored
// (σ, ϑ, φ) within 1e-6 rad; move times and the lower bound are recomputed for `motion`, the
// given-order time is taken from the header. Errors (Malformed, naming the file and line):
// bad header or version, wrong column count, unparsable numbers, inconsistent geometry, a
// count that disagrees with the header; LimitExceeded above kMaxPlanPositions rows.
[[nodiscard]] Result<MeasurementPlan> parse_plan(std::string_view text, const std::string& name,
                                                 const GonioKinematics& kinematics, const PlanMotion& motion);
[[nodiscard]] Result<MeasurementPlan> read_plan(const std::filesystem::path& file, const GonioKinematics& kinematics,
                                                const PlanMotion& motion);

}  // namespace brdfkit
