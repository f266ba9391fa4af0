// The fit's speed/accuracy trade (issue 5): preset × sample count × noise level on simulated
// measurements of a layered paint with colour travel (core's `pearl-colorshift`), each fit in a
// child process so its wall time and peak memory are its own (getrusage of the child, not of the
// bench), with a per-fit time limit so one slow configuration cannot stall the sweep.
//
//   fit_bench [--presets=fast,balanced,accurate] [--counts=1000,5000,20000,100000]
//             [--noise=low,realistic,high] [--timeout=600] [--threads=2]
//             [--csv=docs/fit_bench.csv] [--plot=docs/images/fit_pareto.png]
//   fit_bench --bands-study=../shared/data/brdf/cornell_mystique.brdf [--presets=fast,balanced]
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
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/fitting/fit.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/fitting/synthetic_samples.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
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
#include <string>
#include <thread>
#include <vector>

namespace brdfkit {
namespace {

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
};

struct Outcome {
    Config config;
    bool ok = false;
    std::string failure;  // "timeout after 600 s", "exit 1", ...
    double seconds = 0, peak_mib = 0;
    double heldout = 0, noise_floor = 0, max_delta_e = 0, max_albedo = 0;
    double heldout_delta_e_median = 0, heldout_delta_e_p95 = 0;
    bool converged = false;
    double ratio() const { return noise_floor > 0 ? heldout / noise_floor : 0; }
};

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::stringstream in(s);
    for (std::string item; std::getline(in, item, sep);)
        if (!item.empty()) out.push_back(item);
    return out;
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
    options->holdout_fraction = 0.1;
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
    for (;;) {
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
    std::string text;
    char buf[512];
    for (ssize_t n; (n = ::read(pipe_fd[0], buf, sizeof buf)) > 0;) text.append(buf, size_t(n));
    ::close(pipe_fd[0]);
    out.peak_mib = double(usage.ru_maxrss) / 1024.0;  // Linux: KiB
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

// Log-log scatter: x wall time (s), y held-out log-RMSE / noise floor. Drawn with OpenCV (the
// render module's image library already), so the bench needs nothing else.
void write_plot(const std::vector<Outcome>& outcomes, const std::string& path) {
    const int width = 1000, height = 700, left = 110, right = 220, top = 50, bottom = 90;
    cv::Mat img(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
    std::vector<const Outcome*> ok;
    for (const auto& o : outcomes)
        if (o.ok && o.noise_floor > 0) ok.push_back(&o);
    if (ok.empty()) return;
    double tmin = 1e300, tmax = 0, rmin = 1e300, rmax = 0;
    for (auto* o : ok) {
        tmin = std::min(tmin, o->seconds), tmax = std::max(tmax, o->seconds);
        rmin = std::min(rmin, o->ratio()), rmax = std::max(rmax, o->ratio());
    }
    const double lx0 = std::floor(std::log10(std::max(tmin, 1e-2))), lx1 = std::ceil(std::log10(tmax * 1.01));
    const double ly0 = std::floor(std::log10(std::min(rmin, 1.0))), ly1 = std::ceil(std::log10(rmax * 1.01));
    auto px = [&](double t) {
        return left + int((std::log10(t) - lx0) / std::max(lx1 - lx0, 1.0) * (width - left - right));
    };
    auto py = [&](double r) {
        return height - bottom - int((std::log10(r) - ly0) / std::max(ly1 - ly0, 1.0) * (height - top - bottom));
    };
    const cv::Scalar black(0, 0, 0), grey(200, 200, 200);
    const auto font = cv::FONT_HERSHEY_SIMPLEX;
    for (double e = lx0; e <= lx1; ++e)
        for (int m = 1; m < 10; ++m) {
            const double t = m * std::pow(10.0, e);
            if (std::log10(t) > lx1) break;
            cv::line(img, {px(t), top}, {px(t), height - bottom}, m == 1 ? grey : cv::Scalar(235, 235, 235));
            if (m == 1) cv::putText(img, cv::format("%g", t), {px(t) - 15, height - bottom + 25}, font, 0.5, black);
        }
    for (double e = ly0; e <= ly1; ++e)
        for (int m = 1; m < 10; ++m) {
            const double r = m * std::pow(10.0, e);
            if (std::log10(r) > ly1) break;
            cv::line(img, {left, py(r)}, {width - right, py(r)}, m == 1 ? grey : cv::Scalar(235, 235, 235));
            if (m == 1 || m == 2 || m == 5)
                cv::putText(img, cv::format("%g", r), {left - 50, py(r) + 5}, font, 0.5, black);
        }
    cv::rectangle(img, {left, top}, {width - right, height - bottom}, black);
    // Target lines of issue 5 (ratio 1.5 balanced, 1.25 accurate).
    for (double target : {1.25, 1.5})
        if (std::log10(target) > ly0 && std::log10(target) < ly1)
            cv::line(img, {left, py(target)}, {width - right, py(target)}, cv::Scalar(120, 120, 255), 1, cv::LINE_AA);
    cv::putText(img, "wall time of the fit (s), 2 cores", {left + 180, height - 30}, font, 0.6, black, 1, cv::LINE_AA);
    cv::Mat label(30, 420, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(label, "held-out log-RMSE / noise floor (1)", {5, 20}, font, 0.6, black, 1, cv::LINE_AA);
    cv::rotate(label, label, cv::ROTATE_90_COUNTERCLOCKWISE);
    label.copyTo(img(cv::Rect(10, top + 40, label.cols, label.rows)));
    cv::putText(img, "brdfkit fit: pearl-colorshift, random plan, 10 % held out (red lines: targets 1.25, 1.5)",
                {left, 30}, font, 0.5, black, 1, cv::LINE_AA);

    const std::map<std::string, cv::Scalar> colour = {
        {"fast", {40, 160, 40}}, {"balanced", {200, 120, 0}}, {"accurate", {30, 30, 200}}};
    auto colour_of = [&](const std::string& p) {
        auto it = colour.find(p);
        return it == colour.end() ? cv::Scalar(100, 100, 100) : it->second;
    };
    auto marker = [&](cv::Point c, size_t noise_index, cv::Scalar col) {
        if (noise_index == 0) cv::circle(img, c, 6, col, 2, cv::LINE_AA);
        else if (noise_index == 1) cv::rectangle(img, c - cv::Point(5, 5), c + cv::Point(5, 5), col, 2);
        else cv::drawMarker(img, c, col, cv::MARKER_TRIANGLE_UP, 14, 2);
    };
    const auto& levels = noise_levels();
    for (size_t n = 0; n < levels.size(); ++n) {
        std::vector<const Outcome*> same;
        for (auto* o : ok)
            if (o->config.noise.name == levels[n].name) same.push_back(o);
        const auto front = pareto_front(same);
        for (size_t i = 1; i < front.size(); ++i)
            cv::line(img, {px(front[i - 1]->seconds), py(front[i - 1]->ratio())},
                     {px(front[i]->seconds), py(front[i]->ratio())}, cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
        for (auto* o : same) {
            const cv::Point c(px(o->seconds), py(o->ratio()));
            marker(c, n, colour_of(o->config.preset));
            cv::putText(img, o->config.count >= 1000 ? cv::format("%dk", o->config.count / 1000) : cv::format("%d", o->config.count),
                        c + cv::Point(8, -6), font, 0.4, cv::Scalar(80, 80, 80), 1, cv::LINE_AA);
        }
    }
    int y = top + 10;
    for (const auto& [name, col] : colour) {
        cv::line(img, {width - right + 20, y}, {width - right + 45, y}, col, 3);
        cv::putText(img, name, {width - right + 55, y + 5}, font, 0.5, black, 1, cv::LINE_AA);
        y += 25;
    }
    y += 10;
    for (size_t n = 0; n < levels.size(); ++n) {
        marker({width - right + 32, y}, n, black);
        cv::putText(img, levels[n].name + " noise", {width - right + 55, y + 5}, font, 0.5, black, 1, cv::LINE_AA);
        y += 25;
    }
    cv::putText(img, "grey: Pareto front", {width - right + 20, y + 10}, font, 0.45, black, 1, cv::LINE_AA);
    cv::putText(img, "labels: sample count", {width - right + 20, y + 35}, font, 0.45, black, 1, cv::LINE_AA);
    std::filesystem::create_directories(std::filesystem::path(path).parent_path().empty()
                                            ? std::filesystem::path(".")
                                            : std::filesystem::path(path).parent_path());
    if (!cv::imwrite(path, img)) std::fprintf(stderr, "fit_bench: could not write the plot %s\n", path.c_str());
}

// What --bands costs: the same measured file fitted with its own bands, reduced to XYZ and to
// RGB. Log-RMSE is not comparable across band sets, so the comparison is the held-out CIEDE2000
// (D65, 10° for spectral input) and the time.
int bands_study_main(const std::string& file, const std::vector<std::string>& presets, int threads, double timeout_s,
                     bool verbose) {
    std::printf("input %s\n%-9s %-6s %9s %9s %10s %12s %12s\n", file.c_str(), "preset", "bands", "time_s", "peak_MiB",
                "heldout", "dE00_median", "dE00_p95");
    for (const auto& p : presets)
        for (auto [bands, name] : {std::pair{FitBands::Input, "input"}, {FitBands::Xyz, "xyz"}, {FitBands::Rgb, "rgb"}}) {
            Config c;
            c.preset = p;
            c.input_file = file;
            c.bands = bands;
            c.bands_name = name;
            const Outcome o = run(c, threads, timeout_s, verbose);
            if (o.ok)
                std::printf("%-9s %-6s %9.2f %9.0f %10.4f %12.3f %12.3f\n", p.c_str(), name, o.seconds, o.peak_mib,
                            o.heldout, o.heldout_delta_e_median, o.heldout_delta_e_p95);
            else
                std::printf("%-9s %-6s %s\n", p.c_str(), name, o.failure.c_str());
            std::fflush(stdout);
        }
    return 0;
}

int bench_main(int argc, char** argv) {
    std::vector<std::string> presets = {"fast", "balanced", "accurate"};
    std::vector<int> counts = {1000, 5000, 20000, 100000};
    std::vector<std::string> noises = {"low", "realistic", "high"};
    double timeout_s = 600;
    int threads = 2;
    std::string csv_path, plot_path, bands_study;
    bool verbose = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        const size_t eq = a.find('=');
        const std::string key = a.substr(0, eq), v = eq == std::string::npos ? "" : a.substr(eq + 1);
        if (key == "--presets") presets = split(v, ',');
        else if (key == "--counts") {
            counts.clear();
            for (const auto& s : split(v, ',')) counts.push_back(std::stoi(s));
        } else if (key == "--noise") noises = split(v, ',');
        else if (key == "--timeout") timeout_s = std::stod(v);
        else if (key == "--threads") threads = std::stoi(v);
        else if (key == "--csv") csv_path = v;
        else if (key == "--plot") plot_path = v;
        else if (key == "--bands-study") bands_study = v;
        else if (key == "--verbose") verbose = true;
        else {
            std::fprintf(stderr,
                         "usage: fit_bench [--presets=fast,balanced,accurate] [--counts=1000,5000,20000,100000]\n"
                         "                 [--noise=low,realistic,high] [--timeout=S] [--threads=N] [--csv=F] [--plot=F.png]\n"
                         "       fit_bench --bands-study=MEASURED_FILE [--presets=...] [--timeout=S]\n");
            return 2;
        }
    }
    if (!bands_study.empty()) return bands_study_main(bands_study, presets, threads, timeout_s, verbose);
    std::vector<Config> configs;
    for (const auto& noise_name : noises) {
        auto level = std::find_if(noise_levels().begin(), noise_levels().end(),
                                  [&](const NoiseLevel& l) { return l.name == noise_name; });
        if (level == noise_levels().end()) {
            std::fprintf(stderr, "fit_bench: unknown noise level '%s' (low, realistic, high)\n", noise_name.c_str());
            return 2;
        }
        for (const auto& p : presets)
            for (int n : counts) configs.push_back({p, n, *level});
    }
    std::printf("%-9s %7s %-9s %9s %9s %10s %10s %7s %7s %6s %s\n", "preset", "samples", "noise", "time_s", "peak_MiB",
                "heldout", "floor", "ratio", "dE00max", "albedo", "converged");
    std::vector<Outcome> outcomes;
    for (const auto& c : configs) {
        outcomes.push_back(run(c, threads, timeout_s, verbose));
        const Outcome& o = outcomes.back();
        if (o.ok)
            std::printf("%-9s %7d %-9s %9.2f %9.0f %10.4f %10.4f %7.2f %7.2f %6.3f %s\n", c.preset.c_str(), c.count,
                        c.noise.name.c_str(), o.seconds, o.peak_mib, o.heldout, o.noise_floor, o.ratio(), o.max_delta_e,
                        o.max_albedo, o.converged ? "yes" : "no (iteration cap)");
        else
            std::printf("%-9s %7d %-9s %s\n", c.preset.c_str(), c.count, c.noise.name.c_str(), o.failure.c_str());
        std::fflush(stdout);
    }
    if (!csv_path.empty()) {
        std::ofstream csv(csv_path);
        csv << "preset,samples,noise,time_s,peak_mib,heldout_log_rmse,noise_floor,ratio,max_delta_e00,max_albedo,converged,failure\n";
        for (const auto& o : outcomes)
            csv << o.config.preset << ',' << o.config.count << ',' << o.config.noise.name << ',' << o.seconds << ','
                << o.peak_mib << ',' << o.heldout << ',' << o.noise_floor << ',' << o.ratio() << ',' << o.max_delta_e
                << ',' << o.max_albedo << ',' << (o.converged ? 1 : 0) << ',' << o.failure << '\n';
        if (!csv) std::fprintf(stderr, "fit_bench: could not write %s\n", csv_path.c_str());
    }
    if (!plot_path.empty()) write_plot(outcomes, plot_path);
    return 0;
}

}  // namespace
}  // namespace brdfkit

int main(int argc, char** argv) { return brdfkit::bench_main(argc, argv); }
