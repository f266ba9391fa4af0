// usage_cli_test.cpp — the command line's rough edges: `brdfkit help [SUBCOMMAND]` prints what
// --help prints, an unknown option is named with its subcommand, and every option value that
// can be wrong is a usage error (exit 2, one line naming the option) before any work starts,
// while runtime errors (files, devices) stay exit 1.
#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;

RunResult run(const test::TempDir& dir, const std::string& args) { return test::run_cli(dir, args); }

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(UsageCli, HelpPrintsWhatDashDashHelpPrints) {
    test::TempDir dir;
    for (const std::string sub : {"", " fit", " hdri analyze", " batch fit"}) {
        const RunResult help = run(dir, "help" + sub);
        const RunResult dashes = run(dir, sub + " --help");
        EXPECT_EQ(help.exit_code, 0) << sub << ": " << help.err;
        EXPECT_EQ(help.out, dashes.out) << "brdfkit help" << sub;
        EXPECT_FALSE(help.out.empty()) << sub;
    }
    EXPECT_TRUE(contains(run(dir, "help").out, "help")) << "the root help lists `help`";
    const RunResult unknown = run(dir, "help no-such-command");
    EXPECT_EQ(unknown.exit_code, 2);
    EXPECT_TRUE(contains(unknown.err, "unknown subcommand 'no-such-command'")) << unknown.err;
    const RunResult nested = run(dir, "help hdri no-such-step");
    EXPECT_EQ(nested.exit_code, 2);
    EXPECT_TRUE(contains(nested.err, "brdfkit hdri: unknown subcommand 'no-such-step'")) << nested.err;
}

TEST(UsageCli, AnUnknownOptionIsNamedWithItsSubcommand) {
    test::TempDir dir;
    // Named even though --out, which is required, is missing too: the typo comes first.
    const RunResult fit = run(dir, "fit x.samples.csv --bogus");
    EXPECT_EQ(fit.exit_code, 2);
    EXPECT_TRUE(contains(fit.err, "brdfkit fit: unknown option '--bogus'")) << fit.err;
    EXPECT_EQ(std::count(fit.err.begin(), fit.err.end(), '\n'), 1) << "one line: " << fit.err;

    const RunResult nested = run(dir, "hdri analyze x.hdr --no-such-flag");
    EXPECT_EQ(nested.exit_code, 2);
    EXPECT_TRUE(contains(nested.err, "brdfkit hdri analyze: unknown option '--no-such-flag'")) << nested.err;

    const RunResult extra = run(dir, "fit a.samples.csv b.samples.csv --out t.bkt");
    EXPECT_EQ(extra.exit_code, 2);
    EXPECT_TRUE(contains(extra.err, "unexpected argument 'b.samples.csv'")) << extra.err;

    const RunResult root = run(dir, "--bogus");
    EXPECT_EQ(root.exit_code, 2);
    EXPECT_TRUE(contains(root.err, "unknown option '--bogus'")) << root.err;
}

TEST(UsageCli, BadOptionValuesAreUsageErrorsNamingTheOption) {
    test::TempDir dir;
    const std::string hdri = quoted(test::shared_data("hdri/syferfontein_18d_clear_1k.hdr"));
    ASSERT_EQ(run(dir, "plan --n-sigma 3 --n-vartheta 3 --n-phi 2 --out " + quoted(dir / "plan.csv")).exit_code, 0);
    const std::string plan = quoted(dir / "plan.csv");
    struct Case {
        std::string args, names;  // names: what the one-line message must contain
    };
    const Case cases[] = {
        {"convert " + hdri + " " + quoted(dir / "x.exr") + " --exr-compression bogus", "--exr-compression: 'bogus' is none of zip, none,"},
        {"convert analytic:metallic-blue " + quoted(dir / "x.bkt") + " --grid 3x3", "--grid: grid '3x3'"},
        {"plan --kind file --out " + quoted(dir / "p.csv"), "--kind file needs --from"},
        {"capture --out " + quoted(dir / "s"), "--plan PLAN is required"},
        {"capture --plan " + plan + " --out " + quoted(dir / "s") + " --sim-faults-gonio bogus:1", "--sim-faults-gonio:"},
        {"capture --plan " + plan + " --out " + quoted(dir / "s") + " --sim-faults-stream partial-frame:2",
         "--sim-faults-stream:"},
        {"demo --paint no-such-paint --out " + quoted(dir / "d"), "--paint: no-such-paint not in {"},
        {"hdri extract " + hdri + " --out-hdri x.exr --out-lights x.json --sun-ratio fixed:zero", "--sun-ratio:"},
        {"hdri analyze " + hdri + " --view-fov 60x45 --view-res 0.5x1500", "--view-res: expected WxH whole pixels"},
        {"hdri analyze " + hdri + " --view-fov 400x45 --view-res 2000x1500", "--view-fov: expected HxV degrees"},
        {"render scene.json --out x.exr --time 2 --checkpoint " + quoted(dir / "ck"), "--time cannot be split"},
        {"batch fit m.manifest --task-index 3 --task-count 2", "--task-index 3 is not below --task-count 2"},
        {"eval analytic:metallic-blue --geometries g.csv --json", "--json requires --out"},
    };
    for (const Case& c : cases) {
        const RunResult r = run(dir, c.args);
        EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
        EXPECT_TRUE(contains(r.err, c.names)) << c.args << "\n" << r.err;
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
        EXPECT_TRUE(contains(r.err, "--help")) << "says where the usage is: " << r.err;
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "s")) << "no capture started";
    EXPECT_FALSE(std::filesystem::exists(dir / "d")) << "no demo started";
}

TEST(UsageCli, RuntimeErrorsStayExitOne) {
    test::TempDir dir;
    // A file that is not there, a source name that is not one, a capture plan that is missing.
    EXPECT_EQ(run(dir, "convert " + quoted(dir / "missing.binary") + " " + quoted(dir / "x.bkt")).exit_code, 1);
    EXPECT_EQ(run(dir, "plan --kind file --from " + quoted(dir / "missing.csv") + " --out " + quoted(dir / "p.csv")).exit_code,
              1);
    EXPECT_EQ(run(dir, "capture --plan " + quoted(dir / "missing.csv") + " --out " + quoted(dir / "s")).exit_code, 1);
    EXPECT_EQ(run(dir, "capture --sim-material analytic:no-such-paint --plan " + quoted(dir / "missing.csv") + " --out " +
                           quoted(dir / "s"))
                  .exit_code,
              1);
}

}  // namespace
}  // namespace brdfkit
