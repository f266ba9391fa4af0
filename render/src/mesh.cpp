// mesh.cpp — built-in shapes with exact normals, OBJ loading (tinyobjloader) and transforms.
#include <brdfkit/render/mesh.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/file_io.h>

#include <tiny_obj_loader.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <unordered_map>

namespace brdfkit {

namespace {

const Logger kLog("render");

Vec3f to_f(const Vec3d& v) { return Vec3f(v); }

// A closed surface given over (θ ∈ [0, π], φ ∈ [0, 2π)): rings of n_phi vertices at interior
// θ and one vertex at each pole. `point` and `normal` give the exact surface point and normal.
TriangleMesh lat_long_mesh(int n_theta, int n_phi, const std::function<Vec3d(double, double)>& point,
                           const std::function<Vec3d(double, double, const Vec3d&)>& normal) {
    TriangleMesh m;
    auto add = [&](double theta, double phi) {
        const Vec3d p = point(theta, phi);
        m.positions.push_back(to_f(p));
        m.normals.push_back(to_f(normalize(normal(theta, phi, p))));
    };
    add(0, 0);  // north pole: index 0
    for (int i = 1; i < n_theta; ++i)
        for (int j = 0; j < n_phi; ++j) add(kPi * i / n_theta, 2 * kPi * j / n_phi);
    add(kPi, 0);  // south pole: last index
    const uint32_t south = uint32_t(m.positions.size() - 1);
    auto ring = [&](int i, int j) { return uint32_t(1 + (i - 1) * n_phi + (j % n_phi)); };
    for (int j = 0; j < n_phi; ++j) {
        m.indices.insert(m.indices.end(), {0u, ring(1, j), ring(1, j + 1)});
        m.indices.insert(m.indices.end(), {south, ring(n_theta - 1, j + 1), ring(n_theta - 1, j)});
    }
    for (int i = 1; i + 1 < n_theta; ++i)
        for (int j = 0; j < n_phi; ++j) {
            const uint32_t a = ring(i, j), b = ring(i, j + 1), c = ring(i + 1, j), d = ring(i + 1, j + 1);
            m.indices.insert(m.indices.end(), {a, c, d, a, d, b});
        }
    return m;
}

int resolution_or(int resolution, int fallback) { return resolution > 0 ? std::max(resolution, 8) : fallback; }

// Rounded-box field ((x/a)^4 + (y/b)^4 + (z/c)^4 − 1 about `c0`) and its gradient.
double rounded_box(const Vec3d& p, const Vec3d& c0, const Vec3d& half, Vec3d& grad) {
    const double x = (p.x - c0.x) / half.x, y = (p.y - c0.y) / half.y, z = (p.z - c0.z) / half.z;
    grad = {4 * x * x * x / half.x, 4 * y * y * y / half.y, 4 * z * z * z / half.z};
    return x * x * x * x + y * y * y * y + z * z * z * z - 1;
}

struct CarShape {
    Vec3d body_c, body_h, cabin_c, cabin_h, interior;
    double k = 0.5;  // blend width of the smooth union (in field units)
};

CarShape car_shape(const Vec3d& s) {
    CarShape c;
    c.body_h = {0.5 * s.x, 0.5 * s.y, 0.275 * s.z};
    c.body_c = {0, 0, 0.275 * s.z};
    c.cabin_h = {0.27 * s.x, 0.42 * s.y, 0.25 * s.z};
    c.cabin_c = {-0.06 * s.x, 0, 0.75 * s.z};
    c.interior = {-0.06 * s.x, 0, 0.52 * s.z};  // inside both parts: the surface is star-shaped about it
    return c;
}

}  // namespace

Result<void> TriangleMesh::validate() const {
    if (indices.size() % 3 != 0) return unexpected(ErrorCode::InvalidArgument, "mesh index count is not a multiple of 3");
    if (!normals.empty() && normals.size() != positions.size())
        return unexpected(ErrorCode::InvalidArgument, "mesh has " + std::to_string(normals.size()) + " normals for " +
                                                          std::to_string(positions.size()) + " positions");
    for (uint32_t i : indices)
        if (i >= positions.size())
            return unexpected(ErrorCode::InvalidArgument, "mesh index " + std::to_string(i) + " is out of range");
    for (const Vec3f& p : positions)
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
            return unexpected(ErrorCode::InvalidArgument, "mesh has a non-finite vertex position");
    for (const Vec3f& n : normals)
        if (!std::isfinite(n.x) || !std::isfinite(n.y) || !std::isfinite(n.z))
            return unexpected(ErrorCode::InvalidArgument, "mesh has a non-finite vertex normal");
    return {};
}

std::string TriangleMesh::to_string() const {
    return str("mesh{", positions.size(), " vertices, ", triangle_count(), " triangles, ",
               normals.empty() ? "face normals" : "vertex normals", "}");
}

TriangleMesh make_sphere(double radius, int resolution) {
    const int n_phi = resolution_or(resolution, 128);
    return lat_long_mesh(
        n_phi / 2, n_phi, [&](double t, double p) { return spherical_direction(t, p) * radius; },
        [](double t, double p, const Vec3d&) { return spherical_direction(t, p); });
}

TriangleMesh make_plane(double sx, double sy) {
    TriangleMesh m;
    const float hx = float(sx / 2), hy = float(sy / 2);
    m.positions = {{-hx, -hy, 0}, {hx, -hy, 0}, {hx, hy, 0}, {-hx, hy, 0}};
    m.normals.assign(4, Vec3f{0, 0, 1});
    m.indices = {0, 1, 2, 0, 2, 3};
    return m;
}

TriangleMesh make_box(const Vec3d& size) {
    TriangleMesh m;
    const Vec3d h = size * 0.5;
    // Per face: normal axis and sign; four corners counter-clockwise seen from outside.
    for (int axis = 0; axis < 3; ++axis)
        for (int sign = -1; sign <= 1; sign += 2) {
            const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
            Vec3d n{0, 0, 0};
            (axis == 0 ? n.x : axis == 1 ? n.y : n.z) = sign;
            const uint32_t base = uint32_t(m.positions.size());
            const double us[4] = {-1, 1, 1, -1}, vs[4] = {-1, -1, 1, 1};
            for (int k = 0; k < 4; ++k) {
                double c[3];
                c[axis] = sign * h[axis];
                c[a1] = us[k] * h[a1];
                c[a2] = vs[k] * sign * h[a2];  // flips the winding on the negative face
                m.positions.push_back(Vec3f(Vec3d{c[0], c[1], c[2]}));
                m.normals.push_back(Vec3f(n));
            }
            m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
        }
    return m;
}

TriangleMesh make_torus(double R, double r, int resolution) {
    const int nu = resolution_or(resolution, 128), nv = std::max(8, nu / 2);
    TriangleMesh m;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const double u = 2 * kPi * i / nu, v = 2 * kPi * j / nv;
            // Exact normal: from the tube's centre circle to the point.
            const Vec3d n{std::cos(v) * std::cos(u), std::cos(v) * std::sin(u), std::sin(v)};
            const Vec3d c{R * std::cos(u), R * std::sin(u), 0};
            m.positions.push_back(to_f(c + n * r));
            m.normals.push_back(to_f(n));
        }
    auto id = [&](int i, int j) { return uint32_t((i % nu) * nv + (j % nv)); };
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const uint32_t a = id(i, j), b = id(i + 1, j), c = id(i, j + 1), d = id(i + 1, j + 1);
            m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
        }
    return m;
}

double car_body_field(const Vec3d& size, const Vec3d& p, Vec3d* gradient) {
    const CarShape c = car_shape(size);
    Vec3d ga, gb;
    const double a = rounded_box(p, c.body_c, c.body_h, ga);
    const double b = rounded_box(p, c.cabin_c, c.cabin_h, gb);
    // Polynomial smooth minimum (Quílez): s = h·a + (1−h)·b − k·h·(1−h), h = clamp(½ + ½(b−a)/k).
    // Its exact derivatives are ∂s/∂a = h, ∂s/∂b = 1 − h (the k terms cancel).
    const double h = std::clamp(0.5 + 0.5 * (b - a) / c.k, 0.0, 1.0);
    if (gradient) *gradient = ga * h + gb * (1 - h);
    return h * a + (1 - h) * b - c.k * h * (1 - h);
}

TriangleMesh make_car_body(const Vec3d& size, int resolution) {
    const int n_phi = resolution_or(resolution, 128);
    const CarShape c = car_shape(size);
    const double t_max = length(size) * 2;
    auto surface = [&](double theta, double phi) {
        const Vec3d d = spherical_direction(theta, phi);
        // March out of the body (F < 0 inside), then bisect the crossing to double precision.
        double lo = 0, hi = 0;
        const double step = t_max / 256;
        for (double t = step; t <= t_max; t += step) {
            if (car_body_field(size, c.interior + d * t) > 0) {
                hi = t;
                break;
            }
            lo = t;
        }
        BRDFKIT_CHECK_MSG(hi > 0, "car body ray did not leave the body");
        for (int it = 0; it < 60; ++it) {
            const double mid = 0.5 * (lo + hi);
            (car_body_field(size, c.interior + d * mid) > 0 ? hi : lo) = mid;
        }
        return c.interior + d * (0.5 * (lo + hi));
    };
    return lat_long_mesh(n_phi / 2, n_phi, surface, [&](double, double, const Vec3d& p) {
        Vec3d g;
        car_body_field(size, p, &g);
        return g;
    });
}

void transform_mesh(TriangleMesh& mesh, const Vec3d& scale, const Vec3d& rot, const Vec3d& translate) {
    // R = Rz · Ry · Rx (x applied first).
    const double cx = std::cos(rot.x), sx = std::sin(rot.x), cy = std::cos(rot.y), sy = std::sin(rot.y),
                 cz = std::cos(rot.z), sz = std::sin(rot.z);
    auto rotate = [&](Vec3d v) {
        v = {v.x, cx * v.y - sx * v.z, sx * v.y + cx * v.z};
        v = {cy * v.x + sy * v.z, v.y, -sy * v.x + cy * v.z};
        return Vec3d{cz * v.x - sz * v.y, sz * v.x + cz * v.y, v.z};
    };
    for (Vec3f& p : mesh.positions) {
        const Vec3d q{double(p.x) * scale.x, double(p.y) * scale.y, double(p.z) * scale.z};
        p = Vec3f(rotate(q) + translate);
    }
    for (Vec3f& n : mesh.normals) {
        const Vec3d q{double(n.x) / scale.x, double(n.y) / scale.y, double(n.z) / scale.z};
        n = Vec3f(normalize(rotate(q)));
    }
    // A mirroring scale (never produced by the parser, which wants positive factors) would
    // also need the winding flipped; positive scales keep it.
}

Result<TriangleMesh> load_obj(const std::filesystem::path& file, ObjNormals normals) {
    const std::string name = file.string();
    auto bytes = read_file_bytes(file);
    if (!bytes) return bytes.error();
    tinyobj::ObjReaderConfig config;
    config.triangulate = true;
    config.vertex_color = false;
    config.mtl_search_path = "";
    tinyobj::ObjReader reader;
    // From memory: the read above is bounded; materials are not used (the scene assigns them).
    if (!reader.ParseFromString(*bytes, std::string(), config))
        return unexpected(ErrorCode::Malformed, name + ": not a readable OBJ file: " + reader.Error());
    if (!reader.Warning().empty()) kLog.debug(name + ": tinyobjloader: " + reader.Warning());
    const tinyobj::attrib_t& attrib = reader.GetAttrib();
    const size_t nv = attrib.vertices.size() / 3, nn = attrib.normals.size() / 3;
    for (float f : attrib.vertices)
        if (!std::isfinite(f)) return unexpected(ErrorCode::Malformed, name + ": a vertex position is not finite");
    int64_t corners = 0;
    for (const tinyobj::shape_t& s : reader.GetShapes()) corners += int64_t(s.mesh.indices.size());
    if (corners / 3 > kMaxMeshTriangles)
        return unexpected(ErrorCode::LimitExceeded,
                          str(name, ": ", corners / 3, " triangles; the renderer takes at most ", kMaxMeshTriangles));
    if (corners == 0) return unexpected(ErrorCode::Malformed, name + ": no faces");

    bool have_file_normals = normals == ObjNormals::File && nn > 0;
    for (const tinyobj::shape_t& s : reader.GetShapes()) {
        for (const tinyobj::index_t& idx : s.mesh.indices) {
            if (idx.vertex_index < 0 || size_t(idx.vertex_index) >= nv)
                return unexpected(ErrorCode::Malformed, str(name, ": face refers to vertex ", idx.vertex_index + 1,
                                                            " of ", nv));
            if (have_file_normals && (idx.normal_index < 0 || size_t(idx.normal_index) >= nn)) have_file_normals = false;
        }
    }
    TriangleMesh m;
    auto vertex = [&](int i) {
        return Vec3f{attrib.vertices[3 * size_t(i)], attrib.vertices[3 * size_t(i) + 1], attrib.vertices[3 * size_t(i) + 2]};
    };
    if (have_file_normals) {
        // One mesh vertex per distinct (position, normal) pair.
        std::unordered_map<uint64_t, uint32_t> ids;
        for (const tinyobj::shape_t& s : reader.GetShapes())
            for (const tinyobj::index_t& idx : s.mesh.indices) {
                const uint64_t key = (uint64_t(uint32_t(idx.vertex_index)) << 32) | uint32_t(idx.normal_index);
                auto [it, fresh] = ids.emplace(key, uint32_t(m.positions.size()));
                if (fresh) {
                    m.positions.push_back(vertex(idx.vertex_index));
                    const size_t k = 3 * size_t(idx.normal_index);
                    Vec3f n{attrib.normals[k], attrib.normals[k + 1], attrib.normals[k + 2]};
                    const float len = length(n);
                    if (!(len > 0) || !std::isfinite(len))
                        return unexpected(ErrorCode::Malformed, str(name, ": normal ", idx.normal_index + 1, " is zero or not finite"));
                    m.normals.push_back(n / len);
                }
                m.indices.push_back(it->second);
            }
    } else {
        for (size_t i = 0; i < nv; ++i) m.positions.push_back(vertex(int(i)));
        for (const tinyobj::shape_t& s : reader.GetShapes())
            for (const tinyobj::index_t& idx : s.mesh.indices) m.indices.push_back(uint32_t(idx.vertex_index));
        if (normals != ObjNormals::Face) {
            // Area-weighted vertex normals (the unnormalised cross product weighs by area).
            std::vector<Vec3d> acc(m.positions.size(), Vec3d{0, 0, 0});
            for (size_t t = 0; t + 2 < m.indices.size(); t += 3) {
                const Vec3d a(m.positions[m.indices[t]]), b(m.positions[m.indices[t + 1]]), c(m.positions[m.indices[t + 2]]);
                const Vec3d n = cross(b - a, c - a);
                for (int k = 0; k < 3; ++k) acc[m.indices[t + size_t(k)]] += n;
            }
            m.normals.resize(m.positions.size());
            for (size_t i = 0; i < acc.size(); ++i) {
                const double len = length(acc[i]);
                m.normals[i] = len > 0 ? Vec3f(acc[i] / len) : Vec3f{0, 0, 1};  // unused vertices
            }
        }
    }
    if (auto ok = m.validate(); !ok) return unexpected(ErrorCode::Malformed, name + ": " + ok.error().message);
    return m;
}

Result<TriangleMesh> make_object_mesh(const SceneObject& o) {
    TriangleMesh m;
    Vec3d scale{1, 1, 1};
    switch (o.shape) {
        case SceneShape::Sphere: m = make_sphere(o.radius, o.resolution); break;
        case SceneShape::Plane: m = make_plane(o.size.x, o.size.y); break;
        case SceneShape::Box: m = make_box(o.size); break;
        case SceneShape::Torus: m = make_torus(o.major_radius, o.minor_radius, o.resolution); break;
        case SceneShape::Car: m = make_car_body(o.size, o.resolution); break;
        case SceneShape::Obj: {
            auto loaded = load_obj(o.file, o.normals);
            if (!loaded) return loaded.error();
            m = std::move(*loaded);
            scale = o.scale;
            break;
        }
    }
    transform_mesh(m, scale, o.rotate_rad, o.center);
    return m;
}

}  // namespace brdfkit
