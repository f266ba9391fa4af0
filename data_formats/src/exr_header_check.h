// exr_header_check.h (internal to data_formats/) — a walk over an OpenEXR file's header bytes
// before the library sees them. OpenEXR 3.1 allocates an attribute's value from its size field
// before reading it (fuzz finding: a 1.5 KB file asked for 1.8 GB, 12 s of zero-filling) and
// sizes tile offset tables from the windows; after this walk both are bounded by the file's
// size. Plain bytes, no OpenEXR call: exr_io.cpp runs it first.
#pragma once
#include <cstddef>
#include <string>
#include <string_view>

namespace brdfkit::internal {

// Every attribute's declared size must fit in the bytes that follow it (and match the size
// OpenEXR itself reads for fixed-size types, channel lists and previews), and a tiled part must
// leave room for its level-0 tile offset table (8 bytes per tile). Returns an empty string when
// the header is plausible, else what is wrong. `header_end` receives the offset just past a
// single-part file's header (its offset table).
std::string check_exr_header_fits(std::string_view bytes, size_t& header_end);

}  // namespace brdfkit::internal
