#include <brdfkit/acquisition/capture.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/hash.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/sample_set.h>

#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>
#include <sstream>

namespace brdfkit {

namespace {

constexpr Logger kLog("capture");
using json = nlohmann::json;

constexpr double kUsableFill = 0.8;    // step up only while the brightest pixel stays below this at 4×
constexpr double kBaseWhiteFill = 0.7; // the white tile's fill at a band's base exposure
constexpr double kSaturationMargin = 0.9;  // usable range: this fraction of (clip − black)

const char* band_name(ColorFilter f) {
    switch (f) {
        case ColorFilter::Red: return "r";
        case ColorFilter::Green: return "g";
        case ColorFilter::Blue: return "b";
        case ColorFilter::Clear: return "y";
    }
    return "y";
}

// Measurement keys for the simulated bench's reproducible noise.
uint64_t key_of(std::initializer_list<uint64_t> parts) {
    uint64_t h = 0x243F6A8885A308D3ull;
    for (uint64_t p : parts) h = hash_combine(h, p);
    return h;
}
enum KeyKind : uint64_t {
    kKeySample = 1, kKeyMonitor, kKeyDark, kKeyRamp, kKeyProbe, kKeyPtc, kKeyWhite, kKeyCheck, kKeyCalibrationDark
};

struct WhiteBand {
    int base_step = 0;
    double rate = 0, u_rate = 0;  // DN/s
};

struct Calibration {
    int epoch = 0;
    int64_t start_row = 0;
    double black_dn = 0;         // window mean of the 10 µs dark
    double clip_code = 0;        // the code saturated pixels pile up at
    double saturated_code = 0;   // codes at or above are saturated (kSaturationMargin below clip)
    NoiseModel noise;
    std::vector<WhiteBand> white;           // per band
    std::map<int, DarkMap> darks;           // ladder step → dark map (analysis window)

    double usable_range() const { return saturated_code - black_dn; }

    json to_json() const {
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

    static Result<Calibration> from_json(const json& j, size_t bands, size_t pixels) {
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
};

// fsync of a folder, so a rename inside it survives a power cut.
Result<void> sync_directory(const std::filesystem::path& dir) {
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
    if (fd < 0) return unexpected(ErrorCode::Io, dir.string() + ": cannot open the folder to sync it");
    const int r = ::fsync(fd);
    ::close(fd);
    if (r != 0) return unexpected(ErrorCode::Io, dir.string() + ": fsync of the folder failed");
    return {};
}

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

class CaptureRun {
  public:
    CaptureRun(Instruments& instruments, const MeasurementPlan& plan, const CaptureOptions& options,
               CaptureSummary& summary)
        : inst_(instruments), plan_(plan), o_(options), s_(summary) {}

    Result<void> run();

  private:
    // --- session ---
    Result<void> open_session();
    // Adds this run to session.json's "runs" and writes it.
    Result<void> start_run_record();
    Result<void> save_session();
    // --- devices ---
    Result<void> connect();
    Result<void> reconnect();
    Result<void> rehome();
    Result<void> set_window(int side);
    Result<void> grab(int step, uint64_t key, std::vector<uint16_t>& codes);
    // For frames that must not clip (darks, photon transfer): a saturated one is a glitch and is
    // taken again, up to three times (then it is returned as it is, for the caller to judge).
    Result<void> grab_clean(int step, uint64_t key, std::vector<uint16_t>& codes);
    Result<void> use_filter(size_t band);
    Result<void> use_slot(SampleSlot slot);
    Result<void> shutter(bool open);
    // --- calibration ---
    Result<void> calibrate(int64_t row);
    Result<bool> recheck(int64_t row);
    Result<const DarkMap*> dark(int step);
    Result<void> measure_darks(int step);
    Result<MergedSignal> white_signal(size_t band, uint64_t key_kind, uint64_t key_extra);
    Result<bool> monitor_dark(int64_t row, uint64_t check);
    // A shortest-exposure dark frame's mean against the epoch's dark map, and whether that shift
    // is beyond the frame's noise (6 σ, at least 0.5 DN).
    double black_shift(const std::vector<uint16_t>& codes) const;
    bool black_moved(const std::vector<uint16_t>& codes) const;
    // --- measurement ---
    Result<MergedSignal> bracket(size_t band, int64_t row);
    Result<Sample> measure(int64_t row);
    template <class Step> Result<void> with_recovery(const std::string& what, Step&& step);
    // Retries one step of a geometry on transient errors (timeouts, garbled replies, stalls,
    // partial frames) with backoff; anything else goes up to with_recovery, which redoes the row.
    // `forget`: after a failure, treat the bench's state (filter, changer, shutter, ROI) as unknown.
    template <class Step> auto transient(const char* what, Step&& step, bool forget = true) -> decltype(step());
    // After a failed command the device may or may not have acted on it.
    void forget_device_state() {
        filter_.reset();
        slot_.reset();
        shutter_.reset();
        window_ = 0;
    }
    int epoch_of(int64_t row) const { return int(row / std::max(o_.reference_every, 1)); }
    void report_progress();
    Error stopped(const Error& cause, int64_t row);

    Instruments& inst_;
    const MeasurementPlan& plan_;
    const CaptureOptions& o_;
    CaptureSummary& s_;

    std::optional<Gonio> gonio_;
    std::optional<Camera> camera_;
    std::optional<SampleJournal> journal_;
    json session_ = json::object();
    json devices_ = json::object();
    std::vector<Band> bands_;
    std::set<int64_t> done_;
    Calibration cal_;
    bool have_cal_ = false;
    bool need_recheck_ = false;
    int window_ = 0;
    std::optional<size_t> filter_;
    std::optional<SampleSlot> slot_;
    std::optional<bool> shutter_;
    DirectionPair<double> white_dirs_;
    GonioPose white_pose_;
    double t0_ = 0, session_t_offset_ = 0;
    int run_index_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Session

Result<void> CaptureRun::open_session() {
    namespace fs = std::filesystem;
    const fs::path& dir = o_.session;
    const fs::path journal_path = dir / kSessionJournalName;
    std::error_code ec;
    for (ColorFilter f : o_.filters) bands_.push_back(Band{band_name(f), 0});
    if (!o_.resume) {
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
        const json quantities = {{"f", "BRDF, 1/sr"}, {"u", "standard uncertainty of f, 1/sr"}, {"angles", "deg"},
                                 {"exposure_us", "longest exposure merged, us"},
                                 {"t_s", "s since the session started"}};
        json meta = {{"session", dir.filename().string()},
                     {"plan", kSessionPlanName},
                     {"plan_kind", plan_.kind},
                     {"positions", plan_.positions.size()},
                     {"instruments", inst_.describe()},
                     {"white_reflectance", o_.white_reflectance},
                     {"quantities", quantities}};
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
                    {"quantities", quantities},
                    {"metadata", o_.extra_metadata},
                    {"epochs", json::array()},
                    {"runs", json::array()}};
        for (const Band& b : bands_) session_["bands"].push_back(b.name);
        BRDFKIT_TRY(write_file_atomic(partial / kSessionFileName, session_.dump(1) + "\n"));
        fs::remove(dir, ec);  // an empty folder the user made
        fs::rename(partial, dir, ec);
        if (ec) return unexpected(ErrorCode::Io, dir.string() + ": cannot move the new session into place: " + ec.message());
        BRDFKIT_TRY(sync_directory(dir.parent_path().empty() ? fs::path(".") : dir.parent_path()));
        auto j = SampleJournal::open_append(journal_path);
        if (!j) return j.error();
        journal_.emplace(std::move(*j));
    } else {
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

// ---------------------------------------------------------------------------------------------
// Devices

Result<void> CaptureRun::connect() {
    filter_.reset();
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
    camera_.emplace(std::move(*c));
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
// Calibration

Result<void> CaptureRun::measure_darks(int step) {
    BRDFKIT_TRY(set_window(o_.window_px));
    BRDFKIT_TRY(shutter(false));
    std::vector<std::vector<uint16_t>> frames(size_t(std::max(o_.dark_frames, 1)));
    for (size_t i = 0; i < frames.size(); ++i)
        BRDFKIT_TRY(grab_clean(
            step, key_of({kKeyDark, uint64_t(cal_.epoch), uint64_t(step), i, uint64_t(s_.dark_refreshes)}), frames[i]));
    auto m = average_dark(frames, ladder_exposure_us(step));
    if (!m) return m.error();
    cal_.darks[step] = std::move(*m);
    return {};
}

Result<const DarkMap*> CaptureRun::dark(int step) {
    if (!cal_.darks.count(step)) {
        const bool was_open = shutter_.value_or(false);
        BRDFKIT_TRY(measure_darks(step));
        if (was_open) BRDFKIT_TRY(shutter(true));
    }
    return &cal_.darks.at(step);
}

Result<MergedSignal> CaptureRun::white_signal(size_t band, uint64_t key_kind, uint64_t key_extra) {
    BRDFKIT_TRY(use_filter(band));
    const int step = cal_.white[band].base_step;
    auto d = dark(step);
    if (!d) return d.error();
    BRDFKIT_TRY(shutter(true));
    std::vector<std::vector<uint16_t>> frames(size_t(std::max(o_.white_frames, 1)));
    std::vector<BracketFrame> bf;
    for (size_t i = 0; i < frames.size(); ++i) {
        BRDFKIT_TRY(grab(step, key_of({key_kind, uint64_t(cal_.epoch), band, i, key_extra}), frames[i]));
        bf.push_back({ladder_exposure_us(step), frames[i], *d});
    }
    MergeLimits limits{cal_.saturated_code, 0};
    auto m = merge_brackets(bf, cal_.noise, limits, cal_.black_dn);
    if (!m) return m.error();
    if (m->saturated)
        return unexpected(ErrorCode::Calibration,
                          camera_->describe() + ": the white reference saturates at its base exposure");
    return m;
}

Result<void> CaptureRun::calibrate(int64_t row) {
    Calibration c;
    c.epoch = epoch_of(row);
    c.start_row = row;
    c.white.resize(bands_.size());
    cal_ = std::move(c);
    have_cal_ = false;
    BRDFKIT_TRY(use_slot(SampleSlot::WhiteReference));
    auto reached = gonio_->move_to(white_pose_);
    if (!reached) return reached.error();
    BRDFKIT_TRY(set_window(o_.window_px));
    BRDFKIT_TRY(use_filter(0));

    // Black level and dark noise at the shortest exposure.
    BRDFKIT_TRY(measure_darks(0));
    cal_.black_dn = cal_.darks[0].window_mean_dn();

    // Clipping level: ramp the exposure on the white tile until two successive frames are pinned
    // at the same code (a single full-scale frame may be a glitch). The band's rate then comes
    // from the longest ramp frame without a saturated pixel.
    BRDFKIT_TRY(shutter(true));
    std::vector<uint16_t> codes;
    struct RampFrame {
        int step;
        double mean_signal, max_code;
    };
    std::vector<RampFrame> ramp;
    double pinned_code = -1;
    int pinned_steps = 0;
    for (int step = 0; step < kExposureSteps && pinned_steps < 2; ++step) {
        BRDFKIT_TRY(grab(step, key_of({kKeyRamp, uint64_t(cal_.epoch), uint64_t(step)}), codes));
        const auto [lo, hi] = std::minmax_element(codes.begin(), codes.end());
        const double mean = mean_code(codes);
        if (*hi - *lo <= 2 && mean > cal_.black_dn + 100) {
            pinned_steps = pinned_steps > 0 && std::abs(mean - pinned_code) <= 2 ? pinned_steps + 1 : 1;
            pinned_code = mean;
            continue;
        }
        pinned_steps = 0;
        ramp.push_back({step, mean - cal_.black_dn, double(*hi)});
    }
    if (pinned_steps < 2)
        return unexpected(ErrorCode::Calibration,
                          camera_->describe() +
                              ": the white reference does not reach saturation (lamp off? sample changer?)");
    cal_.clip_code = pinned_code;
    cal_.saturated_code = cal_.black_dn + kSaturationMargin * (cal_.clip_code - cal_.black_dn);
    const double range = cal_.usable_range();
    double best_rate = 0;
    for (const RampFrame& f : ramp)
        if (f.max_code < cal_.saturated_code && f.mean_signal > 0)
            best_rate = f.mean_signal / (ladder_exposure_us(f.step) * 1e-6);
    if (!(best_rate > 0))
        return unexpected(ErrorCode::Calibration,
                          camera_->describe() + ": the white reference gives no signal below saturation");

    // Base exposure per band: the longest ladder step with the white tile at ≤ 70 % of the range.
    auto base_for = [&](double rate) {
        int best = 0;
        for (int step = 0; step < kExposureSteps; ++step)
            if (rate * ladder_exposure_us(step) * 1e-6 <= kBaseWhiteFill * range) best = step;
        return best;
    };
    cal_.white[0].base_step = base_for(best_rate);
    for (size_t b = 1; b < bands_.size(); ++b) {
        BRDFKIT_TRY(use_filter(b));
        BRDFKIT_TRY(grab_clean(cal_.white[0].base_step, key_of({kKeyProbe, uint64_t(cal_.epoch), b}), codes));
        double rate = (mean_code(codes) - cal_.black_dn) / (ladder_exposure_us(cal_.white[0].base_step) * 1e-6);
        if (*std::max_element(codes.begin(), codes.end()) >= cal_.saturated_code) rate = best_rate * 4;
        cal_.white[b].base_step = base_for(std::max(rate, 1.0));
    }

    // Photon transfer on a larger window of the white tile (band 0): frame pairs at four
    // exposures below the base, and a dark pair.
    BRDFKIT_TRY(use_filter(0));
    BRDFKIT_TRY(set_window(o_.noise_window_px));
    std::vector<PhotonTransferPoint> points;
    std::vector<uint16_t> a, b2;
    BRDFKIT_TRY(shutter(false));
    const int base0 = cal_.white[0].base_step;
    BRDFKIT_TRY(grab_clean(base0, key_of({kKeyPtc, uint64_t(cal_.epoch), 100}), a));
    BRDFKIT_TRY(grab_clean(base0, key_of({kKeyPtc, uint64_t(cal_.epoch), 101}), b2));
    auto dark_point = photon_transfer_point(a, b2, {});
    if (!dark_point) return dark_point.error();
    double wide_black = dark_point->mean_signal_dn;
    dark_point->mean_signal_dn = 0;
    points.push_back(*dark_point);
    BRDFKIT_TRY(shutter(true));
    for (int k = 0; k < 4 && base0 - k >= 0; ++k) {
        const int step = base0 - k;
        BRDFKIT_TRY(grab_clean(step, key_of({kKeyPtc, uint64_t(cal_.epoch), uint64_t(2 * k)}), a));
        BRDFKIT_TRY(grab_clean(step, key_of({kKeyPtc, uint64_t(cal_.epoch), uint64_t(2 * k + 1)}), b2));
        auto p = photon_transfer_point(a, b2, {});
        if (!p) return p.error();
        p->mean_signal_dn -= wide_black;
        points.push_back(*p);
    }
    auto noise = fit_photon_transfer(points);
    if (!noise) return unexpected(noise.error().code, camera_->describe() + ": " + noise.error().message);
    cal_.noise = *noise;
    BRDFKIT_TRY(set_window(o_.window_px));

    // White reference rate per band at its base exposure.
    for (size_t band = 0; band < bands_.size(); ++band) {
        auto w = white_signal(band, kKeyWhite, 0);
        if (!w) return w.error();
        cal_.white[band].rate = w->rate_dn_per_s;
        cal_.white[band].u_rate = w->u_rate;
    }
    // The black level once more: a drift during the calibration would bias every white rate, and
    // so every BRDF of the epoch, by the darks subtracted: the runner re-homes and calibrates
    // again.
    BRDFKIT_TRY(shutter(false));
    BRDFKIT_TRY(grab_clean(0, key_of({kKeyCalibrationDark, uint64_t(cal_.epoch)}), codes));
    if (black_moved(codes))
        return unexpected(ErrorCode::Calibration, camera_->describe() + ": the black level moved by " +
                                                      std::to_string(black_shift(codes)) +
                                                      " DN during the calibration");
    BRDFKIT_TRY(shutter(true));
    have_cal_ = true;
    need_recheck_ = false;
    ++s_.epochs;
    json e = {{"epoch", cal_.epoch}, {"start_row", row}, {"t_s", inst_.now_s() - t0_ + session_t_offset_},
              {"black_dn", cal_.black_dn}, {"clip_code", cal_.clip_code},
              {"gain_dn_per_e", cal_.noise.gain_dn_per_e}, {"dark_variance_dn2", cal_.noise.dark_variance_dn2}};
    for (size_t band = 0; band < bands_.size(); ++band)
        e["white_" + bands_[band].name] = {{"base_exposure_us", ladder_exposure_us(cal_.white[band].base_step)},
                                           {"rate_dn_per_s", cal_.white[band].rate}};
    session_["epochs"].push_back(e);
    std::ostringstream msg;
    msg << "calibration epoch " << cal_.epoch << " at row " << row << ": black " << cal_.black_dn << " DN, clip "
        << cal_.clip_code << " DN, K " << cal_.noise.gain_dn_per_e << " DN/e-, dark sigma "
        << std::sqrt(cal_.noise.dark_variance_dn2) << " DN";
    kLog.info(msg.str());
    BRDFKIT_TRY(use_slot(SampleSlot::Sample));
    return save_session();
}

Result<bool> CaptureRun::recheck(int64_t row) {
    ++s_.rechecks;
    BRDFKIT_TRY(use_slot(SampleSlot::WhiteReference));
    auto reached = gonio_->move_to(white_pose_);
    if (!reached) return reached.error();
    BRDFKIT_TRY(set_window(o_.window_px));
    BRDFKIT_TRY(shutter(false));
    std::vector<std::vector<uint16_t>> frames(size_t(std::max(o_.dark_frames, 1)));
    for (size_t i = 0; i < frames.size(); ++i)
        BRDFKIT_TRY(grab_clean(0, key_of({kKeyCheck, uint64_t(s_.rechecks), 1000 + i}), frames[i]));
    auto black = average_dark(frames, ladder_exposure_us(0));
    if (!black) return black.error();
    const double black_shift = black->window_mean_dn() - cal_.black_dn;
    bool ok = std::abs(black_shift) <= 0.5;
    double worst = 0;
    for (size_t band = 0; band < bands_.size() && ok; ++band) {
        auto w = white_signal(band, kKeyCheck, uint64_t(s_.rechecks));
        if (!w) return w.error();
        const double rel = w->rate_dn_per_s / cal_.white[band].rate - 1;
        worst = std::max(worst, std::abs(rel));
        ok = ok && std::abs(rel) <= o_.recheck_tolerance;
    }
    BRDFKIT_TRY(use_slot(SampleSlot::Sample));
    std::ostringstream msg;
    msg << "references re-checked at row " << row << ": black level moved " << black_shift
        << " DN, white reference by " << worst * 100 << " %";
    if (ok) {
        kLog.info(msg.str() + "; the stored calibration stays in force");
    } else {
        kLog.warning(msg.str() + "; a new calibration epoch starts");
    }
    need_recheck_ = false;
    return ok;
}

double CaptureRun::black_shift(const std::vector<uint16_t>& codes) const {
    return mean_code(codes) - cal_.darks.at(0).window_mean_dn();
}

bool CaptureRun::black_moved(const std::vector<uint16_t>& codes) const {
    const double sigma = std::sqrt(cal_.noise.dark_variance_dn2 / double(codes.size()) * (1 + 1.0 / o_.dark_frames));
    return std::abs(black_shift(codes)) > std::max(6 * sigma, 0.5);
}

// Returns whether the black level had moved (and the dark frames were retaken). `check` 0 is the
// check before a geometry's exposures, 1, 2, … the checks after them.
Result<bool> CaptureRun::monitor_dark(int64_t row, uint64_t check) {
    BRDFKIT_TRY(shutter(false));
    std::vector<uint16_t> codes;
    const uint64_t key = check == 0 ? key_of({kKeyMonitor, uint64_t(row), uint64_t(s_.retries)})
                                    : key_of({kKeyMonitor, uint64_t(row), uint64_t(s_.retries), check});
    BRDFKIT_TRY(grab_clean(0, key, codes));
    const double shift = black_shift(codes);
    if (black_moved(codes)) {
        ++s_.dark_refreshes;
        kLog.warning("row " + std::to_string(row) + ": the black level moved by " + std::to_string(shift) +
                     " DN; taking new dark frames");
        std::vector<int> steps;
        for (const auto& [step, map] : cal_.darks) steps.push_back(step);
        for (int step : steps) BRDFKIT_TRY(measure_darks(step));
        cal_.black_dn = cal_.darks.at(0).window_mean_dn();
        cal_.saturated_code = cal_.black_dn + kSaturationMargin * (cal_.clip_code - cal_.black_dn);
        BRDFKIT_TRY(save_session());
        BRDFKIT_TRY(shutter(true));
        return true;
    }
    BRDFKIT_TRY(shutter(true));
    return false;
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
        frames.push_back({ladder_exposure_us(steps[i]), source[i], &cal_.darks.at(steps[i])});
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

Result<void> CaptureRun::run() {
    if (o_.filters.empty() || o_.window_px < 4 || o_.noise_window_px < o_.window_px || o_.dark_frames < 1 ||
        o_.white_frames < 1 || o_.max_attempts < 1 || !(o_.white_reflectance > 0 && o_.white_reflectance <= 1))
        return unexpected(ErrorCode::InvalidArgument, "capture options outside their domain");
    if (plan_.positions.empty()) return unexpected(ErrorCode::InvalidArgument, "the plan has no reachable positions");
    s_.planned = int64_t(plan_.positions.size());
    s_.journal = o_.session / kSessionJournalName;
    t0_ = inst_.now_s();
    white_dirs_ = {spherical_direction(o_.white_theta_i_deg * kRadPerDeg, 0.0),
                   spherical_direction(o_.white_theta_o_deg * kRadPerDeg, o_.white_phi_o_deg * kRadPerDeg)};

    int64_t row = -1;
    auto setup = [&]() -> Result<void> {
        if (!gonio_ || !camera_) BRDFKIT_TRY(connect());
        auto pose = gonio_->kinematics().inverse(white_dirs_, {}, AzimuthMode::Isotropic);
        if (!pose) return unexpected(ErrorCode::InvalidArgument, "white reference geometry: " + pose.error().message);
        white_pose_ = *pose;
        return {};
    };
    // Devices first: a run that finds no instrument leaves no session folder behind.
    if (auto r = with_recovery("connecting", setup); !r) return stopped(r.error(), -1);
    if (auto r = open_session(); !r) return r.error();
    if (auto r = start_run_record(); !r)  // the session exists; only session.json could not be written
        return Error{r.error().code,
                     "capture stopped before its first row: " + r.error().message + "; continue with --resume"};

    report_progress();
    for (size_t i = 0; i < plan_.positions.size(); ++i) {
        row = int64_t(i);
        if (done_.count(row)) continue;
        if (o_.cancel && o_.cancel->load()) {
            return stopped(Error{ErrorCode::Cancelled, "cancelled by the user"}, row);
        }
        auto step = [&]() -> Result<void> {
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
            s_.motor_s += plan_.positions[i].move_s;
            return {};
        };
        if (auto r = with_recovery("row " + std::to_string(row) + " (" + plan_.positions[i].label + ")", step); !r)
            return stopped(r.error(), row);
        report_progress();
        // Cheap relative to a geometry (one small JSON file), and keeps the run record current.
        if (s_.measured % 25 == 0) (void)save_session();
    }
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

}  // namespace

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
    s << "; " << duration_s << " s";
    return s.str();
}

Result<CaptureSummary> run_capture(Instruments& instruments, const MeasurementPlan& plan,
                                   const CaptureOptions& options, CaptureSummary* summary) {
    CaptureSummary local;
    CaptureSummary& s = summary ? *summary : local;
    s = CaptureSummary{};
    const double start = instruments.now_s();
    CaptureRun run(instruments, plan, options, s);
    auto r = run.run();
    s.duration_s = instruments.now_s() - start;
    if (!r) return r.error();
    return s;
}

Result<MeasurementPlan> read_session_plan(const std::filesystem::path& session, const GonioKinematics& kinematics,
                                          const PlanMotion& motion) {
    return read_plan(session / kSessionPlanName, kinematics, motion);
}

}  // namespace brdfkit
