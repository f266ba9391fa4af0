// sample_set_rows.h (internal to data_formats/) — the pieces of the *.samples.csv format that
// the set's reader and writer (sample_set.cpp), the journal (sample_journal.cpp) and band
// reduction (band_reduction.cpp) share: validation, line 1, the header row and a data row.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/sample_set.h>

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace brdfkit::internal {

// Errors: InvalidArgument (no bands, too many, a name that disagrees with its centre, a repeat).
Result<void> validate_bands(const std::vector<Band>& bands);
// Errors: InvalidArgument naming the sample and the value that is wrong.
Result<void> validate_sample(const Sample& s, size_t band_count);

// The metadata's "bands": [{"name", "center_nm"}, ...].
nlohmann::json bands_json(const std::vector<Band>& bands);
// Line 1: magic + metadata (with "units" and "bands" set from the set itself), newline included.
Result<std::string> first_line(const nlohmann::json& metadata, const std::vector<Band>& bands);
// Line 2 without its newline.
std::string header_row_for(const std::vector<Band>& bands);
// One data row with its newline, doubles in their shortest round-trip form.
void append_row(std::string& out, const Sample& s);

}  // namespace brdfkit::internal
