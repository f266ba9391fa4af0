// report_checks.h — what every test of an HTML report written by the CLI checks (the demo's and
// each command's `--report DIR`): the images it shows, and that it is offline and portable —
// no http:// or https:// anywhere, no machine path (neither the folder holding the checkout and
// the shared data, nor the report folder itself: images are referenced relative to index.html)
// — and, where Chromium is installed, that the page renders and requests nothing external.
#pragma once
#include "report/browser_check.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace brdfkit::test {

// Every src="..." of the page, percent-decoding only what our writer encodes.
inline std::vector<std::string> image_sources(const std::string& html) {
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

// Reads DIR/index.html and checks it as the header says; every image it shows must be a file
// in DIR. Returns the page for further checks ("" when it is missing, with a failure).
inline std::string read_offline_report(const std::filesystem::path& dir) {
    const std::filesystem::path index = dir / "index.html";
    EXPECT_TRUE(std::filesystem::is_regular_file(index)) << index;
    if (!std::filesystem::is_regular_file(index)) return "";
    const std::string html = read_bytes(index);
    EXPECT_EQ(html.find("http://"), std::string::npos) << index;
    EXPECT_EQ(html.find("https://"), std::string::npos) << index;
    const std::string data_root =
        std::filesystem::weakly_canonical(std::filesystem::path(BRDFKIT_SHARED_DATA_DIR)).parent_path().parent_path().string();
    EXPECT_EQ(html.find(data_root + "/"), std::string::npos) << "machine path " << data_root << " in " << index;
    EXPECT_EQ(html.find(dir.string()), std::string::npos) << "the report folder's own path in " << index;
    EXPECT_EQ(html.find(std::filesystem::weakly_canonical(dir).string()), std::string::npos) << index;
    for (const std::string& img : image_sources(html))
        EXPECT_TRUE(std::filesystem::is_regular_file(dir / img)) << img << " shown by " << index;
    return html;
}

// Opens DIR/index.html in headless Chromium (report/browser_check.h) with its profile, screenshot
// and net log in `work`: the page must not be blank and must request nothing but file:// and
// data:. The caller skips the test first where find_chromium() finds none.
inline void check_in_chromium(const std::filesystem::path& dir, const std::filesystem::path& work) {
    const auto chromium = find_chromium();
    ASSERT_TRUE(chromium.has_value());
    const BrowserResult b = open_in_chromium(*chromium, dir / "index.html", work);
    ASSERT_TRUE(b.ran) << b.problem;
    std::printf("chromium %.1f s: ink %.2f %%, luma stddev %.1f, page requests %zu, browser's own %zu (ignored)\n", b.seconds,
                100 * b.ink_fraction, b.luma_stddev, b.page_requests.size(), b.browser_requests);
    EXPECT_GT(b.ink_fraction, 0.01);
    EXPECT_GT(b.luma_stddev, 10);
    EXPECT_TRUE(b.external_requests.empty()) << b.external_requests.front();
}

}  // namespace brdfkit::test
