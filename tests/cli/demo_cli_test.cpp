// demo_cli_test.cpp — `brdfkit demo --quick` as a user runs it: exit code, the report folder
// (index.html with its sections and images, report.json with the numbers), the report opened in
// headless Chromium (not blank, nothing requested but file://; skipped without chromium), and
// `brdfkit fit --report DIR` writing the fit's part alone from the demo's capture session.
#include "cli_run.h"
#include "report_checks.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;

TEST(DemoCli, QuickRunWritesAReportChromiumCanOpen) {
    test::TempDir dir;
    const std::filesystem::path out = dir / "demo";
    RunResult r = test::run_cli(dir, "demo --quick --out " + quoted(out));
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    std::printf("%s", r.out.c_str());
    EXPECT_NE(r.out.find("report: " + std::filesystem::absolute(out / "index.html").string()), std::string::npos) << r.out;
    // The time of the whole run and of every stage, on one line.
    const size_t time_line = r.out.find("\ntime: ");
    ASSERT_NE(time_line, std::string::npos) << r.out;
    const std::string times = r.out.substr(time_line, r.out.find('\n', time_line + 1) - time_line);
    for (const char* stage : {" s in all (plan ", "capture (simulated bench) ", "fit (fast) ", "render render_truth.png "})
        EXPECT_NE(times.find(stage), std::string::npos) << stage << " missing in" << times;

    // Offline and portable: no URL, no machine path, every image beside index.html.
    const std::string html = test::read_offline_report(out);
    for (const char* id : {"capture", "fit", "hdri-analysis", "renders", "timings", "held-out-error", "residuals"})
        EXPECT_NE(html.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
    EXPECT_GE(test::image_sources(html).size(), 7u) << "2 overlays, 4 renders, 1 difference";
    EXPECT_GE(std::count(html.begin(), html.end(), '\n'), 100);
    EXPECT_NE(html.find("E_sun : E_sky per map"), std::string::npos) << "the ratio plot";
    EXPECT_NE(html.find("luminance [cd/m²]"), std::string::npos) << "the luminance-range plot, with its unit";

    const nlohmann::json j = nlohmann::json::parse(test::read_bytes(out / "report.json"));
    EXPECT_TRUE(j["errors"].empty()) << j["errors"].dump();
    const nlohmann::json& fit = j["fit_summary"];
    const double heldout = fit["heldout_log_rmse_all"].get<double>(), prior = fit["prior_heldout_log_rmse_all"].get<double>();
    std::printf("demo --quick: %.1f s; held-out log-RMSE %.4f (prior %.4f, noise floor %.4f), max dE00 %.2f\n",
                j["timings_s"]["total"].get<double>(), heldout, prior, fit["noise_floor_log_rmse_all"].get<double>(),
                fit["multi_angle_max_delta_e00"].get<double>());
    EXPECT_LT(heldout, prior) << "the table improves on its analytic prior";
    // The generated clear sky's sun was clipped to 1:5 of the sky (the source paper's case): the
    // analysis must find that, call the map fit only after a correction, and the correction must
    // bring back the unclipped sky's ratio (the IES model's, which it was generated at).
    ASSERT_EQ(j["hdri"].size(), 2u);
    const nlohmann::json& sky = j["hdri"][1];
    const double found = sky["found_ratio"].get<double>(), after = sky["after_ratio"].get<double>();
    const double target = sky["target_ratio"].get<double>(), truth = sky["generated"]["true_ratio"].get<double>();
    std::printf("clipped CIE sky: E_sun:E_sky found %.3f (asked 0.2), target %.3f, after %.3f, unclipped %.3f; factor %.2f; "
                "saturation %.3g cd/m2\n",
                found, target, after, truth, sky["factor"].get<double>(), sky["generated"]["saturation_cd_m2"].get<double>());
    EXPECT_NEAR(found, 0.2, 0.01) << sky.dump();
    EXPECT_FALSE(sky["fit_for_sunlight"].get<bool>()) << sky.dump();
    EXPECT_TRUE(sky["fit_after_correction"].get<bool>()) << sky.dump();
    EXPECT_TRUE(sky["correction_applied"].get<bool>());
    EXPECT_NEAR(after / target, 1, 1e-6) << "the correction lands on the model's ratio";
    EXPECT_NEAR(after / truth, 1, 0.05) << "which is the unclipped sky's (the classifier's sky class decides the model)";
    // Lit by that sky, the corrected sun casts a deeper shadow than the extracted one.
    const nlohmann::json& ex = j["renders"]["render_extracted.png"]["catcher"];
    const nlohmann::json& co = j["renders"]["render_corrected.png"]["catcher"];
    const double s_ex = ex["umbra_median_shadow_factor"].get<double>(), s_co = co["umbra_median_shadow_factor"].get<double>();
    std::printf("catcher: sky-only fraction %.3f -> %.3f, umbra median shadow factor %.3f -> %.3f (extracted -> corrected)\n",
                ex["sky_only_fraction"].get<double>(), co["sky_only_fraction"].get<double>(), s_ex, s_co);
    EXPECT_GT(ex["sky_only_fraction"].get<double>(), 0.7);  // the clipped sun: ~1/1.2 of the light from the sky
    EXPECT_LT(co["sky_only_fraction"].get<double>(), 0.3);  // corrected: ~1/4.9
    EXPECT_LT(s_co, 0.6 * s_ex) << "the corrected render differs from the extracted one where it matters";

    if (!test::find_chromium()) GTEST_SKIP() << "chromium is not installed: the report was checked as text only";
    test::check_in_chromium(out, dir.path());
}

TEST(DemoCli, FitWritesItsReportSectionAlone) {
    test::TempDir dir;
    // A small simulated capture to fit.
    RunResult plan = test::run_cli(dir, "plan --kind uniform --out " + quoted(dir / "plan.csv"));
    ASSERT_EQ(plan.exit_code, 0) << plan.err;
    RunResult cap = test::run_cli(dir, "capture --device sim --plan " + quoted(dir / "plan.csv") + " --out " +
                                           quoted(dir / "session"));
    ASSERT_EQ(cap.exit_code, 0) << cap.err;
    const std::filesystem::path rep = dir / "fit-report";
    RunResult fit = test::run_cli(dir, "fit " + quoted(dir / "session") + " --preset fast --out " + quoted(dir / "t.bkt") +
                                           " --report " + quoted(rep));
    ASSERT_EQ(fit.exit_code, 0) << fit.err;
    const std::string html = test::read_bytes(rep / "index.html");
    EXPECT_NE(html.find("id=\"fit\""), std::string::npos);
    EXPECT_NE(html.find("id=\"held-out-error\""), std::string::npos);
    EXPECT_EQ(html.find("id=\"capture\""), std::string::npos) << "the fit's part alone";
    EXPECT_EQ(html.find("http://"), std::string::npos);
    EXPECT_NE(html.find("<svg"), std::string::npos) << "slices and residuals are plotted";
    EXPECT_TRUE(std::filesystem::is_regular_file(rep / "fit_report.json"));
    // The JSON form is unchanged.
    RunResult js = test::run_cli(dir, "fit " + quoted(dir / "session") + " --preset fast --out " + quoted(dir / "u.bkt") +
                                          " --report " + quoted(dir / "r.json"));
    ASSERT_EQ(js.exit_code, 0) << js.err;
    EXPECT_TRUE(nlohmann::json::parse(test::read_bytes(dir / "r.json")).contains("heldout_log_rmse"));
}

}  // namespace
}  // namespace brdfkit
