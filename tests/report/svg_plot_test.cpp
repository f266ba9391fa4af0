// svg_plot_test.cpp — the plot's structure: ticks (linear and log), units in the axis titles,
// escaping, skipped non-finite points, "no data", histograms.
#include <brdfkit/report/svg_plot.h>

#include "report/count_text.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace brdfkit {
namespace {

using test::count_text;

// The tick label texts of one axis group (class xticks / yticks), in order.
std::vector<std::string> tick_labels(const std::string& svg, const std::string& group) {
    const size_t a = svg.find("<g class=\"" + group + "\"");
    const size_t b = svg.find("</g>", a);
    std::vector<std::string> out;
    if (a == std::string::npos) return out;
    const std::string part = svg.substr(a, b - a);
    // No std::regex: GCC 12's <regex> trips -Wmaybe-uninitialized under the sanitizer build.
    for (size_t p = part.find("<text"); p != std::string::npos; p = part.find("<text", p + 1)) {
        const size_t open = part.find('>', p), close = part.find("</text>", p);
        if (open == std::string::npos || close == std::string::npos) break;
        out.push_back(part.substr(open + 1, close - open - 1));
    }
    return out;
}

TEST(NiceTicks, LinearStepsAreOneTwoFiveAndCoverTheRange) {
    for (auto [lo, hi] : {std::pair{0.0, 1.0}, {-3.7, 12.2}, {0.013, 0.0171}, {1e5, 3.3e7}, {-1e-9, 1e-9}}) {
        const std::vector<double> t = nice_ticks(lo, hi, 6, AxisScale::Linear);
        ASSERT_GE(t.size(), 3u) << lo << " " << hi;
        const double step = t[1] - t[0];
        EXPECT_LE(t.front(), lo + 1e-9 * step);  // k·step carries the rounding of a product
        EXPECT_GE(t.back(), hi - 1e-9 * step);
        EXPECT_LE(t.size(), 13u);
        double m = step / std::pow(10.0, std::floor(std::log10(step)));
        if (m > 9.5) m /= 10;  // 0.000999… is 1e-3
        EXPECT_TRUE(std::abs(m - 1) < 1e-6 || std::abs(m - 2) < 1e-6 || std::abs(m - 5) < 1e-6) << "step " << step;
    }
    // A degenerate range is widened, not divided by zero.
    const std::vector<double> d = nice_ticks(5, 5, 6, AxisScale::Linear);
    ASSERT_GE(d.size(), 2u);
    EXPECT_LT(d.front(), 5);
    EXPECT_GT(d.back(), 5);
    // Extremes: near DBL_MAX nothing overflows; non-finite input gives nothing.
    const double big = std::numeric_limits<double>::max();
    for (double v : nice_ticks(-big, big, 6, AxisScale::Linear)) EXPECT_TRUE(std::isfinite(v));
    EXPECT_TRUE(nice_ticks(0, std::numeric_limits<double>::infinity(), 6, AxisScale::Linear).empty());
    EXPECT_TRUE(nice_ticks(std::nan(""), 1, 6, AxisScale::Linear).empty());
}

TEST(NiceTicks, LogTicksAreDecades) {
    const std::vector<double> t = nice_ticks(3e-4, 20, 6, AxisScale::Log10);
    const std::vector<double> want = {1e-4, 1e-3, 1e-2, 1e-1, 1, 10, 100};
    ASSERT_EQ(t.size(), want.size());
    for (size_t i = 0; i < t.size(); ++i) EXPECT_NEAR(t[i] / want[i], 1, 1e-12);
    // Less than two decades: 1, 2, 5 per decade.
    const std::vector<double> s = nice_ticks(1.5, 40, 6, AxisScale::Log10);
    const std::vector<double> want_s = {1, 2, 5, 10, 20, 50, 100};
    ASSERT_EQ(s.size(), want_s.size());
    for (size_t i = 0; i < s.size(); ++i) EXPECT_NEAR(s[i] / want_s[i], 1, 1e-12);
    // Dozens of decades: at most ~11 ticks, still powers of ten.
    const std::vector<double> w = nice_ticks(1e-200, 1e200, 6, AxisScale::Log10);
    EXPECT_LE(w.size(), 12u);
    EXPECT_TRUE(nice_ticks(0, 10, 6, AxisScale::Log10).empty()) << "log axis with a bound <= 0";
}

TEST(FormatNumber, CompactAndLocaleFree) {
    EXPECT_EQ(format_number(0.25), "0.25");
    EXPECT_EQ(format_number(1200), "1200");
    EXPECT_EQ(format_number(3.14159, 3), "3.14");
    EXPECT_EQ(format_number(3.1e-5, 2), "3.1e-05");
    EXPECT_EQ(format_number(2.5e7, 3), "2.5e+07");
    EXPECT_EQ(format_number(-0.0), "0");
    EXPECT_EQ(format_number(9.9996, 4), "10");
    EXPECT_EQ(format_number(std::nan("")), "NaN");
    EXPECT_EQ(format_number(-std::numeric_limits<double>::infinity()), "-inf");
}

TEST(SvgPlot, LogAxisHasDecadeTicksAndUnitsInLabels) {
    SvgPlot p("BRDF slice", {"aspecular angle ϑ", "deg"}, {"f", "1/sr", AxisScale::Log10});
    std::vector<double> x, y;
    for (int i = 0; i <= 90; ++i) {
        x.push_back(i);
        y.push_back(50 * std::exp(-i / 6.0) + 0.02);  // 50 down to 0.02 1/sr: four decades
    }
    p.add_series({"measured", x, y, SeriesStyle::Scatter, ""});
    p.add_series({"fitted", x, y, SeriesStyle::Line, ""});
    const std::string svg = p.to_svg();
    EXPECT_NE(svg.find("aspecular angle ϑ [deg]"), std::string::npos);
    EXPECT_NE(svg.find("f [1/sr]"), std::string::npos);
    const std::vector<std::string> yt = tick_labels(svg, "yticks");
    EXPECT_EQ(yt, (std::vector<std::string>{"0.01", "0.1", "1", "10", "100"}));
    const std::vector<std::string> xt = tick_labels(svg, "xticks");
    ASSERT_FALSE(xt.empty());
    EXPECT_EQ(xt.front(), "0");
    EXPECT_EQ(xt.back(), "100");  // 90 widened to the next nice tick
    EXPECT_EQ(count_text(svg, "<circle"), 91u);
    EXPECT_EQ(count_text(svg, "<polyline"), 1u);
    EXPECT_NE(svg.find(">measured<"), std::string::npos) << "legend";
    EXPECT_EQ(svg.find("http"), std::string::npos) << "inline SVG carries no namespace URL";
    EXPECT_NE(p.to_svg(true).find("xmlns="), std::string::npos) << "a standalone file needs the namespace";
}

TEST(SvgPlot, NonFinitePointsAreSkippedAndCounted) {
    const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
    SvgPlot p("t", {"x", "m"}, {"y", "s", AxisScale::Log10});
    p.add_series({"a", {1, 2, 3, 4, 5, 6, 7}, {1, nan, 3, inf, 0, -1, 7}, SeriesStyle::Line, ""});
    EXPECT_EQ(p.skipped_points(), 4u) << "NaN, Inf, 0 and -1 on a log axis";
    EXPECT_EQ(p.drawn_points(), 3u);
    const std::string svg = p.to_svg();
    EXPECT_NE(svg.find("4 points not drawn"), std::string::npos);
    // The line is broken at every skipped point: three isolated points, no polyline across gaps.
    EXPECT_EQ(count_text(svg, "<polyline"), 0u);
    EXPECT_EQ(count_text(svg, "<circle"), 3u);
    EXPECT_EQ(svg.find("nan"), std::string::npos);
    EXPECT_EQ(svg.find("NaN\""), std::string::npos) << "no NaN coordinate reaches the SVG";
    // Unequal lengths: the extra values are counted, not read past the end.
    SvgPlot q("t", {"x", "m"}, {"y", "s"});
    q.add_series({"", {1, 2, 3}, {1, 2}, SeriesStyle::Scatter, ""});
    EXPECT_EQ(q.skipped_points(), 1u);
    EXPECT_EQ(q.drawn_points(), 2u);
}

TEST(SvgPlot, EmptyPlotSaysNoData) {
    SvgPlot p("Nothing measured", {"σ", "deg"}, {"count", ""});
    EXPECT_NE(p.to_svg().find("no data"), std::string::npos);
    p.add_series({"all NaN", {std::nan("")}, {1}, SeriesStyle::Scatter, ""});
    const std::string svg = p.to_svg();
    EXPECT_NE(svg.find("no data"), std::string::npos);
    EXPECT_NE(svg.find("count [–]"), std::string::npos) << "a dimensionless axis says so";
    EXPECT_NE(svg.find("1 point not drawn"), std::string::npos);
}

TEST(SvgPlot, TextIsEscaped) {
    SvgPlot p("<script>alert('x')</script> & co", {"a<b", "\"q\""}, {"y", "s"});
    p.add_series({"</text><rect/>", {0, 1}, {0, 1}, SeriesStyle::Line, "\"><script>"});
    const std::string svg = p.to_svg();
    EXPECT_EQ(svg.find("<script>"), std::string::npos);
    EXPECT_EQ(svg.find("</text><rect/>"), std::string::npos);
    EXPECT_NE(svg.find("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt; &amp; co"), std::string::npos);
    EXPECT_NE(svg.find("a&lt;b [&quot;q&quot;]"), std::string::npos);
    EXPECT_NE(svg.find("#0072b2"), std::string::npos) << "an invalid colour falls back to the palette";
}

TEST(SvgPlot, FixedRangeBreaksLinesOutsideIt) {
    SvgPlot p("t", {"x", "m", AxisScale::Linear, 0.0, 10.0}, {"y", "s"});
    p.add_series({"", {-5, 1, 2, 3, 20, 4, 5}, {1, 1, 2, 3, 4, 4, 5}, SeriesStyle::Line, ""});
    const std::string svg = p.to_svg();
    EXPECT_EQ(count_text(svg, "<polyline"), 2u) << "1-2-3 and 4-5, the points at x=-5 and x=20 are outside";
    const std::vector<std::string> xt = tick_labels(svg, "xticks");
    ASSERT_FALSE(xt.empty());
    EXPECT_EQ(xt.front(), "0");
    EXPECT_EQ(xt.back(), "10");
}

TEST(Histogram, CountsBinsAndReportsWhatItLeftOut) {
    std::vector<double> v;
    for (int i = 0; i < 100; ++i) v.push_back(i * 0.1);  // 0 … 9.9
    v.push_back(std::nan(""));
    v.push_back(std::numeric_limits<double>::infinity());
    v.push_back(50);  // outside the fixed range
    SvgPlot h = histogram_plot("residuals", v, 10, {"residual", "1/sr"}, 0.0, 10.0);
    EXPECT_EQ(h.drawn_points(), 10u);
    EXPECT_EQ(h.skipped_points(), 2u);
    const std::string svg = h.to_svg();
    EXPECT_NE(svg.find("2 non-finite values not binned"), std::string::npos);
    EXPECT_NE(svg.find("1 value outside [0, 10] not binned"), std::string::npos);
    EXPECT_NE(svg.find("samples [count]"), std::string::npos);
    EXPECT_EQ(count_text(svg, "fill-opacity=\"0.75\""), 10u) << "ten bars";
    // Ten values per bin: the y axis reaches 10.
    const std::vector<std::string> yt = tick_labels(svg, "yticks");
    ASSERT_FALSE(yt.empty());
    EXPECT_EQ(yt.front(), "0");
    EXPECT_EQ(yt.back(), "10");
    // All identical values: one finite bin, no division by zero.
    EXPECT_EQ(histogram_plot("same", {2, 2, 2}, 5, {"x", "m"}).drawn_points(), 5u);
    EXPECT_NE(histogram_plot("none", {}, 5, {"x", "m"}).to_svg().find("no data"), std::string::npos);
    // The whole double range: no overflow to Inf or NaN edges.
    const double big = std::numeric_limits<double>::max();
    const SvgPlot huge = histogram_plot("huge", {-big, 0, big}, 4, {"x", "m"});
    EXPECT_EQ(huge.drawn_points(), 4u);
    const std::string hs = huge.to_svg();
    EXPECT_EQ(hs.find("nan"), std::string::npos);
    EXPECT_EQ(hs.find("\"inf"), std::string::npos) << "no infinite coordinate";
}

TEST(SvgPlot, CategoricalAxisNamesEachPositionAndDotsHaveARim) {
    const std::string long_name = "CIE clear sky (type 12, generated, sun clipped) — σ ϑ φ";
    // min/max and the log scale are ignored on a categorical axis.
    SvgPlot p("per map", {"map", "", AxisScale::Log10, 5.0, 9.0, {"alpha <1>", long_name, "c"}},
              {"ratio", "", AxisScale::Log10});
    p.set_size(320, 240);  // 218 px of plot area, ~73 px (11 characters) per category
    p.add_series({"found", {0, 1, 2, 3}, {0.2, 2, 4, 8}, SeriesStyle::Dots, ""});
    const std::string svg = p.to_svg();
    EXPECT_EQ(svg.find(">map [–]<"), std::string::npos) << "a categorical axis without a unit is titled by its label alone";
    EXPECT_NE(svg.find(">map<"), std::string::npos);
    const std::vector<std::string> xt = tick_labels(svg, "xticks");
    ASSERT_EQ(xt.size(), 3u);
    EXPECT_EQ(xt[0], "<title>alpha &lt;1&gt;</title>alpha &lt;1&gt;") << "escaped, short enough to stay whole";
    // The long name: cut to the room (whole UTF-8 characters) with "…", the full name as a tooltip.
    EXPECT_EQ(xt[1].rfind("<title>" + xml_escape(long_name) + "</title>", 0), 0u) << xt[1];
    const std::string shown = xt[1].substr(xt[1].find("</title>") + 8);
    EXPECT_LT(shown.size(), long_name.size());
    EXPECT_EQ(shown.substr(shown.size() - std::string("…").size()), "…");
    EXPECT_EQ(long_name.rfind(shown.substr(0, shown.size() - std::string("…").size()), 0), 0u) << shown;
    EXPECT_EQ(xt[2], "<title>c</title>c");
    // x = 3 lies outside [−0.5, 2.5]: not drawn (it is no category). The others are big dots.
    EXPECT_EQ(count_text(svg, "<circle r=\"5.5\""), 3u);
    EXPECT_EQ(count_text(svg, "stroke=\"#ffffff\" stroke-width=\"1.5\""), 3u);
    // Dot x positions: categories evenly spaced, the first half a step in from the left edge.
    auto cx = [&](size_t k) {
        size_t at = 0;
        for (size_t i = 0; i <= k; ++i) at = svg.find("<circle r=\"5.5\" cx=\"", at + 1);
        return std::stod(svg.substr(at + std::string("<circle r=\"5.5\" cx=\"").size()));
    };
    const double step = cx(1) - cx(0);
    EXPECT_NEAR(cx(2) - cx(1), step, 0.02);
    EXPECT_NEAR(cx(0) - 78, step / 2, 0.02) << "kMarginLeft 78";
}

TEST(SvgPlot, ShortensOnlyWhatDoesNotFit) {
    SvgPlot p("t", {"thing", "", AxisScale::Linear, {}, {}, {"ab"}}, {"y", "m"});
    p.add_series({"", {0}, {1}, SeriesStyle::Dots, ""});
    EXPECT_EQ(tick_labels(p.to_svg(), "xticks"), std::vector<std::string>{"<title>ab</title>ab"});
    // No data at all still says so, with the categorical title.
    SvgPlot e("t", {"thing", "", AxisScale::Linear, {}, {}, {"a", "b"}}, {"y", "m", AxisScale::Log10});
    e.add_series({"", {0, 1}, {0, -1}, SeriesStyle::Dots, ""});
    const std::string svg = e.to_svg();
    EXPECT_NE(svg.find("no data"), std::string::npos);
    EXPECT_NE(svg.find(">thing<"), std::string::npos);
}

TEST(SvgPlot, LegendOutsideLeavesThePlotAreaToTheData) {
    auto frame_right = [](const std::string& svg) {  // the plot area's frame: the rect with stroke #444
        const size_t r = svg.rfind("<rect", svg.find("fill=\"none\" stroke=\"#444\""));
        const double x = std::stod(svg.substr(svg.find("x=\"", r) + 3));
        const double w = std::stod(svg.substr(svg.find("width=\"", r) + 7));
        return x + w;
    };
    auto legend_x = [](const std::string& svg) {
        const size_t g = svg.find("<g class=\"legend\"><rect x=\"");
        return std::stod(svg.substr(g + std::string("<g class=\"legend\"><rect x=\"").size()));
    };
    SvgPlot p("t", {"x", "m"}, {"y", "s"});
    p.set_size(600, 300);
    p.add_series({"a series", {0, 1}, {0, 1}, SeriesStyle::Dots, ""});
    const std::string inside = p.to_svg();
    EXPECT_LT(legend_x(inside), frame_right(inside)) << "default: in the top-right corner of the plot area";
    EXPECT_NEAR(frame_right(inside), 600 - 24, 0.01);
    const std::string outside = p.set_legend_outside().to_svg();
    EXPECT_GT(legend_x(outside), frame_right(outside)) << "beside the plot area";
    EXPECT_LT(frame_right(outside), 600 - 24 - 60) << "the area narrowed by the legend's width";
    EXPECT_NE(outside.find(">a series<"), std::string::npos);
}

}  // namespace
}  // namespace brdfkit
