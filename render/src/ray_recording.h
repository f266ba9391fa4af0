// ray_recording.h (internal) — the tracer's ray queries, recorded for the benchmark of bare
// Embree against the tracer (bench/render_bench.cpp, which includes this header by its path):
// a measuring hook, not part of the renderer's API.
#pragma once
#include <brdfkit/core/vec.h>
#include <brdfkit/render/integrator.h>
#include <brdfkit/render/render_scene.h>

#include <cstdint>
#include <vector>

namespace brdfkit::internal {

// One ray query of a path.
struct RecordedRay {
    Vec3f origin, direction;
    float t_near = 0, t_far = 0;
    bool shadow = false;  // occluded() rather than intersect()
};

// Traces the first `max_samples` camera samples (pixel order, sample 0 of each pixel, then 1,
// ...) single-threaded and returns every ray query they made, in order.
std::vector<RecordedRay> record_rays(const RenderScene& scene, const RenderOptions& options, int64_t max_samples);

}  // namespace brdfkit::internal
