// brdfkit fit as a user runs it: sample set and session-folder inputs, the written table and
// report, and the exit codes for bad input.
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/sample_set.h>

#include "cli_run.h"
#include "paint_samples.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#include <cstdlib>
#include <numbers>
#include <random>

namespace brdfkit {
namespace {

using test::run_cli;

std::string q(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// A small noise-free sample set of a core preset, built here (cli_tests link data_formats only).
SampleSet paint_samples(int n) { return test::analytic_samples("solid-red", n, 9, false, "fit_cli_test"); }

TEST(FitCli, FitsASampleSetAndWritesTableAndReport) {
    test::TempDir dir;
    ASSERT_TRUE(write_sample_set(paint_samples(1500), dir / "paint.samples.csv"));
    test::RunResult r = run_cli(dir, "fit " + q(dir / "paint.samples.csv") + " --preset fast --out " + q(dir / "t.bkt") +
                                   " --report " + q(dir / "report.json") + " --seed 3");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("held-out log-RMSE"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("fitting"), std::string::npos) << "progress on stderr: " << r.err;
    auto table = read_brdf_table(dir / "t.bkt");
    ASSERT_TRUE(table) << table.error().message;
    // The fast preset's grid (fit.h): 16 × 48 × 8 with the square ϑ warp.
    EXPECT_EQ(table->grid().sigma.count, 16);
    EXPECT_EQ(table->grid().vartheta.count, 48);
    EXPECT_EQ(table->grid().phi.count, 8);
    EXPECT_NE(r.out.find("above the noise floor"), std::string::npos) << r.out;
    EXPECT_EQ(table->metadata()["input_file"], "paint.samples.csv");
    const nlohmann::json rep = nlohmann::json::parse(test::read_bytes(dir / "report.json"));
    EXPECT_EQ(rep["samples"]["held_out"], 150);
    EXPECT_LT(rep["heldout_log_rmse"]["all"].get<double>(), 0.5);
    EXPECT_TRUE(rep["heldout_log_rmse_above_floor"]["value"].is_number());
    EXPECT_TRUE(rep["energy_bound"]["slices_scaled"].is_number());
}

// The sparse capture of docs/fitting.md ("Smoothing the departure from the prior"): metallic-blue
// on the 479-position uniform plan, fitted with the fast preset. Smoothing x itself, the table
// met the 432 training rows to a log-RMSE of 0.0006 and missed the 47 held-out ones by 0.142, the
// lobe flattened between the positions; smoothing the departure from the prior, 0.0067 and 0.054.
// The held-out error is what is asserted (with margin), not its ratio to the training error:
// these rows carry ~0.1 % noise, so a table that follows them is not fitting noise, and what the
// held-out rows measure is the interpolation between positions 6–10° apart.
TEST(FitCli, ASparseCaptureKeepsTheLobeBetweenItsPositions) {
    test::TempDir dir;
    ASSERT_EQ(run_cli(dir, "plan --kind uniform --out " + q(dir / "plan.csv")).exit_code, 0);
    test::RunResult c = run_cli(dir, "capture --device sim --sim-material analytic:metallic-blue --plan " +
                                         q(dir / "plan.csv") + " --out " + q(dir / "session"));
    ASSERT_EQ(c.exit_code, 0) << c.err;
    test::RunResult r = run_cli(dir, "fit " + q(dir / "session") + " --preset fast --out " + q(dir / "t.bkt") +
                                         " --report " + q(dir / "report.json"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json rep = nlohmann::json::parse(test::read_bytes(dir / "report.json"));
    const double training = rep["training_log_rmse"].get<double>();
    const double held_out = rep["heldout_log_rmse"]["all"].get<double>();
    const double prior = rep["prior_heldout_log_rmse"].get<double>();
    std::printf("479-position capture, fast: training log-RMSE %.4f, held out %.4f, prior alone %.4f\n", training,
                held_out, prior);
    test::record_measurement("training_log_rmse", training);
    test::record_measurement("heldout_log_rmse", held_out);
    EXPECT_LT(held_out, 0.08);
    EXPECT_LT(held_out, 0.2 * prior);
}

TEST(FitCli, SessionFolderInput) {
    test::TempDir dir;
    std::filesystem::create_directory(dir / "session");
    ASSERT_TRUE(write_sample_set(paint_samples(600), dir / "session" / "capture.samples.csv"));
    test::RunResult r = run_cli(dir, "fit " + q(dir / "session") + " --preset fast --out " + q(dir / "t.bkt") + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["preset"], "fast");
    // An empty folder names itself and what is missing.
    std::filesystem::create_directory(dir / "empty");
    test::RunResult e = run_cli(dir, "fit " + q(dir / "empty") + " --out " + q(dir / "x.bkt"));
    EXPECT_EQ(e.exit_code, 1);
    EXPECT_NE(e.err.find("no *.samples.csv"), std::string::npos) << e.err;
}

TEST(FitCli, OneChannelFileFitsItsOwnBandWithTheDefaultBands) {
    // The 3M retro tape (ALTA, one channel `y`): `--bands rgb` (the default) cannot make colour
    // of it; the fit keeps its band instead of failing.
    const std::filesystem::path file = std::filesystem::path(BRDFKIT_SHARED_DATA_DIR) / "brdf" / "alta_retro-3M-jaune.dat";
    if (!std::filesystem::exists(file)) GTEST_SKIP() << file << " not found";
    test::TempDir dir;
    test::RunResult r = run_cli(dir, "fit " + q(file) + " --preset fast --out " + q(dir / "t.bkt"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("not reducible to rgb"), std::string::npos) << r.err;
    auto table = read_brdf_table(dir / "t.bkt");
    ASSERT_TRUE(table) << table.error().message;
    ASSERT_EQ(table->band_count(), 1);
    EXPECT_EQ(table->bands()[0].name, "y");
}

TEST(FitCli, BadInputAndUsage) {
    test::TempDir dir;
    test::RunResult missing = run_cli(dir, "fit " + q(dir / "nope.samples.csv") + " --out " + q(dir / "t.bkt"));
    EXPECT_EQ(missing.exit_code, 1);
    EXPECT_NE(missing.err.find("nope.samples.csv"), std::string::npos) << missing.err;
    EXPECT_EQ(run_cli(dir, "fit x.samples.csv --preset ultra --out t.bkt").exit_code, 2);
    EXPECT_EQ(run_cli(dir, "fit x.samples.csv").exit_code, 2);  // --out is required
    ASSERT_TRUE(write_sample_set(paint_samples(5), dir / "tiny.samples.csv"));
    test::RunResult tiny = run_cli(dir, "fit " + q(dir / "tiny.samples.csv") + " --out " + q(dir / "t.bkt"));
    EXPECT_EQ(tiny.exit_code, 1);
    EXPECT_NE(tiny.err.find("at least 20"), std::string::npos) << tiny.err;
}

}  // namespace
}  // namespace brdfkit
