// usb_device_model.h — a USB device in software: what a simulator implements so that both the
// simulated transport (in process) and the umockdev bridge (the real libusb path) can talk to
// it. The model sees exactly the transfers a real device would: bulk OUT/IN per endpoint,
// control transfers and clear-halt, and answers with data or with the outcome a real device
// can produce (stall, nothing yet, gone).
//
// Time: every model runs on a virtual clock (VirtualClock, in seconds). Work the device does —
// a motor move, an exposure — advances it; the simulated transport lets it run up to the
// caller's deadline when it waits for data, so a 20 s move costs no wall time in tests.
#pragma once
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace brdfkit {

// Atomic: a camera front end that serves frames from its own thread (the Aravis fake GigE Vision
// camera, camera_aravis.h) advances it while the host reads it.
class VirtualClock {
  public:
    double now_s() const { return now_s_.load(std::memory_order_acquire); }
    void advance_to(double t_s) {
        double now = now_s_.load(std::memory_order_acquire);
        while (t_s > now && !now_s_.compare_exchange_weak(now, t_s, std::memory_order_acq_rel)) {
        }
    }
    void advance_by(double dt_s) {
        if (!(dt_s > 0)) return;
        double now = now_s_.load(std::memory_order_acquire);
        while (!now_s_.compare_exchange_weak(now, now + dt_s, std::memory_order_acq_rel)) {
        }
    }

  private:
    std::atomic<double> now_s_{0};
};

// The outcome of one transfer as the device would produce it.
enum class UsbTransferStatus {
    Ok,         // completed; for IN, `data` holds the bytes (maybe a short packet)
    NotReady,   // IN: nothing to send yet (the host's transfer waits, then times out)
    Stall,      // the endpoint is halted until clear_halt
    NoDevice,   // unplugged
};

struct UsbEndpointDescriptor {
    uint8_t address = 0;        // 0x01..0x0f OUT, 0x81..0x8f IN
    uint8_t attributes = 2;     // 2 bulk, 3 interrupt
    uint16_t max_packet_size = 512;
};

struct UsbInterfaceDescriptor {
    uint8_t number = 0;
    uint8_t interface_class = 0, interface_subclass = 0, interface_protocol = 0;
    std::vector<UsbEndpointDescriptor> endpoints;
};

// Enough of a device's descriptors to enumerate it (umockdev builds sysfs and the
// usbfs descriptor blob from them).
struct UsbDescriptors {
    uint16_t vendor_id = 0, product_id = 0, bcd_device = 0x0100;
    uint8_t device_class = 0, device_subclass = 0, device_protocol = 0;
    std::string manufacturer, product, serial;
    std::vector<UsbInterfaceDescriptor> interfaces;
};

class UsbDeviceModel {
  public:
    virtual ~UsbDeviceModel() = default;

    virtual const UsbDescriptors& descriptors() const = 0;

    // The host wrote `data` to bulk-OUT `endpoint`.
    virtual UsbTransferStatus bulk_out(uint8_t endpoint, std::span<const uint8_t> data) = 0;
    // The host asks for up to `max_length` bytes from bulk-IN `endpoint`; the device may run its
    // virtual clock up to `deadline_s` to produce them. Ok fills `data` (≤ max_length bytes).
    virtual UsbTransferStatus bulk_in(uint8_t endpoint, size_t max_length, double deadline_s,
                                      std::vector<uint8_t>& data) = 0;
    // A control transfer; for IN requests the device fills `data` (≤ max_length bytes); for OUT
    // requests `data` holds the host's bytes.
    virtual UsbTransferStatus control(uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                                      size_t max_length, std::vector<uint8_t>& data) = 0;
    virtual UsbTransferStatus clear_halt(uint8_t endpoint) = 0;

    // Plug state, for fault injection: an unplugged model answers NoDevice until replugged.
    virtual bool connected() const = 0;

    virtual VirtualClock& clock() = 0;
};

}  // namespace brdfkit
