// The fit's speed/accuracy trade (docs/fitting.md): preset × sample count × noise level on simulated
// measurements of a layered paint with colour travel (core's `pearl-colorshift`), each fit in a
// child process so its wall time and peak memory are its own (getrusage of the child, not of the
// bench), with a per-fit time limit so one slow configuration cannot stall the sweep.
//
//   fit_bench [--presets=fast,balanced,accurate] [--counts=1000,5000,20000,100000]
//             [--noise=low,realistic,high] [--timeout=600] [--threads=2]
//             [--csv=docs/fit_bench.csv] [--plot=docs/images/fit_pareto.png]
//   fit_bench --bands-study=../shared/data/brdf/cornell_mystique.brdf [--presets=fast,balanced]
//   fit_bench --hue-study=../shared/data/brdf/cornell_mystique.brdf [--presets=fast] [--bands=xyz]
//             [--hue-sigmas=40,50] [--path-in-training] [--plot=docs/images/fit_hue_mystique.png]
//   fit_bench --measured=FILE[,FILE...] [--presets=fast,balanced,accurate] [--bands=rgb]
//   fit_bench --plans=balanced:20x40x32,accurate:40x70x56 [--noise=realistic] [--single-lobe]
//
// --measured fits measured files (Cornell, ALTA, ASTM: read_measured) per preset with their
// held-out 10 % — the fit of the FitSlow.Cornell* tests, as a benchmark. --plans replaces the
// random sample counts of the sweep by uniform lattices in (σ, √(ϑ/π), φ) per preset (the
// simulated captures of FitSlow.LayeredPaint*); --single-lobe adds the best single analytic lobe
// (the peer comparison) to each fit. Every mode takes --json=FILE: one object per fit with its
// configuration, wall time, peak RSS and the fit's FitReport (FitReport::to_json without the
// model parameters) — for --hue-study the printed comparison per σ and model — which bench/run
// turns into the tables of docs/accuracy.md and docs/performance.md.
//
// Per configuration it prints wall time (s), peak RSS of the fitting process (MiB), held-out
// log-RMSE pooled over bands, the noise floor (the truth against the same noisy held-out samples)
// and their ratio, the largest ΔE00 at the six multi-angle geometries, and whether the solver
// converged. The plot is held-out error over noise floor against wall time (log axes), one colour
// per preset, one marker per noise level, the Pareto front of each noise level drawn as a line.
// Results: docs/fitting.md ("Speed and accuracy").
//
// Samples: random directions, σ ≤ 70°, θo ≤ 80°, σ and √(ϑ/π) uniform (synthetic_samples.h);
// noise u = sqrt((a f)² + b²) with (a, b) = (0.5 %, 1e-4 1/sr) low, (2 %, 1e-3 1/sr) realistic,
// (5 %, 3e-3 1/sr) high; 10 % held out; seed 1.
#include "plot.h"

#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/fitting/fit.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/fitting/hue_travel.h>
#include <brdfkit/fitting/synthetic_samples.h>
#include <brdfkit/fitting/table_metrics.h>

#include <nlohmann/json.hpp>

#include <sys/resource.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

namespace brdfkit {
namespace {

namespace plot = bench::plot;

struct NoiseLevel {
    std::string name;
    NoiseModel model;
};

const std::vector<NoiseLevel>& noise_levels() {
    static const std::vector<NoiseLevel> levels = {
        {"low", {0.005, 1e-4}}, {"realistic", {0.02, 1e-3}}, {"high", {0.05, 3e-3}}};
    return levels;
}

struct Config {
    std::string preset;
    int count = 0;
    NoiseLevel noise;
    // The bands study fits a measured file instead (held-out errors against its own samples).
    std::string input_file;
    FitBands bands = FitBands::Input;
    std::string bands_name;
    std::map<std::string, double> overrides;  // --set
    // --plans: a uniform lattice (σ × √(ϑ/π) × φ nodes) instead of `count` random samples.
    int lattice[3] = {0, 0, 0};
    bool single_lobe = false;  // --single-lobe: fit the best single lobe beside the table
    bool uniform() const { return lattice[0] > 0; }
    std::string plan() const {
        return uniform() ? std::to_string(lattice[0]) + "x" + std::to_string(lattice[1]) + "x" + std::to_string(lattice[2])
                         : std::to_string(count);
    }
};

struct Outcome {
    Config config;
    bool ok = false;
    std::string failure;  // "timeout after 600 s", "exit 1", ...
    double seconds = 0, peak_mib = 0;
    double cpu_s = 0;  // user + system CPU seconds of the child (all its threads): robust to load
    double heldout = 0, noise_floor = 0, max_delta_e = 0, max_albedo = 0;
    double heldout_delta_e_median = 0, heldout_delta_e_p95 = 0;
    bool converged = false;
    nlohmann::json report;  // the child's FitReport::to_json (trimmed), for --json
    double ratio() const { return noise_floor > 0 ? heldout / noise_floor : 0; }
};

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::stringstream in(s);
    for (std::string item; std::getline(in, item, sep);)
        if (!item.empty()) out.push_back(item);
    return out;
}

// Stage-2 settings to try (--set=KEY=VALUE, repeatable): smoothness, smoothness_vartheta,
// prior_sigma_empty, prior_sigma_data, max_iterations,
// reciprocity_sigma, smoothness_reference_samples (0: no sparse-data scaling of λ). False (with a message) for an unknown key.
bool apply_overrides(FitOptions& o, const std::map<std::string, double>& overrides) {
    for (const auto& [k, v] : overrides) {
        if (k == "smoothness") o.table.smoothness = v;
        else if (k == "smoothness_vartheta") o.table.smoothness_axis[1] = v;
        else if (k == "prior_sigma_empty") o.table.prior_sigma_empty = v;
        else if (k == "prior_sigma_data") o.table.prior_sigma_data = v;
        else if (k == "max_iterations") o.table.max_iterations = int(v);
        else if (k == "reciprocity_sigma") o.table.reciprocity_sigma = v;
        else if (k == "smoothness_reference_samples") o.table.smoothness_reference_samples = v;
        else {
            std::fprintf(stderr, "fit_bench: unknown --set key '%s'\n", k.c_str());
            return false;
        }
    }
    return true;
}

// Runs in the child: fit one configuration and write one line of numbers to `fd`.
[[noreturn]] void fit_in_child(const Config& c, int threads, int fd, bool verbose) {
    if (!verbose) set_log_level(LogLevel::Error);
    auto truth = make_analytic_brdf("pearl-colorshift");
    if (!truth) std::_Exit(3);
    Result<SampleSet> samples = Error{ErrorCode::InvalidArgument, "no input"};
    if (c.input_file.empty()) {
        SyntheticSampleOptions so;
        so.layout = SampleLayout::Random;
        so.count = c.count;
        if (c.uniform()) {
            so.layout = SampleLayout::Uniform;
            so.n_sigma = c.lattice[0];
            so.n_vartheta = c.lattice[1];
            so.n_phi = c.lattice[2];
        }
        so.max_sigma_deg = 70;
        so.max_theta_o_deg = 80;
        so.noise = c.noise.model;
        so.seed = 1;
        samples = synthesize_samples(**truth, so);
    } else {
        samples = read_measured(c.input_file);
    }
    if (!samples) {
        std::fprintf(stderr, "fit_bench: %s\n", samples.error().to_string().c_str());
        std::_Exit(4);
    }
    auto options = fit_options_for_preset(c.preset);
    if (!options) std::_Exit(5);
    if (c.input_file.empty()) options->ground_truth = truth->get();
    options->bands = c.bands;
    options->threads = threads;
    if (!apply_overrides(*options, c.overrides)) std::_Exit(5);
    options->holdout_fraction = 0.1;
    options->single_lobe_baseline = c.single_lobe;
    const auto t0 = std::chrono::steady_clock::now();
    auto fit = fit_brdf(*samples, *options);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!fit) {
        std::fprintf(stderr, "fit failed: %s\n", fit.error().to_string().c_str());
        std::_Exit(6);
    }
    const FitReport& r = fit->report;
    // Converged: every band's stage-2 solve stopped on a tolerance, not on its iteration cap.
    bool converged = !r.stage2.bands.empty();
    for (const auto& b : r.stage2.bands) converged = converged && b.termination == "CONVERGENCE";
    char line[512];
    const int n = std::snprintf(line, sizeof line, "%.6g %.6g %.6g %.6g %.6g %d %.6g %.6g\n", seconds,
                                r.heldout_log_rmse_all, r.noise_floor_log_rmse_all, r.multi_angle_max_delta_e00,
                                r.max_albedo.albedo, converged ? 1 : 0, r.heldout_delta_e00_median,
                                r.heldout_delta_e00_p95);
    if (n > 0 && ::write(fd, line, size_t(n)) != n) std::_Exit(7);
    // Then the report as one line of JSON, without the models' parameters (large, and not what
    // the tables show). The parent drains the pipe while waiting, so its size does not matter.
    nlohmann::json j = r.to_json();
    j.erase("prior");
    j.erase("stage1");
    if (j["single_lobe_baseline"].is_object()) j["single_lobe_baseline"].erase("model");
    j["stage2"] = {{"converged", converged}};
    const std::string text = j.dump() + "\n";
    for (size_t done = 0; done < text.size();) {
        const ssize_t w = ::write(fd, text.data() + done, text.size() - done);
        if (w <= 0) std::_Exit(7);
        done += size_t(w);
    }
    std::_Exit(0);
}

Outcome run(const Config& c, int threads, double timeout_s, bool verbose) {
    Outcome out;
    out.config = c;
    int pipe_fd[2];
    if (::pipe(pipe_fd) != 0) {
        out.failure = std::string("pipe: ") + std::strerror(errno);
        return out;
    }
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::close(pipe_fd[0]);
        fit_in_child(c, threads, pipe_fd[1], verbose);
    }
    ::close(pipe_fd[1]);
    if (pid < 0) {
        ::close(pipe_fd[0]);
        out.failure = std::string("fork: ") + std::strerror(errno);
        return out;
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    int status = 0;
    rusage usage{};
    bool timed_out = false;
    std::string text;
    char buf[4096];
    // Non-blocking reads while waiting: a child whose output exceeds the pipe's buffer would
    // otherwise block in write() until the time limit.
    ::fcntl(pipe_fd[0], F_SETFL, ::fcntl(pipe_fd[0], F_GETFL) | O_NONBLOCK);
    auto drain = [&] {
        for (ssize_t n; (n = ::read(pipe_fd[0], buf, sizeof buf)) > 0;) text.append(buf, size_t(n));
    };
    for (;;) {
        drain();
        const pid_t done = ::wait4(pid, &status, WNOHANG, &usage);
        if (done == pid) break;
        if (std::chrono::steady_clock::now() > deadline) {
            ::kill(pid, SIGKILL);
            ::wait4(pid, &status, 0, &usage);
            timed_out = true;
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    drain();
    ::close(pipe_fd[0]);
    out.peak_mib = double(usage.ru_maxrss) / 1024.0;  // Linux: KiB
    out.cpu_s = double(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                1e-6 * double(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
    if (timed_out) {
        out.failure = "timeout after " + std::to_string(int(timeout_s)) + " s";
        out.seconds = timeout_s;
        return out;
    }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        out.failure = WIFSIGNALED(status) ? "killed by signal " + std::to_string(WTERMSIG(status))
                                          : "exit " + std::to_string(WEXITSTATUS(status));
        return out;
    }
    int converged = 0;
    if (std::sscanf(text.c_str(), "%lf %lf %lf %lf %lf %d %lf %lf", &out.seconds, &out.heldout, &out.noise_floor,
                    &out.max_delta_e, &out.max_albedo, &converged, &out.heldout_delta_e_median,
                    &out.heldout_delta_e_p95) != 8) {
        out.failure = "unreadable child output";
        return out;
    }
    out.converged = converged != 0;
    const size_t nl = text.find('\n');
    if (nl != std::string::npos) {
        out.report = nlohmann::json::parse(text.substr(nl + 1), nullptr, /*allow_exceptions=*/false);
        if (out.report.is_discarded()) {
            out.failure = "unreadable child report";
            return out;
        }
    }
    out.ok = true;
    return out;
}

// Points not dominated in (time, ratio) — both smaller is better — sorted by time.
std::vector<const Outcome*> pareto_front(const std::vector<const Outcome*>& points) {
    std::vector<const Outcome*> sorted = points;
    std::sort(sorted.begin(), sorted.end(), [](auto* a, auto* b) { return a->seconds < b->seconds; });
    std::vector<const Outcome*> front;
    double best = std::numeric_limits<double>::infinity();
    for (const Outcome* p : sorted)
        if (p->ratio() < best) {
            front.push_back(p);
            best = p->ratio();
        }
    return front;
}

// The Pareto plot's layout: log axes over the points' range in wall time and error ratio, the
// legend in the margin on the right.
struct ParetoFrame {
    static constexpr int width = 1000, height = 700, left = 110, right = 220, top = 50, bottom = 90;
    plot::LogAxes axes{cv::Rect(left, top, width - left - right, height - top - bottom)};
};

ParetoFrame pareto_frame(const std::vector<const Outcome*>& ok) {
    double tmin = 1e300, tmax = 0, rmin = 1e300, rmax = 0;
    for (auto* o : ok) {
        tmin = std::min(tmin, o->seconds), tmax = std::max(tmax, o->seconds);
        rmin = std::min(rmin, o->ratio()), rmax = std::max(rmax, o->ratio());
    }
    ParetoFrame f;
    std::tie(f.axes.lx0, f.axes.lx1) = plot::decades(std::max(tmin, 1e-2), tmax);
    std::tie(f.axes.ly0, f.axes.ly1) = plot::decades(std::min(rmin, 1.0), rmax);
    return f;
}

// Grid, labels, the frame, the target lines and the titles.
void draw_pareto_axes(cv::Mat& img, const ParetoFrame& f) {
    plot::draw_log_grid(img, f.axes, {1}, {1, 2, 5});
    plot::draw_frame(img, f.axes.area);
    // Target lines of docs/fitting.md (ratio 1.5 balanced, 1.25 accurate).
    for (double target : {1.25, 1.5}) plot::draw_hline(img, f.axes, target, cv::Scalar(120, 120, 255));
    plot::text(img, "wall time of the fit (s), 2 cores", {f.left + 180, f.height - 30}, 0.6);
    plot::vertical_text(img, "held-out log-RMSE / noise floor (1)", {10, f.top + 40}, 420, 30, 20, 0.6);
    plot::text(img, "brdfkit fit: pearl-colorshift, random plan, 10 % held out (red lines: targets 1.25, 1.5)",
               {f.left, 30}, 0.5);
}

const std::map<std::string, cv::Scalar>& preset_colours() {
    static const std::map<std::string, cv::Scalar> colour = {
        {"fast", {40, 160, 40}}, {"balanced", {200, 120, 0}}, {"accurate", {30, 30, 200}}};
    return colour;
}

// Per noise level its Pareto front as a grey line, then every fit as a marker (one shape per
// noise level) in its preset's colour labelled with its sample count (or plan).
void draw_pareto_points(cv::Mat& img, const ParetoFrame& f, const std::vector<const Outcome*>& ok) {
    auto colour_of = [&](const std::string& p) {
        auto it = preset_colours().find(p);
        return it == preset_colours().end() ? cv::Scalar(100, 100, 100) : it->second;
    };
    const auto& levels = noise_levels();
    for (size_t n = 0; n < levels.size(); ++n) {
        std::vector<const Outcome*> same;
        for (auto* o : ok)
            if (o->config.noise.name == levels[n].name) same.push_back(o);
        const auto front = pareto_front(same);
        std::vector<cv::Point> line;
        for (const Outcome* o : front) line.push_back(f.axes.at(o->seconds, o->ratio()));
        plot::draw_polyline(img, line, cv::Scalar(150, 150, 150));
        for (auto* o : same) {
            const cv::Point c = f.axes.at(o->seconds, o->ratio());
            plot::draw_marker(img, c, plot::marker(n), colour_of(o->config.preset));
            plot::text(img, o->config.uniform() ? o->config.plan()
                            : o->config.count >= 1000 ? cv::format("%dk", o->config.count / 1000) : cv::format("%d", o->config.count),
                       c + cv::Point(8, -6), 0.4, cv::Scalar(80, 80, 80));
        }
    }
}

void draw_pareto_legend(cv::Mat& img, const ParetoFrame& f) {
    const int x = f.width - f.right + 20;
    int y = f.top + 10;
    for (const auto& [name, col] : preset_colours()) {
        plot::legend_line(img, {x, y}, col, name);
        y += 25;
    }
    y += 10;
    const auto& levels = noise_levels();
    for (size_t n = 0; n < levels.size(); ++n) {
        plot::legend_marker(img, {x, y}, plot::marker(n), plot::kBlack, levels[n].name + " noise");
        y += 25;
    }
    plot::text(img, "grey: Pareto front", {x, y + 10}, 0.45);
    plot::text(img, "labels: sample count", {x, y + 35}, 0.45);
}

// Log-log scatter: x wall time (s), y held-out log-RMSE / noise floor.
void write_plot(const std::vector<Outcome>& outcomes, const std::string& path) {
    std::vector<const Outcome*> ok;
    for (const auto& o : outcomes)
        if (o.ok && o.noise_floor > 0) ok.push_back(&o);
    if (ok.empty()) return;
    const ParetoFrame frame = pareto_frame(ok);
    cv::Mat img(frame.height, frame.width, CV_8UC3, plot::kWhite);
    draw_pareto_axes(img, frame);
    draw_pareto_points(img, frame, ok);
    draw_pareto_legend(img, frame);
    plot::write_png(img, path, "fit_bench");
}

// --json=FILE: one object per fit — its configuration, wall time and peak RSS measured from
// outside the child, and the child's FitReport (FitReport::to_json without the model
// parameters). Input files are named by their file name only. False (with a message) when the
// file cannot be written.
bool write_json(const std::vector<Outcome>& outcomes, const std::string& mode, int threads, const std::string& path) {
    if (path.empty()) return true;
    nlohmann::json fits = nlohmann::json::array();
    for (const Outcome& o : outcomes) {
        const Config& c = o.config;
        nlohmann::json f = {{"preset", c.preset},       {"ok", o.ok},           {"failure", o.failure},
                            {"wall_s", o.seconds},      {"cpu_s", o.cpu_s}, {"peak_mib", o.peak_mib}, {"converged", o.converged},
                            {"single_lobe", c.single_lobe}, {"overrides", c.overrides}};
        if (c.input_file.empty()) {
            f["truth"] = "pearl-colorshift";
            f["layout"] = c.uniform() ? "uniform" : "random";
            f["plan"] = c.plan();
            f["noise"] = c.noise.name;
            f["noise_model"] = {{"relative", c.noise.model.relative}, {"floor_per_sr", c.noise.model.floor_per_sr}};
        } else {
            f["input"] = std::filesystem::path(c.input_file).filename().string();
            f["bands"] = c.bands_name;
        }
        f["report"] = o.report;
        fits.push_back(std::move(f));
    }
    std::ofstream out(path);
    out << nlohmann::json{{"mode", mode}, {"threads", threads}, {"fits", fits}}.dump(1) << '\n';
    if (!out) {
        std::fprintf(stderr, "fit_bench: could not write %s\n", path.c_str());
        return false;
    }
    return true;
}

// --measured: measured files fitted per preset with `bands` (the FitSlow.Cornell* fit: the
// preset's options, 10 % held out, seed 1), each in a child. The log-RMSE above 3 ε is the
// metric that means something on dark files (below it log(max(f, 0) + ε) is noise).
int measured_main(const std::vector<std::string>& files, const std::vector<std::string>& presets,
                  const std::string& bands_name, int threads, double timeout_s, bool verbose,
                  const std::string& json_path) {
    auto bands = parse_fit_bands(bands_name);
    if (!bands) {
        std::fprintf(stderr, "fit_bench: %s\n", bands.error().message.c_str());
        return 2;
    }
    std::printf("%-28s %-9s %-5s %8s %8s %9s %9s %7s %9s %7s %7s %7s\n", "input", "preset", "bands", "time_s", "peak_MiB",
                "heldout", "above3eps", "share", "prior", "dE00med", "dE00p95", "albedo");
    std::vector<Outcome> outcomes;
    bool all_ok = true;
    for (const auto& file : files)
        for (const auto& p : presets) {
            Config c;
            c.preset = p;
            c.input_file = file;
            c.bands = *bands;
            c.bands_name = bands_name;
            outcomes.push_back(run(c, threads, timeout_s, verbose));
            const Outcome& o = outcomes.back();
            const std::string name = std::filesystem::path(file).filename().string();
            if (o.ok) {
                const nlohmann::json& r = o.report;
                std::printf("%-28s %-9s %-5s %8.2f %8.0f %9.4f %9.4f %6.0f%% %9.4f %7.2f %7.2f %7.3f\n", name.c_str(), p.c_str(),
                            bands_name.c_str(), o.seconds, o.peak_mib, o.heldout,
                            r.value("/heldout_log_rmse_above_floor/value"_json_pointer, 0.0),
                            100 * r.value("/heldout_log_rmse_above_floor/fraction_of_values"_json_pointer, 0.0),
                            r.value("prior_heldout_log_rmse", 0.0), o.heldout_delta_e_median, o.heldout_delta_e_p95,
                            o.max_albedo);
            } else {
                std::printf("%-28s %-9s %-5s %s\n", name.c_str(), p.c_str(), bands_name.c_str(), o.failure.c_str());
                all_ok = false;
            }
            std::fflush(stdout);
        }
    if (!write_json(outcomes, "measured", threads, json_path)) return 1;
    return all_ok ? 0 : 1;
}

// What --bands costs: the same measured file fitted with its own bands, reduced to XYZ and to
// RGB. Log-RMSE is not comparable across band sets, so the comparison is the held-out CIEDE2000
// (D65, 10° for spectral input) and the time.
int bands_study_main(const std::string& file, const std::vector<std::string>& presets, int threads, double timeout_s,
                     bool verbose, const std::string& json_path) {
    std::vector<Outcome> outcomes;
    std::printf("input %s\n%-9s %-6s %9s %9s %10s %12s %12s\n", file.c_str(), "preset", "bands", "time_s", "peak_MiB",
                "heldout", "dE00_median", "dE00_p95");
    for (const auto& p : presets)
        for (auto [bands, name] : {std::pair{FitBands::Input, "input"}, {FitBands::Xyz, "xyz"}, {FitBands::Rgb, "rgb"}}) {
            Config c;
            c.preset = p;
            c.input_file = file;
            c.bands = bands;
            c.bands_name = name;
            outcomes.push_back(run(c, threads, timeout_s, verbose));
            const Outcome& o = outcomes.back();
            if (o.ok)
                std::printf("%-9s %-6s %9.2f %9.0f %10.4f %12.3f %12.3f\n", p.c_str(), name, o.seconds, o.peak_mib,
                            o.heldout, o.heldout_delta_e_median, o.heldout_delta_e_p95);
            else
                std::printf("%-9s %-6s %s\n", p.c_str(), name, o.failure.c_str());
            std::fflush(stdout);
        }
    return write_json(outcomes, "bands-study", threads, json_path) ? 0 : 1;
}

// ---- the hue study: does a fit follow the colour travel of a goniochromatic paint? ----------
//
// The measured file's in-plane samples at the incidences `sigmas_deg` (the Cornell files measure
// σ = 10°, 20°, ..., 80°, so the multi-angle incidence 45° itself is bracketed by 40° and 50°) are
// the hue path (hue_travel.h). Unless `path_in_training`, they are taken out of the input before
// the fit, so the table and the single-lobe baseline predict them (held out by construction; the
// fit's own random 10 % hold-out comes on top). Printed per preset and σ: mean and max ΔE00 of
// the table, the single-lobe baseline and the stage-1 prior against the measured path, their
// h_ab ranges and mean |Δh_ab| (points with C*ab ≥ 2), and the fit's held-out relative errors.

struct HuePanel {
    double sigma_deg = 0;
    std::vector<HuePathPoint> measured, table_dense, single_dense;
    std::vector<HuePathPoint> table_at_measured;
};

// Points brighter than the white (L* > 100: the specular highlight, a reflectance factor
// above 1) are not drawn: CIELAB's a*, b* grow with lightness there and would set the scale.
bool drawn_in_hue_plot(const HuePathPoint& h) { return h.lab.l <= 100; }

// One common, square scale for every panel (a* and b* in the same units): the extent of all
// drawn points with some margin, rounded to 5 units.
std::pair<double, double> hue_plot_range(const std::vector<HuePanel>& panels) {
    double lo = -5, hi = 5;
    for (const auto& p : panels)
        for (const auto* v : {&p.measured, &p.table_dense, &p.single_dense})
            for (const auto& h : *v) {
                if (!drawn_in_hue_plot(h)) continue;
                lo = std::min({lo, h.lab.a, h.lab.b});
                hi = std::max({hi, h.lab.a, h.lab.b});
            }
    return {5 * std::floor((lo - 2) / 5), 5 * std::ceil((hi + 2) / 5)};
}

// One panel of the a*b* plot: its place in the image and its mapping of (a*, b*) to pixels.
struct HuePanelFrame {
    static constexpr int pw = 620, ph = 620, left = 80, bottom = 70, top = 70, right = 20;
    int x0 = 0, y0 = top;
    double lo = 0, hi = 1;

    cv::Point at(const Lab& l) const {
        return cv::Point(x0 + int((l.a - lo) / (hi - lo) * pw), y0 + ph - int((l.b - lo) / (hi - lo) * ph));
    }
};

void draw_hue_panel_axes(cv::Mat& img, const HuePanelFrame& f, double sigma_deg) {
    const int pw = f.pw, ph = f.ph, x0 = f.x0, y0 = f.y0;
    const cv::Scalar grey(215, 215, 215), axis(150, 150, 150);
    const double lo = f.lo, hi = f.hi;
    const double step = hi - lo > 60 ? 10 : 5;
    for (double v = lo; v <= hi + 1e-9; v += step) {
        const cv::Point a = f.at({0, v, lo}), b = f.at({0, v, hi}), c = f.at({0, lo, v}), d = f.at({0, hi, v});
        const bool zero = std::abs(v) < 1e-9;
        cv::line(img, a, b, zero ? axis : grey, 1);
        cv::line(img, c, d, zero ? axis : grey, 1);
        plot::text(img, cv::format("%g", v), {a.x - 12, y0 + ph + 20}, 0.45);
        plot::text(img, cv::format("%g", v), {x0 - 40, c.y + 5}, 0.45);
    }
    plot::draw_frame(img, cv::Rect(x0, y0, pw, ph));
    plot::text(img, "a* (CIELAB, D65)", {x0 + pw / 2 - 70, y0 + ph + 48}, 0.55);
    plot::vertical_text(img, "b* (CIELAB, D65)", {x0 - 72, y0 + ph / 2 - 100}, 200, 26, 18, 0.55);
    plot::text(img, cv::format("incidence sigma = %g deg, in-plane aspecular path", sigma_deg), {x0, y0 - 12}, 0.55);
}

// The models' dense paths, then the measured points (labelled with γ) joined to the table's
// values at the same angles.
void draw_hue_panel_paths(cv::Mat& img, const HuePanelFrame& f, const HuePanel& p) {
    const cv::Scalar blue(200, 90, 20), orange(0, 140, 255);
    auto polyline = [&](const std::vector<HuePathPoint>& v, cv::Scalar col, int thick) {
        for (size_t i = 1; i < v.size(); ++i)
            if (drawn_in_hue_plot(v[i - 1]) && drawn_in_hue_plot(v[i]))
                plot::draw_line(img, f.at(v[i - 1].lab), f.at(v[i].lab), col, thick);
    };
    polyline(p.single_dense, orange, 2);
    polyline(p.table_dense, blue, 2);
    const HuePathPoint* prev = nullptr;
    for (size_t i = 0; i < p.measured.size(); ++i) {
        if (!drawn_in_hue_plot(p.measured[i])) continue;
        const cv::Point m = f.at(p.measured[i].lab);
        if (prev) plot::draw_line(img, f.at(prev->lab), m, cv::Scalar(120, 120, 120));
        prev = &p.measured[i];
        if (i < p.table_at_measured.size() && drawn_in_hue_plot(p.table_at_measured[i])) {
            plot::draw_line(img, m, f.at(p.table_at_measured[i].lab), cv::Scalar(230, 160, 120));
            cv::circle(img, f.at(p.table_at_measured[i].lab), 3, blue, cv::FILLED, cv::LINE_AA);
        }
        cv::circle(img, m, 5, plot::kBlack, cv::FILLED, cv::LINE_AA);
        plot::text(img, cv::format("%.0f", p.measured[i].aspecular_deg), m + cv::Point(7, -5), 0.4, cv::Scalar(60, 60, 60));
    }
}

void draw_hue_panel_legend(cv::Mat& img, const HuePanelFrame& f) {
    const int x0 = f.x0;
    const cv::Scalar blue(200, 90, 20), orange(0, 140, 255);
    int y = f.y0 + 20;
    cv::circle(img, {x0 + 20, y}, 5, plot::kBlack, cv::FILLED, cv::LINE_AA);
    plot::text(img, "measured (held out), label: aspecular angle (deg)", {x0 + 35, y + 5}, 0.45);
    y += 22;
    plot::draw_line(img, {x0 + 10, y}, {x0 + 30, y}, blue, 2);
    plot::text(img, "fitted table (dots: at the measured angles)", {x0 + 35, y + 5}, 0.45);
    y += 22;
    plot::draw_line(img, {x0 + 10, y}, {x0 + 30, y}, orange, 2);
    plot::text(img, "best single analytic lobe (libbsdf-like)", {x0 + 35, y + 5}, 0.45);
    y += 22;
    plot::text(img, "not drawn: L* > 100 (the specular highlight)", {x0 + 10, y + 5}, 0.45, cv::Scalar(90, 90, 90));
}

// a*b* plot, one panel per incidence: measured points (black, labelled with γ), the table's
// path (blue) and the single-lobe baseline's (orange) over the measured γ range.
void write_hue_plot(const std::vector<HuePanel>& panels, const std::string& title, const std::string& path) {
    if (panels.empty()) return;
    using F = HuePanelFrame;
    const int width = int(panels.size()) * (F::pw + F::left + F::right), height = F::ph + F::top + F::bottom + 40;
    cv::Mat img(height, width, CV_8UC3, plot::kWhite);
    plot::text(img, title, {F::left, 30}, 0.6);
    const auto [lo, hi] = hue_plot_range(panels);
    for (size_t k = 0; k < panels.size(); ++k) {
        HuePanelFrame frame;
        frame.x0 = int(k) * (F::pw + F::left + F::right) + F::left;
        frame.lo = lo;
        frame.hi = hi;
        draw_hue_panel_axes(img, frame, panels[k].sigma_deg);
        draw_hue_panel_paths(img, frame, panels[k]);
        draw_hue_panel_legend(img, frame);
    }
    plot::write_png(img, path, "fit_bench");
}

// The measured file read and reduced to `bands_name` (the fit would do the same), so the
// measured colours go through the same bands as the fit's. 0, or the exit code after a message.
int read_hue_study_input(const std::string& file, const std::string& bands_name, SampleSet& set) {
    auto raw = read_measured(file);
    if (!raw) {
        std::fprintf(stderr, "fit_bench: %s\n", raw.error().to_string().c_str());
        return 1;
    }
    auto bands = parse_fit_bands(bands_name);
    if (!bands) {
        std::fprintf(stderr, "fit_bench: %s\n", bands.error().message.c_str());
        return 2;
    }
    set = std::move(*raw);
    if (*bands != FitBands::Input) {
        auto r = reduce_bands(set, *bands == FitBands::Rgb ? BandReduction::Rgb : BandReduction::Xyz);
        if (!r) {
            std::fprintf(stderr, "fit_bench: %s\n", r.error().message.c_str());
            return 1;
        }
        set = std::move(*r);
    }
    return 0;
}

// The measured in-plane path at each incidence, printed; `on_path` marks its samples.
std::vector<HuePanel> measured_panels(const SampleSet& set, const BandColor& color, const std::vector<double>& sigmas_deg,
                                      std::vector<bool>& on_path) {
    std::vector<HuePanel> panels;
    on_path.assign(set.samples.size(), false);
    for (double s : sigmas_deg) {
        HuePanel p;
        p.sigma_deg = s;
        p.measured = measured_hue_path(set, color, s);
        for (const auto& h : p.measured) on_path[h.sample] = true;
        std::printf("sigma %g deg: %zu in-plane samples, aspecular %.1f .. %.1f deg, measured h_ab range %.1f deg\n", s,
                    p.measured.size(), p.measured.empty() ? 0.0 : p.measured.front().aspecular_deg,
                    p.measured.empty() ? 0.0 : p.measured.back().aspecular_deg, hue_range_deg(p.measured));
        // (h_ab range over the points with C*ab >= 5; the dark end turns through every hue from noise.)
        for (const auto& h : p.measured)
            std::printf("  %7.1f  L* %6.2f a* %7.2f b* %7.2f  C* %6.2f h %7.1f\n", h.aspecular_deg, h.lab.l, h.lab.a, h.lab.b,
                        h.chroma(), h.hue_deg());
        panels.push_back(std::move(p));
    }
    return panels;
}

// The fit's summary line and its JSON (without the panels).
nlohmann::json hue_fit_summary(const std::string& preset, const FitReport& r, double seconds) {
    std::printf("%s %s: %.1f s; held-out relative error (f > 3 eps, %lld values) table median %.1f %% p95 %.1f %%, "
                "single lobe %.1f %% / %.1f %%; held-out dE00 median table %.2f, single lobe %.2f\n",
                preset.c_str(), r.grid.c_str(), seconds, (long long)r.heldout_relative.values,
                100 * r.heldout_relative.median, 100 * r.heldout_relative.p95,
                100 * r.single_lobe.heldout_relative.median, 100 * r.single_lobe.heldout_relative.p95,
                r.heldout_delta_e00_median, r.single_lobe.heldout_delta_e00_median);
    return {{"preset", preset},
            {"grid", r.grid},
            {"wall_s", seconds},
            {"heldout_relative_values", r.heldout_relative.values},
            {"heldout_relative", {{"table_median", r.heldout_relative.median}, {"table_p95", r.heldout_relative.p95},
                                  {"single_lobe_median", r.single_lobe.heldout_relative.median},
                                  {"single_lobe_p95", r.single_lobe.heldout_relative.p95}}},
            {"heldout_dE00_median", {{"table", r.heldout_delta_e00_median},
                                     {"single_lobe", r.single_lobe.heldout_delta_e00_median}}},
            {"panels", nlohmann::json::array()}};
}

// The fitted models, each as a BandEvaluator.
struct HueModels {
    BandEvaluator table, single, prior;
};

HueModels hue_models(const FitResult& fit, int nb) {
    const BrdfTable* table = &fit.table;
    const AnalyticPrior* single = &*fit.single_lobe;
    const AnalyticPrior* prior = &fit.prior;
    return {[table, tv = std::vector<float>(static_cast<size_t>(nb))](const SpecularCoordsd& c, std::span<double> f) mutable {
                table->eval(c, std::span<float>(tv));
                for (size_t b = 0; b < tv.size(); ++b) f[b] = tv[b];
            },
            [single](const SpecularCoordsd& c, std::span<double> f) { single->eval(c, f); },
            [prior](const SpecularCoordsd& c, std::span<double> f) { prior->eval(c, f); }};
}

// Each model's path against the measured one at a panel's incidence, printed and as JSON; the
// table's path at the measured angles and both dense paths into the panel, for the plot.
nlohmann::json compare_panel(HuePanel& p, const HueModels& models, int nb, const BandColor& color) {
    nlohmann::json panel = {{"sigma_deg", p.sigma_deg},
                            {"measured_points", p.measured.size()},
                            {"aspecular_min_deg", p.measured.front().aspecular_deg},
                            {"aspecular_max_deg", p.measured.back().aspecular_deg},
                            {"measured_hue_range_deg", hue_range_deg(p.measured)},
                            {"models", nlohmann::json::array()}};
    for (auto [name, eval] : {std::pair{"table", &models.table}, {"single-lobe", &models.single}, {"prior", &models.prior}}) {
        const auto path = model_hue_path(*eval, nb, color, p.measured);
        const HueTravelComparison c = compare_hue_paths(p.measured, path);
        std::printf("  %-6g %-12s %6d %9.2f %11.2f %8.2f %10.1f %10.1f %12.1f\n", p.sigma_deg, name, c.points,
                    c.mean_delta_e00, c.median_delta_e00, c.max_delta_e00, c.model_hue_range_deg,
                    c.reference_hue_range_deg, c.mean_abs_hue_difference_deg);
        panel["models"].push_back({{"model", name},
                                   {"points", c.points},
                                   {"dE00_mean", c.mean_delta_e00},
                                   {"dE00_median", c.median_delta_e00},
                                   {"dE00_max", c.max_delta_e00},
                                   {"hue_range_deg", c.model_hue_range_deg},
                                   {"reference_hue_range_deg", c.reference_hue_range_deg},
                                   {"mean_abs_hue_difference_deg", c.mean_abs_hue_difference_deg}});
        if (std::string(name) == "table") p.table_at_measured = path;
    }
    std::vector<double> dense;
    for (double g = p.measured.front().aspecular_deg; g <= p.measured.back().aspecular_deg; g += 0.5) dense.push_back(g);
    p.table_dense = model_hue_path(models.table, nb, color, p.sigma_deg, dense);
    p.single_dense = model_hue_path(models.single, nb, color, p.sigma_deg, dense);
    return panel;
}

// One preset's fit of `input` with the single-lobe baseline, compared on every panel. 0, or the
// exit code after a message.
int hue_study_fit(const std::string& preset, const SampleSet& input, const BandColor& color, int threads,
                  const std::map<std::string, double>& overrides, std::vector<HuePanel>& panels, nlohmann::json& fit_json) {
    auto o = fit_options_for_preset(preset);
    if (!o) {
        std::fprintf(stderr, "fit_bench: %s\n", o.error().message.c_str());
        return 2;
    }
    o->bands = FitBands::Input;  // already reduced
    o->threads = threads;
    o->single_lobe_baseline = true;
    if (!apply_overrides(*o, overrides)) return 2;
    const auto t0 = std::chrono::steady_clock::now();
    auto fit = fit_brdf(input, *o);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!fit) {
        std::fprintf(stderr, "fit_bench: %s\n", fit.error().to_string().c_str());
        return 1;
    }
    fit_json = hue_fit_summary(preset, fit->report, seconds);
    const int nb = int(input.bands.size());
    const HueModels models = hue_models(*fit, nb);
    std::printf("  %-6s %-12s %6s %9s %11s %8s %10s %10s %12s\n", "sigma", "model", "points", "dE00mean", "dE00median",
                "dE00max", "h_range", "meas_range", "mean|dh|");
    for (HuePanel& p : panels)
        if (!p.measured.empty()) fit_json["panels"].push_back(compare_panel(p, models, nb, color));
    std::fflush(stdout);
    return 0;
}

int hue_study_main(const std::string& file, const std::vector<std::string>& presets, const std::string& bands_name,
                   const std::vector<double>& sigmas_deg, bool path_in_training, int threads,
                   const std::string& plot_path, const std::map<std::string, double>& overrides,
                   const std::string& json_path) {
    set_log_level(LogLevel::Error);
    nlohmann::json out = {{"mode", "hue-study"},
                          {"input", std::filesystem::path(file).filename().string()},
                          {"bands", bands_name},
                          {"path_in_training", path_in_training},
                          {"threads", threads},
                          {"fits", nlohmann::json::array()}};
    SampleSet set;
    if (const int rc = read_hue_study_input(file, bands_name, set); rc != 0) return rc;
    std::vector<TableBand> tbands;
    for (const Band& b : set.bands) tbands.push_back({b.name, b.center_nm});
    auto color = BandColor::create(tbands);
    if (!color) {
        std::fprintf(stderr, "fit_bench: %s\n", color.error().message.c_str());
        return 1;
    }
    std::vector<bool> on_path;
    std::vector<HuePanel> panels = measured_panels(set, *color, sigmas_deg, on_path);
    SampleSet input = set;
    if (!path_in_training) {
        input.samples.clear();
        for (size_t i = 0; i < set.samples.size(); ++i)
            if (!on_path[i]) input.samples.push_back(set.samples[i]);
    }
    std::printf("fit input: %zu of %zu samples (%s), bands %s, colour %s\n", input.samples.size(), set.samples.size(),
                path_in_training ? "path samples included" : "path samples held out", bands_name.c_str(),
                color->observer_note());
    out["samples"] = set.samples.size();
    out["training_samples"] = input.samples.size();
    out["colour"] = color->observer_note();
    for (const std::string& preset : presets) {
        nlohmann::json fit_json;
        if (const int rc = hue_study_fit(preset, input, *color, threads, overrides, panels, fit_json); rc != 0) return rc;
        if (!plot_path.empty() && &preset == &presets.front()) {
            const std::string title = "Hue travel, " + std::filesystem::path(file).filename().string() + ": fit `" + preset +
                                      "` (" + bands_name + " bands; " + color->observer_note() + ")";
            write_hue_plot(panels, title, plot_path);
        }
        out["fits"].push_back(std::move(fit_json));
    }
    if (!json_path.empty()) {
        std::ofstream f(json_path);
        f << out.dump(1) << '\n';
        if (!f) {
            std::fprintf(stderr, "fit_bench: could not write %s\n", json_path.c_str());
            return 1;
        }
    }
    return 0;
}

// What the command line asks for (the usage text of bench_main lists the options).
struct BenchArgs {
    std::vector<std::string> presets = {"fast", "balanced", "accurate"};
    std::vector<int> counts = {1000, 5000, 20000, 100000};
    std::vector<std::string> noises = {"low", "realistic", "high"};
    double timeout_s = 600;
    int threads = 2;
    std::string csv_path, plot_path, bands_study, hue_study, bands_name = "xyz", json_path;
    std::vector<std::string> measured;
    // --plans=PRESET:SxVxP,...: (preset, lattice) pairs replacing presets × counts.
    std::vector<std::pair<std::string, std::array<int, 3>>> plans;
    bool single_lobe = false, bands_given = false;
    std::vector<double> hue_sigmas = {40, 50};
    std::map<std::string, double> overrides;
    bool verbose = false, path_in_training = false, presets_given = false;
};

void print_usage() {
    std::fprintf(stderr,
                 "usage: fit_bench [--presets=fast,balanced,accurate] [--counts=1000,5000,20000,100000]\n"
                 "                 [--noise=low,realistic,high] [--timeout=S] [--threads=N] [--csv=F] [--plot=F.png]\n"
                 "       fit_bench --bands-study=MEASURED_FILE [--presets=...] [--timeout=S]\n"
                 "       fit_bench --hue-study=MEASURED_FILE [--presets=fast] [--bands=rgb|xyz|input]\n"
                 "                 [--hue-sigmas=40,50] [--path-in-training] [--plot=F.png] [--set=KEY=VALUE]\n"
                 "       fit_bench --measured=FILE[,FILE...] [--presets=...] [--bands=rgb|xyz|input]\n"
                 "       fit_bench --plans=PRESET:SxVxP[,...] [--noise=...] [--single-lobe]\n"
                 "       every mode: [--json=F] (machine-readable results, for bench/run)\n");
}

// --plans=PRESET:SxVxP,...; false (with a message) on a malformed item.
bool parse_plans(const std::string& v, std::vector<std::pair<std::string, std::array<int, 3>>>& plans) {
    for (const auto& item : split(v, ',')) {
        const size_t colon = item.find(':');
        std::array<int, 3> n{0, 0, 0};
        char tail = 0;
        if (colon == std::string::npos ||
            std::sscanf(item.c_str() + colon + 1, "%dx%dx%d%c", &n[0], &n[1], &n[2], &tail) != 3 || n[0] < 1 ||
            n[1] < 1 || n[2] < 1 || n[0] > 1024 || n[1] > 1024 || n[2] > 1024) {
            std::fprintf(stderr, "fit_bench: --plans wants PRESET:SIGMAxVARTHETAxPHI (each 1..1024), got '%s'\n",
                         item.c_str());
            return false;
        }
        plans.push_back({item.substr(0, colon), n});
    }
    return true;
}

// One option KEY=VALUE into `args`; false (with a message) when the option is unknown or bad.
// Numbers go through std::sto*, which throw on text that is not a number.
bool parse_option(const std::string& key, const std::string& v, BenchArgs& args) {
    if (key == "--presets") {
        args.presets = split(v, ',');
        args.presets_given = true;
    } else if (key == "--counts") {
        args.counts.clear();
        for (const auto& s : split(v, ',')) args.counts.push_back(std::stoi(s));
    } else if (key == "--noise") args.noises = split(v, ',');
    else if (key == "--timeout") args.timeout_s = std::stod(v);
    else if (key == "--threads") args.threads = std::stoi(v);
    else if (key == "--csv") args.csv_path = v;
    else if (key == "--plot") args.plot_path = v;
    else if (key == "--bands-study") args.bands_study = v;
    else if (key == "--hue-study") args.hue_study = v;
    else if (key == "--bands") {
        args.bands_name = v;
        args.bands_given = true;
    } else if (key == "--json") args.json_path = v;
    else if (key == "--measured") args.measured = split(v, ',');
    else if (key == "--single-lobe") args.single_lobe = true;
    else if (key == "--plans") return parse_plans(v, args.plans);
    else if (key == "--hue-sigmas") {
        args.hue_sigmas.clear();
        for (const auto& x : split(v, ',')) args.hue_sigmas.push_back(std::stod(x));
    } else if (key == "--path-in-training") args.path_in_training = true;
    else if (key == "--set") {
        const size_t e = v.find('=');
        if (e == std::string::npos) {
            std::fprintf(stderr, "fit_bench: --set=KEY=VALUE\n");
            return false;
        }
        args.overrides[v.substr(0, e)] = std::stod(v.substr(e + 1));
    } else if (key == "--verbose") args.verbose = true;
    else {
        print_usage();
        return false;
    }
    return true;
}

// The sweep's configurations: each noise level × (the plans, or presets × counts). False (with
// a message) for an unknown noise level.
bool sweep_configs(const BenchArgs& args, std::vector<Config>& configs) {
    for (const auto& noise_name : args.noises) {
        auto level = std::find_if(noise_levels().begin(), noise_levels().end(),
                                  [&](const NoiseLevel& l) { return l.name == noise_name; });
        if (level == noise_levels().end()) {
            std::fprintf(stderr, "fit_bench: unknown noise level '%s' (low, realistic, high)\n", noise_name.c_str());
            return false;
        }
        if (!args.plans.empty()) {
            for (const auto& [p, n] : args.plans) {
                Config c{p, 0, *level};
                std::copy(n.begin(), n.end(), c.lattice);
                c.overrides = args.overrides;
                c.single_lobe = args.single_lobe;
                configs.push_back(c);
            }
            continue;
        }
        for (const auto& p : args.presets)
            for (int n : args.counts) {
                Config c{p, n, *level};
                c.overrides = args.overrides;
                c.single_lobe = args.single_lobe;
                configs.push_back(c);
            }
    }
    return true;
}

void write_csv(const std::vector<Outcome>& outcomes, const std::string& path) {
    std::ofstream csv(path);
    csv << "preset,samples,noise,time_s,peak_mib,heldout_log_rmse,noise_floor,ratio,max_delta_e00,max_albedo,converged,failure\n";
    for (const auto& o : outcomes)
        csv << o.config.preset << ',' << o.config.plan() << ',' << o.config.noise.name << ',' << o.seconds << ','
            << o.peak_mib << ',' << o.heldout << ',' << o.noise_floor << ',' << o.ratio() << ',' << o.max_delta_e << ','
            << o.max_albedo << ',' << (o.converged ? 1 : 0) << ',' << o.failure << '\n';
    if (!csv) std::fprintf(stderr, "fit_bench: could not write %s\n", path.c_str());
}

// The sweep (or the plans): every configuration fitted in a child, one printed row each.
int sweep_main(const BenchArgs& args) {
    std::vector<Config> configs;
    if (!sweep_configs(args, configs)) return 2;
    std::printf("%-9s %9s %-9s %9s %9s %10s %10s %7s %7s %6s %s\n", "preset", "samples", "noise", "time_s", "peak_MiB",
                "heldout", "floor", "ratio", "dE00max", "albedo", "converged");
    std::vector<Outcome> outcomes;
    for (const auto& c : configs) {
        outcomes.push_back(run(c, args.threads, args.timeout_s, args.verbose));
        const Outcome& o = outcomes.back();
        if (o.ok)
            std::printf("%-9s %9s %-9s %9.2f %9.0f %10.4f %10.4f %7.2f %7.2f %6.3f %s\n", c.preset.c_str(), c.plan().c_str(),
                        c.noise.name.c_str(), o.seconds, o.peak_mib, o.heldout, o.noise_floor, o.ratio(), o.max_delta_e,
                        o.max_albedo, o.converged ? "yes" : "no (iteration cap)");
        else
            std::printf("%-9s %9s %-9s %s\n", c.preset.c_str(), c.plan().c_str(), c.noise.name.c_str(), o.failure.c_str());
        std::fflush(stdout);
    }
    if (!args.csv_path.empty()) write_csv(outcomes, args.csv_path);
    if (!args.plot_path.empty()) write_plot(outcomes, args.plot_path);
    return write_json(outcomes, args.plans.empty() ? "sweep" : "plans", args.threads, args.json_path) ? 0 : 1;
}

int bench_main(int argc, char** argv) {
    BenchArgs args;
    try {
        for (int i = 1; i < argc; ++i) {
            const std::string a = argv[i];
            const size_t eq = a.find('=');
            const std::string key = a.substr(0, eq), v = eq == std::string::npos ? "" : a.substr(eq + 1);
            if (!parse_option(key, v, args)) return 2;
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "fit_bench: bad option value (%s)\n", e.what());
        return 2;
    }
    if (!args.hue_study.empty()) {
        if (!args.presets_given) args.presets = {"fast"};
        return hue_study_main(args.hue_study, args.presets, args.bands_name, args.hue_sigmas, args.path_in_training,
                              args.threads, args.plot_path, args.overrides, args.json_path);
    }
    if (!args.bands_study.empty())
        return bands_study_main(args.bands_study, args.presets, args.threads, args.timeout_s, args.verbose, args.json_path);
    if (!args.measured.empty())
        return measured_main(args.measured, args.presets, args.bands_given ? args.bands_name : "rgb", args.threads,
                             args.timeout_s, args.verbose, args.json_path);
    return sweep_main(args);
}

}  // namespace
}  // namespace brdfkit

int main(int argc, char** argv) { return brdfkit::bench_main(argc, argv); }
