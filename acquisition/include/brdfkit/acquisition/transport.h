// transport.h — the byte pipe between a device protocol (gonio.h, camera.h) and a USB device.
// Two implementations: libusb (transport_libusb.cpp, real hardware or umockdev) and a simulated
// one that hands the same bytes to an in-process device model (usb_device_model.h). The protocol
// code above is the same for both, so the simulators exercise it byte by byte.
//
// Errors (Result codes): Timeout (no data within the deadline), Transfer (stall — the caller may
// clear_halt and retry — overflow, or another USB failure), NotConnected (the device went away:
// every later call fails the same way; drop the transport and re-open by VID:PID and serial),
// NotFound (no matching device at open), Io (permissions, claim failures), InvalidArgument.
// Messages name the device ("usb 1-3 1209:b0a1 serial GONIO-0001").
#pragma once
#include <brdfkit/core/result.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace brdfkit {

// "1209:b0a1": how VID:PID pairs are written in every message.
std::string usb_id_string(uint16_t vendor_id, uint16_t product_id);

// What to open: VID:PID and, when several such devices are connected, the serial number.
struct UsbDeviceSelector {
    uint16_t vendor_id = 0;
    uint16_t product_id = 0;
    std::string serial;  // empty: the first device with this VID:PID
    std::vector<int> interfaces{0};  // claimed at open (a camera: control and streaming)

    std::string to_string() const;  // "1209:b0a1 serial GONIO-0001"
};

// A device seen on the bus.
struct UsbDeviceInfo {
    uint16_t vendor_id = 0, product_id = 0;
    std::string serial, manufacturer, product;
    int bus = 0, address = 0;

    std::string to_string() const;
};

// Per-operation timeouts: max(what the device reports, floor_ms), capped at cap_ms.
struct TimeoutPolicy {
    int floor_ms = 100;
    int cap_ms = 30000;
    int default_ms = 5000;

    int effective(int device_reported_ms) const;
};

// bmRequestType/bRequest/wValue/wIndex of a control transfer; the direction bit (0x80) of
// request_type says whether `data` is read (IN) or written (OUT).
struct ControlSetup {
    uint8_t request_type = 0;
    uint8_t request = 0;
    uint16_t value = 0;
    uint16_t index = 0;
};

class Transport {
  public:
    virtual ~Transport() = default;

    // Writes all of `data` to bulk-OUT `endpoint` (0x01..0x0f) within `timeout_ms`.
    [[nodiscard]] virtual Result<void> bulk_out(uint8_t endpoint, std::span<const uint8_t> data, int timeout_ms) = 0;
    // One bulk-IN transfer of at most buffer.size() bytes from `endpoint` (0x81..0x8f); returns
    // the byte count (a short packet ends a transfer early). Timeout if nothing arrives in time.
    [[nodiscard]] virtual Result<size_t> bulk_in(uint8_t endpoint, std::span<uint8_t> buffer, int timeout_ms) = 0;
    // A control transfer on endpoint 0; returns the bytes transferred.
    [[nodiscard]] virtual Result<size_t> control(const ControlSetup& setup, std::span<uint8_t> data, int timeout_ms) = 0;
    // Clears a halt (stall) on `endpoint`, resetting its data toggle.
    [[nodiscard]] virtual Result<void> clear_halt(uint8_t endpoint) = 0;
    // wMaxPacketSize of `endpoint` (a short packet is one shorter than this).
    virtual size_t max_packet_size(uint8_t endpoint) const = 0;
    // Releases the interface and closes the device; later calls fail with NotConnected.
    virtual void close() = 0;

    virtual const UsbDeviceInfo& info() const = 0;
    // "usb 1-3 1209:b0a1 serial GONIO-0001" or "sim 1209:b0a1 serial GONIO-0001".
    virtual std::string describe() const = 0;
};

// Opens and enumerates real (or umockdev-emulated) devices through libusb. The kernel driver
// (usbtmc for the gonio) is detached automatically; the interface is claimed at open and every
// endpoint's halt is cleared (a replugged device may otherwise misbehave).
[[nodiscard]] Result<std::vector<UsbDeviceInfo>> enumerate_usb_devices(uint16_t vendor_id, uint16_t product_id);
[[nodiscard]] Result<std::unique_ptr<Transport>> open_usb_transport(const UsbDeviceSelector& selector);

}  // namespace brdfkit
