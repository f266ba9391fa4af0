// frame.h — an orthonormal frame (s, t, n) for moving directions between world and local
// shading space, where the normal is +z (the convention of coords.h).
#pragma once
#include <brdfkit/core/vec.h>
#include <cmath>

namespace brdfkit {

template <typename T>
struct Frame {
    Vec3<T> s{1, 0, 0}, t{0, 1, 0}, n{0, 0, 1};

    // A frame around unit normal `n`, by the branchless construction of Duff et al. 2017
    // ("Building an Orthonormal Basis, Revisited", JCGT 6(1)): continuous except on n.z = 0's sign flip.
    static Frame from_normal(const Vec3<T>& n) {
        const T sign = std::copysign(T(1), n.z);
        const T a = T(-1) / (sign + n.z);
        const T b = n.x * n.y * a;
        return {Vec3<T>{T(1) + sign * n.x * n.x * a, sign * b, -sign * n.x},
                Vec3<T>{b, sign + n.y * n.y * a, -n.y}, n};
    }
    Vec3<T> to_local(const Vec3<T>& w) const { return {dot(w, s), dot(w, t), dot(w, n)}; }
    Vec3<T> from_local(const Vec3<T>& w) const { return s * w.x + t * w.y + n * w.z; }
};

using Framed = Frame<double>;
using Framef = Frame<float>;

}  // namespace brdfkit
