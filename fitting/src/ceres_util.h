// ceres_util.h — private to fitting/src: the Ceres pieces both stages share (robust loss
// objects, a progress-reporting iteration callback, one place that silences glog's console
// output). Ceres headers stay in fitting/src (docs/design.md: third-party headers only in src/).
#pragma once
#include <brdfkit/core/progress.h>
#include <brdfkit/fitting/fit_samples.h>

#include <ceres/ceres.h>

#include <functional>
#include <memory>
#include <string>

namespace brdfkit::internal {

// nullptr for RobustLoss::None (Ceres' plain squared loss). `scale` in units of σ_y.
std::unique_ptr<ceres::LossFunction> make_loss(RobustLoss loss, double scale);

// Reports every solver iteration as Progress{stage, iteration, max_iterations}; never stops the
// solve (returns SOLVER_CONTINUE).
class ProgressIterationCallback final : public ceres::IterationCallback {
  public:
    ProgressIterationCallback(ProgressCallback progress, std::string stage, int max_iterations)
        : progress_(std::move(progress)), stage_(std::move(stage)), max_iterations_(max_iterations) {}
    ceres::CallbackReturnType operator()(const ceres::IterationSummary& summary) override;

  private:
    ProgressCallback progress_;
    std::string stage_;
    int max_iterations_;
};

// Ceres 2.1 logs through glog; its INFO/WARNING lines would reach the CLI's stderr unasked.
// Called before every solve: raises glog's stderr threshold to ERROR once per process.
void quiet_ceres_logging();

// "CONVERGENCE", "NO_CONVERGENCE", ... for reports.
std::string termination_name(const ceres::Solver::Summary& summary);

}  // namespace brdfkit::internal
