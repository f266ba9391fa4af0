#include "file_kind.h"

#include <brdfkit/data_formats/file_io.h>

#include <cstring>
#include <fstream>

namespace brdfkit::cli {

namespace {

// Text sniffing looks this far into a file: a manifest may open with a long comment.
constexpr size_t kSniffBytes = size_t(64) << 10;
// JSON files are parsed whole to tell their kinds apart; brdfkit's own are far smaller (the
// scene reader's cap).
constexpr uint64_t kMaxSniffJsonBytes = uint64_t(16) << 20;

bool ends_with(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool starts_with_bytes(std::string_view head, std::string_view magic) { return head.substr(0, magic.size()) == magic; }

FileKind folder_kind(const std::filesystem::path& folder) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(folder / "session.json", ec)) return FileKind::Session;
    if (std::filesystem::is_regular_file(folder / "index.html", ec)) return FileKind::ReportFolder;
    return FileKind::Unknown;
}

FileKind sniff_json(const std::filesystem::path& file) {
    auto text = read_file_bytes(file, kMaxSniffJsonBytes);
    if (!text) return FileKind::Unknown;
    const nlohmann::json document = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
    return json_file_kind(document);
}

// The first line of `head` that holds fields, if it is a manifest entry.
bool starts_like_a_manifest(std::string_view head) {
    if (head.find('\0') != std::string_view::npos) return false;
    std::vector<std::string> fields;
    size_t pos = 0;
    while (pos < head.size()) {
        size_t end = head.find('\n', pos);
        if (end == std::string_view::npos) return false;  // a line longer than the sniffed bytes
        if (!split_manifest_fields(head.substr(pos, end - pos), fields)) return false;
        if (!fields.empty()) return is_manifest_entry(fields);
        pos = end + 1;
    }
    return false;
}

FileKind sniff_text(std::string_view head) {
    if (head.starts_with("theta_i,phi_i,theta_o,phi_o")) return FileKind::GeometryList;
    if (starts_like_a_manifest(head)) return FileKind::FitManifest;
    return FileKind::Unknown;
}

}  // namespace

FileKind output_kind(const std::filesystem::path& file) {
    const std::string name = file.filename().string();
    const std::string ext = lower_extension(file);
    if (ext == "bkt") return FileKind::BrdfTable;
    if (ext == "binary" || ext == "merl") return FileKind::Merl;
    if (ext == "exr" || ext == "hdr" || ext == "pic" || ext == "rgbe") return FileKind::HdrImage;
    if (ends_with(name, ".samples.csv")) return FileKind::SampleSet;
    if (ext == "brdf" || ext == "alta" || ext == "dat" || ext == "astm") return FileKind::MeasuredData;
    return FileKind::Unknown;
}

FileKind sniff_file_kind(const std::filesystem::path& file) {
    std::error_code ec;
    if (std::filesystem::is_directory(file, ec)) return folder_kind(file);
    std::ifstream in(file, std::ios::binary);
    if (!in) return output_kind(file);
    std::string buffer(kSniffBytes, '\0');
    in.read(buffer.data(), std::streamsize(buffer.size()));
    buffer.resize(size_t(in.gcount()));
    const std::string_view h(buffer);
    const size_t n = h.size();
    if (starts_with_bytes(h, "\x89" "BKT")) return FileKind::BrdfTable;
    if (starts_with_bytes(h, "\x76\x2f\x31\x01")) return FileKind::HdrImage;
    if (h.starts_with("#?")) return FileKind::HdrImage;
    if (h.starts_with("# brdfkit-samples")) return FileKind::SampleSet;
    if (h.starts_with("# brdfkit-plan")) return FileKind::Plan;
    if (h.starts_with("BKFILM1\n")) return FileKind::Film;
    if (starts_with_bytes(h, "\x89PNG\r\n\x1a\n") || starts_with_bytes(h, "\xff\xd8\xff")) return FileKind::LdrImage;
    if (n >= 12) {
        int32_t dims[3];
        std::memcpy(dims, h.data(), 12);
        if (dims[0] == 90 && dims[1] == 90 && dims[2] == 180) return FileKind::Merl;
    }
    const size_t first = h.find_first_not_of(" \t\r\n");
    if (first != std::string_view::npos && h[first] == '{')
        if (const FileKind json = sniff_json(file); json != FileKind::Unknown) return json;
    if (const FileKind by_name = output_kind(file); by_name != FileKind::Unknown) return by_name;
    return sniff_text(h);
}

FileKind json_file_kind(const nlohmann::json& document) {
    if (!document.is_object()) return FileKind::Unknown;
    const auto format = document.find("format");
    if (format != document.end() && format->is_string() && format->get<std::string>().starts_with("brdfkit-session"))
        return FileKind::Session;
    if (document.contains("lights") && document.contains("sources")) return FileKind::Lights;
    for (const char* key : {"camera", "materials", "objects"})
        if (document.contains(key)) return FileKind::Scene;
    return FileKind::Unknown;
}

bool split_manifest_fields(std::string_view line, std::vector<std::string>& fields) {
    fields.clear();
    const auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
    size_t i = 0;
    while (i < line.size()) {
        if (is_space(line[i])) {
            ++i;
        } else if (line[i] == '#') {
            break;
        } else if (line[i] == '"') {
            const size_t close = line.find('"', i + 1);
            if (close == std::string_view::npos) return false;
            fields.emplace_back(line.substr(i + 1, close - i - 1));
            i = close + 1;
        } else {
            size_t end = i;
            while (end < line.size() && !is_space(line[end])) ++end;
            fields.emplace_back(line.substr(i, end - i));
            i = end;
        }
    }
    return true;
}

bool is_manifest_entry(const std::vector<std::string>& fields) {
    if (fields.size() < 3) return false;
    const std::string& preset = fields[1];
    return (preset == "fast" || preset == "balanced" || preset == "accurate") && ends_with(fields[2], ".bkt");
}

const char* to_string(FileKind kind) {
    switch (kind) {
        case FileKind::BrdfTable: return "brdfkit BRDF table";
        case FileKind::Merl: return "MERL binary BRDF";
        case FileKind::HdrImage: return "HDR image";
        case FileKind::LdrImage: return "PNG/JPEG image";
        case FileKind::SampleSet: return "brdfkit sample set";
        case FileKind::MeasuredData: return "measured BRDF data";
        case FileKind::Plan: return "brdfkit measurement plan";
        case FileKind::Session: return "brdfkit capture session";
        case FileKind::ReportFolder: return "brdfkit report folder";
        case FileKind::Scene: return "brdfkit scene file";
        case FileKind::Lights: return "brdfkit lights file";
        case FileKind::Film: return "brdfkit film checkpoint";
        case FileKind::FitManifest: return "batch fit manifest";
        case FileKind::GeometryList: return "geometry list";
        case FileKind::Unknown: break;
    }
    return "unknown";
}

}  // namespace brdfkit::cli
