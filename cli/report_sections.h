// report_sections.h — the sections of the HTML lab report (report/html_report.h), one writer per
// pipeline stage, shared by `brdfkit demo` (all of them into one report) and the commands that
// write their own part alone with `--report DIR` (capture, fit, hdri analyze/extract, render).
// Each writer adds its section (h2) with subsections, plots (inline SVG, units on every axis)
// and tables; image files it names must already be in the report folder. The report-folder
// helpers at the end are what every `--report` option goes through.
#pragma once
#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/color.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/daylight/hdri_analysis.h>
#include <brdfkit/daylight/sun_correction.h>
#include <brdfkit/fitting/fit.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/render_scene.h>
#include <brdfkit/report/html_report.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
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

// Plan (`brdfkit plan --report`): the plan's counts and motor times as above, the coverage of
// the planned geometries in σ, ϑ, |φ|, and every unreachable geometry with its reason.
void write_plan_section(HtmlReport& report, const MeasurementPlan& plan, const std::string& instruments);
// The plan's numbers (kind, positions, unreachable, coverage, motor times) as JSON.
nlohmann::json plan_numbers(const MeasurementPlan& plan);

// The capture section's numbers as JSON (plan, motor times, the summary's counts when given,
// samples and saturated samples), for DIR/capture_report.json and the demo's report.json.
nlohmann::json capture_numbers(const MeasurementPlan& plan, const CaptureSummary* summary, const SampleSet& samples);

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

/**
 * The shadow catcher's numbers of a render (for `render --json`, its report and the demo): the
 * horizontal irradiance (Rec.709 Y) of the sky — the environment's upper hemisphere — and of
 * the directional lights (the sun); the sky-only fraction E_sky / (E_sky + E_sun), which is the
 * shadow factor of an umbra that hides the whole sun and no sky; and the median shadow factor
 * of the umbra pixels (pixels wholly on the catcher whose factor is below the midpoint between
 * that fraction and 1). Keys: sky_horizontal_irradiance, sun_horizontal_irradiance,
 * sky_only_fraction, catcher_pixels, umbra_pixels, umbra_median_shadow_factor.
 */
nlohmann::json catcher_numbers(const RenderScene& scene, const RenderResult& result);

/**
 * Where a command's `--report TARGET` goes. A TARGET whose extension is ".json" (any case) is
 * a JSON file of the command's numbers alone (the form `brdfkit fit --report R.json` always
 * had); anything else is a report folder: DIR/index.html with the command's section, its
 * images beside it, and DIR/<json_name> with the same numbers for scripts.
 */
struct ReportTarget {
    std::filesystem::path path;  // the folder, or the JSON file
    bool json_only = false;
    // A file in the folder (for the images a section shows); only for a folder target.
    std::filesystem::path file(const std::string& name) const { return path / name; }
    // What a user opens: DIR/index.html, or the JSON file.
    std::filesystem::path main_file() const { return json_only ? path : path / "index.html"; }
};

/**
 * Opens `--report TARGET` before the command does its work, so a folder that cannot be made
 * or written fails at once rather than after a long capture or render: creates the folder
 * (and its parents) and checks that a file can be created in it. A JSON target is not
 * touched (its folder must exist when the JSON is written). An empty TARGET (no --report)
 * gives nullopt.
 * Errors: Io naming the folder and the OS reason.
 */
[[nodiscard]] Result<std::optional<ReportTarget>> open_report_target(const std::string& target);

// The folder part of open_report_target (also the demo's output folder): created with its
// parents and checked writable with a probe file. Errors: Io naming `dir` and the reason.
[[nodiscard]] Result<void> prepare_report_folder(const std::filesystem::path& dir);

/**
 * Writes the command's report to an opened target: the JSON alone, or DIR/`json_name` and
 * then DIR/index.html from `report` (atomically; the images it shows must be in DIR by then).
 * Errors: those of write_file_atomic and HtmlReport::write, naming the file.
 */
[[nodiscard]] Result<void> write_report(const ReportTarget& target, const HtmlReport& report, const std::string& json_name,
                                        const nlohmann::json& numbers);

// The current time as "YYYY-MM-DD HH:MM UTC", for report subtitles.
std::string report_time_utc();

// The report's subtitle line for a single command: "brdfkit VERSION: COMMAND, DATE UTC".
std::string command_report_subtitle(const std::string& command);

}  // namespace brdfkit::cli
