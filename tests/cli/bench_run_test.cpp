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

// The repo: BRDFKIT_TEST_DATA_DIR is <repo>/tests/data.
fs::path repo() { return fs::path(BRDFKIT_TEST_DATA_DIR).parent_path().parent_path(); }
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

// A build tree whose bench/lookup_bench is the given shell script.
fs::path fake_build(const test::TempDir& dir, const std::string& script) {
    const fs::path b = dir / "fake-build";
    fs::create_directories(b / "bench");
    const fs::path exe = b / "bench" / "lookup_bench";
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
    if (!fs::exists(bench)) GTEST_SKIP() << bench << " is not built (Google Benchmark missing?)";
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

}  // namespace
}  // namespace brdfkit
