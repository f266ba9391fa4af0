// instruments.cpp — the real bench (instruments.h): the gonio and the camera over libusb, found
// by VID:PID and serial, waited for after an unplug, timed by the monotonic clock.
#include <brdfkit/acquisition/camera_aravis.h>
#include <brdfkit/acquisition/device_ids.h>
#include <brdfkit/acquisition/instruments.h>
#include <brdfkit/acquisition/transport.h>

#include <chrono>
#include <thread>

namespace brdfkit {

namespace {

double monotonic_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

class UsbInstruments final : public Instruments {
  public:
    explicit UsbInstruments(UsbInstrumentOptions options) : options_(std::move(options)) {}

    std::string describe() const override {
        const std::string camera = options_.aravis_camera
                                       ? "camera aravis:" + *options_.aravis_camera
                                       : usb_id_string(kCameraVendorId, kCameraProductId) + " (camera)";
        return "USB devices " + usb_id_string(kGonioVendorId, kGonioProductId) + " (gonio) and " + camera;
    }

    Result<Gonio> open_gonio() override {
        auto transport = open_with_retry({kGonioVendorId, kGonioProductId, options_.gonio_serial, {0}}, gonio_seen_);
        if (!transport) return transport.error();
        gonio_seen_ = true;
        return Gonio::open(std::move(*transport));
    }

    Result<std::unique_ptr<CameraDevice>> open_camera() override {
        if (options_.aravis_camera) return open_aravis_camera(*options_.aravis_camera);
        auto transport =
            open_with_retry({kCameraVendorId, kCameraProductId, options_.camera_serial, {0, 2}}, camera_seen_);
        if (!transport) return transport.error();
        camera_seen_ = true;
        auto camera = Camera::open(std::move(*transport));
        if (!camera) return camera.error();
        return std::unique_ptr<CameraDevice>(std::make_unique<Camera>(std::move(*camera)));
    }

    double now_s() const override { return monotonic_s(); }
    void wait_s(double seconds) override {
        if (seconds > 0) std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    }
    bool simulated() const override { return false; }

  private:
    // A device never seen is looked for once (no device: fail at once); one that was open before
    // and went away is waited for, as it may be plugged back in.
    Result<std::unique_ptr<Transport>> open_with_retry(const UsbDeviceSelector& selector, bool seen_before) {
        const double deadline = monotonic_s() + (seen_before ? options_.reconnect_timeout_s : 0);
        for (;;) {
            auto t = open_usb_transport(selector);
            if (t || t.error().code != ErrorCode::NotFound || monotonic_s() >= deadline) return t;
            wait_s(0.25);
        }
    }

    UsbInstrumentOptions options_;
    bool gonio_seen_ = false, camera_seen_ = false;
};

}  // namespace

std::unique_ptr<Instruments> make_usb_instruments(UsbInstrumentOptions options) {
    return std::make_unique<UsbInstruments>(std::move(options));
}

}  // namespace brdfkit
