// brdfkit — one binary, one file per subcommand (cmd_<name>.cpp). Exit codes: 0 success,
// 1 runtime error (a one-line message naming the file or device), 2 usage error.
#include "cli_util.h"

#include <CLI/CLI.hpp>

#include <exception>

int main(int argc, char** argv) {
    using namespace brdfkit::cli;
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
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? kExitOk : kExitUsage;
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
