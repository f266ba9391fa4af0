// render_scene.cpp — camera, scene assembly and loading from a scene description.
#include <brdfkit/render/render_scene.h>

#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/hdr_image.h>

#include <algorithm>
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
    if (d.environment.kind == SceneEnvironment::Kind::Hdri) {
        auto img = read_hdr_image(d.environment.file);
        if (!img) return img.error();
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
    scene->set_camera(PinholeCamera::from(d.camera));
    BRDFKIT_TRY(scene->commit());
    report();
    kLog.info(scene->to_string());
    return scene;
}

}  // namespace brdfkit
