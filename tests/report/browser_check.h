// browser_check.h — opens an HTML file in headless Chromium, takes a screenshot and a net log,
// and says whether the page rendered (not blank) and whether it requested anything but file://.
// Shared by tests/report/report_browser_test.cpp and the demo's CLI test; header-only, needs
// OpenCV (imgcodecs) and nlohmann_json linked into the test executable.
//
// Which requests are the page's: Chromium itself talks to Google (component updater, account
// list, spell-check dictionary) even with --disable-background-networking; those requests are
// the browser's, not the report's. In the net log every URL_REQUEST_START_JOB carries the
// request's network isolation key, whose first token is the top-level frame's site: "file://"
// for anything the report page caused, "null" or a Google site for the browser's own traffic.
// So a page request is a URL_REQUEST_START_JOB whose isolation key starts with "file://" (or
// whose initiator is a file origin), and the check fails if any of those has a URL that is not
// file:// or data:. report_browser_test proves the attribution on a page that does request
// http://127.0.0.1:1/ (it must be caught).
#pragma once
#include "test_util.h"

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace brdfkit::test {

// The chromium executable on PATH (Debian: chromium; elsewhere chromium-browser), if any.
inline std::optional<std::filesystem::path> find_chromium() {
    const char* path = std::getenv("PATH");
    if (!path) return std::nullopt;
    std::stringstream ss(path);
    std::string dir;
    while (std::getline(ss, dir, ':'))
        for (const char* name : {"chromium", "chromium-browser"}) {
            const std::filesystem::path p = std::filesystem::path(dir) / name;
            if (!dir.empty() && ::access(p.c_str(), X_OK) == 0) return p;
        }
    return std::nullopt;
}

struct BrowserResult {
    bool ran = false;           // chromium exited 0 within the timeout and wrote a screenshot
    std::string problem;        // why not, when !ran
    double seconds = 0;         // wall-clock time of the chromium run
    int width = 0, height = 0;  // screenshot size [px]
    double ink_fraction = 0;    // share of pixels that differ from the background colour
    double luma_stddev = 0;     // standard deviation of the luma [0, 255]
    std::vector<std::string> page_requests;     // URLs the page requested (network stack)
    std::vector<std::string> external_requests; // of those, not file:// or data:
    size_t browser_requests = 0;                // Chromium's own background requests (ignored)
};

namespace detail {

// Walks the net log's events; see the header comment for the attribution rule.
inline void read_netlog(const std::filesystem::path& file, BrowserResult& r) {
    std::string text = read_bytes(file);
    nlohmann::json log = nlohmann::json::parse(text, nullptr, false);
    if (log.is_discarded()) {
        // A log cut short (browser killed) lacks its closing "]}"; close it and try again.
        while (!text.empty() && (text.back() == '\n' || text.back() == ',' || text.back() == ' ')) text.pop_back();
        log = nlohmann::json::parse(text + "]}", nullptr, false);
    }
    if (log.is_discarded() || !log.contains("constants") || !log.contains("events")) {
        r.problem = file.string() + ": the net log is not valid JSON";
        return;
    }
    int start_job = -1;
    for (const auto& [name, id] : log["constants"]["logEventTypes"].items())
        if (name == "URL_REQUEST_START_JOB") start_job = id.get<int>();
    if (start_job < 0) {
        r.problem = file.string() + ": the net log names no URL_REQUEST_START_JOB event type";
        return;
    }
    for (const auto& e : log["events"]) {
        if (!e.contains("type") || e["type"] != start_job || !e.contains("params")) continue;
        const auto& p = e["params"];
        const std::string url = p.value("url", "");
        const std::string nik = p.value("network_isolation_key", "");
        const std::string initiator = p.value("initiator", "");
        const bool from_page = nik.rfind("file://", 0) == 0 || initiator.rfind("file://", 0) == 0;
        if (!from_page) {
            ++r.browser_requests;
            continue;
        }
        r.page_requests.push_back(url);
        if (url.rfind("file://", 0) != 0 && url.rfind("data:", 0) != 0) r.external_requests.push_back(url);
    }
}

inline void measure_screenshot(const std::filesystem::path& png, BrowserResult& r) {
    const cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
    if (img.empty()) {
        r.problem = png.string() + ": the screenshot cannot be decoded as PNG";
        return;
    }
    r.width = img.cols;
    r.height = img.rows;
    // Background = the top-left pixel (the page margin). Ink = any channel off by more than 16
    // of 255, which ignores anti-aliasing noise in a blank page but sees text and plot lines.
    const cv::Vec3b bg = img.at<cv::Vec3b>(0, 0);
    size_t ink = 0;
    double sum = 0, sum2 = 0;
    for (int y = 0; y < img.rows; ++y)
        for (int x = 0; x < img.cols; ++x) {
            const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
            if (std::abs(p[0] - bg[0]) > 16 || std::abs(p[1] - bg[1]) > 16 || std::abs(p[2] - bg[2]) > 16) ++ink;
            const double l = 0.114 * p[0] + 0.587 * p[1] + 0.299 * p[2];
            sum += l;
            sum2 += l * l;
        }
    const double n = double(img.total());
    r.ink_fraction = double(ink) / n;
    r.luma_stddev = std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n)));
}

}  // namespace detail

/**
 * Runs `chromium --headless ... --screenshot --log-net-log file://HTML` with a fresh profile in
 * `work`, killed after `timeout_s` seconds (coreutils timeout: TERM, then KILL 5 s later) so a
 * hung browser fails the test instead of hanging CI. Fills BrowserResult; `ran` false with
 * `problem` set when the browser failed, timed out or wrote nothing.
 */
inline BrowserResult open_in_chromium(const std::filesystem::path& chromium, const std::filesystem::path& html,
                                      const std::filesystem::path& work, int timeout_s = 60) {
    BrowserResult r;
    const std::filesystem::path profile = work / "chromium-profile", shot = work / "screenshot.png",
                                netlog = work / "netlog.json", log = work / "chromium.log";
    std::filesystem::create_directories(profile);
    const std::string url = "file://" + std::filesystem::absolute(html).string();
    const std::string cmd = "timeout -k 5 " + std::to_string(timeout_s) + " '" + chromium.string() +
                            "' --headless --no-sandbox --disable-gpu --disable-background-networking"
                            " --user-data-dir='" + profile.string() + "' --screenshot='" + shot.string() +
                            "' --window-size=1280,2000 --log-net-log='" + netlog.string() + "' '" + url + "' >'" +
                            log.string() + "' 2>&1";
    const auto t0 = std::chrono::steady_clock::now();
    const int status = std::system(cmd.c_str());
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (code == 124 || code == 137) {
        r.problem = "chromium did not finish within " + std::to_string(timeout_s) + " s (killed)";
        return r;
    }
    if (code != 0) {
        r.problem = "chromium exited with code " + std::to_string(code) + ": " + read_bytes(log).substr(0, 2000);
        return r;
    }
    if (!std::filesystem::exists(shot)) {
        r.problem = "chromium wrote no screenshot: " + read_bytes(log).substr(0, 2000);
        return r;
    }
    detail::measure_screenshot(shot, r);
    if (!r.problem.empty()) return r;
    if (!std::filesystem::exists(netlog)) {
        r.problem = "chromium wrote no net log";
        return r;
    }
    detail::read_netlog(netlog, r);
    r.ran = r.problem.empty();
    return r;
}

}  // namespace brdfkit::test
