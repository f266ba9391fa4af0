// brdfkit capture as a user runs it: no device, a simulated run, and SIGKILL at random moments
// followed by --resume, ending with the same journal as an uninterrupted run.
#include <brdfkit/data_formats/sample_set.h>

#include "cli_run.h"
#include "sample_compare.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>

namespace brdfkit {
namespace {

using test::quoted;
using test::run_cli;

TEST(CaptureCli, NoUsbDeviceFailsAtOnceNamingTheVidPid) {
    test::TempDir dir;
    ASSERT_EQ(run_cli(dir, "plan --n-sigma 3 --n-vartheta 3 --n-phi 2 --out " + quoted(dir / "plan.csv")).exit_code, 0);
    const auto t0 = std::chrono::steady_clock::now();
    const test::RunResult r =
        run_cli(dir, "capture --device usb --plan " + quoted(dir / "plan.csv") + " --out " + quoted(dir / "s"));
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (r.exit_code == 0) GTEST_SKIP() << "a real gonio and camera are connected";
    std::printf("capture --device usb without a device: exit %d after %.2f s: %s", r.exit_code, seconds, r.err.c_str());
    EXPECT_EQ(r.exit_code, 1);
    // "At once" is the capture's own time, which it prints; the process's wall time also counts
    // starting the binary, several seconds on a loaded 2-core machine, so it only guards a hang
    // (a retry loop would wait out the device timeouts, tens of seconds).
    const size_t at = r.err.find("incomplete; ");
    ASSERT_NE(at, std::string::npos) << r.err;
    const size_t epochs = r.err.find("epoch(s); ", at);
    ASSERT_NE(epochs, std::string::npos) << r.err;
    EXPECT_LT(std::stod(r.err.substr(epochs + 10)), 1.0) << r.err;
    EXPECT_LT(seconds, 15.0);
    EXPECT_NE(r.err.find("1209:b0a1"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "s")) << "no session folder for a run that never started";
}

TEST(CaptureCli, SimulatedCaptureWritesASession) {
    test::TempDir dir;
    ASSERT_EQ(run_cli(dir, "plan --n-sigma 3 --n-vartheta 4 --n-phi 2 --out " + quoted(dir / "plan.csv")).exit_code, 0);
    const test::RunResult r = run_cli(dir, "capture --device sim --sim-material analytic:solid-red --plan " +
                                                quoted(dir / "plan.csv") + " --out " + quoted(dir / "s"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("complete"), std::string::npos) << r.out;
    auto set = read_sample_set(dir / "s" / "capture.samples.csv");
    ASSERT_TRUE(set.has_value()) << set.error().to_string();
    EXPECT_GT(set->samples.size(), 5u);
    // Red paint: the red band dominates everywhere off the mirror direction.
    for (const Sample& s : set->samples) {
        if (s.vartheta_deg > 20 && s.theta_i_deg < 60) {  // (at grazing the clear coat reflects most)
            EXPECT_GT(s.f[0], 3 * s.f[2]) << s.to_string();
        }
    }
    // A second run into the same folder refuses; --resume of a finished session does nothing.
    EXPECT_EQ(run_cli(dir, "capture --device sim --plan " + quoted(dir / "plan.csv") + " --out " + quoted(dir / "s"))
                  .exit_code,
              1);
    const test::RunResult again = run_cli(dir, "capture --device sim --resume --out " + quoted(dir / "s"));
    ASSERT_EQ(again.exit_code, 0) << again.err;
    EXPECT_NE(again.out.find("0 rows measured"), std::string::npos) << again.out;
}

// Starts `brdfkit ARGS...` without a shell; stdout is discarded, stderr goes to `err_file` (or
// is discarded). Returns its pid.
pid_t spawn(const std::vector<std::string>& args, const std::string& err_file = "") {
    std::fflush(nullptr);  // or the child would flush the parent's buffered output again
    const pid_t pid = ::fork();
    if (pid == 0) {
        std::vector<char*> argv;
        argv.push_back(const_cast<char*>(BRDFKIT_CLI));
        for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        std::FILE* null = std::freopen("/dev/null", "w", stdout);
        null = std::freopen(err_file.empty() ? "/dev/null" : err_file.c_str(), "w", stderr);
        (void)null;
        ::execv(BRDFKIT_CLI, argv.data());
        ::_exit(127);
    }
    return pid;
}

// A SIGKILL campaign against `brdfkit capture --device sim --sim-cooled`: `kills` legs killed at
// random moments, each resumed by the next, then a final --resume; the final journal must equal
// the uninterrupted run's bit for bit.
struct KillCampaign {
    int kills = 20;
    int n_sigma = 10, n_vartheta = 12, n_phi = 8;  // the plan (`brdfkit plan` grid)
    // Every `tear_every`-th kill that leaves a data row last in the journal is followed by
    // cutting that row at a random byte: what a power cut during the row's write(2) leaves
    // (a SIGKILL cannot tear one write(2) of a few hundred bytes to a regular file: the page-cache
    // copy is not interrupted by a signal, so kills alone never produce a torn row). 0: never.
    int tear_every = 0;
    // The share of kills aimed right after the journal grew (no extra delay: the leg is then in
    // or just past its fsync, about to move the arms), the rest as in the 20-kill test.
    double immediate_share = 0;
    uint32_t seed = 20261213;
};

struct KillCampaignResult {
    int kills = 0, finished_early = 0, tears = 0, tears_reported = 0;
    double duration_s = 0, overhead_s = 0;
    size_t rows = 0, journaled_before_last = 0;
};

// Counts the journal's complete data rows, cheaply (not parsed): the watcher must stay light
// beside a busy leg, or the leg runs on past its kill point and the legs finish the plan.
size_t journaled_rows(const std::filesystem::path& journal) {
    std::ifstream in(journal, std::ios::binary);
    size_t lines = 0;
    for (std::string line; std::getline(in, line);)
        if (!in.eof() && !line.empty() && line[0] != '#' && line.rfind("index,", 0) != 0) ++lines;
    return lines;
}

// Cuts the journal's last line at a random byte inside it, if that line is a data row. True if cut.
bool tear_last_row(const std::filesystem::path& journal, std::mt19937& rng) {
    std::string text = test::read_bytes(journal);
    if (text.size() < 2 || text.back() != '\n') return false;
    const size_t begin = text.rfind('\n', text.size() - 2) + 1;  // npos + 1 == 0
    const std::string last = text.substr(begin);
    if (last.empty() || last[0] == '#' || last.rfind("index,", 0) == 0) return false;
    // Keep 1 .. size-1 bytes of the row (newline included in size): never the whole row.
    text.resize(begin + std::uniform_int_distribution<size_t>(1, last.size() - 1)(rng));
    test::write_bytes(journal, text);
    return true;
}

void run_kill_campaign(const KillCampaign& c, KillCampaignResult& res) {
    test::TempDir dir;
    const std::string plan = (dir / "plan.csv").string();
    ASSERT_EQ(run_cli(dir, "plan --n-sigma " + std::to_string(c.n_sigma) + " --n-vartheta " +
                               std::to_string(c.n_vartheta) + " --n-phi " + std::to_string(c.n_phi) + " --out " +
                               test::quoted(dir / "plan.csv"))
                  .exit_code,
              0);
    const std::vector<std::string> common = {"capture", "--device", "sim", "--sim-cooled", "--seed", "5",
                                             "--sim-material", "analytic:pearl-colorshift", "--reference-every", "15"};

    // The uninterrupted run, timed, and the fixed cost of a leg (start, connect, home, re-check
    // the references: a resume of the finished session). Kills within the fixed cost land
    // uniformly inside it, so kills hit every phase (starting, connecting, calibrating,
    // journaling, re-checking).
    const std::string whole = (dir / "whole").string();
    auto args = common;
    args.insert(args.end(), {"--plan", plan, "--out", whole});
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t ref = spawn(args);
    int status = 0;
    ASSERT_EQ(::waitpid(ref, &status, 0), ref);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    res.duration_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    auto noop = common;
    noop.insert(noop.end(), {"--resume", "--out", whole});
    const auto t1 = std::chrono::steady_clock::now();
    const pid_t noop_pid = spawn(noop);
    ASSERT_EQ(::waitpid(noop_pid, &status, 0), noop_pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    res.overhead_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();

    const std::filesystem::path legs = dir / "legs";
    const std::filesystem::path journal = legs / "capture.samples.csv";
    const std::string leg_err = (dir / "leg_stderr.txt").string();
    std::mt19937 rng(c.seed);
    auto plan_rows = read_sample_set(std::filesystem::path(whole) / "capture.samples.csv");
    ASSERT_TRUE(plan_rows.has_value());
    res.rows = plan_rows->samples.size();
    const double row_time = std::max(res.duration_s - res.overhead_s, 0.01) / double(res.rows);
    // Where each kill lands: a quarter of the legs die within the fixed cost (starting,
    // connecting, homing, calibrating or re-checking); the others once the journal has grown by
    // 1–3 rows, plus up to one row's time (mid-geometry, mid-write) or, for `immediate_share`
    // of them, at once. Legs are watched through the journal, so the legs cannot finish the
    // plan whatever the machine's load.
    std::uniform_int_distribution<int> rows_before_kill(0, 3);
    std::uniform_real_distribution<double> unit(0, 1);
    bool tear_pending = false;  // the previous kill's row was cut: this leg must report it
    for (int attempt = 0; res.kills < c.kills && attempt < 2 * c.kills; ++attempt) {
        auto a = common;
        const bool resume = std::filesystem::exists(legs / "session.json");
        if (resume) a.push_back("--resume");
        a.insert(a.end(), {"--plan", plan, "--out", legs.string()});
        const size_t before = journaled_rows(journal);
        const int k = rows_before_kill(rng);
        const bool immediate = unit(rng) < c.immediate_share;
        const pid_t pid = spawn(a, leg_err);
        bool exited = false;
        auto reaped = [&] {
            if (::waitpid(pid, &status, WNOHANG) == pid) exited = true;
            return exited;
        };
        if (k == 0) {
            // Within the fixed cost, but never past the leg's first new row.
            const auto until = std::chrono::steady_clock::now() +
                               std::chrono::duration<double>(std::uniform_real_distribution<double>(0, res.overhead_s)(rng));
            while (std::chrono::steady_clock::now() < until && journaled_rows(journal) == before && !reaped())
                std::this_thread::sleep_for(std::chrono::milliseconds(2));
        } else {
            const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
            while (journaled_rows(journal) < before + size_t(k) && std::chrono::steady_clock::now() < give_up && !reaped())
                std::this_thread::sleep_for(std::chrono::milliseconds(immediate ? 0 : 2));
            if (!exited && !immediate)
                std::this_thread::sleep_for(std::chrono::duration<double>(unit(rng) * row_time));
        }
        const bool killed = !exited && ::kill(pid, SIGKILL) == 0;
        if (!exited) {
            ASSERT_EQ(::waitpid(pid, &status, 0), pid);
        }
        if (tear_pending) {
            // The leg after a tear found the cut row (unless it was killed before opening the
            // journal; then the next leg reports it). The report goes to the leg's stderr.
            const std::string err = test::read_bytes(leg_err);
            if (err.find("torn") != std::string::npos) {
                ++res.tears_reported;
                tear_pending = false;
            }
        }
        if (killed && WIFSIGNALED(status)) {
            ++res.kills;
            if (c.tear_every > 0 && res.kills % c.tear_every == 0 && !tear_pending && tear_last_row(journal, rng)) {
                ++res.tears;
                tear_pending = true;
            }
        } else {
            ASSERT_TRUE(WIFEXITED(status)) << "attempt " << attempt;
            ASSERT_EQ(WEXITSTATUS(status), 0) << "attempt " << attempt << ": a run between kills failed: "
                                              << test::read_bytes(leg_err);
            ++res.finished_early;
            break;  // the session is complete: nothing left to interrupt
        }
    }
    auto partial = read_sample_set(journal);
    res.journaled_before_last = partial ? partial->samples.size() : 0;
    auto final_args = common;
    final_args.insert(final_args.end(), {"--resume", "--out", legs.string()});
    const pid_t last = spawn(final_args, leg_err);
    ASSERT_EQ(::waitpid(last, &status, 0), last);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << test::read_bytes(leg_err);
    if (tear_pending && test::read_bytes(leg_err).find("torn") != std::string::npos) ++res.tears_reported;

    auto a = read_sample_set(std::filesystem::path(whole) / "capture.samples.csv");
    auto b = read_sample_set(journal);
    ASSERT_TRUE(a.has_value()) << a.error().to_string();
    ASSERT_TRUE(b.has_value()) << b.error().to_string();
    test::expect_same_rows(*a, *b);
}

void print_campaign(const KillCampaignResult& r) {
    std::printf("%d kills landed (%d runs finished first), %d last rows torn and %d tears reported on resume; "
                "uninterrupted run of %zu rows %.2f s, fixed cost per leg %.2f s; %zu rows journaled before the "
                "last resume\n",
                r.kills, r.finished_early, r.tears, r.tears_reported, r.rows, r.duration_s, r.overhead_s,
                r.journaled_before_last);
}

TEST(CaptureCli, SigkillAtTwentyRandomMomentsThenResumeEqualsTheUninterruptedRun) {
    KillCampaignResult r;
    run_kill_campaign(KillCampaign{}, r);
    print_campaign(r);
    EXPECT_GE(r.kills, 20);
}

// The ≥ 50-kill campaign of docs/reliability.md (label slow). BRDFKIT_SIGKILL_RUNS sets the count; the
// default is 50, 20 in a sanitizer build (each leg of an ASan binary starts ~10× slower, and the
// 20-kill test above runs there too). The same 479-row plan: 50 legs journal ~150 rows, so work
// is left for the last resume. Every fifth kill is followed by tearing the last row, and a third
// of the kills land right after a row was journaled.
TEST(CaptureCliSlow, SigkillAtFiftyRandomMomentsWithTornRowsThenResumeEqualsTheUninterruptedRun) {
#if defined(__SANITIZE_ADDRESS__)
    int kills = 20;
#else
    int kills = 50;
#endif
    if (const char* env = std::getenv("BRDFKIT_SIGKILL_RUNS")) kills = std::max(1, std::atoi(env));
    KillCampaign c;
    c.kills = kills;
    c.tear_every = 5;
    c.immediate_share = 1.0 / 3;
    c.seed = 20261214;
    KillCampaignResult r;
    const auto t0 = std::chrono::steady_clock::now();
    run_kill_campaign(c, r);
    print_campaign(r);
    double load[1] = {0};
    (void)::getloadavg(load, 1);
    std::printf("campaign wall time %.0f s (load average %.2f)\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), load[0]);
    EXPECT_GE(r.kills, kills);
    EXPECT_GE(r.tears, kills / 5 / 2) << "most tears found a data row to cut";
    EXPECT_EQ(r.tears_reported, r.tears) << "every torn row is reported by the resume that drops it";
}

}  // namespace
}  // namespace brdfkit
