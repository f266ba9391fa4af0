// camera_aravis.h — GenICam cameras (USB3 Vision, GigE Vision) through Aravis 0.8, the maintained
// GenICam library (docs/camera.md, "Cameras through Aravis"): Aravis interprets the camera's
// feature XML and speaks its transport; brdfkit asks for features by their SFNC names, with the
// older names as fallbacks, and keeps to the limits and increments the camera's nodes declare.
// No header of brdfkit includes arv.h: only acquisition/src/aravis_*.cpp see it.
//
// Also the simulated bench's second camera front end: Aravis' fake GigE Vision camera on the
// loopback interface, with brdfkit's SFNC feature XML (acquisition/genicam/brdfkit-gv-sim.xml)
// and each frame filled by the camera simulator's sensor model (camera_sim.h, expose()), so a
// simulated capture runs through Aravis' real GVCP/GVSP code as a capture of a network camera.
//
// Errors (Result codes), each naming the camera and, where one is involved, the feature:
// NotFound (no such device id), InvalidArgument (a value outside the camera's declared range,
// refused before anything is written), Unsupported (a feature the camera lacks and that has no
// fallback), Timeout (no frame within exposure + the stream margin, after retries), Transfer (a
// frame with missing packets or of the wrong size, after retries), NotConnected (the camera went
// away), Protocol (any other Aravis error, with Aravis' message).
#pragma once
#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/core/result.h>

#include <memory>
#include <string>
#include <vector>

namespace brdfkit {

// One camera as Aravis enumerates it.
struct AravisDeviceInfo {
    std::string id;        // Aravis' device id, what `capture --camera aravis:<id>` takes
    std::string vendor, model, serial;
    std::string protocol;  // "USB3Vision", "GigEVision", "Fake"
    std::string address;   // IP address (GigE) or USB bus path
    std::string to_string() const;
};

// Every camera Aravis sees now (re-enumerates: USB bus, and a GigE discovery broadcast on each
// network interface). Aravis' own fake interface is not listed.
std::vector<AravisDeviceInfo> list_aravis_cameras();

struct AravisCameraOptions {
    int stream_margin_ms = 1000;  // frame wait = exposure + this (readout, transfer, trigger)
    int max_attempts = 3;         // per frame: a lost, incomplete or late frame is triggered again
    int buffers = 4;              // stream buffers queued with Aravis
    // GigE Vision: the packet size; 0 lets Aravis probe the largest that passes (jumbo frames
    // need the interface's MTU raised, docs/camera.md).
    int gige_packet_size = 0;
};

// Opens `device_id` (Aravis' id, an IP address for GigE, or "" for the first camera) as a
// CameraDevice: software-triggered, one frame per exposure, in the pixel format the camera was
// left in until set_pixel_format() (the capture asks Mono12).
[[nodiscard]] Result<std::unique_ptr<CameraDevice>> open_aravis_camera(const std::string& device_id,
                                                                        AravisCameraOptions options = {});

// The fake GigE Vision camera of the simulated bench: serves `sensor`'s frames on 127.0.0.1 until
// destroyed. One per process at a time (GVCP has one port per address).
class AravisFakeGvCamera {
  public:
    // Errors: Unsupported when Aravis cannot start the fake camera (the GVCP port is taken, no
    // loopback interface).
    [[nodiscard]] static Result<std::unique_ptr<AravisFakeGvCamera>> start(std::shared_ptr<CameraSimulator> sensor,
                                                                           const std::string& serial);
    ~AravisFakeGvCamera();
    AravisFakeGvCamera(const AravisFakeGvCamera&) = delete;
    AravisFakeGvCamera& operator=(const AravisFakeGvCamera&) = delete;

    // The id open_aravis_camera() takes to reach it ("127.0.0.1").
    std::string device_id() const;
    // Fault hooks for tests. stop(): the camera stops answering (its GVCP/GVSP thread ends, as a
    // camera that lost power). delay_next_frame_ms(): the next frame leaves that late (a frame
    // timeout on the host, then a stale frame arriving after it).
    void stop();
    bool running() const;
    void delay_next_frame_ms(int ms);
    int64_t frames_served() const;

  private:
    struct Impl;
    explicit AravisFakeGvCamera(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace brdfkit
