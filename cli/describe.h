// describe.h — the facts `brdfkit info` reports about any supported file, as JSON (the text
// output is a rendering of the same object, so the two never disagree).
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/merl.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace brdfkit::cli {

struct DescribeOptions {
    MerlPositions merl_positions = MerlPositions::Center;
    // cd/m² per unit of stored Rec.709 Y, for HDR images' dynamic range. Radiance reads its
    // files back with 179 lm/W; EXR producers seldom say, and we assume the same.
    double nits_per_unit = 179.0;
};

[[nodiscard]] Result<nlohmann::json> describe_file(const std::filesystem::path& file,
                                                   const DescribeOptions& options = {});

// "key: value" lines, nested objects indented, arrays of numbers on one line.
std::string render_text(const nlohmann::json& facts, int indent = 0);

}  // namespace brdfkit::cli
