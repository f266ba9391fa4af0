// Runs the brdfkit binary (BRDFKIT_CLI, defined by the build) as a user would, for the CLI tests.
#pragma once
#include "test_util.h"

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace brdfkit::test {

struct RunResult {
    int exit_code = -1;
    std::string out, err;
};

// Runs COMMAND through the shell with stdout and stderr captured to files in `dir`.
inline RunResult run_shell(const TempDir& dir, const std::string& command) {
    const std::string out = (dir / "stdout.txt").string(), err = (dir / "stderr.txt").string();
    const std::string cmd = command + " >'" + out + "' 2>'" + err + "'";
    const int status = std::system(cmd.c_str());
    RunResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.out = read_bytes(out);
    r.err = read_bytes(err);
    return r;
}

// Runs `brdfkit ARGS` through the shell with stdout and stderr captured to files in `dir`.
inline RunResult run_cli(const TempDir& dir, const std::string& args) {
    return run_shell(dir, std::string("'") + BRDFKIT_CLI + "' " + args);
}

inline std::string quoted(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

}  // namespace brdfkit::test
