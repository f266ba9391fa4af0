// Fuzz target: the Radiance RGBE (.hdr) reader (parse_rgbe, hdr_image.h): header, resolution
// line in all 8 orientations, flat / new-style RLE / old-style RLE scanlines.
// Invariants on success: hdr_check.h; every pixel is finite and ≥ 0 (RGBE has no sign, NaN or
// Inf; EXPOSURE/COLORCORR are positive finite); and the image re-encodes (encode_rgbe) and
// decodes back to within one mantissa step of each pixel's largest channel (RGBE's precision:
// the shared exponent leaves 8 bits for the brightest channel).
#include <brdfkit/data_formats/hdr_image.h>

#include "hdr_check.h"

#include <algorithm>

using namespace brdfkit;

namespace {
const double kMaxRgbe = std::ldexp(255.0, 255 - 136);
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    auto image = parse_rgbe(fuzz::as_view(data, size), fuzz::kInputName);
    if (!image) {
        fuzz::check_error(image.error());
        return 0;
    }
    fuzz::check_hdr_image(*image);
    for (float v : image->pixels) BRDFKIT_CHECK_MSG(std::isfinite(v) && v >= 0, "pixel value " << v);

    auto bytes = encode_rgbe(*image, RgbeEncoding::RunLength, "reencoded");
    BRDFKIT_CHECK_MSG(bytes, "a decoded image does not encode: " << bytes.error().to_string());
    auto again = parse_rgbe(*bytes, "reencoded");
    BRDFKIT_CHECK_MSG(again, "an encoded image does not decode: " << again.error().to_string());
    BRDFKIT_CHECK(again->width == image->width && again->height == image->height);
    for (int y = 0; y < image->height; ++y)
        for (int x = 0; x < image->width; ++x) {
            double peak = 0;
            for (int c = 0; c < 3; ++c) peak = std::max(peak, double(image->at(x, y, c)));
            // write_rgbe clamps values above the largest RGBE value (255·2^119 ≈ 1.7e38; an
            // EXPOSURE below 1 can decode to more) to it, as hdr_image.h states.
            peak = std::min(peak, kMaxRgbe);
            for (int c = 0; c < 3; ++c) {
                const double a = std::min(double(image->at(x, y, c)), kMaxRgbe), b = again->at(x, y, c);
                // 2/128 of the peak: one mantissa step of truncation plus the half-step bin centre.
                BRDFKIT_CHECK_MSG(std::abs(a - b) <= peak * (2.0 / 128.0) + 1e-37,
                                  "pixel " << x << "," << y << " channel " << c << ": " << a << " -> " << b);
            }
        }
    return 0;
}
