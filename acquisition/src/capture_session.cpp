// capture_session.cpp — the capture's session folder (capture.h): creating it atomically,
// resuming it from its journal, and session.json with its calibration and run records.
#include "capture_run.h"

#include <brdfkit/core/angles.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/file_io.h>


#include <cmath>
#include <stdexcept>

namespace brdfkit::internal {

namespace {

constexpr Logger kLog("capture");

const char* band_name(ColorFilter f) {
    switch (f) {
        case ColorFilter::Red: return "r";
        case ColorFilter::Green: return "g";
        case ColorFilter::Blue: return "b";
        case ColorFilter::Clear: return "y";
    }
    return "y";
}

// The units of the journal's columns, in its metadata and in session.json.
json quantities() {
    return {{"f", "BRDF, 1/sr"}, {"u", "standard uncertainty of f, 1/sr"}, {"angles", "deg"},
            {"exposure_us", "longest exposure merged, us"},
            {"t_s", "s since the session started"}};
}


}  // namespace

json Calibration::to_json() const {
    json j = {{"epoch", epoch},
              {"start_row", start_row},
              {"black_dn", black_dn},
              {"clip_code", clip_code},
              {"saturated_code", saturated_code},
              {"gain_dn_per_e", noise.gain_dn_per_e},
              {"dark_variance_dn2", noise.dark_variance_dn2}};
    json w = json::array();
    for (const WhiteBand& b : white)
        w.push_back({{"base_exposure_us", ladder_exposure_us(b.base_step)}, {"rate_dn_per_s", b.rate},
                     {"u_rate_dn_per_s", b.u_rate}});
    j["white"] = w;
    json d = json::object();
    for (const auto& [step, map] : darks)
        d[std::to_string(step)] = {{"exposure_us", map.exposure_us}, {"frames", map.frames}, {"mean_dn", map.mean_dn}};
    j["darks"] = d;
    return j;
}

Result<Calibration> Calibration::from_json(const json& j, size_t bands, size_t pixels) {
    try {
        Calibration c;
        c.epoch = j.at("epoch").get<int>();
        c.start_row = j.at("start_row").get<int64_t>();
        c.black_dn = j.at("black_dn").get<double>();
        c.clip_code = j.at("clip_code").get<double>();
        c.saturated_code = j.at("saturated_code").get<double>();
        c.noise.gain_dn_per_e = j.at("gain_dn_per_e").get<double>();
        c.noise.dark_variance_dn2 = j.at("dark_variance_dn2").get<double>();
        for (const json& w : j.at("white")) {
            WhiteBand b;
            b.base_step = ladder_step(w.at("base_exposure_us").get<double>());
            b.rate = w.at("rate_dn_per_s").get<double>();
            b.u_rate = w.at("u_rate_dn_per_s").get<double>();
            c.white.push_back(b);
        }
        for (const auto& [k, v] : j.at("darks").items()) {
            DarkMap m;
            m.exposure_us = v.at("exposure_us").get<double>();
            m.frames = v.at("frames").get<int>();
            m.mean_dn = v.at("mean_dn").get<std::vector<double>>();
            if (m.mean_dn.size() != pixels) throw std::runtime_error("dark map of the wrong size");
            c.darks[std::stoi(k)] = std::move(m);
        }
        if (c.white.size() != bands) throw std::runtime_error("white reference for the wrong number of bands");
        if (!(c.noise.gain_dn_per_e > 0) || !(c.saturated_code > c.black_dn))
            throw std::runtime_error("implausible noise model or levels");
        return c;
    } catch (const std::exception& e) {
        return unexpected(ErrorCode::Malformed, std::string("calibration: ") + e.what());
    }
}

Result<void> CaptureRun::open_session() {
    for (ColorFilter f : o_.filters) bands_.push_back(Band{band_name(f), 0});
    return o_.resume ? resume_session() : create_session();
}

Result<void> CaptureRun::create_session() {
    namespace fs = std::filesystem;
    const fs::path& dir = o_.session;
    std::error_code ec;
    if (fs::exists(dir, ec) && !fs::is_empty(dir, ec))
        return unexpected(ErrorCode::Io, dir.string() + ": session folder exists and is not empty (use --resume to continue it)");
    // Built beside the final name and renamed into place, so a run killed while creating
    // its session leaves either nothing or a complete, resumable session.
    fs::path partial = dir;
    partial += ".partial";
    fs::remove_all(partial, ec);
    fs::create_directories(partial, ec);
    if (ec) return unexpected(ErrorCode::Io, partial.string() + ": cannot create the session folder: " + ec.message());
    BRDFKIT_TRY(write_plan(plan_, partial / kSessionPlanName));
    json meta = {{"session", dir.filename().string()},
                 {"plan", kSessionPlanName},
                 {"plan_kind", plan_.kind},
                 {"positions", plan_.positions.size()},
                 {"instruments", inst_.describe()},
                 {"white_reflectance", o_.white_reflectance},
                 {"quantities", quantities()}};
    {
        auto j = SampleJournal::create(partial / kSessionJournalName, meta, bands_);
        if (!j) return j.error();
    }
    session_ = {{"format", "brdfkit-session v1"},
                {"plan", kSessionPlanName},
                {"journal", kSessionJournalName},
                {"plan_kind", plan_.kind},
                {"positions", plan_.positions.size()},
                {"unreachable", plan_.unreachable.size()},
                {"bands", json::array()},
                {"white_reflectance", o_.white_reflectance},
                {"white_reflectance_note", "calibration uncertainty of the white standard (< 1 % absolute) "
                                           "is a systematic common to the session and not in u"},
                {"window_px", o_.window_px},
                {"quantities", quantities()},
                {"metadata", o_.extra_metadata},
                {"epochs", json::array()},
                {"runs", json::array()}};
    for (const Band& b : bands_) session_["bands"].push_back(b.name);
    BRDFKIT_TRY(write_file_atomic(partial / kSessionFileName, session_.dump(1) + "\n"));
    fs::remove(dir, ec);  // an empty folder the user made
    fs::rename(partial, dir, ec);
    if (ec) return unexpected(ErrorCode::Io, dir.string() + ": cannot move the new session into place: " + ec.message());
    BRDFKIT_TRY(sync_parent_folder(dir));
    auto j = SampleJournal::open_append(dir / kSessionJournalName);
    if (!j) return j.error();
    journal_.emplace(std::move(*j));
    return {};
}

Result<void> CaptureRun::resume_session() {
    namespace fs = std::filesystem;
    const fs::path& dir = o_.session;
    const fs::path journal_path = dir / kSessionJournalName;
    auto text = read_file_bytes(dir / kSessionFileName, 64u << 20);
    if (!text) return unexpected(text.error().code, "cannot resume " + dir.string() + ": " + text.error().message);
    session_ = json::parse(*text, nullptr, false);
    if (session_.is_discarded() || !session_.is_object() || session_.value("format", "") != "brdfkit-session v1")
        return unexpected(ErrorCode::Malformed, (dir / kSessionFileName).string() + ": not a brdfkit session file");
    SampleReadReport report;
    SampleSet existing;
    auto j = SampleJournal::open_append(journal_path, &report, &existing);
    if (!j) return j.error();
    if (report.dropped_torn_row)
        kLog.warning(journal_path.string() + ": dropped a torn last row (" + report.torn_row_reason +
                     "); that geometry is measured again");
    if (j->bands() != bands_)
        return unexpected(ErrorCode::InvalidArgument, journal_path.string() + ": the journal's bands differ from this run's");
    BRDFKIT_TRY(adopt_journal_rows(existing, journal_path));
    journal_.emplace(std::move(*j));
    s_.already_done = int64_t(done_.size());
    // The last epoch's calibration stays in force if the re-check agrees.
    if (session_.contains("calibration")) {
        auto c = Calibration::from_json(session_["calibration"], bands_.size(), size_t(o_.window_px * o_.window_px));
        if (c) {
            cal_ = std::move(*c);
            have_cal_ = true;
            need_recheck_ = true;
        } else {
            kLog.warning((dir / kSessionFileName).string() + ": " + c.error().message + "; calibrating anew");
        }
    }
    return {};
}

Result<void> CaptureRun::adopt_journal_rows(const SampleSet& existing, const std::filesystem::path& journal_path) {
    for (const Sample& smp : existing.samples) {
        if (smp.index < 0 || size_t(smp.index) >= plan_.positions.size())
            return unexpected(ErrorCode::InvalidArgument, journal_path.string() + ": row index " +
                                                              std::to_string(smp.index) + " is not in the plan");
        const DirectionPair<double>& d = plan_.positions[size_t(smp.index)].dirs;
        if (std::abs(smp.theta_i_deg - spherical_theta(d.wi) / kRadPerDeg) > 1e-4 ||
            std::abs(smp.theta_o_deg - spherical_theta(d.wo) / kRadPerDeg) > 1e-4)
            return unexpected(ErrorCode::InvalidArgument, journal_path.string() + ": row " +
                                                              std::to_string(smp.index) +
                                                              " does not match the plan's geometry");
        if (!done_.insert(smp.index).second)
            return unexpected(ErrorCode::Malformed,
                              journal_path.string() + ": row " + std::to_string(smp.index) + " appears twice");
        session_t_offset_ = std::max(session_t_offset_, std::isfinite(smp.t_s) ? smp.t_s : 0.0);
    }
    return {};
}

Result<void> CaptureRun::start_run_record() {
    session_["devices"] = devices_;
    run_index_ = int(session_["runs"].size());
    session_["runs"].push_back({{"resume", o_.resume}, {"already_done", s_.already_done}, {"status", "running"}});
    return save_session();
}

Result<void> CaptureRun::save_session() {
    if (have_cal_) session_["calibration"] = cal_.to_json();
    json& run = session_["runs"][size_t(run_index_)];
    run["measured"] = s_.measured;
    run["retries"] = s_.retries;
    run["reconnects"] = s_.reconnects;
    run["faults"] = s_.faults;
    // A full disk (ENOSPC) or a file-size limit (EFBIG) fails with Io, which the runner does not
    // retry. write_file_atomic leaves the previous session.json in place.
    return write_file_atomic(o_.session / kSessionFileName, session_.dump(1) + "\n");
}

}  // namespace brdfkit::internal
