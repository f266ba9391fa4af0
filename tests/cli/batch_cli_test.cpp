// brdfkit batch fit as a user and a job scheduler run it: manifest errors naming the line,
// independent entries (one failing does not stop the others, exit 1), resume that never rewrites a
// finished table, the Slurm job-array template run locally for two task indices, and a batch killed
// with SIGKILL and resumed ending with every table written once and identical to a clean run.
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/sample_set.h>

#include "cli_run.h"
#include "paint_samples.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <thread>

namespace brdfkit {
namespace {

using test::run_cli;

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// A simulated capture of an analytic paint (core preset `paint`): n random geometries, values
// with 2 % Gaussian noise and their stated uncertainty, a fixed seed — the fit CLI test's recipe
// with noise, since cli_tests link data_formats only (no acquisition simulator).
SampleSet paint_samples(const char* paint_name, int n, uint64_t seed) {
    SampleSet set = test::analytic_samples(paint_name, n, seed, true, "batch_cli_test");
    set.metadata["paint"] = paint_name;
    return set;
}

void write_text(const std::filesystem::path& p, const std::string& text) {
    std::ofstream f(p, std::ios::binary);
    f << text;
}

// The header JSON of a table without what a fit measures about its own run (wall times, peak
// RSS): with those removed two fits of the same input, preset and seed must agree exactly.
nlohmann::json without_run_measurements(nlohmann::json j) {
    if (j.is_object()) {
        nlohmann::json out = nlohmann::json::object();
        for (auto it = j.begin(); it != j.end(); ++it) {
            if (it.key() == "seconds" || it.key() == "peak_memory_mb") continue;
            out[it.key()] = without_run_measurements(it.value());
        }
        return out;
    }
    if (j.is_array())
        for (auto& v : j) v = without_run_measurements(v);
    return j;
}

// Expects two tables to be the same fit: bit-identical values, same grid and bands, same header
// apart from the run measurements. Returns whether the files are also byte-identical.
bool expect_same_fit(const std::filesystem::path& a, const std::filesystem::path& b) {
    auto ta = read_brdf_table(a);
    auto tb = read_brdf_table(b);
    EXPECT_TRUE(ta) << a;
    EXPECT_TRUE(tb) << b;
    if (!ta || !tb) return false;
    EXPECT_EQ(ta->grid().sigma.count, tb->grid().sigma.count);
    EXPECT_EQ(ta->grid().vartheta.count, tb->grid().vartheta.count);
    EXPECT_EQ(ta->grid().phi.count, tb->grid().phi.count);
    EXPECT_EQ(ta->band_count(), tb->band_count());
    EXPECT_EQ(ta->values().size(), tb->values().size());
    if (ta->values().size() == tb->values().size()) {
        EXPECT_EQ(std::memcmp(ta->values().data(), tb->values().data(), ta->values().size_bytes()), 0)
            << a.filename() << ": the table values differ from the clean run's";
    }
    EXPECT_EQ(without_run_measurements(ta->metadata()), without_run_measurements(tb->metadata())) << a.filename();
    return test::read_bytes(a) == test::read_bytes(b);
}

struct FileStamp {
    ino_t inode = 0;
    int64_t mtime_ns = 0;
    bool operator==(const FileStamp&) const = default;
};

FileStamp stamp(const std::filesystem::path& p) {
    struct stat st {};
    EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
    return {st.st_ino, int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec};
}

// Starts `brdfkit ARGS...` as a child process (stdout/stderr to files in `dir`). Everything the
// child needs is built before fork(): between fork and exec only async-signal-safe calls.
pid_t spawn_cli(const test::TempDir& dir, const std::vector<std::string>& args) {
    const std::string out = (dir / "spawn_stdout.txt").string(), err = (dir / "spawn_stderr.txt").string();
    std::string exe = BRDFKIT_CLI;
    std::vector<std::string> copy = args;
    std::vector<char*> argv;
    argv.push_back(exe.data());
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
        const int fo = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int fe = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fo < 0 || fe < 0) ::_exit(126);
        ::dup2(fo, 1);
        ::dup2(fe, 2);
        ::execv(exe.c_str(), argv.data());
        ::_exit(127);
    }
    return pid;
}

struct Entry {
    std::string input, preset, output, extra;
};

std::string manifest_text(const std::vector<Entry>& entries) {
    std::string m = "# batch_cli_test manifest: INPUT PRESET OUTPUT\n\n";
    for (const Entry& e : entries) m += "\"" + e.input + "\"  " + e.preset + "  \"" + e.output + "\"  " + e.extra + "\n";
    return m;
}

// The kill-and-resume check on `entries` (absolute inputs, outputs relative to the manifest): a
// clean run in one folder; in another, a run SIGKILLed as soon as its first table
// appears, then resumed. Every table of the resumed batch must equal the clean one, and those
// finished before the kill must be untouched (same inode and mtime: written once).
void kill_and_resume(const std::vector<Entry>& entries) {
    test::TempDir clean, killed;
    for (const test::TempDir* d : {&clean, &killed}) write_text(*d / "paints.manifest", manifest_text(entries));

    const auto t_clean = std::chrono::steady_clock::now();
    test::RunResult c = run_cli(clean, "batch fit " + q(clean / "paints.manifest") + " --seed 7");
    const double clean_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_clean).count();
    ASSERT_EQ(c.exit_code, 0) << c.err << c.out;
    std::printf("clean batch of %zu entries: %.1f s wall\n%s", entries.size(), clean_s, c.out.c_str());

    const pid_t pid = spawn_cli(killed, {"batch", "fit", (killed / "paints.manifest").string(), "--seed", "7"});
    ASSERT_GT(pid, 0);
    const std::filesystem::path first = killed / entries.front().output;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(10);
    while (!std::filesystem::exists(first) && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ASSERT_TRUE(std::filesystem::exists(first)) << "the first table never appeared";
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the batch ended before the kill";

    // After the kill every output is a whole table or absent (atomic writes); note the finished.
    std::map<std::string, FileStamp> finished;
    for (const Entry& e : entries) {
        const std::filesystem::path p = killed / e.output;
        if (!std::filesystem::exists(p)) continue;
        ASSERT_TRUE(read_brdf_table(p)) << p << " is not a valid table after SIGKILL";
        finished[e.output] = stamp(p);
    }
    ASSERT_GE(finished.size(), 1u);
    ASSERT_LT(finished.size(), entries.size()) << "nothing left for the resume to do";
    std::printf("killed after %zu of %zu tables\n", finished.size(), entries.size());

    test::RunResult r = run_cli(killed, "batch fit " + q(killed / "paints.manifest") + " --seed 7 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j["entries"].size(), entries.size());
    int bytes_identical = 0;
    for (size_t i = 0; i < entries.size(); ++i) {
        const Entry& e = entries[i];
        const nlohmann::json& je = j["entries"][i];
        const bool was_finished = finished.count(e.output) > 0;
        // Written once: finished tables are skipped and keep their inode and mtime; the others
        // are fitted now (the resume's "done").
        EXPECT_EQ(je["status"], was_finished ? "skipped" : "done") << e.output;
        if (was_finished) {
            EXPECT_EQ(stamp(killed / e.output), finished[e.output]) << e.output << " was rewritten";
        }
        bytes_identical += expect_same_fit(killed / e.output, clean / e.output) ? 1 : 0;
    }
    // Nothing but tables and the manifest are left (no temporaries of the killed run).
    std::set<std::string> want = {"paints.manifest", "stdout.txt", "stderr.txt", "spawn_stdout.txt", "spawn_stderr.txt"};
    for (const Entry& e : entries) want.insert(std::filesystem::path(e.output).filename().string());
    for (const auto& f : std::filesystem::recursive_directory_iterator(killed.path()))
        if (f.is_regular_file()) {
            EXPECT_TRUE(want.count(f.path().filename().string())) << "left behind: " << f.path();
        }
    std::printf("resumed: %zu skipped, %zu fitted; %d of %zu tables byte-identical to the clean run "
                "(the rest differ only in the header's wall times and peak RSS)\n",
                finished.size(), entries.size() - finished.size(), bytes_identical, entries.size());
}

TEST(BatchCli, ManifestErrorsNameTheLine) {
    test::TempDir dir;
    const std::filesystem::path m = dir / "m.manifest";
    struct Case {
        std::string text, expect;
    };
    const std::vector<Case> cases = {
        {"# only a comment\n\n", "no entries"},
        {"a.samples.csv fast\n", "m.manifest:1: expected 'INPUT PRESET OUTPUT.bkt [bands=B]', found 2 field(s)"},
        {"# c\na.samples.csv fast t.bkt extra\n", "m.manifest:2: unknown field 'extra' after the output"},
        {"a.samples.csv fast t.bkt bands=lms\n", "unknown field 'bands=lms'"},
        {"a.samples.csv ultra t.bkt\n", "m.manifest:1: unknown preset 'ultra'"},
        {"a.samples.csv t.bkt fast\n", "unknown preset 't.bkt'"},
        {"a.samples.csv fast b.samples.csv\n", "does not end in .bkt"},
        {"a.samples.csv fast t.bkt\nb.samples.csv fast ./t.bkt\n", "m.manifest:2: output './t.bkt' is also the output of line 1"},
        {"\"a b.samples.csv fast t.bkt\n", "m.manifest:1: unterminated"},
        {std::string("a\0b fast t.bkt\n", 15), "NUL byte"},
    };
    for (const Case& c : cases) {
        write_text(m, c.text);
        test::RunResult r = run_cli(dir, "batch fit " + q(m));
        EXPECT_EQ(r.exit_code, 1) << c.text;
        EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.text << " -> " << r.err;
        EXPECT_EQ(r.err.find("Aborted"), std::string::npos);
    }
    test::RunResult missing = run_cli(dir, "batch fit " + q(dir / "nope.manifest"));
    EXPECT_EQ(missing.exit_code, 1);
    EXPECT_NE(missing.err.find("nope.manifest"), std::string::npos) << missing.err;
    // Usage errors: exit 2.
    write_text(m, "a.samples.csv fast t.bkt\n");
    EXPECT_EQ(run_cli(dir, "batch fit " + q(m) + " --task-index 2 --task-count 2").exit_code, 2);
    EXPECT_EQ(run_cli(dir, "batch fit " + q(m) + " --task-count 0").exit_code, 2);
    EXPECT_EQ(run_cli(dir, "batch fit " + q(m) + " --task-index -1").exit_code, 2);
    EXPECT_EQ(run_cli(dir, "batch").exit_code, 2);
    EXPECT_EQ(run_cli(dir, "batch fit").exit_code, 2);
}

// Entries are independent: a missing input fails its entry only (exit 1); the rerun skips what
// is done without rewriting it; a table of another fit at an entry's output is never overwritten;
// a corrupt one is fitted again; a batch table equals `brdfkit fit`'s for the same settings.
TEST(BatchCli, EntriesFailSkipAndResumeIndependently) {
    test::TempDir dir;
    std::filesystem::create_directories(dir / "in" / "a session");
    ASSERT_TRUE(write_sample_set(paint_samples("solid-red", 400, 1), dir / "in" / "red.samples.csv"));
    ASSERT_TRUE(write_sample_set(paint_samples("metallic-blue", 400, 2), dir / "in" / "a session" / "cap.samples.csv"));
    write_text(dir / "lib.manifest",
               "# paints\n"
               "in/red.samples.csv      fast  out/red.bkt   # trailing comment\n"
               "in/missing.samples.csv  fast  out/missing.bkt\n"
               "\"in/a session\"         fast  \"out/blue paint.bkt\"\n");
    test::RunResult r = run_cli(dir, "batch fit " + q(dir / "lib.manifest"));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    std::printf("%s", r.out.c_str());
    EXPECT_NE(r.err.find("line 3"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("missing.samples.csv"), std::string::npos) << r.err;
    EXPECT_NE(r.out.find("2 done, 0 skipped (done before), 1 failed"), std::string::npos) << r.out;
    ASSERT_TRUE(read_brdf_table(dir / "out" / "red.bkt"));
    ASSERT_TRUE(read_brdf_table(dir / "out" / "blue paint.bkt"));
    EXPECT_FALSE(std::filesystem::exists(dir / "out" / "missing.bkt"));
    const FileStamp red = stamp(dir / "out" / "red.bkt"), blue = stamp(dir / "out" / "blue paint.bkt");

    // The same table as `brdfkit fit` with the same settings: one code path (fit_job.h).
    test::RunResult f = run_cli(dir, "fit " + q(dir / "in" / "red.samples.csv") + " --preset fast --out " + q(dir / "fit.bkt"));
    ASSERT_EQ(f.exit_code, 0) << f.err;
    expect_same_fit(dir / "out" / "red.bkt", dir / "fit.bkt");

    // Rerun: both finished tables are skipped, untouched; the failing entry fails again.
    test::RunResult again = run_cli(dir, "batch fit " + q(dir / "lib.manifest") + " --json");
    EXPECT_EQ(again.exit_code, 1);
    const nlohmann::json j = nlohmann::json::parse(again.out);
    ASSERT_EQ(j["entries"].size(), 3u);
    EXPECT_EQ(j["entries"][0]["status"], "skipped");
    EXPECT_EQ(j["entries"][1]["status"], "failed");
    EXPECT_EQ(j["entries"][2]["status"], "skipped");
    EXPECT_EQ(j["entries"][2]["line"], 4);
    EXPECT_TRUE(j["entries"][0]["heldout_log_rmse"].is_number()) << "read back from the table's header";
    EXPECT_EQ(stamp(dir / "out" / "red.bkt"), red);
    EXPECT_EQ(stamp(dir / "out" / "blue paint.bkt"), blue);

    // A table of another preset at an entry's output: failed, named, not overwritten.
    write_text(dir / "other.manifest", "in/red.samples.csv balanced out/red.bkt\n");
    test::RunResult other = run_cli(dir, "batch fit " + q(dir / "other.manifest"));
    EXPECT_EQ(other.exit_code, 1);
    EXPECT_NE(other.err.find("holds a fit of 'red.samples.csv' by 'brdfkit fit --preset fast --bands rgb', not of "
                              "'red.samples.csv' by 'brdfkit fit --preset balanced --bands rgb'"),
              std::string::npos)
        << other.err;
    EXPECT_EQ(stamp(dir / "out" / "red.bkt"), red);

    // A corrupt table (not one of ours: atomic writes never leave one) is fitted again; a
    // temporary left by a killed writer is removed.
    std::string bytes = test::read_bytes(dir / "out" / "red.bkt");
    write_text(dir / "out" / "red.bkt", bytes.substr(0, bytes.size() / 2));
    write_text(dir / "out" / "red.bkt.tmp.999999", "partial");
    write_text(dir / "red.manifest", "in/red.samples.csv fast out/red.bkt\n");
    test::RunResult refit = run_cli(dir, "batch fit " + q(dir / "red.manifest"));
    EXPECT_EQ(refit.exit_code, 0) << refit.err;
    EXPECT_NE(refit.err.find("not a valid table"), std::string::npos) << refit.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "out" / "red.bkt.tmp.999999"));
    expect_same_fit(dir / "out" / "red.bkt", dir / "fit.bkt");
}

// scripts/slurm/fit_array.sbatch run as Slurm would run it, locally, for array tasks 0 and 1 of 2:
// each task fits its own entries (i mod 2), and together they cover the manifest exactly.
TEST(BatchCli, SlurmArrayTemplateTwoTasksCoverTheManifest) {
    test::TempDir dir;
    const std::filesystem::path script =
        std::filesystem::path(BRDFKIT_SOURCE_DIR) / "scripts" / "slurm" / "fit_array.sbatch";
    ASSERT_TRUE(std::filesystem::exists(script)) << script;
    const char* paints[] = {"solid-red", "metallic-blue", "pearl-colorshift"};
    std::vector<Entry> entries;
    for (int i = 0; i < 3; ++i) {
        const std::string in = std::string(paints[i]) + ".samples.csv";
        ASSERT_TRUE(write_sample_set(paint_samples(paints[i], 300, 10 + i), dir / in));
        entries.push_back({in, "fast", "tables/" + std::string(paints[i]) + ".bkt", ""});
    }
    write_text(dir / "paints.manifest", manifest_text(entries));
    std::set<std::string> seen;
    for (int task = 0; task < 2; ++task) {
        // Slurm numbers the tasks of `--array=4-5` 4 and 5: the template subtracts the minimum.
        const std::string cmd = "cd " + q(dir.path()) + " && env SLURM_ARRAY_TASK_ID=" + std::to_string(4 + task) +
                                " SLURM_ARRAY_TASK_MIN=4 SLURM_ARRAY_TASK_COUNT=2 SLURM_CPUS_PER_TASK=1 MANIFEST=paints.manifest "
                                "BRDFKIT=" + q(BRDFKIT_CLI) + " bash " + q(script) + " >task.out 2>task.err";
        const int status = std::system(cmd.c_str());
        ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
            << test::read_bytes(dir / "task.err") << test::read_bytes(dir / "task.out");
        std::set<std::string> now;
        for (const auto& f : std::filesystem::directory_iterator(dir / "tables")) now.insert(f.path().filename().string());
        std::set<std::string> added;
        for (const std::string& n : now)
            if (!seen.count(n)) added.insert(n);
        // Task 0 owns entries 0 and 2, task 1 entry 1.
        const std::set<std::string> expect = task == 0 ? std::set<std::string>{"solid-red.bkt", "pearl-colorshift.bkt"}
                                                       : std::set<std::string>{"metallic-blue.bkt"};
        EXPECT_EQ(added, expect) << "task " << task;
        seen = now;
    }
    std::set<std::string> all;
    for (const Entry& e : entries) all.insert(std::filesystem::path(e.output).filename().string());
    EXPECT_EQ(seen, all);
    for (const std::string& n : seen) EXPECT_TRUE(read_brdf_table(dir / "tables" / n)) << n;
    // Outside a job array the template says what is missing instead of fitting anything.
    const std::string bare = "cd " + q(dir.path()) + " && env -u SLURM_ARRAY_TASK_ID MANIFEST=paints.manifest BRDFKIT=" +
                             q(BRDFKIT_CLI) + " bash " + q(script) + " >bare.out 2>bare.err";
    const int status = std::system(bare.c_str());
    EXPECT_FALSE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    EXPECT_NE(test::read_bytes(dir / "bare.err").find("SLURM_ARRAY_TASK_ID"), std::string::npos)
        << test::read_bytes(dir / "bare.err");
}

// Generated paints only, small: a batch SIGKILLed mid-way and resumed equals a clean run.
TEST(BatchCli, KilledAndResumedEqualsCleanRun) {
    test::TempDir data;
    // Two entries keep it short under ASan: the kill lands in the second fit.
    const char* paints[] = {"solid-red", "glossy-black"};
    std::vector<Entry> entries;
    for (int i = 0; i < 2; ++i) {
        const std::filesystem::path in = data / (std::string(paints[i]) + ".samples.csv");
        ASSERT_TRUE(write_sample_set(paint_samples(paints[i], 400, 20 + i), in));
        entries.push_back({in.string(), "fast", std::string(paints[i]) + ".bkt", ""});
    }
    kill_and_resume(entries);
}

// docs/scaling.md's kill and resume: the real measured paints of ../shared/data/brdf (Cornell, ALTA) and
// generated ones in one manifest, SIGKILLed and resumed. Slow (the Cornell fits take ~10 s each).
TEST(BatchCliSlow, RealAndGeneratedPaintsKilledAndResumed) {
    test::TempDir data;
    const std::filesystem::path brdf = std::filesystem::path(BRDFKIT_SHARED_DATA_DIR) / "brdf";
    std::vector<Entry> entries = {
        {(brdf / "cornell_garnet_red.brdf").string(), "fast", "cornell_garnet_red.bkt", ""},
        {(brdf / "cornell_mystique.brdf").string(), "fast", "cornell_mystique.bkt", ""},
        {(brdf / "alta_pink-felt-1d.alta").string(), "fast", "alta_pink-felt-1d.bkt", ""},
        {(brdf / "alta_retro-3M-jaune.dat").string(), "fast", "alta_retro-3M-jaune.bkt", "bands=input"},
    };
    const char* paints[] = {"pearl-colorshift", "metallic-silver"};
    for (int i = 0; i < 2; ++i) {
        const std::filesystem::path in = data / (std::string(paints[i]) + ".samples.csv");
        ASSERT_TRUE(write_sample_set(paint_samples(paints[i], 5000, 30 + i), in));
        entries.push_back({in.string(), "fast", std::string(paints[i]) + ".bkt", ""});
    }
    kill_and_resume(entries);
}

}  // namespace
}  // namespace brdfkit
