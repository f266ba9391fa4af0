// brdfkit — one binary, one file per subcommand (cmd_<name>.cpp). Exit codes: 0 success,
// 1 runtime error (a one-line message naming the file or device), 2 usage error.
#include "cli_util.h"

#include <CLI/CLI.hpp>

#include <exception>
#include <functional>
#include <string>
#include <vector>

namespace {

using namespace brdfkit::cli;

// The subcommand of `app` named `name`, or null.
const CLI::App* find_subcommand(const CLI::App& app, const std::string& name) {
    for (const CLI::App* sub : app.get_subcommands(std::function<bool(const CLI::App*)>{}))
        if (sub->get_name() == name) return sub;
    return nullptr;
}

// The command line with `brdfkit help [SUBCOMMAND ...]` made `brdfkit [SUBCOMMAND ...] --help`,
// so both print the same. Empty after a usage error for an unknown subcommand after `help`.
std::vector<std::string> arguments(const CLI::App& root, int argc, char** argv) {
    std::vector<std::string> args(argv, argv + argc);
    if (args.size() < 2 || args[1] != "help") return args;
    args.erase(args.begin() + 1);
    const CLI::App* app = &root;
    std::string path = "brdfkit";
    for (size_t i = 1; i < args.size(); ++i) {
        app = find_subcommand(*app, args[i]);
        if (!app) {
            usage_error(path, "unknown subcommand '" + args[i] + "'");
            return {};
        }
        path += " " + args[i];
    }
    args.push_back("--help");
    return args;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"brdfkit — measure, fit and render tabulated BRDFs"};
    app.set_version_flag("--version", std::string("brdfkit ") + BRDFKIT_VERSION);
    app.require_subcommand(1);
    CommandList commands;
    add_info_command(app, commands);
    add_convert_command(app, commands);
    add_eval_command(app, commands);
    add_demo_command(app, commands);
    add_devices_command(app, commands);
    add_plan_command(app, commands);
    add_fit_command(app, commands);
    add_render_command(app, commands);
    add_capture_command(app, commands);
    add_backplate_command(app, commands);
    add_sky_command(app, commands);
    add_hdri_command(app, commands);
    add_batch_command(app, commands);
    // Listed in the help; main() turns `help ...` into `... --help` before parsing.
    app.add_subcommand("help", "Print this help, or a subcommand's: brdfkit help SUBCOMMAND (the same as --help)");

    std::vector<std::string> args = arguments(app, argc, argv);
    if (args.empty()) return kExitUsage;
    std::vector<char*> argv_help;
    for (std::string& a : args) argv_help.push_back(a.data());
    try {
        app.parse(int(argv_help.size()), argv_help.data());
    } catch (const CLI::Success& e) {
        return app.exit(e);  // --help, --version: printed, exit 0
    } catch (const CLI::ParseError& e) {
        app.exit(e);
        return kExitUsage;
    }
    try {
        for (const Command& c : commands)
            if (c.app->parsed()) return c.run();
    } catch (const std::exception& e) {
        // Libraries return Results; this is the last line against a third-party throw.
        return fail(std::string("unexpected failure: ") + e.what());
    }
    return kExitUsage;
}
