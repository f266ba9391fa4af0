// render_output.cpp — the render's EXR: its metadata as brdfkit:* string attributes, written
// and read through data_formats' OpenEXR code (hdr_image.h), which owns every EXR file.
#include <brdfkit/render/render_output.h>

#include <cstdio>

namespace brdfkit {

namespace {
const char* const kPrefix = "brdfkit:";
}

Result<void> write_render_exr(const HdrImage& image, const RenderMetadata& m, const std::filesystem::path& file) {
    ExrWriteOptions options;
    options.pixel_type = ExrPixelType::Float;
    options.compression = "zip";
    auto put = [&](const char* key, const std::string& value) {
        options.string_attributes.emplace_back(std::string(kPrefix) + key, value);
    };
    put("spp", std::to_string(m.spp));
    char seconds[64];
    std::snprintf(seconds, sizeof seconds, "%.3f", m.seconds);
    put("time_s", seconds);
    put("seed", std::to_string(m.seed));
    put("scene_hash", m.scene_hash);
    put("scene", m.scene_file);
    put("threads", std::to_string(m.threads));
    put("ranks", std::to_string(m.ranks));
    put("max_depth", std::to_string(m.max_depth));
    put("strategy", m.strategy);
    return write_exr(image, file, options);
}

Result<std::vector<std::pair<std::string, std::string>>> read_render_exr_metadata(const std::filesystem::path& file) {
    auto image = read_exr(file);
    if (!image) return image.error();
    return render_exr_metadata(image->source);
}

std::vector<std::pair<std::string, std::string>> render_exr_metadata(const HdrSourceInfo& source) {
    std::vector<std::pair<std::string, std::string>> out;
    const std::string prefix = kPrefix;
    for (const auto& [name, value] : source.string_attributes)
        if (name.rfind(prefix, 0) == 0) out.emplace_back(name.substr(prefix.size()), value);
    return out;
}

}  // namespace brdfkit
