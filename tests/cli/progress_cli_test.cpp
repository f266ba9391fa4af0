// progress_cli_test.cpp — the capture's progress lines on stderr (not a terminal: one line per
// 10 %): on the simulated bench both the wall-clock ETA and the simulated bench time, each
// labelled, so neither is taken for the other.
#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <sstream>
#include <string>

namespace brdfkit {
namespace {

using test::quoted;

TEST(ProgressCli, SimulatedCaptureShowsTheWallClockEtaAndTheBenchTime) {
    test::TempDir dir;
    ASSERT_EQ(test::run_cli(dir, "plan --n-sigma 3 --n-vartheta 4 --n-phi 2 --out " + quoted(dir / "p.csv")).exit_code, 0);
    const test::RunResult r =
        test::run_cli(dir, "capture --device sim --plan " + quoted(dir / "p.csv") + " --out " + quoted(dir / "s"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::istringstream lines(r.err);
    std::string line, last;
    int progress_lines = 0;
    while (std::getline(lines, line)) {
        if (line.rfind("capture (simulated time): ", 0) != 0) continue;
        ++progress_lines;
        EXPECT_NE(line.find("wall clock"), std::string::npos) << line;
        EXPECT_NE(line.find("simulated "), std::string::npos) << line;
        EXPECT_NE(line.find("s simulated)"), std::string::npos) << line;
        last = line;
    }
    EXPECT_GE(progress_lines, 2) << r.err;
    EXPECT_NE(last.find("100% (eta 0s wall clock; simulated "), std::string::npos) << last;
    EXPECT_NE(last.find(", eta 0s simulated)"), std::string::npos) << last;
}

}  // namespace
}  // namespace brdfkit
