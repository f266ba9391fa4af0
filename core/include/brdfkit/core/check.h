// check.h — BRDFKIT_CHECK for broken invariants (bugs, not bad input): abort with file:line,
// the condition and an optional message. Active in every build type.
#pragma once
#include <sstream>
#include <string>

namespace brdfkit::internal {
[[noreturn]] void check_failed(const char* file, int line, const char* condition,
                               const std::string& message);
}  // namespace brdfkit::internal

#define BRDFKIT_CHECK(cond)                                                     \
    do {                                                                        \
        if (!(cond)) ::brdfkit::internal::check_failed(__FILE__, __LINE__, #cond, {}); \
    } while (false)

// BRDFKIT_CHECK_MSG(n > 0, "n = " << n)
#define BRDFKIT_CHECK_MSG(cond, stream_expr)                                      \
    do {                                                                          \
        if (!(cond)) {                                                            \
            std::ostringstream brdfkit_check_os_;                                 \
            brdfkit_check_os_ << stream_expr;                                     \
            ::brdfkit::internal::check_failed(__FILE__, __LINE__, #cond,          \
                                              brdfkit_check_os_.str());           \
        }                                                                         \
    } while (false)
