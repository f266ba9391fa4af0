// brdfkit render over MPI ranks (cli/render_mpi.h, docs/scaling.md): 1 and 2 ranks give the
// same bits as a plain render; a failing rank fails the run naming it; --checkpoint resumes.
// Runs the real binary under `mpirun -np N --oversubscribe --allow-run-as-root` (CI runs as
// root); skipped where mpirun is missing or the binary was built without MPI.
#include <brdfkit/data_formats/hdr_image.h>

#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;

// A tiny scene (the ASan stage runs this too) with a shadow catcher, so every film channel
// goes through the reduction.
std::string tiny_scene(int seed) {
    return R"({
      "camera": {"position": [0, -4, 1.5], "target": [0, 0, 0.5], "hfov_deg": 40, "resolution": [24, 18]},
      "materials": {"paint": {"type": "analytic", "preset": "pearl-colorshift"}},
      "objects": [{"type": "sphere", "center": [0, 0, 0.6], "radius": 0.6, "material": "paint"}],
      "environment": {"hdri": ")" + test::shared_data("hdri/syferfontein_18d_clear_1k.hdr").string() + R"("},
      "shadow_catcher": {"height": 0, "size": 20},
      "render": {"spp": 4, "seed": )" + std::to_string(seed) + R"(}
    })";
}

bool have_mpirun() { return std::system("command -v mpirun >/dev/null 2>&1") == 0; }

// `brdfkit ARGS` under mpirun with `ranks` processes. Open MPI's own allocations are reported
// as leaks by LeakSanitizer in the ASan build, so leak checking is off for the ranks only
// (ASAN_OPTIONS for mpirun's children); the plain runs of the other tests keep it. The vader
// transport's single-copy mechanism needs ptrace rights that containers often lack: off.
RunResult run_mpi(const test::TempDir& dir, int ranks, const std::string& args, const std::string& env = "") {
    return test::run_shell(dir, env + " ASAN_OPTIONS=detect_leaks=0 mpirun -np " + std::to_string(ranks) +
                                    " --oversubscribe --allow-run-as-root --mca btl_vader_single_copy_mechanism none '" +
                                    BRDFKIT_CLI + "' " + args);
}

std::vector<float> pixels_of(const std::filesystem::path& file) {
    auto img = read_exr(file);
    EXPECT_TRUE(img) << file;
    return img ? img->pixels : std::vector<float>{};
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return !a.empty() && a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

class MpiRenderCli : public ::testing::Test {
  protected:
    void SetUp() override {
        if (!have_mpirun()) GTEST_SKIP() << "mpirun not installed";
        RunResult probe = test::run_cli(dir_, "render --help");
        if (probe.out.find("--mpi") == std::string::npos) GTEST_SKIP() << "brdfkit without --mpi";
        test::write_bytes(dir_ / "scene.json", tiny_scene(3));
    }
    std::string render_args(const std::string& out, int spp = 6) const {
        return "render " + quoted(dir_ / "scene.json") + " --out " + quoted(dir_ / out) + " --shadow-out " +
               quoted(dir_ / (out + ".shadow.exr")) + " --spp " + std::to_string(spp) + " --threads 1 --json";
    }
    test::TempDir dir_;
};

TEST_F(MpiRenderCli, OneAndTwoRanksAreBitIdenticalToAPlainRender) {
    RunResult plain = test::run_cli(dir_, render_args("plain.exr"));
    ASSERT_EQ(plain.exit_code, 0) << plain.err;
    RunResult one = run_mpi(dir_, 1, render_args("one.exr") + " --mpi");
    ASSERT_EQ(one.exit_code, 0) << one.err;
    // Two ranks without --mpi: the launcher's environment turns MPI on.
    RunResult two = run_mpi(dir_, 2, render_args("two.exr"));
    ASSERT_EQ(two.exit_code, 0) << two.err;
    const nlohmann::json j1 = nlohmann::json::parse(one.out), j2 = nlohmann::json::parse(two.out);
    EXPECT_EQ(j1["ranks"], 1);
    EXPECT_EQ(j2["ranks"], 2);
    EXPECT_EQ(j2["spp"], 6);
    EXPECT_EQ(j2["threads"], 2);  // one per rank
    EXPECT_EQ(j2["rays"], nlohmann::json::parse(plain.out)["rays"]);
    std::printf("2 ranks: render %.3f s, reduction %.6f s\n", j2["render_seconds"].get<double>(),
                j2["reduce_seconds"].get<double>());
    const std::vector<float> p = pixels_of(dir_ / "plain.exr");
    EXPECT_TRUE(same_bits(p, pixels_of(dir_ / "one.exr")));
    EXPECT_TRUE(same_bits(p, pixels_of(dir_ / "two.exr")));
    EXPECT_TRUE(same_bits(pixels_of(dir_ / "plain.exr.shadow.exr"), pixels_of(dir_ / "two.exr.shadow.exr")));
    // Only rank 0 wrote, and printed one JSON document; the EXR says how it was made.
    EXPECT_EQ(two.out.find("}\n{"), std::string::npos);
    RunResult info = test::run_cli(dir_, "info " + quoted(dir_ / "two.exr") + " --json");
    ASSERT_EQ(info.exit_code, 0) << info.err;
    const nlohmann::json made = nlohmann::json::parse(info.out)["render"];
    EXPECT_EQ(made["ranks"], "2") << info.out;
    EXPECT_EQ(made["threads"], "2") << info.out;
    EXPECT_EQ(made["spp"], "6") << info.out;
    // One scene summary for the run, not one per rank.
    size_t summaries = 0;
    for (size_t at = two.err.find("render: render scene{"); at != std::string::npos;
         at = two.err.find("render: render scene{", at + 1))
        ++summaries;
    EXPECT_EQ(summaries, 1u) << two.err;
}

TEST_F(MpiRenderCli, AFailingRankFailsTheRunNamingIt) {
    RunResult r = run_mpi(dir_, 2, render_args("fail.exr"), "BRDFKIT_TEST_FAIL_RANK=1");
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.err.find("rank 1 of 2 failed"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("BRDFKIT_TEST_FAIL_RANK"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir_ / "fail.exr"));
    // A scene that one rank cannot read fails the same way (here: every rank, the first one
    // to abort is named).
    RunResult missing = run_mpi(dir_, 2, "render " + quoted(dir_ / "nope.json") + " --out " + quoted(dir_ / "x.exr"));
    EXPECT_NE(missing.exit_code, 0);
    EXPECT_NE(missing.err.find("of 2 failed"), std::string::npos) << missing.err;
    EXPECT_NE(missing.err.find("nope.json"), std::string::npos) << missing.err;
}

TEST_F(MpiRenderCli, CheckpointResumesToTheCleanImage) {
    const std::string ck = " --checkpoint " + quoted(dir_ / "ck");
    RunResult clean = test::run_cli(dir_, render_args("clean.exr", 8));
    ASSERT_EQ(clean.exit_code, 0) << clean.err;
    // Rank 1 dies after 3 of its 8 one-sample passes (rank 0 may finish or be stopped).
    RunResult cut = run_mpi(dir_, 2, render_args("resumed.exr", 8) + ck, "BRDFKIT_TEST_FAIL_RANK=1:3");
    ASSERT_NE(cut.exit_code, 0);
    EXPECT_TRUE(std::filesystem::exists(dir_ / "ck" / "film-rank1-of-2.bkfilm"));
    EXPECT_FALSE(std::filesystem::exists(dir_ / "resumed.exr"));
    RunResult again = run_mpi(dir_, 2, render_args("resumed.exr", 8) + ck);
    ASSERT_EQ(again.exit_code, 0) << again.err;
    const nlohmann::json j = nlohmann::json::parse(again.out);
    std::printf("resumed %d of 16 rank-samples per pixel\n", j["resumed_spp"].get<int>());
    EXPECT_GE(j["resumed_spp"].get<int>(), 3);
    EXPECT_TRUE(same_bits(pixels_of(dir_ / "clean.exr"), pixels_of(dir_ / "resumed.exr")));
    // Another seed (another scene hash) with the same checkpoint: refused, naming the file.
    test::write_bytes(dir_ / "scene.json", tiny_scene(4));
    RunResult other = run_mpi(dir_, 2, render_args("other.exr", 8) + ck);
    EXPECT_NE(other.exit_code, 0);
    EXPECT_NE(other.err.find("checkpoint of scene"), std::string::npos) << other.err;
    EXPECT_NE(other.err.find("film-rank"), std::string::npos) << other.err;
}

TEST_F(MpiRenderCli, CheckpointWorksWithoutMpiToo) {
    const std::string ck = " --checkpoint " + quoted(dir_ / "ck1");
    RunResult clean = test::run_cli(dir_, render_args("clean.exr", 5));
    ASSERT_EQ(clean.exit_code, 0) << clean.err;
    // Fails after 2 of its 5 one-sample passes (the environment is set for this one run).
    const std::string cmd = "BRDFKIT_TEST_FAIL_RANK=0:2 '" + std::string(BRDFKIT_CLI) + "' " + render_args("resumed.exr", 5) +
                            ck + " >/dev/null 2>'" + (dir_ / "cut.txt").string() + "'";
    const int status = std::system(cmd.c_str());
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1);
    EXPECT_NE(test::read_bytes(dir_ / "cut.txt").find("after 2 passes"), std::string::npos);
    RunResult again = test::run_cli(dir_, render_args("resumed.exr", 5) + ck);
    ASSERT_EQ(again.exit_code, 0) << again.err;
    EXPECT_EQ(nlohmann::json::parse(again.out)["resumed_spp"], 2);
    EXPECT_TRUE(same_bits(pixels_of(dir_ / "clean.exr"), pixels_of(dir_ / "resumed.exr")));
}

}  // namespace
}  // namespace brdfkit
