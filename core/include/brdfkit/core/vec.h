// vec.h — a 3-vector of float or double for directions and positions. Plain aggregate, no SIMD:
// clarity first, Eigen is used where linear algebra is needed.
#pragma once
#include <cmath>
#include <string>

namespace brdfkit {

template <typename T>
struct Vec3 {
    T x = 0, y = 0, z = 0;

    constexpr Vec3() = default;
    constexpr Vec3(T x_, T y_, T z_) : x(x_), y(y_), z(z_) {}
    template <typename U>
    constexpr explicit Vec3(const Vec3<U>& v) : x(T(v.x)), y(T(v.y)), z(T(v.z)) {}

    constexpr T operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
    constexpr Vec3 operator-() const { return {-x, -y, -z}; }
    constexpr Vec3& operator+=(const Vec3& b) { x += b.x; y += b.y; z += b.z; return *this; }
    constexpr Vec3& operator-=(const Vec3& b) { x -= b.x; y -= b.y; z -= b.z; return *this; }
    constexpr Vec3& operator*=(T s) { x *= s; y *= s; z *= s; return *this; }
    constexpr bool operator==(const Vec3&) const = default;

    std::string to_string() const;
};

using Vec3d = Vec3<double>;
using Vec3f = Vec3<float>;

template <typename T> constexpr Vec3<T> operator+(Vec3<T> a, const Vec3<T>& b) { return a += b; }
template <typename T> constexpr Vec3<T> operator-(Vec3<T> a, const Vec3<T>& b) { return a -= b; }
template <typename T> constexpr Vec3<T> operator*(Vec3<T> a, T s) { return a *= s; }
template <typename T> constexpr Vec3<T> operator*(T s, Vec3<T> a) { return a *= s; }
template <typename T> constexpr Vec3<T> operator/(const Vec3<T>& a, T s) { return {a.x / s, a.y / s, a.z / s}; }

template <typename T> constexpr T dot(const Vec3<T>& a, const Vec3<T>& b) {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <typename T> constexpr Vec3<T> cross(const Vec3<T>& a, const Vec3<T>& b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <typename T> T length(const Vec3<T>& a) { return std::hypot(a.x, a.y, a.z); }
template <typename T> constexpr T length_squared(const Vec3<T>& a) { return dot(a, a); }
// Unit vector along `a`; `a` must be non-zero (a zero vector gives NaNs, by IEEE rules).
template <typename T> Vec3<T> normalize(const Vec3<T>& a) { return a / length(a); }
// |a| as sqrt(a·a) (within ~1 ulp of length()), for hot loops: several times faster than
// length()'s three-argument hypot, which guards against overflow and underflow of the squares.
// Only for vectors whose squared components are representable: |a| between about 1e-150 and
// 1e150 for double, 1e-18 and 1e18 for float (unit directions, sums of two of them, triangle
// edge products of scene-sized geometry).
template <typename T> T length_fast(const Vec3<T>& a) { return std::sqrt(dot(a, a)); }
// normalize() with length_fast(); the same range restriction.
template <typename T> Vec3<T> normalize_fast(const Vec3<T>& a) { return a / length_fast(a); }

// Angle between two unit vectors, accurate at 0 and π (no acos near ±1).
template <typename T> T angle_between(const Vec3<T>& a, const Vec3<T>& b) {
    return T(2) * std::atan2(length(a - b), length(a + b));
}

// Direction from spherical angles about +z: θ from the zenith, φ counter-clockwise from +x.
template <typename T> Vec3<T> spherical_direction(T theta, T phi) {
    const T s = std::sin(theta);
    return {s * std::cos(phi), s * std::sin(phi), std::cos(theta)};
}
template <typename T> T spherical_theta(const Vec3<T>& w) { return std::atan2(std::hypot(w.x, w.y), w.z); }
// In (−π, π]; 0 for directions on the z axis.
template <typename T> T spherical_phi(const Vec3<T>& w) { return std::atan2(w.y, w.x); }

}  // namespace brdfkit
