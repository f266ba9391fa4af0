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

int campaign_main(int argc, char** argv) {
    CampaignMenu menu;
    int n_sigma = 10, n_vartheta = 12, n_phi = 8;
    uint64_t seed = 11;
    // On a tmpfs (/dev/shm) when there is one: the journal's fsync per row then costs nothing, and
    // the campaign measures outcomes, not the disk (on a busy disk fsync dominates the wall time).
    const std::filesystem::path tmp =
        std::filesystem::is_directory("/dev/shm") ? std::filesystem::path("/dev/shm") : std::filesystem::temp_directory_path();
    std::string only, doc, work = (tmp / ("brdfkit_fault_campaign." + std::to_string(::getpid()))).string();
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        std::string v;
        if (take(a, "--rates", &v)) {
            menu.rates.clear();
            std::stringstream ss(v);
            for (std::string item; std::getline(ss, item, ',');) {
                char* end = nullptr;
                const double r = std::strtod(item.c_str(), &end);
                if (end == item.c_str() || *end != '\0' || !(r > 0 && r <= 1)) {
                    std::fprintf(stderr, "fault_campaign_bench: --rates: '%s' is not a rate in (0, 1]\n", item.c_str());
                    return 2;
                }
                menu.rates.push_back(r);
            }
        } else if (take(a, "--grid", &v)) {
            if (std::sscanf(v.c_str(), "%dx%dx%d", &n_sigma, &n_vartheta, &n_phi) != 3 || n_sigma < 2 ||
                n_vartheta < 2 || n_phi < 1 || n_sigma * n_vartheta * n_phi > 100000) {
                std::fprintf(stderr, "fault_campaign_bench: --grid wants SIGMAxVARTHETAxPHI, e.g. 10x12x8\n");
                return 2;
            }
        } else if (take(a, "--seed", &v)) {
            seed = std::strtoull(v.c_str(), nullptr, 10);
        } else if (take(a, "--only", &v)) {
            only = v;
        } else if (take(a, "--doc", &v)) {
            doc = v;
        } else if (take(a, "--work", &v)) {
            work = v;
        } else if (a.rfind("--benchmark_", 0) == 0) {
            // scripts/bench.sh passes Google Benchmark flags to every bench: not ours, ignored.
        } else {
            std::fprintf(stderr, "fault_campaign_bench: unknown argument '%s' (see the comment at the top of "
                                 "bench/fault_campaign_bench.cpp)\n", a.c_str());
            return 2;
        }
    }
    set_log_level(LogLevel::Off);  // thousands of recovered faults each log a warning
    auto plan = campaign_plan(n_sigma, n_vartheta, n_phi);
    if (!plan) {
        std::fprintf(stderr, "fault_campaign_bench: %s\n", plan.error().to_string().c_str());
        return 2;
    }
    std::vector<FaultCase> cases = campaign_cases(menu);
    cases.insert(cases.begin(), FaultCase{FaultDevice::Gonio, ""});  // the fault-free baseline
    std::vector<FaultOutcome> outcomes;
    const auto t0 = std::chrono::steady_clock::now();
    double load0[3] = {0, 0, 0};
    (void)::getloadavg(load0, 3);
    int64_t lost = 0;
    for (const FaultCase& c : cases) {
        const std::string name = std::string(to_string(c.device)) + " " + c.spec;
        if (!only.empty() && name.find(only) == std::string::npos && !c.spec.empty()) continue;
        std::filesystem::create_directories(work);
        auto o = run_fault_case(c, *plan, work, seed);
        if (!o) {
            std::fprintf(stderr, "fault_campaign_bench: %s: %s\n", name.c_str(), o.error().to_string().c_str());
            return 2;
        }
        std::fprintf(stderr, "%-34s fired %6lld  %-9s retries %5lld  reconnects %3lld  journaled %4lld + %4lld  "
                             "z %.2f/%.2f  lost %lld  (%.1f s wall)%s%s\n",
                     c.spec.empty() ? "(no fault)" : name.c_str(), (long long)o->fired,
                     o->complete ? "recovered" : "stopped", (long long)o->summary.retries,
                     (long long)o->summary.reconnects, (long long)o->journaled_first, (long long)o->resumed,
                     o->median_z, o->max_z, (long long)o->lost(), o->wall_s, o->complete ? "" : ": ",
                     o->complete ? "" : stop_cause(o->stop_message, 200).c_str());
        lost += o->lost();
        outcomes.push_back(std::move(*o));
    }
    std::error_code ec;
    std::filesystem::remove_all(work, ec);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double load1[3] = {0, 0, 0};
    (void)::getloadavg(load1, 3);

    std::string table = campaign_table(outcomes);
    char note[512];
    std::snprintf(note, sizeof note,
                  "\n%zu cases, plan %dx%dx%d (%zu positions), seed %llu, metallic-silver, uncooled sensor; "
                  "%lld rows lost in all. %.0f s wall (load average %.2f at the start, %.2f at the end), "
                  "%.0f s CPU.\n",
                  outcomes.size(), n_sigma, n_vartheta, n_phi, plan->positions.size(), (unsigned long long)seed,
                  (long long)lost, wall, load0[0], load1[0], cpu_seconds_self());
    table += note;
    std::fputs(table.c_str(), stdout);
    if (!doc.empty()) {
        auto text = read_file_bytes(doc, 16u << 20);
        if (!text) {
            std::fprintf(stderr, "fault_campaign_bench: %s\n", text.error().to_string().c_str());
            return 2;
        }
        std::string t = *text;
        if (!replace_between_markers(t, "fault-campaign", table)) {
            std::fprintf(stderr, "fault_campaign_bench: %s has no <!-- bench/run:fault-campaign --> ... "
                                 "<!-- /bench/run:fault-campaign --> markers\n", doc.c_str());
            return 2;
        }
        if (auto w = write_file_atomic(doc, t); !w) {
            std::fprintf(stderr, "fault_campaign_bench: %s\n", w.error().to_string().c_str());
            return 2;
        }
        std::fprintf(stderr, "fault_campaign_bench: rewrote the fault-campaign table in %s\n", doc.c_str());
    }
    return lost == 0 ? 0 : 1;
}

}  // namespace
}  // namespace brdfkit::bench

int main(int argc, char** argv) { return brdfkit::bench::campaign_main(argc, argv); }
