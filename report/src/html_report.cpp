// html_report.cpp — the page builder: anchors, table of contents, escaping, the atomic write.
#include <brdfkit/report/html_report.h>

#include <brdfkit/data_formats/file_io.h>

#include <algorithm>
#include <cmath>
#include <system_error>

namespace brdfkit {
namespace {

// Readable on screen and on paper; no web fonts (they would be a request).
constexpr const char* kCss = R"(body{font-family:sans-serif;max-width:1180px;margin:1.5em auto;padding:0 1em;color:#1a1a1a;background:#fff;line-height:1.45}
h1{font-size:1.7em;margin-bottom:.1em}h2{border-bottom:2px solid #0072b2;padding-bottom:.15em;margin-top:2em}h3{margin-top:1.4em}
.subtitle{color:#555;margin-top:0}nav.toc{background:#f4f6f8;border:1px solid #dde;padding:.6em 1.2em;display:inline-block}
nav.toc ul{margin:.2em 0;padding-left:1.2em}nav.toc li.l3{margin-left:1.2em;font-size:.95em}
table{border-collapse:collapse;margin:.6em 0 1.2em}th,td{border:1px solid #ccd;padding:.25em .6em}th{background:#eef1f5;text-align:left}
td.num{text-align:right;font-variant-numeric:tabular-nums}caption{caption-side:top;text-align:left;font-weight:bold;padding:.2em 0}
figure{margin:1em 0;display:inline-block;vertical-align:top}figcaption{color:#444;font-size:.92em;max-width:640px}
img{max-width:100%;height:auto;border:1px solid #ccd}svg.plot{max-width:100%;height:auto;border:1px solid #ccd}
p.warning{background:#fff4e5;border-left:4px solid #d55e00;padding:.4em .8em}pre{background:#f6f6f6;padding:.6em;overflow-x:auto}
tr.total td{font-weight:bold})";

std::string slug(const std::string& title) {
    std::string s;
    for (unsigned char c : title) {
        if ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9'))
            s += char(c);
        else if (c >= 'A' && c <= 'Z')
            s += char(c - 'A' + 'a');
        else if (!s.empty() && s.back() != '-')
            s += '-';  // spaces, punctuation and non-ASCII bytes become one hyphen
    }
    while (!s.empty() && s.back() == '-') s.pop_back();
    return s.empty() ? "section" : s;
}

// RFC 3986 unreserved characters and '/' stay; everything else is %XX, so a file name with a
// space, '#', '?' or '%' still points at the file.
std::string percent_encode_path(const std::string& p) {
    static const char* kHex = "0123456789ABCDEF";
    std::string o;
    for (unsigned char c : p) {
        const bool keep = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
                          c == '_' || c == '.' || c == '~' || c == '/';
        if (keep)
            o += char(c);
        else {
            o += '%';
            o += kHex[c >> 4];
            o += kHex[c & 15];
        }
    }
    return o;
}

// Why `p` cannot be an image reference of a self-contained report, or "" if it can.
std::string image_path_problem(const std::string& p) {
    if (p.empty()) return "an empty image path";
    if (p.find(':') != std::string::npos) return "a ':' (an image must be a file beside index.html, not a URL)";
    const std::filesystem::path fp(p);
    if (fp.is_absolute() || p.front() == '/' || p.front() == '\\') return "an absolute path (the report folder must stay movable)";
    for (const auto& part : fp)
        if (part == "..") return "'..' (the image must be inside the report folder)";
    return "";
}

}  // namespace

std::string ReportCell::text() const {
    if (const auto* s = std::get_if<std::string>(&value)) return *s;
    return format_number(std::get<double>(value), significant);
}

HtmlReport::HtmlReport(std::string title) : title_(std::move(title)) {}

void HtmlReport::set_subtitle(std::string text) { subtitle_ = std::move(text); }

std::string HtmlReport::section(const std::string& title, int level) {
    level = std::clamp(level, 2, 3);
    const std::string base = slug(title);
    std::string anchor = base;
    for (int n = 2; std::any_of(headings_.begin(), headings_.end(), [&](const Heading& h) { return h.anchor == anchor; }); ++n)
        anchor = base + "-" + std::to_string(n);
    headings_.push_back({title, anchor, level});
    const std::string tag = "h" + std::to_string(level);
    body_ += "<" + tag + " id=\"" + anchor + "\">" + html_escape(title) + "</" + tag + ">\n";
    return anchor;
}

void HtmlReport::paragraph(const std::string& text) { body_ += "<p>" + html_escape(text) + "</p>\n"; }

void HtmlReport::warning(const std::string& text) { body_ += "<p class=\"warning\">" + html_escape(text) + "</p>\n"; }

void HtmlReport::preformatted(const std::string& text) { body_ += "<pre>" + html_escape(text) + "</pre>\n"; }

void HtmlReport::table(const ReportTable& t) {
    body_ += "<table>\n";
    if (!t.caption.empty()) body_ += "<caption>" + html_escape(t.caption) + "</caption>\n";
    if (!t.header.empty()) {
        body_ += "<tr>";
        for (const std::string& h : t.header) body_ += "<th>" + html_escape(h) + "</th>";
        body_ += "</tr>\n";
    }
    for (const auto& row : t.rows) {
        body_ += "<tr>";
        for (const ReportCell& c : row) {
            const bool num = std::holds_alternative<double>(c.value);
            body_ += std::string(num ? "<td class=\"num\">" : "<td>") + html_escape(c.text()) + "</td>";
        }
        body_ += "</tr>\n";
    }
    body_ += "</table>\n";
}

void HtmlReport::image(const std::string& relative_file, const std::string& caption, int width_px) {
    images_.push_back(relative_file);
    body_ += "<figure><img src=\"" + html_escape(percent_encode_path(relative_file)) + "\" alt=\"" + html_escape(caption) + "\"";
    if (width_px > 0) body_ += " width=\"" + std::to_string(std::min(width_px, 4000)) + "\"";
    body_ += "><figcaption>" + html_escape(caption) + "</figcaption></figure>\n";
}

void HtmlReport::plot(const SvgPlot& plot, const std::string& caption) {
    body_ += "<figure>" + plot.to_svg(false);
    if (!caption.empty()) body_ += "<figcaption>" + html_escape(caption) + "</figcaption>";
    body_ += "</figure>\n";
}

void HtmlReport::timings(const std::vector<StageTiming>& stages, const std::string& caption) {
    double total = 0;
    for (const StageTiming& s : stages)
        if (std::isfinite(s.seconds)) total += s.seconds;
    ReportTable t{caption, {"stage", "wall-clock time [s]", "share [%]"}, {}};
    for (const StageTiming& s : stages)
        t.rows.push_back({s.stage, ReportCell(s.seconds, 3), ReportCell(total > 0 ? 100 * s.seconds / total : NAN, 3)});
    table(t);
    // The sum row is marked so it reads as a total, not as one more stage.
    body_.insert(body_.rfind("</table>"), "<tr class=\"total\"><td>sum</td><td class=\"num\">" +
                                              html_escape(format_number(total, 4)) + "</td><td class=\"num\">100</td></tr>\n");
}

std::string HtmlReport::to_html() const {
    std::string o;
    o += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
    o += "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src 'self' data:; "
         "style-src 'unsafe-inline'\">\n";
    o += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
    o += "<title>" + html_escape(title_) + "</title>\n<style>\n" + kCss + "\n</style>\n</head>\n<body>\n";
    o += "<h1>" + html_escape(title_) + "</h1>\n";
    if (!subtitle_.empty()) o += "<p class=\"subtitle\">" + html_escape(subtitle_) + "</p>\n";
    if (!headings_.empty()) {
        o += "<nav class=\"toc\"><strong>Contents</strong>\n<ul>\n";
        for (const Heading& h : headings_)
            o += "<li class=\"l" + std::to_string(h.level) + "\"><a href=\"#" + h.anchor + "\">" + html_escape(h.title) +
                 "</a></li>\n";
        o += "</ul>\n</nav>\n";
    }
    o += body_;
    o += "</body>\n</html>\n";
    return o;
}

Result<void> HtmlReport::write(const std::filesystem::path& dir) const {
    const std::filesystem::path index = dir / "index.html";
    for (const std::string& img : images_) {
        if (const std::string why = image_path_problem(img); !why.empty())
            return unexpected(ErrorCode::InvalidArgument, index.string() + ": image '" + img + "' has " + why);
        std::error_code ec;
        if (!std::filesystem::is_regular_file(dir / img, ec))
            return unexpected(ErrorCode::NotFound, index.string() + ": the image " + (dir / img).string() +
                                                       " it shows does not exist (write the images before the report)");
    }
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) return unexpected(ErrorCode::Io, dir.string() + ": cannot create the report folder: " + ec.message());
    return write_file_atomic(index, to_html());
}

}  // namespace brdfkit
