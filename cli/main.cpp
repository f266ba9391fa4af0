// brdfkit — one binary, one file per subcommand (cmd_<name>.cpp). Exit codes: 0 success,
// 1 runtime error (a one-line message naming the file or device), 2 usage error.
#include <CLI/CLI.hpp>

int main(int argc, char** argv) {
    CLI::App app{"brdfkit — measure, fit and render tabulated BRDFs"};
    app.set_version_flag("--version", std::string("brdfkit ") + BRDFKIT_VERSION);
    app.require_subcommand(0, 1);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : 2;
    }
    return 0;
}
