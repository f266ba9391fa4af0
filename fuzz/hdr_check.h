// hdr_check.h — invariants of an image an HDR reader accepted: sizes within the caps of
// hdr_image.h, pixel count = width·height·channels, and luminance_stats partitions the pixels.
#pragma once
#include <brdfkit/data_formats/hdr_image.h>

#include "fuzz_util.h"

namespace brdfkit::fuzz {

inline void check_hdr_image(const HdrImage& image) {
    auto ok = image.validate();
    BRDFKIT_CHECK_MSG(ok, "a reader returned an invalid image: " << ok.error().to_string());
    BRDFKIT_CHECK(image.width <= kMaxHdrSide && image.height <= kMaxHdrSide);
    BRDFKIT_CHECK(int64_t(image.width) * image.height <= kMaxHdrPixels);
    const LuminanceStats stats = luminance_stats(image);
    BRDFKIT_CHECK(stats.finite + stats.nonfinite == int64_t(image.pixel_count()));
    BRDFKIT_CHECK(stats.min <= stats.max || stats.finite == 0);
}

}  // namespace brdfkit::fuzz
