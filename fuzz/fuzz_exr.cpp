// Fuzz target: OpenEXR through brdfkit's wrapper (parse_exr, hdr_image.h), which reads from
// memory through its own Imf::IStream (no temporary files). OpenEXR itself is the Debian build,
// not instrumented: ASan sees its heap only through the allocator and the mem* interceptors, so
// this target mostly tests our use of it — the caps checked before the library sizes anything,
// exceptions turned into errors, the channel and window handling.
// Invariants on success: hdr_check.h.
#include <brdfkit/data_formats/hdr_image.h>

#include "hdr_check.h"

using namespace brdfkit;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    auto image = parse_exr(std::string(fuzz::as_view(data, size)), fuzz::kInputName);
    if (!image) {
        fuzz::check_error(image.error());
        return 0;
    }
    fuzz::check_hdr_image(*image);
    return 0;
}
