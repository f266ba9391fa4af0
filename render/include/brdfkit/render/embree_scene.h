// embree_scene.h — the ray-tracing kernel: an Embree 3 device and scene of triangle meshes
// behind one small interface. Every rtc* call of brdfkit lives in render/src/embree_scene.cpp
// (a move to Embree 4 is a one-file change); Embree's headers never appear in ours.
//
// The device's error callback goes to the "render" Logger. The scene is built with
// RTC_SCENE_FLAG_ROBUST (watertight traversal: rays through shared edges and vertices do not
// slip between triangles) and RTC_BUILD_QUALITY_HIGH. After commit() the scene is immutable
// and intersect()/occluded() are thread-safe.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/render/mesh.h>

#include <cstdint>
#include <memory>

namespace brdfkit {

struct RayHit {
    bool hit = false;
    float t = 0;                 // distance along the (unit) ray direction
    uint32_t geometry = 0;       // index of the mesh, in the order of add_mesh()
    uint32_t primitive = 0;      // triangle index within the mesh
    float u = 0, v = 0;          // barycentrics of vertices 1 and 2
    Vec3f geometric_normal;      // unnormalised (v1 − v0) × (v2 − v0), as Embree reports it
};

class EmbreeScene {
  public:
    // Errors: Unsupported when the Embree device cannot be created (message from Embree).
    [[nodiscard]] static Result<EmbreeScene> create();
    EmbreeScene(EmbreeScene&&) noexcept;
    EmbreeScene& operator=(EmbreeScene&&) noexcept;
    ~EmbreeScene();

    // Copies the mesh into Embree's buffers; returns its geometry index (0, 1, ...).
    // Errors: InvalidArgument for an invalid mesh; Unsupported after commit().
    [[nodiscard]] Result<uint32_t> add_mesh(const TriangleMesh& mesh);
    // Builds the acceleration structure. Errors: Io-free — an Embree failure (out of memory)
    // is reported as LimitExceeded with Embree's message.
    [[nodiscard]] Result<void> commit();

    // Closest hit with t in [t_near, t_far]; `direction` need not be unit length, t is in
    // units of its length.
    RayHit intersect(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far) const;
    // Whether anything is hit with t in [t_near, t_far].
    bool occluded(const Vec3f& origin, const Vec3f& direction, float t_near, float t_far) const;

    size_t triangle_count() const;

  private:
    struct Impl;
    explicit EmbreeScene(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace brdfkit
