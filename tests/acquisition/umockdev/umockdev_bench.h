// umockdev_bench.h — a USB bus in a test process: brdfkit's own device models (UsbDeviceModel,
// usb_device_model.h) answer the real libusb code (transport_libusb.cpp) through umockdev.
//
// A UmockdevBench owns one UMockdevTestbed (a private /sys and /dev that libumockdev-preload
// shows the process instead of the real ones) with a root hub on bus 1. add_device() builds a
// device's sysfs record from the model's descriptors (busnum, devnum, speed,
// bConfigurationValue and the usbfs "descriptors" blob) and its /dev/bus/usb/001/DDD node, and
// attaches a UMockdevIoctlBase handler that serves the usbfs ioctls libusb issues:
//   GET_CAPABILITIES, CLAIMINTERFACE / RELEASEINTERFACE / DISCONNECT_CLAIM, SETINTERFACE,
//   SETCONFIGURATION, CONNECTINFO, GET_SPEED, GETDRIVER, RESET(EP), CLEAR_HALT → model
//   clear_halt, CONTROL (synchronous) → model control, SUBMITURB → queue, REAPURB(NDELAY) →
//   the next finished URB (EAGAIN when none), DISCARDURB → the URB comes back as -ENOENT.
// A bulk-OUT the model answers NotReady (NAK) stays pending the same way. Several IN URBs may be
// in flight on one endpoint (asynchronous libusb transfers); they complete in submission order.
// Bulk/interrupt URBs go to the model's bulk_out / bulk_in; control URBs to control(), except
// the standard GET_DESCRIPTOR / GET_STATUS requests, which the bench answers from the
// descriptors as a USB device's firmware would. Device outcomes map to URB statuses as the
// kernel reports them: Stall → -EPIPE, NoDevice → -ENODEV (and every later ioctl fails with
// ENODEV), NotReady → the URB stays pending, so libusb's own timeout fires and discards it.
//
// Time: a URB carries no timeout, so bulk-IN asks the model with a generous virtual deadline
// (kVirtualWaitS beyond its clock): device-side waits — a 20 s move — finish at once in wall
// time; a silent device still returns NotReady and the host's real timeout runs out.
//
// Threads: umockdev runs the handler on a worker thread with its own GMainContext. The bench
// serialises model calls with one mutex per device. Tests touch a model only between
// transport calls (no URB of theirs is then in flight).
//
// Requires running under umockdev-wrapper (LD_PRELOAD of libumockdev-preload); see
// tests/CMakeLists.txt and docs/usb_testing.md.
#pragma once
#include <brdfkit/acquisition/usb_device_model.h>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

typedef struct _UMockdevTestbed UMockdevTestbed;

namespace brdfkit::test {

// Virtual seconds a bulk-IN URB lets the device run its clock to produce data.
inline constexpr double kVirtualWaitS = 120.0;

struct UmockdevPlug;  // one plugged-in instance of a device (its node, handler, URB queues)

class UmockdevBench {
  public:
    UmockdevBench();
    ~UmockdevBench();
    UmockdevBench(const UmockdevBench&) = delete;
    UmockdevBench& operator=(const UmockdevBench&) = delete;

    // Plugs `model` into root-hub port `port` (1..15) of bus 1; returns the device's id.
    int add_device(std::shared_ptr<UsbDeviceModel> model, int port);
    // Unplugs device `id` the way the kernel reports it: in-flight URBs end with -ENODEV, later
    // ioctls on its open handles fail with ENODEV, a "remove" uevent goes out and its sysfs
    // record and /dev node disappear. Idempotent.
    void unplug(int id);
    // Plugs device `id` in again at the same port, with the next device address (as the kernel
    // gives a re-enumerated device), fresh usbfs state and an "add" uevent.
    void replug(int id);
    bool plugged(int id) const;
    // The device's sysfs path (/sys/devices/usb1/1-PORT) and current node (/dev/bus/usb/001/DDD).
    std::string sysfs_path(int id) const;
    std::string devnode(int id) const;

    // Counters of what crossed the bus, for tests that check the transport's behaviour.
    struct Stats {
        int submitted = 0, reaped = 0, discarded = 0, clear_halts = 0, claims = 0, control_urbs = 0;
    };
    Stats stats(int id) const;

    // Writes /sys/module/usbcore/parameters/usbfs_memory_mb in the testbed.
    void set_usbfs_memory_mb(int mb);

    UMockdevTestbed* testbed() { return testbed_; }

  private:
    struct Device;
    void plug_in(Device& d);

    UMockdevTestbed* testbed_ = nullptr;
    std::vector<std::unique_ptr<Device>> devices_;
    int next_devnum_ = 2;  // 1 is the root hub
};

// The usbfs "descriptors" blob of a device (device descriptor, then the configuration with
// its interface association, interfaces and endpoints), as Linux exposes it in sysfs.
std::vector<uint8_t> usb_descriptor_blob(const UsbDescriptors& d);

// Why the umockdev tests cannot run here, or empty when they can (the process runs under
// libumockdev-preload). Tests GTEST_SKIP() with this reason.
std::string umockdev_unavailable_reason();

}  // namespace brdfkit::test
