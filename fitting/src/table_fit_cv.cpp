// table_fit_cv.cpp — the smoothness of stage 2 chosen by K-fold cross-validation (table_fit_cv.h).
#include "table_fit_cv.h"

#include <brdfkit/core/log.h>

#include "table_fit_structure.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numeric>
#include <random>
#include <thread>

namespace brdfkit {
namespace {

constexpr Logger kLog("fitting");
// Fewer held-out samples per fold than this and a fold's score is mostly noise.
constexpr size_t kMinSamplesPerFold = 20;

// A seeded shuffle of [0, n), at most `max_samples` of it, dealt into `folds` folds.
std::vector<std::vector<size_t>> deal_folds(size_t n, size_t max_samples, int folds, uint64_t seed) {
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), size_t(0));
    std::mt19937_64 rng(seed);
    std::shuffle(order.begin(), order.end(), rng);
    order.resize(std::min(n, max_samples));
    std::vector<std::vector<size_t>> dealt(static_cast<size_t>(folds));
    for (size_t i = 0; i < order.size(); ++i) dealt[i % size_t(folds)].push_back(order[i]);
    for (auto& fold : dealt) std::sort(fold.begin(), fold.end());
    return dealt;
}

// The score of a fold: the mean of log(1 + (Δy/s)²) over its held-out values above 3 ε_b, with
// Δy = log(f_table + ε) − log(f + ε) and s = kScoreScale — about the mean squared relative
// error for errors below s, and robust beyond (one gross outlier cannot choose λ). Unweighted
// by σ_y on purpose: weighted, the score is the bright, precise samples' near the lobe and chose
// a λ up to 20× too strong for the rest of the table (test
// TableFitSmoothness.CrossValidationPicksAFactorNearTheBestAgainstTheTruth); the error users
// judge a table by is the relative error of every value above the noise, as the fit report's.
constexpr double kScoreScale = 0.1;

double held_out_score(const FitSamples& held_out, const TableGrid& g, const internal::Structure& st,
                      const std::vector<double>& x, int band) {
    const double eps = held_out.eps[size_t(band)];
    const double above_floor = std::log(4 * eps);
    double sum = 0;
    size_t counted = 0;
    for (size_t i = 0; i < held_out.size(); ++i) {
        const double y = held_out.y_at(i, band);
        if (!(y > above_floor)) continue;
        const TableCorners c = g.corners(held_out.coords[i]);
        double f = 0;
        for (int k = 0; k < 8; ++k)
            if (c.weight[size_t(k)] > 0)
                f += c.weight[size_t(k)] * std::exp(x[size_t(st.unknowns.of_node[size_t(c.node[size_t(k)])])]);
        const double r = (std::log(f + eps) - y) / kScoreScale;
        sum += std::log1p(r * r);
        ++counted;
    }
    return counted ? sum / double(counted) : 0;
}

// The factor at the minimum of `costs`, refined by the vertex of the parabola through the
// minimum and its two neighbours in log factor (kept inside their interval).
double refined_minimum(const std::vector<double>& factors, const std::vector<double>& costs) {
    const size_t best = size_t(std::min_element(costs.begin(), costs.end()) - costs.begin());
    if (best == 0 || best + 1 == costs.size()) return factors[best];
    const double x0 = std::log(factors[best - 1]), x1 = std::log(factors[best]), x2 = std::log(factors[best + 1]);
    const double y0 = costs[best - 1], y1 = costs[best], y2 = costs[best + 1];
    const double denom = (x0 - x1) * (x0 - x2) * (x1 - x2);
    const double a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom;
    const double b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / denom;
    if (!(a > 0)) return factors[best];
    return std::exp(std::clamp(-b / (2 * a), x0, x2));
}

// The grid the folds are fitted on: the table's, with each axis capped at the balanced preset's
// node count. λ is the same continuous regulariser on every grid (table_fit.h), so a λ chosen
// there carries over to a finer one; on the accurate grid itself the 25 fold fits took 8× the
// real fit.
TableGrid search_grid(const TableGrid& g) {
    const TableGrid cap = table_grid_preset_balanced();
    TableGrid s = g;
    s.sigma.count = std::min(s.sigma.count, cap.sigma.count);
    s.vartheta.count = std::min(s.vartheta.count, cap.vartheta.count);
    s.phi.count = std::min(s.phi.count, cap.phi.count);
    return s;
}

}  // namespace

nlohmann::json SmoothnessChoice::to_json() const {
    if (!searched) return {{"searched", false}, {"reason", reason}, {"factor", factor}};
    return {{"searched", true}, {"criterion", "K-fold cross-validated mean log(1 + (relative error / 0.1)^2) above 3 eps (docs/fitting.md)"},
            {"band", band},     {"folds", folds},
            {"samples", samples}, {"factors", factors},
            {"costs", costs},   {"factor", factor},
            {"seconds", seconds}};
}

namespace internal {

FitSamples subset_fit_samples(const FitSamples& s, std::span<const size_t> indices) {
    FitSamples out;
    out.bands = s.bands;
    out.eps = s.eps;
    for (const size_t i : indices) {
        out.coords.push_back(s.coords[i]);
        out.wi.push_back(s.wi[i]);
        out.wo.push_back(s.wo[i]);
        out.source_index.push_back(s.source_index[i]);
        for (int b = 0; b < s.bands; ++b) {
            out.y.push_back(s.y_at(i, b));
            out.weight.push_back(s.weight_at(i, b));
        }
    }
    return out;
}

SmoothnessChoice choose_smoothness(const FitSamples& s, const AnalyticPrior& prior, const TableFitOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    const SmoothnessSearch& search = o.smoothness_search;
    SmoothnessChoice choice;
    const int folds = search.folds;
    const size_t used = std::min(s.size(), search.max_samples);
    if (folds < 2 || search.factors.empty()) {
        choice.reason = "no search asked for";
        return choice;
    }
    if (used < size_t(folds) * kMinSamplesPerFold) {
        choice.reason = std::to_string(used) + " samples are too few for " + std::to_string(folds) + " folds";
        return choice;
    }
    choice.searched = true;
    choice.folds = folds;
    choice.samples = used;
    choice.factors = search.factors;
    choice.band = search.band >= 0 && search.band < s.bands ? search.band : s.bands / 2;

    const std::vector<std::vector<size_t>> dealt = deal_folds(s.size(), search.max_samples, folds, search.seed);
    std::vector<FitSamples> train(static_cast<size_t>(folds)), held_out(static_cast<size_t>(folds));
    for (int k = 0; k < folds; ++k) {
        std::vector<size_t> rest;
        for (int j = 0; j < folds; ++j)
            if (j != k) rest.insert(rest.end(), dealt[size_t(j)].begin(), dealt[size_t(j)].end());
        std::sort(rest.begin(), rest.end());
        train[size_t(k)] = subset_fit_samples(s, rest);
        held_out[size_t(k)] = subset_fit_samples(s, dealt[size_t(k)]);
    }

    // Each factor's mean held-out score over the folds: one job per (factor, fold), a thread per
    // core, one Ceres thread each.
    size_t finished = 0, expected = search.factors.size() * size_t(folds);
    auto scores = [&](const std::vector<double>& factors) {
        const size_t jobs = factors.size() * size_t(folds);
        std::vector<double> fold_cost(jobs, 0.0);
        std::atomic<size_t> next{0};
        std::mutex progress_mutex;
        auto worker = [&] {
            for (size_t j = next++; j < jobs; j = next++) {
                const size_t factor_index = j / size_t(folds), fold = j % size_t(folds);
                TableFitOptions fo = o;
                fo.grid = search_grid(o.grid);
                fo.smoothness = o.smoothness * factors[factor_index];
                fo.max_iterations = std::min(o.max_iterations, search.max_iterations);
                fo.max_linear_iterations = std::min(o.max_linear_iterations, search.max_linear_iterations);
                fo.irls_rounds = std::min(o.irls_rounds, 1);
                fo.progress = nullptr;
                const Structure st = build_structure(train[fold], fo);
                std::vector<double> x;
                solve_band(train[fold], prior, fo, st, choice.band, 1, x, nullptr);
                fold_cost[j] = held_out_score(held_out[fold], fo.grid, st, x, choice.band);
                std::lock_guard<std::mutex> lock(progress_mutex);
                ++finished;
                if (o.progress) o.progress(Progress{"choosing the smoothness", int64_t(finished), int64_t(expected)});
            }
        };
        std::vector<std::thread> pool;
        for (int t = 1; t < std::max(1, o.threads); ++t) pool.emplace_back(worker);
        worker();
        for (std::thread& t : pool) t.join();
        std::vector<double> mean(factors.size(), 0.0);
        for (size_t f = 0; f < factors.size(); ++f) {
            for (int k = 0; k < folds; ++k) mean[f] += fold_cost[f * size_t(folds) + size_t(k)];
            mean[f] /= folds;
        }
        return mean;
    };
    choice.costs = scores(search.factors);
    // A minimum at an end of the candidates is no minimum: the bracket moves outward by the
    // candidates' own outermost ratio until the score rises again, up to `max_extensions` steps
    // (the Cornell Mystique chose the smallest candidate, 1/9, on every preset).
    for (int step = 0; step < search.max_extensions && choice.factors.size() >= 2; ++step) {
        const size_t best = size_t(std::min_element(choice.costs.begin(), choice.costs.end()) - choice.costs.begin());
        const size_t last = choice.factors.size() - 1;
        if (best != 0 && best != last) break;
        const bool low = best == 0;
        const double ratio = low ? choice.factors[0] / choice.factors[1] : choice.factors[last] / choice.factors[last - 1];
        const double factor = choice.factors[best] * ratio;
        expected += size_t(folds);
        const double cost = scores({factor})[0];
        if (low) {
            choice.factors.insert(choice.factors.begin(), factor);
            choice.costs.insert(choice.costs.begin(), cost);
        } else {
            choice.factors.push_back(factor);
            choice.costs.push_back(cost);
        }
    }
    choice.factor = refined_minimum(choice.factors, choice.costs);
    choice.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::string costs;
    for (size_t f = 0; f < choice.factors.size(); ++f)
        costs += (f ? ", " : "") + str(choice.factors[f]) + ": " + str(choice.costs[f]);
    kLog.info(str("stage 2 smoothness by ", folds, "-fold cross-validation on band ", choice.band, " (", used,
                  " samples): factor ", choice.factor, " (", costs, "), ", choice.seconds, " s"));
    return choice;
}

}  // namespace internal
}  // namespace brdfkit
