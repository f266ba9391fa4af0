// Fuzz target: the .bkt BRDF table reader (parse_brdf_table, brdf_table.h).
// Invariants on success: the table re-serialises and re-parses to the same grid, bands and
// values, and evaluates to finite, non-negative values anywhere (create() refuses NaN, Inf and
// negative values, and trilinear weights are convex).
#include <brdfkit/data_formats/brdf_table.h>

#include "fuzz_util.h"

#include <vector>

using namespace brdfkit;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    auto table = parse_brdf_table(fuzz::as_view(data, size), fuzz::kInputName);
    if (!table) {
        fuzz::check_error(table.error());
        return 0;
    }
    const std::string bytes = serialize_brdf_table(*table);
    auto again = parse_brdf_table(bytes, "reserialised");
    BRDFKIT_CHECK_MSG(again, "a parsed table does not re-parse: " << again.error().to_string());
    BRDFKIT_CHECK(again->grid().to_string() == table->grid().to_string());
    BRDFKIT_CHECK(again->band_count() == table->band_count());
    for (int b = 0; b < table->band_count(); ++b) {
        BRDFKIT_CHECK(again->bands()[size_t(b)].name == table->bands()[size_t(b)].name);
        BRDFKIT_CHECK(fuzz::same(again->bands()[size_t(b)].center_nm, table->bands()[size_t(b)].center_nm));
    }
    const auto v0 = table->values(), v1 = again->values();
    BRDFKIT_CHECK(v0.size() == v1.size());
    for (size_t i = 0; i < v0.size(); ++i) BRDFKIT_CHECK_MSG(v0[i] == v1[i], "value " << i << " changed");

    std::vector<float> out(size_t(table->band_count()));
    const SpecularCoordsd probes[] = {{0, 0, 0}, {0.7, 0.02, 2.5}, {1.5707963267948966, 3.14159, -1.0}};
    for (const auto& c : probes) {
        table->eval(c, out);
        for (float f : out) BRDFKIT_CHECK_MSG(std::isfinite(f) && f >= 0, "eval gave " << f);
    }
    return 0;
}
