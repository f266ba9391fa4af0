#include <brdfkit/acquisition/gonio_kinematics.h>
#include <brdfkit/core/check.h>

#include <cmath>
#include <cstdio>

namespace brdfkit {

const char* to_string(SampleSlot slot) {
    return slot == SampleSlot::WhiteReference ? "white reference" : "sample";
}


namespace {

std::string deg(double rad) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f°", rad / kRadPerDeg);
    return buf;
}

}  // namespace

const char* scpi_name(GonioAxis axis) {
    switch (axis) {
        case GonioAxis::Light: return "LIGHt";
        case GonioAxis::Detector: return "DETector";
        case GonioAxis::Tilt: return "TILT";
        case GonioAxis::Rotation: return "ROTation";
    }
    return "?";
}

const char* to_string(GonioAxis axis) {
    switch (axis) {
        case GonioAxis::Light: return "light arm";
        case GonioAxis::Detector: return "detector arm";
        case GonioAxis::Tilt: return "tilt";
        case GonioAxis::Rotation: return "rotation";
    }
    return "?";
}

double& GonioPose::operator[](GonioAxis a) {
    switch (a) {
        case GonioAxis::Light: return light;
        case GonioAxis::Detector: return detector;
        case GonioAxis::Tilt: return tilt;
        case GonioAxis::Rotation: break;
    }
    return rotation;
}

double GonioPose::operator[](GonioAxis a) const { return const_cast<GonioPose&>(*this)[a]; }

std::string GonioPose::to_string() const {
    return "light " + deg(light) + " detector " + deg(detector) + " tilt " + deg(tilt) + " rotation " + deg(rotation);
}

const AxisLimits& GonioKinematicsConfig::limits(GonioAxis a) const {
    switch (a) {
        case GonioAxis::Light: return light;
        case GonioAxis::Detector: return detector;
        case GonioAxis::Tilt: return tilt;
        case GonioAxis::Rotation: break;
    }
    return rotation;
}

double trapezoidal_move_time(double distance, const AxisDynamics& dyn) {
    BRDFKIT_CHECK(dyn.max_velocity > 0 && dyn.acceleration > 0);
    const double d = std::abs(distance);
    const double v = dyn.max_velocity, a = dyn.acceleration;
    if (d >= v * v / a) return d / v + v / a;  // reaches v: accel v/a, cruise, decel v/a
    return 2 * std::sqrt(d / a);               // triangular: peak speed sqrt(d·a) < v
}

double trapezoidal_travelled(double distance, const AxisDynamics& dyn, double t) {
    const double d = std::abs(distance);
    const double total = trapezoidal_move_time(d, dyn);
    if (t <= 0) return 0;
    if (t >= total) return d;
    const double a = dyn.acceleration;
    // Accelerate for ta, then (maybe) cruise, then the mirror image of the acceleration.
    const double ta = std::min(dyn.max_velocity / a, total / 2);
    if (t <= ta) return 0.5 * a * t * t;
    if (t >= total - ta) {
        const double r = total - t;
        return d - 0.5 * a * r * r;
    }
    return 0.5 * a * ta * ta + a * ta * (t - ta);
}

GonioKinematics::GonioKinematics(GonioKinematicsConfig config) : config_(config) {
    for (GonioAxis a : kGonioAxes) BRDFKIT_CHECK(config_.limits(a).min <= config_.limits(a).max);
    BRDFKIT_CHECK(config_.min_arm_separation >= 0);
}

DirectionPair<double> GonioKinematics::forward(const GonioPose& p) const {
    const double st = std::sin(p.tilt), ct = std::cos(p.tilt);
    const double sp = std::sin(p.rotation), cp = std::cos(p.rotation);
    // Mount-frame direction of an arm at α, then the spin: ω_sample = R_z(−ψ) · u.
    auto arm = [&](double alpha) {
        const double sa = std::sin(alpha), ca = std::cos(alpha);
        const Vec3d u{sa, -st * ca, ct * ca};
        return Vec3d{cp * u.x + sp * u.y, -sp * u.x + cp * u.y, u.z};
    };
    return {arm(p.light), arm(p.detector)};
}

Result<void> GonioKinematics::check_pose(const GonioPose& p) const {
    for (GonioAxis a : kGonioAxes) {
        const double v = p[a];
        const AxisLimits& lim = config_.limits(a);
        if (!std::isfinite(v))
            return unexpected(ErrorCode::InvalidArgument, std::string(to_string(a)) + " position is not finite");
        if (!lim.contains(v))
            return unexpected(ErrorCode::InvalidArgument, std::string(to_string(a)) + " at " + deg(v) +
                                                              " is outside its travel [" + deg(lim.min) + ", " +
                                                              deg(lim.max) + "]");
    }
    const double sep = arm_separation(p);
    if (sep < config_.min_arm_separation - 1e-12)
        return unexpected(ErrorCode::InvalidArgument,
                          "arm separation " + deg(sep) + " (light " + deg(p.light) + " − detector " + deg(p.detector) +
                              ") is inside the minimum " + deg(config_.min_arm_separation) +
                              ": the arm housings would collide");
    return {};
}

Result<GonioPose> GonioKinematics::inverse(const DirectionPair<double>& dirs, const GonioPose& current,
                                           AzimuthMode mode) const {
    const Vec3d* v[2] = {&dirs.wi, &dirs.wo};
    const char* names[2] = {"ωi", "ωo"};
    for (int k = 0; k < 2; ++k) {
        const Vec3d& w = *v[k];
        if (!std::isfinite(w.x) || !std::isfinite(w.y) || !std::isfinite(w.z))
            return unexpected(ErrorCode::InvalidArgument, std::string(names[k]) + " is not finite");
        if (std::abs(length(w) - 1) > 1e-6)
            return unexpected(ErrorCode::InvalidArgument,
                              std::string(names[k]) + " " + w.to_string() + " is not a unit vector");
        if (w.z <= 0)
            return unexpected(ErrorCode::InvalidArgument, std::string(names[k]) + " " + w.to_string() +
                                                              " is on or below the sample's horizon");
    }
    const Vec3d wi = normalize(dirs.wi), wo = normalize(dirs.wo);
    const double gamma = angle_between(wi, wo);
    if (gamma < config_.min_arm_separation)
        return unexpected(ErrorCode::InvalidArgument,
                          "geometry unreachable: ωi and ωo are " + deg(gamma) + " apart, inside the arm-separation zone (" +
                              deg(config_.min_arm_separation) + " minimum; the arm housings collide near retro-reflection)");

    // The arm plane is the plane through ωi and ωo; its normal, oriented so the light arm is on
    // the +α side, is lab +Z = (sin ψ cos τ, cos ψ cos τ, sin τ) in the sample frame.
    const Vec3d m = normalize(cross(wo, wi));  // |ωo × ωi| = sin γ ≥ sin(min separation) > 0
    GonioPose pose;
    pose.tilt = std::atan2(m.z, std::hypot(m.x, m.y));
    const double psi = std::atan2(m.x, m.y);
    const double st = std::sin(pose.tilt), ct = std::cos(pose.tilt);
    const double sp = std::sin(psi), cp = std::cos(psi);
    // Back into the mount frame (u = R_z(ψ) ω) and read α in the arm plane's basis:
    // e1 = (1, 0, 0) carries sin α, e2 = (0, −sin τ, cos τ) carries cos α.
    auto alpha = [&](const Vec3d& w) {
        const Vec3d u{cp * w.x - sp * w.y, sp * w.x + cp * w.y, w.z};
        return std::atan2(u.x, -st * u.y + ct * u.z);
    };
    pose.light = alpha(wi);
    pose.detector = alpha(wo);

    const AxisLimits& rot = config_.rotation;
    if (mode == AzimuthMode::Isotropic && rot.contains(current.rotation) && std::isfinite(current.rotation)) {
        // Spinning the sample about its normal spins the pair about the normal: θi, θo and Δφ are
        // unchanged, so an isotropic sample does not need the rotation axis to move at all.
        pose.rotation = current.rotation;
    } else {
        // ψ + 2πk nearest the current rotation, inside the travel.
        const double ref = std::isfinite(current.rotation) ? current.rotation : 0.0;
        double best = psi;
        double best_cost = INFINITY;
        for (int k = -2; k <= 2; ++k) {
            const double cand = psi + 2 * kPi * k;
            if (!rot.contains(cand)) continue;
            const double cost = std::abs(cand - ref);
            if (cost < best_cost) {
                best_cost = cost;
                best = cand;
            }
        }
        pose.rotation = best;
    }
    if (auto ok = check_pose(pose); !ok)
        return unexpected(ErrorCode::InvalidArgument, "geometry unreachable: " + ok.error().message);
    return pose;
}

}  // namespace brdfkit
