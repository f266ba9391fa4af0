// scene_fixture.h — the small files a fuzzed (or seed) scene may name, written by our own writers
// into one folder: table.bkt (a 4x4x2 RGB table), sky.hdr (8x4 RGBE), mesh.obj (one triangle),
// plate.hdr (the backplate). parse_scene checks that named files exist and hashes their bytes,
// so scenes that name these get past the file checks into the rest of the parser.
#pragma once
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/hdr_image.h>

#include "fuzz_util.h"

#include <filesystem>

namespace brdfkit::fuzz {

inline void write_scene_fixture(const std::filesystem::path& dir) {
    std::filesystem::create_directories(dir);
    TableGrid grid{{4, 1.5707963267948966, AxisWarp::Linear},
                   {4, 3.141592653589793, AxisWarp::Square},
                   {2, 3.141592653589793, AxisWarp::Linear}};
    std::vector<float> values(size_t(grid.node_count()) * 3, 0.25f);
    auto table = BrdfTable::create(grid, rgb_bands(), std::move(values));
    BRDFKIT_CHECK(table);
    BRDFKIT_CHECK(write_brdf_table(*table, dir / "table.bkt"));
    HdrImage sky(8, 4);
    for (size_t i = 0; i < sky.pixels.size(); ++i) sky.pixels[i] = 0.5f + float(i % 7);
    BRDFKIT_CHECK(write_rgbe(sky, dir / "sky.hdr"));
    BRDFKIT_CHECK(write_rgbe(sky, dir / "plate.hdr"));
    BRDFKIT_CHECK(write_file_atomic(dir / "mesh.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
}

}  // namespace brdfkit::fuzz
