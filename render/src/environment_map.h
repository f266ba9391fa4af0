// environment_map.h (internal) — what an image Environment (environment.h) holds: the map's
// pixels as 16-byte records, an alias table per sampling mode over the pixels that mode can
// pick, and the per-row tables; built by Environment::from_image, immutable afterwards.
#pragma once
#include <brdfkit/core/color.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/render/distribution.h>
#include <brdfkit/render/environment.h>

#include "large_table.h"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace brdfkit::internal {

struct EnvironmentMap {
    // One pixel of the map in one aligned 16-byte record, its radiance: a lookup — eval_pdf(),
    // what every escaped BRDF-sampled ray needs, a cache miss in a table of 8 MB for a 1k map —
    // reads one line. The solid-angle density of each sampling mode is not stored but computed
    // from the radiance (texel_pdf): the pixel's weight is w = max(Y − offset, 0)·Ω_row, so
    // P / Ω_row = max(Y − offset, 0) / Σw, the same number as the stored density up to the
    // rounding of one division (it had 32 bytes with two double densities: twice the table).
    struct alignas(16) Texel {
        float r = 0, g = 0, b = 0;
        float unused = 0;
    };
    static_assert(sizeof(Texel) == 16);
    // Rec.709 luminance of a texel, in double exactly as from_image() weighted it.
    static double texel_luminance(const Texel& t) { return rec709_luminance(double(t.r), double(t.g), double(t.b)); }
    // Solid-angle density of mode `mode` (0 Plain, 1 Compensated) at a direction in texel `t`:
    // exactly 0 for the pixels that mode's alias table does not hold, positive for the others.
    double texel_pdf(const Texel& t, int mode) const {
        return std::max(texel_luminance(t) - pdf_offset[mode], 0.0) * pdf_scale[mode];
    }
    // The alias table of one mode over the pixels it can pick (weight > 0) only — under MIS
    // compensation that is the part of the map brighter than its mean (for syferfontein a few
    // per cent of the pixels), so the table a light sample reads at a random place is a small
    // fraction of the map and mostly stays in cache; 16 bytes a bucket.
    struct Bucket {
        double threshold = 1;  // keep this bucket's pixel when the fraction of u·n is below this
        uint32_t pixel = 0;    // the bucket's own pixel
        uint32_t alias = 0;    // the bucket whose pixel is taken otherwise
    };
    struct BucketTable {  // the view alias_sample() (distribution.h) reads
        const Bucket* b;
        const EnvironmentMap* map;
        int mode;
        double threshold(int i) const { return b[i].threshold; }
        int alias(int i) const { return int(b[i].alias); }
        double probability(int i) const {
            const uint32_t p = b[i].pixel;
            return map->texel_pdf(map->texels[p], mode) * map->row_solid_angle[p / uint32_t(map->width)];
        }
    };
    using TexelVector = std::vector<Texel, LargeTableAllocator<Texel>>;
    using BucketVector = std::vector<Bucket, LargeTableAllocator<Bucket>>;

    int width = 0, height = 0;
    double rotation = 0, cos_rot = 1, sin_rot = 0;
    std::vector<double> row_solid_angle;
    std::vector<double> row_cos;  // cos θ at the row edges, height + 1
    TexelVector texels;           // width·height
    BucketVector plain_buckets, compensated_buckets;
    // texel_pdf() per mode: the luminance the weights subtract (0, or the map's mean Ȳ under
    // compensation) and 1 / Σw.
    double pdf_offset[2] = {0, 0}, pdf_scale[2] = {0, 0};

    // The pixel index y·width + x that world direction `dir` (unit) sees.
    int pixel_of(const Vec3d& dir) const;
    const BucketVector& buckets(EnvSampling mode) const {
        return mode == EnvSampling::Plain ? plain_buckets : compensated_buckets;
    }
    static int mode_index(EnvSampling mode) { return mode == EnvSampling::Plain ? 0 : 1; }
};

}  // namespace brdfkit::internal
