// brdfkit batch fit MANIFEST [--task-index K --task-count N] [--seed S] [--threads T]
//   [--bands rgb|xyz|input] [--holdout F] [--loss cauchy|huber|none] [--json]
// Fits many materials as one resumable job, or as one task of a job array (Slurm and the like;
// scripts/slurm/fit_array.sbatch). The manifest holds one entry per line:
//
//   # comment                      (from a '#' that starts a field to the end of the line)
//   INPUT  PRESET  OUTPUT.bkt  [bands=rgb|xyz|input]
//                                  (whitespace-separated; "double quotes" around a path with spaces;
//                                  bands= overrides --bands for this entry, e.g. a one-band file)
//
// INPUT is anything `brdfkit fit` takes (sample set, Cornell .brdf, ALTA, ASTM, session folder),
// PRESET fast|balanced|accurate, OUTPUT the table to write; relative paths are relative to the
// manifest's folder, so a manifest and its data move together. Entry i (0-based, in file order) is
// run by task i mod N; task K runs entries K, K+N, K+2N, ...
//
// Resumable: an entry is done iff its OUTPUT is a valid table (read_brdf_table: magic, sizes,
// checksum) fitted from the same input file name with the same preset and bands (the header's
// provenance; the seed is not recorded there, so a changed --seed does not refit). Tables are written
// atomically (fit_job.h: temporary file, fsync, rename), so a run killed anywhere leaves every
// output either complete or absent: a rerun skips the complete ones without touching them and
// fits the rest. A failing entry is reported and the others still run; the exit code is then 1.
// Ends with a summary table on stdout (entry, line, status done/skipped/failed, wall time,
// held-out log-RMSE, output), or JSON with --json.
#include "cli_util.h"
#include "fit_job.h"

#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <initializer_list>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit::cli {
namespace {

// A manifest is a text file a person writes: far below this. The cap bounds what a wrong file
// (a table or an image passed by mistake) can make us read and allocate.
constexpr uint64_t kMaxManifestBytes = uint64_t(16) << 20;  // 16 MiB
constexpr size_t kMaxManifestEntries = 100000;

struct ManifestEntry {
    int index = 0;  // 0-based position among the entries (what --task-index selects on)
    int line = 0;   // 1-based line in the manifest
    std::string input_text, preset, output_text;  // as written
    std::string bands;                            // bands=B on the line; empty: --bands
    std::filesystem::path input, output;          // resolved against the manifest's folder
};

// Splits one manifest line into fields: whitespace separates, "..." quotes a field (no escapes:
// a path holding '"' cannot be written, which no sane material library needs), a '#' that starts
// a field comments out the rest of the line. Returns an error text, or nullopt with `fields` set.
std::optional<std::string> split_manifest_line(std::string_view line, std::vector<std::string>& fields) {
    fields.clear();
    size_t i = 0;
    while (i < line.size()) {
        const char c = line[i];
        if (c == ' ' || c == '\t' || c == '\r') {
            ++i;
        } else if (c == '#') {
            break;
        } else if (c == '"') {
            const size_t close = line.find('"', i + 1);
            if (close == std::string_view::npos) return "unterminated '\"'";
            if (close + 1 < line.size() && line[close + 1] != ' ' && line[close + 1] != '\t' && line[close + 1] != '\r')
                return "text right after a closing '\"'";
            fields.emplace_back(line.substr(i + 1, close - i - 1));
            if (fields.back().empty()) return "an empty \"\" field";
            i = close + 1;
        } else {
            size_t end = i;
            while (end < line.size() && line[end] != ' ' && line[end] != '\t' && line[end] != '\r') ++end;
            fields.emplace_back(line.substr(i, end - i));
            i = end;
        }
    }
    return std::nullopt;
}

std::filesystem::path absolute_normal(const std::filesystem::path& p) {
    std::error_code ec;
    std::filesystem::path a = std::filesystem::absolute(p, ec);
    return (ec ? p : a).lexically_normal();
}

// Reads and checks the whole manifest before anything runs: a broken line should be fixed
// before a cluster spends hours on the rest. Errors name the manifest and the line.
Result<std::vector<ManifestEntry>> read_fit_manifest(const std::filesystem::path& manifest) {
    auto text = read_file_bytes(manifest, kMaxManifestBytes);
    if (!text) return text.error();
    const std::string name = manifest.string();
    if (text->find('\0') != std::string::npos)
        return unexpected(ErrorCode::Malformed, name + ": a NUL byte: this is not a text manifest");
    const std::filesystem::path base = manifest.parent_path();
    std::vector<ManifestEntry> entries;
    std::map<std::filesystem::path, int> output_lines;  // resolved output → its line
    std::vector<std::string> fields;
    size_t pos = 0;
    for (int line_no = 1; pos < text->size(); ++line_no) {
        size_t end = text->find('\n', pos);
        if (end == std::string::npos) end = text->size();
        const std::string_view line(text->data() + pos, end - pos);
        pos = end + 1;
        const std::string where = name + ":" + std::to_string(line_no) + ": ";
        if (auto bad = split_manifest_line(line, fields)) return unexpected(ErrorCode::Malformed, where + *bad);
        if (fields.empty()) continue;
        if (fields.size() < 3)
            return unexpected(ErrorCode::Malformed, where + "expected 'INPUT PRESET OUTPUT.bkt [bands=B]', found " +
                                                        std::to_string(fields.size()) + " field(s)");
        ManifestEntry e;
        for (size_t k = 3; k < fields.size(); ++k) {
            const std::string& f = fields[k];
            if (f.starts_with("bands=") && (f == "bands=rgb" || f == "bands=xyz" || f == "bands=input")) {
                e.bands = f.substr(6);
                continue;
            }
            return unexpected(ErrorCode::Malformed, where + "unknown field '" + f +
                                                        "' after the output (optional: bands=rgb|xyz|input)");
        }
        e.index = int(entries.size());
        e.line = line_no;
        e.input_text = fields[0];
        e.preset = fields[1];
        e.output_text = fields[2];
        if (e.preset != "fast" && e.preset != "balanced" && e.preset != "accurate")
            return unexpected(ErrorCode::Malformed,
                              where + "unknown preset '" + e.preset + "' (fast, balanced or accurate)");
        // A table is always .bkt; insisting on it catches swapped columns before a fit would
        // overwrite an input with a table.
        if (lower_extension(e.output_text) != "bkt")
            return unexpected(ErrorCode::Malformed, where + "output '" + e.output_text +
                                                        "' does not end in .bkt (the fields are INPUT PRESET OUTPUT)");
        const std::filesystem::path in(e.input_text), out(e.output_text);
        e.input = in.is_absolute() ? in : base / in;
        e.output = out.is_absolute() ? out : base / out;
        const std::filesystem::path key = absolute_normal(e.output);
        if (key == absolute_normal(e.input)) return unexpected(ErrorCode::Malformed, where + "output and input are the same file");
        // Two entries writing one table would race in a job array and make "done" ambiguous.
        if (auto [it, fresh] = output_lines.emplace(key, line_no); !fresh)
            return unexpected(ErrorCode::Malformed, where + "output '" + e.output_text + "' is also the output of line " +
                                                        std::to_string(it->second));
        if (entries.size() >= kMaxManifestEntries)
            return unexpected(ErrorCode::LimitExceeded,
                              where + "more than " + std::to_string(kMaxManifestEntries) + " entries; split the manifest");
        entries.push_back(std::move(e));
    }
    if (entries.empty())
        return unexpected(ErrorCode::Malformed, name + ": no entries (each line: INPUT PRESET OUTPUT.bkt)");
    return entries;
}

enum class EntryStatus { Done, Skipped, Failed };

const char* status_name(EntryStatus s) {
    switch (s) {
        case EntryStatus::Done: return "done";
        case EntryStatus::Skipped: return "skipped";
        case EntryStatus::Failed: return "failed";
    }
    return "?";
}

struct EntryOutcome {
    EntryStatus status = EntryStatus::Failed;
    double seconds = 0;             // wall time of this run's fit (0 when skipped)
    double heldout_log_rmse = NAN;  // from the fit, or from the existing table's header
    std::string message;            // why it failed, or what was noticed
};

double json_number(const nlohmann::json& j, std::initializer_list<const char*> keys) {
    const nlohmann::json* p = &j;
    for (const char* k : keys) {
        if (!p->is_object() || !p->contains(k)) return NAN;
        p = &(*p)[k];
    }
    return p->is_number() ? p->get<double>() : NAN;
}

// What the output of `e` says about the entry: nullopt if it must be fitted (absent, or not a
// valid table), an outcome (skipped, or failed because it holds another fit) otherwise.
std::optional<EntryOutcome> existing_output(const ManifestEntry& e, const std::string& bands, std::string& note) {
    std::error_code ec;
    if (!std::filesystem::exists(e.output, ec)) return std::nullopt;
    auto table = read_brdf_table(e.output);
    if (!table) {
        // Atomic writes never leave this behind; another tool or a disk fault can. It is not a
        // result anyone can use, so fitting over it loses nothing.
        note = "existing output is not a valid table (" + table.error().message + "); fitted again";
        return std::nullopt;
    }
    const nlohmann::json& meta = table->metadata();
    const std::string fitted_input = meta.value("input_file", std::string());
    // fit_job.h records "brdfkit fit --preset P --bands B" whichever command fitted the table.
    const std::string fitted_command = meta.value("command", std::string());
    const std::string want_command = "brdfkit fit --preset " + e.preset + " --bands " + bands;
    auto resolved = resolve_fit_input(e.input);
    const std::string want_input = (resolved ? *resolved : e.input).filename().string();
    if (fitted_input != want_input || fitted_command != want_command) {
        // Never overwrite a table this entry did not make: it may be someone's result.
        EntryOutcome o;
        o.message = e.output.string() + " holds a fit of '" + fitted_input + "' by '" + fitted_command +
                    "', not of '" + want_input + "' by '" + want_command + "'; remove it or correct line " +
                    std::to_string(e.line);
        return o;
    }
    EntryOutcome o;
    o.status = EntryStatus::Skipped;
    o.heldout_log_rmse = json_number(meta, {"fit_report", "heldout_log_rmse", "all"});
    return o;
}

// A run killed between write_file_atomic's create and rename leaves OUTPUT.tmp.<pid>. The entry
// is ours (outputs are unique in the manifest and each entry belongs to one task), so such
// leftovers of other processes are removed before it is fitted again.
void remove_stale_temporaries(const std::filesystem::path& output) {
    const std::filesystem::path dir = output.parent_path().empty() ? std::filesystem::path(".") : output.parent_path();
    const std::string prefix = output.filename().string() + ".tmp.";
    const std::string mine = prefix + std::to_string(::getpid());
    std::error_code ec;
    std::vector<std::filesystem::path> stale;
    for (const auto& f : std::filesystem::directory_iterator(dir, ec)) {
        const std::string n = f.path().filename().string();
        if (n.size() > prefix.size() && n.starts_with(prefix) && n != mine &&
            n.find_first_not_of("0123456789", prefix.size()) == std::string::npos)
            stale.push_back(f.path());
    }
    for (const auto& p : stale) {
        std::filesystem::remove(p, ec);
        std::fprintf(stderr, "brdfkit: removed %s (left by an interrupted run)\n", p.string().c_str());
    }
}

EntryOutcome run_entry(const ManifestEntry& e, const FitJobSettings& base) {
    FitJobSettings s = base;
    s.preset = e.preset;
    if (!e.bands.empty()) s.bands = e.bands;
    std::string note;
    if (auto existing = existing_output(e, s.bands, note)) return *existing;
    const auto t0 = std::chrono::steady_clock::now();
    EntryOutcome o;
    o.message = note;
    try {
        std::error_code ec;
        if (!e.output.parent_path().empty()) std::filesystem::create_directories(e.output.parent_path(), ec);
        if (ec) {
            o.message = e.output.parent_path().string() + ": cannot create the folder: " + ec.message();
            return o;
        }
        remove_stale_temporaries(e.output);
        auto job = prepare_fit(e.input, s);
        if (!job) {
            o.message = job.error().message;
            return o;
        }
        auto result = run_fit_job(*job, e.output, {});
        o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!result) {
            o.message = result.error().message;
            return o;
        }
        o.status = EntryStatus::Done;
        o.heldout_log_rmse = result->report.heldout_log_rmse_all;
    } catch (const std::exception& ex) {
        // A third-party throw fails this entry only; the batch goes on.
        o.status = EntryStatus::Failed;
        o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        o.message = std::string("unexpected failure: ") + ex.what();
    }
    return o;
}

struct BatchFitCliOptions {
    std::string manifest;
    int task_index = 0, task_count = 1;
    std::string bands = "rgb", loss = "cauchy";
    double holdout = 0.1;
    uint64_t seed = 1;
    int threads = 2;
    bool json = false;
};

std::string format_error(double v) {
    if (!std::isfinite(v)) return "-";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4f", v);
    return buf;
}

int run_batch_fit(const BatchFitCliOptions& o) {
    if (o.task_index >= o.task_count)
        return usage_error("brdfkit batch fit", "--task-index " + std::to_string(o.task_index) +
                                                    " is not below --task-count " + std::to_string(o.task_count) +
                                                    " (tasks are 0 .. " + std::to_string(o.task_count - 1) + ")");
    auto entries = read_fit_manifest(o.manifest);
    if (!entries) return fail(entries.error());
    std::vector<const ManifestEntry*> mine;
    for (const ManifestEntry& e : *entries)
        if (e.index % o.task_count == o.task_index) mine.push_back(&e);

    const FitJobSettings base{"", o.bands, o.loss, o.holdout, o.seed, o.threads};
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<EntryOutcome> outcomes;
    std::fprintf(stderr, "batch fit %s: task %d of %d, %zu of %zu entries\n", o.manifest.c_str(), o.task_index,
                 o.task_count, mine.size(), entries->size());
    for (size_t k = 0; k < mine.size(); ++k) {
        const ManifestEntry& e = *mine[k];
        std::fprintf(stderr, "[%zu/%zu] entry %d (line %d): %s %s -> %s\n", k + 1, mine.size(), e.index, e.line,
                     e.input_text.c_str(), e.preset.c_str(), e.output_text.c_str());
        std::fflush(stderr);
        outcomes.push_back(run_entry(e, base));
        const EntryOutcome& r = outcomes.back();
        if (r.status == EntryStatus::Failed)
            std::fprintf(stderr, "brdfkit: error: line %d: %s\n", e.line, r.message.c_str());
        else if (!r.message.empty())
            std::fprintf(stderr, "brdfkit: warning: line %d: %s\n", e.line, r.message.c_str());
        std::fflush(stderr);
    }
    const double total_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    int counts[3] = {0, 0, 0};
    for (const EntryOutcome& r : outcomes) ++counts[int(r.status)];
    const int failed = counts[int(EntryStatus::Failed)];

    if (o.json) {
        nlohmann::json list = nlohmann::json::array();
        for (size_t k = 0; k < mine.size(); ++k) {
            const ManifestEntry& e = *mine[k];
            const EntryOutcome& r = outcomes[k];
            list.push_back({{"entry", e.index},
                            {"line", e.line},
                            {"input", e.input_text},
                            {"preset", e.preset},
                            {"output", e.output_text},
                            {"status", status_name(r.status)},
                            {"seconds", r.seconds},
                            {"heldout_log_rmse", std::isfinite(r.heldout_log_rmse) ? nlohmann::json(r.heldout_log_rmse)
                                                                                    : nlohmann::json(nullptr)},
                            {"message", r.message}});
        }
        const nlohmann::json j = {{"manifest", o.manifest},
                                  {"task_index", o.task_index},
                                  {"task_count", o.task_count},
                                  {"manifest_entries", entries->size()},
                                  {"entries", list},
                                  {"done", counts[int(EntryStatus::Done)]},
                                  {"skipped", counts[int(EntryStatus::Skipped)]},
                                  {"failed", failed},
                                  {"seconds", total_s}};
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("%5s %5s  %-7s %8s  %-16s %s\n", "entry", "line", "status", "time_s", "heldout_log_rmse", "output");
        for (size_t k = 0; k < mine.size(); ++k) {
            const ManifestEntry& e = *mine[k];
            const EntryOutcome& r = outcomes[k];
            char time_s[32] = "-";
            if (r.status != EntryStatus::Skipped) std::snprintf(time_s, sizeof time_s, "%.1f", r.seconds);
            std::printf("%5d %5d  %-7s %8s  %-16s %s\n", e.index, e.line, status_name(r.status), time_s,
                        format_error(r.heldout_log_rmse).c_str(), e.output_text.c_str());
        }
        std::printf("task %d of %d: %zu of %zu entries: %d done, %d skipped (done before), %d failed; %.1f s\n",
                    o.task_index, o.task_count, mine.size(), entries->size(), counts[int(EntryStatus::Done)],
                    counts[int(EntryStatus::Skipped)], failed, total_s);
    }
    return failed > 0 ? kExitRuntimeError : kExitOk;
}

}  // namespace

void add_batch_command(CLI::App& root, CommandList& commands) {
    CLI::App* batch = root.add_subcommand("batch", "Run many jobs from a manifest, resumably, optionally as one task of a job array");
    batch->require_subcommand(1);
    auto o = std::make_shared<BatchFitCliOptions>();
    CLI::App* app = batch->add_subcommand(
        "fit", "Fit every table of a manifest (lines: INPUT PRESET OUTPUT.bkt [bands=B]) not done yet; resumable");
    app->add_option("manifest", o->manifest, "Manifest: one 'INPUT PRESET OUTPUT.bkt [bands=B]' per line, '#' comments, "
                                             "paths relative to the manifest's folder")
        ->required();
    app->add_option("--task-index", o->task_index, "This task's index K in 0 .. N-1: runs entries K, K+N, K+2N, ... (default 0)")
        ->check(CLI::NonNegativeNumber);
    app->add_option("--task-count", o->task_count, "Number of tasks N sharing the manifest (default 1)")
        ->check(CLI::PositiveNumber);
    app->add_option("--bands", o->bands, "rgb (default), xyz, or input, for entries without bands=")
        ->check(CLI::IsMember({"rgb", "xyz", "input"}));
    app->add_option("--holdout", o->holdout, "Fraction of samples held out for validation (default 0.1)")
        ->check(CLI::Range(0.0, 0.9));
    app->add_option("--seed", o->seed, "Seed of the held-out split, the same for every entry (default 1)");
    app->add_option("--loss", o->loss, "Robust loss: cauchy (default), huber, none")
        ->check(CLI::IsMember({"cauchy", "huber", "none"}));
    app->add_option("--threads", o->threads, "Threads per fit (default 2)")->check(CLI::Range(1, 256));
    app->add_flag("--json", o->json, "Print the summary as JSON");
    commands.push_back({app, [o] { return run_batch_fit(*o); }});
}

}  // namespace brdfkit::cli
