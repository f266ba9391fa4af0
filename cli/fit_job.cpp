// fit_job.cpp — see fit_job.h.
#include "fit_job.h"

#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/fitting/fit_samples.h>

#include <algorithm>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

namespace brdfkit::cli {
namespace {
constexpr Logger kLog("fitting");
}  // namespace

Result<std::filesystem::path> resolve_fit_input(const std::filesystem::path& input) {
    std::error_code ec;
    if (!std::filesystem::is_directory(input, ec)) return input;
    std::vector<std::filesystem::path> found;
    for (const auto& e : std::filesystem::directory_iterator(input, ec)) {
        const std::string name = e.path().filename().string();
        if (e.is_regular_file() && name.size() > 12 && name.ends_with(".samples.csv")) found.push_back(e.path());
    }
    if (ec) return unexpected(ErrorCode::Io, input.string() + ": cannot list the folder: " + ec.message());
    if (found.empty())
        return unexpected(ErrorCode::NotFound, input.string() + ": no *.samples.csv in this session folder");
    if (found.size() > 1)
        return unexpected(ErrorCode::InvalidArgument, input.string() + ": " + std::to_string(found.size()) +
                                                          " *.samples.csv files; name the one to fit");
    return found.front();
}

Result<PreparedFit> prepare_fit(const std::filesystem::path& input, const FitJobSettings& s) {
    auto file = resolve_fit_input(input);
    if (!file) return file.error();
    auto set = read_measured(*file);
    if (!set) return set.error();
    auto options = fit_options_for_preset(s.preset);
    if (!options) return options.error();
    auto bands = parse_fit_bands(s.bands);
    if (!bands) return bands.error();
    auto loss = parse_robust_loss(s.loss);
    if (!loss) return loss.error();
    // rgb/xyz of a set that already has those bands is the identity; skip the reduction.
    const bool already_rgb = set->bands.size() == 3 && set->bands[0].name == "r";
    options->bands = (*bands == FitBands::Rgb && already_rgb) ? FitBands::Input : *bands;
    // A one-channel file (a luminance, one filter) has no colour to turn into r, g, b: the table
    // keeps its channel rather than the fit failing on the default --bands.
    if (*bands == FitBands::Rgb && set->bands.size() == 1) {
        options->bands = FitBands::Input;
        kLog.info(file->filename().string() + ": one band (" + set->bands[0].name +
                  "), not reducible to rgb: the table keeps it");
    }
    options->holdout_fraction = s.holdout;
    options->seed = s.seed;
    options->threads = s.threads;
    options->analytic.loss = *loss;
    options->table.loss = *loss;
    options->provenance = {{"input_file", file->filename().string()},
                           {"command", "brdfkit fit --preset " + s.preset + " --bands " + s.bands},
                           {"version", BRDFKIT_VERSION}};
    return PreparedFit{*file, std::move(*set), std::move(*options)};
}

ProgressCallback fit_progress_aggregate(ProgressCallback bar) {
    if (!bar) return {};
    auto mutex = std::make_shared<std::mutex>();
    auto done = std::make_shared<std::map<std::string, int64_t>>();
    return [bar, mutex, done](const Progress& p) {
        std::lock_guard<std::mutex> lock(*mutex);
        (*done)[std::string(p.stage)] = p.done;
        int64_t sum = 0;
        for (const auto& [k, v] : *done) sum += v;
        const int64_t total = p.total * int64_t(std::max<size_t>(3, done->size()));
        bar(Progress{"fitting", std::min(sum, total), total});
    };
}

Result<FitResult> run_fit_job(const PreparedFit& job, const std::filesystem::path& out, ProgressCallback progress) {
    FitOptions options = job.options;
    options.progress = fit_progress_aggregate(std::move(progress));
    auto result = fit_brdf(job.samples, options);
    if (!result) return Error{result.error().code, job.input_file.filename().string() + ": " + result.error().message};
    if (auto w = write_brdf_table(result->table, out); !w) return w.error();
    return result;
}

}  // namespace brdfkit::cli
