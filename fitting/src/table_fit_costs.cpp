// table_fit_costs.cpp — the gradient check of the stage-2 residuals (table_fit.h, internal).
#include <brdfkit/fitting/table_fit.h>

#include "table_fit_costs.h"

#include <random>
#include <string>
#include <typeinfo>

namespace brdfkit::internal {

bool gradient_check_table_costs(int trials, uint64_t seed, double tolerance, std::string* log) {
    ceres::NumericDiffOptions nd;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-3, 3), w(0, 1);
    auto check = [&](const ceres::CostFunction& c, const double* const* x) {
        ceres::GradientChecker checker(&c, static_cast<const std::vector<const ceres::Manifold*>*>(nullptr), nd);
        // No ProbeResults of our own: its Eigen matrices are allocated inside libceres, whose
        // Eigen alignment settings need not match ours, so they must be freed there too (ASan
        // caught the mismatched aligned free).
        if (checker.Probe(x, tolerance, nullptr)) return true;
        if (log) *log = "ceres::GradientChecker: the hand-written Jacobian of a " + std::string(typeid(c).name()) +
                        " disagrees with numeric differentiation beyond " + std::to_string(tolerance);
        return false;
    };
    for (int trial = 0; trial < trials; ++trial) {
        const int n = 1 + trial % LogInterpCost::kMaxBlocks;
        const bool reciprocity = trial % 2 == 1;
        double a[LogInterpCost::kMaxBlocks], b[LogInterpCost::kMaxBlocks], x[LogInterpCost::kMaxBlocks];
        const double* px[LogInterpCost::kMaxBlocks];
        for (int k = 0; k < n; ++k) {
            a[k] = w(rng);
            b[k] = reciprocity ? w(rng) : 0;
            x[k] = u(rng);
            px[k] = &x[k];
        }
        const LogInterpCost cost(n, a, reciprocity ? b : nullptr, reciprocity ? 0.0 : 0.01, reciprocity ? 1e-3 : 1.0,
                                 u(rng), 1 + 9 * w(rng));
        if (!check(cost, px)) return false;
        double x3[3] = {u(rng), u(rng), u(rng)};
        const double* p3[3] = {&x3[0], &x3[1], &x3[2]};
        if (!check(SecondDifferenceCost(1 + w(rng), u(rng)), p3)) return false;
        if (!check(DifferenceCost(1 + w(rng), u(rng)), p3)) return false;
        if (!check(PriorCost(1 + w(rng), u(rng)), p3)) return false;
    }
    return true;
}

}  // namespace brdfkit::internal
