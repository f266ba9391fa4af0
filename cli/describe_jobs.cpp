// describe_jobs.cpp — `brdfkit info` on the files that drive or record whole jobs: a batch fit
// manifest (docs/formats.md#batch-fit-manifests), a geometry list or eval's output
// (docs/formats.md#geometry-lists) and a report folder (docs/formats.md#report-folders).
#include "describe_kinds.h"
#include "file_kind.h"

#include <brdfkit/core/text.h>
#include <brdfkit/data_formats/file_io.h>

#include <algorithm>
#include <map>
#include <vector>

namespace brdfkit::cli {
namespace {

// The caps of `batch fit`'s own reader (cmd_batch.cpp): a manifest is a small text file.
constexpr uint64_t kMaxManifestBytes = uint64_t(16) << 20;
// A geometry list is as large as a user makes it; eval reads it whole too.
constexpr uint64_t kMaxGeometryListBytes = uint64_t(256) << 20;
// info lists this many manifest entries; the counts cover all of them.
constexpr size_t kListedEntries = 20;
constexpr uint64_t kMaxReportJsonBytes = uint64_t(64) << 20;

// The lines of `text`, each without its '\n' (and '\r').
std::vector<std::string_view> text_lines(std::string_view text) {
    std::vector<std::string_view> lines;
    for (size_t pos = 0; pos < text.size();) {
        size_t end = text.find('\n', pos);
        if (end == std::string_view::npos) end = text.size();
        lines.push_back(trim_right(text.substr(pos, end - pos), "\r"));
        pos = end + 1;
    }
    return lines;
}

// One manifest entry as info shows it, checked as `batch fit` checks it (fields after the
// output: bands=B only); `where` is "FILE:LINE: " for the errors.
Result<nlohmann::json> manifest_entry(const std::vector<std::string>& fields, int line, const std::filesystem::path& folder,
                                      const std::string& where) {
    if (!is_manifest_entry(fields))
        return unexpected(ErrorCode::Malformed, where + "expected 'INPUT PRESET OUTPUT.bkt [bands=B]' with PRESET "
                                                        "fast, balanced or accurate");
    nlohmann::json e = {{"line", line}, {"input", fields[0]}, {"preset", fields[1]}, {"output", fields[2]}};
    for (size_t k = 3; k < fields.size(); ++k) {
        if (fields[k] != "bands=rgb" && fields[k] != "bands=xyz" && fields[k] != "bands=input")
            return unexpected(ErrorCode::Malformed, where + "unknown field '" + fields[k] + "' (optional: bands=rgb|xyz|input)");
        e["bands"] = fields[k].substr(6);
    }
    std::error_code ec;
    e["output_exists"] = std::filesystem::exists(folder / fields[2], ec);
    return e;
}

struct CsvTable {
    std::vector<std::string> columns;
    std::vector<std::vector<double>> rows;
};

Result<CsvTable> read_number_csv(const std::filesystem::path& file) {
    auto text = read_file_bytes(file, kMaxGeometryListBytes);
    if (!text) return text.error();
    const std::vector<std::string_view> lines = text_lines(*text);
    CsvTable table;
    for (std::string_view c : split_trimmed(lines.empty() ? std::string_view() : lines[0], ','))
        table.columns.emplace_back(c);
    for (size_t k = 1; k < lines.size(); ++k) {
        if (trim(lines[k]).empty()) continue;
        const std::vector<std::string_view> fields = split_trimmed(lines[k], ',');
        const std::string where = file.string() + ":" + std::to_string(k + 1) + ": ";
        if (fields.size() != table.columns.size())
            return unexpected(ErrorCode::Malformed, where + std::to_string(fields.size()) + " fields, the header has " +
                                                        std::to_string(table.columns.size()));
        std::vector<double> row(fields.size());
        for (size_t c = 0; c < fields.size(); ++c)
            if (!parse_double(fields[c], row[c]))
                return unexpected(ErrorCode::Malformed, where + "column " + table.columns[c] + ": not a number");
        table.rows.push_back(std::move(row));
    }
    return table;
}

// [min, max] of every column.
nlohmann::json column_ranges(const CsvTable& table) {
    nlohmann::json ranges = nlohmann::json::object();
    for (size_t c = 0; c < table.columns.size(); ++c) {
        double lo = 1e300, hi = -1e300;
        for (const std::vector<double>& row : table.rows) lo = std::min(lo, row[c]), hi = std::max(hi, row[c]);
        ranges[table.columns[c]] = {round_to(lo, 5), round_to(hi, 5)};
    }
    return ranges;
}

// The names in a folder, sorted, sub-folders with a trailing '/'.
std::vector<std::string> folder_files(const std::filesystem::path& folder) {
    std::vector<std::string> names;
    std::error_code ec;
    for (const auto& entry : std::filesystem::directory_iterator(folder, ec))
        names.push_back(entry.path().filename().string() + (entry.is_directory(ec) ? "/" : ""));
    std::sort(names.begin(), names.end());
    return names;
}

// The report JSON's top-level numbers, strings and flags (nested sections are left to the file).
Result<nlohmann::json> report_numbers(const std::filesystem::path& file) {
    auto text = read_file_bytes(file, kMaxReportJsonBytes);
    if (!text) return text.error();
    const nlohmann::json j = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object()) return unexpected(ErrorCode::Malformed, file.string() + ": not a JSON object");
    nlohmann::json numbers = nlohmann::json::object();
    for (auto it = j.begin(); it != j.end(); ++it)
        if (it->is_primitive() && !it->is_null())
            numbers[it.key()] = it->is_number_float() ? nlohmann::json(round_to(it->get<double>(), 5)) : *it;
    return numbers;
}

}  // namespace

Result<nlohmann::json> describe_fit_manifest(const std::filesystem::path& file) {
    auto text = read_file_bytes(file, kMaxManifestBytes);
    if (!text) return text.error();
    const std::vector<std::string_view> lines = text_lines(*text);
    nlohmann::json entries = nlohmann::json::array();
    std::map<std::string, int> presets;
    int count = 0, outputs_present = 0;
    std::vector<std::string> fields;
    for (size_t k = 0; k < lines.size(); ++k) {
        const std::string where = file.string() + ":" + std::to_string(k + 1) + ": ";
        if (!split_manifest_fields(lines[k], fields)) return unexpected(ErrorCode::Malformed, where + "unterminated '\"'");
        if (fields.empty()) continue;
        auto entry = manifest_entry(fields, int(k + 1), file.parent_path(), where);
        if (!entry) return entry.error();
        ++count;
        ++presets[fields[1]];
        outputs_present += (*entry)["output_exists"].get<bool>() ? 1 : 0;
        if (entries.size() < kListedEntries) entries.push_back(*entry);
    }
    nlohmann::json j;
    j["file"] = file.string();
    j["kind"] = "batch fit manifest (INPUT PRESET OUTPUT.bkt [bands=B] per line)";
    j["entries"] = count;
    j["presets"] = presets;
    j["outputs_present"] = outputs_present;
    j["entry_list"] = entries;
    if (size_t(count) > kListedEntries) j["entries_not_listed"] = size_t(count) - kListedEntries;
    j["note"] = "an existing output counts as done only if batch fit finds it fitted from the same input and preset";
    return j;
}

Result<nlohmann::json> describe_geometry_list(const std::filesystem::path& file) {
    auto table = read_number_csv(file);
    if (!table) return table.error();
    const auto phi = std::find(table->columns.begin(), table->columns.end(), "phi");
    const bool evaluated = phi != table->columns.end();
    nlohmann::json j;
    j["file"] = file.string();
    j["kind"] = evaluated ? "evaluated geometry list (eval --out): angles in degrees, f in 1/sr"
                          : "geometry list (eval --geometries): angles in degrees";
    j["rows"] = table->rows.size();
    j["columns"] = table->columns;
    if (evaluated) j["bands"] = std::vector<std::string>(phi + 1, table->columns.end());
    if (!table->rows.empty()) j["ranges"] = column_ranges(*table);
    return j;
}

Result<nlohmann::json> describe_report_folder(const std::filesystem::path& folder) {
    const std::vector<std::string> files = folder_files(folder);
    nlohmann::json j;
    j["file"] = folder.string();
    j["kind"] = "brdfkit report folder (index.html; docs/report.md)";
    j["files"] = files;
    // The numbers file: report.json (the demo's) or the command's <command>_report.json.
    for (const std::string& name : files) {
        if (name != "report.json" && !name.ends_with("_report.json")) continue;
        auto numbers = report_numbers(folder / name);
        if (!numbers) return numbers.error();
        j["numbers_file"] = name;
        j["numbers"] = *numbers;
        break;
    }
    return j;
}

}  // namespace brdfkit::cli
