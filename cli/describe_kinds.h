// describe_kinds.h — the describers behind describe_file (describe.h), one per file kind of
// docs/formats.md, and what they share. Each returns a JSON object with "file" (the path as
// given) and "kind" (the format in words) and the kind's facts; errors name the file.
//   describe.cpp          tables, MERL files, HDR and PNG/JPEG images, sample sets and imports
//   describe_capture.cpp  plans and capture sessions
//   describe_render.cpp   scene files, lights files and film checkpoints
//   describe_jobs.cpp     batch fit manifests, geometry lists and report folders
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/sample_set.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace brdfkit::cli {

// `v` rounded to `digits` significant digits (0 and non-finite values unchanged): facts for a
// reader, not for a round trip.
double round_to(double v, int digits);

// A sample set's counts, bands, geometry ranges, value ranges and metadata (also a session's
// journal).
nlohmann::json describe_samples(const SampleSet& set, const std::filesystem::path& file, const std::string& kind);

[[nodiscard]] Result<nlohmann::json> describe_plan_file(const std::filesystem::path& file);
// `path` is the session folder or its session.json.
[[nodiscard]] Result<nlohmann::json> describe_session(const std::filesystem::path& path);

[[nodiscard]] Result<nlohmann::json> describe_scene_file(const std::filesystem::path& file);
[[nodiscard]] Result<nlohmann::json> describe_lights_file(const std::filesystem::path& file);
[[nodiscard]] Result<nlohmann::json> describe_film_file(const std::filesystem::path& file);

[[nodiscard]] Result<nlohmann::json> describe_fit_manifest(const std::filesystem::path& file);
[[nodiscard]] Result<nlohmann::json> describe_geometry_list(const std::filesystem::path& file);
[[nodiscard]] Result<nlohmann::json> describe_report_folder(const std::filesystem::path& folder);

}  // namespace brdfkit::cli
