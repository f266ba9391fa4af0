// render_scene.cpp — camera, scene assembly and loading from a scene description.
#include <brdfkit/data_formats/ldr_image.h>
#include <brdfkit/render/render_scene.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/daylight/sun_correction.h>

#include <algorithm>
#include <optional>
#include <cfloat>
#include <cmath>

namespace brdfkit {

namespace {
const Logger kLog("render");
}

PinholeCamera::PinholeCamera(const Vec3d& position, const Vec3d& target, const Vec3d& up, double vfov_rad, int width, int height)
    : position_(position), width_(width), height_(height) {
    BRDFKIT_CHECK(width >= 1 && height >= 1);
    BRDFKIT_CHECK(vfov_rad > 0 && vfov_rad < 3.14159);
    forward_ = normalize(target - position);
    const Vec3d r = cross(forward_, up);
    BRDFKIT_CHECK_MSG(length(r) > 0, "camera up is parallel to the view direction");
    right_ = normalize(r);
    up_ = cross(right_, forward_);
    tan_half_ = std::tan(vfov_rad / 2);
    aspect_ = double(width) / double(height);
}

Vec3d PinholeCamera::direction(double px, double py) const {
    const double sx = (2 * px / width_ - 1) * tan_half_ * aspect_;
    const double sy = (1 - 2 * py / height_) * tan_half_;
    return normalize(forward_ + right_ * sx + up_ * sy);
}

bool ShadowCatcher::intersect(const Vec3d& o, const Vec3d& d, double t_max, double& t) const {
    if (d.z == 0) return false;
    t = (height - o.z) / d.z;
    if (!(t > 0 && t < t_max)) return false;
    const double half = 0.5 * size, x = o.x + t * d.x, y = o.y + t * d.y;
    return std::abs(x) <= half && std::abs(y) <= half;
}

std::optional<Rgb> BackplateLayer::lookup(const Vec3d& d) const {
    double px = 0, py = 0;
    if (!camera.project(d, px, py) || !(px >= 0 && px < image.width && py >= 0 && py < image.height)) return std::nullopt;
    const double fx = std::clamp(px - 0.5, 0.0, image.width - 1.0), fy = std::clamp(py - 0.5, 0.0, image.height - 1.0);
    const int x0 = int(fx), y0 = int(fy), x1 = std::min(x0 + 1, image.width - 1), y1 = std::min(y0 + 1, image.height - 1);
    const double tx = fx - x0, ty = fy - y0;
    double c[3];
    for (int k = 0; k < 3; ++k)
        c[k] = scale * ((1 - ty) * ((1 - tx) * image.at(x0, y0, k) + tx * image.at(x1, y0, k)) +
                        ty * ((1 - tx) * image.at(x0, y1, k) + tx * image.at(x1, y1, k)));
    return Rgb{c[0], c[1], c[2]};
}

Result<RenderScene> RenderScene::create() {
    auto e = EmbreeScene::create();
    if (!e) return e.error();
    return RenderScene(std::move(*e));
}

int RenderScene::add_material(std::shared_ptr<const Material> material) {
    BRDFKIT_CHECK(material != nullptr);
    materials_.push_back(std::move(material));
    return int(materials_.size()) - 1;
}

Result<void> RenderScene::add_mesh(TriangleMesh mesh, int material) {
    if (material < 0 || size_t(material) >= materials_.size())
        return unexpected(ErrorCode::InvalidArgument, str("mesh material index ", material, " is not defined"));
    auto id = embree_.add_mesh(mesh);
    if (!id) return id.error();
    BRDFKIT_CHECK(*id == meshes_.size());
    meshes_.push_back(std::move(mesh));
    mesh_material_.push_back(material);
    return {};
}

Result<void> RenderScene::commit() {
    return embree_.commit();
}

std::string RenderScene::to_string() const {
    return str("render scene{", meshes_.size(), " meshes, ", embree_.triangle_count(), " triangles, ",
               materials_.size(), " materials, ", lights_.size(), " lights, ", environment_.to_string(), "}");
}

namespace {

// environment.extract_sources: the sun and bright sources of the HDRI as directional lights
// (sun_extraction.h, corrected per sun_correction.h when asked), and `image` replaced by the
// clipped map.
Result<std::vector<DirectionalLight>> extract_environment_lights(HdrImage& image, const SceneEnvironment& env) {
    const SceneEnvironment::Extraction& e = env.extract;
    SunPipelineOptions po;
    if (e.peak_factor) po.extraction.peak_factor = *e.peak_factor;
    if (e.max_radius_deg) po.extraction.max_radius_deg = *e.max_radius_deg;
    if (e.member_factor) po.extraction.member_factor = *e.member_factor;
    if (e.min_energy_fraction) po.extraction.min_energy_fraction = *e.min_energy_fraction;
    auto ratio = parse_sun_ratio(e.sun_ratio);
    if (!ratio) return unexpected(ratio.error().code, "environment.extract_sources.sun_ratio: " + ratio.error().message);
    po.correction.ratio = *ratio;
    po.correction.day_of_year = e.day_of_year;
    po.nits_scale = e.nits_scale;
    auto r = extract_and_correct(image, po);
    if (!r) return r.error();
    kLog.info(str("environment: ", r->extraction.to_string(), "; ", r->correction.to_string()));
    // The map rotates by +rotation about z (scene.h): so do its lights. The scale multiplies both.
    const double c = std::cos(env.rotation_rad), s = std::sin(env.rotation_rad);
    std::vector<DirectionalLight> lights;
    for (const BrightSource& b : r->extraction.sources) {
        const Vec3d d{c * b.direction.x - s * b.direction.y, s * b.direction.x + c * b.direction.y, b.direction.z};
        const Rgb irr{b.irradiance.r * env.scale, b.irradiance.g * env.scale, b.irradiance.b * env.scale};
        lights.emplace_back(d, irr, b.angular_radius_rad);
    }
    image = std::move(r->extraction.clipped);
    return lights;
}

}  // namespace

namespace {

// The scene's backplate: read, oriented (given or aligned against the HDRI as read; the
// environment's rotation about z turns the result into the world frame), and scaled.
Result<BackplateLayer> make_backplate_layer(const SceneDescription& d, const HdrImage* hdri) {
    const SceneBackplate& b = d.backplate;
    auto image = read_backplate(b.file);
    if (!image) return image.error();
    BackplateLayer layer;
    CameraOrientation in_image;  // orientation in the HDRI's own frame
    if (b.align) {
        if (!hdri) return unexpected(ErrorCode::InvalidArgument, "backplate.align needs an environment HDRI");
        AlignOptions ao;
        ao.hfov_deg = b.hfov_deg;
        auto found = align_backplate(*hdri, *image, ao);
        if (!found) return unexpected(found.error().code, b.file.string() + ": " + found.error().message);
        kLog.info(b.file.string() + ": aligned to the HDRI: " + found->to_string());
        in_image = found->orientation;
    }
    // Image frame → world frame: the map is turned by +rotation about z (scene.h).
    const double c = std::cos(d.environment.rotation_rad), s = std::sin(d.environment.rotation_rad);
    auto turn = [&](const Vec3d& v, double sign) { return Vec3d{c * v.x - sign * s * v.y, sign * s * v.x + c * v.y, v.z}; };
    CameraOrientation world = CameraOrientation::from_yaw_pitch_roll(b.yaw_deg, b.pitch_deg, b.roll_deg);
    if (b.align) world = {turn(in_image.right, 1), turn(in_image.up, 1), turn(in_image.forward, 1)};
    else in_image = {turn(world.right, -1), turn(world.up, -1), turn(world.forward, -1)};
    layer.camera = ViewCamera{world, b.hfov_deg, image->width, image->height};
    if (b.scale) {
        layer.scale = *b.scale;
    } else if (hdri) {
        // "auto": the plate's median luminance matched to the HDRI's through the same camera.
        const int w = 320, h = std::max(1, int(std::lround(w * double(image->height) / image->width)));
        const HdrImage seen = reproject_equirect(*hdri, ViewCamera{in_image, b.hfov_deg, w, h});
        const double plate_median = luminance_stats(*image).median;
        const double hdri_median = luminance_stats(seen).median * d.environment.scale;
        layer.scale = plate_median > 0 ? hdri_median / plate_median : 1.0;
        kLog.info(str(b.file.string(), ": backplate scale ", layer.scale, " (median luminance matched to the HDRI's)"));
    }
    layer.image = std::move(*image);
    return layer;
}

}  // namespace

Result<RenderScene> build_render_scene(const SceneDescription& d, const ProgressCallback& progress) {
    auto scene = RenderScene::create();
    if (!scene) return scene.error();
    const int64_t total = int64_t(d.materials.size() + d.objects.size()) + 2;
    int64_t done = 0;
    auto report = [&] {
        ++done;
        if (progress) progress(Progress{"loading scene", done, total});
    };
    std::vector<int> material_ids;
    for (const SceneMaterial& m : d.materials) {
        auto mat = make_material(m);
        if (!mat) return unexpected(mat.error().code, "material '" + m.name + "': " + mat.error().message);
        material_ids.push_back(scene->add_material(std::shared_ptr<const Material>(std::move(*mat))));
        report();
    }
    for (size_t i = 0; i < d.objects.size(); ++i) {
        const SceneObject& o = d.objects[i];
        auto mesh = make_object_mesh(o);
        const std::string label = str("objects[", i, "] (", o.name, ")");
        if (!mesh) return unexpected(mesh.error().code, label + ": " + mesh.error().message);
        kLog.debug(label + ": " + mesh->to_string());
        if (auto ok = scene->add_mesh(std::move(*mesh), material_ids[size_t(o.material_index)]); !ok)
            return unexpected(ok.error().code, label + ": " + ok.error().message);
        report();
    }
    std::optional<HdrImage> hdri;  // as read (before any extraction clips it): for the backplate
    if (d.environment.kind == SceneEnvironment::Kind::Hdri) {
        auto img = read_hdr_image(d.environment.file);
        if (!img) return img.error();
        if (d.backplate.enabled) hdri = *img;
        if (d.environment.extract.enabled) {
            auto lights = extract_environment_lights(*img, d.environment);
            if (!lights) return unexpected(lights.error().code, d.environment.file.string() + ": " + lights.error().message);
            for (const DirectionalLight& l : *lights) scene->add_light(l);
        }
        auto env = Environment::from_image(*img, d.environment.rotation_rad, d.environment.scale);
        if (!env) return unexpected(env.error().code, d.environment.file.string() + ": " + env.error().message);
        scene->set_environment(std::move(*env));
    } else if (d.environment.kind == SceneEnvironment::Kind::Uniform) {
        const Rgb& c = d.environment.radiance;
        const double s = d.environment.scale;
        scene->set_environment(Environment::uniform({c.r * s, c.g * s, c.b * s}));
    }
    report();
    for (const SceneDirectionalLight& l : d.lights)
        scene->add_light(DirectionalLight(l.direction, l.irradiance, l.angular_radius_rad));
    if (d.shadow_catcher.enabled) scene->set_shadow_catcher(ShadowCatcher{d.shadow_catcher.height, d.shadow_catcher.size});
    if (d.backplate.enabled) {
        auto plate = make_backplate_layer(d, hdri ? &*hdri : nullptr);
        if (!plate) return plate.error();
        // The camera looks through the backplate: its position, the plate's aim and field of
        // view, the requested width and the plate's aspect.
        const int w = d.camera.width;
        const int h = std::max(1, int(std::lround(w * double(plate->image.height) / plate->image.width)));
        const double vfov = 2 * std::atan(std::tan(0.5 * plate->camera.hfov_deg * kRadPerDeg) * h / w);
        const CameraOrientation& o = plate->camera.orientation;
        scene->set_camera(PinholeCamera(d.camera.position, d.camera.position + o.forward, o.up, vfov, w, h));
        scene->set_backplate(std::move(*plate));
    } else {
        scene->set_camera(PinholeCamera::from(d.camera));
    }
    BRDFKIT_TRY(scene->commit());
    report();
    kLog.info(scene->to_string());
    return scene;
}

}  // namespace brdfkit
