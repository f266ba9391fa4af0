// instruments.h — where a capture gets its gonio and camera from, and whose clock it runs on:
// real devices over libusb (found by VID:PID and optionally serial), or the simulated bench
// (sim_instruments.h: gonio and camera simulators on one virtual clock, reached through the same
// driver code over the in-process transport). A runner holds at most one Gonio and one Camera at a
// time; after an unplug it drops both handles and asks for new ones (re-enumeration), never
// reusing a dead one.
#pragma once
#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/gonio.h>
#include <brdfkit/core/result.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

namespace brdfkit {

class Instruments {
  public:
    virtual ~Instruments() = default;

    // "USB devices 1209:b0a1 / 1209:b0a2" or "simulated bench (seed 7, sample analytic:...)".
    virtual std::string describe() const = 0;
    // Finds and opens the device (re-enumerating: after an unplug this is how it comes back).
    // Errors: NotFound naming the VID:PID (and serial) looked for, or the driver's errors.
    [[nodiscard]] virtual Result<Gonio> open_gonio() = 0;
    [[nodiscard]] virtual Result<std::unique_ptr<CameraDevice>> open_camera() = 0;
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
    // A GenICam camera through Aravis (camera_aravis.h) instead of brdfkit's U3V camera found by
    // VID:PID: its Aravis device id, "" for the first camera Aravis sees. camera_serial is then
    // unused.
    std::optional<std::string> aravis_camera;
    // How long open_*() keeps re-enumerating for a device that was open before and went away (an
    // unplugged device that is plugged back in reappears within a few seconds). A device never
    // seen is looked for once: no device fails at once.
    double reconnect_timeout_s = 0;
};
std::unique_ptr<Instruments> make_usb_instruments(UsbInstrumentOptions options = {});

}  // namespace brdfkit
