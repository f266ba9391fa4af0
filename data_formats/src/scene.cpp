// scene.cpp — the strict scene JSON parser of scene.h. Every object is read through a
// KeyChecker that knows the valid keys of its JSON path, so a misspelt key is an error that
// names it (silently ignoring "radious" would render the wrong scene).
#include <brdfkit/data_formats/scene.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/hash.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/file_io.h>

#include <nlohmann/json.hpp>

#include "message_text.h"
#include "scene_json.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <map>
#include <set>

namespace brdfkit {

namespace {

using nlohmann::json;

constexpr uint64_t kMaxSceneFileBytes = uint64_t(16) << 20;

using namespace internal::scene;

Result<void> parse_camera(const Ctx& ctx, const json& j, SceneCamera& cam) {
    const std::string path = "camera";
    BRDFKIT_TRY(check_keys(ctx, j, path, {"position", "target", "up", "vfov_deg", "hfov_deg", "resolution", "exposure_ev"}));
    if (auto* v = find(j, "position")) {
        auto p = get_vec3(ctx, *v, path + ".position");
        if (!p) return p.error();
        cam.position = *p;
    }
    if (auto* v = find(j, "target")) {
        auto p = get_vec3(ctx, *v, path + ".target");
        if (!p) return p.error();
        cam.target = *p;
    }
    if (auto* v = find(j, "up")) {
        auto p = get_vec3(ctx, *v, path + ".up");
        if (!p) return p.error();
        cam.up = *p;
    }
    if (auto* v = find(j, "resolution")) {
        if (!v->is_array() || v->size() != 2)
            return ctx.error(ErrorCode::Malformed, path + ".resolution", "expected [width, height], got " + v->dump());
        auto w = get_int_in(ctx, (*v)[0], path + ".resolution[0]", 1, kMaxSceneImageSide);
        if (!w) return w.error();
        auto h = get_int_in(ctx, (*v)[1], path + ".resolution[1]", 1, kMaxSceneImageSide);
        if (!h) return h.error();
        cam.width = *w;
        cam.height = *h;
    }
    const json* vf = find(j, "vfov_deg");
    const json* hf = find(j, "hfov_deg");
    if (vf && hf) return ctx.error(ErrorCode::InvalidArgument, path, "give vfov_deg or hfov_deg, not both");
    if (vf) {
        auto d = get_number_in(ctx, *vf, path + ".vfov_deg", 0, 179, true);
        if (!d) return d.error();
        cam.vfov_rad = *d * kRadPerDeg;
    } else if (hf) {
        auto d = get_number_in(ctx, *hf, path + ".hfov_deg", 0, 179, true);
        if (!d) return d.error();
        // Same image plane: tan(v/2) = tan(h/2) · H / W.
        cam.vfov_rad = 2 * std::atan(std::tan(*d * kRadPerDeg / 2) * double(cam.height) / double(cam.width));
    }
    if (auto* v = find(j, "exposure_ev")) {
        auto d = get_number_in(ctx, *v, path + ".exposure_ev", -64, 64);
        if (!d) return d.error();
        cam.exposure_ev = *d;
    }
    const Vec3d fwd = cam.target - cam.position;
    if (length(fwd) == 0) return ctx.error(ErrorCode::InvalidArgument, path, "position and target coincide");
    if (length(cross(fwd, cam.up)) <= 1e-9 * length(fwd) * length(cam.up))
        return ctx.error(ErrorCode::InvalidArgument, path + ".up", "up is zero or parallel to the view direction");
    return {};
}

Result<SceneMaterial> parse_material(Ctx& ctx, const std::string& name, const json& j) {
    const std::string path = "materials." + name;
    if (!j.is_object()) return ctx.error(ErrorCode::Malformed, path, "expected a JSON object");
    SceneMaterial m;
    m.name = name;
    const json* t = find(j, "type");
    if (!t) return ctx.error(ErrorCode::Malformed, path + ".type", "missing (lambert, ggx, analytic, table or merl)");
    auto type = get_string(ctx, *t, path + ".type");
    if (!type) return type.error();
    if (*type == "lambert") {
        m.type = SceneMaterialType::Lambert;
        BRDFKIT_TRY(check_keys(ctx, j, path, {"type", "albedo"}));
        if (auto* v = find(j, "albedo")) {
            auto c = get_rgb(ctx, *v, path + ".albedo", 0, 1);
            if (!c) return c.error();
            m.albedo = *c;
        }
    } else if (*type == "ggx") {
        m.type = SceneMaterialType::Ggx;
        BRDFKIT_TRY(check_keys(ctx, j, path, {"type", "alpha", "eta", "tint"}));
        if (auto* v = find(j, "alpha")) {
            auto d = get_number_in(ctx, *v, path + ".alpha", kMinGgxAlpha, kMaxGgxAlpha);
            if (!d) return d.error();
            m.ggx.alpha = *d;
        }
        if (auto* v = find(j, "eta")) {
            if (v->is_string() && v->get<std::string>() == "inf") {
                m.ggx.eta = INFINITY;
            } else {
                auto d = get_number_in(ctx, *v, path + ".eta", 0, 100, true);
                if (!d) return d.error();
                m.ggx.eta = *d;
            }
        }
        if (auto* v = find(j, "tint")) {
            auto c = get_rgb(ctx, *v, path + ".tint", 0, 1);
            if (!c) return c.error();
            m.ggx.tint = *c;
        }
        if (auto ok = validate(m.ggx); !ok) return ctx.error(ErrorCode::InvalidArgument, path, ok.error().message);
    } else if (*type == "analytic") {
        m.type = SceneMaterialType::Analytic;
        BRDFKIT_TRY(check_keys(ctx, j, path, {"type", "preset"}));
        const json* p = find(j, "preset");
        if (!p) return ctx.error(ErrorCode::Malformed, path + ".preset", "missing");
        auto s = get_string(ctx, *p, path + ".preset");
        if (!s) return s.error();
        if (auto b = make_analytic_brdf(*s); !b) return ctx.error(b.error().code, path + ".preset", b.error().message);
        m.preset = *s;
    } else if (*type == "table" || *type == "merl") {
        m.type = *type == "table" ? SceneMaterialType::Table : SceneMaterialType::Merl;
        if (m.type == SceneMaterialType::Table) {
            BRDFKIT_TRY(check_keys(ctx, j, path, {"type", "file"}));
        } else {
            BRDFKIT_TRY(check_keys(ctx, j, path, {"type", "file", "positions"}));
            if (auto* v = find(j, "positions")) {
                auto s = get_string(ctx, *v, path + ".positions");
                if (!s) return s.error();
                if (*s != "center" && *s != "edge")
                    return ctx.error(ErrorCode::InvalidArgument, path + ".positions", "'" + *s + "' is neither center nor edge");
                m.merl_edge_positions = *s == "edge";
            }
        }
        const json* f = find(j, "file");
        if (!f) return ctx.error(ErrorCode::Malformed, path + ".file", "missing");
        auto file = get_file(ctx, *f, path + ".file");
        if (!file) return file.error();
        m.file = *file;
    } else {
        return ctx.error(ErrorCode::InvalidArgument, path + ".type",
                         "'" + *type + "' is not one of lambert, ggx, analytic, table, merl");
    }
    return m;
}

// The object's shape from its "type", and the keys that shape takes.
Result<std::vector<std::string>> shape_and_keys(const Ctx& ctx, const std::string& path, const std::string& type,
                                                SceneObject& o) {
    std::vector<std::string> keys = {"type", "name", "material", "center", "rotate_deg", "resolution"};
    if (type == "sphere") {
        o.shape = SceneShape::Sphere;
        keys.push_back("radius");
    } else if (type == "plane") {
        o.shape = SceneShape::Plane;
        keys.push_back("size");
    } else if (type == "box" || type == "car") {
        o.shape = type == "box" ? SceneShape::Box : SceneShape::Car;
        keys.push_back("size");
    } else if (type == "torus") {
        o.shape = SceneShape::Torus;
        keys.insert(keys.end(), {"major_radius", "minor_radius"});
    } else if (type == "obj") {
        o.shape = SceneShape::Obj;
        keys.insert(keys.end(), {"file", "normals", "scale"});
    } else {
        return ctx.error(ErrorCode::InvalidArgument, path + ".type",
                         "'" + type + "' is not one of sphere, plane, box, torus, car, obj");
    }
    return keys;
}

// "material": the name of one of `materials`.
Result<void> parse_object_material(const Ctx& ctx, const std::string& path, const json& j,
                                   const std::vector<SceneMaterial>& materials, SceneObject& o) {
    const json* m = find(j, "material");
    if (!m) return ctx.error(ErrorCode::Malformed, path + ".material", "missing");
    auto mat = get_string(ctx, *m, path + ".material");
    if (!mat) return mat.error();
    for (size_t k = 0; k < materials.size(); ++k)
        if (materials[k].name == *mat) o.material_index = int(k);
    if (o.material_index < 0) {
        std::vector<std::string> names;
        for (const SceneMaterial& sm : materials) names.push_back(sm.name);
        return ctx.error(ErrorCode::InvalidArgument, path + ".material",
                         "no material named '" + *mat + "'; defined: " + (names.empty() ? "none" : join(names)));
    }
    o.material = *mat;
    return {};
}

// "center", "rotate_deg" and "resolution".
Result<void> parse_object_placement(const Ctx& ctx, const std::string& path, const json& j, SceneObject& o) {
    if (auto* v = find(j, "center")) {
        auto c = get_vec3(ctx, *v, path + ".center");
        if (!c) return c.error();
        o.center = *c;
    }
    if (auto* v = find(j, "rotate_deg")) {
        auto c = get_vec3(ctx, *v, path + ".rotate_deg");
        if (!c) return c.error();
        o.rotate_rad = *c * kRadPerDeg;
    }
    if (auto* v = find(j, "resolution")) {
        auto r = get_int_in(ctx, *v, path + ".resolution", 0, kMaxShapeResolution);
        if (!r) return r.error();
        o.resolution = *r;
    }
    return {};
}

// "size": [x, y] of a plane, [x, y, z] of the other shapes (a car's default 4.2 × 1.8 × 1.4).
Result<void> parse_object_size(const Ctx& ctx, const std::string& path, const json& j, SceneObject& o) {
    if (auto* v = find(j, "size")) {
        const std::string sp = path + ".size";
        if (o.shape == SceneShape::Plane) {
            if (!v->is_array() || v->size() != 2)
                return ctx.error(ErrorCode::Malformed, sp, "expected [size_x, size_y], got " + v->dump());
            for (size_t i = 0; i < 2; ++i) {
                auto d = get_number_in(ctx, (*v)[i], sp + "[" + std::to_string(i) + "]", 0, 1e9, true);
                if (!d) return d.error();
                (i == 0 ? o.size.x : o.size.y) = *d;
            }
        } else {
            auto c = get_vec3(ctx, *v, sp);
            if (!c) return c.error();
            if (!(c->x > 0 && c->y > 0 && c->z > 0))
                return ctx.error(ErrorCode::InvalidArgument, sp, "every extent must be > 0");
            o.size = *c;
        }
    } else if (o.shape == SceneShape::Car) {
        o.size = {4.2, 1.8, 1.4};
    }
    return {};
}

// The radii (a ring torus: minor below major) and the size.
Result<void> parse_object_dimensions(const Ctx& ctx, const std::string& path, const json& j, SceneObject& o) {
    auto positive = [&](const char* key, double& out) -> Result<void> {
        if (auto* v = find(j, key)) {
            auto d = get_number_in(ctx, *v, path + "." + key, 0, 1e9, true);
            if (!d) return d.error();
            out = *d;
        }
        return {};
    };
    BRDFKIT_TRY(positive("radius", o.radius));
    BRDFKIT_TRY(positive("major_radius", o.major_radius));
    BRDFKIT_TRY(positive("minor_radius", o.minor_radius));
    if (o.shape == SceneShape::Torus && o.minor_radius >= o.major_radius)
        return ctx.error(ErrorCode::InvalidArgument, path + ".minor_radius",
                         str(o.minor_radius, " must be below major_radius ", o.major_radius, " (a ring torus)"));
    return parse_object_size(ctx, path, j, o);
}

// An obj mesh: its "file", "normals" and "scale".
Result<void> parse_obj_mesh(Ctx& ctx, const std::string& path, const json& j, SceneObject& o) {
    const json* f = find(j, "file");
    if (!f) return ctx.error(ErrorCode::Malformed, path + ".file", "missing");
    auto file = get_file(ctx, *f, path + ".file");
    if (!file) return file.error();
    o.file = *file;
    if (auto* v = find(j, "normals")) {
        auto s = get_string(ctx, *v, path + ".normals");
        if (!s) return s.error();
        if (*s == "file") o.normals = ObjNormals::File;
        else if (*s == "smooth") o.normals = ObjNormals::Smooth;
        else if (*s == "face") o.normals = ObjNormals::Face;
        else return ctx.error(ErrorCode::InvalidArgument, path + ".normals", "'" + *s + "' is not file, smooth or face");
    }
    if (auto* v = find(j, "scale")) {
        if (v->is_number()) {
            auto d = get_number_in(ctx, *v, path + ".scale", 0, 1e9, true);
            if (!d) return d.error();
            o.scale = {*d, *d, *d};
        } else {
            auto c = get_vec3(ctx, *v, path + ".scale");
            if (!c) return c.error();
            if (!(c->x > 0 && c->y > 0 && c->z > 0))
                return ctx.error(ErrorCode::InvalidArgument, path + ".scale", "every factor must be > 0");
            o.scale = *c;
        }
    }
    return {};
}

Result<SceneObject> parse_object(Ctx& ctx, size_t index, const json& j,
                                 const std::vector<SceneMaterial>& materials) {
    const std::string path = "objects[" + std::to_string(index) + "]";
    if (!j.is_object()) return ctx.error(ErrorCode::Malformed, path, "expected a JSON object");
    SceneObject o;
    const json* t = find(j, "type");
    if (!t) return ctx.error(ErrorCode::Malformed, path + ".type", "missing (sphere, plane, box, torus, car or obj)");
    auto type = get_string(ctx, *t, path + ".type");
    if (!type) return type.error();
    auto keys = shape_and_keys(ctx, path, *type, o);
    if (!keys) return keys.error();
    BRDFKIT_TRY(check_keys(ctx, j, path, *keys));
    o.name = *type + std::to_string(index);
    if (auto* v = find(j, "name")) {
        auto s = get_string(ctx, *v, path + ".name");
        if (!s) return s.error();
        o.name = *s;
    }
    BRDFKIT_TRY(parse_object_material(ctx, path, j, materials, o));
    BRDFKIT_TRY(parse_object_placement(ctx, path, j, o));
    BRDFKIT_TRY(parse_object_dimensions(ctx, path, j, o));
    if (o.shape == SceneShape::Obj) BRDFKIT_TRY(parse_obj_mesh(ctx, path, j, o));
    return o;
}

// environment.extract_sources: a bool, or an object of extraction settings (enables it).
Result<void> parse_extraction(const Ctx& ctx, const json& v, SceneEnvironment& env) {
    const std::string path = "environment.extract_sources";
    if (env.kind != SceneEnvironment::Kind::Hdri)
        return ctx.error(ErrorCode::InvalidArgument, path, "needs an hdri environment");
    SceneEnvironment::Extraction& x = env.extract;
    if (v.is_boolean()) {
        x.enabled = v.get<bool>();
        return {};
    }
    BRDFKIT_TRY(check_keys(ctx, v, path,
                           {"peak_factor", "max_radius_deg", "member_factor", "min_energy_fraction", "sun_ratio",
                            "day_of_year", "nits_scale"}));
    x.enabled = true;
    struct Coef {
        const char* key;
        std::optional<double>* out;
        double lo, hi;
        bool lo_open;
    };
    const Coef coefs[] = {{"peak_factor", &x.peak_factor, 1, 1e12, true},
                          {"max_radius_deg", &x.max_radius_deg, 0, 45, true},
                          {"member_factor", &x.member_factor, 0, 1e12, true},
                          {"min_energy_fraction", &x.min_energy_fraction, 0, 0.999999, false}};
    for (const Coef& c : coefs)
        if (auto* e = find(v, c.key)) {
            auto d = get_number_in(ctx, *e, path + "." + c.key, c.lo, c.hi, c.lo_open);
            if (!d) return d.error();
            *c.out = *d;
        }
    if (auto* e = find(v, "sun_ratio")) {
        auto s = get_string(ctx, *e, path + ".sun_ratio");
        if (!s) return s.error();
        x.sun_ratio = *s;
    }
    if (auto* e = find(v, "day_of_year")) {
        auto d = get_int_in(ctx, *e, path + ".day_of_year", 1, 366);
        if (!d) return d.error();
        x.day_of_year = *d;
    }
    if (auto* e = find(v, "nits_scale")) {
        auto d = get_number_in(ctx, *e, path + ".nits_scale", 0, 1e12, true);
        if (!d) return d.error();
        x.nits_scale = *d;
    }
    return {};
}

Result<void> parse_environment(Ctx& ctx, const json& j, SceneEnvironment& env) {
    const std::string path = "environment";
    BRDFKIT_TRY(check_keys(ctx, j, path, {"hdri", "uniform", "rotation_deg", "scale", "extract_sources"}));
    const json* h = find(j, "hdri");
    const json* u = find(j, "uniform");
    if (h && u) return ctx.error(ErrorCode::InvalidArgument, path, "give hdri or uniform, not both");
    if (h) {
        auto f = get_file(ctx, *h, path + ".hdri");
        if (!f) return f.error();
        env.kind = SceneEnvironment::Kind::Hdri;
        env.file = *f;
    } else if (u) {
        auto c = get_rgb(ctx, *u, path + ".uniform", 0, 1e12);
        if (!c) return c.error();
        env.kind = SceneEnvironment::Kind::Uniform;
        env.radiance = *c;
    }
    if (auto* v = find(j, "rotation_deg")) {
        auto d = get_number_in(ctx, *v, path + ".rotation_deg", -3600, 3600);
        if (!d) return d.error();
        env.rotation_rad = *d * kRadPerDeg;
    }
    if (auto* v = find(j, "scale")) {
        auto d = get_number_in(ctx, *v, path + ".scale", 0, 1e12);
        if (!d) return d.error();
        env.scale = *d;
    }
    if (auto* v = find(j, "extract_sources")) BRDFKIT_TRY(parse_extraction(ctx, *v, env));
    return {};
}

Result<SceneDirectionalLight> parse_light(const Ctx& ctx, size_t index, const json& j) {
    const std::string path = "lights[" + std::to_string(index) + "]";
    BRDFKIT_TRY(check_keys(ctx, j, path, {"type", "direction", "elevation_deg", "azimuth_deg", "irradiance", "angular_radius_deg"}));
    SceneDirectionalLight l;
    if (auto* t = find(j, "type")) {
        auto s = get_string(ctx, *t, path + ".type");
        if (!s) return s.error();
        if (*s != "directional")
            return ctx.error(ErrorCode::InvalidArgument, path + ".type", "'" + *s + "' is not directional");
    }
    const json* d = find(j, "direction");
    const json* el = find(j, "elevation_deg");
    const json* az = find(j, "azimuth_deg");
    if (d && (el || az)) return ctx.error(ErrorCode::InvalidArgument, path, "give direction or elevation_deg/azimuth_deg, not both");
    if (d) {
        auto v = get_vec3(ctx, *d, path + ".direction");
        if (!v) return v.error();
        if (!(length(*v) > 0)) return ctx.error(ErrorCode::InvalidArgument, path + ".direction", "is the zero vector");
        l.direction = normalize(*v);
    } else if (el || az) {
        if (!el || !az) return ctx.error(ErrorCode::Malformed, path, "elevation_deg and azimuth_deg go together");
        auto e = get_number_in(ctx, *el, path + ".elevation_deg", -90, 90);
        if (!e) return e.error();
        auto a = get_number_in(ctx, *az, path + ".azimuth_deg", -3600, 3600);
        if (!a) return a.error();
        l.direction = direction_from_elevation_azimuth(*e * kRadPerDeg, *a * kRadPerDeg);
    } else {
        return ctx.error(ErrorCode::Malformed, path + ".direction", "missing (or elevation_deg and azimuth_deg)");
    }
    if (auto* v = find(j, "irradiance")) {
        auto c = get_rgb(ctx, *v, path + ".irradiance", 0, 1e12);
        if (!c) return c.error();
        l.irradiance = *c;
    }
    if (auto* v = find(j, "angular_radius_deg")) {
        auto r = get_number_in(ctx, *v, path + ".angular_radius_deg", 0, 45);
        if (!r) return r.error();
        l.angular_radius_rad = *r * kRadPerDeg;
    }
    return l;
}

Result<void> parse_render(const Ctx& ctx, const json& j, SceneRenderSettings& r) {
    const std::string path = "render";
    BRDFKIT_TRY(check_keys(ctx, j, path, {"spp", "time_s", "max_depth", "rr_depth", "seed", "threads"}));
    if (auto* v = find(j, "spp")) {
        auto i = get_int_in(ctx, *v, path + ".spp", 1, kMaxSceneSpp);
        if (!i) return i.error();
        r.spp = *i;
    }
    if (auto* v = find(j, "time_s")) {
        auto d = get_number_in(ctx, *v, path + ".time_s", 0, 1e7);
        if (!d) return d.error();
        r.time_s = *d;
    }
    if (auto* v = find(j, "max_depth")) {
        auto i = get_int_in(ctx, *v, path + ".max_depth", 1, kMaxSceneDepth);
        if (!i) return i.error();
        r.max_depth = *i;
    }
    if (auto* v = find(j, "rr_depth")) {
        auto i = get_int_in(ctx, *v, path + ".rr_depth", 1, kMaxSceneDepth);
        if (!i) return i.error();
        r.rr_depth = *i;
    }
    if (auto* v = find(j, "seed")) {
        if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<int64_t>() >= 0))
            return ctx.error(ErrorCode::Malformed, path + ".seed", "expected a non-negative integer, got " + v->dump());
        r.seed = v->get<uint64_t>();
    }
    if (auto* v = find(j, "threads")) {
        auto i = get_int_in(ctx, *v, path + ".threads", 0, 1024);
        if (!i) return i.error();
        r.threads = *i;
    }
    return {};
}

Result<void> parse_shadow_catcher(const Ctx& ctx, const json& j, SceneShadowCatcher& c) {
    const std::string path = "shadow_catcher";
    BRDFKIT_TRY(check_keys(ctx, j, path, {"height", "size"}));
    c.enabled = true;
    if (auto* v = find(j, "height")) {
        auto d = get_number_in(ctx, *v, path + ".height", -1e6, 1e6);
        if (!d) return d.error();
        c.height = *d;
    }
    if (auto* v = find(j, "size")) {
        auto d = get_number_in(ctx, *v, path + ".size", 0, 1e7, true);
        if (!d) return d.error();
        c.size = *d;
    }
    return {};
}

Result<void> parse_backplate(Ctx& ctx, const json& j, SceneBackplate& b) {
    const std::string path = "backplate";
    BRDFKIT_TRY(check_keys(ctx, j, path, {"file", "hfov_deg", "yaw_deg", "pitch_deg", "roll_deg", "align", "scale"}));
    b.enabled = true;
    const json* f = find(j, "file");
    if (!f) return ctx.error(ErrorCode::Malformed, path + ".file", "required (the backplate image)");
    auto file = get_file(ctx, *f, path + ".file");
    if (!file) return file.error();
    b.file = *file;
    const json* h = find(j, "hfov_deg");
    if (!h) return ctx.error(ErrorCode::Malformed, path + ".hfov_deg", "required (the backplate's horizontal field of view)");
    auto hfov = get_number_in(ctx, *h, path + ".hfov_deg", 0, 179, true);
    if (!hfov) return hfov.error();
    b.hfov_deg = *hfov;
    if (auto* v = find(j, "align")) {
        if (!v->is_boolean()) return ctx.error(ErrorCode::Malformed, path + ".align", "expected true or false");
        b.align = v->get<bool>();
    }
    const bool angles = find(j, "yaw_deg") || find(j, "pitch_deg") || find(j, "roll_deg");
    if (b.align && angles)
        return ctx.error(ErrorCode::InvalidArgument, path, "give yaw_deg/pitch_deg/roll_deg or align, not both");
    if (!b.align && !find(j, "yaw_deg"))
        return ctx.error(ErrorCode::Malformed, path, "needs yaw_deg (and pitch_deg, roll_deg) or \"align\": true");
    struct Angle {
        const char* key;
        double lo, hi;
        double* out;
    } const list[] = {{"yaw_deg", -3600, 3600, &b.yaw_deg}, {"pitch_deg", -89.9, 89.9, &b.pitch_deg}, {"roll_deg", -180, 180, &b.roll_deg}};
    for (const Angle& a : list)
        if (auto* v = find(j, a.key)) {
            auto d = get_number_in(ctx, *v, path + "." + a.key, a.lo, a.hi);
            if (!d) return d.error();
            *a.out = *d;
        }
    if (auto* v = find(j, "scale")) {
        if (v->is_string()) {
            if (v->get<std::string>() != "auto")
                return ctx.error(ErrorCode::InvalidArgument, path + ".scale", "expected \"auto\" or a number > 0");
        } else {
            auto d = get_number_in(ctx, *v, path + ".scale", 0, 1e12, true);
            if (!d) return d.error();
            b.scale = *d;
        }
    }
    return {};
}

Result<SceneDescription> parse_scene_impl(Ctx& ctx, std::string_view text) {
    json j;
    try {
        j = json::parse(text.begin(), text.end());
    } catch (const json::exception& e) {
        return unexpected(ErrorCode::Malformed, ctx.name + ": not valid JSON: " + internal::escape_nonprintable(e.what()));
    }
    BRDFKIT_TRY(check_keys(ctx, j, "(top level)",
                           {"camera", "materials", "objects", "environment", "lights", "render", "shadow_catcher", "backplate"}));
    SceneDescription s;
    if (auto* v = find(j, "camera")) BRDFKIT_TRY(parse_camera(ctx, *v, s.camera));
    if (auto* v = find(j, "materials")) {
        if (!v->is_object()) return ctx.error(ErrorCode::Malformed, "materials", "expected an object NAME -> material");
        for (auto it = v->begin(); it != v->end(); ++it) {
            auto m = parse_material(ctx, it.key(), it.value());
            if (!m) return m.error();
            s.materials.push_back(std::move(*m));
        }
    }
    if (auto* v = find(j, "objects")) {
        if (!v->is_array()) return ctx.error(ErrorCode::Malformed, "objects", "expected an array");
        if (v->size() > size_t(kMaxSceneObjects))
            return ctx.error(ErrorCode::LimitExceeded, "objects", str(v->size(), " objects; at most ", kMaxSceneObjects));
        for (size_t i = 0; i < v->size(); ++i) {
            auto o = parse_object(ctx, i, (*v)[i], s.materials);
            if (!o) return o.error();
            s.objects.push_back(std::move(*o));
        }
    }
    if (auto* v = find(j, "environment")) BRDFKIT_TRY(parse_environment(ctx, *v, s.environment));
    if (auto* v = find(j, "lights")) {
        if (!v->is_array()) return ctx.error(ErrorCode::Malformed, "lights", "expected an array");
        if (v->size() > 1024) return ctx.error(ErrorCode::LimitExceeded, "lights", "more than 1024 lights");
        for (size_t i = 0; i < v->size(); ++i) {
            auto l = parse_light(ctx, i, (*v)[i]);
            if (!l) return l.error();
            s.lights.push_back(*l);
        }
    }
    if (auto* v = find(j, "render")) BRDFKIT_TRY(parse_render(ctx, *v, s.render));
    if (auto* v = find(j, "shadow_catcher")) BRDFKIT_TRY(parse_shadow_catcher(ctx, *v, s.shadow_catcher));
    if (auto* v = find(j, "backplate")) BRDFKIT_TRY(parse_backplate(ctx, *v, s.backplate));
    if (s.backplate.align && s.environment.kind != SceneEnvironment::Kind::Hdri)
        return ctx.error(ErrorCode::InvalidArgument, "backplate.align", "needs an environment.hdri to align against");

    // The hash covers the text and the content of every named file.
    Fnv1a64 h;
    h.add(text);
    for (const std::filesystem::path& f : ctx.files) {
        auto bytes = read_file_bytes(f);
        if (!bytes) return unexpected(bytes.error().code, ctx.name + ": " + bytes.error().message);
        h.add(f.filename().string());
        h.add(*bytes);
    }
    s.hash = h.hex();
    return s;
}

}  // namespace

const char* to_string(SceneMaterialType type) {
    switch (type) {
        case SceneMaterialType::Lambert: return "lambert";
        case SceneMaterialType::Ggx: return "ggx";
        case SceneMaterialType::Analytic: return "analytic";
        case SceneMaterialType::Table: return "table";
        case SceneMaterialType::Merl: return "merl";
    }
    return "?";
}

const char* to_string(SceneShape shape) {
    switch (shape) {
        case SceneShape::Sphere: return "sphere";
        case SceneShape::Plane: return "plane";
        case SceneShape::Box: return "box";
        case SceneShape::Torus: return "torus";
        case SceneShape::Car: return "car";
        case SceneShape::Obj: return "obj";
    }
    return "?";
}

std::string SceneCamera::to_string() const {
    return str("camera{position ", position.to_string(), ", target ", target.to_string(), ", vfov ",
               vfov_rad / kRadPerDeg, " deg, ", width, "x", height, ", exposure ", exposure_ev, " EV}");
}

std::string SceneDescription::to_string() const {
    const char* env = environment.kind == SceneEnvironment::Kind::Hdri      ? "hdri"
                      : environment.kind == SceneEnvironment::Kind::Uniform ? "uniform"
                                                                            : "none";
    return str("scene{", objects.size(), " objects, ", materials.size(), " materials, environment ", env, ", ",
               lights.size(), " directional lights, ", camera.to_string(), ", hash ", hash, "}");
}

Vec3d direction_from_elevation_azimuth(double elevation_rad, double azimuth_rad) {
    const double ce = std::cos(elevation_rad);
    return {ce * std::cos(azimuth_rad), ce * std::sin(azimuth_rad), std::sin(elevation_rad)};
}

Result<SceneDescription> parse_scene(std::string_view json_text, const std::filesystem::path& base_dir,
                                     std::string_view name) {
    Ctx ctx{std::string(name), base_dir, {}};
    return parse_scene_impl(ctx, json_text);
}

Result<SceneDescription> read_scene(const std::filesystem::path& file) {
    auto bytes = read_file_bytes(file, kMaxSceneFileBytes);
    if (!bytes) return bytes.error();
    Ctx ctx{file.string(), file.parent_path(), {}};
    auto s = parse_scene_impl(ctx, *bytes);
    if (s) s->file = file;
    return s;
}

}  // namespace brdfkit
