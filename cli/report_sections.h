// report_sections.h — the sections of the HTML lab report (report/html_report.h), one writer per
// pipeline stage, shared by `brdfkit demo` (all of them into one report) and the commands that
// write their own part alone with `--report DIR` (`brdfkit fit`). Each writer adds its section
// (h2) with subsections, plots (inline SVG, units on every axis) and tables; image files it
// names must already be in the report folder.
#pragma once
#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/color.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/fitting/fit.h>
#include <brdfkit/render/hdri_analysis.h>
#include <brdfkit/render/sun_correction.h>
#include <brdfkit/report/html_report.h>

#include <string>
#include <vector>

namespace brdfkit::cli {

// CIELAB (D65, 2°) of π·f read as a reflectance factor (relative to a perfect white diffuser):
// the paint-QA convention of the multi-angle colour numbers.
Lab reflectance_lab(const Rgb& f);

/**
 * Capture: what the plan covers (histograms of the captured σ, ϑ, |φ| in degrees), the motor
 * time (ordered, in the order generated, the spanning-tree lower bound), and every sample not
 * measured or not trusted, with the reason (unreachable poses by reason, saturated rows,
 * dropped one-frame glitches, retried geometries). `summary` may be null (samples imported
 * rather than captured); `instruments` describes the bench.
 */
void write_capture_section(HtmlReport& report, const MeasurementPlan& plan, const CaptureSummary* summary,
                           const SampleSet& samples, const std::string& instruments);

/**
 * Fit: the fit's numbers; measured vs fitted (and true, if `truth`) slices in the plane of
 * incidence at up to four σ of the samples; the held-out error table per band; ΔE00 at the
 * multi-angle geometries (against the truth, when the fit knew it); a histogram of the log
 * residuals log(f_fit + ε) − log(f + ε) over all samples; the a*b* path of the colour over the
 * aspecular angle at 45° and 15° incidence. `samples` are the set the fit was given (RGB bands
 * expected for the colour plots; other band counts skip them with a note).
 */
void write_fit_section(HtmlReport& report, const SampleSet& samples, const FitResult& fit, const AnalyticBrdf* truth);

// One analysed HDRI for write_hdri_section.
struct HdriReportEntry {
    std::string name;         // file name or "CIE clear sky (type 12, generated)"
    HdriAnalysis analysis;
    std::string overlay_png;  // file beside index.html ("" = none)
    std::optional<SunCorrectionReport> correction;
    std::string note;         // shown above its numbers (e.g. how it was made)
};

/**
 * HDRI: per map the overlay (segments and sources), dynamic range against the sky class's
 * need, E_sun : E_sky found, the model's target and after the correction, the sky class, the
 * verdict with its reasons; then one table comparing all maps.
 */
void write_hdri_section(HtmlReport& report, const std::vector<HdriReportEntry>& hdris);

struct RenderReportImage {
    std::string file, caption;  // a PNG beside index.html
};

// Renders: the given images in order, each with its caption, and `notes` paragraphs first.
void write_render_section(HtmlReport& report, const std::vector<std::string>& notes,
                          const std::vector<RenderReportImage>& images, const ReportTable& stats);

}  // namespace brdfkit::cli
