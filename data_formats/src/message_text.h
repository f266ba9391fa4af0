// message_text.h (internal) — quoting pieces of untrusted input inside error messages: at most
// `max_bytes` of it, between single quotes, with control bytes and non-ASCII bytes written as
// \xNN, so a message about a binary or UTF-16 file stays one readable line (no NULs, no escape
// sequences reaching the user's terminal).
#pragma once
#include <cstddef>
#include <string>
#include <string_view>

namespace brdfkit::internal {

// `s` with control and non-ASCII bytes written as \xNN (for third-party messages that quote
// input, such as nlohmann's "last read: '...'").
inline std::string escape_nonprintable(std::string_view s) {
    static constexpr char kHex[] = "0123456789abcdef";
    std::string q;
    for (char ch : s) {
        const auto c = static_cast<unsigned char>(ch);
        if (c >= 0x20 && c < 0x7f) {
            q.push_back(ch);
        } else {
            q += "\\x";
            q.push_back(kHex[c >> 4]);
            q.push_back(kHex[c & 15]);
        }
    }
    return q;
}

inline std::string quote_excerpt(std::string_view s, size_t max_bytes = 60) {
    return "'" + escape_nonprintable(s.substr(0, max_bytes)) + (s.size() > max_bytes ? "...'" : "'");
}

}  // namespace brdfkit::internal
