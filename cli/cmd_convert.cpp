// brdfkit convert IN OUT [--json] — by content and extension: MERL or analytic:NAME → table
// (.bkt), table or analytic:NAME → MERL (.binary), Cornell/ALTA/ASTM/sample set → sample set
// (.samples.csv), HDR ⇄ EXR. --json prints what was written as JSON instead of the text line.
#include "cli_util.h"
#include "file_kind.h"

#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/data_formats/sample_set.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cstdio>

namespace brdfkit::cli {
namespace {

// The compressions write_exr knows (ExrWriteOptions::compression in hdr_image.h).
const std::vector<std::string> kExrCompressions = {"zip", "none", "rle", "zips", "piz", "pxr24", "b44", "b44a", "dwaa",
                                                   "dwab"};

// --exr-compression: one of kExrCompressions in any case, lower-cased as write_exr reads it.
CLI::Validator exr_compression_name() {
    return CLI::Validator(
        [](std::string& name) -> std::string {
            std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return char(std::tolower(c)); });
            if (std::find(kExrCompressions.begin(), kExrCompressions.end(), name) != kExrCompressions.end()) return {};
            std::string valid;
            for (const std::string& c : kExrCompressions) valid += (valid.empty() ? "" : ", ") + c;
            return "'" + name + "' is none of " + valid;
        },
        "");
}

struct ConvertOptions {
    std::string in, out;
    std::string grid = "balanced";
    std::string merl_positions = "center";
    std::string interpolation = "log";
    std::string bands = "input";
    std::string exr_pixel = "half";
    std::string exr_compression = "zip";
    std::string rgbe_encoding = "rle";
    bool json = false;
};

// What a conversion wrote: the line the text prints after "wrote OUT: ", and the --json facts.
struct Converted {
    std::string text;
    nlohmann::json json;
};

// The --json object: the files, what was converted to what, and `facts` of the output.
nlohmann::json converted_json(const ConvertOptions& o, const char* conversion, nlohmann::json facts) {
    facts["in"] = o.in;
    facts["out"] = o.out;
    facts["conversion"] = conversion;
    return facts;
}

Result<Converted> convert_to_table(const ConvertOptions& o, MerlPositions positions) {
    auto grid = parse_table_grid(o.grid);
    if (!grid) return grid.error();
    const TableInterpolation interpolation =
        o.interpolation == "linear" ? TableInterpolation::Linear : TableInterpolation::Log;
    Result<BrdfTable> table = Error{};
    if (o.in.rfind("analytic:", 0) == 0) {
        auto brdf = make_analytic_brdf(std::string_view(o.in).substr(9));
        if (!brdf) return brdf.error();
        const AnalyticBrdf& b = **brdf;
        table = tabulate_function([&](const Vec3d& wi, const Vec3d& wo) { return b.eval(wi, wo); }, *grid,
                                  {{"source", o.in}, {"model", b.to_string()}}, progress_bar(), interpolation);
    } else {
        auto merl = read_merl(o.in);
        if (!merl) return merl.error();
        table = merl_to_table(*merl, *grid, positions, progress_bar(), interpolation);
    }
    if (!table) return table.error();
    nlohmann::json meta = table->metadata();
    meta["source_file"] = std::filesystem::path(o.in).filename().string();
    meta["tool"] = std::string("brdfkit convert ") + BRDFKIT_VERSION;
    auto with_meta = BrdfTable::create(table->grid(), table->bands(),
                                       std::vector<float>(table->values().begin(), table->values().end()), meta,
                                       table->interpolation());
    if (!with_meta) return with_meta.error();
    BRDFKIT_TRY(write_brdf_table(*with_meta, o.out));
    const TableGrid& g = with_meta->grid();
    nlohmann::json bands = nlohmann::json::array();
    for (const TableBand& b : with_meta->bands()) bands.push_back(b.name);
    return Converted{with_meta->to_string(),
                     converted_json(o, "table", {{"grid", {{"sigma", g.sigma.count}, {"vartheta", g.vartheta.count},
                                                           {"phi", g.phi.count}}},
                                                 {"nodes", g.node_count()},
                                                 {"interpolation", to_string(with_meta->interpolation())},
                                                 {"bands", bands},
                                                 {"table", with_meta->to_string()}})};
}

Result<Converted> convert_to_merl(const ConvertOptions& o, FileKind in_kind, MerlPositions positions) {
    Result<MerlBrdf> merl = Error{};
    if (o.in.rfind("analytic:", 0) == 0) {
        auto brdf = make_analytic_brdf(std::string_view(o.in).substr(9));
        if (!brdf) return brdf.error();
        const AnalyticBrdf& b = **brdf;
        merl = merl_from_function([&](const Vec3d& wi, const Vec3d& wo) { return b.eval(wi, wo); }, positions);
    } else if (in_kind == FileKind::BrdfTable) {
        auto table = read_brdf_table(o.in);
        if (!table) return table.error();
        merl = table_to_merl(*table, positions);
    } else {
        return unexpected(ErrorCode::InvalidArgument, o.in + ": MERL output needs a .bkt table or analytic:NAME as input");
    }
    if (!merl) return merl.error();
    BRDFKIT_TRY(write_merl(*merl, o.out));
    return Converted{std::string("MERL 90x90x180, values at bin ") + to_string(positions) + " positions",
                     converted_json(o, "merl", {{"merl_positions", to_string(positions)}})};
}

Result<Converted> convert_samples(const ConvertOptions& o) {
    auto set = read_measured(o.in);
    if (!set) return set.error();
    if (o.bands != "input") {
        auto reduced = reduce_bands(*set, o.bands == "rgb" ? BandReduction::Rgb : BandReduction::Xyz);
        if (!reduced) return unexpected(reduced.error().code, o.in + ": " + reduced.error().message);
        set = std::move(reduced);
    }
    BRDFKIT_TRY(write_sample_set(*set, o.out));
    nlohmann::json bands = nlohmann::json::array();
    for (const Band& b : set->bands) bands.push_back(b.name);
    return Converted{std::to_string(set->samples.size()) + " samples, " + std::to_string(set->bands.size()) + " bands",
                     converted_json(o, "samples", {{"samples", set->samples.size()}, {"bands", bands}})};
}

Result<Converted> convert_image(const ConvertOptions& o) {
    auto img = read_hdr_image(o.in);
    if (!img) return img.error();
    nlohmann::json facts = {{"width", img->width}, {"height", img->height}};
    if (lower_extension(o.out) == "exr") {
        ExrWriteOptions w;
        w.pixel_type = o.exr_pixel == "float" ? ExrPixelType::Float : ExrPixelType::Half;
        w.compression = o.exr_compression;
        BRDFKIT_TRY(write_exr(*img, o.out, w));
        facts["format"] = "exr";
        facts["exr_compression"] = o.exr_compression;
    } else {
        BRDFKIT_TRY(write_rgbe(*img, o.out, o.rgbe_encoding == "flat" ? RgbeEncoding::Flat : RgbeEncoding::RunLength));
        facts["format"] = "hdr";
        facts["rgbe_encoding"] = o.rgbe_encoding;
    }
    return Converted{std::to_string(img->width) + "x" + std::to_string(img->height),
                     converted_json(o, "image", std::move(facts))};
}

// The conversion the input's kind and the output's extension ask for, or an error naming both.
Result<Converted> convert(const ConvertOptions& o) {
    const MerlPositions positions = parse_merl_positions(o.merl_positions).value();
    const bool analytic = o.in.rfind("analytic:", 0) == 0;
    const FileKind in_kind = analytic ? FileKind::Unknown : sniff_file_kind(o.in);
    const FileKind out_kind = output_kind(o.out);
    if (!analytic && !std::filesystem::exists(o.in)) return unexpected(ErrorCode::NotFound, o.in + ": no such file");
    if (out_kind == FileKind::BrdfTable && (analytic || in_kind == FileKind::Merl))
        return convert_to_table(o, positions);
    if (out_kind == FileKind::Merl) return convert_to_merl(o, in_kind, positions);
    if (out_kind == FileKind::SampleSet && (in_kind == FileKind::SampleSet || in_kind == FileKind::MeasuredData))
        return convert_samples(o);
    if (out_kind == FileKind::HdrImage && in_kind == FileKind::HdrImage) return convert_image(o);
    return unexpected(ErrorCode::Unsupported,
                      "cannot convert " + o.in + " (" + (analytic ? "analytic BRDF" : to_string(in_kind)) + ") to " +
                          o.out + " (" + to_string(out_kind) +
                          "); supported: MERL/analytic -> .bkt, .bkt/analytic -> .binary, measured -> .samples.csv, "
                          ".hdr/.exr -> .hdr/.exr");
}

int run_convert(const ConvertOptions& o) {
    auto done = convert(o);
    if (!done) return fail(done.error());
    if (o.json)
        std::printf("%s\n", done->json.dump(2).c_str());
    else
        std::printf("wrote %s: %s\n", o.out.c_str(), done->text.c_str());
    return kExitOk;
}

}  // namespace

void add_convert_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<ConvertOptions>();
    CLI::App* app = root.add_subcommand("convert", "Convert between BRDF, sample and HDR image formats");
    app->add_option("in", o->in, "Input file, or analytic:NAME")->required();
    app->add_option("out", o->out, "Output file; its extension picks the format")->required();
    app->add_option("--grid", o->grid, "Table grid: fast, balanced, accurate or NsxNvxNp (default balanced)")
        ->check(checked_by([](const std::string& g) { return parse_table_grid(g); }));
    app->add_option("--merl-positions", o->merl_positions, "MERL bin positions: center (default) or edge")
        ->check(CLI::IsMember({"center", "edge"}));
    app->add_option("--interpolation", o->interpolation,
                    "Table interpolation: log (default; format version 2) or linear (version 1, for readers that "
                    "know only it)")
        ->check(CLI::IsMember({"log", "linear"}));
    app->add_option("--bands", o->bands, "Sample bands: input (default), rgb or xyz")
        ->check(CLI::IsMember({"input", "rgb", "xyz"}));
    app->add_option("--exr-pixel", o->exr_pixel, "EXR pixel type: half (default) or float")
        ->check(CLI::IsMember({"half", "float"}));
    app->add_option("--exr-compression", o->exr_compression,
                    "EXR compression: zip (default), none, rle, zips, piz, pxr24, b44, b44a, dwaa or dwab "
                    "(pxr24, b44, b44a, dwaa, dwab are lossy)")
        ->transform(exr_compression_name());
    app->add_option("--rgbe-encoding", o->rgbe_encoding, "Radiance scanlines: rle (default) or flat")
        ->check(CLI::IsMember({"rle", "flat"}));
    app->add_flag("--json", o->json,
                  "Print JSON instead of the text: in, out, conversion (table, merl, samples or image) and the "
                  "output's facts (table: grid, nodes, bands; merl: merl_positions; samples: samples, bands; image: "
                  "width, height, format, exr_compression or rgbe_encoding)");
    commands.push_back({app, [o] { return run_convert(*o); }});
}

}  // namespace brdfkit::cli
