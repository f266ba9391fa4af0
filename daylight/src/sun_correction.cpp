// sun_correction.cpp — scaling the extracted sun to a target sun : sky ratio (sun_correction.h).
#include <brdfkit/daylight/sun_correction.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/statistics.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>

namespace brdfkit {

namespace {

const Logger kLog("daylight");

bool parse_positive(std::string_view s, double& out) {
    // std::from_chars for double is in libstdc++ 11+; it does not accept leading '+' or spaces.
    const char* end = s.data() + s.size();
    auto [p, ec] = std::from_chars(s.data(), end, out);
    return ec == std::errc() && p == end && std::isfinite(out) && out > 0;
}

}  // namespace

std::string SunRatioSpec::to_string() const {
    switch (mode) {
        case SunRatioMode::None: return "none";
        case SunRatioMode::Model: return "model";
        case SunRatioMode::Fixed: return str("fixed:", fixed_ratio);
        case SunRatioMode::Measured: return str("measured:", direct_normal, ",", diffuse_horizontal);
    }
    return "?";
}

Result<SunRatioSpec> parse_sun_ratio(std::string_view text) {
    SunRatioSpec s;
    auto bad = [&](const char* what) {
        return unexpected(ErrorCode::InvalidArgument,
                          str("sun ratio '", text, "': ", what,
                              " (expected none, model, fixed:K with K > 0, or measured:DNI,DHI with both > 0)"));
    };
    if (text == "none") {
        s.mode = SunRatioMode::None;
    } else if (text == "model") {
        s.mode = SunRatioMode::Model;
    } else if (text.rfind("fixed:", 0) == 0) {
        s.mode = SunRatioMode::Fixed;
        if (!parse_positive(text.substr(6), s.fixed_ratio)) return bad("K is not a positive number");
    } else if (text.rfind("measured:", 0) == 0) {
        s.mode = SunRatioMode::Measured;
        const std::string_view rest = text.substr(9);
        const size_t comma = rest.find(',');
        if (comma == std::string_view::npos) return bad("needs two values separated by a comma");
        if (!parse_positive(rest.substr(0, comma), s.direct_normal)) return bad("DNI is not a positive number");
        if (!parse_positive(rest.substr(comma + 1), s.diffuse_horizontal)) return bad("DHI is not a positive number");
    } else {
        return bad("unknown mode");
    }
    return s;
}

std::string SunCorrectionReport::to_string() const {
    const std::string cls = sky_class ? brdfkit::to_string(*sky_class) : "unknown";
    if (!has_sun) return str("sun correction (", ratio_spec, "): no sun, nothing applied; sky class ", cls);
    return str("sun correction (", ratio_spec, "): sky class ", cls, ", model ", model, ", sun elevation ",
               sun_elevation_deg, "°, target E_sun:E_sky ", target_ratio, ", found ", found_ratio, ", factor ", factor,
               applied ? "" : " (not applied)", note.empty() ? "" : "; " + note);
}

std::string SunCorrectionReport::to_json() const {
    nlohmann::json j{{"ratio_spec", ratio_spec},
                     {"has_sun", has_sun},
                     {"applied", applied},
                     {"warned", warned},
                     {"sky_class", sky_class ? brdfkit::to_string(*sky_class) : "unknown"},
                     {"model", model},
                     {"target_ratio", target_ratio},
                     {"found_ratio", found_ratio},
                     {"factor", factor},
                     {"sun_elevation_deg", sun_elevation_deg},
                     {"e_sun_y", e_sun_y},
                     {"e_sky_y", e_sky_y},
                     {"note", note}};
    return j.dump();
}

double sky_horizontal_y(const ExtractionResult& x, int sun_index) {
    double e = map_irradiance_y(x.clipped, {0, 0, 1});
    for (size_t i = 0; i < x.sources.size(); ++i)
        if (int(i) != sun_index) e += x.sources[i].horizontal_y;
    return e;
}

double extracted_sun_ratio(const ExtractionResult& x) {
    if (x.sources.empty()) return 0;
    const double e_sky = sky_horizontal_y(x, 0);
    return e_sky > 0 ? x.sources[0].horizontal_y / e_sky : 0;
}

HdrImage saturate_channels(const HdrImage& image, float level) {
    HdrImage out = image;
    for (float& v : out.pixels) v = std::min(v, level);
    return out;
}

Result<float> saturation_level_for_ratio(const HdrImage& image, double ratio, const ExtractionOptions& options) {
    if (!(ratio > 0))
        return unexpected(ErrorCode::InvalidArgument, str("saturation level: E_sun : E_sky ", ratio, " must be > 0"));
    if (image.pixels.empty()) return unexpected(ErrorCode::InvalidArgument, "saturation level: the image is empty");
    double lo = std::max(double(upper_median(image.pixels)), 1e-30);
    double hi = std::max(double(*std::max_element(image.pixels.begin(), image.pixels.end())), lo);
    for (int i = 0; i < 24; ++i) {
        const double level = std::sqrt(lo * hi);
        auto x = extract_bright_sources(saturate_channels(image, float(level)), options);
        if (!x) return x.error();
        (extracted_sun_ratio(*x) < ratio ? lo : hi) = level;
    }
    return float(hi);
}

Result<SunCorrectionReport> correct_sun(ExtractionResult& x, std::optional<SkyClass> sky_class,
                                        const SunCorrectionOptions& o) {
    if (o.day_of_year < 1 || o.day_of_year > 366)
        return unexpected(ErrorCode::InvalidArgument, str("sun correction: day of year ", o.day_of_year, " is outside 1–366"));
    if (!(o.warn_factor > 1))
        return unexpected(ErrorCode::InvalidArgument, str("sun correction: warn factor ", o.warn_factor, " must be > 1"));
    SunCorrectionReport r;
    r.ratio_spec = o.ratio.to_string();
    r.sky_class = sky_class;
    r.has_sun = !x.sources.empty() && x.sources[0].elevation_deg > 0 && x.sources[0].horizontal_y > 0;
    if (!r.has_sun) {
        r.note = "no sun above the horizon was extracted";
        return r;
    }
    BrightSource& sun = x.sources[0];
    r.sun_elevation_deg = sun.elevation_deg;
    r.e_sun_y = sun.horizontal_y;
    r.e_sky_y = sky_horizontal_y(x, 0);
    r.found_ratio = r.e_sky_y > 0 ? r.e_sun_y / r.e_sky_y : 0.0;
    const double h = sun.elevation_deg * kRadPerDeg;
    SunSkyTarget target;
    switch (o.ratio.mode) {
        case SunRatioMode::None:
            r.model = "none";
            r.note = "no correction asked for";
            return r;
        case SunRatioMode::Fixed:
            target.correct = true;
            target.ratio = o.ratio.fixed_ratio;
            target.model = "fixed";
            break;
        case SunRatioMode::Model:
            if (!sky_class) {
                r.model = "model";
                r.note = "the sky class is unknown (classification failed), so no model applies";
                return r;
            }
            target = daylight_model_target(*sky_class, h, o.day_of_year);
            break;
        case SunRatioMode::Measured:
            target = measured_target(o.ratio.direct_normal, o.ratio.diffuse_horizontal, h);
            break;
    }
    r.model = target.model;
    r.target_ratio = target.ratio;
    if (!target.correct) {
        r.note = "the model asks for no correction";
        return r;
    }
    if (!(r.e_sky_y > 0)) {
        r.note = "the sky is black, so no ratio can be met";
        return r;
    }
    const double f = target.ratio * r.e_sky_y / r.e_sun_y;
    if (!(f > 1)) {
        r.note = str("the sun is already ", 1 / f, "× stronger than the target: left alone");
        return r;
    }
    if (f > o.warn_factor) {
        r.warned = true;
        r.note = str("boost ", f, "× is above ", o.warn_factor, "×: the HDRI is probably a low-dynamic-range photo");
        kLog.warning("sun correction: " + r.note);
    }
    r.factor = f;
    r.applied = true;
    sun.irradiance = {sun.irradiance.r * f, sun.irradiance.g * f, sun.irradiance.b * f};
    sun.irradiance_y *= f;
    sun.excess_sum_y *= f;
    sun.horizontal_y *= f;
    kLog.info(r.to_string());
    return r;
}

Result<SkyClassification> classify_for_correction(const ExtractionResult& x, double nits_scale) {
    const bool sun = !x.sources.empty() && x.sources[0].elevation_deg > 0;
    const double exclude = sun ? std::clamp(4 * x.sources[0].angular_radius_rad / kRadPerDeg, 5.0, 20.0) : 5.0;
    std::optional<Vec3d> sun_dir;
    if (sun) sun_dir = x.sources[0].direction;
    return classify_sky(x.clipped, nits_scale, sun_dir, exclude);
}

Result<SunPipelineResult> extract_and_correct(const HdrImage& image, const SunPipelineOptions& o) {
    auto x = extract_bright_sources(image, o.extraction);
    if (!x) return x.error();
    SunPipelineResult r;
    r.extraction = std::move(*x);
    std::optional<SkyClass> cls;
    if (o.correction.ratio.mode == SunRatioMode::Model) {
        auto c = classify_for_correction(r.extraction, o.nits_scale);
        if (c) {
            r.sky = *c;
            cls = c->sky_class;
        } else {
            r.sky_error = c.error().message;
            kLog.warning("sun correction: sky classification failed, no model correction: " + r.sky_error);
        }
    }
    auto rep = correct_sun(r.extraction, cls, o.correction);
    if (!rep) return rep.error();
    r.correction = *rep;
    return r;
}

}  // namespace brdfkit
