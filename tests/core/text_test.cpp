#include <brdfkit/core/text.h>

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {
namespace {

using Views = std::vector<std::string_view>;

// A string_view literal that may hold NUL bytes.
template <size_t N>
std::string_view bytes(const char (&s)[N]) {
    return std::string_view(s, N - 1);
}

TEST(Text, TrimEmptyAndAllWhitespace) {
    EXPECT_EQ(trim(""), "");
    EXPECT_EQ(trim(" "), "");
    EXPECT_EQ(trim(" \t\n\v\f\r"), "");
    EXPECT_EQ(trim_left("  \t"), "");
    EXPECT_EQ(trim_right("\r\n "), "");
}

TEST(Text, TrimEachWhitespaceKindAndKeepsInterior) {
    for (char c : kAsciiWhitespace) {
        const std::string s = std::string(2, c) + "a" + c + "b" + std::string(3, c);
        EXPECT_EQ(trim(s), std::string("a") + c + "b") << "byte " << int(c);
        EXPECT_EQ(trim_left(s), std::string("a") + c + "b" + std::string(3, c)) << "byte " << int(c);
        EXPECT_EQ(trim_right(s), std::string(2, c) + "a" + c + "b") << "byte " << int(c);
    }
    EXPECT_EQ(trim("x"), "x");
    EXPECT_EQ(trim(" \r\n value 1 \t\r\n"), "value 1");
}

TEST(Text, TrimWhitespaceSetMatchesCLocaleIsspace) {
    // The helpers replaced std::isspace loops; the default set must be the same 6 bytes.
    for (int b = 0; b < 256; ++b) {
        const char c = char(b);
        const bool in_set = kAsciiWhitespace.find(c) != std::string_view::npos;
        EXPECT_EQ(in_set, std::isspace(b) != 0) << "byte " << b;
        const std::string s(1, c);
        EXPECT_EQ(trim(s).empty(), in_set) << "byte " << b;
    }
    // NUL and non-ASCII bytes are data, not whitespace.
    EXPECT_EQ(trim(bytes(" \0 ")), bytes("\0"));
    EXPECT_EQ(trim("\xc2\xa0x\xc2\xa0"), "\xc2\xa0x\xc2\xa0");  // UTF-8 NBSP is not trimmed
}

TEST(Text, TrimCustomSet) {
    EXPECT_EQ(trim("  \t5 ", " "), "\t5");  // only spaces: the tab stays
    EXPECT_EQ(trim_right(" 45 \r \r", " \r"), " 45");
    EXPECT_EQ(trim_left("\r 45", " "), "\r 45");
    EXPECT_EQ(trim("xxaxx", "x"), "a");
    EXPECT_EQ(trim("abc", ""), "abc");  // empty set removes nothing
}

TEST(Text, TrimReturnsViewIntoArgument) {
    const std::string s = "  abc  ";
    const std::string_view t = trim(s);
    EXPECT_EQ(t.data(), s.data() + 2);
    EXPECT_EQ(t.size(), 3u);
}

TEST(Text, SplitKeepsEmptyFields) {
    EXPECT_EQ(split("", ','), (Views{""}));
    EXPECT_EQ(split(",", ','), (Views{"", ""}));
    EXPECT_EQ(split(",,,", ','), (Views{"", "", "", ""}));
    EXPECT_EQ(split("a", ','), (Views{"a"}));
    EXPECT_EQ(split("a,b", ','), (Views{"a", "b"}));
    EXPECT_EQ(split("a,,b", ','), (Views{"a", "", "b"}));
    EXPECT_EQ(split(",a", ','), (Views{"", "a"}));
    EXPECT_EQ(split("a,", ','), (Views{"a", ""}));
    EXPECT_EQ(split(" a , b ", ','), (Views{" a ", " b "}));  // untrimmed
    EXPECT_EQ(split("a;b,c", ';'), (Views{"a", "b,c"}));
}

TEST(Text, SplitFieldCountIsSeparatorCountPlusOne) {
    const std::string s = ",x,,yy,,,z,";
    size_t seps = 0;
    for (char c : s) seps += c == ',';
    const Views f = split(s, ',');
    EXPECT_EQ(f.size(), seps + 1);
    // Joining the fields back gives the input: nothing lost, nothing added.
    std::string joined;
    for (size_t i = 0; i < f.size(); ++i) joined += (i ? "," : "") + std::string(f[i]);
    EXPECT_EQ(joined, s);
}

TEST(Text, SplitOnNulSeparator) {
    EXPECT_EQ(split(bytes("a\0b\0"), '\0'), (Views{"a", "b", ""}));
}

TEST(Text, SplitTrimmed) {
    EXPECT_EQ(split_trimmed("", ','), (Views{""}));
    EXPECT_EQ(split_trimmed(" , ", ','), (Views{"", ""}));
    EXPECT_EQ(split_trimmed(" a ,\tb\t, c d \r", ','), (Views{"a", "b", "c d"}));
    EXPECT_EQ(split_trimmed("1,2,", ','), (Views{"1", "2", ""}));
}

TEST(Text, SplitWhitespaceDropsEmptyFields) {
    EXPECT_EQ(split_whitespace(""), Views{});
    EXPECT_EQ(split_whitespace(" "), Views{});
    EXPECT_EQ(split_whitespace(" \t\n\v\f\r"), Views{});
    EXPECT_EQ(split_whitespace("a"), (Views{"a"}));
    EXPECT_EQ(split_whitespace("  a \t b\r"), (Views{"a", "b"}));
    EXPECT_EQ(split_whitespace("a\vb\fc\nd"), (Views{"a", "b", "c", "d"}));
    EXPECT_EQ(split_whitespace("1.5e3\t-2  +3\r\n"), (Views{"1.5e3", "-2", "+3"}));
    EXPECT_EQ(split_whitespace("a,b c"), (Views{"a,b", "c"}));
    EXPECT_EQ(split_whitespace(bytes("a\0b c")), (Views{bytes("a\0b"), "c"}));  // NUL is not a blank
}

TEST(Text, ParseDoubleAccepts) {
    double v = 0;
    ASSERT_TRUE(parse_double("1.5", v));
    EXPECT_EQ(v, 1.5);
    ASSERT_TRUE(parse_double("+1.5E+01", v));  // SCPI <NR3>
    EXPECT_EQ(v, 15.0);
    ASSERT_TRUE(parse_double("-0", v));
    EXPECT_TRUE(v == 0 && std::signbit(v));
    ASSERT_TRUE(parse_double(".25", v));
    EXPECT_EQ(v, 0.25);
    ASSERT_TRUE(parse_double("7", v));
    EXPECT_EQ(v, 7.0);
    ASSERT_TRUE(parse_double("1e308", v));
    EXPECT_EQ(v, 1e308);
    // Shortest round-trip text parses back exactly (from_chars is correctly rounded).
    ASSERT_TRUE(parse_double("0.1", v));
    EXPECT_EQ(v, 0.1);
    ASSERT_TRUE(parse_double("2.2250738585072014e-308", v));
    EXPECT_EQ(v, std::numeric_limits<double>::min());
}

TEST(Text, ParseDoubleRejectsAndLeavesOutputUnchanged) {
    const char* bad[] = {"",     "+",   "-",    " 1",  "1 ",   "1\r",  "\t1",  "1,5",   "1.5x", "++1",
                         "inf",  "-inf", "nan", "NaN", "1e999", "-1e999", "0x10", "abc", "1e", ".", "+-5"};
    for (const char* s : bad) {
        double v = 42.0;
        EXPECT_FALSE(parse_double(s, v)) << "'" << s << "'";
        EXPECT_EQ(v, 42.0) << "'" << s << "' wrote the output";
    }
    double v = 42.0;
    EXPECT_FALSE(parse_double(bytes("1\0"), v));  // an embedded NUL is not the end of the token
    EXPECT_EQ(v, 42.0);
}

}  // namespace
}  // namespace brdfkit

namespace brdfkit {
namespace {

TEST(Text, HexPadsToMinimumDigits) {
    EXPECT_EQ(hex(0x82, 2), "0x82");
    EXPECT_EQ(hex(5, 2), "0x05");
    EXPECT_EQ(hex(0x10000), "0x10000");
    EXPECT_EQ(hex(0), "0x0");
    EXPECT_EQ(hex(0xffffffffffffffffull, 2), "0xffffffffffffffff");
}

}  // namespace
}  // namespace brdfkit
