// The README's examples are checked: every `$ COMMAND` under "Examples, and what they print" is
// run with the built binary as `brdfkit`, in a fresh folder laid out like a checkout beside the
// shared data (`../shared/data`, `scenes/`), and must print what the README shows
// (readme_check.h has the notation: numbers within a tolerance, `~` values and `…` text not
// compared). ReadmeExamples.* check the notation and the README's shape in milliseconds; the run
// itself (the quick demo, a 479-row simulated capture, fits and renders: about a minute on 2
// cores) is ReadmeExamplesSlow, labelled `slow`.
//
// To update an example: run its command in such a folder (or from the checkout, with
// ../shared/data beside it), paste what it prints, and write timings and other machine-dependent
// values with `~` (or `…`).
#include "readme_check.h"

#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace brdfkit {
namespace {

namespace readme = test::readme;
using test::RunResult;

std::filesystem::path source_dir() { return std::filesystem::path(BRDFKIT_SOURCE_DIR); }

std::vector<readme::Block> readme_blocks() {
    const std::string text = test::read_bytes(source_dir() / "README.md");
    EXPECT_FALSE(text.empty()) << "cannot read " << source_dir() / "README.md";
    std::string error;
    std::vector<readme::Block> blocks = readme::parse_examples(text, error);
    EXPECT_TRUE(error.empty()) << error;
    return blocks;
}

// --- the notation ---------------------------------------------------------------------------

TEST(ReadmeExamples, NumbersAgreeWithinTheTolerance) {
    const readme::Tolerance five_percent{0.05, 0};
    EXPECT_TRUE(readme::line_matches("held-out log-RMSE 0.2992 (noise floor 0.0013)", "held-out log-RMSE 0.3050 (noise floor 0.00131)",
                                     five_percent));
    EXPECT_FALSE(readme::line_matches("held-out log-RMSE 0.2992", "held-out log-RMSE 0.3200", five_percent));
    EXPECT_FALSE(readme::line_matches("bands 3", "bands 4", five_percent));
    EXPECT_TRUE(readme::line_matches("min: 0.0", "min: 0.004", {0.05, 0.01})) << "the absolute part for small values";
    EXPECT_TRUE(readme::line_matches("azimuth -35.87°", "azimuth -35.8705°", five_percent));
    EXPECT_FALSE(readme::line_matches("azimuth -35.87°", "azimuth 35.87°", five_percent));
    EXPECT_TRUE(readme::line_matches("sun corrected 19.59x: ratio 2.41e+07", "sun corrected 19.6x: ratio 2.4e+07", five_percent));
}

TEST(ReadmeExamples, GridsHashesAndNamesCompareAsText) {
    const readme::Tolerance loose{0.5, 1};
    EXPECT_FALSE(readme::line_matches("fit fast: 23x16x8 (sigma linear)", "fit fast: 16x48x8 (sigma linear)", loose));
    EXPECT_FALSE(readme::line_matches("scene_hash: 1c1543c91e99dd32", "scene_hash: 1c1543c91e99dd33", loose));
    EXPECT_FALSE(readme::line_matches("firmware 1.0.0", "firmware 1.0.1", loose));
    EXPECT_FALSE(readme::line_matches("serial GONIO-0001", "serial GONIO-0002", loose));
    EXPECT_FALSE(readme::line_matches("wrote car.exr", "wrote car.png", loose));
    EXPECT_TRUE(readme::line_matches("  b:", "  b:", loose));
    EXPECT_FALSE(readme::line_matches("  b:", "    b:", loose)) << "indentation is exact";
}

TEST(ReadmeExamples, TimingsTextAndPathsLeftOutAreNotCompared) {
    const readme::Tolerance exact{0, 0};
    EXPECT_TRUE(readme::line_matches("rendered 480x270, 8 spp in ~2.31 s (~2 threads)", "rendered 480x270, 8 spp in 1.65 s (8 threads)",
                                     exact));
    EXPECT_TRUE(readme::line_matches("time: ~4.1 s in all (…)", "time: 12.1 s in all (plan 0.062 s, capture 2.4 s)", exact));
    EXPECT_TRUE(readme::line_matches("E_sun:E_sky 7.23 (model 2.1), ...", "E_sun:E_sky 7.23 (model 2.1), dynamic range 2.41e+07", exact));
    EXPECT_TRUE(readme::line_matches("report: /path/to/demo-out/index.html", "report: /tmp/brdfkit-test-1/x/demo-out/index.html", exact));
    EXPECT_TRUE(readme::line_matches("    0     2  done       ~2.7  0.4207", "    0     2  done        13.2  0.4207", exact))
        << "runs of spaces inside a line stretch";
}

TEST(ReadmeExamples, EllipsisLinesStandForAnyLines) {
    const std::vector<std::string> printed = {"plan uniform: 479 positions", "unreachable a", "unreachable b", "wrote plan.csv"};
    EXPECT_TRUE(readme::lines_match({"plan uniform: 479 positions", "...", "wrote plan.csv"}, printed, {}));
    EXPECT_TRUE(readme::lines_match({"plan uniform: 479 positions", "  ..."}, printed, {}));
    EXPECT_FALSE(readme::lines_match({"plan uniform: 479 positions", "wrote plan.csv"}, printed, {}))
        << "every printed line is shown or left out with ...";
    EXPECT_FALSE(readme::lines_match({"plan uniform: 479 positions", "...", "wrote plan.txt"}, printed, {}));
    EXPECT_TRUE(readme::lines_match({}, {}, {}));
}

TEST(ReadmeExamples, DirectivesAndHereDocumentsAreRead) {
    const std::string text = "## Examples, and what they print\n"
                             "<!-- readme-check: tolerance 2% 0.01; needs mpirun -->\n"
                             "```sh\n$ cat > m.txt <<'EOF'\na b c\nEOF\n$ brdfkit info m.txt\nkind: x\n```\n"
                             "<!-- readme-check: not checked (needs a camera) -->\n"
                             "```sh\n$ brdfkit capture --device usb\n```\n"
                             "## Next\n```sh\n$ not an example\n```\n";
    std::string error;
    const std::vector<readme::Block> blocks = readme::parse_examples(text, error);
    ASSERT_TRUE(error.empty()) << error;
    ASSERT_EQ(blocks.size(), 2u);
    EXPECT_DOUBLE_EQ(blocks[0].tolerance.rel, 0.02);
    EXPECT_DOUBLE_EQ(blocks[0].tolerance.abs, 0.01);
    EXPECT_TRUE(blocks[0].needs_mpirun);
    ASSERT_EQ(blocks[0].examples.size(), 2u);
    EXPECT_EQ(blocks[0].examples[0].command, "cat > m.txt <<'EOF'\na b c\nEOF");
    EXPECT_TRUE(blocks[0].examples[0].expected.empty());
    EXPECT_EQ(blocks[0].examples[1].expected, std::vector<std::string>{"kind: x"});
    EXPECT_FALSE(blocks[1].checked);
    EXPECT_EQ(blocks[1].not_checked_reason, "(needs a camera)");

    readme::parse_examples("## Examples, and what they print\n<!-- readme-check: roughly -->\n```sh\n$ x\n```\n", error);
    EXPECT_NE(error.find("README.md:2:"), std::string::npos) << error;
    readme::parse_examples("## Examples, and what they print\n<!-- readme-check: not checked -->\n", error);
    EXPECT_NE(error.find("not checked"), std::string::npos) << "an exception needs its reason: " << error;
}

// The README itself: examples under the heading, few exceptions, each with its reason.
TEST(ReadmeExamples, TheReadmeHasCheckedExamples) {
    const std::vector<readme::Block> blocks = readme_blocks();
    size_t checked = 0, commands = 0;
    for (const readme::Block& b : blocks) {
        checked += b.checked ? 1 : 0;
        commands += b.checked ? b.examples.size() : 0;
        if (!b.checked) {
            EXPECT_FALSE(b.not_checked_reason.empty()) << "README.md:" << b.line;
        }
    }
    EXPECT_GE(checked, 5u);
    EXPECT_GE(commands, 20u);
    EXPECT_LE(blocks.size() - checked, 2u) << "keep the exceptions few";
}

// --- the run --------------------------------------------------------------------------------

bool mpirun_renders() {
    if (std::system("command -v mpirun >/dev/null 2>&1") != 0) return false;
    test::TempDir probe;
    return test::run_cli(probe, "render --help").out.find("--mpi") != std::string::npos;
}

// A folder laid out like a checkout beside the shared data, with `brdfkit` on the PATH.
class ReadmeRun {
  public:
    ReadmeRun() {
        std::filesystem::create_directories(dir_ / "shared");
        std::filesystem::create_directories(dir_ / "bin");
        std::filesystem::create_directories(checkout());
        std::filesystem::create_directory_symlink(std::filesystem::path(BRDFKIT_SHARED_DATA_DIR), dir_ / "shared" / "data");
        std::filesystem::create_directory_symlink(source_dir() / "scenes", checkout() / "scenes");
        std::filesystem::create_symlink(std::filesystem::path(BRDFKIT_CLI), dir_ / "bin" / "brdfkit");
    }
    std::filesystem::path checkout() const { return dir_ / "checkout"; }

    // Open MPI refuses root without two variables (CI runs as root), and a container often
    // lacks what its shared-memory single copy and one slot per core assume.
    RunResult run(const std::string& command) const {
        const std::string env =
            "export PATH='" + (dir_ / "bin").string() + "':\"$PATH\" OMPI_ALLOW_RUN_AS_ROOT=1 "
            "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 "
            "OMPI_MCA_btl_vader_single_copy_mechanism=none";
        return test::run_shell(dir_, "(cd '" + checkout().string() + "' && " + env + " &&\n" + command + "\n)");
    }

  private:
    test::TempDir dir_;
};

std::string numbered(const std::vector<std::string>& lines) {
    std::string s;
    for (const std::string& l : lines) s += "  | " + l + "\n";
    return s;
}

TEST(ReadmeExamplesSlow, EveryExamplePrintsWhatTheReadmeShows) {
    const std::vector<readme::Block> blocks = readme_blocks();
    ASSERT_FALSE(blocks.empty());
    const bool have_mpi = mpirun_renders();
    const ReadmeRun folder;
    for (const readme::Block& block : blocks) {
        if (!block.checked || (block.needs_mpirun && !have_mpi)) {
            std::printf("README.md:%d: not checked %s\n", block.line,
                        block.checked ? "(needs mpirun, not found)" : block.not_checked_reason.c_str());
            continue;
        }
        for (const readme::Example& ex : block.examples) {
            SCOPED_TRACE("README.md:" + std::to_string(ex.line) + ": $ " + ex.command);
            const RunResult r = folder.run(ex.command);
            EXPECT_EQ(r.exit_code, 0) << r.err;
            const std::vector<std::string> printed = readme::printed_lines(r.out);
            if (readme::lines_match(ex.expected, printed, block.tolerance)) continue;
            std::string detail;
            for (size_t k = 0; k < std::min(ex.expected.size(), printed.size()); ++k)
                if (!readme::line_matches(ex.expected[k], printed[k], block.tolerance, &detail)) {
                    detail = "first difference at line " + std::to_string(k + 1) + " (" + detail + ")";
                    break;
                }
            ADD_FAILURE() << "prints what the README does not show; " << detail << "\nREADME:\n"
                          << numbered(ex.expected) << "printed:\n" << numbered(printed);
        }
    }
}

}  // namespace
}  // namespace brdfkit
