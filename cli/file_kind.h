// file_kind.h — what a file (or folder) on the command line is, from its content where the
// format has a signature and from its name otherwise: every kind of docs/formats.md that
// brdfkit writes or reads.
#pragma once
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit::cli {

enum class FileKind {
    BrdfTable,     // .bkt (magic \x89BKT)
    Merl,          // MERL .binary (dimensions 90, 90, 180)
    HdrImage,      // OpenEXR (magic 76 2f 31 01) or Radiance (#?)
    LdrImage,      // PNG or JPEG (their magics)
    SampleSet,     // # brdfkit-samples
    MeasuredData,  // Cornell .brdf, ALTA .alta/.dat, ASTM .astm (by name)
    Plan,          // # brdfkit-plan
    Session,       // a capture session folder (holding session.json), or its session.json
    ReportFolder,  // a folder holding index.html (demo --out, --report DIR)
    Scene,         // scene JSON: an object with camera, materials or objects
    Lights,        // hdri extract --out-lights: an object with lights and sources
    Film,          // a render checkpoint (magic BKFILM1)
    FitManifest,   // batch fit: lines 'INPUT PRESET OUTPUT.bkt [bands=B]'
    GeometryList,  // eval's CSV: a header starting theta_i,phi_i,theta_o,phi_o
    Unknown
};

// Reads at most the first 64 KiB of a file, and a JSON file whole (up to 16 MiB) to tell a
// scene from a lights file. A missing file is Unknown (the reader then names the error); a
// folder is a Session or a ReportFolder by what it holds.
FileKind sniff_file_kind(const std::filesystem::path& file);
// The kind of a parsed JSON document: Scene, Lights, Session (a session.json) or Unknown.
FileKind json_file_kind(const nlohmann::json& document);
const char* to_string(FileKind kind);
// By extension, for outputs that do not exist yet.
FileKind output_kind(const std::filesystem::path& file);

// The fields of one batch-fit manifest line as `batch fit` splits them
// (docs/formats.md#batch-fit-manifests): whitespace separates, "..." quotes a field, a '#' that
// starts a field comments out the rest. False for an unterminated quote.
bool split_manifest_fields(std::string_view line, std::vector<std::string>& fields);
// A manifest entry's shape: at least INPUT PRESET OUTPUT.bkt, PRESET fast|balanced|accurate.
bool is_manifest_entry(const std::vector<std::string>& fields);

}  // namespace brdfkit::cli
