// bench_run_test.cpp — bench/run, the script that regenerates the tables of docs/performance.md and
// docs/accuracy.md, run as the lead runs it but on a temporary copy of docs/: a quick `lookup`
// job against this build's lookup_bench rewrites its block (header line with date, machine,
// load and command; a table of the benchmarks) and nothing else, byte for byte; a bogus --only
// name, a benchmark that exits 1 and a benchmark that writes no usable output (a fake build
// dir) each leave both docs unchanged, exit 1 and name the job on stderr.
#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <filesystem>
#include <string>

namespace brdfkit {
namespace {

namespace fs = std::filesystem;
using test::quoted;
using test::RunResult;

fs::path repo() { return fs::path(BRDFKIT_SOURCE_DIR); }
// This build tree: BRDFKIT_CLI is <build>/cli/brdfkit.
fs::path build_dir() { return fs::path(BRDFKIT_CLI).parent_path().parent_path(); }

const char* kDocs[] = {"performance.md", "accuracy.md"};

// A temporary docs/ holding copies of the two generated docs.
fs::path copy_docs(const test::TempDir& dir) {
    const fs::path docs = dir / "docs";
    fs::create_directories(docs);
    for (const char* d : kDocs) fs::copy_file(repo() / "docs" / d, docs / d);
    return docs;
}

RunResult run_bench_run(const test::TempDir& dir, const std::string& args) {
    return test::run_shell(dir, quoted(repo() / "bench" / "run") + " " + args);
}

// A build tree whose bench/<bench> is the given shell script.
fs::path fake_build(const test::TempDir& dir, const std::string& script, const std::string& bench = "lookup_bench") {
    const fs::path b = dir / "fake-build";
    fs::create_directories(b / "bench");
    const fs::path exe = b / "bench" / bench;
    test::write_bytes(exe, "#!/bin/sh\n" + script + "\n");
    ::chmod(exe.c_str(), 0755);
    return b;
}

void expect_docs_unchanged(const fs::path& docs) {
    for (const char* d : kDocs)
        EXPECT_EQ(test::read_bytes(docs / d), test::read_bytes(repo() / "docs" / d)) << d << " was changed";
}

TEST(BenchRun, QuickLookupJobRewritesOnlyItsBlock) {
    const fs::path bench = build_dir() / "bench" / "lookup_bench";
    if (!fs::exists(bench))
        GTEST_SKIP() << bench << " is not built (Google Benchmark missing, or BRDFKIT_BENCH=OFF as in build-asan/)";
    test::TempDir dir;
    const fs::path docs = copy_docs(dir);
    const RunResult r = run_bench_run(dir, "--quick --only lookup --no-build --build-dir " + quoted(build_dir()) +
                                               " --docs-dir " + quoted(docs));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("lookup: done in"), std::string::npos) << r.err;  // progress with elapsed time

    const std::string before = test::read_bytes(repo() / "docs" / "performance.md");
    const std::string after = test::read_bytes(docs / "performance.md");
    const std::string begin = "<!-- bench/run:lookup -->", end = "<!-- /bench/run:lookup -->";
    const size_t b0 = before.find(begin), e0 = before.find(end), b1 = after.find(begin), e1 = after.find(end);
    ASSERT_NE(b0, std::string::npos);
    ASSERT_NE(e0, std::string::npos);
    ASSERT_NE(b1, std::string::npos);
    ASSERT_NE(e1, std::string::npos);
    // Everything outside the markers byte-identical.
    EXPECT_EQ(before.substr(0, b0 + begin.size()), after.substr(0, b1 + begin.size()));
    EXPECT_EQ(before.substr(e0), after.substr(e1));
    // The block: first line the header (date, machine, load, the exact command), then the table.
    const std::string block = after.substr(b1 + begin.size(), e1 - b1 - begin.size());
    EXPECT_NE(block, before.substr(b0 + begin.size(), e0 - b0 - begin.size()));
    const std::string header = block.substr(1, block.find('\n', 1) - 1);
    EXPECT_NE(header.find("quick run"), std::string::npos) << header;
    EXPECT_NE(header.find(" UTC"), std::string::npos) << header;
    EXPECT_NE(header.find(" cores"), std::string::npos) << header;
    EXPECT_NE(header.find("GiB RAM"), std::string::npos) << header;
    EXPECT_NE(header.find("load average"), std::string::npos) << header;
    EXPECT_NE(header.find("bench/lookup_bench --benchmark_min_time=0.05"), std::string::npos) << header;
    // No machine path of the temporary output directory leaks into the doc.
    EXPECT_EQ(header.find(fs::temp_directory_path().string() + "/bench-run-"), std::string::npos) << header;
    for (const char* name : {"BM_ToSpecular", "BM_FromSpecular", "BM_TableEval", "BM_MerlToTable"})
        EXPECT_NE(block.find(std::string("| `") + name + "`"), std::string::npos) << name << "\n" << block;
    // The other doc is untouched.
    EXPECT_EQ(test::read_bytes(docs / "accuracy.md"), test::read_bytes(repo() / "docs" / "accuracy.md"));
}

TEST(BenchRun, UnknownJobChangesNothingAndExits1) {
    test::TempDir dir;
    const fs::path docs = copy_docs(dir);
    const RunResult r = run_bench_run(dir, "--quick --only lookup,no-such-job --no-build --build-dir " +
                                               quoted(build_dir()) + " --docs-dir " + quoted(docs));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("no-such-job"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("lookup: running"), std::string::npos) << "nothing may run: " << r.err;
    expect_docs_unchanged(docs);
}

TEST(BenchRun, FailingBenchmarkLeavesTheBlockAndExits1) {
    test::TempDir dir;
    const fs::path docs = copy_docs(dir);
    const fs::path b = fake_build(dir, "echo 'lookup_bench: simulated failure' >&2; exit 1");
    const RunResult r =
        run_bench_run(dir, "--quick --only lookup --build-dir " + quoted(b) + " --docs-dir " + quoted(docs));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("FAILED job lookup"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("lookup_bench --benchmark_min_time=0.05"), std::string::npos) << "names the command: " << r.err;
    EXPECT_NE(r.err.find("exited with status 1"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("simulated failure"), std::string::npos) << "shows the bench's output: " << r.err;
    expect_docs_unchanged(docs);
}

TEST(BenchRun, UnreadableBenchmarkOutputLeavesTheBlockAndExits1) {
    test::TempDir dir;
    const fs::path docs = copy_docs(dir);
    // Exits 0 but writes no JSON file: the job must fail, not write an empty table.
    const fs::path b = fake_build(dir, "echo 'all fine'; exit 0");
    const RunResult r =
        run_bench_run(dir, "--quick --only lookup --build-dir " + quoted(b) + " --docs-dir " + quoted(docs));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("FAILED job lookup"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("no output file"), std::string::npos) << r.err;
    expect_docs_unchanged(docs);
}

TEST(BenchRun, MissingMarkersFailNamingTheDoc) {
    test::TempDir dir;
    const fs::path docs = dir / "docs";
    fs::create_directories(docs);
    test::write_bytes(docs / "performance.md", "# Performance\n\nno markers here\n");
    const fs::path b = fake_build(dir, "exit 0");
    const RunResult r =
        run_bench_run(dir, "--quick --only lookup --build-dir " + quoted(b) + " --docs-dir " + quoted(docs));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("performance.md must hold exactly one '<!-- bench/run:lookup -->'"), std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("lookup: running"), std::string::npos) << "fails before running: " << r.err;
    EXPECT_EQ(test::read_bytes(docs / "performance.md"), "# Performance\n\nno markers here\n");
}

// The foundation's tables come from the tests themselves (RecordProperty): every row of the
// coordinate and colour tables gets a number, none is left as "—" or 0.
TEST(BenchRun, FoundationJobsWriteTheTestsMeasurements) {
    if (!fs::exists(build_dir() / "tests" / "core_tests")) GTEST_SKIP() << "core_tests is not built";
    test::TempDir dir;
    const fs::path docs = copy_docs(dir);
    const RunResult r = run_bench_run(dir, "--only coords,colour --no-build --build-dir " + quoted(build_dir()) +
                                               " --docs-dir " + quoted(docs));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string doc = test::read_bytes(docs / "accuracy.md");
    for (const std::string job : {"coords", "colour"}) {
        const size_t b = doc.find("<!-- bench/run:" + job + " -->"), e = doc.find("<!-- /bench/run:" + job + " -->");
        ASSERT_NE(b, std::string::npos);
        ASSERT_NE(e, std::string::npos);
        const std::string block = doc.substr(b, e - b);
        SCOPED_TRACE(block);
        EXPECT_NE(block.find("full run"), std::string::npos);
        // The command as run, in its portable form (this build may be build/, build-asan/, ...).
        EXPECT_NE(block.find("/tests/core_tests --gtest_filter="), std::string::npos);
        EXPECT_EQ(block.find("—"), std::string::npos);
        EXPECT_EQ(block.find("max 0 "), std::string::npos);  // a measured round-trip error is never exactly 0
        // The measured magnitudes: round trips at double's rounding, CIEDE2000 at the paper's 4 decimals.
        EXPECT_NE(block.find(job == "coords" ? "e-16 rad |" : "max error 4."), std::string::npos);
    }
    EXPECT_EQ(test::read_bytes(docs / "performance.md"), test::read_bytes(repo() / "docs" / "performance.md"));
}

// A fit_bench that answers a hue study with a minimal result and, when asked, a plot.
std::string fake_hue_bench(bool writes_plot) {
    const std::string json =
        R"J({"bands":"xyz","colour":"D65","input":"cornell_mystique.brdf","samples":1439,"training_samples":1408,)J"
        R"J("fits":[{"grid":"16x48x8 (sigma linear)","preset":"fast","heldout_dE00_median":{"single_lobe":3.6,"table":0.47},)J"
        R"J("heldout_relative":{"single_lobe_median":0.55,"single_lobe_p95":5.0,"table_median":0.16,"table_p95":1.1},)J"
        R"J("panels":[{"sigma_deg":40,"models":[{"model":"table","dE00_median":1.1,"dE00_mean":4.2,)J"
        R"J("hue_range_deg":223,"reference_hue_range_deg":229,"mean_abs_hue_difference_deg":15}]}]}]})J";
    return "for a in \"$@\"; do case $a in --json=*) j=${a#--json=};; --plot=*) p=${a#--plot=};; esac; done\n"
           "printf '%s' '" + json + "' > \"$j\"\n" +
           (writes_plot ? "[ -n \"$p\" ] && printf 'fake png' > \"$p\"\n" : "") + "exit 0";
}

// A full run puts the plot the doc shows into docs/images; a quick run's reduced figure never
// replaces it; a full run whose plot is missing fails and leaves block and image alone.
TEST(BenchRun, FullRunsReplaceTheDocsPlotQuickRunsAndFailuresDoNot) {
    test::TempDir dir;
    const fs::path docs = copy_docs(dir);
    const fs::path image = docs / "images" / "fit_hue_mystique.png";
    const fs::path b = fake_build(dir, fake_hue_bench(true), "fit_bench");
    const std::string args = "--only fit-hue --build-dir " + quoted(b) + " --docs-dir " + quoted(docs);

    RunResult r = run_bench_run(dir, "--quick " + args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(fs::exists(image)) << "a quick run wrote the published plot";
    EXPECT_NE(test::read_bytes(docs / "accuracy.md").find("quick run"), std::string::npos);

    r = run_bench_run(dir, args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ASSERT_TRUE(fs::exists(image));
    EXPECT_EQ(test::read_bytes(image), "fake png");
    const std::string after_full = test::read_bytes(docs / "accuracy.md");

    fs::remove(b / "bench" / "fit_bench");
    fake_build(dir, fake_hue_bench(false), "fit_bench");
    r = run_bench_run(dir, args);
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("FAILED job fit-hue"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("wrote no image fit_hue_mystique.png"), std::string::npos) << r.err;
    EXPECT_EQ(test::read_bytes(docs / "accuracy.md"), after_full);
    EXPECT_EQ(test::read_bytes(image), "fake png");
    for (const auto& entry : fs::directory_iterator(docs / "images"))
        EXPECT_EQ(entry.path().filename(), "fit_hue_mystique.png") << "left behind: " << entry.path();
}

// A fit_cv_bench that answers with one file, the baseline and one preset, and the plot when asked;
// `fast_ok` false marks the preset's fit as failed (as fit_cv_bench does when fit_brdf returns an
// error in a fold), and then, as fit_cv_bench, it draws no plot.
std::string fake_cv_bench(bool fast_ok) {
    const std::string summary = R"J({"values":900,"median":0.05,"p90":0.3,"signed_median":-0.01})J";
    auto model = [&](const std::string& name, bool baseline, bool ok) {
        return R"J({"model":")J" + name + R"J(","baseline":)J" + (baseline ? "true" : "false") +
               R"J(,"grid":"16x48x8 (vartheta warp square)","ok":)J" + (ok ? "true" : "false") +
               R"J(,"failure":")J" + (ok ? "" : "fold 2: InvalidArgument: simulated") + R"J(","heldout":)J" + summary +
               R"J(,"heldout_smooth":)J" + summary + R"J(,"training":)J" + summary +
               R"J(,"prior_heldout":)J" + (baseline ? "null" : summary) +
               R"J(,"fold_heldout_median":[0.04,0.06],"fold_wall_s":[1.5,2.5],"fold_cpu_s":[3,5],"wall_s":4,)J"
               R"J("cpu_s":8,"wall_s_per_fit":2,"cpu_s_per_fit":4})J";
    };
    const std::string json = R"J({"folds":2,"seed":1,"files":[{"input":"cornell_garnet_red.brdf","usable":1439,)J"
                             R"J("bands":["r","g","b"],"bands_note":"reduced to rgb","repeated_geometries":0,)J"
                             R"J("noise_floor_per_sr":[3.9e-05,5.4e-04,2.4e-04],"models":[)J" +
                             model("naive", true, true) + "," + model("fast", false, fast_ok) + "]}]}";
    return "for a in \"$@\"; do case $a in --json=*) j=${a#--json=};; --plot=*) p=${a#--plot=};; esac; done\n"
           "printf '%s' '" + json + "' > \"$j\"\n" +
           (fast_ok ? "[ -n \"$p\" ] && printf 'fake cv png' > \"$p\"\n" : "") + "exit 0";
}

std::string block_of(const std::string& doc, const std::string& job) {
    const size_t b = doc.find("<!-- bench/run:" + job + " -->"), e = doc.find("<!-- /bench/run:" + job + " -->");
    return b == std::string::npos || e == std::string::npos ? "" : doc.substr(b, e - b);
}

// The cross-validation job writes one row per model with the numbers of the bench's JSON; only a
// full run asks for the plot and installs it in docs/images; a fold whose fit failed makes the
// job fail and leaves the block and the plot as they were, even though the bench's JSON is
// otherwise complete.
TEST(BenchRun, CrossValidationJobWritesEveryModelAndRefusesAFailedFit) {
    test::TempDir dir;
    const fs::path docs = copy_docs(dir);
    const fs::path image = docs / "images" / "fit_cv_pareto.png";
    fs::path b = fake_build(dir, fake_cv_bench(true), "fit_cv_bench");
    const std::string args = "--only fit-cv --build-dir " + quoted(b) + " --docs-dir " + quoted(docs);
    RunResult r = run_bench_run(dir, "--quick " + args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string block = block_of(test::read_bytes(docs / "accuracy.md"), "fit-cv");
    SCOPED_TRACE(block);
    EXPECT_NE(block.find("bench/fit_cv_bench --files=../shared/data/brdf/cornell_garnet_red.brdf"), std::string::npos);
    EXPECT_NE(block.find("--quick"), std::string::npos);
    EXPECT_EQ(block.find("--plot="), std::string::npos) << "a quick run asked for the plot";
    EXPECT_FALSE(fs::exists(image)) << "a quick run wrote the published plot";
    EXPECT_NE(block.find("| garnet red | naive (4 nearest, 1/d) | **5.00 % / 30.0 %** | -1.0 % |"), std::string::npos);
    EXPECT_NE(block.find("| garnet red | fast 16×48×8 | **5.00 % / 30.0 %** |"), std::string::npos);
    EXPECT_NE(block.find("| 4.0 %–6.0 % | 5.00 % / 30.0 % | 4.00 s (2.00 s) | 8.00 s (4.00 s) |"), std::string::npos);
    EXPECT_NE(block.find("900 held-out values above 3 ε"), std::string::npos);

    r = run_bench_run(dir, args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string written = test::read_bytes(docs / "accuracy.md");
    EXPECT_NE(block_of(written, "fit-cv").find("--plot=OUT/fit_cv_pareto.png"), std::string::npos)
        << block_of(written, "fit-cv");
    ASSERT_TRUE(fs::exists(image));
    EXPECT_EQ(test::read_bytes(image), "fake cv png");

    fs::remove(b / "bench" / "fit_cv_bench");
    b = fake_build(dir, fake_cv_bench(false), "fit_cv_bench");
    r = run_bench_run(dir, args);
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("FAILED job fit-cv"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("cornell_garnet_red.brdf fast: fold 2: InvalidArgument: simulated"), std::string::npos) << r.err;
    EXPECT_EQ(test::read_bytes(docs / "accuracy.md"), written);
    EXPECT_EQ(test::read_bytes(image), "fake cv png");
}

}  // namespace
}  // namespace brdfkit
