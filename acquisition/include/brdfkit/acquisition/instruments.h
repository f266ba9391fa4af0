// instruments.h — where a capture gets its gonio and camera from, and whose clock it runs on:
// real devices over libusb (found by VID:PID and optionally serial), or the simulated bench
// (gonio and camera simulators on one virtual clock, reached through the same driver code over
// the in-process transport). A runner holds at most one Gonio and one Camera at a time; after an
// unplug it drops both handles and asks for new ones (re-enumeration), never reusing a dead one.
#pragma once
#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/acquisition/gonio.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/acquisition/sim_faults.h>
#include <brdfkit/core/result.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace brdfkit {

class Instruments {
  public:
    virtual ~Instruments() = default;

    // "USB devices 1209:b0a1 / 1209:b0a2" or "simulated bench (seed 7, sample analytic:...)".
    virtual std::string describe() const = 0;
    // Finds and opens the device (re-enumerating: after an unplug this is how it comes back).
    // Errors: NotFound naming the VID:PID (and serial) looked for, or the driver's errors.
    [[nodiscard]] virtual Result<Gonio> open_gonio() = 0;
    [[nodiscard]] virtual Result<Camera> open_camera() = 0;
    // The clock the run is timed by: a monotonic wall clock, or the simulator's virtual clock.
    virtual double now_s() const = 0;
    // Waits (backoff between retries): sleeps, or advances the virtual clock.
    virtual void wait_s(double seconds) = 0;
    // True when now_s() is a simulation's virtual time (progress shows "simulated time").
    virtual bool simulated() const = 0;
    // Simulation only (a no-op for real devices): the camera's noise for the frames that follow
    // comes from (seed, key), so a measurement keyed the same way sees the same noise in an
    // interrupted-and-resumed run as in an uninterrupted one.
    virtual void key_measurement(uint64_t key) { (void)key; }
};

struct UsbInstrumentOptions {
    std::string gonio_serial, camera_serial;  // empty: the first device with the VID:PID
    // How long open_*() keeps re-enumerating for a device that was open before and went away (an
    // unplugged device that is plugged back in reappears within a few seconds). A device never
    // seen is looked for once: no device fails at once.
    double reconnect_timeout_s = 0;
};
std::unique_ptr<Instruments> make_usb_instruments(UsbInstrumentOptions options = {});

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
};

// The simulated bench. Exposes the simulators for tests (truth, fault counters).
class SimInstruments final : public Instruments {
  public:
    [[nodiscard]] static Result<std::unique_ptr<SimInstruments>> create(SimInstrumentOptions options);

    std::string describe() const override;
    [[nodiscard]] Result<Gonio> open_gonio() override;
    [[nodiscard]] Result<Camera> open_camera() override;
    double now_s() const override { return clock_->now_s(); }
    void wait_s(double seconds) override { clock_->advance_by(seconds); }
    bool simulated() const override { return true; }
    void key_measurement(uint64_t key) override { camera_->set_noise_key(key); }

    GonioSimulator& gonio_sim() { return *gonio_; }
    CameraSimulator& camera_sim() { return *camera_; }
    VirtualClock& clock() { return *clock_; }
    const SimInstrumentOptions& options() const { return options_; }

  private:
    explicit SimInstruments(SimInstrumentOptions options) : options_(std::move(options)) {}
    // Brings an unplugged simulator back after options_.replug_after_s of (virtual) waiting.
    [[nodiscard]] Result<void> await_replug(UsbDeviceModel& model, void (*replug)(UsbDeviceModel&),
                                            const std::string& what, uint16_t vid, uint16_t pid,
                                            const std::string& serial);

    SimInstrumentOptions options_;
    std::shared_ptr<VirtualClock> clock_;
    std::shared_ptr<GonioSimulator> gonio_;
    std::shared_ptr<CameraSimulator> camera_;
};

}  // namespace brdfkit
