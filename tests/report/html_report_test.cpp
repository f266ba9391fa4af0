// html_report_test.cpp — the report page: table of contents and anchors, escaping, no URL, the
// CSP, image path rules and the atomic write.
#include <brdfkit/report/html_report.h>

#include "test_util.h"

#include "report/count_text.h"

#include <gtest/gtest.h>

#include <cmath>

namespace brdfkit {
namespace {

using test::count_text;

HtmlReport sample_report() {
    HtmlReport r("Lab report <draft>");
    r.set_subtitle("brdfkit test & co");
    r.section("Capture");
    r.paragraph("Motor time 330 s; \"quoted\" <b>not bold</b>.");
    r.section("Fit");
    r.section("Slices at σ = 30°", 3);
    SvgPlot p("slice", {"ϑ", "deg"}, {"f", "1/sr", AxisScale::Log10});
    p.add_series({"fitted", {0, 10, 20}, {10, 1, 0.1}, SeriesStyle::Line, ""});
    r.plot(p, "Measured vs fitted");
    r.table({"Held-out error", {"band", "log-RMSE [–]", "samples [count]"},
             {{"r", 0.123456, 47}, {"g", std::nan(""), 47}}});
    r.section("Fit");  // a second section with the same title gets its own anchor
    r.warning("HDRI missing: ../shared/data/hdri/x.hdr");
    r.timings({{"plan", 0.5}, {"capture", 1.5}});
    return r;
}

TEST(HtmlReport, HasTableOfContentsWithUniqueAnchors) {
    const std::string html = sample_report().to_html();
    EXPECT_NE(html.find("<nav class=\"toc\">"), std::string::npos);
    for (const char* a : {"capture", "fit", "slices-at-30", "fit-2"}) {
        EXPECT_NE(html.find(std::string("href=\"#") + a + "\""), std::string::npos) << a;
        EXPECT_NE(html.find(std::string("id=\"") + a + "\""), std::string::npos) << a;
    }
    EXPECT_NE(html.find("<li class=\"l3\"><a href=\"#slices-at-30\">Slices at σ = 30°</a>"), std::string::npos);
    EXPECT_NE(html.find("<h3 id=\"slices-at-30\">"), std::string::npos);
}

TEST(HtmlReport, EscapesAllTextAndFormatsNumbers) {
    const std::string html = sample_report().to_html();
    EXPECT_EQ(html.find("<b>not bold</b>"), std::string::npos);
    EXPECT_NE(html.find("&quot;quoted&quot; &lt;b&gt;not bold&lt;/b&gt;"), std::string::npos);
    EXPECT_NE(html.find("<title>Lab report &lt;draft&gt;</title>"), std::string::npos);
    EXPECT_NE(html.find("brdfkit test &amp; co"), std::string::npos);
    EXPECT_NE(html.find("<td class=\"num\">0.1235</td>"), std::string::npos) << "4 significant digits";
    EXPECT_NE(html.find("<td class=\"num\">47</td>"), std::string::npos) << "integers in full";
    EXPECT_NE(html.find("<td class=\"num\">NaN</td>"), std::string::npos) << "a missing value shows";
    EXPECT_NE(html.find("<th>log-RMSE [–]</th>"), std::string::npos);
    // The timings table: stages, shares, and a sum row.
    EXPECT_NE(html.find("<td>capture</td><td class=\"num\">1.5</td><td class=\"num\">75</td>"), std::string::npos);
    EXPECT_NE(html.find("<tr class=\"total\"><td>sum</td><td class=\"num\">2</td>"), std::string::npos);
    EXPECT_EQ(count_text(html, "<svg"), 1u) << "the plot is inline";
    EXPECT_NE(html.find("<p class=\"warning\">"), std::string::npos);
}

TEST(HtmlReport, NoUrlNoScriptAndAContentSecurityPolicy) {
    const std::string html = sample_report().to_html();
    EXPECT_EQ(html.find("http://"), std::string::npos);
    EXPECT_EQ(html.find("https://"), std::string::npos);
    EXPECT_EQ(html.find("<script"), std::string::npos) << "readable without JavaScript: there is none";
    EXPECT_NE(html.find("<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src 'self' data:; "
                        "style-src 'unsafe-inline'\">"),
              std::string::npos);
    EXPECT_NE(html.find("<style>"), std::string::npos) << "inline CSS";
    EXPECT_EQ(html.find("<link"), std::string::npos) << "no external stylesheet";
}

TEST(HtmlReport, WritesAtomicallyIntoTheFolder) {
    test::TempDir dir;
    const std::filesystem::path out = dir / "report";  // created by write()
    HtmlReport r = sample_report();
    ASSERT_TRUE(r.write(out)) << "first write";
    const std::string first = test::read_bytes(out / "index.html");
    EXPECT_EQ(first, r.to_html());
    r.paragraph("second version");
    ASSERT_TRUE(r.write(out));
    EXPECT_NE(test::read_bytes(out / "index.html").find("second version"), std::string::npos);
    // Only index.html remains: the temporary file was renamed, not left behind.
    size_t files = 0;
    for (const auto& e : std::filesystem::directory_iterator(out)) {
        ++files;
        EXPECT_EQ(e.path().filename(), "index.html");
    }
    EXPECT_EQ(files, 1u);
    // A folder that cannot be created (a file is in the way) is an Io error naming it.
    test::write_bytes(dir / "blocker", "x");
    auto bad = r.write(dir / "blocker" / "sub");
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().message.find("blocker"), std::string::npos) << bad.error().message;
}

TEST(HtmlReport, ImagesAreRelativeFilesBesideTheReport) {
    test::TempDir dir;
    HtmlReport r("images");
    r.section("Renders");
    r.image("render fitted#1.png", "fitted");
    auto missing = r.write(dir.path());
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
    EXPECT_NE(missing.error().message.find("render fitted#1.png"), std::string::npos) << missing.error().message;
    test::write_bytes(dir / "render fitted#1.png", "png bytes");
    ASSERT_TRUE(r.write(dir.path()));
    EXPECT_NE(test::read_bytes(dir / "index.html").find("src=\"render%20fitted%231.png\""), std::string::npos);
    for (const char* bad : {"/etc/passwd", "../outside.png", "http://example.org/a.png", "data:image/png;base64,AAAA"}) {
        HtmlReport b("bad");
        b.image(bad, "bad");
        auto w = b.write(dir.path());
        ASSERT_FALSE(w) << bad;
        EXPECT_EQ(w.error().code, ErrorCode::InvalidArgument) << bad;
    }
}

}  // namespace
}  // namespace brdfkit
