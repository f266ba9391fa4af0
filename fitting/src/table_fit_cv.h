// table_fit_cv.h (internal to fitting/) — the smoothness of stage 2 chosen by K-fold
// cross-validation on the training samples (docs/fitting.md, "Regularisation chosen by the
// data").
#pragma once
#include <brdfkit/fitting/analytic_fit.h>
#include <brdfkit/fitting/fit_samples.h>
#include <brdfkit/fitting/table_fit.h>

namespace brdfkit::internal {

// The samples at `indices` of `s` (every band).
FitSamples subset_fit_samples(const FitSamples& s, std::span<const size_t> indices);

// For each factor of o.cv.smoothness_factors, the K-fold cross-validated cost of fitting one
// band with λ times that factor; the factor chosen (the minimum, refined by a parabola through it
// and its neighbours in log factor). With too few samples for the folds the factor is 1 and the
// report says why.
SmoothnessChoice choose_smoothness(const FitSamples& s, const AnalyticPrior& prior, const TableFitOptions& o);

}  // namespace brdfkit::internal
