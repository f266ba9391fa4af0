#include "cli_util.h"


#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace brdfkit::cli {

int fail(const Error& error) { return fail(error.message); }

int fail(const std::string& message) {
    std::fprintf(stderr, "brdfkit: error: %s\n", message.c_str());
    return kExitRuntimeError;
}

int usage_error(const std::string& command, const std::string& message) {
    std::fprintf(stderr, "%s: %s (see %s --help)\n", command.c_str(), message.c_str(), command.c_str());
    return kExitUsage;
}

namespace {

// Seconds to go at this run's pace: `elapsed` seconds for its part of `done` (a resumed run's
// earlier rows excluded); 0 before it has done anything.
double eta_s(const Progress& p, double elapsed) {
    const int64_t this_run = p.done - p.resumed_from;
    return this_run > 0 ? elapsed * double(p.total - p.done) / double(this_run) : 0;
}

// "eta 212s" on the work's clock (its elapsed_s, else the wall clock), or for simulated work
// "eta 12s wall clock; simulated 141s, eta 212s simulated".
std::string eta_text(const Progress& p, double wall_elapsed, ProgressClock clock) {
    char buf[128];
    if (clock == ProgressClock::Simulated && p.elapsed_s >= 0)
        std::snprintf(buf, sizeof buf, "eta %.0fs wall clock; simulated %.0fs, eta %.0fs simulated",
                      eta_s(p, wall_elapsed), p.elapsed_s, eta_s(p, p.elapsed_s));
    else
        std::snprintf(buf, sizeof buf, "eta %.0fs", eta_s(p, p.elapsed_s >= 0 ? p.elapsed_s : wall_elapsed));
    return buf;
}

}  // namespace

ProgressCallback progress_bar(ProgressClock clock) {
    const bool tty = ::isatty(STDERR_FILENO) != 0;
    auto last_decile = std::make_shared<int64_t>(-1);
    auto start = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
    return [tty, last_decile, start, clock](const Progress& p) {
        if (p.total <= 0) return;
        const double frac = double(p.done) / double(p.total);
        const double wall_elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - *start).count();
        const std::string eta = eta_text(p, wall_elapsed, clock);
        if (tty) {
            const int width = 30, filled = int(frac * width);
            std::fprintf(stderr, "\r%.*s [%-*s] %3d%% %s", int(p.stage.size()), p.stage.data(), width,
                         std::string(size_t(filled), '#').c_str(), int(frac * 100), eta.c_str());
            if (p.done >= p.total) std::fprintf(stderr, "\n");
        } else {
            const int64_t decile = int64_t(frac * 10);
            if (decile == *last_decile) return;
            *last_decile = decile;
            std::fprintf(stderr, "%.*s: %d%% (%s)\n", int(p.stage.size()), p.stage.data(), int(frac * 100), eta.c_str());
        }
        std::fflush(stderr);
    };
}

std::filesystem::path shared_data_dir() {
    if (const char* env = std::getenv("BRDFKIT_SHARED_DATA")) return env;
    std::error_code ec;
    if (std::filesystem::is_directory("../shared/data", ec)) return std::filesystem::absolute("../shared/data");
    // The binary lives in <checkout>/build*/cli/brdfkit.
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const std::filesystem::path beside = exe.parent_path().parent_path().parent_path().parent_path() / "shared" / "data";
        if (std::filesystem::is_directory(beside, ec)) return beside;
    }
    return "../shared/data";
}

}  // namespace brdfkit::cli
