// report_sections.cpp — the report's capture, fit, HDRI and render sections (report_sections.h).
#include "report_sections.h"

#include <brdfkit/core/angles.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/statistics.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/fitting/fit_samples.h>

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>

namespace brdfkit::cli {
namespace {

bool is_rgb(const SampleSet& s) {
    return s.bands.size() == 3 && s.bands[0].name == "r" && s.bands[1].name == "g" && s.bands[2].name == "b";
}

// The plotted scalar of a band vector: Rec.709 luminance Y for r, g, b; else the band mean.
double scalar_of(const std::vector<double>& f, bool rgb) {
    if (rgb && f.size() == 3) return rec709_luminance(f[0], f[1], f[2]);
    double s = 0;
    for (double v : f) s += v;
    return f.empty() ? std::nan("") : s / double(f.size());
}

std::vector<double> table_values(const BrdfTable& t, const SpecularCoordsd& c) {
    std::vector<float> v(size_t(t.band_count()));
    t.eval(c, std::span<float>(v));
    return {v.begin(), v.end()};
}

// Unreachable reasons carry the pose's numbers; "#" for each number groups them by kind.
std::string reason_kind(const std::string& reason) {
    std::string out;
    bool in_number = false;
    for (size_t i = 0; i < reason.size(); ++i) {
        const char c = reason[i];
        const bool digit = (c >= '0' && c <= '9') || ((c == '.' || c == '-') && in_number);
        if (digit) {
            if (!in_number) out += '#';
            in_number = true;
        } else {
            in_number = false;
            out += c;
        }
    }
    return out;
}

std::string pct(double fraction) { return format_number(100 * fraction, 3) + " %"; }

// The ratio and dynamic-range plots of write_hdri_section: one category per map, so a lone
// map (hdri analyze --report) and the demo's two read the same way.
void hdri_plots(HtmlReport& r, const std::vector<HdriReportEntry>& hdris) {
    std::vector<std::string> names;
    for (const HdriReportEntry& h : hdris) names.push_back(h.name);
    const double nan = std::nan("");
    // E_sun : E_sky found → target → after, side by side per map, joined by a grey line so
    // the correction reads as a move from the first dot to the third.
    std::vector<double> xf, yf, xt, yt, xa, ya;
    std::vector<PlotSeries> moves;  // one grey segment per map with a sun (no NaN separators:
                                    // the plot would count them as points left out)
    for (size_t i = 0; i < hdris.size(); ++i) {
        const HdriAnalysis& a = hdris[i].analysis;
        const std::optional<SunCorrectionReport>& c = hdris[i].correction;
        const double after = c ? c->found_ratio * c->factor : a.found_ratio;
        const double x = double(i);
        xf.push_back(x - 0.2), yf.push_back(a.has_sun ? a.found_ratio : nan);
        xt.push_back(x), yt.push_back(a.model.correct ? a.model.ratio : nan);
        xa.push_back(x + 0.2), ya.push_back(a.has_sun ? after : nan);
        if (a.has_sun) moves.push_back({"", {x - 0.2, x + 0.2}, {a.found_ratio, after}, SeriesStyle::Line, "#bbbbbb"});
    }
    SvgPlot ratio("E_sun : E_sky per map", {"map", "", AxisScale::Linear, {}, {}, names},
                  {"E_sun : E_sky (horizontal illuminances)", "", AxisScale::Log10});
    ratio.set_size(240 + 240 * int(hdris.size()), 340).set_legend_outside();
    for (PlotSeries& m : moves) ratio.add_series(std::move(m));
    ratio.add_series({"found in the map", xf, yf, SeriesStyle::Dots, "#d55e00"});
    ratio.add_series({"daylight model target", xt, yt, SeriesStyle::Dots, "#000000"});
    ratio.add_series({"after correction", xa, ya, SeriesStyle::Dots, "#0072b2"});
    r.plot(ratio, "E_sun : E_sky of each map as found, the daylight model's target for its sky class and sun "
                  "elevation, and after the sun correction (which only ever raises the sun). A map without a sun, "
                  "or a sky class no model applies to, has no dot for it (the plot counts what it left out).");

    // Luminance span per map against the 1 cd/m² floor: the dynamic range is the span from
    // max(L_min, 1) to L_max on this log axis; the "needed" dot is where L_max would have to be.
    std::vector<PlotSeries> spans;
    std::vector<double> xmin, ymin, xmed, ymed, xmax, ymax, xneed, yneed, xdr, ydr, xdn, ydn;
    for (size_t i = 0; i < hdris.size(); ++i) {
        const HdriAnalysis& a = hdris[i].analysis;
        const double x = double(i), base = std::max(a.min_cd_m2, 1.0);
        spans.push_back({"", {x, x}, {base, std::max(a.max_cd_m2, 1.0)}, SeriesStyle::Line, "#0072b2"});
        xmin.push_back(x), ymin.push_back(a.min_cd_m2);
        xmed.push_back(x), ymed.push_back(a.median_cd_m2);
        xmax.push_back(x), ymax.push_back(a.max_cd_m2);
        xneed.push_back(x + 0.12), yneed.push_back(a.required_dynamic_range > 0 ? base * a.required_dynamic_range : nan);
        xdr.push_back(x - 0.12), ydr.push_back(a.dynamic_range);
        xdn.push_back(x + 0.12), ydn.push_back(a.required_dynamic_range > 0 ? a.required_dynamic_range : nan);
    }
    const double xlo = -0.5, xhi = double(hdris.size()) - 0.5;
    SvgPlot lum("Luminance range per map", {"map", "", AxisScale::Linear, {}, {}, names},
                {"luminance", "cd/m²", AxisScale::Log10});
    lum.set_size(260 + 240 * int(hdris.size()), 380).set_legend_outside();
    lum.add_series({"1 cd/m² floor", {xlo, xhi}, {1.0, 1.0}, SeriesStyle::Line, "#999999"});
    for (PlotSeries& sp : spans) lum.add_series(std::move(sp));
    lum.add_series({"min", xmin, ymin, SeriesStyle::Dots, "#56b4e9"});
    lum.add_series({"median", xmed, ymed, SeriesStyle::Dots, "#009e73"});
    lum.add_series({"max", xmax, ymax, SeriesStyle::Dots, "#0072b2"});
    lum.add_series({"max needed for the sky class", xneed, yneed, SeriesStyle::Dots, "#d55e00"});
    r.plot(lum, "Minimum, median and maximum luminance of every finite pixel. Values below 1 cd/m² count as 1, so "
                "the dynamic range is the blue span from the floor (or the minimum, if higher) to the maximum; the "
                "orange dot is where the maximum would have to be to reach the range the sky class needs (10⁶ clear, "
                "10⁵ partly cloudy; none for overcast or unclassified skies). A minimum of 0 has no dot on the log axis.");
    SvgPlot dr("Dynamic range per map", {"map", "", AxisScale::Linear, {}, {}, names},
               {"dynamic range max(L_max, 1) / max(L_min, 1)", "", AxisScale::Log10});
    dr.set_size(240 + 240 * int(hdris.size()), 340).set_legend_outside();
    dr.add_series({"found", xdr, ydr, SeriesStyle::Dots, "#0072b2"});
    dr.add_series({"needed for the sky class", xdn, ydn, SeriesStyle::Dots, "#d55e00"});
    r.plot(dr, "The dynamic range against the sky class's need (luminance floored at 1 cd/m²).");
}

}  // namespace

std::string report_time_utc() {
    const std::time_t t = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[64];
    std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", &tm);
    return buf;
}

std::string command_report_subtitle(const std::string& command) {
    return std::string("brdfkit ") + BRDFKIT_VERSION + ": " + command + ", " + report_time_utc();
}

Result<void> prepare_report_folder(const std::filesystem::path& dir) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) return unexpected(ErrorCode::Io, dir.string() + ": cannot create the report folder: " + ec.message());
    if (!std::filesystem::is_directory(dir, ec))
        return unexpected(ErrorCode::Io, dir.string() + ": cannot create the report folder: a file of that name exists");
    // Whether a file can be made in it (permissions, a read-only file system): a probe file,
    // since access(2) answers yes to root whatever the permission bits say.
    const std::filesystem::path probe = dir / (".brdfkit-report-probe-" + std::to_string(::getpid()));
    {
        errno = 0;
        std::ofstream f(probe, std::ios::binary | std::ios::trunc);
        const int err = errno;
        if (!f)
            return unexpected(ErrorCode::Io, dir.string() + ": the report folder is not writable: " +
                                                 (err != 0 ? std::strerror(err) : "cannot create a file in it"));
    }
    std::filesystem::remove(probe, ec);
    return {};
}

Result<std::optional<ReportTarget>> open_report_target(const std::string& target) {
    if (target.empty()) return std::optional<ReportTarget>();
    ReportTarget t;
    t.path = target;
    t.json_only = lower_extension(t.path) == "json";
    if (!t.json_only) BRDFKIT_TRY(prepare_report_folder(t.path));
    return std::optional<ReportTarget>(std::move(t));
}

nlohmann::json catcher_numbers(const RenderScene& scene, const RenderResult& r) {
    const double e_sky = rec709_luminance(scene.environment().horizontal_irradiance());
    double e_sun = 0;
    for (const DirectionalLight& l : scene.lights())
        if (l.direction().z > 0) e_sun += rec709_luminance(l.irradiance()) * l.direction().z;
    const double fraction = e_sky + e_sun > 0 ? e_sky / (e_sky + e_sun) : 1;
    std::vector<double> umbra;
    int64_t on_catcher = 0;
    for (size_t i = 0; i < r.catcher_coverage.size() && 3 * i + 2 < r.shadow_factor.pixels.size(); ++i) {
        if (r.catcher_coverage[i] < 0.99f) continue;  // pixels wholly on the catcher
        ++on_catcher;
        const float* p = &r.shadow_factor.pixels[3 * i];
        const double s = rec709_luminance({p[0], p[1], p[2]});
        if (s < 0.5 * (1 + fraction)) umbra.push_back(s);
    }
    const double median = upper_median(umbra);  // 0 when no pixel is in the umbra
    return {{"sky_horizontal_irradiance", e_sky},
            {"sun_horizontal_irradiance", e_sun},
            {"sky_only_fraction", fraction},
            {"catcher_pixels", on_catcher},
            {"umbra_pixels", umbra.size()},
            {"umbra_median_shadow_factor", median}};
}

Result<void> write_report(const ReportTarget& target, const HtmlReport& report, const std::string& json_name,
                          const nlohmann::json& numbers) {
    const std::string text = numbers.dump(2) + "\n";
    if (target.json_only) return write_file_atomic(target.path, text);
    BRDFKIT_TRY(write_file_atomic(target.path / json_name, text));
    return report.write(target.path);
}

Lab reflectance_lab(const Rgb& f) {
    return xyz_to_lab(linear_rec709_to_xyz({kPi * f.r, kPi * f.g, kPi * f.b}), d65_white());
}

namespace {

// The plan's geometry counts and motor times (the capture and the plan sections open with them).
void plan_paragraphs(HtmlReport& r, const MeasurementPlan& plan, const std::string& instruments) {
    const size_t requested = plan.positions.size() + plan.unreachable.size();
    r.paragraph("Plan '" + plan.kind + "': " + std::to_string(requested) + " geometries requested, " +
                std::to_string(plan.positions.size()) + " reachable, " + std::to_string(plan.unreachable.size()) +
                " unreachable (coverage " + pct(plan.coverage()) + "). Bench: " + instruments + ".");
    r.paragraph("Motor time: " + format_number(plan.motor_time_s, 4) + " s in the planned order, " +
                format_number(plan.motor_time_given_order_s, 4) + " s in the order the geometries were generated; " +
                "no order can take less than " + format_number(plan.motor_time_lower_bound_s, 4) +
                " s (minimum spanning tree over the poses).");
}

// Histograms of σ, ϑ and |φ| (degrees) of `what` ("captured samples", "planned geometries").
void coverage_plots(HtmlReport& r, const std::vector<double>& sig, const std::vector<double>& var,
                    const std::vector<double>& phi, const std::string& what) {
    r.section("Coverage in σ, ϑ, φ", 3);
    r.plot(histogram_plot("σ of the " + what, sig, 18, {"σ, mirror direction from the normal", "deg"}, 0.0, 90.0)
               .set_size(400, 280),
           "σ: the incidence of the mirror direction.");
    r.plot(histogram_plot("ϑ of the " + what, var, 18, {"ϑ, aspecular angle", "deg"}, 0.0, 180.0).set_size(400, 280),
           "ϑ: the view's angle from the mirror direction (square-warped grid: dense near 0).");
    r.plot(histogram_plot("|φ| of the " + what, phi, 18, {"|φ|, rotation about the mirror direction", "deg"}, 0.0, 180.0)
               .set_size(400, 280),
           "φ: 0 toward the normal, 180° away from it.");
}

// The unreachable geometries counted by the kind of reason (separation zone, travel limit, ...).
std::map<std::string, int64_t> unreachable_by_reason(const MeasurementPlan& plan) {
    std::map<std::string, int64_t> by_reason;
    for (const UnreachableGeometry& u : plan.unreachable) ++by_reason["not reachable — " + reason_kind(u.reason)];
    return by_reason;
}

}  // namespace

void write_plan_section(HtmlReport& r, const MeasurementPlan& plan, const std::string& instruments) {
    r.section("Plan");
    plan_paragraphs(r, plan, instruments);
    std::vector<double> sig, var, phi;
    for (const PlannedGeometry& g : plan.positions) {
        sig.push_back(g.coords.sigma * kDegPerRad);
        var.push_back(g.coords.vartheta * kDegPerRad);
        phi.push_back(std::abs(g.coords.phi) * kDegPerRad);
    }
    coverage_plots(r, sig, var, phi, "planned geometries");
    r.section("Unreachable geometries", 3);
    ReportTable counts{"Why requested geometries cannot be measured", {"reason", "count"}, {}};
    for (const auto& [why, n] : unreachable_by_reason(plan)) counts.rows.push_back({why, (long long)n});
    r.table(counts);
    ReportTable each{"Every unreachable geometry", {"geometry", "reason"}, {}};
    for (const UnreachableGeometry& u : plan.unreachable) each.rows.push_back({u.label, u.reason});
    if (!each.rows.empty()) r.table(each);
}

nlohmann::json plan_numbers(const MeasurementPlan& plan) {
    return {{"plan_kind", plan.kind},
            {"positions", plan.positions.size()},
            {"unreachable", plan.unreachable.size()},
            {"coverage", plan.coverage()},
            {"motor_time_s", plan.motor_time_s},
            {"motor_time_given_order_s", plan.motor_time_given_order_s},
            {"motor_time_lower_bound_s", plan.motor_time_lower_bound_s}};
}

void write_capture_section(HtmlReport& r, const MeasurementPlan& plan, const CaptureSummary* summary,
                           const SampleSet& samples, const std::string& instruments) {
    r.section("Capture");
    plan_paragraphs(r, plan, instruments);
    if (summary)
        r.paragraph("Captured " + std::to_string(summary->measured) + " of " + std::to_string(summary->planned) +
                    " plan rows" + (summary->complete ? " (complete)" : " (INCOMPLETE)") + " in " +
                    format_number(summary->duration_s, 4) + " s on the bench's clock (motor " +
                    format_number(summary->motor_s, 4) + " s, the rest exposures, filter wheel and " +
                    std::to_string(summary->epochs) + " calibration epoch(s)).");

    std::vector<double> sig, var, phi;
    for (const Sample& s : samples.samples) {
        sig.push_back(s.sigma_deg);
        var.push_back(s.vartheta_deg);
        phi.push_back(std::abs(s.phi_deg));  // isotropic: φ and −φ are the same geometry
    }
    coverage_plots(r, sig, var, phi, "captured samples");

    r.section("Samples rejected or flagged", 3);
    ReportTable t{"Why geometries were not measured or are not trusted", {"reason", "count"}, {}};
    for (const auto& [why, n] : unreachable_by_reason(plan)) t.rows.push_back({why, (long long)n});
    int64_t saturated = 0;
    for (const Sample& s : samples.samples) saturated += s.saturated ? 1 : 0;
    t.rows.push_back({"saturated even at the shortest exposure (value is a lower bound, kept flagged)", (long long)saturated});
    if (summary) {
        t.rows.push_back({"saturated frames that did not repeat (dropped, grabbed again)", (long long)summary->saturation_glitches});
        t.rows.push_back({"geometries redone after a recoverable device fault", (long long)summary->retries});
        t.rows.push_back({"dark frames retaken after the black level moved", (long long)summary->dark_refreshes});
        for (const auto& [fault, n] : summary->faults) t.rows.push_back({"recovered fault: " + fault, (long long)n});
    }
    r.table(t);
}

nlohmann::json capture_numbers(const MeasurementPlan& plan, const CaptureSummary* summary, const SampleSet& samples) {
    int64_t saturated = 0;
    for (const Sample& s : samples.samples) saturated += s.saturated ? 1 : 0;
    nlohmann::json j = plan_numbers(plan);
    j["samples"] = samples.samples.size();
    j["saturated_samples"] = saturated;
    if (summary) {
        j["planned"] = summary->planned;
        j["measured"] = summary->measured;
        j["already_done"] = summary->already_done;
        j["complete"] = summary->complete;
        j["duration_s"] = summary->duration_s;  // on the instruments' clock (simulated time on the sim bench)
        j["motor_s"] = summary->motor_s;
        j["epochs"] = summary->epochs;
        j["retries"] = summary->retries;
        j["saturation_glitches"] = summary->saturation_glitches;
        j["dark_refreshes"] = summary->dark_refreshes;
        j["faults"] = summary->faults;
    }
    return j;
}

namespace {

// The fit's size, times and memory, its table's reciprocity and albedo, and its warnings.
void fit_summary(HtmlReport& r, const FitReport& rep, const SampleSet& samples, const BrdfTable& table) {
    r.section("Fit");
    r.paragraph("Preset '" + rep.preset + "': grid " + rep.grid + ", " + std::to_string(rep.samples) + " samples (" +
                std::to_string(rep.training) + " training, " + std::to_string(rep.held_out) + " held out), " +
                std::to_string(rep.bands.size()) + " bands; " + format_number(rep.seconds_total, 3) + " s (stage 1 " +
                format_number(rep.seconds_stage1, 3) + " s, stage 2 " + format_number(rep.seconds_stage2, 3) +
                " s), peak memory " + format_number(rep.peak_memory_mb, 3) + " MiB.");
    r.paragraph("Reciprocity error of the table: median " + format_number(rep.reciprocity.median, 2) + ", p95 " +
                format_number(rep.reciprocity.p95, 2) + "; maximum directional albedo " +
                format_number(rep.max_albedo.albedo, 3) + " (at σ = " + format_number(rep.max_albedo.sigma_deg, 3) + "°).");
    for (const std::string& w : rep.warnings) r.warning("Fit warning: " + w);
    if (samples.bands.size() != size_t(table.band_count()))
        r.warning("The samples have " + std::to_string(samples.bands.size()) + " bands and the table " +
                  std::to_string(table.band_count()) + ": slices and residuals compare like with like only, so they are skipped.");
}

// The σ (tenths of a degree) nearest 10°, 30°, 50° and 70° that have three or more samples in
// the plane of incidence (φ = 0, or ϑ = 0 where φ is undefined), each once.
std::vector<long> slice_sigmas(const SampleSet& samples) {
    std::map<long, int> sigma_count;  // σ in tenths of a degree → in-plane samples
    for (const Sample& s : samples.samples)
        if (std::abs(s.phi_deg) < 0.5 || s.vartheta_deg < 0.01) ++sigma_count[std::lround(s.sigma_deg * 10)];
    std::vector<long> chosen;
    for (double want : {10.0, 30.0, 50.0, 70.0}) {
        long best = -1;
        for (const auto& [k, n] : sigma_count)
            if (n >= 3 && (best < 0 || std::abs(k / 10.0 - want) < std::abs(best / 10.0 - want))) best = k;
        if (best >= 0 && std::find(chosen.begin(), chosen.end(), best) == chosen.end()) chosen.push_back(best);
    }
    return chosen;
}

// One slice at σ = k / 10 degrees: the in-plane samples, the table and the truth along ϑ.
SvgPlot slice_plot(long k, const SampleSet& samples, const BrdfTable& table, const AnalyticBrdf* truth, bool rgb,
                   size_t& measured) {
    const double sigma_deg = k / 10.0;
    std::vector<double> mx, my;
    for (const Sample& s : samples.samples)
        if (std::lround(s.sigma_deg * 10) == k && (std::abs(s.phi_deg) < 0.5 || s.vartheta_deg < 0.01)) {
            mx.push_back(s.vartheta_deg);
            my.push_back(scalar_of(s.f, rgb));
        }
    std::vector<double> fx, fy, tx, ty;
    for (double v = 0; v <= 179; v += 0.5) {
        const SpecularCoordsd c{sigma_deg * kRadPerDeg, v * kRadPerDeg, 0};
        const DirectionPair<double> d = from_specular(c);
        if (d.wo.z <= 0.01) break;  // the view has gone below the horizon
        fx.push_back(v);
        fy.push_back(scalar_of(table_values(table, c), rgb));
        if (truth) {
            const Rgb t = truth->eval(d.wi, d.wo);
            tx.push_back(v);
            ty.push_back(scalar_of({t.r, t.g, t.b}, true));
        }
    }
    SvgPlot p("σ = " + format_number(sigma_deg, 3) + "°", {"aspecular angle ϑ", "deg"},
              {rgb ? "BRDF luminance Y" : "BRDF (band mean)", "1/sr", AxisScale::Log10});
    p.set_size(440, 300);
    p.add_series({"measured", mx, my, SeriesStyle::Scatter, "#000000"});
    p.add_series({"fitted table", fx, fy, SeriesStyle::Line, "#0072b2"});
    if (truth) p.add_series({"ground truth", tx, ty, SeriesStyle::Line, "#d55e00"});
    measured = mx.size();
    return p;
}

// Measured against fitted (and true) values in the plane of incidence at up to four σ.
void fit_slices(HtmlReport& r, const SampleSet& samples, const BrdfTable& table, const AnalyticBrdf* truth, bool rgb,
                bool same_bands) {
    r.section("Measured vs fitted slices", 3);
    r.paragraph(std::string("In the plane of incidence (φ = 0, the view between the mirror direction and the normal), ") +
                (rgb ? "luminance Y of the RGB BRDF" : "the mean over the bands") + ", logarithmic axis.");
    std::vector<long> chosen = slice_sigmas(samples);
    if (!same_bands) chosen.clear();
    if (chosen.empty() && same_bands) r.warning("No σ has three or more samples in the plane of incidence: no slices to show.");
    for (long k : chosen) {
        size_t measured = 0;
        const SvgPlot p = slice_plot(k, samples, table, truth, rgb, measured);
        r.plot(p, std::to_string(measured) + " measured samples at σ = " + format_number(k / 10.0, 3) + "°.");
    }
}

// The held-out log-RMSE per band against the prior's and the noise floor, and the held-out ΔE00.
void heldout_errors(HtmlReport& r, const FitReport& rep) {
    r.section("Held-out error", 3);
    const bool floor = !rep.noise_floor_log_rmse.empty();
    ReportTable e{"log-RMSE of log(f + ε) on the held-out samples (never seen by the fit)",
                  {"band", "fitted table [–]", "stage-1 prior alone [–]", "noise floor [–]", "ε [1/sr]"},
                  {}};
    for (size_t b = 0; b < rep.bands.size(); ++b)
        e.rows.push_back({rep.bands[b], b < rep.heldout_log_rmse.size() ? rep.heldout_log_rmse[b] : NAN, "",
                          floor && b < rep.noise_floor_log_rmse.size() ? ReportCell(rep.noise_floor_log_rmse[b])
                                                                       : ReportCell("n/a (truth unknown)"),
                          b < rep.eps.size() ? rep.eps[b] : NAN});
    e.rows.push_back({"all (pooled)", rep.heldout_log_rmse_all, rep.prior_heldout_log_rmse_all,
                      floor ? ReportCell(rep.noise_floor_log_rmse_all) : ReportCell("n/a"), ""});
    e.rows.push_back({"all, values above 3 ε", rep.heldout_log_rmse_above_floor, "", "", ""});
    e.rows.push_back({"training (pooled)", rep.training_log_rmse_all, "", "", ""});
    r.table(e);
    r.paragraph("Held-out ΔE00 against the samples themselves: median " + format_number(rep.heldout_delta_e00_median, 3) +
                ", p95 " + format_number(rep.heldout_delta_e00_p95, 3) + ". The noise floor is the log-RMSE of the " +
                "ground truth against the same noisy held-out samples: no fit can beat it.");
}

// CIELAB of the table against the truth at the paint industry's multi-angle geometries.
void multi_angle_colour(HtmlReport& r, const FitReport& rep) {
    r.section("ΔE00 at the multi-angle geometries", 3);
    if (rep.multi_angle.empty()) {
        r.paragraph("Not computed: the fit had no ground truth (a real measurement). " + rep.observer_note);
    } else {
        ReportTable m{"CIELAB (D65, 2°) of π·f, fitted table against the ground truth",
                      {"geometry", "L* fit", "a* fit", "b* fit", "L* true", "a* true", "b* true", "ΔE00"},
                      {}};
        for (const MultiAngleColor& c : rep.multi_angle)
            m.rows.push_back({c.geometry, ReportCell(c.table.l, 3), ReportCell(c.table.a, 3), ReportCell(c.table.b, 3),
                              ReportCell(c.reference.l, 3), ReportCell(c.reference.a, 3), ReportCell(c.reference.b, 3),
                              ReportCell(c.delta_e00, 3)});
        r.table(m);
        r.paragraph("Largest ΔE00: " + format_number(rep.multi_angle_max_delta_e00, 3) +
                    " (1 is about the smallest difference a trained eye sees side by side). " + rep.observer_note);
    }
}

// The histogram of every sample's log residual against the table.
void residuals(HtmlReport& r, const SampleSet& samples, const BrdfTable& table, const FitReport& rep, bool same_bands) {
    r.section("Residuals", 3);
    std::vector<double> res;
    for (const Sample& s : samples.samples) {
        if (!same_bands) break;
        const SpecularCoordsd c{s.sigma_deg * kRadPerDeg, s.vartheta_deg * kRadPerDeg, std::abs(s.phi_deg) * kRadPerDeg};
        const std::vector<double> ft = table_values(table, c);
        for (size_t b = 0; b < s.f.size() && b < ft.size() && b < rep.eps.size(); ++b)
            res.push_back(log_compress(ft[b], rep.eps[b]) - log_compress(s.f[b], rep.eps[b]));
    }
    r.plot(histogram_plot("log residuals, all samples and bands", res, 40, {"log(f_fit + ε) − log(f_measured + ε)", ""},
                          -1.0, 1.0),
           "Over every sample (training and held out) and band; 0.1 is a 10 % error. Values beyond ±1 (a factor e) "
           "are counted in the plot's note, not hidden.");
}

// The a*b* path of the table (and the truth) over the aspecular angle at 45° and 15° incidence.
void colour_travel(HtmlReport& r, const BrdfTable& table, const AnalyticBrdf* truth, bool rgb) {
    r.section("Colour travel: the a*b* path over the aspecular angle", 3);
    if (!rgb) {
        r.paragraph("Skipped: the colour path needs r, g, b bands (this fit has " + std::to_string(table.band_count()) + ").");
        return;
    }
    SvgPlot hue("a*b* over the aspecular angle", {"a*", ""}, {"b*", ""});
    hue.set_size(520, 420);
    for (double inc : {45.0, 15.0}) {
        std::vector<double> fa, fb, ta, tb;
        for (double as = -45; as <= 110; as += 1) {
            const SpecularCoordsd c = aspecular_coords(inc * kRadPerDeg, as * kRadPerDeg);
            const DirectionPair<double> d = from_specular(c);
            if (d.wo.z <= 0.02) continue;  // geometry below the horizon at this incidence
            const std::vector<double> v = table_values(table, c);
            const Lab lf = reflectance_lab({v[0], v[1], v[2]});
            fa.push_back(lf.a), fb.push_back(lf.b);
            if (truth) {
                const Lab lt = reflectance_lab(truth->eval(d.wi, d.wo));
                ta.push_back(lt.a), tb.push_back(lt.b);
            }
        }
        const std::string tag = format_number(inc, 3) + "° incidence";
        hue.add_series({"fitted, " + tag, fa, fb, SeriesStyle::Line, inc == 45 ? "#0072b2" : "#56b4e9"});
        if (truth) hue.add_series({"true, " + tag, ta, tb, SeriesStyle::Line, inc == 45 ? "#d55e00" : "#e69f00"});
    }
    r.plot(hue, "CIELAB a*, b* (D65, 2°) of π·f from aspecular −45° to 110° in 1° steps: the paint's hue moves along "
                "this path as the view leaves the mirror direction.");
}

}  // namespace

void write_fit_section(HtmlReport& r, const SampleSet& samples, const FitResult& fit, const AnalyticBrdf* truth) {
    const FitReport& rep = fit.report;
    const BrdfTable& table = fit.table;
    const bool rgb = is_rgb(samples) && table.band_count() == 3;
    const bool same_bands = samples.bands.size() == size_t(table.band_count());
    fit_summary(r, rep, samples, table);
    fit_slices(r, samples, table, truth, rgb, same_bands);
    heldout_errors(r, rep);
    multi_angle_colour(r, rep);
    residuals(r, samples, table, rep, same_bands);
    colour_travel(r, table, truth, rgb);
}

void write_hdri_section(HtmlReport& r, const std::vector<HdriReportEntry>& hdris) {
    r.section("HDRI analysis");
    r.paragraph("Luminance is 179 lm/W × Y of the stored values (Radiance's efficacy) unless stated. Values below 1 cd/m² "
                "count as 1 for the dynamic range. E_sun and E_sky are horizontal illuminances; the target ratio comes "
                "from the IES daylight model for the sky class and the sun's elevation.");
    ReportTable cmp{"All analysed maps",
                    {"map", "dynamic range [–]", "needed [–]", "E_sun [lx]", "E_sky [lx]", "E_sun:E_sky found [–]",
                     "target [–]", "after correction [–]", "verdict"},
                    {}};
    for (const HdriReportEntry& h : hdris) {
        const HdriAnalysis& a = h.analysis;
        r.section(h.name, 3);
        if (!h.note.empty()) r.paragraph(h.note);
        if (!h.overlay_png.empty())
            r.image(h.overlay_png, h.name + ": the 16 segments (white, mean luminance in cd/m²), the horizon, extracted "
                                            "sources (red outline; the sun in yellow).");
        const double after = h.correction ? h.correction->found_ratio * h.correction->factor : a.found_ratio;
        ReportTable t{"", {"quantity", "value", "unit"}, {}};
        t.rows.push_back({"size", std::to_string(a.width) + " × " + std::to_string(a.height), "px"});
        t.rows.push_back({"luminance min / median / max",
                          format_number(a.min_cd_m2, 3) + " / " + format_number(a.median_cd_m2, 3) + " / " +
                              format_number(a.max_cd_m2, 3),
                          "cd/m²"});
        t.rows.push_back({"dynamic range (needed for the sky class)",
                          format_number(a.dynamic_range, 3) + " (" + format_number(a.required_dynamic_range, 3) + ")", "–"});
        t.rows.push_back({"sky", a.sky ? a.sky->to_string() : "not classified: " + a.sky_error, ""});
        if (a.has_sun)
            t.rows.push_back({"sun elevation / azimuth",
                              format_number(a.sun_elevation_deg, 3) + " / " + format_number(a.sun_azimuth_deg, 4), "deg"});
        t.rows.push_back({"sources extracted (below the energy floor)",
                          std::to_string(a.sources.size()) + " (" + std::to_string(a.sources_below_floor) + ")", ""});
        t.rows.push_back({"E_sun / E_sky", format_number(a.e_sun_lux, 4) + " / " + format_number(a.e_sky_lux, 4), "lx"});
        t.rows.push_back({"E_sun : E_sky found", a.found_ratio, "–"});
        t.rows.push_back({"target (" + a.model.model + ")", a.model.ratio, "–"});
        if (h.correction) {
            t.rows.push_back({"sun scaled by", h.correction->factor, "×"});
            t.rows.push_back({"E_sun : E_sky after correction", after, "–"});
            if (!h.correction->note.empty()) t.rows.push_back({"correction note", h.correction->note, ""});
        }
        if (a.resolution)
            t.rows.push_back({"resolution for a " + format_number(a.resolution->view.fov_h_deg, 3) + "° view at " +
                                  std::to_string(a.resolution->view.width) + " px",
                              format_number(a.resolution->have_px_per_deg, 3) + " of " +
                                  format_number(a.resolution->needed_px_per_deg, 3) +
                                  (a.resolution->sufficient ? " (sufficient)" : " (too coarse for a background)"),
                              "px/deg"});
        t.rows.push_back({"analysis time", a.seconds, "s"});
        r.table(t);
        if (a.fit_for_sunlight)
            r.paragraph("Verdict: " + a.verdict);
        else
            r.warning("Verdict: " + a.verdict);
        for (const std::string& why : a.reasons) r.paragraph("• " + why);
        cmp.rows.push_back({h.name, a.dynamic_range, a.required_dynamic_range, a.e_sun_lux, a.e_sky_lux, a.found_ratio,
                            a.model.ratio, after, a.verdict});
    }
    r.section("Maps compared", 3);
    r.table(cmp);
    hdri_plots(r, hdris);
}

void write_render_section(HtmlReport& r, const std::vector<std::string>& notes, const std::vector<RenderReportImage>& images,
                          const ReportTable& stats) {
    r.section("Renders");
    for (const std::string& n : notes) r.paragraph(n);
    for (const RenderReportImage& i : images) r.image(i.file, i.caption);
    if (!stats.rows.empty()) r.table(stats);
}

}  // namespace brdfkit::cli
