// The capture runner on the simulated bench: absolute accuracy and calibrated uncertainties
// against the simulator's ground truth, bracketing of a peak no single exposure holds, resume
// after a stop equal to an uninterrupted run, and recovery (or a clean stop) for every fault.
#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/acquisition/sim_instruments.h>
#include <brdfkit/data_formats/sample_set.h>

#include "../../bench/fault_campaign.h"  // the campaign of bench/fault_campaign_bench.cpp
#include "capture_fixtures.h"
#include "sample_compare.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <atomic>
#include <cstdio>
#include <optional>
#include <set>

namespace brdfkit {
namespace {

using test::read_journal;
using test::sim_bench;
using test::uniform_plan;

DirectionPair<double> dirs_of(const Sample& s) {
    return {spherical_direction(s.theta_i_deg * kRadPerDeg, s.phi_i_deg * kRadPerDeg),
            spherical_direction(s.theta_o_deg * kRadPerDeg, s.phi_o_deg * kRadPerDeg)};
}

constexpr int kFilterOfBand[3] = {1, 2, 3};  // r, g, b → the camera's filter wheel positions

// Truth rate of a band in DN/s at a pixel of mean response (K · QE · photon rate).
double truth_rate(CameraSimulator& cam, const DirectionPair<double>& d, int band, double* f) {
    const int filter = kFilterOfBand[band];
    const double photons = cam.spot_photon_rate(d, filter, f);
    return photons * cam.config().sensor.quantum_efficiency[size_t(filter)] * cam.config().sensor.system_gain_dn_per_e;
}

TEST(Capture, UniformPlanMatchesTheGroundTruthWithCalibratedUncertainties) {
    test::TempDir dir;
    auto b = sim_bench("analytic:metallic-blue");
    const MeasurementPlan plan = uniform_plan(10, 12, 8);
    CaptureOptions o;
    o.session = dir / "session";
    auto r = run_capture(*b, plan, o);
    ASSERT_TRUE(r.has_value()) << r.error().to_string();
    EXPECT_TRUE(r->complete);
    const SampleSet set = read_journal(o.session);
    ASSERT_EQ(set.samples.size(), plan.positions.size());

    // "Signal ≥ 100× the read noise": the bracket steps up until the brightest pixel fills 20 %
    // of the range unless the longest exposure is reached, so the truth rate at the longest
    // exposure bounds the signal from below.
    const CameraSimConfig& cfg = b->camera_sim().config();
    const double read_noise_dn = cfg.sensor.read_noise_e * cfg.sensor.system_gain_dn_per_e;
    std::vector<double> rel_errors;
    int64_t n = 0, within1 = 0, within2 = 0;
    for (const Sample& s : set.samples) {
        for (int band = 0; band < 3; ++band) {
            double f_true = 0;
            const double rate = truth_rate(b->camera_sim(), dirs_of(s), band, &f_true);
            if (s.saturated || rate * o.max_exposure_us * 1e-6 < 100 * read_noise_dn) continue;
            const double err = s.f[size_t(band)] - f_true;
            rel_errors.push_back(std::abs(err) / f_true);
            ++n;
            within1 += std::abs(err) <= s.u[size_t(band)];
            within2 += std::abs(err) <= 2 * s.u[size_t(band)];
        }
    }
    ASSERT_GT(n, 1000);
    std::sort(rel_errors.begin(), rel_errors.end());
    const double median = rel_errors[rel_errors.size() / 2];
    const double p95 = rel_errors[rel_errors.size() * 95 / 100];
    const double c1 = double(within1) / double(n), c2 = double(within2) / double(n);
    std::printf("capture accuracy (%lld band values): median |rel err| %.4f %%, p95 %.4f %%, within 1u %.1f %%, "
                "within 2u %.1f %%, simulated duration %.0f s\n",
                (long long)n, 100 * median, 100 * p95, 100 * c1, 100 * c2, r->duration_s);
    EXPECT_LE(median, 0.01);
    EXPECT_NEAR(c1, 0.68, 0.03);
    EXPECT_NEAR(c2, 0.95, 0.02);

    // The session records what a later reader needs.
    auto text = test::read_bytes(o.session / kSessionFileName);
    const auto session = nlohmann::json::parse(text);
    EXPECT_EQ(session["format"], "brdfkit-session v1");
    EXPECT_EQ(session["runs"][0]["status"], "complete");
    EXPECT_NEAR(session["calibration"]["gain_dn_per_e"].get<double>(), cfg.sensor.system_gain_dn_per_e, 0.02);
    EXPECT_GE(session["epochs"].size(), 2u) << "a new epoch every 200 rows";
}

TEST(Capture, BracketingMeasuresAMirrorPeakNoSingleExposureHolds) {
    test::TempDir dir;
    auto b = sim_bench("analytic:clearcoat-sharp");
    std::vector<GeometryRequest> requests;
    for (double sigma : {20.0, 35.0, 50.0}) {
        requests.push_back({{sigma * kRadPerDeg, 0, 0}, "mirror-" + std::to_string(int(sigma))});
        requests.push_back({{sigma * kRadPerDeg, 30 * kRadPerDeg, 0.5}, "diffuse-" + std::to_string(int(sigma))});
    }
    auto plan = plan_from_geometries(requests, GonioKinematics{}, default_plan_motion(), PlanOptions{});
    ASSERT_TRUE(plan.has_value()) << plan.error().to_string();
    ASSERT_EQ(plan->positions.size(), requests.size());
    CaptureOptions o;
    o.session = dir / "session";
    auto r = run_capture(*b, *plan, o);
    ASSERT_TRUE(r.has_value()) << r.error().to_string();
    const SampleSet set = read_journal(o.session);
    const auto session = nlohmann::json::parse(test::read_bytes(o.session / kSessionFileName));
    const double clip = session["calibration"]["clip_code"].get<double>();
    const double black = session["calibration"]["black_dn"].get<double>();
    int mirrors = 0;
    for (const Sample& s : set.samples) {
        const bool mirror = s.vartheta_deg < 1e-6;
        for (int band = 0; band < 3; ++band) {
            double f_true = 0;
            const double rate = truth_rate(b->camera_sim(), dirs_of(s), band, &f_true);
            const double base_us = session["calibration"]["white"][band]["base_exposure_us"].get<double>();
            const double rel = s.f[size_t(band)] / f_true - 1;
            std::printf("%s band %d: f %.5g 1/sr (truth %.5g, %+.3f %%), %.0f us, base %.0f us saturates: %s\n",
                        mirror ? "mirror " : "diffuse", band, s.f[size_t(band)], f_true, 100 * rel, s.exposure_us,
                        base_us, rate * base_us * 1e-6 > clip - black ? "yes" : "no");
            EXPECT_FALSE(s.saturated);
            if (mirror) {
                // The exposure that suits the diffuse part would clip the peak many times over.
                EXPECT_GT(rate * base_us * 1e-6, 10 * (clip - black));
                EXPECT_LT(s.exposure_us, base_us / 15);
                EXPECT_NEAR(rel, 0, 0.02);
            } else {
                EXPECT_NEAR(rel, 0, 0.02);
            }
        }
        mirrors += mirror;
    }
    EXPECT_EQ(mirrors, 3);
}


TEST(Capture, ResumeAfterAStopEqualsTheUninterruptedRun) {
    test::TempDir dir;
    test::QuietLog quiet;
    const MeasurementPlan plan = uniform_plan(5, 6, 4);
    CaptureOptions o;
    o.reference_every = 25;
    o.session = dir / "whole";
    {
        auto b = sim_bench("analytic:pearl-colorshift", 5, true);
        ASSERT_TRUE(run_capture(*b, plan, o).has_value());
    }
    // Stop after 7, then after 31 more rows (across an epoch boundary), then finish: each leg on
    // a fresh bench, as a new process would have.
    o.session = dir / "legs";
    std::atomic<bool> cancel{false};
    o.cancel = &cancel;
    const int64_t stops[3] = {7, 38, int64_t(1) << 40};
    int64_t stop_after = stops[0];
    o.progress = [&](const Progress& p) {
        if (p.done >= stop_after) cancel.store(true);
    };
    for (int leg = 0; leg < 3; ++leg) {
        auto b = sim_bench("analytic:pearl-colorshift", 5, true);
        cancel.store(false);
        auto r = run_capture(*b, plan, o);
        if (leg < 2) {
            ASSERT_FALSE(r.has_value());
            EXPECT_NE(r.error().message.find("cancelled"), std::string::npos) << r.error().message;
            EXPECT_NE(r.error().message.find("--resume"), std::string::npos);
        } else {
            ASSERT_TRUE(r.has_value()) << r.error().to_string();
            EXPECT_TRUE(r->complete);
            EXPECT_EQ(r->already_done, 38);
        }
        o.resume = true;
        if (leg < 2) stop_after = stops[leg + 1];
    }
    test::expect_same_rows(read_journal(dir / "whole"), read_journal(dir / "legs"));
}

TEST(Capture, ResumeDropsATornRowAndMeasuresItAgain) {
    test::TempDir dir;
    test::QuietLog quiet;
    const MeasurementPlan plan = uniform_plan(4, 4, 2);
    CaptureOptions o;
    o.session = dir / "s";
    {
        auto b = sim_bench("analytic:lambert-grey", 9, true);
        ASSERT_TRUE(run_capture(*b, plan, o).has_value());
    }
    const SampleSet whole = read_journal(o.session);
    // Cut the journal inside its last two rows, as a crash mid-write would.
    const std::filesystem::path journal = o.session / kSessionJournalName;
    std::string text = test::read_bytes(journal);
    const size_t last = text.rfind('\n', text.size() - 2);
    const size_t before = text.rfind('\n', last - 1);
    text.resize(before + 1 + (last - before) / 2);
    test::write_bytes(journal, text);
    o.resume = true;
    auto b = sim_bench("analytic:lambert-grey", 9, true);
    auto r = run_capture(*b, plan, o);
    ASSERT_TRUE(r.has_value()) << r.error().to_string();
    EXPECT_EQ(r->measured, 2);
    test::expect_same_rows(whole, read_journal(o.session));
}

TEST(Capture, RefusesToOverwriteASessionAndChecksThePlanOnResume) {
    test::TempDir dir;
    test::QuietLog quiet;
    const MeasurementPlan plan = uniform_plan(3, 3, 2);
    CaptureOptions o;
    o.session = dir / "s";
    std::filesystem::create_directories(dir / "s");
    test::write_bytes(dir / "s" / "something", "x");
    auto b = sim_bench("analytic:lambert-grey");
    auto r = run_capture(*b, plan, o);
    ASSERT_FALSE(r.has_value());
    EXPECT_NE(r.error().message.find("not empty"), std::string::npos) << r.error().message;

    o.session = dir / "t";
    ASSERT_TRUE(run_capture(*b, plan, o).has_value());
    o.resume = true;
    const MeasurementPlan other = uniform_plan(4, 3, 2);
    auto b2 = sim_bench("analytic:lambert-grey");
    auto mismatch = run_capture(*b2, other, o);
    ASSERT_FALSE(mismatch.has_value());
    EXPECT_EQ(mismatch.error().code, ErrorCode::InvalidArgument) << mismatch.error().message;
}

// ---- faults ----------------------------------------------------------------------------------

struct FaultCase {
    const char* name;
    const char* gonio;
    const char* camera;
    const char* stream;
    bool replug = true;
    bool expect_complete = true;
    const char* message_mentions = "";  // for a clean stop
};

class CaptureFaults : public testing::TestWithParam<FaultCase> {};

TEST_P(CaptureFaults, RecoverOrStopCleanly) {
    const FaultCase& fc = GetParam();
    test::TempDir dir;
    std::optional<test::QuietLog> quiet;
    if (!std::getenv("BRDFKIT_LOG_LEVEL")) quiet.emplace();
    const MeasurementPlan plan = uniform_plan(4, 5, 3);
    SimInstrumentOptions so;
    so.seed = 17;
    so.material = "analytic:metallic-silver";
    so.gonio_faults = fc.gonio;
    so.camera_faults = fc.camera;
    so.stream_faults = fc.stream;
    so.replug_after_s = fc.replug ? 3 : -1;
    auto b = SimInstruments::create(so);
    ASSERT_TRUE(b.has_value()) << b.error().to_string();
    CaptureOptions o;
    o.session = dir / "s";
    CaptureSummary summary;
    auto r = run_capture(**b, plan, o, &summary);
    // The fault really happened.
    int64_t fired = 0;
    for (auto [spec, where] : {std::pair{fc.gonio, 0}, std::pair{fc.camera, 1}, std::pair{fc.stream, 2}}) {
        auto rules = parse_fault_rules(spec);
        ASSERT_TRUE(rules.has_value());
        for (const FaultRule& rule : *rules)
            fired += where == 0   ? (*b)->gonio_sim().faults().fired(rule.fault)
                     : where == 1 ? (*b)->camera_sim().control_faults_fired(rule.fault)
                                  : (*b)->camera_sim().stream_faults_fired(rule.fault);
    }
    std::printf("%s: fired %lld times; %s%s%s\n", fc.name, (long long)fired, summary.to_string().c_str(),
                r ? "" : " — stopped: ", r ? "" : r.error().message.c_str());
    EXPECT_GT(fired, 0);
    if (!r && r.error().message.find("could not start") != std::string::npos) {
        // Nothing was created: the failure came before the session.
        EXPECT_FALSE(std::filesystem::exists(o.session));
        EXPECT_NE(r.error().message.find(fc.message_mentions), std::string::npos) << r.error().message;
        return;
    }
    // Whatever happened, the journal is valid, has no duplicates and only plan rows.
    const SampleSet set = read_journal(o.session);
    std::set<int64_t> seen;
    for (const Sample& s : set.samples) {
        EXPECT_TRUE(seen.insert(s.index).second) << "row " << s.index << " twice";
        EXPECT_LT(s.index, int64_t(plan.positions.size()));
    }
    EXPECT_EQ(int64_t(set.samples.size()), summary.measured) << "every measured row is journaled";
    if (fc.expect_complete) {
        ASSERT_TRUE(r.has_value()) << r.error().message;
        EXPECT_TRUE(r->complete);
        EXPECT_EQ(set.samples.size(), plan.positions.size());
        // Recovered values are still right: against the truth, within their uncertainty budget.
        std::vector<double> z;
        for (const Sample& s : set.samples)
            for (int band = 0; band < 3; ++band) {
                double f_true = 0;
                truth_rate((*b)->camera_sim(), dirs_of(s), band, &f_true);
                z.push_back(std::abs(s.f[size_t(band)] - f_true) / s.u[size_t(band)]);
            }
        std::sort(z.begin(), z.end());
        EXPECT_LT(z[z.size() / 2], 1.2) << "median |error| / u";
    } else {
        ASSERT_FALSE(r.has_value());
        EXPECT_NE(r.error().message.find(fc.message_mentions), std::string::npos) << r.error().message;
        EXPECT_NE(r.error().message.find("--resume"), std::string::npos) << r.error().message;
        EXPECT_FALSE(fc.expect_complete);
    }
}

const FaultCase kFaultCases[] = {
    {"gonio_stall_in", "stall-in:0.02", "", ""},
    {"gonio_stall_out", "stall-out:0.02", "", ""},
    {"gonio_silent", "silent:0.01", "", ""},
    {"gonio_missing_header", "missing-header:0.02", "", ""},
    {"gonio_short_read", "short-read:0.02", "", ""},
    {"gonio_wrong_tag", "wrong-tag:0.02", "", ""},
    {"gonio_garbled", "garbled-reply:0.02", "", ""},
    {"gonio_limit_hit", "limit-hit:0.1", "", ""},
    {"gonio_lost_steps", "lost-steps:0.1", "", ""},
    {"gonio_unplug_replug", "unplug@80@200", "", ""},
    {"camera_stall_in", "", "stall-in:0.01", ""},
    {"camera_stall_out", "", "stall-out:0.01", ""},
    {"camera_silent", "", "silent:0.005", ""},
    {"camera_slow_pending_ack", "", "slow-pending-ack:0.05", ""},
    {"camera_missing_header", "", "missing-header:0.01", ""},
    {"camera_short_read", "", "short-read:0.01", ""},
    {"camera_wrong_tag", "", "wrong-tag:0.01", ""},
    {"camera_garbled", "", "garbled-reply:0.01", ""},
    {"camera_unplug_replug", "", "unplug@150", ""},
    {"stream_missing_leader", "", "", "missing-header:0.02"},
    {"stream_short_read", "", "", "short-read:0.02"},
    {"stream_garbled_trailer", "", "", "garbled-reply:0.02"},
    {"stream_partial_frame", "", "", "partial-frame:0.02"},
    {"stream_frame_saturation", "", "", "frame-saturation:0.02"},
    {"stream_dark_drift", "", "", "dark-drift@90"},
    {"stream_stall", "", "", "stall-in:0.02"},
    {"stream_unplug_replug", "", "", "unplug@60"},
    {"gonio_unplugged_for_good", "unplug@120", "", "", false, false, "not plugged back in"},
    {"camera_unplugged_for_good", "", "", "unplug@80", false, false, "not plugged back in"},
    {"gonio_always_stalls", "stall-in:1", "", "", true, false, "GONIO-0001"},
    {"camera_mostly_partial", "", "", "partial-frame:0.7", true, false, "partial"},
};

INSTANTIATE_TEST_SUITE_P(EveryKind, CaptureFaults, testing::ValuesIn(kFaultCases),
                         [](const testing::TestParamInfo<FaultCase>& param_info) { return std::string(param_info.param.name); });

// The fault campaign of bench/fault_campaign_bench.cpp (docs/reliability.md), short: every fault
// kind at two rates (unplugs and the dark drift on a schedule) over a 4×5×3 plan instead of the
// 479-position one. Each case either completes or stops cleanly and is resumed on a healthy bench;
// every plan row must then be journaled once, with values within 5 u of the truth
// (bench/fault_campaign.h defines "lost").
TEST(Capture, ShortFaultCampaignLosesNoRow) {
    test::TempDir dir;
    test::QuietLog quiet;
    bench::CampaignMenu menu;
    menu.rates = {0.01, 0.05};
    menu.gonio_unplug = {"@80"};
    menu.camera_unplug = {"@150"};
    menu.stream_unplug = {"@60"};
    menu.dark_drift = {"@90"};
    auto plan = bench::campaign_plan(4, 5, 3);
    ASSERT_TRUE(plan.has_value()) << plan.error().to_string();
    std::vector<bench::FaultOutcome> outcomes;
    int fired_cases = 0, stops = 0;
    for (const bench::FaultCase& c : bench::campaign_cases(menu)) {
        auto o = bench::run_fault_case(c, *plan, dir / "campaign", 17);
        ASSERT_TRUE(o.has_value()) << c.spec << ": " << o.error().to_string();
        EXPECT_EQ(o->lost(), 0) << bench::to_string(c.device) << " " << c.spec << ": missing " << o->missing
                                << ", duplicated " << o->duplicated << ", foreign " << o->foreign << ", unjournaled "
                                << o->unjournaled << ", wrong " << o->wrong << " (max |error|/u " << o->max_z
                                << "); " << o->stop_message;
        if (!o->complete) {
            ++stops;
            EXPECT_NE(o->stop_message.find(o->stopped_before_session ? "could not start" : "--resume"),
                      std::string::npos)
                << o->stop_message;
        }
        fired_cases += o->fired > 0;
        outcomes.push_back(std::move(*o));
    }
    std::printf("%s\n%zu cases over %zu positions: %d fired their fault, %d stopped cleanly and were resumed\n",
                bench::campaign_table(outcomes).c_str(), outcomes.size(), plan->positions.size(), fired_cases, stops);
    // At rate 0.01 a rare opportunity (a move's limit switch) may not come up in a short run;
    // most cases must have had their fault, or the campaign tests nothing.
    EXPECT_GE(fired_cases, int(outcomes.size()) * 3 / 4);
}

TEST(Capture, DarkDriftIsCaughtBeforeTheNextGeometry) {
    test::TempDir dir;
    test::QuietLog quiet;
    SimInstrumentOptions so;
    so.seed = 4;
    so.material = "analytic:lambert-grey";
    so.stream_faults = "dark-drift@200";
    auto b = SimInstruments::create(so);
    ASSERT_TRUE(b.has_value());
    CaptureOptions o;
    o.session = dir / "s";
    auto r = run_capture(**b, uniform_plan(4, 5, 3), o);
    ASSERT_TRUE(r.has_value()) << r.error().message;
    EXPECT_EQ(r->dark_refreshes, 1);
}

}  // namespace
}  // namespace brdfkit
