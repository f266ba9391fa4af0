// camera.h — driver for brdfkit's USB3 Vision-style machine-vision camera (docs/camera.md):
// GenCP register access over the control bulk pipe (U3VC READMEM/WRITEMEM with request ids,
// PENDING_ACK and bounded retries), the ABRM/SBRM/SIRM bootstrap, and frame streaming (leader,
// payload, trailer, with block ids) on the stream pipe. It only talks to a Transport, so the same
// code runs over libusb (real hardware or umockdev) and over the in-process simulator
// (camera_sim.h).
//
// Feature registers (exposure, gain, pixel format, ROI, acquisition start/stop, temperature and
// the filter wheel) sit at the fixed addresses of brdfkit's camera (docs/camera.md); its GenICam
// XML describes the same registers, and other GenICam cameras are driven through Aravis
// (camera_aravis.h), which interprets their XML. docs/camera.md, "Two camera backends".
//
// Colour: the camera is a monochrome sensor behind a four-position filter wheel (clear, red,
// green, blue), as lab photometry is done: one exposure per band, no demosaicing, every pixel
// sees every band.
//
// Errors (Result codes): Timeout (no valid acknowledgement / no frame in time, after retries),
// Protocol (the device broke the protocol: wrong magic, wrong request id, truncated or garbled
// replies, a stream that disagrees with itself), Transfer (USB failure, a partial frame),
// NotConnected (unplugged: drop the Camera and re-open), InvalidArgument (a value outside the
// camera's range, refused before anything is sent), Unsupported (GenCP status errors the device
// returned, e.g. a locked register). Every message names the device (Transport::describe()).
// Not thread-safe: one thread drives one Camera.
#pragma once
#include <brdfkit/acquisition/transport.h>
#include <brdfkit/core/result.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace brdfkit {

// PFNC codes. Mono12: the 12-bit ADC value in the low bits of a 16-bit little-endian word.
// Mono16: the same 12-bit value shifted left by 4 (the ADC has 12 bits; Mono16 only rescales to
// full 16-bit scale). Mono8: the 12-bit value shifted right by 4.
enum class PixelFormat : uint32_t {
    Mono8 = 0x01080001,
    Mono12 = 0x01100005,
    Mono16 = 0x01100007,
};
const char* to_string(PixelFormat format);

// Filter wheel position in front of the monochrome sensor.
enum class ColorFilter : uint32_t { Clear = 0, Red = 1, Green = 2, Blue = 3 };
const char* to_string(ColorFilter filter);

struct Roi {
    int width = 0, height = 0;
    int offset_x = 0, offset_y = 0;  // top-left corner on the sensor, pixels
    std::string to_string() const;   // "64x64+288+208"
};

// What the bootstrap registers say about the device.
struct CameraIdentity {
    std::string manufacturer, model, serial, device_version;
    uint32_t gencp_version = 0;         // major << 16 | minor
    int max_device_response_ms = 0;     // ABRM 0x1CC
    uint32_t max_command_transfer = 0;  // SBRM, bytes including the 12-byte header
    uint32_t max_ack_transfer = 0;
    uint64_t sbrm_address = 0, sirm_address = 0;
    int sensor_width = 0, sensor_height = 0;
    std::string to_string() const;      // "brdfkit U3V-SIM-1 serial CAM-0001 (version 1.0)"
};

// One image as delivered on the stream, with the settings the driver had applied.
struct Frame {
    int width = 0, height = 0;
    PixelFormat pixel_format = PixelFormat::Mono12;
    uint64_t block_id = 0;       // from the leader (= the trailer's)
    uint64_t timestamp_ns = 0;   // device clock at the start of the exposure
    std::vector<uint16_t> pixels;  // row-major, width*height, raw codes in pixel_format's scale
    double exposure_us = 0;
    double gain_db = 0;
    ColorFilter filter = ColorFilter::Clear;
    int offset_x = 0, offset_y = 0;
};

struct CameraOptions {
    // Acknowledgement timeout: max(the device's MaxDeviceResponseTime, floor_ms), capped; the
    // floor is Aravis's 5 ms. default_ms is used before the bootstrap registers are read.
    TimeoutPolicy control_timeouts{5, 30000, 5000};
    int max_attempts = 5;            // send attempts per command (Aravis retries 5 times)
    int stream_margin_ms = 1000;     // frame wait = exposure + this (readout, transfer)
    uint32_t max_transfer_size = 1u << 20;  // per bulk-IN payload transfer (usbfs-friendly)
};

struct CameraStats {
    int64_t frames = 0;           // complete frames delivered
    int64_t partial_frames = 0;   // frames whose trailer reported less payload than the leader
    int64_t lost_frames = 0;      // gaps in the block id sequence
    int64_t stream_errors = 0;    // protocol/transfer errors on the stream (each resynchronised)
    int64_t control_retries = 0;  // commands resent
    int64_t pending_acks = 0;     // PENDING_ACK replies seen
    std::string to_string() const;
};

// What a capture needs of a camera, whichever code drives it: brdfkit's own GenCP driver (Camera,
// below: the simulated bench and the fixed-address simulator over any Transport) or Aravis, for
// every GenICam camera (camera_aravis.h). docs/camera.md, "Two camera backends".
class CameraDevice {
  public:
    virtual ~CameraDevice() = default;

    virtual const CameraIdentity& identify() const = 0;
    virtual std::string describe() const = 0;  // names the device in every error

    // The exposure the camera applies, which may be the request rounded to the camera's
    // increment: read it back with exposure_us() and record that, never the request.
    [[nodiscard]] virtual Result<void> set_exposure_us(double exposure_us) = 0;
    [[nodiscard]] virtual Result<double> exposure_us() = 0;
    [[nodiscard]] virtual Result<void> set_gain_db(double gain_db) = 0;
    [[nodiscard]] virtual Result<void> set_pixel_format(PixelFormat format) = 0;
    [[nodiscard]] virtual Result<void> set_roi(const Roi& roi) = 0;
    [[nodiscard]] virtual Result<void> set_filter(ColorFilter filter) = 0;
    [[nodiscard]] virtual Result<double> temperature_c() = 0;
    [[nodiscard]] virtual Result<void> stop_acquisition() = 0;
    virtual bool acquiring() const = 0;
    // One frame with the settings last written; a lost or partial frame is a Transfer, Timeout or
    // Protocol error after which the next grab starts on a clean frame.
    [[nodiscard]] virtual Result<void> grab(Frame& frame) = 0;
    virtual const CameraStats& stats() const = 0;
    // Releases the device; later calls fail with NotConnected.
    virtual void close() = 0;
};

class Camera final : public CameraDevice {
  public:
    // Bootstraps the device on `transport` (which must reach the control and the streaming
    // interface): reads ABRM (identity, MaxDeviceResponseTime, SBRM address), SBRM (max command
    // and acknowledgement transfer sizes, SIRM address) and the sensor size, disables streaming
    // and clears the halt on the stream endpoint (a replugged camera may otherwise stall it).
    // Errors: those of the control channel; Protocol for implausible bootstrap values.
    [[nodiscard]] static Result<Camera> open(std::unique_ptr<Transport> transport, CameraOptions options = {});

    Camera(Camera&&) noexcept;
    Camera& operator=(Camera&&) noexcept;
    ~Camera() override;

    const CameraIdentity& identify() const override;
    std::string describe() const override;  // the transport's device name

    // Exposure in µs, [10, 60e6]; rounded to whole µs by the register.
    [[nodiscard]] Result<void> set_exposure_us(double exposure_us) override;
    [[nodiscard]] Result<double> exposure_us() override;
    // Analog gain in dB, [0, 24], in 0.01 dB steps; the factor is 10^(dB/20) on K (DN per e⁻).
    [[nodiscard]] Result<void> set_gain_db(double gain_db) override;
    [[nodiscard]] Result<double> gain_db();
    // Locked while acquiring (the device answers ACCESS_DENIED): stop first.
    [[nodiscard]] Result<void> set_pixel_format(PixelFormat format) override;
    [[nodiscard]] Result<PixelFormat> pixel_format();
    // Width/height ≥ 8; the ROI must lie on the sensor. Locked while acquiring.
    [[nodiscard]] Result<void> set_roi(const Roi& roi) override;
    [[nodiscard]] Result<Roi> roi();
    // Moves the filter wheel (slow: the device answers PENDING_ACK while the wheel turns).
    [[nodiscard]] Result<void> set_filter(ColorFilter filter) override;
    [[nodiscard]] Result<ColorFilter> filter();
    // Sensor temperature in °C.
    [[nodiscard]] Result<double> temperature_c() override;

    // Configures the stream interface (payload, leader/trailer and transfer sizes for the current
    // ROI and format), enables the stream and starts acquisition.
    [[nodiscard]] Result<void> start_acquisition();
    [[nodiscard]] Result<void> stop_acquisition() override;
    bool acquiring() const override;

    // Receives one frame (starts acquisition if needed): leader, payload, trailer; checks block
    // ids, image size and the payload against the trailer. A partial frame (the trailer reports
    // less valid payload, or a bad status) is counted and returned as a Transfer error; other
    // stream errors (no leader, wrong block id, payload disagreeing with the trailer) are Protocol
    // errors. After any stream error the stream is resynchronised (disabled, halt cleared,
    // re-enabled), so the next grab starts on a frame boundary. `frame.pixels` is reused.
    // The frame is tagged with the exposure, gain and filter last written; a setting changed
    // while acquiring applies from the next exposure the device starts (a frame already exposed
    // keeps the old one), so change settings between grabs, not during one.
    [[nodiscard]] Result<void> grab(Frame& frame) override;
    // `count` complete frames; partial frames are skipped (counted) up to `max_partial` of them.
    // Stops acquisition afterwards if it was not running before.
    [[nodiscard]] Result<std::vector<Frame>> acquire(int count, int max_partial = 3);

    // Raw register access (GenCP READMEM/WRITEMEM, split into the device's transfer sizes).
    [[nodiscard]] Result<std::vector<uint8_t>> read_memory(uint64_t address, size_t size);
    [[nodiscard]] Result<void> write_memory(uint64_t address, std::span<const uint8_t> data);
    [[nodiscard]] Result<uint32_t> read_u32(uint64_t address);
    [[nodiscard]] Result<uint64_t> read_u64(uint64_t address);
    [[nodiscard]] Result<void> write_u32(uint64_t address, uint32_t value);

    const CameraStats& stats() const override;
    // The request id of the last command sent (increments by one per command; resends reuse it).
    uint16_t last_request_id() const;
    // Releases the transport; later calls fail with NotConnected.
    void close() override;

  private:
    struct Impl;
    explicit Camera(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace brdfkit
