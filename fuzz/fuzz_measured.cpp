// Fuzz targets: the measured-BRDF importers of measured_import.h — Cornell (.brdf), ALTA
// (.alta/.dat) and ASTM E1392 (.astm) — through their in-memory entry points. One source,
// three executables (fuzz/CMakeLists.txt sets BRDFKIT_FUZZ_READER): each gets its own corpus.
// Invariant on success: the SampleSet validates and round-trips exactly (sample_set_check.h).
#include <brdfkit/data_formats/measured_import.h>

#include "sample_set_check.h"

using namespace brdfkit;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string_view text = fuzz::as_view(data, size);
#if BRDFKIT_FUZZ_READER == 1
    auto set = parse_cornell_brdf(text, fuzz::kInputName);
#elif BRDFKIT_FUZZ_READER == 2
    auto set = parse_alta(text, fuzz::kInputName);
#elif BRDFKIT_FUZZ_READER == 3
    // The length's parity picks the angle unit (any byte of the text would change its meaning),
    // so both branches of the ASTM reader are reached.
    AstmOptions options;
    if (size % 2 == 1) options.angle_unit = AngleUnit::Radians;
    auto set = parse_astm(text, fuzz::kInputName, options);
#else
#error "BRDFKIT_FUZZ_READER must be 1 (Cornell), 2 (ALTA) or 3 (ASTM)"
#endif
    if (!set) {
        fuzz::check_error(set.error());
        return 0;
    }
    fuzz::check_sample_set_roundtrip(*set);
    return 0;
}
