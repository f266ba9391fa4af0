// svg_plot.cpp — SVG text for SvgPlot: range finding, nice ticks, the drawing itself.
#include <brdfkit/report/svg_plot.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <utility>

namespace brdfkit {
namespace {

constexpr int kMarginLeft = 78, kMarginRight = 24, kMarginTop = 46, kMarginBottom = 54;
// Okabe & Ito (2008), "Color Universal Design": distinguishable with the common colour-vision
// deficiencies; black left out (it is the axis colour).
constexpr std::array<const char*, 7> kPalette = {"#0072b2", "#d55e00", "#009e73", "#cc79a7",
                                                 "#e69f00", "#56b4e9", "#f0e442"};

bool valid_color(const std::string& c) {
    if (c.size() != 4 && c.size() != 7) return false;
    if (c[0] != '#') return false;
    return std::all_of(c.begin() + 1, c.end(), [](char ch) {
        return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f') || (ch >= 'A' && ch <= 'F');
    });
}

// Locale-free fixed-point text for SVG coordinates (two decimals are far below a pixel).
std::string coord(double v) {
    char buf[64];
    auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, 2);
    if (r.ec != std::errc()) return "0";
    return std::string(buf, r.ptr);
}

std::string strip_zeros(std::string s) {
    const size_t e = s.find('e');
    std::string mant = e == std::string::npos ? s : s.substr(0, e);
    const std::string exp = e == std::string::npos ? "" : s.substr(e);
    if (mant.find('.') != std::string::npos) {
        while (!mant.empty() && mant.back() == '0') mant.pop_back();
        if (!mant.empty() && mant.back() == '.') mant.pop_back();
    }
    return mant + exp;
}

// The coordinate a scale maps linearly to pixels. Linear: v / 2, which gives the same pixels
// (only ratios of differences are used) and keeps hi − lo finite near ±DBL_MAX.
double axis_t(double v, AxisScale s) { return s == AxisScale::Log10 ? std::log10(v) : 0.5 * v; }

// Heckbert's "nice number": a 1, 2, 5 or 10 × 10^k close to x (rounded or at least x).
double nice_num(double x, bool round) {
    const double e = std::floor(std::log10(x));
    const double f = x / std::pow(10.0, e);
    double nf;
    if (round)
        nf = f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10;
    else
        nf = f <= 1 ? 1 : f <= 2 ? 2 : f <= 5 ? 5 : 10;
    return nf * std::pow(10.0, e);
}

// `s` cut to at most `room` characters (UTF-8 code points, so a name is never cut inside
// one), the last of them "…" when it was cut.
std::string shorten_utf8(const std::string& s, size_t room) {
    size_t points = 0, cut = std::string::npos;
    for (size_t i = 0; i < s.size(); ++i) {
        if ((static_cast<unsigned char>(s[i]) & 0xC0) == 0x80) continue;  // a continuation byte
        if (points + 1 == room) cut = i;
        ++points;
    }
    if (points <= room || cut == std::string::npos) return s;
    return s.substr(0, cut) + "…";
}

// The drawable points of a series under the plot's axes, and what was skipped.
struct Prepared {
    std::vector<std::vector<std::pair<double, double>>> runs;  // Line: unbroken runs; others: one run
    size_t drawn = 0, skipped = 0;
};

bool drawable(double v, AxisScale s) { return std::isfinite(v) && (s == AxisScale::Linear || v > 0); }

Prepared prepare(const PlotSeries& s, AxisScale xs, AxisScale ys) {
    Prepared p;
    p.runs.emplace_back();
    if (s.style == SeriesStyle::Bars) {
        const size_t n = s.x.empty() ? 0 : std::min(s.x.size() - 1, s.y.size());
        p.skipped += (s.y.size() - n) + (s.x.empty() ? 0 : s.x.size() - 1 - n);
        for (size_t i = 0; i < n; ++i) {
            // A bar needs both edges and its count; an empty bin on a log axis is simply absent.
            if (!drawable(s.x[i], xs) || !drawable(s.x[i + 1], xs) || !std::isfinite(s.y[i]) ||
                (ys == AxisScale::Log10 && s.y[i] < 0)) {
                ++p.skipped;
                continue;
            }
            if (ys == AxisScale::Log10 && s.y[i] == 0) continue;
            p.runs.back().push_back({s.x[i], s.y[i]});
            p.runs.back().push_back({s.x[i + 1], s.y[i]});
            ++p.drawn;
        }
        return p;
    }
    const size_t n = std::min(s.x.size(), s.y.size());
    p.skipped += std::max(s.x.size(), s.y.size()) - n;
    for (size_t i = 0; i < n; ++i) {
        if (!drawable(s.x[i], xs) || !drawable(s.y[i], ys)) {
            ++p.skipped;
            if (!p.runs.back().empty() && s.style == SeriesStyle::Line) p.runs.emplace_back();
            continue;
        }
        p.runs.back().push_back({s.x[i], s.y[i]});
        ++p.drawn;
    }
    return p;
}

// Axis range [lo, hi] and its ticks: the data range (or the fixed one), widened to ticks.
struct AxisLayout {
    double lo = 0, hi = 1;
    std::vector<double> ticks;
};

AxisLayout layout_axis(const PlotAxis& a, double data_lo, double data_hi, int target) {
    const bool log = a.scale == AxisScale::Log10;
    auto usable = [&](const std::optional<double>& v) { return v && std::isfinite(*v) && (!log || *v > 0); };
    double lo = usable(a.min) ? *a.min : data_lo;
    double hi = usable(a.max) ? *a.max : data_hi;
    if (hi < lo) std::swap(lo, hi);
    AxisLayout l;
    l.ticks = nice_ticks(lo, hi, target, a.scale);
    if (l.ticks.empty()) return l;
    l.lo = usable(a.min) ? lo : std::min(lo, l.ticks.front());
    l.hi = usable(a.max) ? hi : std::max(hi, l.ticks.back());
    if (l.lo == l.hi) {  // a fixed degenerate range: widen so the mapping stays finite
        l.lo = log ? l.lo / 10 : l.lo - 0.5;
        l.hi = log ? l.hi * 10 : l.hi + 0.5;
    }
    const double tlo = axis_t(l.lo, a.scale), thi = axis_t(l.hi, a.scale), eps = (thi - tlo) * 1e-9;
    std::erase_if(l.ticks, [&](double t) {
        const double u = axis_t(t, a.scale);
        return u < tlo - eps || u > thi + eps;
    });
    return l;
}

// Every series prepared under the axes, with the data range, the point counts and whether any
// series is bars.
struct PlotData {
    std::vector<Prepared> prepared;
    double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
    size_t drawn = 0, skipped = 0;
    bool bars = false;
};

PlotData prepare_series(const std::vector<PlotSeries>& series, AxisScale xs, AxisScale ys, size_t extra_skipped) {
    PlotData d;
    d.skipped = extra_skipped;
    for (const PlotSeries& s : series) {
        d.prepared.push_back(prepare(s, xs, ys));
        d.drawn += d.prepared.back().drawn;
        d.skipped += d.prepared.back().skipped;
        d.bars = d.bars || s.style == SeriesStyle::Bars;
        for (const auto& run : d.prepared.back().runs)
            for (auto [x, y] : run) {
                d.xlo = std::min(d.xlo, x), d.xhi = std::max(d.xhi, x);
                d.ylo = std::min(d.ylo, y), d.yhi = std::max(d.yhi, y);
            }
    }
    // Bars grow from zero on a linear axis, so zero belongs to the range.
    if (d.bars && d.drawn > 0 && ys == AxisScale::Linear) d.ylo = std::min(d.ylo, 0.0);
    return d;
}

// Each series' colour: its own when valid, else the palette's next.
std::vector<std::string> series_colors(const std::vector<PlotSeries>& series) {
    std::vector<std::string> colors;
    size_t palette_index = 0;
    for (const PlotSeries& s : series)
        colors.push_back(valid_color(s.color) ? s.color : kPalette[palette_index++ % kPalette.size()]);
    return colors;
}

// The legend's entries (name, colour) of the named series and its box size.
struct Legend {
    std::vector<std::pair<std::string, std::string>> entries;
    double width = 0, height = 0;
};

Legend legend_of(const std::vector<PlotSeries>& series, const std::vector<std::string>& colors) {
    Legend l;
    for (size_t i = 0; i < series.size(); ++i)
        if (!series[i].name.empty()) l.entries.push_back({series[i].name, colors[i]});
    size_t longest = 0;
    for (const auto& [name, c] : l.entries) longest = std::max(longest, name.size());
    l.width = 30 + 6.5 * double(std::min<size_t>(longest, 60));
    l.height = 8 + 16.0 * double(l.entries.size());
    return l;
}

// Data coordinates → pixels in the plot area [left, left + pw] × [top, top + ph].
struct PlotMapping {
    AxisLayout xa, ya;
    AxisScale xs, ys;
    double pw, ph;
    double txlo, txhi, tylo, tyhi;

    PlotMapping(AxisLayout x, AxisLayout y, AxisScale x_scale, AxisScale y_scale, double plot_w, double plot_h)
        : xa(std::move(x)), ya(std::move(y)), xs(x_scale), ys(y_scale), pw(plot_w), ph(plot_h),
          txlo(axis_t(xa.lo, xs)), txhi(axis_t(xa.hi, xs)), tylo(axis_t(ya.lo, ys)), tyhi(axis_t(ya.hi, ys)) {}

    double px(double x) const { return kMarginLeft + (axis_t(x, xs) - txlo) / (txhi - txlo) * pw; }
    double py(double y) const { return kMarginTop + ph - (axis_t(y, ys) - tylo) / (tyhi - tylo) * ph; }
    bool inside(double x, double y) const {
        const double u = axis_t(x, xs), v = axis_t(y, ys);
        const double ex = (txhi - txlo) * 1e-9, ey = (tyhi - tylo) * 1e-9;
        return u >= txlo - ex && u <= txhi + ex && v >= tylo - ey && v <= tyhi + ey;
    }
};

void append_x_ticks(std::string& o, const PlotMapping& m, const PlotAxis& x) {
    const bool categorical = !x.categories.empty();
    o += "<g class=\"xticks\" text-anchor=\"middle\">\n";
    // Room for a category's name: its share of the width at ~6.5 px per character of 12 px text.
    const size_t name_room = categorical ? std::max<size_t>(4, size_t(m.pw / double(x.categories.size()) / 6.5)) : 0;
    for (size_t ti = 0; ti < m.xa.ticks.size(); ++ti) {
        const double t = m.xa.ticks[ti];
        const std::string xs = coord(m.px(t));
        o += "<line x1=\"" + xs + "\" y1=\"" + coord(kMarginTop) + "\" x2=\"" + xs + "\" y2=\"" + coord(kMarginTop + m.ph) +
             "\" stroke=\"#e4e4e4\"/><line x1=\"" + xs + "\" y1=\"" + coord(kMarginTop + m.ph) + "\" x2=\"" + xs +
             "\" y2=\"" + coord(kMarginTop + m.ph + 5) + "\" stroke=\"#444\"/><text x=\"" + xs + "\" y=\"" +
             coord(kMarginTop + m.ph + 18) + "\">";
        if (categorical) {
            const std::string& name = x.categories[ti];
            o += "<title>" + xml_escape(name) + "</title>" + xml_escape(shorten_utf8(name, name_room)) + "</text>\n";
        } else {
            o += xml_escape(format_number(t, 4)) + "</text>\n";
        }
    }
    o += "</g>\n";
}

void append_y_ticks(std::string& o, const PlotMapping& m) {
    o += "<g class=\"yticks\" text-anchor=\"end\">\n";
    for (double t : m.ya.ticks) {
        const std::string y = coord(m.py(t));
        o += "<line x1=\"" + coord(kMarginLeft) + "\" y1=\"" + y + "\" x2=\"" + coord(kMarginLeft + m.pw) + "\" y2=\"" + y +
             "\" stroke=\"#e4e4e4\"/><line x1=\"" + coord(kMarginLeft - 5) + "\" y1=\"" + y + "\" x2=\"" + coord(kMarginLeft) +
             "\" y2=\"" + y + "\" stroke=\"#444\"/><text x=\"" + coord(kMarginLeft - 8) + "\" y=\"" + coord(m.py(t) + 4) +
             "\">" + xml_escape(format_number(t, 4)) + "</text>\n";
    }
    o += "</g>\n";
}

void append_bars(std::string& o, const PlotMapping& m, const std::vector<std::pair<double, double>>& run) {
    const double base = m.ys == AxisScale::Log10 ? m.ya.lo : std::clamp(0.0, m.ya.lo, m.ya.hi);
    for (size_t i = 0; i + 1 < run.size(); i += 2) {
        const double x0 = m.px(std::clamp(run[i].first, m.xa.lo, m.xa.hi));
        const double x1 = m.px(std::clamp(run[i + 1].first, m.xa.lo, m.xa.hi));
        const double y = m.py(std::clamp(run[i].second, m.ya.lo, m.ya.hi)), y0 = m.py(base);
        o += "<rect x=\"" + coord(std::min(x0, x1)) + "\" y=\"" + coord(std::min(y, y0)) + "\" width=\"" +
             coord(std::abs(x1 - x0)) + "\" height=\"" + coord(std::abs(y0 - y)) +
             "\" fill-opacity=\"0.75\" stroke=\"#ffffff\" stroke-width=\"0.5\"/>\n";
    }
}

void append_line(std::string& o, const PlotMapping& m, const std::vector<std::pair<double, double>>& run) {
    // Points outside a fixed axis range break the line rather than being clamped.
    std::string pts;
    size_t count = 0;
    double last_x = 0, last_y = 0;
    auto flush = [&] {
        if (count >= 2)
            o += "<polyline fill=\"none\" stroke-width=\"1.8\" points=\"" + pts + "\"/>\n";
        else if (count == 1)  // an isolated point of a broken line stays visible
            o += "<circle r=\"2\" cx=\"" + coord(last_x) + "\" cy=\"" + coord(last_y) + "\"/>\n";
        pts.clear();
        count = 0;
    };
    for (auto [x, y] : run) {
        if (!m.inside(x, y)) {
            flush();
            continue;
        }
        last_x = m.px(x), last_y = m.py(y);
        pts += coord(last_x) + "," + coord(last_y) + " ";
        ++count;
    }
    flush();
}

void append_series(std::string& o, const PlotMapping& m, const PlotSeries& s, const Prepared& prepared,
                   const std::string& color) {
    o += "<g class=\"series\" fill=\"" + color + "\" stroke=\"" + color + "\">\n";
    const auto& runs = prepared.runs;
    if (s.style == SeriesStyle::Bars) {
        append_bars(o, m, runs[0]);
    } else if (s.style == SeriesStyle::Line) {
        for (const auto& run : runs) append_line(o, m, run);
    } else if (s.style == SeriesStyle::Dots) {
        for (auto [x, y] : runs[0])
            if (m.inside(x, y))
                o += "<circle r=\"5.5\" cx=\"" + coord(m.px(x)) + "\" cy=\"" + coord(m.py(y)) +
                     "\" stroke=\"#ffffff\" stroke-width=\"1.5\"/>\n";
    } else {
        for (auto [x, y] : runs[0])
            if (m.inside(x, y))
                o += "<circle r=\"2.6\" cx=\"" + coord(m.px(x)) + "\" cy=\"" + coord(m.py(y)) +
                     "\" fill-opacity=\"0.8\" stroke=\"none\"/>\n";
    }
    o += "</g>\n";
}

// Drawn last, over the data unless it is outside (right of the plot area).
void append_legend(std::string& o, const Legend& legend, bool outside, double pw) {
    const double lx = outside ? kMarginLeft + pw + 8 : kMarginLeft + pw - legend.width - 6, ly = kMarginTop + 6;
    o += "<g class=\"legend\"><rect x=\"" + coord(lx) + "\" y=\"" + coord(ly) + "\" width=\"" + coord(legend.width) +
         "\" height=\"" + coord(legend.height) + "\" fill=\"#ffffff\" fill-opacity=\"0.85\" stroke=\"#bbb\"/>\n";
    for (size_t i = 0; i < legend.entries.size(); ++i) {
        const double y = ly + 14 + 16.0 * double(i);
        o += "<rect x=\"" + coord(lx + 6) + "\" y=\"" + coord(y - 8) + "\" width=\"14\" height=\"8\" fill=\"" +
             legend.entries[i].second + "\"/><text x=\"" + coord(lx + 26) + "\" y=\"" + coord(y) + "\">" +
             xml_escape(legend.entries[i].first) + "</text>\n";
    }
    o += "</g>\n";
}

}  // namespace

std::string PlotAxis::title() const {
    if (!categories.empty() && unit.empty()) return label;
    return label + " [" + (unit.empty() ? std::string("–") : unit) + "]";
}

std::string xml_escape(std::string_view s) {
    std::string out;
    out.reserve(s.size());
    for (char c : s) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            case '\'': out += "&#39;"; break;
            default: out += c;
        }
    }
    return out;
}

std::string format_number(double v, int significant) {
    if (std::isnan(v)) return "NaN";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    if (v == 0) return "0";  // also turns -0 into "0"
    significant = std::clamp(significant, 1, 17);
    char buf[128];
    const double a = std::abs(v);
    std::to_chars_result r;
    if (a >= 1e6 || a < 1e-4) {
        r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::scientific, significant - 1);
    } else {
        const int mag = int(std::floor(std::log10(a)));
        const int decimals = std::max(0, significant - 1 - mag);
        r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
    }
    if (r.ec != std::errc()) return "?";
    return strip_zeros(std::string(buf, r.ptr));
}

std::vector<double> nice_ticks(double lo, double hi, int target, AxisScale scale) {
    if (!std::isfinite(lo) || !std::isfinite(hi)) return {};
    if (hi < lo) std::swap(lo, hi);
    std::vector<double> ticks;
    if (scale == AxisScale::Log10) {
        if (lo <= 0) return {};
        // Exponents bounded so 10^e stays a normal double.
        int e0 = std::clamp(int(std::floor(std::log10(lo) + 1e-12)), -300, 300);
        int e1 = std::clamp(int(std::ceil(std::log10(hi) - 1e-12)), -300, 300);
        if (e1 <= e0) e1 = e0 + 1;
        const int span = e1 - e0;
        // 2× and 5× ticks when the data cover less than two decades (else too few labels).
        const bool fine = std::log10(hi) - std::log10(lo) < 2;
        const int step = std::max(1, (span + 9) / 10);  // at most ~10 decade ticks
        for (int e = e0; e <= e1; e += step) {
            const double d = std::pow(10.0, e);
            ticks.push_back(d);
            if (fine && e < e1) {
                ticks.push_back(2 * d);
                ticks.push_back(5 * d);
            }
        }
        if (ticks.back() < hi) ticks.push_back(std::pow(10.0, e0 + ((span + step - 1) / step) * step));
        return ticks;
    }
    target = std::clamp(target, 2, 20);
    if (hi == lo) {
        const double d = lo == 0 ? 1 : std::abs(lo) * 0.1;
        lo -= d;
        hi += d;
    }
    // Halves first so hi - lo cannot overflow near ±DBL_MAX.
    const double range = nice_num(2 * (hi / 2 - lo / 2), false);
    const double step = nice_num(range / (target - 1), true);
    if (!std::isfinite(step) || step <= 0) return {};
    const double k0 = std::floor(lo / step), k1 = std::ceil(hi / step);
    if (!(k1 - k0 < 200)) return {lo, hi};  // cannot happen with a nice step; guards the loop
    for (double k = k0; k <= k1; k += 1) ticks.push_back(k * step == 0 ? 0.0 : k * step);
    return ticks;
}

SvgPlot::SvgPlot(std::string title, PlotAxis x, PlotAxis y)
    : title_(std::move(title)), x_(std::move(x)), y_(std::move(y)) {
    if (!x_.categories.empty()) {  // positions 0 … n − 1 on a linear axis of fixed range
        x_.scale = AxisScale::Linear;
        x_.min.reset();
        x_.max.reset();
    }
}

SvgPlot& SvgPlot::set_size(int width_px, int height_px) {
    width_ = std::clamp(width_px, 160, 4000);
    height_ = std::clamp(height_px, 160, 4000);
    return *this;
}

SvgPlot& SvgPlot::add_series(PlotSeries series) {
    series_.push_back(std::move(series));
    return *this;
}

SvgPlot& SvgPlot::set_legend_outside(bool outside) {
    legend_outside_ = outside;
    return *this;
}

size_t SvgPlot::skipped_points() const {
    size_t n = extra_skipped_;
    for (const PlotSeries& s : series_) n += prepare(s, x_.scale, y_.scale).skipped;
    return n;
}

size_t SvgPlot::drawn_points() const {
    size_t n = 0;
    for (const PlotSeries& s : series_) n += prepare(s, x_.scale, y_.scale).drawn;
    return n;
}

std::string SvgPlot::to_svg(bool standalone) const {
    const PlotData data = prepare_series(series_, x_.scale, y_.scale, extra_skipped_);
    const std::vector<std::string> colors = series_colors(series_);
    const Legend legend = legend_of(series_, colors);
    // Outside, the legend takes its width from the plot area, but never more than half of it.
    const double right = legend_outside_ && !legend.entries.empty()
                             ? std::min(legend.width + 12.0, 0.5 * (width_ - kMarginLeft - kMarginRight)) + kMarginRight
                             : kMarginRight;
    const double pw = width_ - kMarginLeft - right, ph = height_ - kMarginTop - kMarginBottom;
    std::string o = svg_frame(standalone, data.skipped, pw, ph);
    if (data.drawn == 0) {
        o += "<text class=\"nodata\" x=\"" + coord(kMarginLeft + pw / 2) + "\" y=\"" + coord(kMarginTop + ph / 2) +
             "\" text-anchor=\"middle\" font-size=\"16\" fill=\"#888\">no data</text>\n</svg>\n";
        return o;
    }
    AxisLayout xa = x_.categories.empty() ? layout_axis(x_, data.xlo, data.xhi, 7) : AxisLayout{};
    if (!x_.categories.empty()) {
        xa.lo = -0.5;
        xa.hi = double(x_.categories.size()) - 0.5;
        for (size_t i = 0; i < x_.categories.size(); ++i) xa.ticks.push_back(double(i));
    }
    const PlotMapping mapping(std::move(xa), layout_axis(y_, data.ylo, data.yhi, 6), x_.scale, y_.scale, pw, ph);
    append_x_ticks(o, mapping, x_);
    append_y_ticks(o, mapping);
    for (size_t si = 0; si < series_.size(); ++si) append_series(o, mapping, series_[si], data.prepared[si], colors[si]);
    if (!legend.entries.empty()) append_legend(o, legend, legend_outside_, pw);
    o += "</svg>\n";
    return o;
}

// The <svg> element's start, the title, the notes (with the count of points not drawn), the
// plot area's frame and the axis titles: what even a plot without data shows.
std::string SvgPlot::svg_frame(bool standalone, size_t skipped, double pw, double ph) const {
    std::string o;
    o += "<svg";
    if (standalone) o += " xmlns=\"http://www.w3.org/2000/svg\"";
    o += " class=\"plot\" width=\"" + std::to_string(width_) + "\" height=\"" + std::to_string(height_) +
         "\" viewBox=\"0 0 " + std::to_string(width_) + " " + std::to_string(height_) +
         "\" role=\"img\" font-family=\"sans-serif\" font-size=\"12\">\n";
    o += "<title>" + xml_escape(title_) + "</title>\n";
    o += "<rect x=\"0\" y=\"0\" width=\"" + std::to_string(width_) + "\" height=\"" + std::to_string(height_) +
         "\" fill=\"#ffffff\"/>\n";
    o += "<text x=\"" + coord(width_ / 2.0) + "\" y=\"20\" text-anchor=\"middle\" font-size=\"15\" font-weight=\"bold\">" +
         xml_escape(title_) + "</text>\n";
    std::vector<std::string> notes = notes_;
    if (skipped > 0) notes.push_back(std::to_string(skipped) + " point" + (skipped == 1 ? "" : "s") + " not drawn (NaN, Inf" +
                                     (x_.scale == AxisScale::Log10 || y_.scale == AxisScale::Log10 ? ", ≤ 0 on a log axis" : "") +
                                     " or unpaired)");
    for (size_t i = 0; i < notes.size(); ++i)
        o += "<text class=\"note\" x=\"" + coord(width_ - 6.0) + "\" y=\"" + coord(36.0 + 12.0 * double(i)) +
             "\" text-anchor=\"end\" font-size=\"10\" fill=\"#a33\">" + xml_escape(notes[i]) + "</text>\n";
    o += "<rect x=\"" + coord(kMarginLeft) + "\" y=\"" + coord(kMarginTop) + "\" width=\"" + coord(pw) + "\" height=\"" +
         coord(ph) + "\" fill=\"none\" stroke=\"#444\"/>\n";
    // Axis titles (with units) are drawn even without data: an empty plot still says what it is.
    o += "<text class=\"xlabel\" x=\"" + coord(kMarginLeft + pw / 2) + "\" y=\"" + coord(height_ - 12.0) +
         "\" text-anchor=\"middle\">" + xml_escape(x_.title()) + "</text>\n";
    o += "<text class=\"ylabel\" x=\"16\" y=\"" + coord(kMarginTop + ph / 2) + "\" text-anchor=\"middle\" transform=\"rotate(-90 16 " +
         coord(kMarginTop + ph / 2) + ")\">" + xml_escape(y_.title()) + "</text>\n";
    return o;
}

SvgPlot histogram_plot(std::string title, const std::vector<double>& values, int bins, PlotAxis x,
                       std::optional<double> lo, std::optional<double> hi, PlotAxis y) {
    bins = std::clamp(bins, 1, 1000);
    size_t non_finite = 0;
    double dlo = std::numeric_limits<double>::infinity(), dhi = -dlo;
    for (double v : values) {
        if (!std::isfinite(v)) {
            ++non_finite;
            continue;
        }
        dlo = std::min(dlo, v), dhi = std::max(dhi, v);
    }
    double a = lo && std::isfinite(*lo) ? *lo : dlo, b = hi && std::isfinite(*hi) ? *hi : dhi;
    const bool have_range = std::isfinite(a) && std::isfinite(b);
    if (have_range) {
        if (b < a) std::swap(a, b);
        if (a == b) {  // one distinct value: a bin of unit (or 10 %) width around it
            const double d = a == 0 ? 0.5 : std::abs(a) * 0.05;
            a -= d, b += d;
        }
        // The x axis spans exactly the bins unless the caller fixed it.
        if (!x.min) x.min = a;
        if (!x.max) x.max = b;
    }
    SvgPlot plot(std::move(title), std::move(x), std::move(y));
    plot.extra_skipped_ = non_finite;
    if (non_finite > 0)
        plot.notes_.push_back(std::to_string(non_finite) + " non-finite value" + (non_finite == 1 ? "" : "s") + " not binned");
    if (!have_range) return plot;  // no finite value: "no data"
    std::vector<double> edges(size_t(bins) + 1), counts(size_t(bins), 0);
    // Halves throughout so b − a cannot overflow for a range near ±DBL_MAX.
    const double half_width = b / 2 - a / 2;
    for (int i = 0; i <= bins; ++i) {
        const double step = half_width * (double(i) / bins);  // ≤ half the range: each sum stays finite
        edges[size_t(i)] = (a + step) + step;
    }
    edges.back() = b;
    size_t outside = 0;
    for (double v : values) {
        if (!std::isfinite(v)) continue;
        if (v < a || v > b) {
            ++outside;
            continue;
        }
        const int k = std::min(bins - 1, int((v / 2 - a / 2) / half_width * bins));
        counts[size_t(std::max(0, k))] += 1;
    }
    if (outside > 0)
        plot.notes_.push_back(std::to_string(outside) + " value" + (outside == 1 ? "" : "s") + " outside [" + format_number(a) +
                              ", " + format_number(b) + "] not binned");
    plot.add_series({"", std::move(edges), std::move(counts), SeriesStyle::Bars, ""});
    return plot;
}

}  // namespace brdfkit
