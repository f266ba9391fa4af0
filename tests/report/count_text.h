// count_text.h — how often a string occurs in generated SVG/HTML text (report tests).
#pragma once
#include <string>

namespace brdfkit::test {

// Non-overlapping occurrences of `what` in `s`.
inline size_t count_text(const std::string& s, const std::string& what) {
    size_t n = 0;
    for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
    return n;
}

}  // namespace brdfkit::test
