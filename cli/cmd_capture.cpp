// brdfkit capture --device sim|usb --plan PLAN --out SESSION [--resume] [--seed N]
//   [--report DIR|R.json] [--json] — runs a measurement plan on the gonio and the camera (real ones over
// USB, or the simulated bench) into a session folder: calibrated absolute BRDF samples with
// uncertainties, journaled row by row so a run cut off anywhere continues with --resume. Ctrl-C
// stops cleanly after the current geometry. --report writes the capture section of the lab
// report (plan coverage, motor time, rejected samples; report_sections.h) for the session.
#include "cli_util.h"
#include "report_sections.h"

#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/acquisition/sim_faults.h>
#include <brdfkit/acquisition/sim_instruments.h>
#include <brdfkit/data_formats/sample_set.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>

namespace brdfkit::cli {
namespace {

std::atomic<bool> g_cancel{false};
extern "C" void on_interrupt(int) { g_cancel.store(true); }

struct CaptureCliOptions {
    std::string device = "sim";
    std::string plan, out;
    bool resume = false;
    uint64_t seed = 1;
    std::string sim_material = "analytic:pearl-colorshift";
    std::string gonio_faults, camera_faults, stream_faults;
    bool sim_no_replug = false, sim_cooled = false;
    std::string gonio_serial, camera_serial;
    std::string camera = "u3v";  // u3v, aravis (sim: through the fake GV camera), aravis:<id>
    std::string report;
    int reference_every = 200;
    double reconnect_timeout_s = 10;
    bool json = false;
};

// The instruments of the capture, and the gonio options whose kinematics and motion the plan
// is checked against (the simulator's; the defaults for USB devices).
struct CaptureBench {
    std::unique_ptr<Instruments> instruments;
    GonioSimOptions gonio;
};

Result<CaptureBench> open_instruments(const CaptureCliOptions& o) {
    if (o.device == "usb") {
        UsbInstrumentOptions uo;
        uo.gonio_serial = o.gonio_serial;
        uo.camera_serial = o.camera_serial;
        uo.reconnect_timeout_s = o.reconnect_timeout_s;
        if (o.camera.rfind("aravis:", 0) == 0) uo.aravis_camera = o.camera.substr(7);
        if (o.camera == "aravis") uo.aravis_camera = "";
        return CaptureBench{make_usb_instruments(uo), GonioSimOptions{}};
    }
    if (o.camera.rfind("aravis:", 0) == 0)
        return unexpected(ErrorCode::InvalidArgument,
                          "--camera " + o.camera + " needs --device usb; the simulated bench's camera through Aravis "
                          "is --camera aravis");
    SimInstrumentOptions so;
    so.seed = o.seed;
    so.material = o.sim_material;
    so.gonio_faults = o.gonio_faults;
    so.camera_faults = o.camera_faults;
    so.stream_faults = o.stream_faults;
    so.replug_after_s = o.sim_no_replug ? -1 : 3;
    so.cooled_sensor = o.sim_cooled;
    so.camera_through_aravis = o.camera == "aravis";
    if (!o.gonio_serial.empty()) so.gonio_serial = o.gonio_serial;
    if (!o.camera_serial.empty()) so.camera_serial = o.camera_serial;
    auto sim = SimInstruments::create(so);
    if (!sim) return sim.error();
    GonioSimOptions gonio = (*sim)->options().gonio;
    return CaptureBench{std::move(*sim), std::move(gonio)};
}

// The plan: given, or (on resume) the session's own copy; a plan given on resume must be the
// session's.
Result<MeasurementPlan> capture_plan(const CaptureCliOptions& o, const GonioSimOptions& gonio) {
    const GonioKinematics kinematics(gonio.kinematics);
    const PlanMotion motion = plan_motion_from(gonio);
    if (o.plan.empty()) return read_session_plan(o.out, kinematics, motion);
    auto plan = read_plan(o.plan, kinematics, motion);
    if (!plan || !o.resume) return plan;
    auto stored = read_session_plan(o.out, kinematics, motion);
    if (!stored) return stored.error();
    if (serialize_plan(*stored) != serialize_plan(*plan))
        return unexpected(ErrorCode::InvalidArgument, o.plan + ": differs from the plan of session " + o.out +
                                                          " (omit --plan to use the session's)");
    return plan;
}

CaptureOptions capture_options(const CaptureCliOptions& o, const Instruments& instruments) {
    CaptureOptions co;
    co.session = o.out;
    co.resume = o.resume;
    co.reference_every = o.reference_every;
    // The simulated bench runs on virtual time: its ETA is not the wall clock's.
    co.progress = progress_bar(instruments.simulated() ? ProgressClock::Simulated : ProgressClock::Wall);
    co.cancel = &g_cancel;
    co.extra_metadata = {{"device", o.device}, {"seed", o.seed}};
    if (o.device == "sim") co.extra_metadata["sim_material"] = o.sim_material;
    return co;
}

// Runs the capture with Ctrl-C (and SIGTERM) stopping it cleanly after the current geometry.
Result<CaptureSummary> capture_until_done_or_stopped(Instruments& instruments, const MeasurementPlan& plan,
                                                     const CaptureOptions& co, CaptureSummary& summary) {
    std::signal(SIGINT, on_interrupt);
    std::signal(SIGTERM, on_interrupt);
    auto r = run_capture(instruments, plan, co, &summary);
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
    return r;
}

// `--report`: the capture section for the whole session's samples (a resumed run's earlier
// rows included), as fit reads them.
Result<void> write_capture_report(const ReportTarget& target, const CaptureCliOptions& o, const MeasurementPlan& plan,
                                  const CaptureSummary& summary, const std::string& instruments) {
    auto samples = read_sample_set(summary.journal);
    if (!samples) return samples.error();
    HtmlReport report("brdfkit capture: " + std::filesystem::path(o.out).filename().string());
    report.set_subtitle(command_report_subtitle("capture --device " + o.device + (o.resume ? " --resume" : "")));
    write_capture_section(report, plan, &summary, *samples, instruments);
    return write_report(target, report, "capture_report.json", capture_numbers(plan, &summary, *samples));
}

// --json: where the session is, what ran on what, and the summary's counts.
nlohmann::json capture_json(const CaptureCliOptions& o, const Instruments& instruments, const MeasurementPlan& plan,
                            const CaptureSummary& s, const std::optional<ReportTarget>& target) {
    nlohmann::json j = {{"session", o.out},
                        {"journal", s.journal.string()},
                        {"device", o.device},
                        {"instruments", instruments.describe()},
                        {"clock", instruments.simulated() ? "simulated" : "wall"},
                        {"resume", o.resume},
                        {"positions", plan.positions.size()},
                        {"planned", s.planned},
                        {"already_done", s.already_done},
                        {"measured", s.measured},
                        {"complete", s.complete},
                        {"saturated", s.saturated},
                        {"retries", s.retries},
                        {"reconnects", s.reconnects},
                        {"rehomes", s.rehomes},
                        {"saturation_glitches", s.saturation_glitches},
                        {"dark_refreshes", s.dark_refreshes},
                        {"epochs", s.epochs},
                        {"rechecks", s.rechecks},
                        {"faults", s.faults},
                        {"duration_s", s.duration_s},
                        {"motor_s", s.motor_s}};
    if (target) j["report"] = target->main_file().string();
    return j;
}

int run_capture_command(const CaptureCliOptions& o) {
    if (o.plan.empty() && !o.resume)
        return usage_error("brdfkit capture", "--plan PLAN is required (make one with `brdfkit plan`), unless --resume "
                                              "continues a session with its own plan");
    auto bench = open_instruments(o);
    if (!bench) return fail(bench.error());
    Instruments& instruments = *bench->instruments;
    auto plan = capture_plan(o, bench->gonio);
    if (!plan) return fail(plan.error());
    // The report folder is made (and checked) before the capture, not after it.
    auto opened = open_report_target(o.report);
    if (!opened) return fail(opened.error());
    const std::optional<ReportTarget> report_target = std::move(*opened);

    const CaptureOptions co = capture_options(o, instruments);
    std::fprintf(stderr, "capture: %zu positions on %s into %s%s\n", plan->positions.size(),
                 instruments.describe().c_str(), o.out.c_str(), o.resume ? " (resuming)" : "");
    CaptureSummary summary;
    auto r = capture_until_done_or_stopped(instruments, *plan, co, summary);
    if (!r) {
        std::fprintf(stderr, "capture: %s\n", summary.to_string().c_str());
        return fail(r.error());
    }
    if (!o.json) {
        std::printf("capture: %s\n", r->to_string().c_str());
        for (const auto& [fault, count] : r->faults)
            std::printf("recovered from %lld fault(s): %s\n", (long long)count, fault.c_str());
        std::printf("wrote %s\n", r->journal.string().c_str());
    }
    if (report_target) {
        if (auto w = write_capture_report(*report_target, o, *plan, *r, instruments.describe()); !w) return fail(w.error());
        std::fprintf(o.json ? stderr : stdout, "wrote %s\n", report_target->main_file().c_str());
    }
    if (o.json) std::printf("%s\n", capture_json(o, instruments, *plan, *r, report_target).dump(2).c_str());
    return kExitOk;
}

}  // namespace

void add_capture_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<CaptureCliOptions>();
    CLI::App* app = root.add_subcommand("capture", "Measure a plan into a session folder (journaled, resumable)");
    app->add_option("--device", o->device, "sim (the simulated bench, default) or usb")
        ->check(CLI::IsMember({"sim", "usb"}));
    app->add_option("--plan", o->plan, "Measurement plan (brdfkit plan); on --resume the session's own by default");
    app->add_option("--out", o->out, "Session folder")->required();
    app->add_flag("--resume", o->resume, "Continue a cut-off session: nothing lost, nothing measured twice");
    app->add_option("--seed", o->seed, "Simulated bench: seed of the sensor maps, noise and faults");
    app->add_option("--sim-material", o->sim_material,
                    "Simulated bench: the sample's ground truth (analytic:NAME, a .bkt table or a MERL file)");
    const CLI::Validator fault_rules = checked_by([](const std::string& spec) { return parse_fault_rules(spec); });
    app->add_option("--sim-faults-gonio", o->gonio_faults, "Simulated bench: gonio faults, e.g. stall-in:0.01,unplug@40")
        ->check(fault_rules);
    app->add_option("--sim-faults-camera", o->camera_faults, "Simulated bench: camera control-channel faults")
        ->check(fault_rules);
    app->add_option("--sim-faults-stream", o->stream_faults, "Simulated bench: camera stream faults")->check(fault_rules);
    app->add_flag("--sim-no-replug", o->sim_no_replug, "Simulated bench: an unplugged device never comes back");
    app->add_flag("--sim-cooled", o->sim_cooled, "Simulated bench: a cooled sensor (no dark-current drift)");
    app->add_option("--gonio-serial", o->gonio_serial, "Serial of the gonio to use (default: the first found)");
    app->add_option("--camera-serial", o->camera_serial, "Serial of the camera to use (default: the first found)");
    app->add_option("--camera", o->camera,
                    "Camera driver: u3v (brdfkit's USB3 Vision camera, default), aravis:<id> (any GenICam camera "
                    "Aravis sees, ids from `brdfkit devices`; with --device usb), or aravis (with --device sim: the "
                    "simulated sensor behind Aravis' fake GigE Vision camera)")
        ->check([](const std::string& v) {
            return v == "u3v" || v == "aravis" || v.rfind("aravis:", 0) == 0
                       ? std::string()
                       : "expected u3v, aravis or aravis:<device id>, got '" + v + "'";
        });
    app->add_option("--reference-every", o->reference_every, "Plan rows per calibration epoch")
        ->check(CLI::PositiveNumber);
    app->add_option("--reconnect-timeout", o->reconnect_timeout_s,
                    "USB: seconds to wait for an unplugged device to come back");
    app->add_option("--report", o->report,
                    "Also write the capture report: a folder DIR (DIR/index.html, DIR/capture_report.json) or R.json");
    app->add_flag("--json", o->json,
                  "Print JSON instead of the text: session, journal, device, instruments, clock (simulated or wall: "
                  "what duration_s is on), resume, positions, planned, already_done, measured, complete, saturated, "
                  "retries, reconnects, rehomes, saturation_glitches, dark_refreshes, epochs, rechecks, faults "
                  "{code: count}, duration_s, motor_s, report");
    commands.push_back({app, [o] { return run_capture_command(*o); }});
}

}  // namespace brdfkit::cli
