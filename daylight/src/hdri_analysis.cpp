// hdri_analysis.cpp — the HDRI fitness report of hdri_analysis.h and its overlay image.
#include <brdfkit/daylight/hdri_analysis.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/statistics.h>
#include <brdfkit/data_formats/ldr_image.h>
#include <brdfkit/daylight/sun_correction.h>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace brdfkit {

namespace {

const Logger kLog("daylight");

std::string fmt(double v, const char* f = "%.3g") {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
}

std::string join(const std::vector<std::string>& v, const char* sep) {
    std::string s;
    for (const std::string& e : v) s += (s.empty() ? "" : sep) + e;
    return s;
}

}  // namespace

Result<ResolutionCheck> check_resolution(int panorama_width, const ViewSpec& v) {
    if (!(v.fov_h_deg > 0 && v.fov_h_deg <= 360) || !(v.fov_v_deg > 0 && v.fov_v_deg <= 180))
        return unexpected(ErrorCode::InvalidArgument,
                          str("view field of view ", v.fov_h_deg, "x", v.fov_v_deg, "° must be in (0, 360] x (0, 180]"));
    if (v.width < 1 || v.height < 1 || v.width > 1000000 || v.height > 1000000)
        return unexpected(ErrorCode::InvalidArgument, str("view resolution ", v.width, "x", v.height, " must be in [1, 1e6]"));
    if (panorama_width < 1) return unexpected(ErrorCode::InvalidArgument, str("panorama width ", panorama_width, " < 1"));
    ResolutionCheck r;
    r.view = v;
    r.needed_px_per_deg = std::max(v.width / v.fov_h_deg, v.height / v.fov_v_deg);
    r.have_px_per_deg = panorama_width / 360.0;
    // A relative slack of 1e-9 so that exactly 12000 for "needs 12000" is enough.
    r.needed_width = int(std::ceil(360.0 * r.needed_px_per_deg * (1 - 1e-9)));
    r.needed_height = int(std::ceil(180.0 * r.needed_px_per_deg * (1 - 1e-9)));
    r.sufficient = panorama_width >= r.needed_width;
    return r;
}

namespace {

// The image, the luminance rule, the luminance statistics in cd/m² and the dynamic range.
void set_luminance(HdriAnalysis& a, const HdrImage& image, double nits_scale) {
    a.width = image.width;
    a.height = image.height;
    a.nits_scale = nits_scale;
    a.nits_rule = nits_scale == kRadianceEfficacyLmPerW
                      ? "L = 179 lm/W × Y (pixels read as radiance in W/(sr·m²), Radiance's efficacy)"
                      : str("L = ", nits_scale, " × Y (given scale)");
    const LuminanceStats st = luminance_stats(image);
    a.min_cd_m2 = st.min * nits_scale;
    a.max_cd_m2 = st.max * nits_scale;
    a.median_cd_m2 = st.median * nits_scale;
    a.nonfinite = st.nonfinite;
    a.negative = st.negative;
    a.dynamic_range = std::max(a.max_cd_m2, 1.0) / std::max(a.min_cd_m2, 1.0);
}

// The extracted sources; the strongest is the sun when it is above the horizon. E_sun : E_sky.
void set_sources(HdriAnalysis& a, const ExtractionResult& x, double nits_scale) {
    a.segments = x.segments;
    a.sources = x.sources;
    a.sources_below_floor = x.candidates_below_floor;
    a.has_sun = !x.sources.empty() && x.sources[0].elevation_deg > 0;
    if (a.has_sun) {
        const BrightSource& sun = x.sources[0];
        a.sun_elevation_deg = sun.elevation_deg;
        a.sun_azimuth_deg = sun.azimuth_deg;
        a.sun_u_deg = sun.u_deg;
        a.e_sun_lux = sun.horizontal_y * nits_scale;
    }
    a.e_sky_lux = sky_horizontal_y(x, a.has_sun ? 0 : -1) * nits_scale;
    a.found_ratio = a.e_sky_lux > 0 ? a.e_sun_lux / a.e_sky_lux : 0.0;
}

// The sky class (when asked for), the daylight model it gives the sun, the dynamic range the
// class needs, and whether the sun falls short of the model.
void set_sky(HdriAnalysis& a, const ExtractionResult& x, const HdriAnalysisOptions& o) {
    if (o.classify) {
        auto c = classify_for_correction(x, o.nits_scale);
        if (c)
            a.sky = *c;
        else
            a.sky_error = c.error().message;
    } else {
        a.sky_error = "not classified";
    }
    if (a.sky) {
        if (a.has_sun) a.model = daylight_model_target(a.sky->sky_class, a.sun_elevation_deg * kRadPerDeg, o.day_of_year);
        a.required_dynamic_range = a.sky->sky_class == SkyClass::Clear          ? 1e6
                                   : a.sky->sky_class == SkyClass::PartlyCloudy ? 1e5
                                                                               : 0;
    } else if (a.has_sun) {
        a.required_dynamic_range = 1e6;  // unknown class with a sun: hold it to the clear-sky need
    }
    a.sun_underestimated = a.has_sun && a.model.correct && a.found_ratio < 0.5 * a.model.ratio;
}

// Verdict: blocking reasons, reasons a sun correction fixes, and the background check.
void set_verdict(HdriAnalysis& a) {
    std::vector<std::string> block, fixable, notes;
    const std::string cls = a.sky ? str(to_string(a.sky->sky_class), " (CIE type ", a.sky->best_type, ")") : "unknown";
    if (!a.has_sun) {
        block.push_back(a.sky && a.sky->sky_class == SkyClass::Overcast
                            ? "no sun found; the sky is " + cls + ", light it as an overcast sky"
                            : "no sun found (sky " + cls + ")");
    } else {
        if (a.sky && a.sky->sky_class == SkyClass::Overcast)
            block.push_back("a bright source was found but the sky fits " + cls + ": no daylight model applies to it");
        // A short dynamic range is a defect when it comes with a weak sun (the clipped sun is
        // why it is short, and the correction restores both); with a sun that already meets
        // the model it is only noted: the light is right even if the rule of thumb is missed.
        if (a.required_dynamic_range > 0 && a.dynamic_range < a.required_dynamic_range) {
            const std::string dr = str("dynamic range ", fmt(a.dynamic_range), " < ", fmt(a.required_dynamic_range),
                                       " needed for a ", a.sky ? to_string(a.sky->sky_class) : "sunny", " sky");
            if (a.sun_underestimated || !a.model.correct)
                fixable.push_back(dr + " (sun clipped)");
            else
                notes.push_back(dr + ", but the sun meets the model");
        }
        if (a.sun_underestimated)
            fixable.push_back(str("sun underestimated: E_sun:E_sky ", fmt(a.found_ratio), " vs ", fmt(a.model.ratio), " (",
                                  a.model.model, " at ", fmt(a.sun_elevation_deg, "%.1f"), "°)"));
    }
    a.reasons = block;
    a.reasons.insert(a.reasons.end(), fixable.begin(), fixable.end());
    a.fit_after_correction = block.empty();
    a.fit_for_sunlight = block.empty() && fixable.empty();
    if (!block.empty())
        a.verdict = "not fit for sunlight simulation: " + join(a.reasons, "; ");
    else if (!fixable.empty())
        a.verdict = "fit for sunlight simulation after sun correction (hdri extract --sun-ratio model): " + join(fixable, "; ");
    else
        a.verdict = str("fit for sunlight simulation: sun at ", fmt(a.sun_elevation_deg, "%.1f"), "°, E_sun:E_sky ",
                        fmt(a.found_ratio), a.model.correct ? " (model " + fmt(a.model.ratio) + ")" : std::string(),
                        ", dynamic range ", fmt(a.dynamic_range));
    for (const std::string& n : notes) {
        a.reasons.push_back("note: " + n);
        a.verdict += "; note: " + n;
    }
    if (a.resolution && !a.resolution->sufficient) {
        const std::string r = str("too coarse as the background of a ", a.resolution->view.fov_h_deg, "x",
                                  a.resolution->view.fov_v_deg, "° view at ", a.resolution->view.width, "x",
                                  a.resolution->view.height, ": needs ", a.resolution->needed_width, "x",
                                  a.resolution->needed_height, ", has ", a.width, "x", a.height, " (use a backplate)");
        a.reasons.push_back(r);
        a.verdict += "; " + r;
    }
}

}  // namespace

Result<HdriAnalysis> analyze_hdri(const HdrImage& image, const HdriAnalysisOptions& o, ExtractionResult* extraction_out) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!(o.nits_scale > 0 && std::isfinite(o.nits_scale)))
        return unexpected(ErrorCode::InvalidArgument, str("HDRI analysis: nits scale ", o.nits_scale, " must be > 0"));
    if (o.day_of_year < 1 || o.day_of_year > 366)
        return unexpected(ErrorCode::InvalidArgument, str("HDRI analysis: day of year ", o.day_of_year, " is outside 1–366"));
    BRDFKIT_TRY(image.validate());
    HdriAnalysis a;
    set_luminance(a, image, o.nits_scale);
    auto x = extract_bright_sources(image, o.extraction);
    if (!x) return x.error();
    set_sources(a, *x, o.nits_scale);
    set_sky(a, *x, o);
    if (o.view) {
        auto r = check_resolution(image.width, *o.view);
        if (!r) return r.error();
        a.resolution = *r;
    }
    set_verdict(a);
    if (extraction_out) *extraction_out = std::move(*x);
    a.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    kLog.debug("HDRI analysis: " + a.verdict);
    return a;
}

std::string HdriAnalysis::to_text() const {
    std::string s;
    auto line = [&](const std::string& l) { s += l + "\n"; };
    line(str("image ", width, "x", height, "; ", nits_rule));
    line(str("luminance cd/m²: min ", fmt(min_cd_m2), ", median ", fmt(median_cd_m2), ", max ", fmt(max_cd_m2),
             nonfinite ? str(", ", nonfinite, " non-finite pixels") : std::string(),
             negative ? str(", ", negative, " negative") : std::string()));
    line(str("dynamic range ", fmt(dynamic_range), " (values below 1 cd/m² count as 1)",
             required_dynamic_range > 0 ? ", needed " + fmt(required_dynamic_range) : std::string()));
    line(str("sources: ", sources.size(), " (", sources_below_floor, " candidate regions below the energy floor)"));
    for (size_t i = 0; i < sources.size(); ++i) {
        const BrightSource& b = sources[i];
        line(str("  #", i, i == 0 && has_sun ? " sun" : "", ": elevation ", fmt(b.elevation_deg, "%.2f"), "°, azimuth ",
                 fmt(b.azimuth_deg, "%.2f"), "° (u ", fmt(b.u_deg, "%.1f"), "°), E_perp ", fmt(b.irradiance_y * nits_scale),
                 " lx, radius ", fmt(b.angular_radius_rad / kRadPerDeg, "%.2f"), "°, ", b.pixel_count, " px",
                 b.hit_max_radius ? ", reached the max radius" : ""));
    }
    if (has_sun)
        line(str("E_sun : E_sky = ", fmt(e_sun_lux), " : ", fmt(e_sky_lux), " lx = ", fmt(found_ratio),
                 model.correct ? str("; model ", fmt(model.ratio), " (", model.model, ")") : "; " + model.model,
                 sun_underestimated ? " — sun underestimated" : ""));
    else
        line(str("no sun; E_sky = ", fmt(e_sky_lux), " lx"));
    if (sky)
        line(str("sky: CIE type ", sky->best_type, " (", to_string(sky->sky_class), "), fit error ", fmt(sky->best_error),
                 "; runner-up type ", sky->runner_up_type, " (", fmt(sky->runner_up_error), ")"));
    else
        line("sky: not classified (" + sky_error + ")");
    if (resolution)
        line(str("resolution: the ", resolution->view.fov_h_deg, "x", resolution->view.fov_v_deg, "° view at ",
                 resolution->view.width, "x", resolution->view.height, " needs ", fmt(resolution->needed_px_per_deg),
                 " px/° = ", resolution->needed_width, "x", resolution->needed_height, "; the panorama has ",
                 fmt(resolution->have_px_per_deg), " px/° — ", resolution->sufficient ? "sufficient" : "insufficient"));
    line("verdict: " + verdict);
    return s;
}

std::string HdriAnalysis::to_json() const {
    using nlohmann::json;
    json src = json::array();
    for (const BrightSource& b : sources)
        src.push_back({{"elevation_deg", b.elevation_deg},
                       {"azimuth_deg", b.azimuth_deg},
                       {"u_deg", b.u_deg},
                       {"direction", {b.direction.x, b.direction.y, b.direction.z}},
                       {"irradiance_perp_lux", b.irradiance_y * nits_scale},
                       {"irradiance_rgb", {b.irradiance.r, b.irradiance.g, b.irradiance.b}},
                       {"horizontal_lux", b.horizontal_y * nits_scale},
                       {"angular_radius_deg", b.angular_radius_rad / kRadPerDeg},
                       {"pixels", b.pixel_count},
                       {"peak_cd_m2", b.peak_y_value * nits_scale},
                       {"segment", b.segment},
                       {"hit_max_radius", b.hit_max_radius}});
    json seg = json::array();
    for (const SegmentStats& g : segments)
        seg.push_back({{"index", g.index},
                       {"u_deg", {g.u0_deg, g.u1_deg}},
                       {"elevation_deg", {g.elevation0_deg, g.elevation1_deg}},
                       {"mean_cd_m2", g.mean * nits_scale},
                       {"sky_mean_cd_m2", g.sky_mean * nits_scale},
                       {"max_cd_m2", g.max * nits_scale},
                       {"peak_threshold_cd_m2", g.peak_threshold * nits_scale},
                       {"member_threshold_cd_m2", g.member_threshold * nits_scale}});
    json j{{"width", width},
           {"height", height},
           {"nits_scale", nits_scale},
           {"nits_rule", nits_rule},
           {"luminance_cd_m2", {{"min", min_cd_m2}, {"median", median_cd_m2}, {"max", max_cd_m2}}},
           {"nonfinite_pixels", nonfinite},
           {"negative_pixels", negative},
           {"dynamic_range", dynamic_range},
           {"required_dynamic_range", required_dynamic_range},
           {"segments", seg},
           {"sources", src},
           {"sources_below_floor", sources_below_floor},
           {"has_sun", has_sun},
           {"e_sun_lux", e_sun_lux},
           {"e_sky_lux", e_sky_lux},
           {"found_ratio", found_ratio},
           {"model", {{"name", model.model}, {"applies", model.correct}, {"ratio", model.ratio}}},
           {"sun_underestimated", sun_underestimated},
           {"fit_for_sunlight", fit_for_sunlight},
           {"fit_after_correction", fit_after_correction},
           {"verdict", verdict},
           {"reasons", reasons},
           {"seconds", seconds}};
    if (has_sun) j["sun"] = {{"elevation_deg", sun_elevation_deg}, {"azimuth_deg", sun_azimuth_deg}, {"u_deg", sun_u_deg}};
    if (sky) {
        j["sky"] = {{"best_type", sky->best_type},
                    {"class", to_string(sky->sky_class)},
                    {"error", sky->best_error},
                    {"runner_up_type", sky->runner_up_type},
                    {"runner_up_error", sky->runner_up_error}};
    } else {
        j["sky"] = {{"error", sky_error}};
    }
    if (resolution)
        j["resolution"] = {{"view_fov_deg", {resolution->view.fov_h_deg, resolution->view.fov_v_deg}},
                           {"view_resolution", {resolution->view.width, resolution->view.height}},
                           {"needed_px_per_deg", resolution->needed_px_per_deg},
                           {"have_px_per_deg", resolution->have_px_per_deg},
                           {"needed", {resolution->needed_width, resolution->needed_height}},
                           {"sufficient", resolution->sufficient}};
    return j.dump(2);
}

namespace {

// The overlay's background: the map box-filtered by k × k (non-finite and negative pixels as
// 0) to at most max_width columns, and the exposure that puts the median luminance of its
// upper half at 0.18.
struct OverlayThumbnail {
    HdrImage image;
    int k = 1;
    double exposure_ev = 0;
};

OverlayThumbnail overlay_thumbnail(const HdrImage& image, int max_width) {
    OverlayThumbnail t;
    const int k = max_width > 0 ? std::max(1, (image.width + max_width - 1) / max_width) : 1;
    const int w = std::max(1, image.width / k), h = std::max(1, image.height / k);
    HdrImage small(w, h);
    std::vector<double> upper;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double acc[3] = {0, 0, 0};
            int n = 0;
            for (int yy = y * k; yy < std::min(image.height, (y + 1) * k); ++yy)
                for (int xx = x * k; xx < std::min(image.width, (x + 1) * k); ++xx) {
                    for (int c = 0; c < 3; ++c) {
                        const float v = image.at(xx, yy, c);
                        acc[c] += std::isfinite(v) && v > 0 ? v : 0.0;
                    }
                    ++n;
                }
            for (int c = 0; c < 3; ++c) small.at(x, y, c) = float(acc[c] / std::max(n, 1));
            if (y < h / 2) upper.push_back(0.2126 * acc[0] / n + 0.7152 * acc[1] / n + 0.0722 * acc[2] / n);
        }
    const double median = upper.empty() ? 1 : upper_median(std::move(upper));
    t.image = std::move(small);
    t.k = k;
    t.exposure_ev = median > 0 ? std::log2(0.18 / median) : 0;
    return t;
}

// Draws on the thumbnail `mat` (BGR, 1/k of a map `image_width` wide): the source regions in
// red, the segment grid with each segment's mean in cd/m², and a circle (3× the angular
// radius) with a label for each source, the sun's in yellow.
void draw_analysis(cv::Mat& mat, const HdriAnalysis& a, int image_width, int k) {
    const int w = mat.cols, h = mat.rows;
    for (const BrightSource& b : a.sources)
        for (const int64_t p : b.pixels) {
            const int x = int(p % image_width) / k, y = int(p / image_width) / k;
            if (x < w && y < h) mat.at<cv::Vec3b>(y, x) = cv::Vec3b(0, 0, 255);
        }
    const cv::Scalar white(255, 255, 255), yellow(0, 255, 255), red(0, 0, 255);
    const int thick = std::max(1, w / 1024);
    for (int i = 1; i < kSegmentsAzimuth; ++i) {
        const int x = int(std::lround(double(w) * i / kSegmentsAzimuth));
        cv::line(mat, {x, 0}, {x, h / 2}, white, thick);
    }
    cv::line(mat, {0, h / 4}, {w - 1, h / 4}, white, thick);
    cv::line(mat, {0, h / 2}, {w - 1, h / 2}, white, thick);
    const double font = std::max(0.3, w / 2800.0);
    for (const SegmentStats& g : a.segments) {
        const int x = int(w * g.u0_deg / 360.0) + 4 * thick;
        const int y = int(h * (90.0 - g.elevation1_deg) / 180.0) + int(14 * font / 0.4);
        // Dark outline first, so the label reads on bright cloud as on dark ground.
        cv::putText(mat, fmt(g.mean * a.nits_scale), {x, y}, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0), 3,
                    cv::LINE_AA);
        cv::putText(mat, fmt(g.mean * a.nits_scale), {x, y}, cv::FONT_HERSHEY_SIMPLEX, font, white, 1, cv::LINE_AA);
    }
    for (size_t i = 0; i < a.sources.size(); ++i) {
        const BrightSource& b = a.sources[i];
        auto [u, v] = equirect_uv(b.direction);
        const cv::Point c(int(u * w), int(v * h));
        const int r = std::max(8 * thick, int(std::lround(b.angular_radius_rad / kRadPerDeg * w / 360.0 * 3)));
        const bool sun = i == 0 && a.has_sun;
        cv::circle(mat, c, r, sun ? yellow : red, thick + 1, cv::LINE_AA);
        cv::putText(mat, sun ? "sun" : "#" + std::to_string(i), {c.x + r + 2, c.y - r}, cv::FONT_HERSHEY_SIMPLEX, font,
                    sun ? yellow : red, 1, cv::LINE_AA);
    }
}

}  // namespace

Result<void> write_analysis_overlay(const HdrImage& image, const HdriAnalysis& a, const std::filesystem::path& file,
                                    int max_width) {
    BRDFKIT_TRY(image.validate());
    const OverlayThumbnail thumb = overlay_thumbnail(image, max_width);
    const int w = thumb.image.width, h = thumb.image.height;
    ToneMapOptions tm;
    tm.exposure_ev = thumb.exposure_ev;
    const std::vector<uint8_t> rgb = tone_map_srgb8(thumb.image, tm);
    try {
        cv::Mat mat(h, w, CV_8UC3);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const uint8_t* p = &rgb[(size_t(y) * size_t(w) + size_t(x)) * 3];
                mat.at<cv::Vec3b>(y, x) = cv::Vec3b(p[2], p[1], p[0]);
            }
        draw_analysis(mat, a, image.width, thumb.k);
        std::vector<uint8_t> drawn(rgb.size());
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const cv::Vec3b& bgr = mat.at<cv::Vec3b>(y, x);
                uint8_t* p = &drawn[(size_t(y) * size_t(w) + size_t(x)) * 3];
                p[0] = bgr[2], p[1] = bgr[1], p[2] = bgr[0];
            }
        return write_png(drawn, w, h, file);
    } catch (const cv::Exception& e) {
        return unexpected(ErrorCode::Io, "cannot write the overlay " + file.string() + ": OpenCV: " + e.what());
    }
}

}  // namespace brdfkit
