// text.h — the small string helpers our text readers and the SCPI code share: trimming,
// splitting at a separator or at whitespace, and a strict, locale-free number parser.
//
// All functions work on bytes (ASCII); no locale is consulted, so a reader behaves the same
// whatever the host's LC_CTYPE/LC_NUMERIC. Returned std::string_views point into the argument:
// they are valid only as long as the characters they view (do not split a temporary std::string
// and keep the pieces). Inputs are already bounded by the callers (file or message size caps);
// split() yields at most s.size() + 1 views.
#pragma once
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

// The six ASCII whitespace bytes: space, \t, \n, \v, \f, \r — exactly what std::isspace accepts
// in the "C" locale, so trim() matches the std::isspace loops it replaced.
inline constexpr std::string_view kAsciiWhitespace = " \t\n\v\f\r";

// `s` without leading and trailing bytes that occur in `chars` (default: ASCII whitespace).
// Interior bytes are untouched. trim("") == "", and a string made only of `chars` gives "".
// Pass e.g. " " to strip only spaces (SCPI replies, where a tab would be a protocol error).
std::string_view trim(std::string_view s, std::string_view chars = kAsciiWhitespace);
// Only the leading bytes in `chars` removed.
std::string_view trim_left(std::string_view s, std::string_view chars = kAsciiWhitespace);
// Only the trailing bytes in `chars` removed.
std::string_view trim_right(std::string_view s, std::string_view chars = kAsciiWhitespace);

// The fields of `s` between occurrences of `sep`, untrimmed, empty fields kept: N separators
// give N + 1 fields, so split("", ',') == {""}, split(",", ',') == {"", ""} and
// split("a,,b", ',') == {"a", "", "b"}. The result is never empty. No quoting or escaping.
std::vector<std::string_view> split(std::string_view s, char sep);

// split(s, sep) with trim() (ASCII whitespace) applied to every field; the number of fields is
// the same, so "a , b" gives {"a", "b"} and " , " gives {"", ""}.
std::vector<std::string_view> split_trimmed(std::string_view s, char sep);

// The maximal runs of non-whitespace bytes (kAsciiWhitespace) of `s`, in order. Never contains
// an empty view: "", "  " and "\t\r\n" all give {}; "  a \t b\r" gives {"a", "b"}.
std::vector<std::string_view> split_whitespace(std::string_view s);

// Strict decimal parse: `s` must be, in full, a number that std::from_chars
// (std::chars_format::general) accepts, optionally preceded by one '+' when it has no '-' (so a
// sign, digits, '.', exponent;
// no whitespace, no hex, no "0x", no thousands separators, no locale decimal comma), and the
// value must be finite ("inf", "nan" and out-of-range values like 1e999 are rejected).
// Returns true and writes `out` on success; returns false and leaves `out` unchanged otherwise.
// Callers trim first if their format allows surrounding blanks.
[[nodiscard]] bool parse_double(std::string_view s, double& out);

// "0x" and lower-case hex digits, zero-padded to at least `min_digits`: hex(0x82, 2) = "0x82",
// hex(5, 2) = "0x05" — endpoint addresses, status bytes and register addresses in messages.
std::string hex(uint64_t value, int min_digits = 0);

}  // namespace brdfkit
