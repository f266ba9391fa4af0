// embree_scene.cpp — the only file that calls Embree (rtc*). RAII handles release the device,
// the scene and geometries in the right order (geometries are released right after attaching:
// the scene keeps its own reference, as in Embree's minimal tutorial).
#include <brdfkit/render/embree_scene.h>

#include <brdfkit/core/log.h>

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <limits>

namespace brdfkit {

namespace {

const Logger kLog("render");

void embree_error(void* /*user*/, RTCError code, const char* message) {
    kLog.error(str("Embree error ", int(code), ": ", message ? message : "(no message)"));
}

struct DeviceHandle {
    RTCDevice device = nullptr;
    DeviceHandle() = default;
    explicit DeviceHandle(RTCDevice d) : device(d) {}
    DeviceHandle(const DeviceHandle&) = delete;
    DeviceHandle& operator=(const DeviceHandle&) = delete;
    ~DeviceHandle() {
        if (device) rtcReleaseDevice(device);
    }
};

struct SceneHandle {
    RTCScene scene = nullptr;
    SceneHandle() = default;
    explicit SceneHandle(RTCScene s) : scene(s) {}
    SceneHandle(const SceneHandle&) = delete;
    SceneHandle& operator=(const SceneHandle&) = delete;
    ~SceneHandle() {
        if (scene) rtcReleaseScene(scene);
    }
};

struct GeometryHandle {
    RTCGeometry geometry = nullptr;
    explicit GeometryHandle(RTCGeometry g) : geometry(g) {}
    GeometryHandle(const GeometryHandle&) = delete;
    GeometryHandle& operator=(const GeometryHandle&) = delete;
    ~GeometryHandle() {
        if (geometry) rtcReleaseGeometry(geometry);
    }
};

}  // namespace

struct EmbreeScene::Impl {
    // Declaration order = reverse destruction order: the scene goes before its device.
    DeviceHandle device;
    SceneHandle scene;
    bool committed = false;
    size_t triangles = 0;
};

EmbreeScene::EmbreeScene(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
EmbreeScene::EmbreeScene(EmbreeScene&&) noexcept = default;
EmbreeScene& EmbreeScene::operator=(EmbreeScene&&) noexcept = default;
EmbreeScene::~EmbreeScene() = default;

Result<EmbreeScene> EmbreeScene::create() {
    auto impl = std::make_unique<Impl>();
    impl->device.device = rtcNewDevice("verbose=0");
    if (!impl->device.device) {
        const RTCError code = rtcGetDeviceError(nullptr);
        return unexpected(ErrorCode::Unsupported, str("cannot create an Embree device (error ", int(code), ")"));
    }
    rtcSetDeviceErrorFunction(impl->device.device, embree_error, nullptr);
    impl->scene.scene = rtcNewScene(impl->device.device);
    if (!impl->scene.scene) return unexpected(ErrorCode::Unsupported, "cannot create an Embree scene");
    rtcSetSceneFlags(impl->scene.scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(impl->scene.scene, RTC_BUILD_QUALITY_HIGH);
    return EmbreeScene(std::move(impl));
}

Result<uint32_t> EmbreeScene::add_mesh(const TriangleMesh& mesh) {
    if (impl_->committed) return unexpected(ErrorCode::Unsupported, "EmbreeScene::add_mesh after commit()");
    BRDFKIT_TRY(mesh.validate());
    if (mesh.positions.empty() || mesh.indices.empty())
        return unexpected(ErrorCode::InvalidArgument, "EmbreeScene::add_mesh: empty mesh");
    GeometryHandle geom(rtcNewGeometry(impl_->device.device, RTC_GEOMETRY_TYPE_TRIANGLE));
    if (!geom.geometry) return unexpected(ErrorCode::LimitExceeded, "Embree could not create a geometry");
    // Embree-owned buffers: the caller's mesh may go away. Embree pads them for its 16-byte loads.
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom.geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                          RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.positions.size()));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(geom.geometry, RTC_BUFFER_TYPE_INDEX, 0,
                                                               RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), mesh.triangle_count()));
    if (!v || !idx) return unexpected(ErrorCode::LimitExceeded, "Embree could not allocate the mesh buffers");
    for (size_t i = 0; i < mesh.positions.size(); ++i) {
        v[3 * i] = mesh.positions[i].x;
        v[3 * i + 1] = mesh.positions[i].y;
        v[3 * i + 2] = mesh.positions[i].z;
    }
    std::memcpy(idx, mesh.indices.data(), mesh.indices.size() * sizeof(uint32_t));
    rtcCommitGeometry(geom.geometry);
    const uint32_t id = rtcAttachGeometry(impl_->scene.scene, geom.geometry);
    impl_->triangles += mesh.triangle_count();
    return id;
}

Result<void> EmbreeScene::commit() {
    rtcCommitScene(impl_->scene.scene);
    const RTCError err = rtcGetDeviceError(impl_->device.device);
    if (err != RTC_ERROR_NONE)
        return unexpected(ErrorCode::LimitExceeded, str("Embree could not build the scene (error ", int(err), ")"));
    impl_->committed = true;
    return {};
}

RayHit EmbreeScene::intersect(const Vec3f& o, const Vec3f& d, float t_near, float t_far) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray.org_x = o.x;
    rh.ray.org_y = o.y;
    rh.ray.org_z = o.z;
    rh.ray.dir_x = d.x;
    rh.ray.dir_y = d.y;
    rh.ray.dir_z = d.z;
    rh.ray.tnear = t_near;
    rh.ray.tfar = t_far;
    rh.ray.time = 0;
    rh.ray.mask = 0xffffffffu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene.scene, &context, &rh);
    RayHit h;
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
    h.hit = true;
    h.t = rh.ray.tfar;
    h.geometry = rh.hit.geomID;
    h.primitive = rh.hit.primID;
    h.u = rh.hit.u;
    h.v = rh.hit.v;
    h.geometric_normal = {rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z};
    return h;
}

bool EmbreeScene::occluded(const Vec3f& o, const Vec3f& d, float t_near, float t_far) const {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray;
    ray.org_x = o.x;
    ray.org_y = o.y;
    ray.org_z = o.z;
    ray.dir_x = d.x;
    ray.dir_y = d.y;
    ray.dir_z = d.z;
    ray.tnear = t_near;
    ray.tfar = t_far;
    ray.time = 0;
    ray.mask = 0xffffffffu;
    ray.id = 0;
    ray.flags = 0;
    rtcOccluded1(impl_->scene.scene, &context, &ray);
    // Embree sets tfar to -inf when the ray is occluded.
    return ray.tfar < 0;
}

size_t EmbreeScene::triangle_count() const { return impl_->triangles; }

}  // namespace brdfkit
