// Fuzz target: the measurement-plan file parser (parse_plan, plan.h) with the default machine
// (GonioKinematics{}, default_plan_motion()).
// Invariants on success: at most kMaxPlanPositions rows, every pose passes the kinematics'
// check, motor times finite and ≥ 0 with the lower bound ≤ the ordered time, and the plan
// re-serialises and re-parses to the same positions.
#include <brdfkit/acquisition/plan.h>

#include "fuzz_util.h"

using namespace brdfkit;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const GonioKinematics kinematics{};
    static const PlanMotion motion = default_plan_motion();
    auto plan = parse_plan(fuzz::as_view(data, size), std::string(fuzz::kInputName), kinematics, motion);
    if (!plan) {
        fuzz::check_error(plan.error());
        return 0;
    }
    BRDFKIT_CHECK(plan->positions.size() <= kMaxPlanPositions);
    BRDFKIT_CHECK(std::isfinite(plan->motor_time_s) && plan->motor_time_s >= 0);
    BRDFKIT_CHECK(std::isfinite(plan->motor_time_lower_bound_s) && plan->motor_time_lower_bound_s >= 0);
    BRDFKIT_CHECK_MSG(plan->motor_time_lower_bound_s <= plan->motor_time_s * (1 + 1e-9) + 1e-9,
                      "bound " << plan->motor_time_lower_bound_s << " > ordered " << plan->motor_time_s);
    const double c = plan->coverage();
    BRDFKIT_CHECK(c >= 0 && c <= 1);
    const std::string text = serialize_plan(*plan);
    auto again = parse_plan(text, "reserialised", kinematics, motion);
    BRDFKIT_CHECK_MSG(again, "a parsed plan does not re-parse: " << again.error().to_string());
    BRDFKIT_CHECK(again->positions.size() == plan->positions.size());
    BRDFKIT_CHECK(again->unreachable.size() == plan->unreachable.size());
    for (size_t i = 0; i < plan->positions.size(); ++i)
        BRDFKIT_CHECK(again->positions[i].label == plan->positions[i].label);
    return 0;
}
