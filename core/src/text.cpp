#include <brdfkit/core/text.h>

#include <cstdio>

#include <charconv>
#include <cmath>
#include <system_error>

namespace brdfkit {

std::string_view trim_left(std::string_view s, std::string_view chars) {
    const size_t b = s.find_first_not_of(chars);
    return b == std::string_view::npos ? std::string_view() : s.substr(b);
}

std::string_view trim_right(std::string_view s, std::string_view chars) {
    const size_t e = s.find_last_not_of(chars);
    return e == std::string_view::npos ? std::string_view() : s.substr(0, e + 1);
}

std::string_view trim(std::string_view s, std::string_view chars) { return trim_right(trim_left(s, chars), chars); }

std::vector<std::string_view> split(std::string_view s, char sep) {
    std::vector<std::string_view> fields;
    size_t start = 0;
    while (true) {
        const size_t end = s.find(sep, start);
        fields.push_back(s.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start));
        if (end == std::string_view::npos) return fields;
        start = end + 1;  // a separator as the last byte gives a final empty field (start == size)
    }
}

std::vector<std::string_view> split_trimmed(std::string_view s, char sep) {
    std::vector<std::string_view> fields = split(s, sep);
    for (std::string_view& f : fields) f = trim(f);
    return fields;
}

std::vector<std::string_view> split_whitespace(std::string_view s) {
    std::vector<std::string_view> tokens;
    size_t i = s.find_first_not_of(kAsciiWhitespace);
    while (i != std::string_view::npos) {
        const size_t j = s.find_first_of(kAsciiWhitespace, i);
        tokens.push_back(s.substr(i, j == std::string_view::npos ? std::string_view::npos : j - i));
        if (j == std::string_view::npos) break;
        i = s.find_first_not_of(kAsciiWhitespace, j);
    }
    return tokens;
}

bool parse_double(std::string_view s, double& out) {
    // from_chars rejects a leading '+' (it mirrors strtod's pattern minus the sign), but SCPI
    // replies and measurement files write "+1.5E+01": accept exactly one.
    if (!s.empty() && s.front() == '+') {
        s.remove_prefix(1);
        if (!s.empty() && s.front() == '-') return false;  // "+-5" is not a number
    }
    if (s.empty()) return false;
    double v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v)) return false;
    out = v;
    return true;
}

std::string hex(uint64_t value, int min_digits) {
    char buf[24];
    std::snprintf(buf, sizeof buf, "0x%0*llx", min_digits, static_cast<unsigned long long>(value));
    return buf;
}

}  // namespace brdfkit
