// gonio_sim_motion.cpp — the simulated gonio's axes (gonio_sim.h): trapezoidal moves on the
// virtual clock, the arm-separation check along both arms' trajectories, the refusals of a move
// (not homed, busy, beyond travel) and the mechanical faults (a limit switch part way, lost steps).
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/core/angles.h>

#include "gonio_sim_internal.h"

#include <algorithm>
#include <cmath>

namespace brdfkit {

using internal::gonio_sim::fmt_deg;
using internal::gonio_sim::upper;

double GonioSimulator::Axis::position(double t) const {
    if (t >= t0 + duration) return target;
    const double d = target - start;
    const double s = trapezoidal_travelled(d, dynamics, t - t0);
    return start + (d >= 0 ? s : -s);
}

void GonioSimulator::update(double now) {
    for (int i = 0; i < kGonioAxisCount; ++i) {
        Axis& a = axes_[i];
        if (now < a.end_time()) continue;
        if (a.homing) {
            a.homing = false;
            a.homed = true;
        }
        if (a.limit_hit) {
            a.limit_hit = false;
            a.homed = false;  // a limit switch stop loses the reference
            push_error(104, std::string("Limit switch hit;") + upper(scpi_name(GonioAxis(i))) + " stopped at " +
                                fmt_deg(a.target) + " deg, re-home");
        }
    }
}

bool GonioSimulator::separation_ok_during(int moving_axis, double target, double now, double& worst) const {
    const int light = int(GonioAxis::Light), det = int(GonioAxis::Detector);
    Axis cand = axes_[moving_axis];
    cand.start = cand.position(now);
    cand.target = target;
    cand.t0 = now;
    cand.duration = trapezoidal_move_time(target - cand.start, cand.dynamics);
    const Axis& other = axes_[moving_axis == light ? det : light];
    const double end = std::max(cand.end_time(), other.end_time());
    worst = INFINITY;
    // Sampled along the whole of both trajectories; with equal arm dynamics the minimum is at an
    // end point anyway (the separation changes monotonically), the samples cover retargeting.
    constexpr int kSamples = 512;
    for (int k = 0; k <= kSamples; ++k) {
        const double t = now + (end - now) * k / kSamples;
        const double l = moving_axis == light ? cand.position(t) : other.position(t);
        const double d = moving_axis == light ? other.position(t) : cand.position(t);
        worst = std::min(worst, l - d);
    }
    return worst >= kinematics_.config().min_arm_separation - 1e-12;
}

void GonioSimulator::start_move(int axis, double target) {
    const double now = clock_->now_s();
    Axis& a = axes_[axis];
    const std::string name = upper(scpi_name(GonioAxis(axis)));
    const AxisLimits& lim = kinematics_.config().limits(GonioAxis(axis));
    if (!std::isfinite(target) || std::abs(target) > 720 * kRadPerDeg)
        return push_error(-222, "Data out of range;" + name + " target is not an angle");
    if (!a.homed) return push_error(101, "Axis not homed;" + name + ", send HOMe first");
    if (now < a.end_time()) return push_error(105, "Axis busy;" + name + " is still moving");
    if (!lim.contains(target))
        return push_error(102, "Target beyond travel limit;" + name + " " + fmt_deg(target) + " deg outside [" +
                                   fmt_deg(lim.min) + ", " + fmt_deg(lim.max) + "]");
    const bool arm = axis == int(GonioAxis::Light) || axis == int(GonioAxis::Detector);
    double worst = 0;
    if (arm && !separation_ok_during(axis, target, now, worst))
        return push_error(103, "Arm separation violated;light-detector would reach " + fmt_deg(worst) +
                                   " deg, minimum " + fmt_deg(kinematics_.config().min_arm_separation));
    double actual = target;
    bool limit_hit = false;
    const double from = a.position(now);
    std::uniform_real_distribution<double> u(0, 1);
    if (faults_.fire(SimFault::LimitHit) && target != from) {
        // A limit switch trips part way (a misplaced switch, a cable snag): the axis stops there.
        actual = from + (0.3 + 0.6 * u(rng_)) * (target - from);
        limit_hit = true;
    } else if (faults_.fire(SimFault::LostSteps)) {
        // The stepper loses steps: the encoder (POS?) shows where it really is.
        double err = (0.05 + 0.45 * u(rng_)) * kRadPerDeg * (u(rng_) < 0.5 ? -1 : 1);
        if (axis == int(GonioAxis::Light) && err < 0) err = -err;    // lose steps away from the
        if (axis == int(GonioAxis::Detector) && err > 0) err = -err;  // other arm, not into it
        actual = std::clamp(target + err, lim.min, lim.max);
    }
    a.start = from;
    a.target = actual;
    a.t0 = now;
    a.duration = trapezoidal_move_time(actual - from, a.dynamics);
    a.limit_hit = limit_hit;
    a.homing = false;
}

bool GonioSimulator::busy_unlocked() const {
    const double now = clock_->now_s();
    if (now < slot_end_s_) return true;
    for (const Axis& a : axes_)
        if (now < a.end_time()) return true;
    return false;
}

double GonioSimulator::motion_end_unlocked() const {
    double end = std::max(clock_->now_s(), slot_end_s_);
    for (const Axis& a : axes_) end = std::max(end, a.end_time());
    return end;
}

}  // namespace brdfkit
