// brdfkit — one binary, one file per subcommand (cmd_<name>.cpp). Exit codes: 0 success,
// 1 runtime error (a one-line message naming the file or device), 2 usage error (a one-line
// message naming the command and what was wrong; `brdfkit help COMMAND` says how to use it).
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

// The subcommands chosen on the command line, outermost first (during a failed parse: those
// reached so far).
std::vector<CLI::App*> chosen_subcommands(CLI::App& root) {
    std::vector<CLI::App*> chain;
    for (CLI::App* app = &root;;) {
        const std::vector<CLI::App*> parsed = app->get_subcommands();
        if (parsed.empty()) return chain;
        app = parsed.front();
        chain.push_back(app);
    }
}

// What no option or positional argument took, named: "unknown option '--bogus'",
// "unexpected argument 'x'"; empty when there was nothing left over.
std::string left_over_arguments(CLI::App& root, const std::vector<CLI::App*>& chain) {
    std::vector<std::string> extras = root.remaining();
    for (const CLI::App* app : chain)
        for (const std::string& a : app->remaining()) extras.push_back(a);
    std::string text;
    for (const std::string& a : extras) {
        const bool option = a.size() > 1 && a[0] == '-' && !(a[1] >= '0' && a[1] <= '9') && a[1] != '.';
        text += std::string(text.empty() ? "" : "; ") + (option ? "unknown option '" : "unexpected argument '") + a + "'";
    }
    return text;
}

// A parse error as one line naming the command; what was left over (a mistyped option) first,
// since it is usually why a required option then seems missing.
int report_parse_error(CLI::App& root, const CLI::ParseError& e) {
    const std::vector<CLI::App*> chain = chosen_subcommands(root);
    std::string command = "brdfkit";
    for (const CLI::App* app : chain) command += " " + app->get_name();
    const std::string left_over = left_over_arguments(root, chain);
    return usage_error(command, left_over.empty() ? std::string(e.what()) : left_over);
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
        return report_parse_error(app, e);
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
