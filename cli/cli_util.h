// cli_util.h — what the subcommands share: the command registry, error reporting with the exit
// codes of docs/design.md (0 ok, 1 runtime error, 2 usage), a progress bar on stderr, and BRDF
// sources named on the command line (a table, a MERL file, or analytic:NAME).
#pragma once
#include <brdfkit/core/color.h>
#include <brdfkit/core/progress.h>
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/brdf_source.h>
#include <brdfkit/data_formats/merl.h>

#include <CLI/CLI.hpp>

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace brdfkit::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitRuntimeError = 1;
inline constexpr int kExitUsage = 2;

// A subcommand: its CLI11 node and what to run when it was chosen.
struct Command {
    CLI::App* app = nullptr;
    std::function<int()> run;
};
using CommandList = std::vector<Command>;

void add_info_command(CLI::App& root, CommandList& commands);
void add_convert_command(CLI::App& root, CommandList& commands);
void add_eval_command(CLI::App& root, CommandList& commands);
void add_demo_command(CLI::App& root, CommandList& commands);
void add_devices_command(CLI::App& root, CommandList& commands);
void add_plan_command(CLI::App& root, CommandList& commands);
void add_capture_command(CLI::App& root, CommandList& commands);  // cmd_capture.cpp (docs/capture.md)
void add_fit_command(CLI::App& root, CommandList& commands);      // cmd_fit.cpp (docs/fitting.md)
void add_render_command(CLI::App& root, CommandList& commands);   // cmd_render.cpp (docs/rendering.md)
void add_sky_command(CLI::App& root, CommandList& commands);      // cmd_sky.cpp (docs/sky.md)
void add_hdri_command(CLI::App& root, CommandList& commands);     // cmd_hdri.cpp (docs/daylight.md)
void add_backplate_command(CLI::App& root, CommandList& commands); // cmd_backplate.cpp (docs/compositing.md)
void add_batch_command(CLI::App& root, CommandList& commands);     // cmd_batch.cpp (docs/scaling.md)

// Prints "brdfkit: error: <message>" on stderr and returns kExitRuntimeError.
int fail(const Error& error);
int fail(const std::string& message);

// A usage error (a wrong command line, not a failure of the work): prints "COMMAND: MESSAGE
// (see COMMAND --help)" on stderr, COMMAND being e.g. "brdfkit convert" or "brdfkit hdri
// extract", and returns kExitUsage.
int usage_error(const std::string& command, const std::string& message);

// A CLI11 check running `parse` (a library's parser of the option's text, returning a Result)
// while the command line is parsed, so a bad value is a usage error (exit 2) that names the
// option and says what the parser wants, before any work starts.
template <class Parse>
CLI::Validator checked_by(Parse parse) {
    return CLI::Validator(
        [parse](std::string& value) -> std::string {
            auto parsed = parse(value);
            return parsed ? std::string() : parsed.error().message;
        },
        "");
}

// Which clock a piece of work reports its elapsed time on (Progress::elapsed_s).
enum class ProgressClock {
    Wall,       // the wall clock (real instruments, or no elapsed_s at all): one ETA
    Simulated,  // a simulator's virtual time (the simulated bench): both clocks, labelled
};

// A progress bar on stderr (only when stderr is a terminal; otherwise a line per 10 %) with the
// ETA. For ProgressClock::Simulated work it gives the wall-clock ETA and, apart, the simulated
// time so far and to go:
//   capture (simulated time): 40% (eta 12s wall clock; simulated 141s, eta 212s simulated)
ProgressCallback progress_bar(ProgressClock clock = ProgressClock::Wall);

// The shared reference data folder: $BRDFKIT_SHARED_DATA, ../shared/data from the working
// folder, or ../shared/data beside the checkout the binary was built in.
std::filesystem::path shared_data_dir();

}  // namespace brdfkit::cli
