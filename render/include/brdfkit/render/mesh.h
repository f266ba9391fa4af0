// mesh.h — triangle meshes for the renderer: the built-in shapes of the scene file (sphere,
// plane, box, torus, and a procedural rounded car-like body with both convex and concave
// curvature) with exact per-vertex normals, and OBJ files through tinyobjloader.
//
// "Exact normals": each vertex of a built-in curved shape carries the analytic normal of the
// smooth surface it samples (sphere: radial; torus: from the tube centre; car: the gradient of
// its implicit function), not an average of face normals, so shading converges to the smooth
// surface as the tessellation is refined. Positions in metres, world frame z up.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/scene.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace brdfkit {

// Largest mesh the renderer accepts (LimitExceeded above it): 64 M triangles.
inline constexpr int64_t kMaxMeshTriangles = int64_t(1) << 26;

struct TriangleMesh {
    std::vector<Vec3f> positions;
    // Unit vertex normals, one per position, or empty for flat (geometric) shading.
    std::vector<Vec3f> normals;
    std::vector<uint32_t> indices;  // 3 per triangle, counter-clockwise seen from outside

    size_t triangle_count() const { return indices.size() / 3; }
    // InvalidArgument if an index is out of range, sizes disagree, or a value is not finite.
    [[nodiscard]] Result<void> validate() const;
    std::string to_string() const;
};

// Built-in shapes, centred at the origin; `resolution` sets the tessellation (segments around).
TriangleMesh make_sphere(double radius, int resolution = 128);
TriangleMesh make_plane(double size_x, double size_y);                   // z = 0, normal +z
TriangleMesh make_box(const Vec3d& size);                                 // flat faces
TriangleMesh make_torus(double major_radius, double minor_radius, int resolution = 128);  // axis +z
// A rounded car-like body, `size` = (length along x, width along y, height along z), its
// bottom at z = 0: a smooth union of a rounded box (the body) and a narrower, shorter one
// (the cabin), which makes a concave fillet between bonnet and windscreen and convex rounded
// edges elsewhere. The surface is the zero set of an implicit function F; vertices lie on it
// (found by bisection along rays from an interior point) and normals are ∇F/|∇F| there.
TriangleMesh make_car_body(const Vec3d& size, int resolution = 128);
// The car body's implicit function and its exact gradient (exposed for tests): F < 0 inside.
double car_body_field(const Vec3d& size, const Vec3d& p, Vec3d* gradient = nullptr);

// Reads an OBJ file (triangulated; polygons are fanned), at most kMaxFileBytes and
// kMaxMeshTriangles. Normals: File uses the file's vn where every corner has one and smooth
// area-weighted normals otherwise; Smooth always recomputes them; Face drops them.
// Errors: NotFound, Io, Malformed (tinyobjloader's message, out-of-range indices, non-finite
// values, no triangles), LimitExceeded — each naming the file.
[[nodiscard]] Result<TriangleMesh> load_obj(const std::filesystem::path& file, ObjNormals normals);

// Applies scale (per axis), rotation (about x, then y, then z) and translation, in that order,
// to positions; normals are transformed by the inverse transpose and renormalised.
void transform_mesh(TriangleMesh& mesh, const Vec3d& scale, const Vec3d& rotate_rad, const Vec3d& translate);

// The mesh of one scene object (built-in shape or OBJ), transformed into the world.
[[nodiscard]] Result<TriangleMesh> make_object_mesh(const SceneObject& object);

}  // namespace brdfkit
