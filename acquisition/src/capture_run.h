// capture_run.h — the capture runner behind run_capture (capture.h says what a run does; this is
// how), shared by its three files: capture.cpp (the row loop, recovery, the bench's state and the
// exposure brackets), capture_session.cpp (the session folder, resume, session.json) and
// capture_calibration.cpp (calibration epochs, reference re-checks, dark frames and checks).
#pragma once
#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/gonio.h>
#include <brdfkit/acquisition/radiometry.h>
#include <brdfkit/data_formats/sample_set.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace brdfkit::internal {

using json = nlohmann::json;

constexpr double kUsableFill = 0.8;    // step up only while the brightest pixel stays below this at 4×
constexpr double kBaseWhiteFill = 0.7; // the white tile's fill at a band's base exposure
constexpr double kSaturationMargin = 0.9;  // usable range: this fraction of (clip − black)

// Measurement keys for the simulated bench's reproducible noise: the key kind, then what the
// frame measures (plan row, band, exposure, repeat; the epoch for references).
uint64_t key_of(std::initializer_list<uint64_t> parts);
enum KeyKind : uint64_t {
    kKeySample = 1, kKeyMonitor, kKeyDark, kKeyRamp, kKeyProbe, kKeyPtc, kKeyWhite, kKeyCheck, kKeyCalibrationDark
};

struct WhiteBand {
    int base_step = 0;
    double rate = 0, u_rate = 0;  // DN/s
};

// One epoch's calibration, as session.json stores it (capture_session.cpp reads and writes it).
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

    json to_json() const;
    // Malformed when a field is missing or implausible, or sized for other bands or windows.
    static Result<Calibration> from_json(const json& j, size_t bands, size_t pixels);
};

class CaptureRun {
  public:
    CaptureRun(Instruments& instruments, const MeasurementPlan& plan, const CaptureOptions& options,
               CaptureSummary& summary)
        : inst_(instruments), plan_(plan), o_(options), s_(summary) {}

    Result<void> run();
    // Adds the open camera's stream counters to the summary (also done before a reconnect drops it).
    void collect_camera_stats();

  private:
    // --- session (capture_session.cpp) ---
    Result<void> open_session();
    // A new session: built beside its final name and renamed into place.
    Result<void> create_session();
    // An existing session: its journal's rows are checked against the plan and kept.
    Result<void> resume_session();
    Result<void> adopt_journal_rows(const SampleSet& existing, const std::filesystem::path& journal_path);
    // Adds this run to session.json's "runs" and writes it.
    Result<void> start_run_record();
    Result<void> save_session();
    // --- the bench (capture.cpp) ---
    Result<void> set_up_bench();
    Result<void> connect();
    double exposure_of(int step) const;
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
    // --- calibration (capture_calibration.cpp) ---
    Result<void> calibrate(int64_t row);
    // The white tile in the beam at its geometry, the analysis window set.
    Result<void> move_to_white_tile();
    // The steps of calibrate, in order.
    Result<void> start_epoch(int64_t row);
    Result<double> measure_clipping_level();  // returns band 0's white rate below saturation, DN/s
    Result<void> choose_base_exposures(double band0_rate);
    Result<void> measure_photon_transfer();
    Result<void> measure_white_rates();
    Result<void> check_black_held();
    Result<void> record_epoch(int64_t row);
    Result<bool> recheck(int64_t row);
    Result<const DarkMap*> dark(int step);
    Result<void> measure_darks(int step);
    Result<MergedSignal> white_signal(size_t band, uint64_t key_kind, uint64_t key_extra);
    Result<bool> monitor_dark(int64_t row, uint64_t check);
    // A shortest-exposure dark frame's mean against the epoch's dark map, and whether that shift
    // is beyond the frame's noise (6 σ, at least 0.5 DN).
    double black_shift(const std::vector<uint16_t>& codes) const;
    bool black_moved(const std::vector<uint16_t>& codes) const;
    // --- measurement and recovery (capture.cpp) ---
    Result<void> check_options() const;
    Result<void> measure_row(int64_t row);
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
    Result<void> finish_run();

    Instruments& inst_;
    const MeasurementPlan& plan_;
    const CaptureOptions& o_;
    CaptureSummary& s_;

    std::optional<Gonio> gonio_;
    std::unique_ptr<CameraDevice> camera_;
    std::optional<SampleJournal> journal_;
    json session_ = json::object();
    json devices_ = json::object();
    std::vector<Band> bands_;
    std::set<int64_t> done_;
    Calibration cal_;
    bool have_cal_ = false;
    bool need_recheck_ = false;
    int window_ = 0;
    std::map<int, double> applied_exposure_us_;  // ladder step → what the camera reported, this handle
    std::optional<size_t> filter_;
    std::optional<SampleSlot> slot_;
    std::optional<bool> shutter_;
    DirectionPair<double> white_dirs_;
    GonioPose white_pose_;
    double t0_ = 0, session_t_offset_ = 0;
    int run_index_ = 0;
};

}  // namespace brdfkit::internal
