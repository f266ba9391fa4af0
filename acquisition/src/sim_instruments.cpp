// sim_instruments.cpp — the simulated bench (sim_instruments.h): the simulators on one virtual
// clock with their fault rules, opened through the in-process transport, and brought back after
// an unplug the way re-enumeration finds a replugged device.
#include <brdfkit/acquisition/device_ids.h>
#include <brdfkit/acquisition/sim_instruments.h>
#include <brdfkit/acquisition/transport_sim.h>
#include <brdfkit/core/log.h>

namespace brdfkit {

namespace {

constexpr Logger kLog("acquisition");

void replug_gonio(UsbDeviceModel& m) { static_cast<GonioSimulator&>(m).replug(); }
void replug_camera(UsbDeviceModel& m) { static_cast<CameraSimulator&>(m).replug(); }

}  // namespace

Result<std::unique_ptr<SimInstruments>> SimInstruments::create(SimInstrumentOptions options) {
    std::unique_ptr<SimInstruments> bench(new SimInstruments(std::move(options)));
    SimInstrumentOptions& o = bench->options_;
    bench->clock_ = std::make_shared<VirtualClock>();
    bench->gonio_ = std::make_shared<GonioSimulator>(bench->clock_, o.gonio_serial, o.seed, o.gonio);
    CameraSimConfig camera = o.camera;
    if (o.cooled_sensor) camera.sensor.self_heating_c = 0;
    auto cam = CameraSimulator::create(bench->clock_, o.camera_serial, o.seed, o.material, bench->gonio_, camera);
    if (!cam) return cam.error();
    bench->camera_ = std::move(*cam);
    auto rules = [&](const std::string& spec, const char* what) -> Result<std::vector<FaultRule>> {
        auto r = parse_fault_rules(spec);
        if (!r) return unexpected(r.error().code, std::string(what) + " faults: " + r.error().message);
        return r;
    };
    auto gonio_rules = rules(o.gonio_faults, "gonio");
    if (!gonio_rules) return gonio_rules.error();
    auto camera_rules = rules(o.camera_faults, "camera");
    if (!camera_rules) return camera_rules.error();
    auto stream_rules = rules(o.stream_faults, "camera stream");
    if (!stream_rules) return stream_rules.error();
    bench->gonio_->set_faults(std::move(*gonio_rules));
    bench->camera_->set_faults(FaultInjector(std::move(*camera_rules), o.seed * 31 + 1));
    bench->camera_->set_stream_faults(FaultInjector(std::move(*stream_rules), o.seed * 31 + 2));
    return bench;
}

std::string SimInstruments::describe() const {
    return "simulated bench (seed " + std::to_string(options_.seed) + ", sample " + options_.material +
           (options_.camera_through_aravis ? ", camera through Aravis' fake GigE Vision camera" : "") + ")";
}

// A fake camera a test stopped is gone like an unplugged one: it comes back (a new one on the
// same address) after replug_after_s of waiting, or never.
Result<std::unique_ptr<CameraDevice>> SimInstruments::open_aravis_front_end() {
    if (fake_gv_ && !fake_gv_->running()) {
        if (options_.replug_after_s < 0)
            return unexpected(ErrorCode::NotFound, "no camera at aravis:" + fake_gv_->device_id() +
                                                       " (the fake GigE Vision camera was stopped for good)");
        clock_->advance_by(options_.replug_after_s);
        fake_gv_.reset();
    }
    if (!fake_gv_) {
        auto fake = AravisFakeGvCamera::start(camera_, options_.camera_serial);
        if (!fake) return fake.error();
        fake_gv_ = std::move(*fake);
    }
    return open_aravis_camera(fake_gv_->device_id());
}

Result<void> SimInstruments::await_replug(UsbDeviceModel& model, void (*replug)(UsbDeviceModel&),
                                          const std::string& what, uint16_t vid, uint16_t pid,
                                          const std::string& serial) {
    if (model.connected()) return {};
    if (options_.replug_after_s < 0)
        return unexpected(ErrorCode::NotFound, "no " + what + " " + usb_id_string(vid, pid) + " serial " + serial +
                                                   " on the bus (unplugged and not plugged back in)");
    // Re-enumeration polls the bus until the device is back (simulated: after replug_after_s).
    kLog.warning(what + " " + serial + " is gone from the bus; waiting for it to come back");
    clock_->advance_by(options_.replug_after_s);
    replug(model);
    return {};
}

Result<Gonio> SimInstruments::open_gonio() {
    BRDFKIT_TRY(await_replug(*gonio_, replug_gonio, "gonio", kGonioVendorId, kGonioProductId, options_.gonio_serial));
    auto transport = open_simulated_transport(gonio_);
    if (!transport) return transport.error();
    GonioOptions go;
    go.kinematics = options_.gonio.kinematics;
    auto clock = clock_;
    go.sleep_ms = [clock](int ms) { clock->advance_by(ms * 1e-3); };
    return Gonio::open(std::move(*transport), go);
}

Result<std::unique_ptr<CameraDevice>> SimInstruments::open_camera() {
    if (options_.camera_through_aravis) return open_aravis_front_end();
    BRDFKIT_TRY(
        await_replug(*camera_, replug_camera, "camera", kCameraVendorId, kCameraProductId, options_.camera_serial));
    auto transport = open_simulated_transport(camera_);
    if (!transport) return transport.error();
    auto camera = Camera::open(std::move(*transport));
    if (!camera) return camera.error();
    return std::unique_ptr<CameraDevice>(std::make_unique<Camera>(std::move(*camera)));
}

}  // namespace brdfkit
