// describe_render.cpp — `brdfkit info` on the rendering side's files: a scene
// (docs/formats.md#scene-files), the lights file of `hdri extract` (docs/formats.md#lights-files)
// and a render checkpoint (docs/formats.md#film-checkpoints).
#include "describe_kinds.h"

#include <brdfkit/core/angles.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/scene.h>
#include <brdfkit/render/film.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

namespace brdfkit::cli {
namespace {

// A lights file holds a few sources and their details: kilobytes. The cap keeps a wrong file
// from being read whole.
constexpr uint64_t kMaxLightsFileBytes = uint64_t(16) << 20;
// The film header up to the key: magic, hash length, hash (at most 64 characters).
constexpr size_t kFilmMagicBytes = 8, kMaxFilmHashChars = 64;

nlohmann::json vec_json(const Vec3d& v) { return {round_to(v.x, 6), round_to(v.y, 6), round_to(v.z, 6)}; }
nlohmann::json rgb_json(const Rgb& c) { return {round_to(c.r, 6), round_to(c.g, 6), round_to(c.b, 6)}; }

// A path the scene names, as the scene wrote it (the parser joined it to the scene's folder).
std::string scene_path(const std::filesystem::path& file, const std::filesystem::path& scene_folder) {
    const std::filesystem::path relative = file.lexically_relative(scene_folder);
    return (relative.empty() ? file : relative).string();
}

nlohmann::json camera_json(const SceneCamera& c) {
    return {{"position", vec_json(c.position)},
            {"target", vec_json(c.target)},
            {"up", vec_json(c.up)},
            {"vfov_deg", round_to(c.vfov_rad * kDegPerRad, 6)},
            {"resolution", {c.width, c.height}},
            {"exposure_ev", c.exposure_ev}};
}

std::string material_text(const SceneMaterial& m, const std::filesystem::path& folder) {
    switch (m.type) {
        case SceneMaterialType::Lambert: return "lambert, albedo " + m.albedo.to_string();
        case SceneMaterialType::Ggx:
            return "ggx, alpha " + std::to_string(m.ggx.alpha) + ", eta " + std::to_string(m.ggx.eta) + ", tint " +
                   m.ggx.tint.to_string();
        case SceneMaterialType::Analytic: return "analytic:" + m.preset;
        case SceneMaterialType::Table: return "table " + scene_path(m.file, folder);
        case SceneMaterialType::Merl:
            return "merl " + scene_path(m.file, folder) + (m.merl_edge_positions ? " (edge positions)" : " (centre positions)");
    }
    return "?";
}

nlohmann::json objects_json(const SceneDescription& scene, const std::filesystem::path& folder) {
    nlohmann::json objects = nlohmann::json::array();
    for (const SceneObject& o : scene.objects) {
        nlohmann::json item = {{"type", to_string(o.shape)}, {"material", o.material}, {"center", vec_json(o.center)}};
        if (!o.name.empty()) item["name"] = o.name;
        if (o.shape == SceneShape::Obj) item["file"] = scene_path(o.file, folder);
        objects.push_back(item);
    }
    return objects;
}

nlohmann::json environment_json(const SceneEnvironment& e, const std::filesystem::path& folder) {
    switch (e.kind) {
        case SceneEnvironment::Kind::None: return "none (black)";
        case SceneEnvironment::Kind::Uniform: return {{"uniform", rgb_json(e.radiance)}};
        case SceneEnvironment::Kind::Hdri: break;
    }
    nlohmann::json j = {{"hdri", scene_path(e.file, folder)},
                        {"rotation_deg", round_to(e.rotation_rad * kDegPerRad, 6)},
                        {"scale", e.scale},
                        {"extract_sources", e.extract.enabled}};
    if (e.extract.enabled) j["sun_ratio"] = e.extract.sun_ratio;
    return j;
}

nlohmann::json scene_lights_json(const SceneDescription& scene) {
    nlohmann::json lights = nlohmann::json::array();
    for (const SceneDirectionalLight& l : scene.lights)
        lights.push_back({{"direction", vec_json(l.direction)},
                          {"irradiance", rgb_json(l.irradiance)},
                          {"angular_radius_deg", round_to(l.angular_radius_rad * kDegPerRad, 6)}});
    return lights;
}

nlohmann::json render_settings_json(const SceneRenderSettings& r) {
    nlohmann::json j = {{"spp", r.spp}, {"max_depth", r.max_depth}, {"rr_depth", r.rr_depth}, {"seed", r.seed},
                        {"threads", r.threads == 0 ? nlohmann::json("all cores") : nlohmann::json(r.threads)}};
    if (r.time_s > 0) j["time_s"] = r.time_s;
    return j;
}

// --- lights files ---------------------------------------------------------------------------

Result<nlohmann::json> read_json_object(const std::filesystem::path& file, uint64_t max_bytes) {
    auto text = read_file_bytes(file, max_bytes);
    if (!text) return text.error();
    nlohmann::json j = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object()) return unexpected(ErrorCode::Malformed, file.string() + ": not a JSON object");
    return j;
}

bool is_number_triple(const nlohmann::json& v) {
    return v.is_array() && v.size() == 3 && v[0].is_number() && v[1].is_number() && v[2].is_number();
}

// One directional light of the file, with where it is in the sky and, from its source entry,
// its luminous strength.
Result<nlohmann::json> light_facts(const nlohmann::json& light, const nlohmann::json* source, double nits_scale,
                                   const std::string& where) {
    const auto direction = light.find("direction");
    const auto irradiance = light.find("irradiance");
    if (direction == light.end() || !is_number_triple(*direction))
        return unexpected(ErrorCode::Malformed, where + ".direction: expected [x, y, z]");
    if (irradiance == light.end() || !(is_number_triple(*irradiance) || irradiance->is_number()))
        return unexpected(ErrorCode::Malformed, where + ".irradiance: expected E or [r, g, b]");
    const Vec3d d{(*direction)[0].get<double>(), (*direction)[1].get<double>(), (*direction)[2].get<double>()};
    if (!(length(d) > 0)) return unexpected(ErrorCode::Malformed, where + ".direction: zero length");
    const Vec3d w = normalize(d);
    nlohmann::json j = {{"elevation_deg", round_to(90 - spherical_theta(w) * kDegPerRad, 5)},
                        {"azimuth_deg", round_to(spherical_phi(w) * kDegPerRad, 5)},
                        {"irradiance", *irradiance},
                        {"angular_radius_deg", round_to(light.value("angular_radius_deg", 0.0), 5)}};
    if (irradiance->is_array())
        j["irradiance"] = {round_to((*irradiance)[0].get<double>(), 5), round_to((*irradiance)[1].get<double>(), 5),
                           round_to((*irradiance)[2].get<double>(), 5)};
    if (source && source->contains("irradiance_y") && (*source)["irradiance_y"].is_number())
        j["illuminance_lux"] = round_to((*source)["irradiance_y"].get<double>() * nits_scale, 5);
    return j;
}

// The sun correction's verdict: the E_sun : E_sky found, the target and what was done.
nlohmann::json correction_facts(const nlohmann::json& correction) {
    nlohmann::json j = nlohmann::json::object();
    for (const char* key : {"ratio_spec", "model", "sky_class", "found_ratio", "target_ratio", "factor", "applied", "note"})
        if (auto it = correction.find(key); it != correction.end())
            j[key] = it->is_number_float() ? nlohmann::json(round_to(it->get<double>(), 5)) : *it;
    return j;
}

// --- film checkpoints -----------------------------------------------------------------------

// The key a film was written with, from its header, so read_film_file (which checks the whole
// file against a key) can read it for its own sake. Errors name the file.
Result<FilmKey> read_film_key(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) return unexpected(ErrorCode::NotFound, file.string() + ": cannot open");
    char head[kFilmMagicBytes + 4 + kMaxFilmHashChars + 16] = {};
    in.read(head, sizeof head);
    const size_t n = size_t(in.gcount());
    uint32_t hash_chars = 0;
    if (n >= kFilmMagicBytes + 4) std::memcpy(&hash_chars, head + kFilmMagicBytes, 4);
    if (n < kFilmMagicBytes + 4 || hash_chars > kMaxFilmHashChars || n < kFilmMagicBytes + 4 + hash_chars + 16)
        return unexpected(ErrorCode::Malformed, file.string() + ": truncated header");
    FilmKey key;
    const char* at = head + kFilmMagicBytes + 4;
    key.scene_hash.assign(at, hash_chars);
    std::memcpy(&key.seed, at + hash_chars, 8);
    std::memcpy(&key.settings_hash, at + hash_chars + 8, 8);
    return key;
}

// Mean radiance of the film's own pixels (the sums over its samples, divided).
nlohmann::json mean_radiance(const Film& film, size_t owned) {
    double sum[3] = {0, 0, 0};
    for (size_t p = 0; p < film.pixel_count(); ++p)
        for (int c = 0; c < 3; ++c) sum[c] += film.radiance_sum[3 * p + size_t(c)];
    const double n = double(owned) * double(film.spp);
    if (n == 0) return nlohmann::json::array();
    return {round_to(sum[0] / n, 5), round_to(sum[1] / n, 5), round_to(sum[2] / n, 5)};
}

}  // namespace

Result<nlohmann::json> describe_scene_file(const std::filesystem::path& file) {
    auto scene = read_scene(file);
    if (!scene) return scene.error();
    const std::filesystem::path folder = file.parent_path();
    nlohmann::json j;
    j["file"] = file.string();
    j["kind"] = "brdfkit scene file";
    j["scene_hash"] = scene->hash;
    j["camera"] = camera_json(scene->camera);
    nlohmann::json materials = nlohmann::json::object();
    for (const SceneMaterial& m : scene->materials) materials[m.name] = material_text(m, folder);
    j["materials"] = materials;
    j["objects"] = objects_json(*scene, folder);
    j["environment"] = environment_json(scene->environment, folder);
    j["lights"] = scene_lights_json(*scene);
    j["render"] = render_settings_json(scene->render);
    if (scene->shadow_catcher.enabled)
        j["shadow_catcher"] = {{"height", scene->shadow_catcher.height}, {"size", scene->shadow_catcher.size}};
    if (scene->backplate.enabled)
        j["backplate"] = {{"file", scene_path(scene->backplate.file, folder)},
                          {"hfov_deg", scene->backplate.hfov_deg},
                          {"align", scene->backplate.align}};
    return j;
}

Result<nlohmann::json> describe_lights_file(const std::filesystem::path& file) {
    auto doc = read_json_object(file, kMaxLightsFileBytes);
    if (!doc) return doc.error();
    const nlohmann::json& lights = (*doc)["lights"];
    const nlohmann::json& sources = (*doc)["sources"];
    if (!lights.is_array()) return unexpected(ErrorCode::Malformed, file.string() + ": lights: expected an array");
    const double nits_scale = doc->value("nits_scale", 179.0);
    nlohmann::json j;
    j["file"] = file.string();
    j["kind"] = "brdfkit lights file (hdri extract --out-lights)";
    j["source_file"] = doc->value("source_file", std::string("?"));
    j["nits_scale"] = nits_scale;
    j["light_count"] = lights.size();
    nlohmann::json list = nlohmann::json::array();
    for (size_t k = 0; k < lights.size(); ++k) {
        const nlohmann::json* source = sources.is_array() && k < sources.size() ? &sources[k] : nullptr;
        auto light = light_facts(lights[k], source, nits_scale, file.string() + ": lights[" + std::to_string(k) + "]");
        if (!light) return light.error();
        list.push_back(*light);
    }
    j["lights"] = list;
    if (doc->contains("sky")) j["sky"] = (*doc)["sky"];
    if (doc->contains("sun_correction") && (*doc)["sun_correction"].is_object())
        j["sun_correction"] = correction_facts((*doc)["sun_correction"]);
    return j;
}

Result<nlohmann::json> describe_film_file(const std::filesystem::path& file) {
    auto key = read_film_key(file);
    if (!key) return key.error();
    auto film = read_film_file(file, *key);
    if (!film) return film.error();
    const size_t owned = owned_pixels(film->width, film->height, film->tile_size, film->share).size();
    char settings[24];
    std::snprintf(settings, sizeof settings, "%016llx", static_cast<unsigned long long>(key->settings_hash));
    nlohmann::json j;
    j["file"] = file.string();
    j["kind"] = "brdfkit film checkpoint (BKFILM1)";
    j["scene_hash"] = key->scene_hash;
    j["seed"] = key->seed;
    j["settings_hash"] = settings;
    j["width"] = film->width;
    j["height"] = film->height;
    j["tile_size"] = film->tile_size;
    j["share"] = std::to_string(film->share.index) + " of " + std::to_string(film->share.count);
    j["stored_pixels"] = owned;
    j["spp_done"] = film->spp;
    j["keeps_variance"] = film->keeps_variance();
    j["shadow_catcher"] = film->has_catcher();
    j["rays"] = film->rays;
    j["seconds"] = round_to(film->seconds, 4);
    j["mean_radiance"] = mean_radiance(*film, owned);
    return j;
}

}  // namespace brdfkit::cli
