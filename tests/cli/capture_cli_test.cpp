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
#if defined(__SANITIZE_ADDRESS__)
    EXPECT_LT(seconds, 5.0);  // an ASan binary starts slowly; the 1 s bound is for real builds
#else
    EXPECT_LT(seconds, 1.0);
#endif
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

// Starts `brdfkit ARGS...` without a shell, output discarded; returns its pid.
pid_t spawn(const std::vector<std::string>& args) {
    std::fflush(nullptr);  // or the child would flush the parent's buffered output again
    const pid_t pid = ::fork();
    if (pid == 0) {
        std::vector<char*> argv;
        argv.push_back(const_cast<char*>(BRDFKIT_CLI));
        for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        std::FILE* null = std::freopen("/dev/null", "w", stdout);
        null = std::freopen("/dev/null", "w", stderr);
        (void)null;
        ::execv(BRDFKIT_CLI, argv.data());
        ::_exit(127);
    }
    return pid;
}


TEST(CaptureCli, SigkillAtTwentyRandomMomentsThenResumeEqualsTheUninterruptedRun) {
    test::TempDir dir;
    const std::string plan = (dir / "plan.csv").string();
    ASSERT_EQ(run_cli(dir, "plan --n-sigma 10 --n-vartheta 12 --n-phi 8 --out " + test::quoted(dir / "plan.csv")).exit_code, 0);
    const std::vector<std::string> common = {"capture", "--device", "sim", "--sim-cooled", "--seed", "5",
                                             "--sim-material", "analytic:pearl-colorshift", "--reference-every", "15"};

    // The uninterrupted run, timed, and the fixed cost of a leg (start, connect, home, re-check
    // the references: a resume of the finished session). Each kill lands uniformly within that
    // cost plus 2/25 of the measuring time, so kills hit every phase (starting, connecting,
    // calibrating, journaling, re-checking) and twenty legs leave work for the last resume.
    const std::string whole = (dir / "whole").string();
    auto args = common;
    args.insert(args.end(), {"--plan", plan, "--out", whole});
    const auto t0 = std::chrono::steady_clock::now();
    const pid_t ref = spawn(args);
    int status = 0;
    ASSERT_EQ(::waitpid(ref, &status, 0), ref);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    const double duration = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    auto noop = common;
    noop.insert(noop.end(), {"--resume", "--out", whole});
    const auto t1 = std::chrono::steady_clock::now();
    const pid_t noop_pid = spawn(noop);
    ASSERT_EQ(::waitpid(noop_pid, &status, 0), noop_pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    const double overhead = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();

    const std::string legs = (dir / "legs").string();
    std::mt19937 rng(20261213);
    // Where each kill lands: a quarter of the legs die within the fixed cost (starting,
    // connecting, homing, calibrating or re-checking); the others once the journal has grown by
    // 1–3 rows, plus up to one row's time (mid-geometry, mid-write). Legs are watched through the
    // journal, so twenty of them cannot finish the plan whatever the machine's load.
    // Counted by complete lines, not parsed: the watcher must stay cheap beside a busy leg, or the
    // leg runs on past its kill point and twenty legs finish the plan.
    auto journaled = [&]() -> size_t {
        std::ifstream in(std::filesystem::path(legs) / "capture.samples.csv", std::ios::binary);
        size_t lines = 0;
        for (std::string line; std::getline(in, line);)
            if (!in.eof() && !line.empty() && line[0] != '#' && line.rfind("index,", 0) != 0) ++lines;
        return lines;
    };
    auto plan_rows = read_sample_set(std::filesystem::path(whole) / "capture.samples.csv");
    ASSERT_TRUE(plan_rows.has_value());
    const size_t rows = plan_rows->samples.size();
    const double row_time = std::max(duration - overhead, 0.01) / double(rows);
    std::uniform_int_distribution<int> rows_before_kill(0, 3);
    int kills = 0, finished_early = 0;
    for (int attempt = 0; kills < 20 && attempt < 40; ++attempt) {
        auto a = common;
        const bool resume = std::filesystem::exists(std::filesystem::path(legs) / "session.json");
        if (resume) a.push_back("--resume");
        a.insert(a.end(), {"--plan", plan, "--out", legs});
        const size_t before = journaled();
        const int k = rows_before_kill(rng);
        const pid_t pid = spawn(a);
        bool exited = false;
        if (k == 0) {
            // Within the fixed cost, but never past the leg's first new row.
            const auto until = std::chrono::steady_clock::now() +
                               std::chrono::duration<double>(std::uniform_real_distribution<double>(0, overhead)(rng));
            while (std::chrono::steady_clock::now() < until && journaled() == before) {
                if (::waitpid(pid, &status, WNOHANG) == pid) {
                    exited = true;
                    break;
                }
                std::this_thread::sleep_for(std::chrono::milliseconds(2));
            }
        } else {
            const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
            while (journaled() < before + size_t(k) && std::chrono::steady_clock::now() < give_up) {
                if (::waitpid(pid, &status, WNOHANG) == pid) {
                    exited = true;
                    break;
                }
                std::this_thread::sleep_for(std::chrono::milliseconds(2));
            }
            if (!exited)
                std::this_thread::sleep_for(
                    std::chrono::duration<double>(std::uniform_real_distribution<double>(0, row_time)(rng)));
        }
        const bool killed = !exited && ::kill(pid, SIGKILL) == 0;
        if (!exited) {
            ASSERT_EQ(::waitpid(pid, &status, 0), pid);
        }
        if (killed && WIFSIGNALED(status)) {
            ++kills;
        } else {
            ASSERT_TRUE(WIFEXITED(status)) << "attempt " << attempt;
            ASSERT_EQ(WEXITSTATUS(status), 0) << "attempt " << attempt << ": a run between kills failed";
            ++finished_early;
            break;  // the session is complete: nothing left to interrupt
        }
    }
    auto partial = read_sample_set(std::filesystem::path(legs) / "capture.samples.csv");
    std::printf("%d kills landed (%d runs finished first); uninterrupted run %.2f s, fixed cost per leg %.2f s; "
                "%zu rows journaled before the last resume\n",
                kills, finished_early, duration, overhead, partial ? partial->samples.size() : size_t(0));
    EXPECT_GE(kills, 20);
    auto final_args = common;
    final_args.insert(final_args.end(), {"--resume", "--out", legs});
    const pid_t last = spawn(final_args);
    ASSERT_EQ(::waitpid(last, &status, 0), last);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);

    auto a = read_sample_set(std::filesystem::path(whole) / "capture.samples.csv");
    auto b = read_sample_set(std::filesystem::path(legs) / "capture.samples.csv");
    ASSERT_TRUE(a.has_value()) << a.error().to_string();
    ASSERT_TRUE(b.has_value()) << b.error().to_string();
    test::expect_same_rows(*a, *b);
}

}  // namespace
}  // namespace brdfkit
