#include "cli_util.h"


#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>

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

ProgressCallback progress_bar() {
    const bool tty = ::isatty(STDERR_FILENO) != 0;
    auto last_decile = std::make_shared<int64_t>(-1);
    auto start = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
    return [tty, last_decile, start](const Progress& p) {
        if (p.total <= 0) return;
        const double frac = double(p.done) / double(p.total);
        const double elapsed = p.elapsed_s >= 0
                                   ? p.elapsed_s
                                   : std::chrono::duration<double>(std::chrono::steady_clock::now() - *start).count();
        const int64_t this_run = p.done - p.resumed_from;
        const double eta = this_run > 0 ? elapsed * double(p.total - p.done) / double(this_run) : 0;
        if (tty) {
            const int width = 30, filled = int(frac * width);
            std::fprintf(stderr, "\r%.*s [%-*s] %3d%% eta %.0fs", int(p.stage.size()), p.stage.data(), width,
                         std::string(size_t(filled), '#').c_str(), int(frac * 100), eta);
            if (p.done >= p.total) std::fprintf(stderr, "\n");
        } else {
            const int64_t decile = int64_t(frac * 10);
            if (decile == *last_decile) return;
            *last_decile = decile;
            std::fprintf(stderr, "%.*s: %d%% (eta %.0fs)\n", int(p.stage.size()), p.stage.data(),
                         int(frac * 100), eta);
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
