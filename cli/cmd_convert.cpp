// brdfkit convert IN OUT — by content and extension: MERL or analytic:NAME → table (.bkt),
// table or analytic:NAME → MERL (.binary), Cornell/ALTA/ASTM/sample set → sample set
// (.samples.csv), HDR ⇄ EXR.
#include "cli_util.h"
#include "file_kind.h"

#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/data_formats/sample_set.h>

#include <cstdio>

namespace brdfkit::cli {
namespace {

// The compressions write_exr knows (ExrWriteOptions::compression in hdr_image.h).
const std::vector<std::string> kExrCompressions = {"zip", "none", "rle", "zips", "piz", "pxr24", "b44", "b44a", "dwaa",
                                                   "dwab"};

struct ConvertOptions {
    std::string in, out;
    std::string grid = "balanced";
    std::string merl_positions = "center";
    std::string bands = "input";
    std::string exr_pixel = "half";
    std::string exr_compression = "zip";
    std::string rgbe_encoding = "rle";
};

int convert_to_table(const ConvertOptions& o, MerlPositions positions) {
    auto grid = parse_table_grid(o.grid);
    if (!grid) return fail(grid.error());
    Result<BrdfTable> table = Error{};
    if (o.in.rfind("analytic:", 0) == 0) {
        auto brdf = make_analytic_brdf(std::string_view(o.in).substr(9));
        if (!brdf) return fail(brdf.error());
        const AnalyticBrdf& b = **brdf;
        table = tabulate_function([&](const Vec3d& wi, const Vec3d& wo) { return b.eval(wi, wo); }, *grid,
                                  {{"source", o.in}, {"model", b.to_string()}}, progress_bar());
    } else {
        auto merl = read_merl(o.in);
        if (!merl) return fail(merl.error());
        table = merl_to_table(*merl, *grid, positions, progress_bar());
    }
    if (!table) return fail(table.error());
    nlohmann::json meta = table->metadata();
    meta["source_file"] = std::filesystem::path(o.in).filename().string();
    meta["tool"] = std::string("brdfkit convert ") + BRDFKIT_VERSION;
    auto with_meta = BrdfTable::create(table->grid(), table->bands(),
                                       std::vector<float>(table->values().begin(), table->values().end()), meta);
    if (!with_meta) return fail(with_meta.error());
    if (auto w = write_brdf_table(*with_meta, o.out); !w) return fail(w.error());
    std::printf("wrote %s: %s\n", o.out.c_str(), with_meta->to_string().c_str());
    return kExitOk;
}

int convert_to_merl(const ConvertOptions& o, FileKind in_kind, MerlPositions positions) {
    Result<MerlBrdf> merl = Error{};
    if (o.in.rfind("analytic:", 0) == 0) {
        auto brdf = make_analytic_brdf(std::string_view(o.in).substr(9));
        if (!brdf) return fail(brdf.error());
        const AnalyticBrdf& b = **brdf;
        merl = merl_from_function([&](const Vec3d& wi, const Vec3d& wo) { return b.eval(wi, wo); }, positions);
    } else if (in_kind == FileKind::BrdfTable) {
        auto table = read_brdf_table(o.in);
        if (!table) return fail(table.error());
        merl = table_to_merl(*table, positions);
    } else {
        return fail(o.in + ": MERL output needs a .bkt table or analytic:NAME as input");
    }
    if (!merl) return fail(merl.error());
    if (auto w = write_merl(*merl, o.out); !w) return fail(w.error());
    std::printf("wrote %s: MERL 90x90x180, values at bin %s positions\n", o.out.c_str(), to_string(positions));
    return kExitOk;
}

int convert_samples(const ConvertOptions& o) {
    auto set = read_measured(o.in);
    if (!set) return fail(set.error());
    if (o.bands != "input") {
        auto reduced = reduce_bands(*set, o.bands == "rgb" ? BandReduction::Rgb : BandReduction::Xyz);
        if (!reduced) return fail(o.in + ": " + reduced.error().message);
        set = std::move(reduced);
    }
    if (auto w = write_sample_set(*set, o.out); !w) return fail(w.error());
    std::printf("wrote %s: %zu samples, %zu bands\n", o.out.c_str(), set->samples.size(), set->bands.size());
    return kExitOk;
}

int convert_image(const ConvertOptions& o) {
    auto img = read_hdr_image(o.in);
    if (!img) return fail(img.error());
    Result<void> written;
    if (lower_extension(o.out) == "exr") {
        ExrWriteOptions w;
        w.pixel_type = o.exr_pixel == "float" ? ExrPixelType::Float : ExrPixelType::Half;
        w.compression = o.exr_compression;
        written = write_exr(*img, o.out, w);
    } else {
        written = write_rgbe(*img, o.out, o.rgbe_encoding == "flat" ? RgbeEncoding::Flat : RgbeEncoding::RunLength);
    }
    if (!written) return fail(written.error());
    std::printf("wrote %s: %dx%d\n", o.out.c_str(), img->width, img->height);
    return kExitOk;
}

int run_convert(const ConvertOptions& o) {
    const MerlPositions positions = parse_merl_positions(o.merl_positions).value();
    const bool analytic = o.in.rfind("analytic:", 0) == 0;
    const FileKind in_kind = analytic ? FileKind::Unknown : sniff_file_kind(o.in);
    const FileKind out_kind = output_kind(o.out);
    if (!analytic && !std::filesystem::exists(o.in)) return fail(o.in + ": no such file");
    if (out_kind == FileKind::BrdfTable && (analytic || in_kind == FileKind::Merl))
        return convert_to_table(o, positions);
    if (out_kind == FileKind::Merl) return convert_to_merl(o, in_kind, positions);
    if (out_kind == FileKind::SampleSet && (in_kind == FileKind::SampleSet || in_kind == FileKind::MeasuredData))
        return convert_samples(o);
    if (out_kind == FileKind::HdrImage && in_kind == FileKind::HdrImage) return convert_image(o);
    return fail("cannot convert " + o.in + " (" + (analytic ? "analytic BRDF" : to_string(in_kind)) + ") to " +
                o.out + " (" + to_string(out_kind) +
                "); supported: MERL/analytic -> .bkt, .bkt/analytic -> .binary, measured -> .samples.csv, "
                ".hdr/.exr -> .hdr/.exr");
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
    app->add_option("--bands", o->bands, "Sample bands: input (default), rgb or xyz")
        ->check(CLI::IsMember({"input", "rgb", "xyz"}));
    app->add_option("--exr-pixel", o->exr_pixel, "EXR pixel type: half (default) or float")
        ->check(CLI::IsMember({"half", "float"}));
    app->add_option("--exr-compression", o->exr_compression,
                    "EXR compression: zip (default), none, rle, zips, piz, pxr24, b44, b44a, dwaa or dwab "
                    "(pxr24, b44, b44a, dwaa, dwab are lossy)")
        ->check(CLI::IsMember(kExrCompressions, CLI::ignore_case));
    app->add_option("--rgbe-encoding", o->rgbe_encoding, "Radiance scanlines: rle (default) or flat")
        ->check(CLI::IsMember({"rle", "flat"}));
    commands.push_back({app, [o] { return run_convert(*o); }});
}

}  // namespace brdfkit::cli
