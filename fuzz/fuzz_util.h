// fuzz_util.h — what every brdfkit fuzz target shares: the input as a string_view, and the
// invariants every parser promises for bad input (docs/fuzzing.md): it answers with a Result
// error whose message names the input, never crashes, hangs or allocates beyond its stated cap
// (libFuzzer's -rss_limit_mb / -malloc_limit_mb enforce the last one from fuzz/run).
//
// A broken invariant is reported with BRDFKIT_CHECK_MSG, which aborts: libFuzzer keeps the input
// as a crash artifact, exactly as for a sanitizer report.
#pragma once
#include <brdfkit/core/check.h>
#include <brdfkit/core/result.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace brdfkit::fuzz {

inline std::string_view as_view(const uint8_t* data, size_t size) {
    return {reinterpret_cast<const char*>(data), size};
}

// The name every target passes as the "file": errors must quote it.
inline constexpr std::string_view kInputName = "fuzz-input";

// An error from a parser must name its input (the file name in real use) and say something.
inline void check_error(const Error& e, std::string_view name = kInputName) {
    BRDFKIT_CHECK_MSG(e.message.find(name) != std::string::npos,
                      "error message does not name the input '" << name << "': " << e.to_string());
    BRDFKIT_CHECK_MSG(e.message.size() > name.size() + 2, "error message says nothing: " << e.to_string());
}

// Same value, where NaN equals NaN (unknown uncertainties are NaN in memory).
inline bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

}  // namespace brdfkit::fuzz
