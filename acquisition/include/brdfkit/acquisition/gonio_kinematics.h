// gonio_kinematics.h — the geometry of brdfkit's gonioreflectometer: which axes it has, how a
// pose of those axes maps to the illumination and view directions in the sample frame (forward
// kinematics) and back (inverse), its travel limits, the minimum light/detector arm separation,
// and the trapezoidal motion profile of its axes. Pure maths, shared by the driver (gonio.h) and
// the simulator (gonio_sim.h). All angles in radians; speeds in rad/s, accelerations in rad/s².
//
// The machine (see docs/gonio.md for a drawing):
//   * Lab frame: Z up. The LIGHT arm and the DETECTOR arm rotate about the vertical lab axis Z in
//     the horizontal plane through the sample; an arm at angle α points along (cos α, sin α, 0).
//     Both arms ride on one ring, so they cannot pass each other: the light arm is always on the
//     +α side, light − detector ≥ the minimum separation.
//   * The sample stands on a cradle at the centre: at rest its normal points along lab +X (α = 0).
//     TILT τ turns the sample about the horizontal lab Y axis, lifting the normal out of the arm
//     plane to (cos τ, 0, sin τ). ROTATION ψ spins the sample about its own normal (innermost).
//   * Sample frame (normal +z) at τ = ψ = 0: x = lab Y, y = lab Z, z = lab X. An arm at α then
//     sees the sample-frame direction (sin α, −sin τ cos α, cos τ cos α) before the spin ψ, so
//     cos θ = cos τ · cos α.
//
// Why these axes: an isotropic BRDF has three degrees of freedom (θi, θo, Δφ). Two arms in one
// plane fix only the angle γ between ωi and ωo; the tilt lifts the normal out of that plane and
// so sets θi and θo independently, for every Δφ — the arm plane is the plane through ωi and ωo,
// and the tilt is the angle between that plane and the sample's tangent plane. Light arm,
// detector arm and tilt alone reach the whole isotropic domain outside the separation zone; the
// sample rotation ψ additionally sets the absolute azimuth of the plane of incidence, so an exact
// (ωi, ωo) pair — anisotropic samples, or a camera that needs a given azimuth — is reachable too.
// An out-of-plane detector arm would do the same but puts a second heavy axis on a moving arm.
//
// Minimum arm separation (default 5°): the arms' housings (about 40 mm wide at 0.5 m radius,
// 4.6°) collide near retro-reflection, and a detector in front of the source shadows the sample.
// The angle between the arms equals the angle γ between ωi and ωo, so the unreachable zone is
// {angle(ωi, ωo) < 5°} — the retro-reflection cone. Such geometries are reported, not approached.
#pragma once
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/result.h>

#include <array>
#include <string>

namespace brdfkit {

// What the sample changer puts in the beam: the sample under test or the white reference tile
// (a Lambertian standard) beside it.
enum class SampleSlot { Sample, WhiteReference };
const char* to_string(SampleSlot slot);  // "sample", "white reference"

enum class GonioAxis { Light = 0, Detector = 1, Tilt = 2, Rotation = 3 };
inline constexpr int kGonioAxisCount = 4;
inline constexpr std::array<GonioAxis, 4> kGonioAxes = {GonioAxis::Light, GonioAxis::Detector, GonioAxis::Tilt,
                                                        GonioAxis::Rotation};

// The SCPI mnemonic's long form: "LIGHt", "DETector", "TILT", "ROTation".
const char* scpi_name(GonioAxis axis);
// Lower-case name for messages: "light arm", "detector arm", "tilt", "rotation".
const char* to_string(GonioAxis axis);

// Axis positions, radians. light/detector: arm angles α about lab Z from lab +X; tilt τ; rotation ψ.
struct GonioPose {
    double light = 0, detector = 0, tilt = 0, rotation = 0;

    double& operator[](GonioAxis a);
    double operator[](GonioAxis a) const;
    std::string to_string() const;  // "light 45.000° detector -30.000° tilt 0.000° rotation 0.000°"
};

// Closed interval of travel, radians.
struct AxisLimits {
    double min = 0, max = 0;
    bool contains(double v, double tolerance = 1e-12) const { return v >= min - tolerance && v <= max + tolerance; }
};

// Acceleration-limited motion: accelerate at `acceleration` to `max_velocity`, cruise, decelerate.
struct AxisDynamics {
    double max_velocity = 0;  // rad/s, > 0
    double acceleration = 0;  // rad/s², > 0
};

// Time to travel |distance| from rest to rest: trapezoidal profile T = d/v + v/a when d ≥ v²/a,
// triangular T = 2·sqrt(d/a) otherwise. 0 for distance 0.
double trapezoidal_move_time(double distance, const AxisDynamics& dynamics);
// Distance covered after time t ∈ [0, T] of that move (0 before, |distance| after).
double trapezoidal_travelled(double distance, const AxisDynamics& dynamics, double t);

struct GonioKinematicsConfig {
    AxisLimits light{-95 * kRadPerDeg, 95 * kRadPerDeg};
    AxisLimits detector{-95 * kRadPerDeg, 95 * kRadPerDeg};
    AxisLimits tilt{-90 * kRadPerDeg, 90 * kRadPerDeg};
    AxisLimits rotation{-185 * kRadPerDeg, 185 * kRadPerDeg};
    double min_arm_separation = 5 * kRadPerDeg;  // light − detector ≥ this

    const AxisLimits& limits(GonioAxis a) const;
};

// How inverse() may use the sample rotation.
enum class AzimuthMode {
    Exact,      // reach the given (ωi, ωo) exactly (rotation chosen nearest the current one)
    Isotropic,  // any azimuth of the plane of incidence will do: keep the rotation where it is
};

class GonioKinematics {
  public:
    explicit GonioKinematics(GonioKinematicsConfig config = {});

    // (ωi toward the light, ωo toward the detector) in the sample frame, unit vectors. Defined for
    // every pose; directions with z ≤ 0 mean that arm is behind the sample.
    DirectionPair<double> forward(const GonioPose& pose) const;

    // A pose that puts the light at ωi and the detector at ωo (sample frame; unit vectors, z > 0).
    // `current` picks among equivalent solutions (the rotation nearest the current one; in
    // Isotropic mode the rotation is kept). Errors (InvalidArgument, message says why): not unit
    // or not finite, below or on the horizon, inside the arm-separation zone (states the angle
    // between ωi and ωo and the minimum), or a solution outside the travel limits (names the axis).
    [[nodiscard]] Result<GonioPose> inverse(const DirectionPair<double>& dirs, const GonioPose& current = {},
                                            AzimuthMode mode = AzimuthMode::Exact) const;

    // Whether the pose is inside every travel limit and outside the separation zone. Errors:
    // InvalidArgument naming the axis, the value and the range (degrees), or the separation.
    [[nodiscard]] Result<void> check_pose(const GonioPose& pose) const;

    // light − detector, radians (the angle between ωi and ωo for in-range arms).
    static double arm_separation(const GonioPose& pose) { return pose.light - pose.detector; }

    const GonioKinematicsConfig& config() const { return config_; }

  private:
    GonioKinematicsConfig config_;
};

}  // namespace brdfkit
