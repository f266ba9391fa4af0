// readme_check.h — reads the examples of README.md ("Examples, and what they print") and
// compares what a command prints with what the README says it prints, for
// readme_examples_test.cpp.
//
// The README's notation (README.md says it in one sentence):
//   - a ```sh block holds examples: a `$ COMMAND` line, then the lines it prints on stdout;
//     a command ending in a here-document (`<<'EOF'`) takes the lines up to `EOF` as its input;
//   - a line `...` (alone, indentation allowed) stands for any number of lines left out;
//   - `…` or `...` inside a line stands for any text;
//   - `/path/to/` stands for a folder path (the test's temporary folder);
//   - `~` before a number marks a value that depends on the machine or the clock (timings,
//     thread counts, memory): not compared;
//   - every other number must agree within the block's tolerance, |readme − printed| ≤
//     max(rel · |readme|, abs); the rest of the line must be equal (runs of spaces inside a
//     line match any run of spaces, so table columns may shift).
// A number is a run like 12, -0.5, 2.41e+07 that is not glued to letters or digits: 16x48x8,
// dE00, GONIO-0001 and hashes compare as text, exactly (19.59x counts as the number 19.59).
// An HTML comment before a block sets how it is checked, items separated by ';':
//   <!-- readme-check: tolerance 5% 0.001 -->          relative, and optionally absolute
//   <!-- readme-check: needs mpirun -->                checked only where mpirun is installed
//   <!-- readme-check: not checked (REASON) -->        never run; the reason is required
// Without one a block is checked with a relative 5 % (kDefaultTolerance).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit::test::readme {

struct Tolerance {
    double rel = 0.05;
    double abs = 0;
};
inline constexpr Tolerance kDefaultTolerance{};

inline constexpr std::string_view kExamplesHeading = "## Examples, and what they print";

struct Example {
    int line = 0;         // of the `$` line in README.md, 1-based
    std::string command;  // without "$ ", here-document lines included
    std::vector<std::string> expected;
};

struct Block {
    int line = 0;  // of the opening ```sh
    std::vector<Example> examples;
    Tolerance tolerance = kDefaultTolerance;
    bool checked = true;
    std::string not_checked_reason;
    bool needs_mpirun = false;
};

namespace detail {

inline std::string trim(std::string_view s) {
    const size_t a = s.find_first_not_of(" \t\r");
    if (a == std::string_view::npos) return {};
    const size_t b = s.find_last_not_of(" \t\r");
    return std::string(s.substr(a, b - a + 1));
}

inline std::string trim_right(std::string s) {
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.pop_back();
    return s;
}

inline std::vector<std::string> lines_of(std::string_view text) {
    std::vector<std::string> lines;
    std::string line;
    std::istringstream in{std::string(text)};
    while (std::getline(in, line)) lines.push_back(trim_right(line));
    return lines;
}

// Applies one directive item to `block`; false for an item the notation does not know.
inline bool apply_directive(const std::string& item, Block& block) {
    if (item.rfind("not checked", 0) == 0) {
        block.checked = false;
        block.not_checked_reason = trim(item.substr(11));
        return !block.not_checked_reason.empty();
    }
    if (item == "needs mpirun") {
        block.needs_mpirun = true;
        return true;
    }
    if (item.rfind("tolerance ", 0) == 0) {
        std::istringstream in(item.substr(10));
        std::string rel;
        in >> rel;
        if (rel.empty() || rel.back() != '%') return false;
        block.tolerance.rel = std::atof(rel.c_str()) / 100;
        if (!(in >> block.tolerance.abs)) block.tolerance.abs = 0;
        return true;
    }
    return false;
}

// The here-document delimiter a command line ends with (<<'EOF', <<"EOF", <<EOF), or "".
inline std::string heredoc_delimiter(const std::string& command) {
    static const std::regex heredoc(R"(<<-?\s*['"]?([A-Za-z_]+)['"]?\s*$)");
    std::smatch m;
    return std::regex_search(command, m, heredoc) ? m[1].str() : std::string();
}

inline bool is_word_char(char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

// The length of the number starting at `s[i]` (sign, digits, fraction, exponent), 0 if none.
inline size_t number_length(std::string_view s, size_t i) {
    size_t j = i;
    if (j < s.size() && (s[j] == '-' || s[j] == '+')) ++j;
    const size_t digits_from = j;
    while (j < s.size() && std::isdigit(static_cast<unsigned char>(s[j]))) ++j;
    if (j < s.size() && s[j] == '.' && j + 1 < s.size() && std::isdigit(static_cast<unsigned char>(s[j + 1]))) {
        ++j;
        while (j < s.size() && std::isdigit(static_cast<unsigned char>(s[j]))) ++j;
    }
    if (j == digits_from) return 0;
    if (j + 1 < s.size() && (s[j] == 'e' || s[j] == 'E')) {
        size_t k = j + 1;
        if (k < s.size() && (s[k] == '-' || s[k] == '+')) ++k;
        if (k < s.size() && std::isdigit(static_cast<unsigned char>(s[k]))) {
            while (k < s.size() && std::isdigit(static_cast<unsigned char>(s[k]))) ++k;
            j = k;
        }
    }
    return j - i;
}

// A number at `i` that stands alone: not glued to a word or a dotted version before it, not
// the tail of a name like GONIO-0001 or SIM-4, without leading zeros (0001 is a name), and
// followed by neither a word character (a lone multiplier 'x' excepted) nor ".digit".
inline size_t standalone_number(std::string_view s, size_t i) {
    if (i > 0 && (is_word_char(s[i - 1]) || s[i - 1] == '.')) return 0;
    if (i > 1 && s[i - 1] == '-' && is_word_char(s[i - 2])) return 0;
    const size_t n = number_length(s, i);
    if (n == 0) return 0;
    const size_t digits = (s[i] == '-' || s[i] == '+') ? i + 1 : i;
    if (s[digits] == '0' && digits + 1 < i + n && std::isdigit(static_cast<unsigned char>(s[digits + 1]))) return 0;
    const size_t end = i + n;
    if (end < s.size()) {
        const char next = s[end];
        const bool lone_x = next == 'x' && (end + 1 == s.size() || !is_word_char(s[end + 1]));
        if (is_word_char(next) && !lone_x) return 0;
        if (next == '.' && end + 1 < s.size() && std::isdigit(static_cast<unsigned char>(s[end + 1]))) return 0;
    }
    return n;
}

inline constexpr const char* kNumberPattern = R"([-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)";

inline void append_literal(std::string& pattern, char c) {
    if (std::string_view(R"(\^$.|?*+()[]{})").find(c) != std::string_view::npos) pattern += '\\';
    pattern += c;
}

// An expected line as a regular expression whose groups are the numbers to compare, and those
// numbers' README values.
struct LinePattern {
    std::string pattern;
    std::vector<double> numbers;
};

inline LinePattern line_pattern(std::string_view e) {
    LinePattern p;
    size_t i = 0;
    while (i < e.size() && e[i] == ' ') p.pattern += e[i++];  // indentation is exact
    while (i < e.size()) {
        if (e.substr(i, 3) == "\xe2\x80\xa6" || e.substr(i, 3) == "...") {
            p.pattern += ".*?";
            i += 3;
        } else if (e.substr(i, 9) == "/path/to/") {
            p.pattern += R"(/\S*/)";
            i += 9;
        } else if (e[i] == ' ') {
            while (i < e.size() && e[i] == ' ') ++i;
            p.pattern += " +";
        } else if (e[i] == '~' && standalone_number(e, i + 1) > 0) {
            p.pattern += std::string("(?:") + kNumberPattern + ")";
            i += 1 + standalone_number(e, i + 1);
        } else if (const size_t n = standalone_number(e, i); n > 0) {
            p.pattern += std::string("(") + kNumberPattern + ")";
            p.numbers.push_back(std::strtod(std::string(e.substr(i, n)).c_str(), nullptr));
            i += n;
        } else if (is_word_char(e[i])) {
            while (i < e.size() && (is_word_char(e[i]) || e[i] == '.') && e.substr(i, 3) != "...")
                append_literal(p.pattern, e[i++]);
        } else {
            append_literal(p.pattern, e[i++]);
        }
    }
    return p;
}

}  // namespace detail

// Whether `actual` (one printed line) is what the README line `expected` says; `why` gets the
// reason when not.
inline bool line_matches(const std::string& expected, const std::string& actual, Tolerance tolerance,
                         std::string* why = nullptr) {
    const detail::LinePattern p = detail::line_pattern(detail::trim_right(expected));
    std::smatch m;
    const std::string printed = detail::trim_right(actual);
    if (!std::regex_match(printed, m, std::regex(p.pattern))) {
        if (why) *why = "text differs";
        return false;
    }
    for (size_t k = 0; k < p.numbers.size(); ++k) {
        const double readme = p.numbers[k], value = std::strtod(m[k + 1].str().c_str(), nullptr);
        const double allowed = std::max(tolerance.rel * std::abs(readme), tolerance.abs);
        if (!(std::abs(value - readme) <= allowed)) {
            if (why) *why = m[k + 1].str() + " is not " + std::to_string(readme) + " within " + std::to_string(allowed);
            return false;
        }
    }
    return true;
}

// Whether the printed lines are the README's, `...` lines standing for any lines.
inline bool lines_match(const std::vector<std::string>& expected, const std::vector<std::string>& actual,
                        Tolerance tolerance) {
    // memo[i][j]: 0 unknown, 1 matches, 2 does not (expected from i against actual from j).
    std::vector<std::vector<char>> memo(expected.size() + 1, std::vector<char>(actual.size() + 1, 0));
    std::function<bool(size_t, size_t)> match = [&](size_t i, size_t j) -> bool {
        if (i == expected.size()) return j == actual.size();
        char& known = memo[i][j];
        if (known) return known == 1;
        bool ok;
        if (detail::trim(expected[i]) == "...")
            ok = match(i + 1, j) || (j < actual.size() && match(i, j + 1));
        else
            ok = j < actual.size() && line_matches(expected[i], actual[j], tolerance) && match(i + 1, j + 1);
        known = ok ? 1 : 2;
        return ok;
    };
    return match(0, 0);
}

inline std::vector<std::string> printed_lines(std::string_view text) { return detail::lines_of(text); }

// The blocks under kExamplesHeading. Errors (a directive it does not know, output before the
// first `$` line, an unclosed block or here-document) go to `error`, naming the README line.
inline std::vector<Block> parse_examples(std::string_view readme, std::string& error) {
    const std::vector<std::string> lines = detail::lines_of(readme);
    static const std::regex directive(R"(^<!--\s*readme-check:\s*(.*?)\s*-->$)");
    std::vector<Block> blocks;
    std::optional<Block> pending, open;
    bool in_section = false;
    for (size_t k = 0; k < lines.size(); ++k) {
        const std::string& line = lines[k];
        const std::string at = "README.md:" + std::to_string(k + 1) + ": ";
        if (line.rfind("## ", 0) == 0) {
            in_section = line == kExamplesHeading;
            continue;
        }
        if (!in_section) continue;
        std::smatch m;
        if (!open && std::regex_match(line, m, directive)) {
            pending = Block{};
            std::istringstream items(m[1].str());
            for (std::string item; std::getline(items, item, ';');)
                if (!detail::apply_directive(detail::trim(item), *pending)) {
                    error = at + "unknown readme-check item '" + detail::trim(item) + "'";
                    return {};
                }
        } else if (!open && line == "```sh") {
            open = pending.value_or(Block{});
            open->line = int(k + 1);
            pending.reset();
        } else if (open && line == "```") {
            if (open->examples.empty()) {
                error = "README.md:" + std::to_string(open->line) + ": a block without a `$ ` line";
                return {};
            }
            blocks.push_back(*open);
            open.reset();
        } else if (open && line.rfind("$ ", 0) == 0) {
            Example ex{int(k + 1), line.substr(2), {}};
            if (const std::string end = detail::heredoc_delimiter(ex.command); !end.empty()) {
                while (++k < lines.size() && lines[k] != end) ex.command += "\n" + lines[k];
                if (k == lines.size()) {
                    error = at + "here-document without its '" + end + "' line";
                    return {};
                }
                ex.command += "\n" + end;
            }
            open->examples.push_back(ex);
        } else if (open) {
            if (open->examples.empty()) {
                error = at + "output before the first `$ ` line of the block";
                return {};
            }
            open->examples.back().expected.push_back(line);
        }
    }
    if (open) error = "README.md:" + std::to_string(open->line) + ": block not closed";
    return blocks;
}

}  // namespace brdfkit::test::readme
