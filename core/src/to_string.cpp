// to_string() of the small core value types, so errors and test failures can print them whole.
#include <brdfkit/core/coords.h>
#include <brdfkit/core/vec.h>

#include <cstdio>

namespace brdfkit {

template <typename T>
std::string Vec3<T>::to_string() const {
    char buf[96];
    std::snprintf(buf, sizeof buf, "(%.17g, %.17g, %.17g)", double(x), double(y), double(z));
    return buf;
}

template <typename T>
std::string SpecularCoords<T>::to_string() const {
    char buf[128];
    std::snprintf(buf, sizeof buf, "(sigma %.12g deg, vartheta %.12g deg, phi %.12g deg)",
                  double(sigma) * 180 / std::numbers::pi, double(vartheta) * 180 / std::numbers::pi,
                  double(phi) * 180 / std::numbers::pi);
    return buf;
}

template struct Vec3<float>;
template struct Vec3<double>;
template struct SpecularCoords<float>;
template struct SpecularCoords<double>;

}  // namespace brdfkit
