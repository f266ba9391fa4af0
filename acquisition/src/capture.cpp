// capture.cpp — the capture runner's row loop (capture.h): the bench's state (filter, changer,
// shutter, window), exposure brackets, one geometry's measurement, and recovery from device
// faults. The session folder is capture_session.cpp's, the calibration capture_calibration.cpp's.
#include "capture_run.h"

#include <brdfkit/core/angles.h>
#include <brdfkit/core/hash.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/vec.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace brdfkit::internal {

namespace {

constexpr Logger kLog("capture");

// What the runner does about a failed step of a geometry, decided by what happened.
enum class Recovery { Retry, Reconnect, Rehome, Stop };

Recovery classify(const Error& e) {
    switch (e.code) {
        // An exchange with a device failed (a stall, a garbled or lost reply, a refused GenCP
        // status); the device itself is fine: ask again.
        case ErrorCode::Timeout:
        case ErrorCode::Protocol:
        case ErrorCode::Transfer:
        case ErrorCode::Unsupported: return Recovery::Retry;
        // Unplugged: drop both handles and re-enumerate.
        case ErrorCode::NotConnected: return Recovery::Reconnect;
        // A stage lost its position, or the references moved under a measurement: re-home, then
        // redo the geometry from its move (a calibration that failed is measured anew).
        case ErrorCode::MechanicalFault:
        case ErrorCode::Calibration: return Recovery::Rehome;
        // Io (a full disk, a refused write or a USB permission), a cancel, the caller's or the
        // input's errors: no retry, re-homing or reconnect fixes them.
        default: return Recovery::Stop;
    }
}

}  // namespace

uint64_t key_of(std::initializer_list<uint64_t> parts) {
    uint64_t h = 0x243F6A8885A308D3ull;
    for (uint64_t p : parts) h = hash_combine(h, p);
    return h;
}

// ---------------------------------------------------------------------------------------------
// The bench

Result<void> CaptureRun::set_up_bench() {
    if (!gonio_ || !camera_) BRDFKIT_TRY(connect());
    auto pose = gonio_->kinematics().inverse(white_dirs_, {}, AzimuthMode::Isotropic);
    if (!pose) return unexpected(ErrorCode::InvalidArgument, "white reference geometry: " + pose.error().message);
    white_pose_ = *pose;
    return {};
}

// The exposure the camera applied for a ladder step, as it reported it (a camera rounds to its
// increment: docs/camera.md, "Cameras through Aravis"); the ladder's value before any frame.
double CaptureRun::exposure_of(int step) const {
    const auto it = applied_exposure_us_.find(step);
    return it != applied_exposure_us_.end() ? it->second : ladder_exposure_us(step);
}

Result<void> CaptureRun::connect() {
    filter_.reset();
    applied_exposure_us_.clear();
    slot_.reset();
    shutter_.reset();
    window_ = 0;
    auto g = inst_.open_gonio();
    if (!g) return g.error();
    gonio_.emplace(std::move(*g));
    auto id = gonio_->identify();
    if (!id) return id.error();
    auto c = inst_.open_camera();
    if (!c) return c.error();
    camera_ = std::move(*c);
    devices_ = {{"gonio", id->to_string()}, {"camera", camera_->identify().to_string()}};
    if (journal_) session_["devices"] = devices_;
    kLog.info("gonio " + id->to_string() + ", camera " + camera_->identify().to_string());
    BRDFKIT_TRY(camera_->set_pixel_format(PixelFormat::Mono12));
    BRDFKIT_TRY(camera_->set_gain_db(0));
    BRDFKIT_TRY(rehome());
    return {};
}

Result<void> CaptureRun::reconnect() {
    ++s_.reconnects;
    if (s_.reconnects > o_.max_reconnects)
        return unexpected(ErrorCode::NotConnected, "gave up after " + std::to_string(o_.max_reconnects) + " reconnects");
    kLog.warning("a device went away; dropping both handles and re-enumerating");
    collect_camera_stats();
    if (camera_) camera_->close();
    if (gonio_) gonio_->close();
    camera_.reset();
    gonio_.reset();
    BRDFKIT_TRY(connect());
    need_recheck_ = have_cal_;
    return {};
}

Result<void> CaptureRun::rehome() {
    BRDFKIT_TRY(gonio_->home());
    auto p = gonio_->position();
    if (!p) return p.error();
    return {};
}

Result<void> CaptureRun::set_window(int side) {
    if (window_ == side) return {};
    const CameraIdentity& id = camera_->identify();
    if (side > id.sensor_width || side > id.sensor_height)
        return unexpected(ErrorCode::InvalidArgument, camera_->describe() + ": a " + std::to_string(side) +
                                                          " px window does not fit the sensor");
    window_ = 0;
    if (camera_->acquiring()) BRDFKIT_TRY(camera_->stop_acquisition());
    BRDFKIT_TRY(camera_->set_roi({side, side, (id.sensor_width - side) / 2, (id.sensor_height - side) / 2}));
    window_ = side;
    return {};
}

Result<void> CaptureRun::grab(int step, uint64_t key, std::vector<uint16_t>& codes) {
    // A frame lost on the stream (partial, garbled, stalled) is taken again: the camera driver has
    // resynchronised the stream, and nothing else on the bench changed.
    return transient(
        "frame",
        [&]() -> Result<void> {
            if (window_ == 0) BRDFKIT_TRY(set_window(o_.window_px));  // unknown after a failure
            BRDFKIT_TRY(camera_->set_exposure_us(ladder_exposure_us(step)));
            if (!applied_exposure_us_.count(step)) {
                auto applied = camera_->exposure_us();
                if (!applied) return applied.error();
                applied_exposure_us_[step] = *applied;
            }
            inst_.key_measurement(key);
            Frame frame;
            BRDFKIT_TRY(camera_->grab(frame));
            if (frame.width * frame.height != window_ * window_)
                return unexpected(ErrorCode::Protocol, camera_->describe() + ": frame of " +
                                                           std::to_string(frame.width) + "x" +
                                                           std::to_string(frame.height) + ", expected the " +
                                                           std::to_string(window_) + " px window");
            codes = std::move(frame.pixels);
            return {};
        },
        /*forget=*/false);
}

Result<void> CaptureRun::grab_clean(int step, uint64_t key, std::vector<uint16_t>& codes) {
    const double limit = cal_.saturated_code > 0 ? cal_.saturated_code : 4000;  // 12-bit, before the clip is known
    for (uint64_t attempt = 0;; ++attempt) {
        BRDFKIT_TRY(grab(step, attempt == 0 ? key : hash_combine(key, attempt), codes));
        if (*std::max_element(codes.begin(), codes.end()) < limit || attempt == 3) return {};
        ++s_.saturation_glitches;
    }
}

Result<void> CaptureRun::use_filter(size_t band) {
    if (filter_ == band) return {};
    filter_.reset();  // unknown until the wheel confirms (a failed move may have turned it)
    BRDFKIT_TRY(camera_->set_filter(o_.filters[band]));
    filter_ = band;
    return {};
}

Result<void> CaptureRun::use_slot(SampleSlot slot) {
    if (slot_ == slot) return {};
    slot_.reset();
    BRDFKIT_TRY(gonio_->select_slot(slot));
    slot_ = slot;
    return {};
}

Result<void> CaptureRun::shutter(bool open) {
    if (shutter_ == open) return {};
    shutter_.reset();
    BRDFKIT_TRY(gonio_->set_shutter(open));
    shutter_ = open;
    return {};
}


// ---------------------------------------------------------------------------------------------
// Measurement

Result<MergedSignal> CaptureRun::bracket(size_t band, int64_t row) {
    BRDFKIT_TRY(use_filter(band));
    const int max_step = ladder_step(o_.max_exposure_us) - (ladder_exposure_us(ladder_step(o_.max_exposure_us)) >
                                                                    o_.max_exposure_us + 0.5 ? 1 : 0);
    const double range = cal_.usable_range();
    int step = std::min(cal_.white[band].base_step, max_step);
    std::vector<std::vector<uint16_t>> kept;
    std::vector<int> kept_steps;
    std::vector<std::vector<uint16_t>> saturated_frames;
    std::vector<int> saturated_steps;
    std::set<int> saturated_at, suspect;
    std::map<int, int> repeats;
    BRDFKIT_TRY(use_slot(SampleSlot::Sample));
    for (int iteration = 0; iteration < 4 * kExposureSteps; ++iteration) {
        auto d = dark(step);
        if (!d) return d.error();
        BRDFKIT_TRY(shutter(true));  // no-op unless darks were just taken or the state is unknown
        std::vector<uint16_t> codes;
        const int repeat = repeats[step]++;
        BRDFKIT_TRY(grab(step, key_of({kKeySample, uint64_t(row), band, uint64_t(step), uint64_t(repeat)}), codes));
        const bool saturated = *std::max_element(codes.begin(), codes.end()) >= cal_.saturated_code;
        if (saturated) {
            // Confirm a saturation before believing it: one full-scale frame may be a glitch.
            if (suspect.insert(step).second) continue;
            saturated_at.insert(step);
            saturated_frames.push_back(std::move(codes));
            saturated_steps.push_back(step);
            if (step == 0) break;
            --step;
            continue;
        }
        if (suspect.erase(step) && !saturated_at.count(step)) ++s_.saturation_glitches;
        double peak = 0;
        for (size_t i = 0; i < codes.size(); ++i) peak = std::max(peak, double(codes[i]) - (*d)->mean_dn[i]);
        kept.push_back(std::move(codes));
        kept_steps.push_back(step);
        if (peak * 4 < kUsableFill * range && step + 1 <= max_step && !saturated_at.count(step + 1) &&
            std::find(kept_steps.begin(), kept_steps.end(), step + 1) == kept_steps.end()) {
            ++step;
            continue;
        }
        break;
    }
    std::vector<BracketFrame> frames;
    const auto& source = kept.empty() ? saturated_frames : kept;
    const auto& steps = kept.empty() ? saturated_steps : kept_steps;
    for (size_t i = 0; i < source.size(); ++i)
        frames.push_back({exposure_of(steps[i]), source[i], &cal_.darks.at(steps[i])});
    if (frames.empty()) return unexpected(ErrorCode::Protocol, camera_->describe() + ": no usable frame");
    MergeLimits limits{cal_.saturated_code, 20};
    return merge_brackets(frames, cal_.noise, limits, cal_.black_dn);
}

Result<Sample> CaptureRun::measure(int64_t row) {
    const PlannedGeometry& g = plan_.positions[size_t(row)];
    BRDFKIT_TRY(transient("changing to the sample", [&] { return use_slot(SampleSlot::Sample); }));
    BRDFKIT_TRY(transient("moving", [&] { return gonio_->move_to(g.pose); }));
    BRDFKIT_TRY(transient("dark check", [&] { return monitor_dark(row, 0); }));
    Sample smp;
    smp.index = row;
    const Vec3d wi = normalize(g.dirs.wi), wo = normalize(g.dirs.wo);
    smp.theta_i_deg = spherical_theta(wi) / kRadPerDeg;
    smp.phi_i_deg = spherical_phi(wi) / kRadPerDeg;
    smp.theta_o_deg = spherical_theta(wo) / kRadPerDeg;
    smp.phi_o_deg = spherical_phi(wo) / kRadPerDeg;
    fill_specular_coords(smp);
    smp.f.assign(bands_.size(), 0);
    smp.u.assign(bands_.size(), 0);
    smp.exposure_us = 0;
    const double cos_white = normalize(white_dirs_.wi).z;
    // The black level is checked again after the exposures: a drift that began during them would
    // bias every band of this geometry by the darks subtracted, so the geometry is measured again
    // with the new darks. A level that keeps moving is a device fault the caller handles.
    constexpr uint64_t kMaxDarkRedos = 3;
    for (uint64_t check = 1;; ++check) {
        smp.exposure_us = 0;
        smp.saturated = false;
        // Serpentine band order: the filter wheel does not swing back between geometries.
        for (size_t k = 0; k < bands_.size(); ++k) {
            const size_t band = (row % 2 == 0) ? k : bands_.size() - 1 - k;
            auto m = transient("exposure bracket", [&] { return bracket(band, row); });
            if (!m) return m.error();
            const BrdfValue v = absolute_brdf(m->rate_dn_per_s, m->u_rate, cal_.white[band].rate,
                                              cal_.white[band].u_rate, o_.white_reflectance, cos_white, wi.z);
            smp.f[band] = v.f;
            smp.u[band] = v.u;
            smp.exposure_us = std::max(smp.exposure_us, m->exposure_us);
            smp.saturated = smp.saturated || m->saturated;
        }
        auto moved = transient("dark check", [&] { return monitor_dark(row, check); });
        if (!moved) return moved.error();
        if (!*moved) break;
        if (check >= kMaxDarkRedos)
            return unexpected(ErrorCode::Calibration,
                              camera_->describe() + ": the black level moved during the exposures of " +
                                  std::to_string(kMaxDarkRedos) + " attempts at row " + std::to_string(row));
        kLog.warning("row " + std::to_string(row) + ": the black level moved during its exposures; measuring it again");
    }
    smp.t_s = inst_.now_s() - t0_ + session_t_offset_;
    return smp;
}

// ---------------------------------------------------------------------------------------------
// Recovery and the row loop

template <class Step>
auto CaptureRun::transient(const char* what, Step&& step, bool forget) -> decltype(step()) {
    for (int attempt = 1;; ++attempt) {
        auto r = step();
        if (r || attempt >= o_.max_attempts || classify(r.error()) != Recovery::Retry) return r;
        ++s_.faults[to_string(r.error().code)];
        ++s_.retries;
        kLog.warning(std::string(what) + " (attempt " + std::to_string(attempt) + "): " + r.error().message);
        if (forget) forget_device_state();
        inst_.wait_s(o_.backoff_s * std::pow(2.0, attempt - 1));
    }
}

template <class Step>
Result<void> CaptureRun::with_recovery(const std::string& what, Step&& step) {
    Error last;
    for (int attempt = 1; attempt <= o_.max_attempts; ++attempt) {
        Result<void> r = step();
        if (r) return {};
        last = r.error();
        const Recovery how = classify(last);
        if (how == Recovery::Stop) return last;
        ++s_.faults[to_string(last.code)];
        kLog.warning(what + " (attempt " + std::to_string(attempt) + " of " + std::to_string(o_.max_attempts) +
                     "): " + last.message);
        if (attempt == o_.max_attempts) break;
        ++s_.retries;
        forget_device_state();
        Result<void> fix;
        switch (how) {
            case Recovery::Reconnect: fix = reconnect(); break;
            case Recovery::Rehome:
                ++s_.rehomes;
                fix = rehome();
                break;
            default: inst_.wait_s(o_.backoff_s * std::pow(2.0, attempt - 1)); break;
        }
        // A fix that itself fails is one more fault: a lost device during re-homing reconnects.
        for (int fix_attempt = 0; !fix && fix_attempt < o_.max_attempts; ++fix_attempt) {
            const Recovery again = classify(fix.error());
            if (again == Recovery::Stop) return fix.error();
            ++s_.faults[to_string(fix.error().code)];
            kLog.warning("recovery: " + fix.error().message);
            inst_.wait_s(o_.backoff_s * std::pow(2.0, fix_attempt));
            fix = again == Recovery::Reconnect ? reconnect() : (gonio_ && gonio_->connected() ? rehome() : reconnect());
        }
        if (!fix) return fix.error();
    }
    return Error{last.code, last.message + " (still failing after " + std::to_string(o_.max_attempts) + " attempts)"};
}

void CaptureRun::report_progress() {
    if (!o_.progress) return;
    Progress p;
    p.stage = inst_.simulated() ? "capture (simulated time)" : "capture";
    p.done = int64_t(done_.size());
    p.total = int64_t(plan_.positions.size());
    p.elapsed_s = inst_.now_s() - t0_;
    p.resumed_from = s_.already_done;
    o_.progress(p);
}

Error CaptureRun::stopped(const Error& cause, int64_t row) {
    if (!journal_) return Error{cause.code, "capture could not start: " + cause.message};
    std::string where = row >= 0 ? "at plan row " + std::to_string(row) + " (" + plan_.positions[size_t(row)].label + ")"
                                 : "while connecting";
    Error e{cause.code, "capture stopped " + where + ": " + cause.message + "; " + std::to_string(done_.size()) + " of " +
                            std::to_string(plan_.positions.size()) + " rows are journaled in " +
                            s_.journal.string() + "; continue with --resume"};
    session_["runs"][size_t(run_index_)]["status"] = "stopped";
    session_["runs"][size_t(run_index_)]["error"] = e.message;
    (void)save_session();
    return e;
}

Result<void> CaptureRun::check_options() const {
    if (o_.filters.empty() || o_.window_px < 4 || o_.noise_window_px < o_.window_px || o_.dark_frames < 1 ||
        o_.white_frames < 1 || o_.max_attempts < 1 || !(o_.white_reflectance > 0 && o_.white_reflectance <= 1))
        return unexpected(ErrorCode::InvalidArgument, "capture options outside their domain");
    if (plan_.positions.empty()) return unexpected(ErrorCode::InvalidArgument, "the plan has no reachable positions");
    return {};
}

// One plan row, from its epoch's calibration (or re-check) to its journal row.
Result<void> CaptureRun::measure_row(int64_t row) {
    if (!have_cal_ || epoch_of(row) != cal_.epoch) {
        BRDFKIT_TRY(calibrate(row));
    } else if (need_recheck_) {
        auto ok = recheck(row);
        if (!ok) return ok.error();
        if (!*ok) BRDFKIT_TRY(calibrate(row));
    }
    auto smp = measure(row);
    if (!smp) return smp.error();
    BRDFKIT_TRY(journal_->append(*smp));  // Io (a full disk) stops the run: no retry can fix it
    done_.insert(row);
    ++s_.measured;
    if (smp->saturated) ++s_.saturated;
    s_.motor_s += plan_.positions[size_t(row)].move_s;
    return {};
}

Result<void> CaptureRun::run() {
    BRDFKIT_TRY(check_options());
    s_.planned = int64_t(plan_.positions.size());
    s_.journal = o_.session / kSessionJournalName;
    t0_ = inst_.now_s();
    white_dirs_ = {spherical_direction(o_.white_theta_i_deg * kRadPerDeg, 0.0),
                   spherical_direction(o_.white_theta_o_deg * kRadPerDeg, o_.white_phi_o_deg * kRadPerDeg)};

    // Devices first: a run that finds no instrument leaves no session folder behind.
    if (auto r = with_recovery("connecting", [&] { return set_up_bench(); }); !r) return stopped(r.error(), -1);
    if (auto r = open_session(); !r) return r.error();
    if (auto r = start_run_record(); !r)  // the session exists; only session.json could not be written
        return Error{r.error().code,
                     "capture stopped before its first row: " + r.error().message + "; continue with --resume"};

    report_progress();
    for (size_t i = 0; i < plan_.positions.size(); ++i) {
        const int64_t row = int64_t(i);
        if (done_.count(row)) continue;
        if (o_.cancel && o_.cancel->load()) return stopped(Error{ErrorCode::Cancelled, "cancelled by the user"}, row);
        if (auto r = with_recovery("row " + std::to_string(row) + " (" + plan_.positions[i].label + ")",
                                   [&] { return measure_row(row); });
            !r)
            return stopped(r.error(), row);
        report_progress();
        // Cheap relative to a geometry (one small JSON file), and keeps the run record current.
        if (s_.measured % 25 == 0) (void)save_session();
    }
    return finish_run();
}

void CaptureRun::collect_camera_stats() {
    if (!camera_) return;
    const CameraStats& c = camera_->stats();
    CameraStats& t = s_.camera;
    t.frames += c.frames;
    t.partial_frames += c.partial_frames;
    t.lost_frames += c.lost_frames;
    t.stream_errors += c.stream_errors;
    t.control_retries += c.control_retries;
    t.pending_acks += c.pending_acks;
}

Result<void> CaptureRun::finish_run() {
    if (gonio_) (void)gonio_->set_shutter(false);
    s_.complete = done_.size() == plan_.positions.size();
    session_["runs"][size_t(run_index_)]["status"] = s_.complete ? "complete" : "incomplete";
    if (auto r = save_session(); !r) {
        // Every row is journaled; only the run record could not be written.
        return Error{r.error().code, r.error().message + " (the journal " + s_.journal.string() + " holds " +
                                        std::to_string(done_.size()) + " of " +
                                        std::to_string(plan_.positions.size()) + " rows)"};
    }
    return {};
}

}  // namespace brdfkit::internal

namespace brdfkit {

std::string CaptureSummary::to_string() const {
    std::ostringstream s;
    s << measured << " rows measured";
    if (already_done) s << " (" << already_done << " were already in the journal)";
    s << " of " << planned << "; " << (complete ? "complete" : "incomplete");
    if (saturated) s << "; " << saturated << " saturated even at 10 us (lower bounds)";
    s << "; " << epochs << " calibration epoch(s)";
    if (rechecks) s << ", " << rechecks << " reference re-check(s)";
    if (retries) s << "; " << retries << " retries";
    if (reconnects) s << ", " << reconnects << " reconnect(s)";
    if (rehomes) s << ", " << rehomes << " re-homing(s)";
    if (saturation_glitches) s << ", " << saturation_glitches << " saturated frame(s) that did not repeat dropped";
    if (dark_refreshes) s << ", " << dark_refreshes << " dark refresh(es)";
    if (camera.partial_frames || camera.lost_frames || camera.stream_errors || camera.control_retries)
        s << "; camera " << camera.to_string();
    s << "; " << duration_s << " s";
    return s.str();
}

Result<CaptureSummary> run_capture(Instruments& instruments, const MeasurementPlan& plan,
                                   const CaptureOptions& options, CaptureSummary* summary) {
    CaptureSummary local;
    CaptureSummary& s = summary ? *summary : local;
    s = CaptureSummary{};
    const double start = instruments.now_s();
    internal::CaptureRun run(instruments, plan, options, s);
    auto r = run.run();
    run.collect_camera_stats();
    s.duration_s = instruments.now_s() - start;
    if (!r) return r.error();
    return s;
}

Result<MeasurementPlan> read_session_plan(const std::filesystem::path& session, const GonioKinematics& kinematics,
                                          const PlanMotion& motion) {
    return read_plan(session / kSessionPlanName, kinematics, motion);
}

}  // namespace brdfkit
