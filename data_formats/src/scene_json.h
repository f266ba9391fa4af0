// scene_json.h (internal to data_formats/) — the typed readers the scene parser (scene.cpp)
// reads every JSON value through: each checks the value's type and range and names its JSON
// path in the error ("scene.json: objects[2].radius: -1 is outside (0, 1e+09]").
#pragma once
#include <brdfkit/core/color.h>
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace brdfkit::internal::scene {

using nlohmann::json;

// Parsing context: the file name for messages and the base folder for relative paths.
struct Ctx {
    std::string name;
    std::filesystem::path base_dir;
    std::vector<std::filesystem::path> files;  // every file named, in order (for the hash)

    Error error(ErrorCode code, const std::string& path, const std::string& what) const {
        return Error{code, name + ": " + path + ": " + what};
    }
};

// "a, b, c".
std::string join(const std::vector<std::string>& v);

// Fails on any key of `obj` that is not in `valid`.
Result<void> check_keys(const Ctx& ctx, const json& obj, const std::string& path,
                        const std::vector<std::string>& valid);

// A finite number in [lo, hi], or (lo, hi] when `lo_open`.
Result<double> get_number_in(const Ctx& ctx, const json& v, const std::string& path, double lo, double hi,
                             bool lo_open = false);
Result<int> get_int_in(const Ctx& ctx, const json& v, const std::string& path, int lo, int hi);
Result<Vec3d> get_vec3(const Ctx& ctx, const json& v, const std::string& path);
// A colour: a number (grey) or [r, g, b], each component in [lo, hi].
Result<Rgb> get_rgb(const Ctx& ctx, const json& v, const std::string& path, double lo, double hi);
Result<std::string> get_string(const Ctx& ctx, const json& v, const std::string& path);
// A file that must exist; relative to the scene's folder. Recorded in ctx.files.
Result<std::filesystem::path> get_file(Ctx& ctx, const json& v, const std::string& path);

// The value of `key` in `obj`, or null.
const json* find(const json& obj, const char* key);

}  // namespace brdfkit::internal::scene
