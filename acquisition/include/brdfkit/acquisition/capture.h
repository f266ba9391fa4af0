// capture.h — the capture runner: executes a measurement plan on a gonio and a camera, turns
// each geometry into calibrated absolute BRDF samples with uncertainties, and journals each one
// (fsync) before the arms move on, so a run that is cut off anywhere resumes with nothing lost
// and nothing measured twice.
//
// A session is a folder:
//   session.json           devices, the plan, units, the calibration of every epoch, the runs
//                          (rewritten atomically after each change)
//   plan.csv               the plan being executed (plan.h's format; a resume reads it back)
//   capture.samples.csv    the journal (sample_set.h): one row per plan row, `index` = plan row
//
// Calibration (radiometry.h has the arithmetic). An epoch's calibration is measured at its first
// plan row: the black level and the dark noise (shutter closed), the clipping level (the white
// tile overexposed), a base exposure per band (the white tile at ≤ 70 % of the usable range —
// the exposure that suits a diffuse sample), the photon-transfer noise model (pairs of frames of
// the white tile over four exposures, on a larger window), dark frames per exposure used (taken
// when an exposure is first needed, `dark_frames` each) and the white reference rate per band at
// its base exposure. A new epoch starts every `reference_every` plan rows (a schedule by rows,
// so a resumed run keeps the uninterrupted run's epochs), after a reconnect, and whenever the
// references moved: on resume and after a reconnect the white tile and the black level are
// re-measured and compared with the stored epoch (white within `recheck_tolerance`, black within
// 0.5 DN); if they agree the stored calibration stays in force, otherwise a new epoch starts.
// Before each geometry a 10 µs dark frame checks the black level against the epoch's (a
// drifting offset triggers new dark frames at once).
//
// Exposure brackets: each band starts at its base exposure on the ladder (10 µs · 4^k); a
// saturated frame is grabbed again once at the same exposure (a one-frame glitch is dropped and
// counted), a confirmed saturation steps the exposure down, a frame whose brightest pixel would
// stay below 80 % of the usable range at 4× steps it up (to max_exposure_us); the unsaturated
// frames are merged (merge_brackets). f = (S / S_white) · (ρ / π) · (cos θ_white / cos θi).
//
// Faults (docs/capture.md#faults). Each geometry is one unit of work, redone from the move on failure:
// Timeout / Protocol / Transfer errors (stalls that would not clear, garbled or short replies,
// partial frames) are retried after a backoff that doubles from `backoff_s`; NotConnected
// (unplugged) drops both handles, re-enumerates, re-applies every setting, re-homes and
// re-checks the references; MechanicalFault (a limit switch, lost steps, a shutter or sample
// changer off its place) and Calibration (the black level moved under the exposures, the white
// reference saturates) re-home and redo the geometry. After `max_attempts` failed attempts at one
// geometry, or for errors no retry can fix (a device that refuses a move, Io from a full disk),
// the run stops cleanly: everything journaled stays, session.json records why, and the error
// names the device, the fault and how to resume.
//
// Determinism: on the simulated bench every frame is keyed (Instruments::key_measurement) by what
// it measures (plan row, band, exposure, repeat; the epoch for references), so a resumed run
// reproduces the uninterrupted run's values exactly as long as the references did not change
// (with a cooled sensor; an uncooled one drifts with its own history). t_s, the time since the
// session started, naturally differs.
#pragma once
#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/instruments.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/acquisition/radiometry.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/progress.h>
#include <brdfkit/core/result.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace brdfkit {

inline constexpr const char* kSessionJournalName = "capture.samples.csv";
inline constexpr const char* kSessionPlanName = "plan.csv";
inline constexpr const char* kSessionFileName = "session.json";

struct CaptureOptions {
    std::filesystem::path session;  // the session folder (created; must not exist or be empty)
    bool resume = false;            // continue the session's journal instead
    // Bands, one exposure series each through the camera's filter wheel: journal bands r, g, b.
    std::vector<ColorFilter> filters{ColorFilter::Red, ColorFilter::Green, ColorFilter::Blue};
    // Side of the centred square analysis window, pixels. 16 px (110 µm on the sample at the
    // simulated bench's 0.5× magnification) stays inside the 2 mm beam's footprint up to
    // θo ≈ 86° (docs/capture.md).
    int window_px = 16;
    int noise_window_px = 128;  // photon-transfer window (on the white tile at its geometry)
    int dark_frames = 8;
    int white_frames = 32;  // its error is common to a whole epoch: keep it well below a sample's
    int reference_every = 200;  // plan rows per calibration epoch
    double white_reflectance = 0.99;
    // The white reference geometry, degrees: light along the normal, camera at 45° (0/45).
    double white_theta_i_deg = 0, white_theta_o_deg = 45, white_phi_o_deg = 180;
    double max_exposure_us = 700000;  // longest bracket exposure (ladder step 8: 655 ms)
    double recheck_tolerance = 0.005;  // relative change of the white tile accepted on a re-check
    int max_attempts = 5;              // per geometry
    double backoff_s = 0.05;           // first wait before a retry; doubles per attempt
    int max_reconnects = 20;           // per run
    ProgressCallback progress;         // stage "capture", done/total plan rows, elapsed_s on the run's clock
    const std::atomic<bool>* cancel = nullptr;  // set → stop cleanly after the current geometry
    nlohmann::json extra_metadata = nlohmann::json::object();  // recorded in session.json
};

struct CaptureSummary {
    int64_t planned = 0;         // plan rows
    int64_t already_done = 0;    // rows found in the journal at start (resume)
    int64_t measured = 0;        // rows measured by this run
    int64_t saturated = 0;       // rows with a band saturated even at 10 µs (value is a lower bound)
    int64_t retries = 0;         // geometries redone after a recoverable fault
    int64_t reconnects = 0;
    int64_t rehomes = 0;         // re-homing after a mechanical fault
    int64_t saturation_glitches = 0;  // saturated frames that did not repeat
    int64_t dark_refreshes = 0;  // dark frames retaken after the black level moved
    int epochs = 0;              // calibrations measured by this run
    int rechecks = 0;            // reference re-checks (resume, reconnect)
    std::map<std::string, int64_t> faults;  // recovered errors by code ("timeout", "protocol", ...)
    CameraStats camera;          // the camera's stream counters, summed over every handle opened
    double duration_s = 0;       // on the instruments' clock
    double motor_s = 0;          // plan's motor time for the rows measured
    bool complete = false;       // every plan row is in the journal
    std::filesystem::path journal;
    std::string to_string() const;
};

// Runs (or resumes) a capture. Errors: InvalidArgument (options, a plan that disagrees with the
// session on resume), Io (the session folder or the journal), NotFound (no device), Cancelled
// (options.cancel was set), and on a fatal device fault the device's error (MechanicalFault or
// Calibration once re-homing no longer helps), its message extended with where the run stopped
// and how to resume. `summary` (if given) is filled in either case.
[[nodiscard]] Result<CaptureSummary> run_capture(Instruments& instruments, const MeasurementPlan& plan,
                                                 const CaptureOptions& options, CaptureSummary* summary = nullptr);

// The plan stored in a session (for `--resume` without `--plan`).
[[nodiscard]] Result<MeasurementPlan> read_session_plan(const std::filesystem::path& session,
                                                        const GonioKinematics& kinematics, const PlanMotion& motion);

}  // namespace brdfkit
