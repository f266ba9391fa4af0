// brdfkit fit INPUT --preset fast|balanced|accurate --out TABLE.bkt [--bands rgb|xyz|input]
//   [--holdout 0.1] [--seed N] [--report REPORT.json|DIR] [--loss cauchy|huber|none] [--json]
// INPUT: a sample set (*.samples.csv), any measured format data_formats reads (Cornell .brdf,
// ALTA, ASTM), or a capture session folder holding exactly one *.samples.csv. Fits the table
// (fitting/fit.h, through fit_job.h), writes it with the fit report in its header, prints the
// held-out numbers.
#include "cli_util.h"
#include "fit_job.h"
#include "report_sections.h"

#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/fitting/fit.h>

#include <cstdio>

namespace brdfkit::cli {
namespace {

struct FitCliOptions {
    std::string input, out, report;
    std::string preset = "balanced";
    std::string bands = "rgb";
    std::string loss = "cauchy";
    double holdout = 0.1;
    uint64_t seed = 1;
    int threads = 2;
    bool json = false;
};

// `brdfkit fit --report DIR`: the fit section of the lab report alone, on the samples as fitted
// (reduced to the table's bands, so measured and fitted compare like with like), beside
// fit_report.json; `--report R.json` writes that JSON alone.
Result<void> write_fit_report(const ReportTarget& target, const SampleSet& set, const FitOptions& options,
                              const FitResult& result) {
    HtmlReport report("brdfkit fit: " + result.report.preset + " fit of " + options.provenance.value("input_file", ""));
    if (!target.json_only) {
        SampleSet fitted = set;
        if (options.bands != FitBands::Input) {
            auto reduced = reduce_bands(set, options.bands == FitBands::Rgb ? BandReduction::Rgb : BandReduction::Xyz);
            if (!reduced) return reduced.error();
            fitted = std::move(*reduced);
        }
        report.set_subtitle(command_report_subtitle(options.provenance.value("command", "brdfkit fit")));
        write_fit_section(report, fitted, result, nullptr);
    }
    return write_report(target, report, "fit_report.json", result.report.to_json());
}

int run_fit(const FitCliOptions& o) {
    // The pipeline (input, options, fit, atomic write) is fit_job.h's, shared with `batch fit`.
    auto job = prepare_fit(o.input, FitJobSettings{o.preset, o.bands, o.loss, o.holdout, o.seed, o.threads});
    if (!job) return fail(job.error());
    // The report folder is made (and checked) before the fit, not after it.
    auto opened = open_report_target(o.report);
    if (!opened) return fail(opened.error());
    const std::optional<ReportTarget> report_target = std::move(*opened);

    auto result = run_fit_job(*job, o.out, progress_bar());
    if (!result) return fail(result.error());
    const FitReport& r = result->report;
    const nlohmann::json j = r.to_json();
    if (report_target)
        if (auto w = write_fit_report(*report_target, job->samples, job->options, *result); !w) return fail(w.error());
    if (o.json) {
        std::printf("%s\n", j.dump(2).c_str());
        return kExitOk;
    }
    for (const std::string& w : r.warnings) std::fprintf(stderr, "brdfkit: warning: %s\n", w.c_str());
    std::printf("fit %s: %s, %lld samples (%lld training, %lld held out), bands %zu\n", r.preset.c_str(), r.grid.c_str(),
                (long long)r.samples, (long long)r.training, (long long)r.held_out, r.bands.size());
    std::printf("held-out log-RMSE %.4f (prior alone %.4f, training %.4f)", r.heldout_log_rmse_all,
                r.prior_heldout_log_rmse_all, r.training_log_rmse_all);
    if (!r.noise_floor_log_rmse.empty()) std::printf(", noise floor %.4f", r.noise_floor_log_rmse_all);
    std::printf("\nheld-out log-RMSE above the noise floor (f > 3 eps) %.4f over %.0f %% of the values\n",
                r.heldout_log_rmse_above_floor, 100 * r.heldout_above_floor_fraction);
    std::printf("held-out dE00 median %.2f p95 %.2f; reciprocity error median %.2g p95 %.2g; max albedo %.3f (sigma %.0f deg)\n",
                r.heldout_delta_e00_median, r.heldout_delta_e00_p95, r.reciprocity.median, r.reciprocity.p95,
                r.max_albedo.albedo, r.max_albedo.sigma_deg);
    std::printf("time %.1f s (stage 1 %.1f s, stage 2 %.1f s), peak memory %.0f MiB\n", r.seconds_total, r.seconds_stage1,
                r.seconds_stage2, r.peak_memory_mb);
    std::printf("wrote %s\n", o.out.c_str());
    return kExitOk;
}

}  // namespace

void add_fit_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<FitCliOptions>();
    CLI::App* app = root.add_subcommand("fit", "Fit a tabulated BRDF to measured samples (Ceres), with held-out validation");
    app->add_option("input", o->input, "Sample set (.samples.csv), Cornell .brdf, ALTA, ASTM, or a capture session folder")
        ->required();
    app->add_option("--out", o->out, "Table to write (.bkt)")->required();
    app->add_option("--preset", o->preset, "fast, balanced (default) or accurate")
        ->check(CLI::IsMember({"fast", "balanced", "accurate"}));
    app->add_option("--bands", o->bands, "rgb (default), xyz, or input (keep e.g. 31 spectral bands)")
        ->check(CLI::IsMember({"rgb", "xyz", "input"}));
    app->add_option("--holdout", o->holdout, "Fraction of samples held out for validation (default 0.1)")
        ->check(CLI::Range(0.0, 0.9));
    app->add_option("--seed", o->seed, "Seed of the held-out split (default 1)");
    app->add_option("--report", o->report,
                    "Also write the fit report: R.json as JSON, or a folder DIR with the HTML report (DIR/index.html)");
    app->add_option("--loss", o->loss, "Robust loss: cauchy (default), huber, none")
        ->check(CLI::IsMember({"cauchy", "huber", "none"}));
    app->add_option("--threads", o->threads, "Threads (default 2)")->check(CLI::Range(1, 256));
    app->add_flag("--json", o->json, "Print the report as JSON");
    commands.push_back({app, [o] { return run_fit(*o); }});
}

}  // namespace brdfkit::cli
