// demo_cli_test.cpp — `brdfkit demo --quick` as a user runs it: exit code, the report folder
// (index.html with its sections and images, report.json with the numbers), the report opened in
// headless Chromium (not blank, nothing requested but file://; skipped without chromium), and
// `brdfkit fit --report DIR` writing the fit's part alone from the demo's capture session.
#include "cli_run.h"
#include "report/browser_check.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;

// Every src="..." of the page, percent-decoding only what our writer encodes.
std::vector<std::string> image_sources(const std::string& html) {
    std::vector<std::string> out;
    // No std::regex: GCC 12's <regex> trips -Wmaybe-uninitialized under the sanitizer build.
    const std::string tag = "<img src=\"";
    for (size_t p = html.find(tag); p != std::string::npos; p = html.find(tag, p + 1)) {
        const size_t begin = p + tag.size(), end = html.find('"', begin);
        if (end == std::string::npos) break;
        const std::string s = html.substr(begin, end - begin);
        std::string d;
        for (size_t i = 0; i < s.size(); ++i) {
            if (s[i] == '%' && i + 2 < s.size()) {
                d += char(std::stoi(s.substr(i + 1, 2), nullptr, 16));
                i += 2;
            } else {
                d += s[i];
            }
        }
        out.push_back(d);
    }
    return out;
}

TEST(DemoCli, QuickRunWritesAReportChromiumCanOpen) {
    test::TempDir dir;
    const std::filesystem::path out = dir / "demo";
    RunResult r = test::run_cli(dir, "demo --quick --out " + quoted(out));
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    std::printf("%s", r.out.c_str());
    EXPECT_NE(r.out.find("report: " + std::filesystem::absolute(out / "index.html").string()), std::string::npos) << r.out;

    const std::string html = test::read_bytes(out / "index.html");
    for (const char* id : {"capture", "fit", "hdri-analysis", "renders", "timings", "held-out-error", "residuals"})
        EXPECT_NE(html.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
    EXPECT_EQ(html.find("http://"), std::string::npos);
    EXPECT_EQ(html.find("https://"), std::string::npos);
    // No machine paths: neither the folder holding the checkout and the shared data, nor the
    // output folder, may appear (images are referenced relative to index.html).
    const std::string data_root =
        std::filesystem::weakly_canonical(std::filesystem::path(BRDFKIT_SHARED_DATA_DIR)).parent_path().parent_path().string();
    EXPECT_EQ(html.find(data_root + "/"), std::string::npos) << "machine path " << data_root << " in the report";
    EXPECT_EQ(html.find(out.string()), std::string::npos) << "output path in the report";
    const std::vector<std::string> images = image_sources(html);
    EXPECT_GE(images.size(), 7u) << "2 overlays, 4 renders, 1 difference";
    for (const std::string& img : images) EXPECT_TRUE(std::filesystem::is_regular_file(out / img)) << img;
    EXPECT_GE(std::count(html.begin(), html.end(), '\n'), 100);

    const nlohmann::json j = nlohmann::json::parse(test::read_bytes(out / "report.json"));
    EXPECT_TRUE(j["errors"].empty()) << j["errors"].dump();
    const nlohmann::json& fit = j["fit_summary"];
    const double heldout = fit["heldout_log_rmse_all"].get<double>(), prior = fit["prior_heldout_log_rmse_all"].get<double>();
    std::printf("demo --quick: %.1f s; held-out log-RMSE %.4f (prior %.4f, noise floor %.4f), max dE00 %.2f\n",
                j["timings_s"]["total"].get<double>(), heldout, prior, fit["noise_floor_log_rmse_all"].get<double>(),
                fit["multi_angle_max_delta_e00"].get<double>());
    EXPECT_LT(heldout, prior) << "the table improves on its analytic prior";
    // The generated clear sky carries an exact sun: the analysis must call it fit for sunlight.
    ASSERT_EQ(j["hdri"].size(), 2u);
    EXPECT_TRUE(j["hdri"][1]["fit_for_sunlight"].get<bool>()) << j["hdri"][1].dump();

    const auto chromium = test::find_chromium();
    if (!chromium) GTEST_SKIP() << "chromium is not installed: the report was checked as text only";
    const test::BrowserResult b = test::open_in_chromium(*chromium, out / "index.html", dir.path());
    ASSERT_TRUE(b.ran) << b.problem;
    std::printf("chromium %.1f s: ink %.2f %%, luma stddev %.1f, page requests %zu, browser's own %zu (ignored)\n", b.seconds,
                100 * b.ink_fraction, b.luma_stddev, b.page_requests.size(), b.browser_requests);
    EXPECT_GT(b.ink_fraction, 0.01);
    EXPECT_GT(b.luma_stddev, 10);
    EXPECT_TRUE(b.external_requests.empty()) << b.external_requests.front();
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
