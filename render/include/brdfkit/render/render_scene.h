// render_scene.h — everything the path tracer reads: camera, meshes with their materials (in
// an Embree scene), the environment and directional lights. Built programmatically (tests,
// benchmarks) or from a scene file (build_render_scene). Immutable and thread-safe after
// commit().
#pragma once
#include <brdfkit/core/progress.h>
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/scene.h>
#include <brdfkit/daylight/backplate_alignment.h>
#include <brdfkit/render/embree_scene.h>
#include <brdfkit/render/environment.h>
#include <brdfkit/render/material.h>
#include <brdfkit/render/mesh.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace brdfkit {

// A pinhole camera. Image pixel (x, y), y down, covers [x, x+1) × [y, y+1) of the image plane.
class PinholeCamera {
  public:
    PinholeCamera() = default;
    // Aborts (BRDFKIT_CHECK) on a degenerate frame or sizes < 1 (the scene parser validates).
    PinholeCamera(const Vec3d& position, const Vec3d& target, const Vec3d& up, double vfov_rad, int width, int height);
    static PinholeCamera from(const SceneCamera& c) { return PinholeCamera(c.position, c.target, c.up, c.vfov_rad, c.width, c.height); }

    // Unit direction through image point (px, py) in pixel units.
    Vec3d direction(double px, double py) const;
    const Vec3d& position() const { return position_; }
    int width() const { return width_; }
    int height() const { return height_; }

  private:
    Vec3d position_, forward_{0, 1, 0}, right_{1, 0, 0}, up_{0, 0, 1};
    double tan_half_ = 0.36, aspect_ = 4.0 / 3.0;
    int width_ = 320, height_ = 240;
};

// The shadow catcher (docs/compositing.md): a horizontal square at z = height, `size` metres on a
// side, centred on the z axis, fully transparent. It is not in the Embree scene: rays test it
// analytically, so it never occludes a light for the objects and nothing can hit it from below.
struct ShadowCatcher {
    double height = 0;
    double size = 40;
    // The distance t in (t_min, t_max) at which the ray o + t·d (d unit) crosses the square.
    bool intersect(const Vec3d& o, const Vec3d& d, double t_max, double& t) const;
};

// The double frame's background (backplate.h): an ordinary photograph and the camera it was taken
// with, in the world frame. `scale` converts its linear values to the scene's radiance units.
struct BackplateLayer {
    HdrImage image;
    ViewCamera camera;  // its width/height are the image's; hfov and orientation its lens and aim
    double scale = 1;
    // Radiance the photograph shows along world direction `d` (bilinear); nullopt outside its frame.
    std::optional<Rgb> lookup(const Vec3d& d) const;
};

class RenderScene {
  public:
    [[nodiscard]] static Result<RenderScene> create();

    int add_material(std::shared_ptr<const Material> material);
    // The mesh is copied; `material` is an index from add_material().
    [[nodiscard]] Result<void> add_mesh(TriangleMesh mesh, int material);
    void set_environment(Environment environment) { environment_ = std::move(environment); }
    void add_light(const DirectionalLight& light) { lights_.push_back(light); }
    void set_camera(const PinholeCamera& camera) { camera_ = camera; }
    void set_shadow_catcher(const ShadowCatcher& catcher) { catcher_ = catcher; }
    // The render camera should look through the backplate's camera (same aim and field of view).
    void set_backplate(BackplateLayer backplate) { backplate_ = std::move(backplate); }
    // Builds the acceleration structure; add nothing afterwards.
    [[nodiscard]] Result<void> commit();

    const PinholeCamera& camera() const { return camera_; }
    const EmbreeScene& embree() const { return embree_; }
    const Environment& environment() const { return environment_; }
    const std::vector<DirectionalLight>& lights() const { return lights_; }
    const std::optional<ShadowCatcher>& shadow_catcher() const { return catcher_; }
    const std::optional<BackplateLayer>& backplate() const { return backplate_; }
    const TriangleMesh& mesh(uint32_t geometry) const { return meshes_[geometry]; }
    const Material& material_of(uint32_t geometry) const { return *materials_[size_t(mesh_material_[geometry])]; }
    std::string to_string() const;

  private:
    explicit RenderScene(EmbreeScene embree) : embree_(std::move(embree)) {}
    EmbreeScene embree_;
    std::vector<TriangleMesh> meshes_;
    std::vector<int> mesh_material_;
    std::vector<std::shared_ptr<const Material>> materials_;
    Environment environment_;
    std::vector<DirectionalLight> lights_;
    PinholeCamera camera_;
    std::optional<ShadowCatcher> catcher_;
    std::optional<BackplateLayer> backplate_;
};

// Loads every mesh, material and the HDRI of a scene description. Errors name the file or
// the object ("objects[3] (car3): ...").
[[nodiscard]] Result<RenderScene> build_render_scene(const SceneDescription& scene,
                                                     const ProgressCallback& progress = {});

}  // namespace brdfkit
