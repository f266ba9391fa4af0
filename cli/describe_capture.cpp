// describe_capture.cpp — `brdfkit info` on the measurement side's own files: a plan
// (docs/formats.md#plans) and a capture session folder (docs/formats.md#capture-sessions).
#include "describe_kinds.h"

#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/gonio_kinematics.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/file_io.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace brdfkit::cli {
namespace {

// A plan may list thousands of unreachable geometries; info shows the first ones.
constexpr size_t kListedUnreachable = 10;
// session.json is rewritten by the capture; it holds per-pixel dark means, well below this.
constexpr uint64_t kMaxSessionJsonBytes = uint64_t(64) << 20;

// Plans do not record the gonio they were made for: they are read back against the simulated
// bench's kinematics and dynamics, the machine `brdfkit plan` plans for.
struct PlanReader {
    GonioSimOptions sim;
    GonioKinematics kinematics{sim.kinematics};
    PlanMotion motion = plan_motion_from(sim);
};

nlohmann::json range_deg(double lo_rad, double hi_rad) {
    return {round_to(lo_rad * kDegPerRad, 5), round_to(hi_rad * kDegPerRad, 5)};
}

nlohmann::json plan_geometry(const MeasurementPlan& plan) {
    if (plan.positions.empty()) return nlohmann::json::object();
    double ti_lo = 1e300, ti_hi = -1e300, to_lo = 1e300, to_hi = -1e300, s_lo = 1e300, s_hi = -1e300, v_hi = 0;
    for (const PlannedGeometry& p : plan.positions) {
        const double theta_i = spherical_theta(p.dirs.wi), theta_o = spherical_theta(p.dirs.wo);
        ti_lo = std::min(ti_lo, theta_i), ti_hi = std::max(ti_hi, theta_i);
        to_lo = std::min(to_lo, theta_o), to_hi = std::max(to_hi, theta_o);
        s_lo = std::min(s_lo, p.coords.sigma), s_hi = std::max(s_hi, p.coords.sigma);
        v_hi = std::max(v_hi, p.coords.vartheta);
    }
    return {{"theta_i_range_deg", range_deg(ti_lo, ti_hi)},
            {"theta_o_range_deg", range_deg(to_lo, to_hi)},
            {"sigma_range_deg", range_deg(s_lo, s_hi)},
            {"max_vartheta_deg", round_to(v_hi * kDegPerRad, 5)}};
}

nlohmann::json unreachable_list(const MeasurementPlan& plan) {
    nlohmann::json list = nlohmann::json::array();
    for (size_t k = 0; k < std::min(plan.unreachable.size(), kListedUnreachable); ++k)
        list.push_back({{"label", plan.unreachable[k].label}, {"reason", plan.unreachable[k].reason}});
    return list;
}

// The plan's counts and motor times (the header's given-order time; the others recomputed).
nlohmann::json plan_facts(const MeasurementPlan& plan) {
    nlohmann::json j;
    j["plan_kind"] = plan.kind;
    j["positions"] = plan.positions.size();
    j["unreachable"] = plan.unreachable.size();
    j["coverage_percent"] = round_to(100 * plan.coverage(), 4);
    j["motor_time_s"] = {{"ordered", round_to(plan.motor_time_s, 5)},
                         {"given_order", round_to(plan.motor_time_given_order_s, 5)},
                         {"lower_bound", round_to(plan.motor_time_lower_bound_s, 5)}};
    return j;
}

Result<nlohmann::json> read_session_json(const std::filesystem::path& file) {
    auto text = read_file_bytes(file, kMaxSessionJsonBytes);
    if (!text) return text.error();
    nlohmann::json j = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded() || !j.is_object())
        return unexpected(ErrorCode::Malformed, file.string() + ": not a JSON object");
    if (j.value("format", std::string()) != "brdfkit-session v1")
        return unexpected(ErrorCode::Malformed, file.string() + ": format is not \"brdfkit-session v1\"");
    return j;
}

// Which plan rows the journal holds, and how many of them saturated.
nlohmann::json session_rows(const MeasurementPlan& plan, const SampleSet& journal) {
    std::set<int64_t> done;
    int64_t saturated = 0;
    for (const Sample& s : journal.samples) {
        if (s.index >= 0 && size_t(s.index) < plan.positions.size()) done.insert(s.index);
        saturated += s.saturated ? 1 : 0;
    }
    return {{"planned", plan.positions.size()},
            {"journaled", done.size()},
            {"complete", done.size() == plan.positions.size()},
            {"saturated", saturated}};
}

// Each calibration epoch's start, time and the black level and gain it measured.
nlohmann::json session_epochs(const nlohmann::json& session) {
    nlohmann::json epochs = nlohmann::json::array();
    for (const nlohmann::json& e : session.value("epochs", nlohmann::json::array())) {
        if (!e.is_object()) continue;
        nlohmann::json item = nlohmann::json::object();
        for (const char* key : {"epoch", "start_row", "t_s", "black_dn", "gain_dn_per_e"})
            if (auto it = e.find(key); it != e.end())
                item[key] = it->is_number_float() ? nlohmann::json(round_to(it->get<double>(), 5)) : *it;
        epochs.push_back(item);
    }
    return epochs;
}

// Each run's record: resumed or not, rows, faults recovered, how it ended.
nlohmann::json session_runs(const nlohmann::json& session) {
    nlohmann::json runs = nlohmann::json::array();
    for (const nlohmann::json& r : session.value("runs", nlohmann::json::array())) {
        if (!r.is_object()) continue;
        nlohmann::json item = nlohmann::json::object();
        for (const char* key : {"resume", "already_done", "measured", "retries", "reconnects", "status", "error"})
            if (auto it = r.find(key); it != r.end()) item[key] = *it;
        runs.push_back(item);
    }
    return runs;
}

nlohmann::json journal_facts(const SampleSet& journal, const SampleReadReport& report, const std::string& name) {
    double last_t_s = 0;
    for (const Sample& s : journal.samples)
        if (std::isfinite(s.t_s)) last_t_s = std::max(last_t_s, s.t_s);
    nlohmann::json j = {{"file", name}, {"rows", journal.samples.size()}, {"last_t_s", round_to(last_t_s, 5)}};
    if (report.dropped_torn_row) j["torn_last_row_dropped"] = report.torn_row_reason;
    return j;
}

}  // namespace

Result<nlohmann::json> describe_plan_file(const std::filesystem::path& file) {
    const PlanReader reader;
    auto plan = read_plan(file, reader.kinematics, reader.motion);
    if (!plan) return plan.error();
    nlohmann::json j = plan_facts(*plan);
    j["file"] = file.string();
    j["kind"] = "brdfkit measurement plan (brdfkit-plan v1)";
    j["gonio"] = "checked against the simulated " + reader.sim.model +
                 " (its travel limits, arm separation and axis dynamics); a plan does not record its gonio";
    j["geometry"] = plan_geometry(*plan);
    if (!plan->unreachable.empty()) {
        j["unreachable_geometries"] = unreachable_list(*plan);
        if (plan->unreachable.size() > kListedUnreachable)
            j["unreachable_not_listed"] = plan->unreachable.size() - kListedUnreachable;
    }
    return j;
}

Result<nlohmann::json> describe_session(const std::filesystem::path& path) {
    std::error_code ec;
    const std::filesystem::path folder = std::filesystem::is_directory(path, ec) ? path : path.parent_path();
    auto session = read_session_json(folder / kSessionFileName);
    if (!session) return session.error();
    const std::string plan_name = session->value("plan", std::string(kSessionPlanName));
    const std::string journal_name = session->value("journal", std::string(kSessionJournalName));
    const PlanReader reader;
    auto plan = read_plan(folder / plan_name, reader.kinematics, reader.motion);
    if (!plan) return plan.error();
    SampleReadReport report;
    auto journal = read_sample_set(folder / journal_name, &report);
    if (!journal) return journal.error();

    nlohmann::json j;
    j["file"] = path.string();
    j["kind"] = "brdfkit capture session (brdfkit-session v1)";
    j["plan"] = plan_facts(*plan);
    j["plan"]["file"] = plan_name;
    j["measured"] = session->value("metadata", nlohmann::json::object());
    j["devices"] = session->value("devices", nlohmann::json::object());
    j["bands"] = session->value("bands", nlohmann::json::array());
    j["rows"] = session_rows(*plan, *journal);
    j["calibration_epochs"] = session_epochs(*session);
    j["runs"] = session_runs(*session);
    j["status"] = j["runs"].empty() ? "no run recorded" : j["runs"].back().value("status", std::string("?"));
    j["journal"] = journal_facts(*journal, report, journal_name);
    return j;
}

}  // namespace brdfkit::cli
