// describe.cpp — describe_file: the dispatch by file kind, the describers of the data files
// (tables, MERL files, images, sample sets and imports) and the text rendering of the facts.
#include "describe.h"

#include "describe_kinds.h"
#include "file_kind.h"

#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/ldr_image.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/render/render_output.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

namespace brdfkit::cli {

double round_to(double v, int digits) {
    if (!std::isfinite(v) || v == 0) return v;
    const double scale = std::pow(10.0, digits - 1 - int(std::floor(std::log10(std::abs(v)))));
    return std::round(v * scale) / scale;
}

namespace {

nlohmann::json describe_table(const BrdfTable& t, const std::filesystem::path& file) {
    nlohmann::json j;
    j["file"] = file.string();
    const bool log = t.interpolation() == TableInterpolation::Log;
    j["kind"] = log ? "brdfkit BRDF table (.bkt v2)" : "brdfkit BRDF table (.bkt v1)";
    j["interpolation"] = to_string(t.interpolation());
    const TableGrid& g = t.grid();
    auto axis = [](const TableAxis& a) {
        return nlohmann::json{{"nodes", a.count},
                              {"max_deg", round_to(a.max_rad * kDegPerRad, 6)},
                              {"warp", a.warp == AxisWarp::Square ? "square (angle = max*u^2)" : "linear"},
                              {"first_step_deg", round_to(a.node(1) * kDegPerRad, 4)}};
    };
    j["grid"] = {{"sigma", axis(g.sigma)}, {"vartheta", axis(g.vartheta)}, {"phi", axis(g.phi)}};
    j["units"] = "1/sr (BRDF, no cosine factor)";
    nlohmann::json bands = nlohmann::json::object();
    for (int b = 0; b < t.band_count(); ++b) {
        const BrdfTable::Stats s = t.stats(b);
        nlohmann::json band = {{"min", round_to(s.min, 5)}, {"max", round_to(s.max, 5)}, {"mean", round_to(s.mean, 5)}};
        if (t.bands()[size_t(b)].center_nm > 0) band["center_nm"] = t.bands()[size_t(b)].center_nm;
        bands[t.bands()[size_t(b)].name] = band;
    }
    j["bands"] = bands;
    j["domain"] = "cos(theta_o) >= 0; values at " + std::to_string(g.node_count() - t.stats(0).nodes_in_domain) +
                  " of " + std::to_string(g.node_count()) + " nodes lie outside and are extrapolated";
    j["provenance"] = t.metadata();
    return j;
}

nlohmann::json describe_merl(const MerlBrdf& m, const std::filesystem::path& file, MerlPositions positions) {
    const MerlBrdf::Stats s = m.stats();
    nlohmann::json j;
    j["file"] = file.string();
    j["kind"] = "MERL binary BRDF";
    j["bins"] = "90 theta_h (sqrt-warped) x 90 theta_d x 180 phi_d";
    j["measured_bins"] = s.measured_bins;
    j["unmeasured_bins"] = kMerlBins - s.measured_bins;
    j["units"] = "1/sr after the channel scales 1/1500, 1.15/1500, 1.66/1500";
    const char* names[3] = {"r", "g", "b"};
    for (int c = 0; c < 3; ++c) j["bands"][names[c]] = {{"max", round_to(s.max[c], 5)}, {"mean", round_to(s.mean[c], 5)}};
    j["bin_positions"] = std::string(to_string(positions)) +
                         (positions == MerlPositions::Center
                              ? " (a value stands for its bin's centre; use --merl-positions edge for files "
                                "written at the lower bin edges, as libbsdf reads them)"
                              : " (a value stands for its bin's lower edge, as libbsdf reads MERL files)");
    return j;
}

nlohmann::json describe_hdr(const HdrImage& img, const std::filesystem::path& file, double nits_per_unit) {
    const LuminanceStats s = luminance_stats(img);
    nlohmann::json j;
    j["file"] = file.string();
    j["kind"] = std::string("HDR image (") + to_string(img.source.format) + ")";
    j["width"] = img.width;
    j["height"] = img.height;
    j["channels"] = img.channels == 4 ? "RGBA" : "RGB";
    j["compression"] = img.source.compression;
    j["pixel_type"] = img.source.pixel_type;
    if (img.source.format == HdrFormat::Radiance) {
        j["exposure"] = img.source.exposure;
        j["orientation"] = img.source.orientation;
    }
    j["luminance"] = {{"definition", "Rec.709 Y = 0.2126 R + 0.7152 G + 0.0722 B, file units"},
                      {"min", round_to(s.min, 5)},
                      {"max", round_to(s.max, 5)},
                      {"mean", round_to(s.mean, 5)},
                      {"median", round_to(s.median, 5)},
                      {"nonfinite_pixels", s.nonfinite},
                      {"negative_pixels", s.negative}};
    const double floor_units = 1.0 / nits_per_unit;  // 1 cd/m² in file units
    const double dr = s.max > 0 ? std::max(s.max, floor_units) / std::max(s.min, floor_units) : 1.0;
    j["dynamic_range"] = {{"max_over_min", round_to(dr, 4)},
                          {"log10", round_to(std::log10(dr), 4)},
                          {"assumption", "cd/m2 = " + std::to_string(nits_per_unit) +
                                             " x Y; values below 1 cd/m2 count as 1 (docs/daylight.md)"}};
    if (img.width == 2 * img.height && s.max_x >= 0) {
        const Vec3d d = equirect_direction((s.max_x + 0.5) / img.width, (s.max_y + 0.5) / img.height);
        j["equirect"] = {{"layout", "2:1 lat-long (docs/equirect.md)"},
                         {"brightest_pixel_elevation_deg", round_to(90 - spherical_theta(d) * kDegPerRad, 4)},
                         {"brightest_pixel_azimuth_deg", round_to(spherical_phi(d) * kDegPerRad, 4)},
                         {"pixel_size_deg", round_to(360.0 / img.width, 4)}};
    }
    // How a brdfkit render was made (spp, seed, scene, threads, ranks, ...), as its EXR records it.
    if (img.source.format == HdrFormat::OpenExr)
        if (auto meta = read_render_exr_metadata(file); meta && !meta->empty()) {
            nlohmann::json r = nlohmann::json::object();
            for (const auto& [key, value] : *meta) r[key] = value;
            j["render"] = r;
        }
    return j;
}

}  // namespace

nlohmann::json describe_samples(const SampleSet& set, const std::filesystem::path& file, const std::string& kind) {
    nlohmann::json j;
    j["file"] = file.string();
    j["kind"] = kind;
    j["samples"] = set.samples.size();
    std::string names;
    for (size_t b = 0; b < set.bands.size(); ++b) names += (b ? "," : "") + set.bands[b].name;
    j["band_count"] = set.bands.size();
    j["bands"] = names;
    j["units"] = "f in 1/sr (BRDF, no cosine factor); angles in degrees";
    std::set<double> incidences;
    double min_to = 1e300, max_to = -1e300, max_vartheta = 0;
    std::vector<double> fmin(set.bands.size(), 1e300), fmax(set.bands.size(), -1e300);
    int64_t with_u = 0;
    for (const Sample& s : set.samples) {
        incidences.insert(std::round(s.theta_i_deg * 1000) / 1000);
        min_to = std::min(min_to, s.theta_o_deg);
        max_to = std::max(max_to, s.theta_o_deg);
        max_vartheta = std::max(max_vartheta, s.vartheta_deg);
        for (size_t b = 0; b < s.f.size(); ++b) {
            fmin[b] = std::min(fmin[b], s.f[b]);
            fmax[b] = std::max(fmax[b], s.f[b]);
        }
        if (!s.u.empty() && std::isfinite(s.u[0])) ++with_u;
    }
    if (!set.samples.empty()) {
        j["geometry"] = {{"distinct_theta_i", incidences.size()},
                         {"theta_i_range_deg", {round_to(*incidences.begin(), 5), round_to(*incidences.rbegin(), 5)}},
                         {"theta_o_range_deg", {round_to(min_to, 5), round_to(max_to, 5)}},
                         {"max_vartheta_deg", round_to(max_vartheta, 5)}};
        nlohmann::json values = nlohmann::json::object();
        for (size_t b = 0; b < set.bands.size(); ++b)
            values[set.bands[b].name] = {round_to(fmin[b], 5), round_to(fmax[b], 5)};
        j["f_range_per_band"] = values;
        j["samples_with_uncertainty"] = with_u;
    }
    j["metadata"] = set.metadata;
    return j;
}

namespace {

Result<nlohmann::json> describe_table_file(const std::filesystem::path& file) {
    auto table = read_brdf_table(file);
    if (!table) return table.error();
    return describe_table(*table, file);
}

Result<nlohmann::json> describe_merl_file(const std::filesystem::path& file, MerlPositions positions) {
    auto merl = read_merl(file);
    if (!merl) return merl.error();
    return describe_merl(*merl, file, positions);
}

Result<nlohmann::json> describe_hdr_file(const std::filesystem::path& file, double nits_per_unit) {
    auto img = read_hdr_image(file);
    if (!img) return img.error();
    return describe_hdr(*img, file, nits_per_unit);
}

// A PNG or JPEG (a render's --png, an overlay, a backplate): its size and, decoded to linear
// light, the luminance the pixels stand for relative to the display's white.
Result<nlohmann::json> describe_ldr_file(const std::filesystem::path& file) {
    auto img = read_ldr_image(file);
    if (!img) return img.error();
    const LuminanceStats s = luminance_stats(*img);
    nlohmann::json j;
    j["file"] = file.string();
    j["kind"] = lower_extension(file) == "png" ? "PNG image (8-bit sRGB)" : "JPEG image (8-bit sRGB)";
    j["width"] = img->width;
    j["height"] = img->height;
    j["luminance"] = {{"definition", "Rec.709 Y of the sRGB-decoded linear values, display white = 1"},
                      {"min", round_to(s.min, 5)},
                      {"max", round_to(s.max, 5)},
                      {"mean", round_to(s.mean, 5)},
                      {"median", round_to(s.median, 5)}};
    return j;
}

Result<nlohmann::json> describe_sample_file(const std::filesystem::path& file) {
    SampleReadReport report;
    auto set = read_sample_set(file, &report);
    if (!set) return set.error();
    nlohmann::json j = describe_samples(*set, file, "brdfkit sample set (v1)");
    if (report.dropped_torn_row) j["torn_last_row_dropped"] = report.torn_row_reason;
    return j;
}

Result<nlohmann::json> describe_measured_file(const std::filesystem::path& file) {
    auto set = read_measured(file);
    if (!set) return set.error();
    return describe_samples(*set, file, "measured BRDF data (" + set->metadata.value("source_format", std::string("?")) + ")");
}

// One line naming the file and what info reads, for a file of no kind it knows.
Error unrecognised(const std::filesystem::path& file) {
    std::error_code ec;
    if (!std::filesystem::exists(file, ec)) return Error{ErrorCode::NotFound, file.string() + ": no such file"};
    if (std::filesystem::is_directory(file, ec))
        return Error{ErrorCode::Unsupported, file.string() + ": a folder, but neither a capture session (no "
                                                             "session.json) nor a report folder (no index.html)"};
    return Error{ErrorCode::Unsupported,
                 file.string() + ": unrecognised file (expected .bkt, MERL .binary, .exr/.hdr, PNG/JPEG, "
                                 ".samples.csv, Cornell .brdf, ALTA .alta/.dat, ASTM .astm, a plan, a scene or "
                                 "lights JSON, a session or report folder, a .bkfilm checkpoint, a batch fit "
                                 "manifest or a geometry list; docs/formats.md)"};
}

}  // namespace

Result<nlohmann::json> describe_file(const std::filesystem::path& file, const DescribeOptions& options) {
    switch (sniff_file_kind(file)) {
        case FileKind::BrdfTable: return describe_table_file(file);
        case FileKind::Merl: return describe_merl_file(file, options.merl_positions);
        case FileKind::HdrImage: return describe_hdr_file(file, options.nits_per_unit);
        case FileKind::LdrImage: return describe_ldr_file(file);
        case FileKind::SampleSet: return describe_sample_file(file);
        case FileKind::MeasuredData: return describe_measured_file(file);
        case FileKind::Plan: return describe_plan_file(file);
        case FileKind::Session: return describe_session(file);
        case FileKind::ReportFolder: return describe_report_folder(file);
        case FileKind::Scene: return describe_scene_file(file);
        case FileKind::Lights: return describe_lights_file(file);
        case FileKind::Film: return describe_film_file(file);
        case FileKind::FitManifest: return describe_fit_manifest(file);
        case FileKind::GeometryList: return describe_geometry_list(file);
        case FileKind::Unknown: break;
    }
    return unrecognised(file);
}

std::string render_text(const nlohmann::json& facts, int indent) {
    std::ostringstream os;
    const std::string pad(size_t(indent), ' ');
    for (auto it = facts.begin(); it != facts.end(); ++it) {
        const nlohmann::json& v = it.value();
        if (v.is_object() && !v.empty()) {
            os << pad << it.key() << ":\n" << render_text(v, indent + 2);
        } else if (v.is_array() && !v.empty() && v[0].is_object()) {
            os << pad << it.key() << ":\n";
            for (const nlohmann::json& item : v) {
                os << pad << "  -";
                for (auto f = item.begin(); f != item.end(); ++f)
                    os << " " << f.key() << "=" << (f.value().is_string() ? f.value().get<std::string>() : f.value().dump());
                os << "\n";
            }
        } else if (v.is_array() && v.empty()) {
            os << pad << it.key() << ": (none)\n";
        } else if (v.is_array()) {
            os << pad << it.key() << ": ";
            for (size_t k = 0; k < v.size(); ++k) os << (k ? ", " : "") << (v[k].is_string() ? v[k].get<std::string>() : v[k].dump());
            os << "\n";
        } else {
            os << pad << it.key() << ": " << (v.is_string() ? v.get<std::string>() : v.dump()) << "\n";
        }
    }
    return os.str();
}

}  // namespace brdfkit::cli
