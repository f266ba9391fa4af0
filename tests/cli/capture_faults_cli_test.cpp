// Storage faults through the binary (docs/reliability.md): a capture whose files cannot grow (a full
// disk, emulated by a file-size rlimit: RLIMIT_FSIZE set in the child before exec and SIGXFSZ
// ignored, so write(2) fails with EFBIG the way it fails with ENOSPC on a full disk) stops with
// exit code 1 and an error naming the file, leaves a journal whose every row is complete, and
// `--resume` with the limit lifted finishes the plan equal to an uninterrupted run. And a table
// with one flipped byte in any part of the file is refused by `brdfkit info` with exit code 1,
// naming the file (and the checksum, for every flip the structure checks cannot see).
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/sample_set.h>

#include "cli_run.h"
#include "sample_compare.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

namespace brdfkit {
namespace {

using test::quoted;
using test::run_cli;
namespace fs = std::filesystem;

// Runs `brdfkit ARGS...` with files limited to `max_file_bytes` (0: no limit); stdout and stderr
// captured. The limit applies to every file the process writes, which is what a nearly full
// disk does to the largest one.
test::RunResult run_limited(const test::TempDir& dir, const std::vector<std::string>& args, rlim_t max_file_bytes) {
    const std::string out = (dir / "stdout.txt").string(), err = (dir / "stderr.txt").string();
    std::fflush(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
        // Redirect first: the limit must not apply to opening these (they are truncated to 0).
        if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) ::_exit(126);
        if (max_file_bytes > 0) {
            ::signal(SIGXFSZ, SIG_IGN);  // an ignored disposition survives execv: write() fails with EFBIG
            const rlimit lim{max_file_bytes, max_file_bytes};
            if (::setrlimit(RLIMIT_FSIZE, &lim) != 0) ::_exit(125);
        }
        std::vector<char*> argv{const_cast<char*>(BRDFKIT_CLI)};
        for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        ::execv(BRDFKIT_CLI, argv.data());
        ::_exit(127);
    }
    int status = 0;
    test::RunResult r;
    if (::waitpid(pid, &status, 0) != pid) return r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    r.out = test::read_bytes(out);
    r.err = test::read_bytes(err);
    return r;
}

const std::vector<std::string> kCapture = {"capture",        "--device", "sim",
                                           "--sim-cooled",   "--seed",   "5",
                                           "--sim-material", "analytic:pearl-colorshift"};

std::vector<std::string> with(std::vector<std::string> a, std::initializer_list<std::string> more) {
    a.insert(a.end(), more);
    return a;
}

// The journal and session.json a stopped run left: valid, every row complete, no bigger than
// the limit, no temporary file beside them. Returns the rows journaled.
size_t expect_valid_session(const fs::path& legs, uintmax_t limit) {
    const fs::path journal = legs / "capture.samples.csv";
    SampleReadReport report;
    auto partial = read_sample_set(journal, &report);
    EXPECT_TRUE(partial.has_value()) << partial.error().to_string();
    if (!partial) return 0;
    EXPECT_FALSE(report.dropped_torn_row) << "a torn row left behind: " << report.torn_row_reason;
    EXPECT_LE(fs::file_size(journal), limit);
    EXPECT_EQ(test::read_bytes(journal).back(), '\n');
    const auto session = nlohmann::json::parse(test::read_bytes(legs / "session.json"), nullptr, false);
    EXPECT_FALSE(session.is_discarded()) << "session.json must stay valid JSON";
    if (!session.is_discarded()) {
        EXPECT_EQ(session.value("format", ""), "brdfkit-session v1");
    }
    for (const auto& e : fs::directory_iterator(legs))
        EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << "left behind: " << e.path();
    return partial->samples.size();
}

void expect_stop_naming(const test::RunResult& r, const fs::path& file) {
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("File too large"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(file.string()), std::string::npos) << "names " << file << ": " << r.err;
    EXPECT_NE(r.err.find("--resume"), std::string::npos) << r.err;
}

// The last line of a run's stderr (the error; progress and log lines come before it).
std::string last_line(const std::string& text) {
    const size_t end = text.find_last_not_of('\n');
    if (end == std::string::npos) return "";
    const size_t begin = text.rfind('\n', end);
    return text.substr(begin == std::string::npos ? 0 : begin + 1, end + 1 - (begin == std::string::npos ? 0 : begin + 1));
}

TEST(CaptureFaultsCli, FullDiskStopsTheRunWithAValidJournalAndResumeCompletesIt) {
    test::TempDir dir;
    const std::string plan = (dir / "plan.csv").string();
    ASSERT_EQ(run_cli(dir, "plan --n-sigma 10 --n-vartheta 12 --n-phi 8 --out " + test::quoted(plan)).exit_code, 0);
    const fs::path whole = dir / "whole", legs = dir / "legs";
    const test::RunResult w = run_limited(dir, with(kCapture, {"--plan", plan, "--out", whole.string()}), 0);
    ASSERT_EQ(w.exit_code, 0) << w.err;
    const uintmax_t plan_bytes = fs::file_size(whole / "plan.csv"),
                    journal_bytes = fs::file_size(whole / "capture.samples.csv"),
                    session_bytes = fs::file_size(whole / "session.json");
    auto reference = read_sample_set(whole / "capture.samples.csv");
    ASSERT_TRUE(reference.has_value()) << reference.error().to_string();
    const size_t rows = reference->samples.size();

    // 1. The journal hits the limit: the limit lies halfway between the session's plan.csv (the
    //    largest file written before the first row) and the whole journal, so session.json still
    //    fits and the journal stops mid-plan, the limit landing inside a row (a partial write(2),
    //    then EFBIG) unless it falls on a boundary.
    ASSERT_LT(plan_bytes, journal_bytes);
    const uintmax_t limit = plan_bytes + (journal_bytes - plan_bytes) / 2;
    ASSERT_LT(session_bytes, limit);
    const test::RunResult r1 = run_limited(dir, with(kCapture, {"--plan", plan, "--out", legs.string()}), rlim_t(limit));
    expect_stop_naming(r1, legs / "capture.samples.csv");
    const size_t rows1 = expect_valid_session(legs, limit);
    std::printf("file-size limit %ju bytes (plan.csv %ju, whole journal %ju, session.json %ju): stopped with %zu of "
                "%zu rows journaled: %s\n",
                limit, plan_bytes, journal_bytes, session_bytes, rows1, rows, last_line(r1.err).c_str());
    EXPECT_GT(rows1, 0u);
    EXPECT_LT(rows1, rows);

    // 2. A resume on a disk that is still full: the run record (session.json, now the largest
    //    file that must grow) cannot be rewritten. The run stops before its first row; the journal
    //    and the previous session.json are untouched.
    const std::string journal_before = test::read_bytes(legs / "capture.samples.csv");
    const std::string session_before = test::read_bytes(legs / "session.json");
    // Its current size: the new run record makes it longer. (The journal, already longer, is only
    // read: a limit stops growth, not reading.)
    const uintmax_t limit2 = session_before.size();
    const test::RunResult r2 = run_limited(dir, with(kCapture, {"--resume", "--out", legs.string()}), rlim_t(limit2));
    expect_stop_naming(r2, legs / "session.json");
    EXPECT_EQ(expect_valid_session(legs, journal_before.size()), rows1);
    EXPECT_EQ(test::read_bytes(legs / "capture.samples.csv"), journal_before);
    EXPECT_EQ(test::read_bytes(legs / "session.json"), session_before) << "the previous session.json stays";
    std::printf("resume with a %ju-byte limit: %s\n", limit2, last_line(r2.err).c_str());

    // 3. Space freed (limit lifted): --resume completes the plan, equal to the uninterrupted run.
    const test::RunResult again = run_limited(dir, with(kCapture, {"--resume", "--out", legs.string()}), 0);
    ASSERT_EQ(again.exit_code, 0) << again.err;
    auto b = read_sample_set(legs / "capture.samples.csv");
    ASSERT_TRUE(b.has_value()) << b.error().to_string();
    test::expect_same_rows(*reference, *b);
    std::printf("resumed without the limit: %zu rows, equal to the uninterrupted run\n", b->samples.size());
}

// ---- a table with one flipped byte ----------------------------------------------------------

TEST(CaptureFaultsCli, InfoRejectsATableWithOneFlippedByteInEveryPartOfTheFile) {
    test::TempDir dir;
    const double pi = std::numbers::pi;
    const TableGrid grid{{4, pi / 2}, {5, pi, AxisWarp::Square}, {3, pi}};
    std::vector<float> v(size_t(grid.node_count()) * 3);
    for (size_t i = 0; i < v.size(); ++i) v[i] = 0.05f + 0.001f * float(i);
    const std::string good = serialize_brdf_table(BrdfTable::create(grid, rgb_bands(), std::move(v)).value());
    test::write_bytes(dir / "good.bkt", good);
    ASSERT_EQ(run_cli(dir, "info " + test::quoted(dir / "good.bkt")).exit_code, 0);

    // The layout (brdf_table.h): magic[8], version u32, header length u32, header JSON, value
    // count u64, values f32…, CRC-32 u32.
    uint32_t header_len = 0;
    std::memcpy(&header_len, good.data() + 12, 4);
    const size_t values = 16 + header_len + 8, crc = good.size() - 4;
    struct Part {
        const char* name;
        size_t begin, end;
        bool checksum;  // the message must say "checksum" (the structure checks pass such a flip)
    };
    const Part parts[] = {{"magic", 0, 8, false},
                          {"version", 8, 12, false},
                          {"header length", 12, 16, false},
                          {"header JSON", 16, 16 + header_len, false},
                          {"value count", 16 + header_len, values, false},
                          {"values", values, crc, true},
                          {"checksum", crc, good.size(), true}};
    int runs = 0, said_checksum = 0;
    for (const Part& p : parts) {
        // Up to 6 flips spread over the part (both ends included), one bit of the byte each.
        const size_t n = p.end - p.begin, picks = std::min<size_t>(n, 6);
        int part_checksum = 0;
        for (size_t k = 0; k < picks; ++k) {
            const size_t at = p.begin + (picks == 1 ? 0 : k * (n - 1) / (picks - 1));
            std::string bad = good;
            bad[at] = char(bad[at] ^ (1 << (k % 8)));
            test::write_bytes(dir / "bad.bkt", bad);
            const test::RunResult r = run_cli(dir, "info " + test::quoted(dir / "bad.bkt"));
            ++runs;
            EXPECT_EQ(r.exit_code, 1) << p.name << " byte " << at << ": " << r.err;
            EXPECT_NE(r.err.find("bad.bkt"), std::string::npos) << p.name << " byte " << at << ": " << r.err;
            EXPECT_TRUE(r.out.empty() || r.out.find("sigma") == std::string::npos) << "no table printed";
            const bool checksum = r.err.find("checksum") != std::string::npos;
            part_checksum += checksum;
            if (p.checksum) {
                EXPECT_TRUE(checksum) << p.name << " byte " << at << ": " << r.err;
            }
        }
        said_checksum += part_checksum;
        std::printf("%-13s bytes %4zu..%4zu: %zu flips, %d reported as a checksum mismatch\n", p.name, p.begin,
                    p.end - 1, picks, part_checksum);
    }
    std::printf("%d damaged tables, all refused with exit code 1 naming the file; %d by the checksum\n", runs,
                said_checksum);
}

}  // namespace
}  // namespace brdfkit
