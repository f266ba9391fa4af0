// fit_validation.cpp — the held-out metrics of fit_brdf (fit_validation.h).
#include "fit_validation.h"

#include <brdfkit/core/color.h>
#include <brdfkit/core/statistics.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace brdfkit::internal {
namespace {

double pooled_rmse(const std::vector<double>& sum_sq, const std::vector<size_t>& count) {
    double s = 0;
    size_t n = 0;
    for (size_t b = 0; b < sum_sq.size(); ++b) {
        s += sum_sq[b];
        n += count[b];
    }
    return n ? std::sqrt(s / double(n)) : 0;
}

// The truth's value per band at held-out sample i (zeros without a truth).
std::array<double, 3> truth_at(const AnalyticBrdf* truth, const FitSamples& s, size_t i) {
    std::array<double, 3> f = {0, 0, 0};
    if (truth) {
        const Rgb t = truth->eval(s.wi[i], s.wo[i]);
        f = {t.r, t.g, t.b};
    }
    return f;
}

// Relative errors summarised as their median and 95th percentile (ranks ⌊q·n⌋).
RelativeError relative_error_of(std::vector<double> errors) {
    RelativeError r;
    r.values = int64_t(errors.size());
    r.median = quantile(errors, 0.5);
    r.p95 = quantile(std::move(errors), 0.95);
    return r;
}

}  // namespace

SamplePredictor table_predictor(const BrdfTable& table) {
    return [&table, values = std::vector<float>(size_t(table.band_count()))](
               const FitSamples& s, size_t i, std::span<double> out) mutable {
        table.eval(s.coords[i], std::span<float>(values));
        for (size_t b = 0; b < values.size(); ++b) out[b] = values[b];
    };
}

SamplePredictor analytic_predictor(const AnalyticPrior& model) {
    return [&model](const FitSamples& s, size_t i, std::span<double> out) { model.eval(s.wi[i], s.wo[i], out); };
}

SamplePredictor truth_predictor(const AnalyticBrdf& truth) {
    return [&truth](const FitSamples& s, size_t i, std::span<double> out) {
        const Rgb f = truth.eval(s.wi[i], s.wo[i]);
        out[0] = f.r, out[1] = f.g, out[2] = f.b;
    };
}

FitValidation::FitValidation(const SampleSet& set, const FitSamples& held_out, std::vector<double> eps,
                             const AnalyticBrdf* truth, std::optional<BandColor> color)
    : set_(set), held_out_(held_out), eps_(std::move(eps)), truth_(truth), color_(std::move(color)) {}

LogRmse FitValidation::log_rmse(const FitSamples& s, const SamplePredictor& predict) const {
    const size_t nb = eps_.size();
    std::vector<double> model(nb);
    std::vector<double> sum(nb, 0.0);
    std::vector<size_t> count(nb, 0);
    double cos_weighted_sum = 0, cos_weights = 0;
    for (size_t i = 0; i < s.size(); ++i) {
        predict(s, i, model);
        for (size_t b = 0; b < nb; ++b) {
            const double r = log_compress(model[b], eps_[b]) - s.y_at(i, int(b));
            sum[b] += r * r;
            ++count[b];
            cos_weighted_sum += s.wo[i].z * r * r;
            cos_weights += s.wo[i].z;
        }
    }
    LogRmse out;
    for (size_t b = 0; b < nb; ++b) out.per_band.push_back(count[b] ? std::sqrt(sum[b] / double(count[b])) : 0);
    out.cosine_weighted = cos_weights > 0 ? std::sqrt(cos_weighted_sum / cos_weights) : 0;
    out.pooled = pooled_rmse(sum, count);
    return out;
}

AboveFloor FitValidation::above_floor(const SamplePredictor& predict) const {
    const size_t nb = eps_.size();
    std::vector<double> model(nb);
    double sum = 0;
    size_t all = 0;
    std::vector<double> relative, relative_to_truth;
    for (size_t i = 0; i < held_out_.size(); ++i) {
        predict(held_out_, i, model);
        const Sample& sample = set_.samples[held_out_.source_index[i]];
        const std::array<double, 3> truth = truth_at(truth_, held_out_, i);
        for (size_t b = 0; b < nb; ++b) {
            ++all;
            const double e = eps_[b], m = model[b];
            if (truth_ && truth[b] > 3 * e) relative_to_truth.push_back(std::abs(m - truth[b]) / truth[b]);
            const double f = sample.f[b];
            if (!(f > 3 * e)) continue;
            const double r = log_compress(m, e) - held_out_.y_at(i, int(b));
            sum += r * r;
            relative.push_back(std::abs(m - f) / f);
        }
    }
    AboveFloor a;
    a.log_rmse = relative.empty() ? 0 : std::sqrt(sum / double(relative.size()));
    a.fraction = all ? double(relative.size()) / double(all) : 0;
    a.heldout = relative_error_of(std::move(relative));
    a.truth = relative_error_of(std::move(relative_to_truth));
    return a;
}

double FitValidation::multi_angle_max_delta_e00(const CoordsPredictor& at, std::vector<MultiAngleColor>* out) const {
    std::vector<double> model(eps_.size());
    double worst = 0;
    for (const MultiAngleGeometry& g : multi_angle_geometries()) {
        const DirectionPair<double> d = from_specular(g.coords);
        const Rgb f = truth_->eval(d.wi, d.wo);
        const double reference[3] = {f.r, f.g, f.b};
        at(g.coords, model);
        MultiAngleColor m{g.name, color_->lab(std::span<const double>(model)),
                          color_->lab(std::span<const double>(reference, 3)), 0};
        m.delta_e00 = ciede2000(m.table, m.reference);
        worst = std::max(worst, m.delta_e00);
        if (out) out->push_back(m);
    }
    return worst;
}

DeltaE00 FitValidation::heldout_delta_e00(const SamplePredictor& predict) const {
    std::vector<double> model(eps_.size());
    std::vector<double> delta_e;
    for (size_t i = 0; i < held_out_.size(); ++i) {
        predict(held_out_, i, model);
        const Sample& s = set_.samples[held_out_.source_index[i]];
        delta_e.push_back(ciede2000(color_->lab(std::span<const double>(model)), color_->lab(std::span<const double>(s.f))));
    }
    DeltaE00 out;
    out.median = quantile(delta_e, 0.5);
    out.p95 = quantile(std::move(delta_e), 0.95);
    return out;
}

}  // namespace brdfkit::internal
