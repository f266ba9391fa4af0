// scene.h — the scene file (JSON, docs/formats.md#scene-files): camera, materials, objects, environment,
// directional lights and render settings. This is the *description* only: it names files and
// parameters and checks them strictly (unknown keys, wrong types, out-of-range values and
// missing files are errors naming the file, the JSON path and the problem). render/ turns it
// into geometry (OBJ meshes are loaded there, with tinyobjloader) and an Embree scene.
//
// Units and frames: world frame right-handed, z up (the equirect convention of hdr_image.h);
// lengths in metres; angles in degrees in the file (keys end in `_deg`), radians in the structs
// unless the member name ends in `_deg`; radiance in W/(sr·m²) per linear Rec.709 channel;
// directional-light irradiance in W/m² on a plane perpendicular to the light.
//
// File format (every key optional unless marked required; relative paths are relative to the
// scene file's folder):
//   {
//     "camera": {"position": [x,y,z], "target": [x,y,z], "up": [0,0,1],
//                "vfov_deg": 40 | "hfov_deg": 40, "resolution": [W, H], "exposure_ev": 0},
//     "materials": {"NAME": {"type": "lambert", "albedo": 0.8 | [r,g,b]}
//                         | {"type": "ggx", "alpha": 0.1, "eta": 1.5, "tint": [r,g,b]}
//                         | {"type": "analytic", "preset": "pearl-colorshift"}
//                         | {"type": "table", "file": "paint.bkt"}
//                         | {"type": "merl", "file": "gold.binary", "positions": "center"|"edge"}},
//     "objects": [ {"type": "sphere", "center": [..], "radius": 1}
//                | {"type": "plane", "center": [..], "size": [sx, sy]}        (normal +z)
//                | {"type": "box", "center": [..], "size": [sx, sy, sz]}
//                | {"type": "torus", "center": [..], "major_radius": 1, "minor_radius": 0.25}
//                | {"type": "car", "center": [..], "size": [length, width, height]}
//                | {"type": "obj", "file": "model.obj", "normals": "file"|"smooth"|"face",
//                   "scale": 1 | [sx,sy,sz]} ],
//                  each with "material": NAME (required), optional "name", "rotate_deg": [rx,ry,rz]
//                  (applied about x, then y, then z, about the object's centre) and
//                  "resolution" (tessellation of built-in shapes, 0 = default);
//     "environment": {"hdri": "sky.hdr", "rotation_deg": 0, "scale": 1,
//                     "extract_sources": false | true | {"peak_factor": 20, "max_radius_deg": 3,
//                        "member_factor": 3, "min_energy_fraction": 2e-4,
//                        "sun_ratio": "none" | "model" | "fixed:K" | "measured:DNI,DHI",
//                        "day_of_year": 172, "nits_scale": 179}}
//                  | {"uniform": [r,g,b]},
//       extract_sources (hdri only): the renderer finds the sun and other bright sources in the
//       HDRI (daylight/sun_extraction.h), clips them in the map and adds them as directional
//       lights, rotated and scaled with the map; sun_ratio other than "none" also corrects the
//       sun (daylight/sun_correction.h). Unset coefficients take render's defaults; sun_ratio is
//       checked when the scene is built.
//     "lights": [ {"type": "directional", "direction": [x,y,z] (toward the light)
//                  | "elevation_deg": e, "azimuth_deg": a (from +x toward +y),
//                  "irradiance": E | [r,g,b], "angular_radius_deg": 0.265} ],
//     "render": {"spp": 64, "time_s": 0, "max_depth": 8, "rr_depth": 3, "seed": 1, "threads": 0},
//     "shadow_catcher": {"height": 0, "size": 40},
//       a transparent horizontal square (metres, centred on the z axis) that shows the background
//       × the shadow the objects cast on it (render/render_scene.h ShadowCatcher);
//     "backplate": {"file": "plate.jpg", "hfov_deg": 60,
//                   "yaw_deg": y, "pitch_deg": p, "roll_deg": r  |  "align": true,
//                   "scale": "auto" | K}
//       the visible background photograph (daylight/backplate_alignment.h). The render camera looks through
//       it: camera.position stays, its aim, up and field of view come from the backplate, and
//       camera.resolution keeps its width (the height follows the plate's aspect). "align"
//       finds yaw/pitch/roll by feature matching against the HDRI (needs environment.hdri).
//       "scale" turns the plate's linear values into scene radiance; "auto" (default) matches
//       its median luminance to the HDRI's seen through the same camera.
//   }
// A rotation of the environment by +r turns the sky counter-clockwise seen from above: the
// world direction at azimuth φ sees the image at azimuth φ − r.
#pragma once
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

// Caps on what a scene file may ask for (values above them are refused as LimitExceeded).
inline constexpr int kMaxSceneImageSide = 16384;
inline constexpr int kMaxSceneObjects = 100000;
inline constexpr int kMaxShapeResolution = 4096;
inline constexpr int kMaxSceneSpp = 1 << 20;
inline constexpr int kMaxSceneDepth = 1024;

struct SceneCamera {
    Vec3d position{0, -5, 1};
    Vec3d target{0, 0, 0};
    Vec3d up{0, 0, 1};
    double vfov_rad = 0.6981317007977318;  // vertical field of view, (0, π); 40°
    int width = 320, height = 240;
    double exposure_ev = 0;  // the PNG's exposure: linear values × 2^ev before the tone curve

    std::string to_string() const;
};

enum class SceneMaterialType { Lambert, Ggx, Analytic, Table, Merl };
const char* to_string(SceneMaterialType type);

struct SceneMaterial {
    std::string name;
    SceneMaterialType type = SceneMaterialType::Lambert;
    Rgb albedo{0.8, 0.8, 0.8};        // lambert
    GgxParams ggx;                    // ggx
    std::string preset;               // analytic: a make_analytic_brdf() name
    std::filesystem::path file;       // table, merl: absolute or relative to the working folder
    bool merl_edge_positions = false; // merl: bin values at the lower bin edge (libbsdf)
};

enum class SceneShape { Sphere, Plane, Box, Torus, Car, Obj };
const char* to_string(SceneShape shape);
enum class ObjNormals { File, Smooth, Face };  // OBJ: normals as stored (smooth if none), recomputed smooth, flat

struct SceneObject {
    std::string name;
    SceneShape shape = SceneShape::Sphere;
    std::string material;      // a key of SceneDescription::materials
    int material_index = -1;   // index into SceneDescription::materials (resolved by the parser)
    Vec3d center{0, 0, 0};     // translation of the object's origin (obj: of the file's origin)
    Vec3d rotate_rad{0, 0, 0}; // about x, then y, then z, about `center`
    double radius = 1;                             // sphere
    Vec3d size{1, 1, 1};                           // plane (x, y), box, car (length, width, height)
    double major_radius = 1, minor_radius = 0.25;  // torus, axis +z
    int resolution = 0;                            // tessellation; 0 = the shape's default
    std::filesystem::path file;                    // obj
    ObjNormals normals = ObjNormals::File;         // obj
    Vec3d scale{1, 1, 1};                          // obj
};

struct SceneEnvironment {
    enum class Kind { None, Uniform, Hdri };
    Kind kind = Kind::None;
    std::filesystem::path file;  // hdri
    Rgb radiance{0, 0, 0};       // uniform, W/(sr·m²)
    double rotation_rad = 0;     // about +z
    double scale = 1;            // multiplies the HDRI's values
    // Bright-source extraction and sun correction inside the renderer (hdri only).
    struct Extraction {
        bool enabled = false;
        // The three coefficients and the energy floor; unset: render's defaults.
        std::optional<double> peak_factor, max_radius_deg, member_factor, min_energy_fraction;
        std::string sun_ratio = "none";  // syntax checked by render (parse_sun_ratio)
        int day_of_year = 172;           // 1–366
        double nits_scale = 179;         // cd/m² per stored unit of Y, for the sky classification
    } extract;
};

struct SceneDirectionalLight {
    Vec3d direction{0, 0, 1};        // unit, toward the light
    Rgb irradiance{1, 1, 1};         // W/m² on a plane perpendicular to `direction`
    double angular_radius_rad = 0;   // 0: a delta light; else a uniform disc of this radius
};

struct SceneRenderSettings {
    int spp = 64;             // samples per pixel (used when time_s == 0)
    double time_s = 0;        // > 0: render for this long instead of a fixed spp
    int max_depth = 8;        // path vertices after the camera
    int rr_depth = 3;         // Russian roulette from this bounce on
    uint64_t seed = 1;
    int threads = 0;          // 0: all cores
};

struct SceneShadowCatcher {
    bool enabled = false;
    double height = 0;  // z of the plane, m
    double size = 40;   // side of the square, m
};

struct SceneBackplate {
    bool enabled = false;
    std::filesystem::path file;
    double hfov_deg = 60;
    bool align = false;                         // find the orientation by feature matching
    double yaw_deg = 0, pitch_deg = 0, roll_deg = 0;  // when not aligned
    std::optional<double> scale;                // nullopt: "auto"
};

struct SceneDescription {
    std::filesystem::path file;  // the scene file itself ("" when parsed from a string)
    SceneCamera camera;
    std::vector<SceneMaterial> materials;
    std::vector<SceneObject> objects;
    SceneEnvironment environment;
    std::vector<SceneDirectionalLight> lights;
    SceneRenderSettings render;
    SceneShadowCatcher shadow_catcher;
    SceneBackplate backplate;
    // FNV-1a 64 (16 hex digits) of the scene text and of the bytes of every file it names,
    // in order: the same hash means the same inputs.
    std::string hash;

    std::string to_string() const;  // one line: counts and the camera
};

// Parses scene JSON. Relative paths are taken relative to `base_dir`; every named file must
// exist (NotFound naming the JSON path and the file). `name` labels errors (the file name).
// Errors: Malformed (JSON syntax, unknown key, wrong type: "scene.json: objects[2].radious:
// unknown key; valid keys: ..."), InvalidArgument (a value out of range, an unknown material),
// NotFound (a missing file, an unknown analytic preset), LimitExceeded (caps above).
[[nodiscard]] Result<SceneDescription> parse_scene(std::string_view json_text,
                                                   const std::filesystem::path& base_dir,
                                                   std::string_view name);
// Reads and parses a scene file (at most 16 MiB); relative paths are relative to its folder.
[[nodiscard]] Result<SceneDescription> read_scene(const std::filesystem::path& file);

// Unit direction toward a light at `elevation_rad` above the horizon and azimuth `azimuth_rad`
// (from +x toward +y).
Vec3d direction_from_elevation_azimuth(double elevation_rad, double azimuth_rad);

}  // namespace brdfkit
