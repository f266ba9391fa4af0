#include "file_kind.h"

#include <brdfkit/data_formats/file_io.h>

#include <cstring>
#include <fstream>

namespace brdfkit::cli {

namespace {
bool ends_with(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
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
    std::ifstream in(file, std::ios::binary);
    if (!in) return output_kind(file);
    char head[64] = {};
    in.read(head, sizeof head);
    const size_t n = size_t(in.gcount());
    const std::string_view h(head, n);
    if (n >= 4 && std::memcmp(head, "\x89" "BKT", 4) == 0) return FileKind::BrdfTable;
    if (n >= 4 && std::memcmp(head, "\x76\x2f\x31\x01", 4) == 0) return FileKind::HdrImage;
    if (h.rfind("#?", 0) == 0) return FileKind::HdrImage;
    if (h.rfind("# brdfkit-samples", 0) == 0) return FileKind::SampleSet;
    if (n >= 12) {
        int32_t dims[3];
        std::memcpy(dims, head, 12);
        if (dims[0] == 90 && dims[1] == 90 && dims[2] == 180) return FileKind::Merl;
    }
    return output_kind(file);
}

const char* to_string(FileKind kind) {
    switch (kind) {
        case FileKind::BrdfTable: return "brdfkit BRDF table";
        case FileKind::Merl: return "MERL binary BRDF";
        case FileKind::HdrImage: return "HDR image";
        case FileKind::SampleSet: return "brdfkit sample set";
        case FileKind::MeasuredData: return "measured BRDF data";
        case FileKind::Unknown: break;
    }
    return "unknown";
}

}  // namespace brdfkit::cli
