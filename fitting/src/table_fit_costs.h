// table_fit_costs.h — private to fitting/src: the residuals of stage 2 (table_fit.h), with
// hand-written Jacobians. Why by hand: a data residual touches 1–8 distinct unknowns (tied nodes
// on the singular lines merge corners), a count only known at run time, and the derivatives are
// one line each. tests/fitting/table_fit_test.cpp checks every one with ceres::GradientChecker.
#pragma once
#include <ceres/ceres.h>

#include <cmath>

namespace brdfkit::internal {

// r = s·(log(Σ_k a_k e^{x_k} + ea) − log(Σ_k b_k e^{x_k} + eb) − y), one scalar unknown per block.
// Data residual: b = 0, eb = 1. Reciprocity: a = the node, b = its reciprocal's corners.
class LogInterpCost final : public ceres::CostFunction {
  public:
    static constexpr int kMaxBlocks = 9;
    LogInterpCost(int n, const double* a, const double* b, double ea, double eb, double y, double s)
        : n_(n), ea_(ea), eb_(eb), y_(y), s_(s) {
        set_num_residuals(1);
        for (int k = 0; k < n; ++k) {
            a_[k] = a ? a[k] : 0.0;
            b_[k] = b ? b[k] : 0.0;
            mutable_parameter_block_sizes()->push_back(1);
        }
    }
    bool Evaluate(double const* const* x, double* r, double** jac) const override {
        double e[kMaxBlocks];
        double sa = ea_, sb = eb_;
        for (int k = 0; k < n_; ++k) {
            e[k] = std::exp(x[k][0]);
            sa += a_[k] * e[k];
            sb += b_[k] * e[k];
        }
        if (!(sa > 0) || !(sb > 0)) return false;
        r[0] = s_ * (std::log(sa) - std::log(sb) - y_);
        if (jac)
            for (int k = 0; k < n_; ++k)
                if (jac[k]) jac[k][0] = s_ * e[k] * (a_[k] / sa - b_[k] / sb);
        return std::isfinite(r[0]);
    }
    // The residual's scale s (IRLS re-weights data residuals between solves).
    double scale() const { return s_; }
    void set_scale(double s) { s_ = s; }

  private:
    int n_;
    double a_[kMaxBlocks], b_[kMaxBlocks];
    double ea_, eb_, y_, s_;
};

// r = c·(x0 − 2 x1 + x2 − d): with d the same difference of the prior's log, the penalty falls
// on the table's departure from the prior, not on the lobe shapes the prior already carries.
class SecondDifferenceCost final : public ceres::SizedCostFunction<1, 1, 1, 1> {
  public:
    explicit SecondDifferenceCost(double c, double d = 0) : c_(c), d_(d) {}
    bool Evaluate(double const* const* x, double* r, double** jac) const override {
        r[0] = c_ * (x[0][0] - 2 * x[1][0] + x[2][0] - d_);
        if (jac) {
            if (jac[0]) jac[0][0] = c_;
            if (jac[1]) jac[1][0] = -2 * c_;
            if (jac[2]) jac[2][0] = c_;
        }
        return true;
    }

  private:
    double c_, d_;
};

// r = c·(x1 − x0 − d)
class DifferenceCost final : public ceres::SizedCostFunction<1, 1, 1> {
  public:
    explicit DifferenceCost(double c, double d = 0) : c_(c), d_(d) {}
    bool Evaluate(double const* const* x, double* r, double** jac) const override {
        r[0] = c_ * (x[1][0] - x[0][0] - d_);
        if (jac) {
            if (jac[0]) jac[0][0] = -c_;
            if (jac[1]) jac[1][0] = c_;
        }
        return true;
    }

  private:
    double c_, d_;
};

// r = s·(x − p)
class PriorCost final : public ceres::SizedCostFunction<1, 1> {
  public:
    PriorCost(double s, double p) : s_(s), p_(p) {}
    bool Evaluate(double const* const* x, double* r, double** jac) const override {
        r[0] = s_ * (x[0][0] - p_);
        if (jac && jac[0]) jac[0][0] = s_;
        return true;
    }

  private:
    double s_, p_;
};

}  // namespace brdfkit::internal
