// sim_instruments.h — the simulated bench as Instruments (instruments.h): a gonio simulator and a
// camera simulator on one virtual clock, imaging a ground-truth BRDF, reached through the real
// drivers over the in-process transport, with the simulators' fault menus. What `--device sim`,
// the demo, the capture tests and the fault campaign run on; the simulators stay reachable for
// their truth and fault counters.
#pragma once
#include <brdfkit/acquisition/camera_aravis.h>
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/acquisition/instruments.h>
#include <brdfkit/acquisition/sim_faults.h>
#include <brdfkit/acquisition/usb_device_model.h>
#include <brdfkit/core/result.h>

#include <cstdint>
#include <memory>
#include <string>

namespace brdfkit {

struct SimInstrumentOptions {
    uint64_t seed = 1;
    // The sample's ground-truth BRDF, anything open_brdf_source takes ("analytic:NAME", a .bkt
    // table, a MERL file).
    std::string material = "analytic:pearl-colorshift";
    std::string gonio_serial = "GONIO-0001", camera_serial = "CAM-0001";
    GonioSimOptions gonio;
    CameraSimConfig camera;
    // Fault rules (sim_faults.h syntax) for the gonio, the camera's control channel and its
    // stream; each device's fault stream is seeded from `seed`.
    std::string gonio_faults, camera_faults, stream_faults;
    // An unplugged simulated device comes back (is "plugged in again") this long after the host
    // first looks for it; < 0: it never comes back (a cable pulled for good).
    double replug_after_s = 3.0;
    // A thermoelectrically cooled sensor held at ambient (no self-heating drift of the dark
    // current). Off: the sensor warms while acquiring (camera_sim.h).
    bool cooled_sensor = false;
    // The camera through Aravis (camera_aravis.h): the camera simulator's sensor behind Aravis'
    // fake GigE Vision camera on 127.0.0.1, driven by the Aravis backend over real GVCP/GVSP,
    // instead of the U3V simulator through brdfkit's GenCP driver. The stream faults that act on
    // the image (frame-saturation, dark-drift) apply; the U3V transport faults do not.
    bool camera_through_aravis = false;
};

// The simulated bench. Exposes the simulators for tests (truth, fault counters).
class SimInstruments final : public Instruments {
  public:
    [[nodiscard]] static Result<std::unique_ptr<SimInstruments>> create(SimInstrumentOptions options);

    std::string describe() const override;
    [[nodiscard]] Result<Gonio> open_gonio() override;
    [[nodiscard]] Result<std::unique_ptr<CameraDevice>> open_camera() override;
    double now_s() const override { return clock_->now_s(); }
    void wait_s(double seconds) override { clock_->advance_by(seconds); }
    bool simulated() const override { return true; }
    void key_measurement(uint64_t key) override { camera_->set_noise_key(key); }

    GonioSimulator& gonio_sim() { return *gonio_; }
    // The fake GigE Vision camera while it runs (camera_through_aravis), for fault tests.
    AravisFakeGvCamera* fake_gv_camera() { return fake_gv_.get(); }
    CameraSimulator& camera_sim() { return *camera_; }
    VirtualClock& clock() { return *clock_; }
    const SimInstrumentOptions& options() const { return options_; }

  private:
    explicit SimInstruments(SimInstrumentOptions options) : options_(std::move(options)) {}
    // Brings an unplugged simulator back after options_.replug_after_s of (virtual) waiting.
    [[nodiscard]] Result<void> await_replug(UsbDeviceModel& model, void (*replug)(UsbDeviceModel&),
                                            const std::string& what, uint16_t vid, uint16_t pid,
                                            const std::string& serial);
    [[nodiscard]] Result<std::unique_ptr<CameraDevice>> open_aravis_front_end();

    SimInstrumentOptions options_;
    std::shared_ptr<VirtualClock> clock_;
    std::shared_ptr<GonioSimulator> gonio_;
    std::shared_ptr<CameraSimulator> camera_;
    std::unique_ptr<AravisFakeGvCamera> fake_gv_;
};

}  // namespace brdfkit
