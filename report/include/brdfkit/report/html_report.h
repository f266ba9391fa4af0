// html_report.h — a static, single-file HTML report: DIR/index.html with its images beside it.
//
// What a lab hands to a customer must open anywhere, offline, years later: so the page is one
// file with inline CSS and inline SVG plots, images are referenced by relative path (files in
// the same folder), nothing is loaded from the network — a Content-Security-Policy meta tag
// (default-src 'none'; img-src 'self' data:; style-src 'unsafe-inline') makes the browser refuse
// any other request even if one slipped in — and it reads fully without JavaScript (there is
// none). No "http://" or "https://" string appears in the output (tests check this).
//
// All text given to the builder is plain text: it is HTML-escaped, never interpreted as markup.
// Numbers in tables are formatted with format_number() (svg_plot.h), right-aligned.
// Building is not thread-safe; write() may be called more than once.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/report/svg_plot.h>

#include <filesystem>
#include <string>
#include <variant>
#include <vector>

namespace brdfkit {

// A table cell: text (left-aligned) or a number (formatted with `significant` digits,
// right-aligned; NaN prints "NaN" so a missing value is visible, not blank).
struct ReportCell {
    std::variant<std::string, double> value;
    int significant = 4;

    ReportCell(std::string text) : value(std::move(text)) {}  // NOLINT: implicit by design
    ReportCell(const char* text) : value(std::string(text)) {}  // NOLINT
    ReportCell(double number, int digits = 4) : value(number), significant(digits) {}  // NOLINT
    ReportCell(int number) : value(double(number)), significant(17) {}  // NOLINT: integers in full
    ReportCell(long number) : value(double(number)), significant(17) {}  // NOLINT
    ReportCell(long long number) : value(double(number)), significant(17) {}  // NOLINT
    ReportCell(unsigned long number) : value(double(number)), significant(17) {}  // NOLINT

    std::string text() const;
};

struct ReportTable {
    std::string caption;
    std::vector<std::string> header;  // column titles, with units: "time [s]"
    std::vector<std::vector<ReportCell>> rows;
};

// One stage's wall-clock time, for the timings table.
struct StageTiming {
    std::string stage;
    double seconds = 0;
};

/**
 * Builds the report. Sections (h2) and subsections (h3) get unique anchors made from their
 * titles and appear in the table of contents at the top; content goes to the latest section.
 *
 *     HtmlReport r("brdfkit demo");
 *     r.section("Fit");
 *     r.paragraph("Held-out log-RMSE 0.21.");
 *     r.plot(svg_plot, "Measured vs fitted at σ = 30°");
 *     r.image("render_fitted.png", "Fitted paint under the corrected HDRI");
 *     auto w = r.write("demo-out");   // demo-out/index.html
 */
class HtmlReport {
  public:
    explicit HtmlReport(std::string title);

    // A line under the title (e.g. tool version and date).
    void set_subtitle(std::string text);
    // Starts a section (level 2) or subsection (level 3; other values are clamped) and returns
    // its anchor id ("fit", "fit-2" for a second "Fit").
    std::string section(const std::string& title, int level = 2);
    void paragraph(const std::string& text);
    // A highlighted paragraph for what the reader must not miss (missing data, a failed stage).
    void warning(const std::string& text);
    // Monospaced, whitespace kept (command lines, short logs).
    void preformatted(const std::string& text);
    void table(const ReportTable& table);
    // An <img> of `relative_file` (a file name or relative path beside index.html; percent-
    // encoded in the src). Rejected at write() time (InvalidArgument) if absolute, with "..",
    // or with a ':' (which would make it a URL); NotFound if the file is not in the folder.
    // `width_px` 0 lets CSS fit it to the page.
    void image(const std::string& relative_file, const std::string& caption, int width_px = 0);
    // The plot inline, as SVG (no file to lose), with a caption.
    void plot(const SvgPlot& plot, const std::string& caption = "");
    // A table of stage times with their share of the sum, and the sum.
    void timings(const std::vector<StageTiming>& stages, const std::string& caption = "Timings");

    // The page. Pure; the same content gives the same bytes.
    std::string to_html() const;

    /**
     * Writes to_html() to DIR/index.html atomically (a temporary file beside it, synced and
     * renamed over it, so a reader never sees half a report), creating DIR if needed.
     * Errors: InvalidArgument (an image path that is not a plain relative path), NotFound (an
     * image file missing from DIR), Io (with the OS reason). Each names the file.
     */
    [[nodiscard]] Result<void> write(const std::filesystem::path& dir) const;

    const std::string& title() const { return title_; }

  private:
    struct Heading {
        std::string title, anchor;
        int level;
    };
    std::string title_, subtitle_;
    std::vector<Heading> headings_;
    std::vector<std::string> images_;
    std::string body_;
};

// `s` made safe for HTML text and quoted attributes (& < > " ').
inline std::string html_escape(std::string_view s) { return xml_escape(s); }

}  // namespace brdfkit
