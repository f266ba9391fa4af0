// ceres_util.cpp — shared Ceres helpers (ceres_util.h).
#include "ceres_util.h"

#include <glog/logging.h>

#include <mutex>

namespace brdfkit::internal {

std::unique_ptr<ceres::LossFunction> make_loss(RobustLoss loss, double scale) {
    switch (loss) {
        case RobustLoss::None: return nullptr;
        case RobustLoss::Huber: return std::make_unique<ceres::HuberLoss>(scale);
        case RobustLoss::Cauchy: return std::make_unique<ceres::CauchyLoss>(scale);
    }
    return nullptr;
}

ceres::CallbackReturnType ProgressIterationCallback::operator()(const ceres::IterationSummary& summary) {
    if (progress_) progress_(Progress{stage_, summary.iteration, max_iterations_});
    return ceres::SOLVER_CONTINUE;
}

void quiet_ceres_logging() {
    static std::once_flag once;
    std::call_once(once, [] { FLAGS_stderrthreshold = google::GLOG_ERROR; FLAGS_minloglevel = google::GLOG_WARNING; });
}

std::string termination_name(const ceres::Solver::Summary& summary) {
    return ceres::TerminationTypeToString(summary.termination_type);
}

}  // namespace brdfkit::internal
