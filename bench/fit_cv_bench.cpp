// fit_cv_bench.cpp — k-fold cross-validation of the fit on real measured files against a naive
// baseline (docs/accuracy.md, "Real paints: k-fold cross-validation against naive
// interpolation"): the yardstick every change of the fitter is judged by.
//
//   fit_cv_bench [--files=A,B,...] [--folds=10] [--presets=fast,balanced,accurate] [--seed=1]
//                [--bands=rgb|xyz|input] [--threads=2] [--quick] [--run-folds=N] [--json=FILE]
//                [--plot=PNG]
//
// Per input file (default: the Cornell garnet red and Mystique paints and the ALTA 3M
// retro-reflective tape in BRDFKIT_SHARED_DATA_DIR/brdf; the ALTA pink-felt slice is not a
// default, see the doc), reduced once to --bands (rgb by default, as `brdfkit fit`; a file whose
// bands are neither spectral nor r,g,b / x,y,z — the retro tape's single channel — keeps its
// own): the usable rows (the ones fit_brdf itself would use) are split into K folds, rows that
// measure the same geometry held out together (bench/cross_validation.h, seeded); for each fold
// the naive baseline (bench/naive_interpolation.h) and every preset's fit (fit_options_for_preset
// + fit_brdf with FitBands::Input on the reduced set, holdout_fraction 0: the fold's training
// rows are the whole sample set) are evaluated at the fold's held-out rows. The metric is the
// fit report's: relative error |f_model − f| / f over the values with f > 3 ε_b, ε_b the band's
// absolute noise floor computed once on the whole file; pooled over bands and folds: median,
// p90, the median signed error (bias), the same at ϑ > 20°, the same on the training rows
// (overfitting shows as a gap), by ϑ range, and the preset's stage-1 prior alone on the same
// held-out rows. Wall and CPU time of every fit (this process's CPU clock around fit_brdf: the
// fit is all the process does then).
//
// --quick: 3 folds, the fast preset (and the baseline). Folds run one after another; each fit
// uses --threads threads (2 by default, the machine's cores). --run-folds=N runs only the first
// N of the K folds, to estimate the time of a full run (its errors cover those folds only).
// Progress goes to stderr, a table per file to stdout, everything to --json=FILE for bench/run
// (job fit-cv). --plot=PNG draws the trade the table holds (docs/accuracy.md shows it): held-out
// error against wall time per fit, per file and preset, beside the file's baseline; only when
// every fit succeeded, since a plot with a preset missing would read as a complete run.
#include "cross_validation.h"
#include "naive_interpolation.h"
#include "plot.h"

#include <brdfkit/core/log.h>
#include <brdfkit/core/text.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/fitting/fit.h>
#include <brdfkit/fitting/fit_samples.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace brdfkit {
namespace {

namespace plot = bench::plot;

using bench::ErrorSummary;
using bench::RelativeErrors;

// The files of docs/accuracy.md's cross-validation section, in BRDFKIT_SHARED_DATA_DIR/brdf.
const std::vector<std::string> kDefaultFiles = {"cornell_garnet_red.brdf", "cornell_mystique.brdf",
                                                "alta_retro-3M-jaune.dat"};
constexpr int kDefaultFolds = 10, kQuickFolds = 3;

// The ϑ ranges (degrees, lower bound exclusive) of the breakdown: the specular peak of a
// gloss paint is a few degrees wide, the base beyond 20° (bench::kSmoothVarthetaDeg).
const std::vector<std::pair<double, double>> kVarthetaRanges = {{-1, 2},  {2, 5},   {5, 10},  {10, 20},
                                                                 {20, 45}, {45, 90}, {90, 180}};

struct CvArgs {
    std::vector<std::string> files;
    std::vector<std::string> presets = {"fast", "balanced", "accurate"};
    int folds = kDefaultFolds;
    uint64_t seed = 1;
    int threads = 2;
    int run_folds = 0;  // 0: all
    std::string bands = "rgb";
    bool quick = false, folds_given = false, presets_given = false;
    std::string json_path, plot_path;
};

// One input file prepared for the folds.
struct CvInput {
    std::string name;               // the file name, without its folder
    SampleSet set;                  // as read_measured returns it, reduced to the bench's bands
    std::string bands_note;         // why the bands are what they are
    int repeated_geometries = 0;    // groups of rows that measure one geometry (held out together)
    std::vector<int> group;         // per usable row: its same-geometry group
    ErrorSummary repeatability;     // the repeated rows against their geometry's mean (repeatability())
    std::vector<size_t> usable;     // positions in set.samples of the rows fit_brdf would use
    std::vector<double> floor;      // ε_b per band, on every usable row
    std::vector<SpecularCoordsd> coords;  // per usable row, φ folded (as the fit's validation)
    std::vector<Vec3d> wi, wo;      // per usable row
    std::vector<int> fold_of;       // per usable row
};

// The rule of fit_brdf's usable samples (fitting/src/fit.cpp): not saturated, finite angles
// with both directions above the horizon, finite values. Rows it drops are neither trained on
// nor held out here.
bool usable_row(const Sample& s) {
    bool ok = !s.saturated && std::isfinite(s.theta_i_deg) && std::isfinite(s.theta_o_deg) && s.theta_i_deg >= 0 &&
              s.theta_i_deg < 90 && s.theta_o_deg >= 0 && s.theta_o_deg < 90;
    for (double f : s.f) ok = ok && std::isfinite(f);
    return ok;
}

// Spectral bands reduce to colour, and r,g,b ⇄ x,y,z convert (reduce_bands); anything else
// (a single unnamed channel) stays as it is.
bool reducible(const std::vector<Band>& bands) {
    auto names = [&](const char* n) {
        return bands.size() == 3 && bands[0].name == std::string(1, n[0]) && bands[1].name == std::string(1, n[1]) &&
               bands[2].name == std::string(1, n[2]);
    };
    bool spectral = !bands.empty();
    for (const Band& b : bands) spectral = spectral && b.spectral();
    return spectral || names("rgb") || names("xyz");
}

// The set in `bands` ("input", "rgb", "xyz") when it can be reduced, else as it is; the note says which.
Result<SampleSet> in_bench_bands(SampleSet set, const std::string& bands, std::string& note) {
    auto wanted = parse_fit_bands(bands);
    if (!wanted) return wanted.error();
    if (*wanted == FitBands::Input || !reducible(set.bands)) {
        note = *wanted == FitBands::Input ? "the file's own" : "the file's own, not reducible to " + bands;
        return set;
    }
    note = "reduced to " + bands;
    return reduce_bands(set, *wanted == FitBands::Rgb ? BandReduction::Rgb : BandReduction::Xyz);
}

// Folds over groups of rows that measure the same geometry.
std::vector<int> folds_of(CvInput& in, int folds, uint64_t seed, int& repeated) {
    std::vector<bench::IsotropicGeometry> points;
    for (size_t i : in.usable) points.push_back(bench::isotropic_geometry(in.set.samples[i]));
    in.group = bench::same_geometry_groups(points);
    const std::vector<int>& group = in.group;
    std::vector<int> rows_in_group(group.empty() ? 0 : size_t(*std::max_element(group.begin(), group.end()) + 1), 0);
    for (int g : group) ++rows_in_group[size_t(g)];
    repeated = int(std::count_if(rows_in_group.begin(), rows_in_group.end(), [](int n) { return n > 1; }));
    return bench::assign_folds(group, folds, seed);
}

// The rows of a repeated geometry against their group's mean, per band: what even the true
// isotropic BRDF would miss them by, since a table, a fit or an interpolator in the isotropic
// space gives every row of a group one value. The ALTA retro tape's ±Δφ twins differ
// systematically (the sample is not isotropic), and this is the floor that sets for it.
ErrorSummary repeatability(const CvInput& in) {
    std::vector<std::vector<double>> mean(in.usable.size());
    std::vector<int> count(in.usable.size(), 0);
    const size_t nb = in.set.bands.size();
    for (size_t r = 0; r < in.usable.size(); ++r) {
        const size_t g = size_t(in.group[r]);
        if (mean[g].empty()) mean[g].assign(nb, 0.0);
        for (size_t b = 0; b < nb; ++b) mean[g][b] += in.set.samples[in.usable[r]].f[b];
        ++count[g];
    }
    RelativeErrors errors(in.floor);
    for (size_t r = 0; r < in.usable.size(); ++r) {
        const size_t g = size_t(in.group[r]);
        if (count[g] < 2) continue;
        std::vector<double> m = mean[g];
        for (double& v : m) v /= count[g];
        const Sample& row = in.set.samples[in.usable[r]];
        errors.add(m, row.f, row.vartheta_deg);
    }
    return errors.all();
}

Result<CvInput> load_input(const std::string& file, const std::string& bands, int folds, uint64_t seed) {
    auto read = read_measured(file);
    if (!read) return read.error();
    CvInput in;
    in.name = std::filesystem::path(file).filename().string();
    auto set = in_bench_bands(std::move(*read), bands, in.bands_note);
    if (!set) return set.error();
    in.set = std::move(*set);
    for (size_t i = 0; i < in.set.samples.size(); ++i)
        if (usable_row(in.set.samples[i])) in.usable.push_back(i);
    // Every fold needs a held-out row and the fit at least 20 training rows (fit.h).
    const size_t largest_fold = (in.usable.size() + size_t(folds) - 1) / size_t(folds);
    if (in.usable.size() < size_t(folds) || in.usable.size() - largest_fold < 20)
        return unexpected(ErrorCode::InvalidArgument, in.name + ": " + std::to_string(in.usable.size()) +
                                                          " usable rows, too few for " + std::to_string(folds) + " folds");
    in.floor = absolute_noise_floor(in.set, in.usable);
    FitSamples geometry = prepare_fit_samples(in.set, in.usable, in.floor);
    in.coords = std::move(geometry.coords);
    in.wi = std::move(geometry.wi);
    in.wo = std::move(geometry.wo);
    in.fold_of = folds_of(in, folds, seed, in.repeated_geometries);
    in.repeatability = repeatability(in);
    return in;
}

// The fold's training rows as a sample set of their own (same bands and metadata).
SampleSet training_set(const CvInput& in, const std::vector<size_t>& rows) {
    SampleSet s;
    s.metadata = in.set.metadata;
    s.bands = in.set.bands;
    s.samples.reserve(rows.size());
    for (size_t r : rows) s.samples.push_back(in.set.samples[in.usable[r]]);
    return s;
}

// A model's value per band at usable row r, into out.
using RowPredictor = std::function<void(size_t r, std::span<double> out)>;

void add_rows(const CvInput& in, const std::vector<size_t>& rows, const RowPredictor& at, RelativeErrors& errors) {
    std::vector<double> model(in.set.bands.size());
    for (size_t r : rows) {
        at(r, model);
        errors.add(model, in.set.samples[in.usable[r]].f, in.coords[r].vartheta * kDegPerRad);
    }
}

double cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

struct Stopwatch {
    std::chrono::steady_clock::time_point wall = std::chrono::steady_clock::now();
    double cpu = cpu_seconds();
    double wall_s() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count(); }
    double cpu_s() const { return cpu_seconds() - cpu; }
};

// What one model (the baseline or a preset) did over all folds of one file.
struct ModelOutcome {
    std::string model, grid;
    bool ok = true;
    std::string failure;
    RelativeErrors heldout, training, prior;  // prior: the preset's stage-1 model, held out
    std::vector<double> fold_heldout_median, fold_wall_s, fold_cpu_s;
    int converged_folds = 0;
    std::set<std::string> warnings;

    explicit ModelOutcome(const CvInput& in, std::string name)
        : model(std::move(name)), heldout(in.floor), training(in.floor), prior(in.floor) {}
};

void progress(const CvInput& in, const ModelOutcome& m, int fold, int folds, const Stopwatch& fit,
              const Stopwatch& since_start) {
    std::fprintf(stderr, "[fit_cv_bench] %s %s fold %d/%d: %.2f s wall, %.2f s CPU (elapsed %.0f s)\n", in.name.c_str(),
                 m.model.c_str(), fold + 1, folds, fit.wall_s(), fit.cpu_s(), since_start.wall_s());
}

// The fold's held-out errors into the pooled ones, and its own median.
void add_fold(const CvInput& in, const bench::FoldRows& rows, const RowPredictor& at, ModelOutcome& m) {
    RelativeErrors fold(in.floor);
    add_rows(in, rows.held_out, at, fold);
    add_rows(in, rows.held_out, at, m.heldout);
    m.fold_heldout_median.push_back(fold.all().median);
}

ModelOutcome run_naive(const CvInput& in, int folds, int run_folds, const Stopwatch& since_start) {
    ModelOutcome m(in, "naive");
    for (int k = 0; k < run_folds; ++k) {
        const Stopwatch t;
        const bench::FoldRows rows = bench::fold_rows(in.fold_of, k);
        std::vector<size_t> positions;
        for (size_t r : rows.training) positions.push_back(in.usable[r]);
        const bench::NaiveInterpolation naive(in.set, positions);
        const RowPredictor at = [&](size_t r, std::span<double> out) { naive.eval(in.set.samples[in.usable[r]], out); };
        add_fold(in, rows, at, m);
        add_rows(in, rows.training, at, m.training);
        m.fold_wall_s.push_back(t.wall_s());
        m.fold_cpu_s.push_back(t.cpu_s());
        ++m.converged_folds;  // nothing to converge
        progress(in, m, k, folds, t, since_start);
    }
    return m;
}

// Every band's stage-2 solve stopped on a tolerance, not on its iteration cap.
bool converged(const FitReport& r) {
    bool all = !r.stage2.bands.empty();
    for (const TableBandReport& b : r.stage2.bands) all = all && b.termination == "CONVERGENCE";
    return all;
}

// One fold's fit with `preset`, or the error; its time into m.
Result<FitResult> fit_fold(const CvInput& in, const std::string& preset, const std::vector<size_t>& training, int threads,
                           ModelOutcome& m, const Stopwatch& since_start, int k, int folds) {
    auto options = fit_options_for_preset(preset);
    if (!options) return options.error();
    options->bands = FitBands::Input;
    options->holdout_fraction = 0;  // the fold's held-out rows are the validation
    options->threads = threads;
    const SampleSet set = training_set(in, training);
    const Stopwatch t;
    auto fit = fit_brdf(set, *options);
    m.fold_wall_s.push_back(t.wall_s());
    m.fold_cpu_s.push_back(t.cpu_s());
    progress(in, m, k, folds, t, since_start);
    return fit;
}

ModelOutcome run_preset(const CvInput& in, const std::string& preset, int folds, int run_folds, int threads,
                        const Stopwatch& since_start) {
    ModelOutcome m(in, preset);
    std::vector<float> table_values(in.set.bands.size());
    for (int k = 0; k < run_folds; ++k) {
        const bench::FoldRows rows = bench::fold_rows(in.fold_of, k);
        auto fit = fit_fold(in, preset, rows.training, threads, m, since_start, k, folds);
        if (!fit) {
            m.ok = false;
            m.failure = "fold " + std::to_string(k + 1) + ": " + fit.error().to_string();
            return m;
        }
        m.grid = fit->report.grid;
        m.converged_folds += converged(fit->report) ? 1 : 0;
        m.warnings.insert(fit->report.warnings.begin(), fit->report.warnings.end());
        const RowPredictor table_at = [&](size_t r, std::span<double> out) {
            fit->table.eval(in.coords[r], std::span<float>(table_values));
            for (size_t b = 0; b < out.size(); ++b) out[b] = table_values[b];
        };
        const RowPredictor prior_at = [&](size_t r, std::span<double> out) {
            fit->prior.eval(in.wi[r], in.wo[r], out);
        };
        add_fold(in, rows, table_at, m);
        add_rows(in, rows.training, table_at, m.training);
        add_rows(in, rows.held_out, prior_at, m.prior);
    }
    return m;
}

// ---- output -----------------------------------------------------------------------------------

nlohmann::json summary_json(const ErrorSummary& s) {
    return {{"values", s.values}, {"median", s.median}, {"p90", s.p90}, {"signed_median", s.signed_median}};
}

double sum(const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s;
}

nlohmann::json model_json(const ModelOutcome& m) {
    nlohmann::json by_vartheta = nlohmann::json::array();
    for (const auto& [lo, hi] : kVarthetaRanges) {
        nlohmann::json r = summary_json(m.heldout.between(lo, hi));
        r["min_deg"] = std::max(lo, 0.0);
        r["max_deg"] = hi;
        by_vartheta.push_back(r);
    }
    const double fits = double(std::max<size_t>(m.fold_wall_s.size(), 1));
    const bool baseline = m.model == "naive";
    return {{"model", m.model},
            {"baseline", baseline},
            {"grid", m.grid},
            {"ok", m.ok},
            {"failure", m.failure},
            {"heldout", summary_json(m.heldout.all())},
            {"heldout_smooth", summary_json(m.heldout.smooth())},
            {"training", summary_json(m.training.all())},
            {"prior_heldout", baseline ? nlohmann::json(nullptr) : summary_json(m.prior.all())},
            {"heldout_by_vartheta", by_vartheta},
            {"fold_heldout_median", m.fold_heldout_median},
            {"fold_wall_s", m.fold_wall_s},
            {"fold_cpu_s", m.fold_cpu_s},
            {"wall_s", sum(m.fold_wall_s)},
            {"cpu_s", sum(m.fold_cpu_s)},
            {"wall_s_per_fit", sum(m.fold_wall_s) / fits},
            {"cpu_s_per_fit", sum(m.fold_cpu_s) / fits},
            {"converged_folds", m.converged_folds},
            {"warnings", m.warnings}};
}

nlohmann::json input_json(const CvInput& in, int folds) {
    std::vector<std::string> bands;
    for (const Band& b : in.set.bands) bands.push_back(b.name);
    std::vector<int> sizes(size_t(folds), 0);
    for (int f : in.fold_of) ++sizes[size_t(f)];
    return {{"input", in.name},
            {"rows", in.set.samples.size()},
            {"usable", in.usable.size()},
            {"bands", bands},
            {"bands_note", in.bands_note},
            {"repeated_geometries", in.repeated_geometries},
            {"repeatability", summary_json(in.repeatability)},
            {"noise_floor_per_sr", in.floor},
            {"fold_sizes", sizes},
            {"models", nlohmann::json::array()}};
}

void print_header(const CvInput& in, int folds) {
    std::printf("%s: %zu usable of %zu rows, %zu bands (%s), %d geometries measured more than once, %d folds\n",
                in.name.c_str(), in.usable.size(), in.set.samples.size(), in.set.bands.size(), in.bands_note.c_str(),
                in.repeated_geometries, folds);
    if (in.repeated_geometries > 0) {
        const ErrorSummary& r = in.repeatability;
        std::printf("  repeated rows against their geometry's mean (the floor of any isotropic model on them): %lld values, "
                    "median %.2f%%, p90 %.2f%%\n",
                    (long long)r.values, 100 * r.median, 100 * r.p90);
    }
    std::printf("  %-9s %9s %8s %8s %8s %9s %9s %9s %9s %9s %9s %9s\n", "model", "values", "median", "p90", "bias",
                "smooth_md", "smooth_90", "smooth_bs", "train_md", "train_90", "wall_s", "cpu_s");
}

void print_row(const ModelOutcome& m) {
    if (!m.ok) {
        std::printf("  %-9s failed: %s\n", m.model.c_str(), m.failure.c_str());
        return;
    }
    const ErrorSummary h = m.heldout.all(), s = m.heldout.smooth(), t = m.training.all();
    std::printf("  %-9s %9lld %7.2f%% %7.2f%% %+7.2f%% %8.2f%% %8.2f%% %+8.2f%% %8.2f%% %8.2f%% %9.2f %9.2f\n",
                m.model.c_str(), (long long)h.values, 100 * h.median, 100 * h.p90, 100 * h.signed_median, 100 * s.median,
                100 * s.p90, 100 * s.signed_median, 100 * t.median, 100 * t.p90, sum(m.fold_wall_s), sum(m.fold_cpu_s));
    std::fflush(stdout);
}

// ---- the plot (--plot) ---------------------------------------------------------------------------

// What the plot shows of one file: its baseline and, per preset, the held-out error and time.
struct PlotPreset {
    std::string preset, grid;
    double wall_s_per_fit = 0;
    ErrorSummary heldout;
};

struct PlotFile {
    std::string name;
    ErrorSummary naive;
    std::vector<PlotPreset> presets;  // in the order of kPlotPresets
};

// The presets from the coarsest grid to the finest: the order their markers are joined in.
const std::vector<std::string> kPlotPresets = {"fast", "balanced", "accurate"};

size_t preset_rank(const std::string& preset) {
    return size_t(std::find(kPlotPresets.begin(), kPlotPresets.end(), preset) - kPlotPresets.begin());
}

// "cornell_garnet_red.brdf" → "garnet red", as bench/run names the files in its table.
std::string short_name(std::string name) {
    for (const char* prefix : {"cornell_", "alta_"})
        if (name.rfind(prefix, 0) == 0) name = name.substr(std::strlen(prefix));
    name = name.substr(0, name.rfind('.'));
    std::replace(name.begin(), name.end(), '_', ' ');
    return name;
}

PlotFile plot_file(const CvInput& in, const std::vector<ModelOutcome>& models) {
    PlotFile f{short_name(in.name), models.front().heldout.all(), {}};
    for (size_t i = 1; i < models.size(); ++i) {
        const ModelOutcome& m = models[i];
        const double fits = double(std::max<size_t>(m.fold_wall_s.size(), 1));
        f.presets.push_back({m.model, m.grid.substr(0, m.grid.find(' ')), sum(m.fold_wall_s) / fits, m.heldout.all()});
    }
    std::stable_sort(f.presets.begin(), f.presets.end(),
                     [](const PlotPreset& a, const PlotPreset& b) { return preset_rank(a.preset) < preset_rank(b.preset); });
    return f;
}

// A log axis holds positive values only; a file with no held-out value above 3 ε has none.
bool drawable(double v) { return std::isfinite(v) && v > 0; }

// The plot's layout: two panels one above the other (median, p90) sharing the time axis, the
// legend in the right margin; 1200 px wide so the docs show it at its own size.
struct CvPlotFrame {
    static constexpr int width = 1200, left = 100, right = 300, top = 80, panel = 400, gap = 80, bottom = 90;
    static constexpr int height = top + 2 * panel + gap + bottom;
    plot::LogAxes median{cv::Rect(left, top, width - left - right, panel)};
    plot::LogAxes p90{cv::Rect(left, top + panel + gap, width - left - right, panel)};
};

// The value of the panel's statistic in percent.
using Statistic = double (*)(const ErrorSummary&);
double median_pct(const ErrorSummary& e) { return 100 * e.median; }
double p90_pct(const ErrorSummary& e) { return 100 * e.p90; }

// The decades of a panel over its points, baselines and targets; the margin below keeps a line
// that falls on a decade inside the frame, where it is drawn.
void fit_y_axis(plot::LogAxes& axes, Statistic stat, const std::vector<PlotFile>& files) {
    double lo = 1e300, hi = 0;
    auto extend = [&](double v) {
        if (drawable(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    };
    for (const PlotFile& file : files) {
        extend(stat(file.naive));
        extend(stat(file.naive) / 1.5);
        for (const PlotPreset& p : file.presets) extend(stat(p.heldout));
    }
    if (hi > 0) std::tie(axes.ly0, axes.ly1) = plot::decades(lo / 1.01, hi);
}

// Both panels' time axis over every fit of the run.
CvPlotFrame cv_plot_frame(const std::vector<PlotFile>& files) {
    CvPlotFrame f;
    fit_y_axis(f.median, median_pct, files);
    fit_y_axis(f.p90, p90_pct, files);
    double tmin = 1e300, tmax = 0;
    for (const PlotFile& file : files)
        for (const PlotPreset& p : file.presets)
            if (drawable(p.wall_s_per_fit)) tmin = std::min(tmin, p.wall_s_per_fit), tmax = std::max(tmax, p.wall_s_per_fit);
    if (tmax > 0) std::tie(f.median.lx0, f.median.lx1) = plot::decades(tmin / 1.01, tmax);
    f.p90.lx0 = f.median.lx0, f.p90.lx1 = f.median.lx1;
    return f;
}

// One panel: grid and frame, per file its baseline (dashed), the target 1.5× below it (dotted)
// and its presets' markers joined in preset order.
void draw_cv_panel(cv::Mat& img, const plot::LogAxes& a, Statistic stat, const std::vector<PlotFile>& files,
                   const std::string& y_label) {
    plot::draw_log_grid(img, a, {1, 2, 5}, {1, 2, 5});
    for (size_t k = 0; k < files.size(); ++k) {
        const cv::Scalar colour = plot::series_colour(k);
        if (drawable(stat(files[k].naive))) {
            plot::draw_hline(img, a, stat(files[k].naive), colour, 2, plot::Stroke::Dashed);
            plot::draw_hline(img, a, stat(files[k].naive) / 1.5, colour, 2, plot::Stroke::Dotted);
        }
        std::vector<cv::Point> line;
        std::vector<plot::Marker> shapes;
        for (const PlotPreset& p : files[k].presets)
            if (drawable(stat(p.heldout)) && drawable(p.wall_s_per_fit)) {
                line.push_back(a.at(p.wall_s_per_fit, stat(p.heldout)));
                shapes.push_back(plot::marker(preset_rank(p.preset)));
            }
        plot::draw_polyline(img, line, colour, 2);
        for (size_t i = 0; i < line.size(); ++i) plot::draw_marker(img, line[i], shapes[i], colour);
    }
    plot::draw_frame(img, a.area);
    plot::vertical_text(img, y_label, {12, a.area.y}, a.area.height, 30, 20, 0.6);
}

void draw_cv_legend(cv::Mat& img, const CvPlotFrame& f, const std::vector<PlotFile>& files) {
    const int x = f.width - f.right + 25;
    int y = f.top + 10;
    for (size_t k = 0; k < files.size(); ++k, y += 25) plot::legend_line(img, {x, y}, plot::series_colour(k), files[k].name);
    y += 10;
    for (const std::string& preset : kPlotPresets) {
        std::string grid;
        for (const PlotFile& file : files)
            for (const PlotPreset& p : file.presets)
                if (p.preset == preset) grid = p.grid;
        if (grid.empty()) continue;  // not in this run
        plot::legend_marker(img, {x, y}, plot::marker(preset_rank(preset)), plot::kBlack, preset + " " + grid);
        y += 25;
    }
    y += 10;
    plot::legend_line(img, {x, y}, plot::kBlack, "naive baseline", 2, plot::Stroke::Dashed);
    plot::legend_line(img, {x, y + 25}, plot::kBlack, "naive / 1.5 (target)", 2, plot::Stroke::Dotted);
    plot::text(img, "upper panel: median", {x, y + 65}, 0.5);
    plot::text(img, "lower panel: p90", {x, y + 90}, 0.5);
    plot::text(img, "naive: 4 nearest rows, 1/d", {x, y + 125}, 0.45, cv::Scalar(80, 80, 80));
    plot::text(img, "colour: file, shape: preset", {x, y + 150}, 0.45, cv::Scalar(80, 80, 80));
}

// Held-out median (upper panel) and p90 (lower) of the relative error against the wall time per
// fit, log-log; false when the file cannot be written.
bool write_cv_plot(const std::vector<PlotFile>& files, const CvArgs& args, const std::string& path) {
    const CvPlotFrame f = cv_plot_frame(files);
    cv::Mat img(f.height, f.width, CV_8UC3, plot::kWhite);
    const std::string folds = args.run_folds < args.folds
                                  ? cv::format("first %d of %d folds", args.run_folds, args.folds)
                                  : cv::format("%d folds", args.folds);
    plot::text(img, "brdfkit fit_cv_bench: k-fold cross-validation on real measured files, " + folds + ", seed " +
                        std::to_string(args.seed) + ", " + args.bands + " bands",
               {f.left, 30}, 0.6);
    plot::text(img, "relative error |f_model - f| / f over the held-out values f > 3 eps, pooled over bands and folds",
               {f.left, 56}, 0.5, cv::Scalar(60, 60, 60));
    draw_cv_panel(img, f.median, median_pct, files, "held-out median relative error (%)");
    draw_cv_panel(img, f.p90, p90_pct, files, "held-out p90 relative error (%)");
    draw_cv_legend(img, f, files);
    plot::text(img, cv::format("wall time per fit (s), %d threads", args.threads), {f.left + 280, f.height - 25}, 0.6);
    return plot::write_png(img, path, "fit_cv_bench");
}

// ---- the command line --------------------------------------------------------------------------

// The non-empty fields of a comma list (core's split keeps empty ones).
std::vector<std::string> split_list(const std::string& s, char sep) {
    std::vector<std::string> out;
    for (const std::string_view item : split(s, sep))
        if (!item.empty()) out.emplace_back(item);
    return out;
}

void print_usage() {
    std::fprintf(stderr,
                 "usage: fit_cv_bench [--files=A,B,...] [--folds=K] [--presets=fast,balanced,accurate] [--seed=N]\n"
                 "                    [--bands=rgb|xyz|input] [--threads=N] [--quick] [--run-folds=N] [--json=FILE]\n"
                 "                    [--plot=PNG]\n");
}

// One option into `args`; false (with a message) when it is unknown or its value is bad. Numbers
// go through std::sto*, which throw on text that is not a number.
bool parse_option(const std::string& key, const std::string& v, CvArgs& args) {
    if (key == "--files") args.files = split_list(v, ',');
    else if (key == "--folds") {
        args.folds = std::stoi(v);
        args.folds_given = true;
    } else if (key == "--presets") {
        args.presets = split_list(v, ',');
        args.presets_given = true;
    } else if (key == "--seed") args.seed = std::stoull(v);
    else if (key == "--threads") args.threads = std::stoi(v);
    else if (key == "--quick") args.quick = true;
    else if (key == "--run-folds") args.run_folds = std::stoi(v);
    else if (key == "--bands") args.bands = v;
    else if (key == "--json") args.json_path = v;
    else if (key == "--plot") args.plot_path = v;
    else {
        print_usage();
        return false;
    }
    return true;
}

// The arguments with --quick and the defaults applied; false (with a message) on a bad value.
bool parse_args(int argc, char** argv, CvArgs& args) {
    try {
        for (int i = 1; i < argc; ++i) {
            const std::string a = argv[i];
            const size_t eq = a.find('=');
            if (!parse_option(a.substr(0, eq), eq == std::string::npos ? "" : a.substr(eq + 1), args)) return false;
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "fit_cv_bench: bad option value (%s)\n", e.what());
        return false;
    }
    if (args.quick && !args.folds_given) args.folds = kQuickFolds;
    if (args.quick && !args.presets_given) args.presets = {"fast"};
    if (args.files.empty())
        for (const std::string& f : kDefaultFiles)
            args.files.push_back((std::filesystem::path(BRDFKIT_SHARED_DATA_DIR) / "brdf" / f).string());
    if (args.folds < 2 || args.threads < 1 || args.run_folds < 0) {
        std::fprintf(stderr, "fit_cv_bench: --folds must be >= 2, --threads >= 1, --run-folds >= 0\n");
        return false;
    }
    if (args.run_folds == 0 || args.run_folds > args.folds) args.run_folds = args.folds;
    if (!parse_fit_bands(args.bands)) {
        std::fprintf(stderr, "fit_cv_bench: %s\n", parse_fit_bands(args.bands).error().message.c_str());
        return false;
    }
    for (const std::string& p : args.presets)
        if (!fit_options_for_preset(p)) {
            std::fprintf(stderr, "fit_cv_bench: %s\n", fit_options_for_preset(p).error().message.c_str());
            return false;
        }
    return true;
}

bool write_json(const nlohmann::json& out, const std::string& path) {
    if (path.empty()) return true;
    std::ofstream f(path);
    f << out.dump(1) << '\n';
    if (!f) std::fprintf(stderr, "fit_cv_bench: could not write %s\n", path.c_str());
    return bool(f);
}

int cv_main(int argc, char** argv) {
    CvArgs args;
    if (!parse_args(argc, argv, args)) return 2;
    set_log_level(LogLevel::Error);  // the fit's coverage warnings go into the JSON instead
    nlohmann::json out = {{"mode", "fit-cv"},
                          {"folds", args.folds},
                          {"folds_run", args.run_folds},
                          {"seed", args.seed},
                          {"bands", args.bands},
                          {"threads", args.threads},
                          {"quick", args.quick},
                          {"neighbours", bench::NaiveInterpolation::kNeighbours},
                          {"files", nlohmann::json::array()}};
    const Stopwatch since_start;
    bool all_ok = true;
    std::vector<PlotFile> plotted;
    for (const std::string& file : args.files) {
        auto in = load_input(file, args.bands, args.folds, args.seed);
        if (!in) {
            std::fprintf(stderr, "fit_cv_bench: %s\n", in.error().to_string().c_str());
            return 1;
        }
        nlohmann::json file_json = input_json(*in, args.folds);
        print_header(*in, args.folds);
        std::vector<ModelOutcome> models = {run_naive(*in, args.folds, args.run_folds, since_start)};
        print_row(models.back());
        for (const std::string& preset : args.presets) {
            models.push_back(run_preset(*in, preset, args.folds, args.run_folds, args.threads, since_start));
            print_row(models.back());
            all_ok = all_ok && models.back().ok;
        }
        for (const ModelOutcome& m : models) file_json["models"].push_back(model_json(m));
        plotted.push_back(plot_file(*in, models));
        out["files"].push_back(std::move(file_json));
        if (!write_json(out, args.json_path)) return 1;  // after every file: a long run leaves what it has
    }
    std::fprintf(stderr, "[fit_cv_bench] done in %.0f s\n", since_start.wall_s());
    if (!args.plot_path.empty() && !all_ok) std::fprintf(stderr, "fit_cv_bench: a fit failed, no plot written\n");
    if (!args.plot_path.empty() && all_ok && !write_cv_plot(plotted, args, args.plot_path)) return 1;
    return all_ok ? 0 : 1;
}

}  // namespace
}  // namespace brdfkit

int main(int argc, char** argv) { return brdfkit::cv_main(argc, argv); }
