// scene_json.cpp — the scene parser's typed JSON readers (scene_json.h).
#include "scene_json.h"

#include <brdfkit/core/log.h>

#include <algorithm>
#include <cmath>

namespace brdfkit::internal::scene {

std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (const std::string& e : v) s += (s.empty() ? "" : ", ") + e;
    return s;
}

Result<void> check_keys(const Ctx& ctx, const json& obj, const std::string& path,
                        const std::vector<std::string>& valid) {
    if (!obj.is_object()) return ctx.error(ErrorCode::Malformed, path, "expected a JSON object");
    for (auto it = obj.begin(); it != obj.end(); ++it)
        if (std::find(valid.begin(), valid.end(), it.key()) == valid.end())
            return ctx.error(ErrorCode::Malformed, path + "." + it.key(),
                             "unknown key; valid keys: " + join(valid));
    return {};
}

namespace {

Result<double> get_number(const Ctx& ctx, const json& v, const std::string& path) {
    if (!v.is_number()) return ctx.error(ErrorCode::Malformed, path, "expected a number, got " + v.dump());
    const double d = v.get<double>();
    if (!std::isfinite(d)) return ctx.error(ErrorCode::InvalidArgument, path, "must be finite");
    return d;
}

}  // namespace

Result<double> get_number_in(const Ctx& ctx, const json& v, const std::string& path, double lo, double hi,
                             bool lo_open) {
    auto d = get_number(ctx, v, path);
    if (!d) return d;
    if (*d < lo || *d > hi || (lo_open && *d == lo))
        return ctx.error(ErrorCode::InvalidArgument, path,
                         str(*d, " is outside ", lo_open ? "(" : "[", lo, ", ", hi, "]"));
    return d;
}

Result<int> get_int_in(const Ctx& ctx, const json& v, const std::string& path, int lo, int hi) {
    if (!v.is_number_integer() && !v.is_number_unsigned())
        return ctx.error(ErrorCode::Malformed, path, "expected an integer, got " + v.dump());
    const int64_t i = v.get<int64_t>();
    if (i < lo || i > hi) {
        const ErrorCode code = i > hi ? ErrorCode::LimitExceeded : ErrorCode::InvalidArgument;
        return ctx.error(code, path, str(i, " is outside [", lo, ", ", hi, "]"));
    }
    return int(i);
}

Result<Vec3d> get_vec3(const Ctx& ctx, const json& v, const std::string& path) {
    if (!v.is_array() || v.size() != 3)
        return ctx.error(ErrorCode::Malformed, path, "expected an array of 3 numbers, got " + v.dump());
    double c[3];
    for (size_t i = 0; i < 3; ++i) {
        auto d = get_number(ctx, v[i], path + "[" + std::to_string(i) + "]");
        if (!d) return d.error();
        c[i] = *d;
    }
    return Vec3d{c[0], c[1], c[2]};
}

Result<Rgb> get_rgb(const Ctx& ctx, const json& v, const std::string& path, double lo, double hi) {
    if (v.is_number()) {
        auto d = get_number_in(ctx, v, path, lo, hi);
        if (!d) return d.error();
        return Rgb{*d, *d, *d};
    }
    auto c = get_vec3(ctx, v, path);
    if (!c) return c.error();
    for (int i = 0; i < 3; ++i)
        if ((*c)[i] < lo || (*c)[i] > hi)
            return ctx.error(ErrorCode::InvalidArgument, path,
                             str("component ", i, " = ", (*c)[i], " is outside [", lo, ", ", hi, "]"));
    return Rgb{c->x, c->y, c->z};
}

Result<std::string> get_string(const Ctx& ctx, const json& v, const std::string& path) {
    if (!v.is_string()) return ctx.error(ErrorCode::Malformed, path, "expected a string, got " + v.dump());
    return v.get<std::string>();
}

Result<std::filesystem::path> get_file(Ctx& ctx, const json& v, const std::string& path) {
    auto s = get_string(ctx, v, path);
    if (!s) return s.error();
    if (s->empty()) return ctx.error(ErrorCode::InvalidArgument, path, "empty file name");
    std::filesystem::path p(*s);
    if (p.is_relative()) p = ctx.base_dir / p;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(p, ec))
        return ctx.error(ErrorCode::NotFound, path, "file " + p.string() + " does not exist");
    ctx.files.push_back(p);
    return p;
}

const json* find(const json& obj, const char* key) {
    auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
}

}  // namespace brdfkit::internal::scene
