// The fault campaign (docs/reliability.md): every fault kind of the simulators' menu at several rates
// or schedules over a long simulated capture (the default uniform plan, 479 positions), each
// stop resumed on a healthy bench, every plan row accounted for (bench/fault_campaign.h says what
// "lost" means; it must be 0). A plain main, not Google Benchmark: it measures outcomes, not speed.
//
//   fault_campaign_bench [--rates=0.001,0.01,0.05] [--grid=10x12x8] [--seed=11] [--only=SUBSTRING]
//                        [--doc=docs/reliability.md] [--work=DIR (default /dev/shm/…, else the temp folder)]
//
// Prints one line per case to stderr while it runs and the Markdown table to stdout; --doc
// rewrites the table between `<!-- bench/run:fault-campaign -->` and
// `<!-- /bench/run:fault-campaign -->` in that file and leaves the rest alone.
// scripts/fault_campaign.sh builds it and regenerates docs/reliability.md in one command.
// Exit code 0 when no case lost a row, 1 when one did, 2 for bad arguments or a campaign error.
#include "fault_campaign.h"

#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/file_io.h>

#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <sstream>
#include <string>
#include <vector>

namespace brdfkit::bench {
namespace {

bool take(const std::string& arg, const char* name, std::string* value) {
    const std::string prefix = std::string(name) + "=";
    if (arg.rfind(prefix, 0) != 0) return false;
    *value = arg.substr(prefix.size());
    return true;
}

double cpu_seconds_self() {
    rusage ru{};
    ::getrusage(RUSAGE_SELF, &ru);
    return double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

struct CampaignArgs {
    CampaignMenu menu;
    int n_sigma = 10, n_vartheta = 12, n_phi = 8;
    uint64_t seed = 11;
    std::string only, doc, work;
};

// The arguments (see the top of this file); false after printing why they are wrong.
bool parse_args(int argc, char** argv, CampaignArgs& args) {
    // On a tmpfs (/dev/shm) when there is one: the journal's fsync per row then costs nothing, and
    // the campaign measures outcomes, not the disk (on a busy disk fsync dominates the wall time).
    const std::filesystem::path tmp =
        std::filesystem::is_directory("/dev/shm") ? std::filesystem::path("/dev/shm") : std::filesystem::temp_directory_path();
    args.work = (tmp / ("brdfkit_fault_campaign." + std::to_string(::getpid()))).string();
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        std::string v;
        if (take(a, "--rates", &v)) {
            args.menu.rates.clear();
            std::stringstream ss(v);
            for (std::string item; std::getline(ss, item, ',');) {
                char* end = nullptr;
                const double r = std::strtod(item.c_str(), &end);
                if (end == item.c_str() || *end != '\0' || !(r > 0 && r <= 1)) {
                    std::fprintf(stderr, "fault_campaign_bench: --rates: '%s' is not a rate in (0, 1]\n", item.c_str());
                    return false;
                }
                args.menu.rates.push_back(r);
            }
        } else if (take(a, "--grid", &v)) {
            if (std::sscanf(v.c_str(), "%dx%dx%d", &args.n_sigma, &args.n_vartheta, &args.n_phi) != 3 ||
                args.n_sigma < 2 || args.n_vartheta < 2 || args.n_phi < 1 ||
                args.n_sigma * args.n_vartheta * args.n_phi > 100000) {
                std::fprintf(stderr, "fault_campaign_bench: --grid wants SIGMAxVARTHETAxPHI, e.g. 10x12x8\n");
                return false;
            }
        } else if (take(a, "--seed", &v)) {
            args.seed = std::strtoull(v.c_str(), nullptr, 10);
        } else if (take(a, "--only", &v)) {
            args.only = v;
        } else if (take(a, "--doc", &v)) {
            args.doc = v;
        } else if (take(a, "--work", &v)) {
            args.work = v;
        } else if (a.rfind("--benchmark_", 0) == 0) {
            // scripts/bench.sh passes Google Benchmark flags to every bench: not ours, ignored.
        } else {
            std::fprintf(stderr, "fault_campaign_bench: unknown argument '%s' (see the comment at the top of "
                                 "bench/fault_campaign_bench.cpp)\n", a.c_str());
            return false;
        }
    }
    return true;
}

// Runs every case `args.only` selects, one line each on stderr. False after a campaign error.
bool run_cases(const CampaignArgs& args, const MeasurementPlan& plan, std::vector<FaultOutcome>& outcomes) {
    std::vector<FaultCase> cases = campaign_cases(args.menu);
    cases.insert(cases.begin(), FaultCase{FaultDevice::Gonio, ""});  // the fault-free baseline
    for (const FaultCase& c : cases) {
        const std::string name = std::string(to_string(c.device)) + " " + c.spec;
        if (!args.only.empty() && name.find(args.only) == std::string::npos && !c.spec.empty()) continue;
        std::filesystem::create_directories(args.work);
        auto o = run_fault_case(c, plan, args.work, args.seed);
        if (!o) {
            std::fprintf(stderr, "fault_campaign_bench: %s: %s\n", name.c_str(), o.error().to_string().c_str());
            return false;
        }
        std::fprintf(stderr, "%-34s fired %6lld  %-9s retries %5lld  reconnects %3lld  journaled %4lld + %4lld  "
                             "z %.2f/%.2f  lost %lld  (%.1f s wall)%s%s\n",
                     c.spec.empty() ? "(no fault)" : name.c_str(), (long long)o->fired,
                     o->complete ? "recovered" : "stopped", (long long)o->summary.retries,
                     (long long)o->summary.reconnects, (long long)o->journaled_first, (long long)o->resumed,
                     o->median_z, o->max_z, (long long)o->lost(), o->wall_s, o->complete ? "" : ": ",
                     o->complete ? "" : stop_cause(o->stop_message, 200).c_str());
        outcomes.push_back(std::move(*o));
    }
    return true;
}

// Rewrites the fault-campaign table between its markers in `doc`. False after printing why not.
bool rewrite_doc(const std::string& doc, const std::string& table) {
    auto text = read_file_bytes(doc, 16u << 20);
    if (!text) {
        std::fprintf(stderr, "fault_campaign_bench: %s\n", text.error().to_string().c_str());
        return false;
    }
    std::string t = *text;
    if (!replace_between_markers(t, "fault-campaign", table)) {
        std::fprintf(stderr, "fault_campaign_bench: %s has no <!-- bench/run:fault-campaign --> ... "
                             "<!-- /bench/run:fault-campaign --> markers\n", doc.c_str());
        return false;
    }
    if (auto w = write_file_atomic(doc, t); !w) {
        std::fprintf(stderr, "fault_campaign_bench: %s\n", w.error().to_string().c_str());
        return false;
    }
    std::fprintf(stderr, "fault_campaign_bench: rewrote the fault-campaign table in %s\n", doc.c_str());
    return true;
}

int campaign_main(int argc, char** argv) {
    CampaignArgs args;
    if (!parse_args(argc, argv, args)) return 2;
    set_log_level(LogLevel::Off);  // thousands of recovered faults each log a warning
    auto plan = campaign_plan(args.n_sigma, args.n_vartheta, args.n_phi);
    if (!plan) {
        std::fprintf(stderr, "fault_campaign_bench: %s\n", plan.error().to_string().c_str());
        return 2;
    }
    const auto t0 = std::chrono::steady_clock::now();
    double load0[3] = {0, 0, 0};
    (void)::getloadavg(load0, 3);
    std::vector<FaultOutcome> outcomes;
    if (!run_cases(args, *plan, outcomes)) return 2;
    int64_t lost = 0;
    for (const FaultOutcome& o : outcomes) lost += o.lost();
    std::error_code ec;
    std::filesystem::remove_all(args.work, ec);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double load1[3] = {0, 0, 0};
    (void)::getloadavg(load1, 3);

    std::string table = campaign_table(outcomes);
    char note[512];
    std::snprintf(note, sizeof note,
                  "\n%zu cases, plan %dx%dx%d (%zu positions), seed %llu, metallic-silver, uncooled sensor; "
                  "%lld rows lost in all. %.0f s wall (load average %.2f at the start, %.2f at the end), "
                  "%.0f s CPU.\n",
                  outcomes.size(), args.n_sigma, args.n_vartheta, args.n_phi, plan->positions.size(),
                  (unsigned long long)args.seed, (long long)lost, wall, load0[0], load1[0], cpu_seconds_self());
    table += note;
    std::fputs(table.c_str(), stdout);
    if (!args.doc.empty() && !rewrite_doc(args.doc, table)) return 2;
    return lost == 0 ? 0 : 1;
}

}  // namespace
}  // namespace brdfkit::bench

int main(int argc, char** argv) { return brdfkit::bench::campaign_main(argc, argv); }
