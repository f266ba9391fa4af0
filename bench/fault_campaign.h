// fault_campaign.h — the device-fault campaign of docs/reliability.md (header-only; bench/ is not a
// library): each fault kind of the simulators' menu (sim_faults.h) at several rates or schedules
// over a long simulated capture, and what became of every plan row. Shared by
// bench/fault_campaign_bench.cpp (the long campaign, the table in docs/reliability.md) and
// tests/acquisition/capture_test.cpp (a short campaign that must lose nothing).
//
// One case: a fresh simulated bench (uncooled sensor, metallic-silver, seeded) with one fault
// rule on one device (gonio, camera control channel, camera stream) runs the whole plan. If the
// run stops (a clean stop: an error naming device and fault), the session is resumed on a
// fault-free bench, as an operator would after fixing the cable, so every row that was still
// pending is measured. Then every plan row is accounted for. A row is *lost* when it is
//   - missing from the final journal (neither journaled nor measurable by --resume),
//   - journaled twice, or journaled with an index outside the plan,
//   - counted as measured by the run but not in its journal,
//   - journaled with a value more than kLostSigma standard uncertainties from the ground truth in
//     any band (a fault that corrupted a value rather than failing the geometry); rows flagged
//     saturated are lower bounds and are only checked not to exceed the truth by that margin.
// The campaign's claim is lost == 0 for every case.
#pragma once
#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/acquisition/sim_faults.h>
#include <brdfkit/acquisition/sim_instruments.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/statistics.h>
#include <brdfkit/data_formats/sample_set.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace brdfkit::bench {

// |f − truth| / u beyond this is a corrupted value. With ~1500 band values per run a Gaussian
// 5σ excursion has a chance of ~1e-3 per run: rare enough that a hit means a real corruption.
inline constexpr double kLostSigma = 5.0;

enum class FaultDevice { Gonio, Camera, Stream };

inline const char* to_string(FaultDevice d) {
    switch (d) {
        case FaultDevice::Gonio: return "gonio";
        case FaultDevice::Camera: return "camera";
        case FaultDevice::Stream: return "stream";
    }
    return "?";
}

struct FaultCase {
    FaultDevice device = FaultDevice::Gonio;
    std::string spec;  // sim_faults.h syntax: "stall-in:0.01", "unplug@200@2000"
};

struct FaultOutcome {
    FaultCase fault;
    int64_t planned = 0;
    int64_t fired = 0;              // how often the simulator injected the fault
    bool complete = false;          // the faulty run finished the plan (recovered)
    std::string stop_message;       // why it stopped (clean stop), else empty
    bool stopped_before_session = false;  // "capture could not start": nothing was created
    int64_t journaled_first = 0;    // rows in the journal after the faulty run
    int64_t resumed = 0;            // rows measured by the fault-free --resume after a stop
    CaptureSummary summary;         // of the faulty run
    // Accounting over the final journal (lost = the sum of these).
    int64_t missing = 0, duplicated = 0, foreign = 0, unjournaled = 0, wrong = 0;
    double median_z = 0, max_z = 0;  // |f − truth| / u over the final journal's band values
    double wall_s = 0;               // both runs, this process's wall clock
    int64_t lost() const { return missing + duplicated + foreign + unjournaled + wrong; }
};

// The plan of the campaign: the default uniform plan (`brdfkit plan --kind uniform`, 479
// positions) or a smaller grid for a short campaign.
inline Result<MeasurementPlan> campaign_plan(int n_sigma = 10, int n_vartheta = 12, int n_phi = 8) {
    PlanOptions po;
    po.n_sigma = n_sigma;
    po.n_vartheta = n_vartheta;
    po.n_phi = n_phi;
    return make_plan(po, GonioKinematics{}, default_plan_motion());
}

// Every fault kind each device's simulator offers (sim_faults.h, camera_sim.h, gonio_sim.h), each
// at `rates` (per opportunity: a gonio command, a camera command or ack, a frame), except those a
// rate does not suit: unplugs are scheduled (`unplug_schedules`, opportunity counts), the dark
// drift both (each drift adds 2 DN for good, so high rates only stack offsets).
struct CampaignMenu {
    std::vector<double> rates{0.001, 0.01, 0.05};
    std::vector<std::string> gonio_unplug{"@300", "@300@3000@9000"};
    std::vector<std::string> camera_unplug{"@500", "@500@5000@15000"};
    std::vector<std::string> stream_unplug{"@200", "@200@2000@5000"};
    std::vector<std::string> dark_drift{"@90", ":0.001"};
};

inline std::string rate_text(double rate) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", rate);
    return buf;
}

inline std::vector<FaultCase> campaign_cases(const CampaignMenu& menu) {
    std::vector<FaultCase> cases;
    auto rated = [&](FaultDevice d, const char* kind) {
        for (double r : menu.rates) cases.push_back({d, std::string(kind) + ":" + rate_text(r)});
    };
    auto scheduled = [&](FaultDevice d, const char* kind, const std::vector<std::string>& specs) {
        for (const std::string& s : specs) cases.push_back({d, std::string(kind) + s});
    };
    for (const char* k : {"stall-in", "stall-out", "silent", "missing-header", "short-read", "wrong-tag",
                          "garbled-reply", "limit-hit", "lost-steps"})
        rated(FaultDevice::Gonio, k);
    scheduled(FaultDevice::Gonio, "unplug", menu.gonio_unplug);
    for (const char* k : {"stall-in", "stall-out", "silent", "slow-pending-ack", "missing-header", "short-read",
                          "wrong-tag", "garbled-reply"})
        rated(FaultDevice::Camera, k);
    scheduled(FaultDevice::Camera, "unplug", menu.camera_unplug);
    for (const char* k : {"missing-header", "short-read", "garbled-reply", "partial-frame", "frame-saturation",
                          "stall-in"})
        rated(FaultDevice::Stream, k);
    scheduled(FaultDevice::Stream, "dark-drift", menu.dark_drift);
    scheduled(FaultDevice::Stream, "unplug", menu.stream_unplug);
    return cases;
}

namespace detail {

inline std::unique_ptr<SimInstruments> campaign_bench(const FaultCase* fault, uint64_t seed, std::string* error) {
    SimInstrumentOptions so;
    so.seed = seed;
    so.material = "analytic:metallic-silver";
    if (fault) {
        std::string& target = fault->device == FaultDevice::Gonio    ? so.gonio_faults
                              : fault->device == FaultDevice::Camera ? so.camera_faults
                                                                     : so.stream_faults;
        target = fault->spec;
    }
    auto b = SimInstruments::create(so);
    if (!b) {
        *error = b.error().to_string();
        return nullptr;
    }
    return std::move(*b);
}

inline int64_t fired_count(SimInstruments& b, const FaultCase& fault) {
    auto rules = parse_fault_rules(fault.spec);
    if (!rules) return 0;
    int64_t n = 0;
    for (const FaultRule& rule : *rules)
        n += fault.device == FaultDevice::Gonio    ? b.gonio_sim().faults().fired(rule.fault)
             : fault.device == FaultDevice::Camera ? b.camera_sim().control_faults_fired(rule.fault)
                                                   : b.camera_sim().stream_faults_fired(rule.fault);
    return n;
}

}  // namespace detail

namespace detail {

// The |f − truth| / u of every band value of the journal `rows`, and the rows that are lost
// (see the top of this file), into `out`.
inline void account_for_rows(const std::vector<Sample>& rows, SimInstruments& truth_bench, FaultOutcome& out) {
    std::set<int64_t> seen;
    std::vector<double> z;
    for (const Sample& s : rows) {
        if (s.index < 0 || s.index >= out.planned) {
            ++out.foreign;
            continue;
        }
        if (!seen.insert(s.index).second) {
            ++out.duplicated;
            continue;
        }
        const DirectionPair<double> d = {spherical_direction(s.theta_i_deg * kRadPerDeg, s.phi_i_deg * kRadPerDeg),
                                         spherical_direction(s.theta_o_deg * kRadPerDeg, s.phi_o_deg * kRadPerDeg)};
        bool bad = false;
        for (size_t band = 0; band < s.f.size() && band < 3; ++band) {
            double truth = 0;
            // Bands r, g, b are the camera's filter wheel positions 1, 2, 3.
            (void)truth_bench.camera_sim().spot_photon_rate(d, int(band) + 1, &truth);
            const double u = s.u[band] > 0 ? s.u[band] : 1e-300;
            const double zz = (s.f[band] - truth) / u;
            if (s.saturated) {
                bad = bad || zz > kLostSigma;  // a lower bound must not exceed the truth
                continue;
            }
            z.push_back(std::abs(zz));
            bad = bad || !(std::abs(zz) <= kLostSigma);
        }
        out.wrong += bad;
    }
    out.missing = out.planned - int64_t(seen.size());
    if (!z.empty()) {
        out.median_z = upper_median(z);
        out.max_z = *std::max_element(z.begin(), z.end());
    }
}

}  // namespace detail

// Runs one case in `work` (a fresh session folder is made inside it). Errors: the bench could not
// be built, the fault spec does not parse, or the journal could not be read back — campaign
// failures, not outcomes.
inline Result<FaultOutcome> run_fault_case(const FaultCase& fault, const MeasurementPlan& plan,
                                           const std::filesystem::path& work, uint64_t seed) {
    namespace fs = std::filesystem;
    const auto t0 = std::chrono::steady_clock::now();
    FaultOutcome out;
    out.fault = fault;
    out.planned = int64_t(plan.positions.size());
    if (auto rules = parse_fault_rules(fault.spec); !rules) return rules.error();
    std::string error;
    auto faulty = detail::campaign_bench(&fault, seed, &error);
    if (!faulty) return unexpected(ErrorCode::InvalidArgument, error);
    CaptureOptions o;
    o.session = work / "session";
    std::error_code ec;
    fs::remove_all(o.session, ec);
    auto r = run_capture(*faulty, plan, o, &out.summary);
    out.fired = detail::fired_count(*faulty, fault);
    out.complete = r.has_value() && r->complete;
    if (!r) {
        out.stop_message = r.error().message;
        out.stopped_before_session = !fs::exists(o.session / kSessionJournalName);
    }
    if (!out.stopped_before_session) {
        auto first = read_sample_set(o.session / kSessionJournalName);
        if (!first) return first.error();
        out.journaled_first = int64_t(first->samples.size());
        // A row the run counted as measured is in its journal (append returned before it counted).
        out.unjournaled = std::max<int64_t>(0, out.summary.measured - out.journaled_first);
    }
    if (!out.complete) {
        // What an operator does after a clean stop: fix the device and continue the session
        // (or start it again if it never began).
        auto healthy = detail::campaign_bench(nullptr, seed, &error);
        if (!healthy) return unexpected(ErrorCode::InvalidArgument, error);
        CaptureOptions again = o;
        again.resume = !out.stopped_before_session;
        CaptureSummary resumed;
        auto r2 = run_capture(*healthy, plan, again, &resumed);
        out.resumed = resumed.measured;
        if (!r2) out.stop_message += " — and the resume failed: " + r2.error().message;
    }
    auto final_set = read_sample_set(o.session / kSessionJournalName);
    detail::account_for_rows(final_set ? final_set->samples : std::vector<Sample>{}, *faulty, out);
    out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

// The stop message cut to its cause: "capture stopped at plan row 12 (…): CAUSE; 12 of 479 rows
// are journaled …" → CAUSE (at most `width` characters).
inline std::string stop_cause(const std::string& message, size_t width = 110) {
    std::string m = message;
    if (const size_t colon = m.find("): "); m.rfind("capture stopped", 0) == 0 && colon != std::string::npos)
        m = m.substr(colon + 3);
    if (const size_t semi = m.find("; "); semi != std::string::npos &&
                                            m.find("rows are journaled", semi) != std::string::npos)
        m = m.substr(0, semi);
    for (char& c : m)
        if (c == '|' || c == '\n') c = ' ';
    if (m.size() > width) m = m.substr(0, width - 3) + "...";
    return m;
}

// The Markdown table of a campaign (one row per case).
inline std::string campaign_table(const std::vector<FaultOutcome>& outcomes) {
    std::string t =
        "| device | fault (rate or schedule) | fired | outcome | retries | reconnects | re-homes | rows journaled "
        "/ resumed | median / max \\|error\\|/u | lost |\n"
        "| --- | --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |\n";
    char buf[512];
    for (const FaultOutcome& o : outcomes) {
        std::string outcome = o.complete ? "recovered"
                              : o.stopped_before_session
                                  ? "clean stop before a session: " + stop_cause(o.stop_message)
                                  : "clean stop: " + stop_cause(o.stop_message);
        std::snprintf(buf, sizeof buf, "| %s | %s | %lld | %s | %lld | %lld | %lld | %lld / %lld | %.2f / %.2f | %lld |\n",
                      o.fault.spec.empty() ? "—" : to_string(o.fault.device),
                      o.fault.spec.empty() ? "none (baseline)" : o.fault.spec.c_str(), (long long)o.fired, outcome.c_str(),
                      (long long)o.summary.retries, (long long)o.summary.reconnects, (long long)o.summary.rehomes,
                      (long long)o.journaled_first, (long long)o.resumed, o.median_z, o.max_z, (long long)o.lost());
        t += buf;
    }
    return t;
}

// Replaces what lies between `<!-- bench/run:NAME -->` and `<!-- /bench/run:NAME -->` in `text`
// (the markers stay). False when the markers are missing or out of order.
inline bool replace_between_markers(std::string& text, const std::string& name, const std::string& body) {
    const std::string open = "<!-- bench/run:" + name + " -->", close = "<!-- /bench/run:" + name + " -->";
    const size_t a = text.find(open);
    const size_t b = text.find(close);
    if (a == std::string::npos || b == std::string::npos || b < a) return false;
    text.replace(a + open.size(), b - (a + open.size()), "\n" + body);
    return true;
}

}  // namespace brdfkit::bench
