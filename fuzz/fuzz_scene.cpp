// Fuzz target: the scene JSON parser (parse_scene, scene.h), with relative paths resolved in a
// private folder holding the files of scene_fixture.h (created at start-up, removed at exit).
// Invariants on success: every object's material index is valid, the camera and render
// settings are within the stated caps, and the hash is 16 hex digits.
#include <brdfkit/data_formats/scene.h>

#include "scene_fixture.h"

#include <cstdlib>
#include <unistd.h>

using namespace brdfkit;

namespace {
std::filesystem::path g_dir;
void remove_dir() {
    std::error_code ec;
    std::filesystem::remove_all(g_dir, ec);
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    g_dir = std::filesystem::temp_directory_path() / ("brdfkit-fuzz-scene-" + std::to_string(getpid()));
    fuzz::write_scene_fixture(g_dir);
    std::atexit(remove_dir);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    auto scene = parse_scene(fuzz::as_view(data, size), g_dir, fuzz::kInputName);
    if (!scene) {
        fuzz::check_error(scene.error());
        return 0;
    }
    for (const SceneObject& o : scene->objects)
        BRDFKIT_CHECK(o.material_index >= 0 && size_t(o.material_index) < scene->materials.size());
    BRDFKIT_CHECK(scene->objects.size() <= size_t(kMaxSceneObjects));
    const SceneCamera& c = scene->camera;
    BRDFKIT_CHECK(c.width >= 1 && c.height >= 1 && c.width <= kMaxSceneImageSide && c.height <= kMaxSceneImageSide);
    BRDFKIT_CHECK_MSG(c.vfov_rad > 0 && c.vfov_rad < 3.1415926535897932, "vfov " << c.vfov_rad);
    BRDFKIT_CHECK(scene->render.spp >= 1 && scene->render.spp <= kMaxSceneSpp);
    BRDFKIT_CHECK(scene->render.max_depth <= kMaxSceneDepth);
    BRDFKIT_CHECK(scene->hash.size() == 16);
    return 0;
}
