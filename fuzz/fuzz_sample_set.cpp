// Fuzz target: the *.samples.csv sample-set / journal reader (parse_sample_set, sample_set.h).
// Invariants on success: the set validates and round-trips exactly (sample_set_check.h); a
// dropped torn row is only ever the last one, and valid_bytes never exceeds the input.
#include <brdfkit/data_formats/sample_set.h>

#include "sample_set_check.h"

using namespace brdfkit;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    SampleReadReport report;
    auto set = parse_sample_set(fuzz::as_view(data, size), fuzz::kInputName, &report);
    if (!set) {
        fuzz::check_error(set.error());
        return 0;
    }
    BRDFKIT_CHECK(report.valid_bytes <= size);
    BRDFKIT_CHECK(report.rows == int64_t(set->samples.size()));
    fuzz::check_sample_set_roundtrip(*set);
    return 0;
}
