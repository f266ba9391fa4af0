// plot.h — the drawing pieces the benches' PNG plots share (fit_bench's Pareto and hue plots,
// fit_cv_bench's cross-validation plot): log-log axes with their grid and tick labels, text,
// markers, solid, dashed and dotted lines, legend entries and the PNG file. Header-only, as
// bench/cross_validation.h, because bench/ is not a library. Drawn with OpenCV, which the render
// module already needs, so a bench that plots needs nothing else.
#pragma once
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

namespace brdfkit::bench::plot {

inline const cv::Scalar kBlack(0, 0, 0), kWhite(255, 255, 255);
inline constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

// Anti-aliased text, thickness 1: every caption of the plots.
inline void text(cv::Mat& img, const std::string& s, cv::Point at, double scale, cv::Scalar colour = kBlack) {
    cv::putText(img, s, at, kFont, scale, colour, 1, cv::LINE_AA);
}

// Text read bottom to top (a y-axis label): drawn into a `length` × `height` strip with its
// baseline at `baseline`, turned a quarter left and pasted with its top-left corner at `at`.
inline void vertical_text(cv::Mat& img, const std::string& s, cv::Point at, int length, int height, int baseline,
                          double scale) {
    cv::Mat label(height, length, CV_8UC3, kWhite);
    text(label, s, {5, baseline}, scale);
    cv::rotate(label, label, cv::ROTATE_90_COUNTERCLOCKWISE);
    label.copyTo(img(cv::Rect(at.x, at.y, label.cols, label.rows)));
}

// The whole decades [lo, hi] that hold the values lo..hi; the 1 % margin keeps a value just
// below a decade from sitting on the frame.
inline std::pair<double, double> decades(double lo, double hi) {
    return {std::floor(std::log10(lo)), std::ceil(std::log10(hi * 1.01))};
}

// Log-log axes: the plot area in pixels and its range in decades on each axis.
struct LogAxes {
    cv::Rect area;
    double lx0 = 0, lx1 = 1, ly0 = 0, ly1 = 1;

    int px(double x) const { return area.x + int((std::log10(x) - lx0) / std::max(lx1 - lx0, 1.0) * area.width); }
    int py(double y) const {
        return area.y + area.height - int((std::log10(y) - ly0) / std::max(ly1 - ly0, 1.0) * area.height);
    }
    cv::Point at(double x, double y) const { return {px(x), py(y)}; }
    bool holds_y(double y) const { return std::log10(y) > ly0 && std::log10(y) < ly1; }
};

// Grid lines at 1..9 × every decade (the decades darker) with the values of the mantissas
// listed in x_labelled and y_labelled written beside the axes.
inline void draw_log_grid(cv::Mat& img, const LogAxes& a, std::initializer_list<int> x_labelled,
                          std::initializer_list<int> y_labelled) {
    const cv::Scalar decade(200, 200, 200), minor(235, 235, 235);
    const auto labelled = [](std::initializer_list<int> l, int m) { return std::find(l.begin(), l.end(), m) != l.end(); };
    const int left = a.area.x, right = a.area.x + a.area.width, top = a.area.y, bottom = a.area.y + a.area.height;
    for (double e = a.lx0; e <= a.lx1; ++e)
        for (int m = 1; m < 10; ++m) {
            const double t = m * std::pow(10.0, e);
            if (std::log10(t) > a.lx1) break;
            cv::line(img, {a.px(t), top}, {a.px(t), bottom}, m == 1 ? decade : minor);
            if (labelled(x_labelled, m)) cv::putText(img, cv::format("%g", t), {a.px(t) - 15, bottom + 25}, kFont, 0.5, kBlack);
        }
    for (double e = a.ly0; e <= a.ly1; ++e)
        for (int m = 1; m < 10; ++m) {
            const double r = m * std::pow(10.0, e);
            if (std::log10(r) > a.ly1) break;
            cv::line(img, {left, a.py(r)}, {right, a.py(r)}, m == 1 ? decade : minor);
            if (labelled(y_labelled, m)) cv::putText(img, cv::format("%g", r), {left - 50, a.py(r) + 5}, kFont, 0.5, kBlack);
        }
}

inline void draw_frame(cv::Mat& img, const cv::Rect& area) {
    cv::rectangle(img, area.tl(), area.br(), kBlack);
}

enum class Stroke { Solid, Dashed, Dotted };

// A straight line; OpenCV draws only solid ones, so a dashed or dotted one is its pieces
// (dashes of 10 px with 6 px gaps, dots 2 px apart from 6 px).
inline void draw_line(cv::Mat& img, cv::Point a, cv::Point b, cv::Scalar colour, int thickness = 1,
                      Stroke stroke = Stroke::Solid) {
    if (stroke == Stroke::Solid) {
        cv::line(img, a, b, colour, thickness, cv::LINE_AA);
        return;
    }
    const double on = stroke == Stroke::Dashed ? 10 : 2, period = stroke == Stroke::Dashed ? 16 : 6;
    const cv::Point2d d = cv::Point2d(b - a);
    const double length = std::hypot(d.x, d.y);
    if (length <= 0) return;
    const cv::Point2d unit = d / length, from(a);
    for (double s = 0; s < length; s += period) {
        const cv::Point2d p = from + unit * s, q = from + unit * std::min(s + on, length);
        cv::line(img, cv::Point(cvRound(p.x), cvRound(p.y)), cv::Point(cvRound(q.x), cvRound(q.y)), colour, thickness,
                 cv::LINE_AA);
    }
}

// A horizontal line across the plot area at y, when y lies inside the axes' range.
inline void draw_hline(cv::Mat& img, const LogAxes& a, double y, cv::Scalar colour, int thickness = 1,
                       Stroke stroke = Stroke::Solid) {
    if (!a.holds_y(y)) return;
    draw_line(img, {a.area.x, a.py(y)}, {a.area.x + a.area.width, a.py(y)}, colour, thickness, stroke);
}

inline void draw_polyline(cv::Mat& img, const std::vector<cv::Point>& points, cv::Scalar colour, int thickness = 1) {
    for (size_t i = 1; i < points.size(); ++i) draw_line(img, points[i - 1], points[i], colour, thickness);
}

// The shapes that tell one series of a plot from another, in a fixed order.
enum class Marker { Circle, Square, Triangle };
inline constexpr Marker kMarkers[] = {Marker::Circle, Marker::Square, Marker::Triangle};

inline Marker marker(size_t i) { return kMarkers[std::min(i, std::size(kMarkers) - 1)]; }

inline void draw_marker(cv::Mat& img, cv::Point c, Marker m, cv::Scalar colour) {
    if (m == Marker::Circle) cv::circle(img, c, 6, colour, 2, cv::LINE_AA);
    else if (m == Marker::Square) cv::rectangle(img, c - cv::Point(5, 5), c + cv::Point(5, 5), colour, 2);
    else cv::drawMarker(img, c, colour, cv::MARKER_TRIANGLE_UP, 14, 2);
}

// Legend entries at `at` (the left end of the swatch, the text's middle height): a swatch 25 px
// wide, the label 35 px right of `at`.
inline void legend_line(cv::Mat& img, cv::Point at, cv::Scalar colour, const std::string& label, int thickness = 3,
                        Stroke stroke = Stroke::Solid) {
    if (stroke == Stroke::Solid) cv::line(img, at, at + cv::Point(25, 0), colour, thickness);
    else draw_line(img, at, at + cv::Point(25, 0), colour, thickness, stroke);
    text(img, label, at + cv::Point(35, 5), 0.5);
}

inline void legend_marker(cv::Mat& img, cv::Point at, Marker m, cv::Scalar colour, const std::string& label) {
    draw_marker(img, at + cv::Point(12, 0), m, colour);
    text(img, label, at + cv::Point(35, 5), 0.5);
}

// Distinct colours (BGR) for series told apart by colour only, in order.
inline cv::Scalar series_colour(size_t i) {
    static const cv::Scalar colours[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44},
                                         {40, 39, 214},  {189, 103, 148}, {75, 86, 140}};
    return colours[i % std::size(colours)];
}

// The image as PNG at `path`, its folder created first; false, with a message naming `program`,
// when it cannot be written.
inline bool write_png(const cv::Mat& img, const std::string& path, const char* program) {
    const std::filesystem::path folder = std::filesystem::path(path).parent_path();
    std::error_code ec;
    std::filesystem::create_directories(folder.empty() ? std::filesystem::path(".") : folder, ec);
    if (ec || !cv::imwrite(path, img)) {
        std::fprintf(stderr, "%s: could not write the plot %s\n", program, path.c_str());
        return false;
    }
    return true;
}

}  // namespace brdfkit::bench::plot
