// fit_job.h — the `brdfkit fit` pipeline as functions, so that `brdfkit fit` and `brdfkit batch
// fit` run the same code: resolve the input (a sample set, any measured format data_formats
// reads, or a capture session folder), build the preset's options, fit (fitting/fit.h) and write
// the table atomically (write_brdf_table: temporary file, fsync, rename — an interrupted write
// leaves no table, never half of one).
#pragma once
#include <brdfkit/core/progress.h>
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/fitting/fit.h>

#include <cstdint>
#include <filesystem>
#include <string>

namespace brdfkit::cli {

// The settings `brdfkit fit` takes on its command line (its defaults). The preset, bands and loss
// are names as the CLI spells them: fit_options_for_preset, parse_fit_bands, parse_robust_loss.
struct FitJobSettings {
    std::string preset = "balanced";
    std::string bands = "rgb";
    std::string loss = "cauchy";
    double holdout = 0.1;  // held-out fraction, [0, 0.9]
    uint64_t seed = 1;     // held-out split and stage-1 validation split
    int threads = 2;
};

// An input read and its fit options built, before the (long) fit runs.
struct PreparedFit {
    std::filesystem::path input_file;  // the file read (a session folder's one *.samples.csv)
    SampleSet samples;                 // as read, before any band reduction
    FitOptions options;                // with provenance {input_file, command, version}
};

// `input` itself, or the one *.samples.csv of a session folder. Errors: NotFound (no
// *.samples.csv), InvalidArgument (several), Io (folder not listable); all name the folder.
[[nodiscard]] Result<std::filesystem::path> resolve_fit_input(const std::filesystem::path& input);

// Reads `input` (resolve_fit_input, read_measured) and builds the options of `settings`.
// The table header's provenance "command" is "brdfkit fit --preset P --bands B" whichever
// command runs the fit, so `fit` and `batch fit` write the same table for the same settings.
// Errors: those of resolve_fit_input and read_measured (naming the file), InvalidArgument for an
// unknown preset, band set or loss name.
[[nodiscard]] Result<PreparedFit> prepare_fit(const std::filesystem::path& input, const FitJobSettings& settings);

// Fits `job` and writes the table to `out` atomically. `progress` (may be empty) sees one
// aggregate "fitting" stage over all bands (fit_progress_aggregate). Errors: fit_brdf's, the
// message prefixed with the input's file name; write_brdf_table's (Io naming `out`).
[[nodiscard]] Result<FitResult> run_fit_job(const PreparedFit& job, const std::filesystem::path& out,
                                            ProgressCallback progress);

// Turns fit_brdf's per-band progress (one stage per band, each with its own iteration budget)
// into one "fitting" stage: the sum of the bands' iterations over the sum of their budgets
// (at least three bands assumed, so the bar does not jump back when the second band starts).
// Thread-safe: bands are fitted in parallel.
ProgressCallback fit_progress_aggregate(ProgressCallback bar);

}  // namespace brdfkit::cli
