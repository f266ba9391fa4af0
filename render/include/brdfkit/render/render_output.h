// render_output.h — writing a render: linear OpenEXR with the render's metadata as string
// attributes (through data_formats' EXR writer). Its tone-mapped PNG is data_formats/ldr_image.h's.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/hdr_image.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace brdfkit {

struct RenderMetadata {
    int spp = 0;
    double seconds = 0;
    uint64_t seed = 0;
    std::string scene_hash;  // SceneDescription::hash
    std::string scene_file;  // file name only (no machine paths)
    int threads = 0;         // over MPI ranks: the sum of every rank's threads
    int ranks = 1;           // MPI ranks the render was split over
    int max_depth = 0;
    std::string strategy;    // "mis", ...
};

// Float RGB(A) EXR (zip), written atomically by write_exr, with string attributes brdfkit:spp, brdfkit:time_s,
// brdfkit:seed, brdfkit:scene_hash, brdfkit:scene, brdfkit:threads, brdfkit:ranks, brdfkit:max_depth,
// brdfkit:strategy and software = "brdfkit". Errors: InvalidArgument (invalid image), Io.
[[nodiscard]] Result<void> write_render_exr(const HdrImage& image, const RenderMetadata& metadata,
                                            const std::filesystem::path& file);
// The brdfkit:* attributes of an EXR written by write_render_exr (name without the prefix →
// value). Errors: those of read_exr, naming the file.
[[nodiscard]] Result<std::vector<std::pair<std::string, std::string>>> read_render_exr_metadata(
    const std::filesystem::path& file);
// The same from an image already read (read_exr fills source.string_attributes).
std::vector<std::pair<std::string, std::string>> render_exr_metadata(const HdrSourceInfo& source);

}  // namespace brdfkit
