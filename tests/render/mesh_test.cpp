// Built-in shapes (exact normals, closed surfaces), the car body's implicit normals, OBJ
// loading with each normal mode and bad OBJ files, transforms.
#include <brdfkit/core/angles.h>
#include <brdfkit/render/mesh.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>

namespace brdfkit {
namespace {


// Signed volume by the divergence theorem: a closed, consistently wound mesh gives its volume.
double volume(const TriangleMesh& m) {
    double v = 0;
    for (size_t t = 0; t < m.indices.size(); t += 3) {
        const Vec3d a(m.positions[m.indices[t]]), b(m.positions[m.indices[t + 1]]), c(m.positions[m.indices[t + 2]]);
        v += dot(a, cross(b, c)) / 6;
    }
    return v;
}

// Every undirected edge used by exactly two triangles: the mesh is closed (watertight).
bool closed(const TriangleMesh& m) {
    std::map<std::pair<uint32_t, uint32_t>, int> edges;
    for (size_t t = 0; t < m.indices.size(); t += 3)
        for (int k = 0; k < 3; ++k) {
            uint32_t a = m.indices[t + size_t(k)], b = m.indices[t + size_t((k + 1) % 3)];
            if (a > b) std::swap(a, b);
            ++edges[{a, b}];
        }
    for (const auto& [e, n] : edges)
        if (n != 2) return false;
    return true;
}

TEST(Mesh, SphereAndTorusHaveExactNormalsAndVolumes) {
    const TriangleMesh s = make_sphere(2.0, 256);
    ASSERT_TRUE(s.validate());
    EXPECT_TRUE(closed(s));
    for (size_t i = 0; i < s.positions.size(); ++i) {
        const Vec3d p(s.positions[i]), n(s.normals[i]);
        EXPECT_NEAR(length(p), 2.0, 1e-6);
        EXPECT_LT(angle_between(n, p / length(p)), 1e-6);
    }
    // An inscribed polyhedron: volume a little below 4/3 π r³ (relative deficit ~ (π/n)²).
    EXPECT_NEAR(volume(s), 4.0 / 3 * kPi * 8, 4.0 / 3 * kPi * 8 * 1e-3);
    EXPECT_GT(volume(s), 0) << "counter-clockwise seen from outside";

    const TriangleMesh t = make_torus(1.0, 0.3, 256);
    EXPECT_TRUE(closed(t));
    EXPECT_NEAR(volume(t), 2 * kPi * kPi * 1.0 * 0.09, 2 * kPi * kPi * 0.09 * 1e-3);
    for (size_t i = 0; i < t.positions.size(); ++i) {
        const Vec3d p(t.positions[i]), n(t.normals[i]);
        const Vec3d c = Vec3d{p.x, p.y, 0} / std::hypot(p.x, p.y);  // tube centre circle
        EXPECT_LT(angle_between(n, normalize(p - c)), 1e-5);
    }
}

TEST(Mesh, BoxAndPlane) {
    const TriangleMesh b = make_box({1, 2, 3});
    EXPECT_EQ(b.triangle_count(), 12u);
    EXPECT_NEAR(volume(b), 6.0, 1e-6);
    const TriangleMesh p = make_plane(4, 2);
    EXPECT_EQ(p.triangle_count(), 2u);
    const Vec3d n = cross(Vec3d(p.positions[1]) - Vec3d(p.positions[0]), Vec3d(p.positions[2]) - Vec3d(p.positions[0]));
    EXPECT_GT(n.z, 0);
    EXPECT_NEAR(length(n), 8.0, 1e-6);  // twice one triangle's area (4 × 2 / 2)
}

TEST(Mesh, CarBodyNormalsAreTheGradientOfItsField) {
    const Vec3d size{4.2, 1.8, 1.4};
    const TriangleMesh car = make_car_body(size, 128);
    ASSERT_TRUE(car.validate());
    EXPECT_TRUE(closed(car));
    EXPECT_GT(volume(car), 0.5 * size.x * size.y * size.z * 0.5);
    double zmin = 1e9, zmax = -1e9;
    for (size_t i = 0; i < car.positions.size(); ++i) {
        const Vec3d p(car.positions[i]);
        zmin = std::min(zmin, p.z), zmax = std::max(zmax, p.z);
        // On the surface (float positions) and with the exact gradient direction.
        Vec3d g;
        EXPECT_NEAR(car_body_field(size, p, &g), 0.0, 1e-4);
        EXPECT_LT(angle_between(Vec3d(car.normals[i]), normalize(g)), 1e-5);
        // The gradient is the field's: compare with central differences.
        const double h = 1e-6;
        const Vec3d fd{(car_body_field(size, p + Vec3d{h, 0, 0}) - car_body_field(size, p - Vec3d{h, 0, 0})) / (2 * h),
                       (car_body_field(size, p + Vec3d{0, h, 0}) - car_body_field(size, p - Vec3d{0, h, 0})) / (2 * h),
                       (car_body_field(size, p + Vec3d{0, 0, h}) - car_body_field(size, p - Vec3d{0, 0, h})) / (2 * h)};
        EXPECT_NEAR(length(fd - g), 0.0, 1e-5 * (1 + length(g)));
    }
    EXPECT_NEAR(zmin, 0.0, 0.01);
    EXPECT_NEAR(zmax, size.z, 0.05);
    // Concave somewhere (the fillet between bonnet and cabin) and convex elsewhere: along the
    // top centre line the surface height's second derivative changes sign.
    int concave = 0, convex = 0;
    auto top = [&](double x) {
        double lo = 0, hi = size.z * 1.5;
        for (int i = 0; i < 60; ++i) {
            const double mid = 0.5 * (lo + hi);
            (car_body_field(size, {x, 0, mid}) > 0 ? hi : lo) = mid;
        }
        return lo;
    };
    for (double x = -1.8; x <= 1.8; x += 0.05) {
        const double d2 = top(x - 0.05) - 2 * top(x) + top(x + 0.05);
        (d2 > 1e-4 ? concave : d2 < -1e-4 ? convex : concave) += d2 > 1e-4 || d2 < -1e-4 ? 1 : 0;
    }
    EXPECT_GT(concave, 0);
    EXPECT_GT(convex, 0);
}

TEST(Mesh, LoadsObjWithEachNormalMode) {
    test::TempDir dir;
    // A unit quad as two triangles plus a polygon (fanned), with file normals tilted.
    const std::string obj =
        "# test\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 3 0 0\nv 3 1 0\nv 2 1 0\n"
        "vn 0 0 2\nvn 0.1 0 1\n"
        "f 1//1 2//1 3//2\nf 1//1 3//2 4//1\nf 5//1 6//1 7//1 8//1\n";
    const auto file = dir.write("quad.obj", obj);
    auto m = load_obj(file, ObjNormals::File);
    ASSERT_TRUE(m) << m.error().to_string();
    EXPECT_EQ(m->triangle_count(), 4u);
    EXPECT_EQ(m->normals.size(), m->positions.size());
    for (const Vec3f& n : m->normals) EXPECT_NEAR(length(n), 1.0f, 1e-6f);
    auto smooth = load_obj(file, ObjNormals::Smooth);
    ASSERT_TRUE(smooth);
    EXPECT_EQ(smooth->positions.size(), 8u);
    for (const Vec3f& n : smooth->normals) EXPECT_NEAR(n.z, 1.0f, 1e-6f);
    auto face = load_obj(file, ObjNormals::Face);
    ASSERT_TRUE(face);
    EXPECT_TRUE(face->normals.empty());
    // Missing normals in the file: File falls back to smooth ones.
    auto none = load_obj(dir.write("plain.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), ObjNormals::File);
    ASSERT_TRUE(none);
    EXPECT_EQ(none->normals.size(), 3u);
}

TEST(Mesh, RejectsBadObjFilesNamingThem) {
    test::TempDir dir;
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"out_of_range.obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n"},
        {"empty.obj", "# nothing\n"},
        {"relative.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -9\n"},
        {"zero_normal.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nf 1//1 2//1 3//1\n"},
        {"binary.obj", std::string("\x00\x01\x02\xff\xfe garbage \x00", 16)},
    };
    for (const auto& [name, text] : cases) {
        auto m = load_obj(dir.write(name, text), ObjNormals::File);
        ASSERT_FALSE(m) << name;
        EXPECT_NE(m.error().message.find(name), std::string::npos) << m.error().message;
    }
    auto missing = load_obj(dir / "missing.obj", ObjNormals::File);
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
}

TEST(Mesh, TransformRotatesScalesAndMovesNormalsConsistently) {
    TriangleMesh m = make_sphere(1.0, 32);
    transform_mesh(m, {2, 1, 1}, {0, 0, kPi / 2}, {5, 0, 0});
    // An ellipsoid 2×1×1 turned by 90° about z: now long along y, centred at x = 5.
    double ymax = 0;
    for (const Vec3f& p : m.positions) ymax = std::max(ymax, double(p.y));
    EXPECT_NEAR(ymax, 2.0, 1e-5);
    for (size_t i = 0; i < m.positions.size(); ++i) {
        // Ellipsoid normal ∝ ((x−5), y/4, z) for semi-axes (1, 2, 1).
        const Vec3d p(m.positions[i]);
        const Vec3d g = normalize(Vec3d{p.x - 5, p.y / 4, p.z});
        EXPECT_LT(angle_between(Vec3d(m.normals[i]), g), 1e-5);
    }
}

TEST(Mesh, SceneObjectsBecomeWorldMeshes) {
    SceneObject o;
    o.shape = SceneShape::Torus;
    o.major_radius = 0.5;
    o.minor_radius = 0.18;
    o.center = {1.8, 0.4, 0.18};
    auto m = make_object_mesh(o);
    ASSERT_TRUE(m);
    double zmin = 1e9;
    for (const Vec3f& p : m->positions) zmin = std::min(zmin, double(p.z));
    EXPECT_NEAR(zmin, 0.0, 1e-5);  // resting on the ground
}

}  // namespace
}  // namespace brdfkit
