// svg_plot.h — small, dependency-free plots written as SVG text: line and scatter series,
// histograms, linear and logarithmic axes with "nice" ticks, axis labels with units, a title
// and a legend.
//
// Why generated SVG (docs/report.md says it too): it needs no library (nothing to
// install, nothing to break between Debian releases), it is vector (sharp at any zoom, small
// files), its text stays text (a browser's find and a test's string search see tick labels and
// titles), and every browser renders it offline, inline in the HTML report, without JavaScript.
// OpenCV drawing would give raster images with bitmap fonts; the Debian-packaged C++ plotting
// libraries either pull in a GUI toolkit or shell out to gnuplot.
//
// Robustness: points with a NaN or infinite coordinate, and points ≤ 0 on a logarithmic axis,
// are not drawn; they are counted (skipped_points()) and the plot says how many. A plot with no
// drawable point says "no data" instead of drawing empty axes with invented ranges. All text
// is XML-escaped. Output is deterministic (same input, same bytes), so tests can compare it.
#pragma once
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

enum class AxisScale { Linear, Log10 };

/**
 * One plot axis.
 *
 * `label` is the quantity ("aspecular angle ϑ"), `unit` its unit ("deg", "1/sr", "count");
 * the axis title reads "label [unit]", or "label [–]" when `unit` is empty, so a
 * dimensionless axis says so instead of omitting the unit by accident.
 * `min`/`max`, when set, fix the range (on a Log10 axis they must be > 0, else they are
 * ignored); otherwise the range is the data's, widened to nice tick values.
 *
 * `categories`, when not empty, makes the axis categorical (for dot plots comparing a few
 * named things, e.g. one HDRI per category): category i sits at coordinate i, the range is
 * [−0.5, n − 0.5] whatever the data, each tick is labelled with its name (shortened with "…"
 * to the room it has, the full name kept as a tooltip), and `scale`, `min`, `max` are ignored.
 * A series places its points at x = i (or i ± a fraction, to set several side by side).
 * A categorical axis with an empty unit is titled "label" alone: names have no unit.
 */
struct PlotAxis {
    std::string label;
    std::string unit;
    AxisScale scale = AxisScale::Linear;
    std::optional<double> min, max;
    std::vector<std::string> categories;

    // "label [unit]" (see above for categorical axes).
    std::string title() const;
};

enum class SeriesStyle {
    Line,     // a polyline through the points in the given order (broken at skipped points)
    Scatter,  // a marker per point
    Bars,     // histogram bars: x holds bin edges (n + 1), y the n counts
    Dots,     // a large marker per point with a white rim, for dot plots of a few values
              // (overlapping dots of different series stay distinguishable)
};

struct PlotSeries {
    std::string name;  // legend text; an empty name keeps the series out of the legend
    std::vector<double> x, y;
    SeriesStyle style = SeriesStyle::Line;
    // CSS colour ("#0072b2"); empty picks the next colour of a colour-blind-safe palette
    // (Okabe & Ito 2008). Anything but '#' and hex digits is rejected (replaced by the palette
    // colour), so a colour can never inject markup.
    std::string color;
};

/**
 * A 2-D plot. Build it, add series, then to_svg().
 *
 *     SvgPlot p("Held-out residuals", {"log residual", ""}, {"samples", "count"});
 *     p.add_series({"fast", xs, ys, SeriesStyle::Scatter});
 *     std::string svg = p.to_svg();
 */
class SvgPlot {
  public:
    SvgPlot(std::string title, PlotAxis x, PlotAxis y);

    // Pixel size of the drawing (default 640 × 400); clamped to [160, 4000].
    SvgPlot& set_size(int width_px, int height_px);
    // A series whose x and y differ in length is truncated to the shorter (Bars: n + 1 edges
    // for n counts; extra values ignored) and the difference is counted as skipped points.
    SvgPlot& add_series(PlotSeries series);
    // The legend beside the plot area, right of it, instead of inside its top-right corner
    // (where it can hide data, as in a dot plot whose values reach the top). The drawing keeps
    // its size; the plot area narrows by the legend's width.
    SvgPlot& set_legend_outside(bool outside = true);

    // The SVG document. `standalone` adds the XML namespace attribute a separate .svg file
    // needs; SVG inline in HTML5 does not need it, and leaving it out keeps the report free of
    // any "http" string (the report test checks that no URL appears in it).
    std::string to_svg(bool standalone = false) const;

    // Points not drawn (non-finite, ≤ 0 on a log axis, length mismatch), over all series.
    size_t skipped_points() const;
    // Points drawn, over all series (bars count one per bin).
    size_t drawn_points() const;
    const std::string& title() const { return title_; }

  private:
    std::string svg_frame(bool standalone, size_t skipped, double pw, double ph) const;

    std::string title_;
    PlotAxis x_, y_;
    int width_ = 640, height_ = 400;
    std::vector<PlotSeries> series_;
    std::vector<std::string> notes_;  // small red lines under the title (histogram_plot's counts)
    size_t extra_skipped_ = 0;  // values a builder (histogram_plot) dropped before the series
    bool legend_outside_ = false;

    friend SvgPlot histogram_plot(std::string, const std::vector<double>&, int, PlotAxis, std::optional<double>,
                                  std::optional<double>, PlotAxis);
};

/**
 * A histogram of `values` in `bins` equal bins (clamped to [1, 1000]) over [lo, hi] — by
 * default the finite values' range. Non-finite values are skipped and counted (the plot says
 * how many); finite values outside a given range are counted as out of range, not clamped
 * into the edge bins (which would hide outliers as a spike). The y axis is "samples [count]"
 * unless `y` says otherwise.
 */
SvgPlot histogram_plot(std::string title, const std::vector<double>& values, int bins, PlotAxis x,
                       std::optional<double> lo = std::nullopt, std::optional<double> hi = std::nullopt,
                       PlotAxis y = {"samples", "count"});

// Tick values for [lo, hi]: linear — about `target` ticks at 1, 2 or 5 × 10^k steps,
// covering the range (first ≤ lo, last ≥ hi); Log10 (lo, hi > 0) — the powers of ten in and
// around the range, with 2× and 5× ticks added when the range spans less than two decades.
// A degenerate range (lo == hi) is widened around the value. Non-finite input gives {}.
std::vector<double> nice_ticks(double lo, double hi, int target, AxisScale scale);

// `s` with & < > " ' replaced by entities: safe in XML/HTML text and in quoted attributes.
std::string xml_escape(std::string_view s);

// `v` with `significant` digits (clamped to [1, 17]), without trailing zeros, in exponent form
// only when it is very large or small (|v| ≥ 1e6 or < 1e-4): 0.25, 1200, 3.1e-05. NaN → "NaN",
// ±Inf → "inf"/"-inf". Locale-independent.
std::string format_number(double v, int significant = 4);

}  // namespace brdfkit
