// transport_libusb.cpp — the Transport of transport.h over libusb-1.0: real hardware, or a
// umockdev testbed in the integration tests (tests/acquisition/umockdev/), which runs exactly
// this code against brdfkit's own device simulators.
//
// Design notes:
// - One libusb context per transport and one per enumeration. libusb contexts are independent
//   (thread-safe with respect to each other), a fresh context always scans the bus as it is now
//   (no stale device list after a replug), and a transport that died with its device takes
//   nothing shared down with it.
// - A transport is used from one thread at a time (as every driver does); different transports
//   may be used from different threads.
// - libusb treats a timeout of 0 as "wait forever"; every call here passes at least 1 ms so a
//   wait always has a deadline.
// - After LIBUSB_ERROR_NO_DEVICE the handle is closed at once and never touched again: every
//   later call fails with NotConnected and the caller re-opens by VID:PID and serial.
#include <brdfkit/acquisition/transport.h>
#include <brdfkit/core/text.h>
#include <brdfkit/core/log.h>

#include <libusb.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <optional>

namespace brdfkit {

namespace {

constexpr Logger kLog("acquisition");

// Bounded retries for errors after which the same transfer is safe to repeat (a signal
// interrupted the wait; nothing reached the device). Stalls, timeouts and unplugs are never
// retried here: the protocol layer decides (clear halt, abort sequence, re-open).
constexpr int kMaxInterruptedRetries = 3;
// String descriptors are read once at enumeration; a device that does not answer them in this
// time is listed without them.
constexpr int kStringDescriptorTimeoutMs = 500;
// Linux's default usbfs memory limit (usbcore.usbfs_memory_mb) when the parameter is unreadable.
constexpr long kDefaultUsbfsMemoryMb = 16;


std::string libusb_error_text(int code) {
    return std::string(libusb_error_name(code)) + " (" + libusb_strerror(static_cast<libusb_error>(code)) + ")";
}

int clamp_timeout_ms(int timeout_ms) { return std::max(1, timeout_ms); }

// The usbfs memory limit in bytes (0 = unlimited; docs/usb_testing.md): Linux refuses usbfs
// transfers beyond usbcore.usbfs_memory_mb (16 MB by default) with ENOMEM, which libusb reports
// as LIBUSB_ERROR_NO_MEM — a whole 12-bit 5 MP frame in one transfer does not fit.
long usbfs_memory_limit_bytes() {
    std::ifstream in("/sys/module/usbcore/parameters/usbfs_memory_mb");
    long mb = -1;
    if (!(in >> mb) || mb < 0) {
        kLog.debug(str("usbfs_memory_mb unreadable; assuming the kernel default of ", kDefaultUsbfsMemoryMb, " MB"));
        mb = kDefaultUsbfsMemoryMb;
    }
    return mb * 1024 * 1024;
}

// "1-3" or "1-3.2": bus and port chain as the kernel names the device.
std::string port_path(libusb_device* dev) {
    std::string s = std::to_string(libusb_get_bus_number(dev));
    uint8_t ports[8];
    const int n = libusb_get_port_numbers(dev, ports, sizeof ports);
    for (int i = 0; i < n; ++i) s += (i == 0 ? "-" : ".") + std::to_string(ports[i]);
    return s;
}

std::string read_string(libusb_device_handle* handle, uint8_t index) {
    if (index == 0) return {};
    unsigned char buf[256];
    // libusb_get_string_descriptor_ascii uses a fixed 1 s timeout; do it by hand to bound it.
    unsigned char langs[4] = {};
    int r = libusb_get_string_descriptor(handle, 0, 0, langs, sizeof langs);
    if (r < 4) return {};
    const uint16_t lang = static_cast<uint16_t>(langs[2] | (langs[3] << 8));
    r = libusb_control_transfer(handle, LIBUSB_ENDPOINT_IN, LIBUSB_REQUEST_GET_DESCRIPTOR,
                                static_cast<uint16_t>((LIBUSB_DT_STRING << 8) | index), lang, buf, sizeof buf,
                                kStringDescriptorTimeoutMs);
    if (r < 2 || buf[1] != LIBUSB_DT_STRING) return {};
    const int length = std::min<int>(r, buf[0]);
    std::string s;
    // UTF-16LE to ASCII; anything else becomes '?', as libusb_get_string_descriptor_ascii does.
    for (int i = 2; i + 1 < length; i += 2) {
        const unsigned c = buf[i] | (buf[i + 1] << 8);
        s += (c < 0x80 && c >= 0x20) ? static_cast<char>(c) : '?';
    }
    return s;
}

struct LibusbContext {
    libusb_context* ctx = nullptr;
    LibusbContext() = default;
    LibusbContext(const LibusbContext&) = delete;
    LibusbContext& operator=(const LibusbContext&) = delete;
    ~LibusbContext() {
        if (ctx) libusb_exit(ctx);
    }
};

Result<void> init_context(LibusbContext& c) {
    const int r = libusb_init(&c.ctx);
    if (r != LIBUSB_SUCCESS) {
        c.ctx = nullptr;
        return unexpected(ErrorCode::Io, "cannot initialise libusb: " + libusb_error_text(r));
    }
    return {};
}

bool matches(const libusb_device_descriptor& d, uint16_t vendor_id, uint16_t product_id) {
    // 0 is a wildcard, so a listing of one vendor's devices is possible.
    return (vendor_id == 0 || d.idVendor == vendor_id) && (product_id == 0 || d.idProduct == product_id);
}

// Fills `info` from the device descriptor and, if the device can be opened, its strings.
UsbDeviceInfo describe_device(libusb_device* dev, const libusb_device_descriptor& d, libusb_device_handle* open_handle) {
    UsbDeviceInfo info;
    info.vendor_id = d.idVendor;
    info.product_id = d.idProduct;
    info.bus = libusb_get_bus_number(dev);
    info.address = libusb_get_device_address(dev);
    libusb_device_handle* handle = open_handle;
    if (!handle) {
        const int r = libusb_open(dev, &handle);
        if (r != LIBUSB_SUCCESS) {
            kLog.debug(str("usb ", port_path(dev), " ", usb_id_string(d.idVendor, d.idProduct),
                           ": cannot open to read its strings: ", libusb_error_text(r)));
            return info;
        }
    }
    info.serial = read_string(handle, d.iSerialNumber);
    info.manufacturer = read_string(handle, d.iManufacturer);
    info.product = read_string(handle, d.iProduct);
    if (!open_handle) libusb_close(handle);
    return info;
}

class LibusbTransport final : public Transport {
  public:
    LibusbTransport(std::unique_ptr<LibusbContext> context, libusb_device_handle* handle, UsbDeviceInfo info,
                    std::string port)
        : context_(std::move(context)), handle_(handle), info_(std::move(info)) {
        describe_ = "usb " + port + " " + usb_id_string(info_.vendor_id, info_.product_id);
        if (!info_.serial.empty()) describe_ += " serial " + info_.serial;
        usbfs_limit_bytes_ = usbfs_memory_limit_bytes();
    }

    ~LibusbTransport() override { close(); }

    // Claims the interfaces, records the endpoints, clears every bulk endpoint's halt.
    Result<void> setup(const std::vector<int>& interfaces) {
        // The gonio's USBTMC interface is bound by Linux's usbtmc driver; detach it for the
        // time we hold the interface (libusb re-attaches it at release). Unsupported on some
        // platforms, which is not an error.
        const int detach = libusb_set_auto_detach_kernel_driver(handle_, 1);
        if (detach != LIBUSB_SUCCESS && detach != LIBUSB_ERROR_NOT_SUPPORTED)
            kLog.debug(describe_ + ": cannot enable kernel driver auto-detach: " + libusb_error_text(detach));

        libusb_device* dev = libusb_get_device(handle_);
        libusb_config_descriptor* config = nullptr;
        int r = libusb_get_active_config_descriptor(dev, &config);
        if (r != LIBUSB_SUCCESS) r = libusb_get_config_descriptor(dev, 0, &config);
        if (r != LIBUSB_SUCCESS)
            return unexpected(map_code(r), describe_ + ": cannot read the configuration descriptor: " + libusb_error_text(r));
        std::vector<uint8_t> bulk_endpoints;
        for (int number : interfaces) {
            const libusb_interface_descriptor* found = nullptr;
            for (int i = 0; i < config->bNumInterfaces && !found; ++i)
                for (int a = 0; a < config->interface[i].num_altsetting; ++a)
                    if (config->interface[i].altsetting[a].bInterfaceNumber == number &&
                        config->interface[i].altsetting[a].bAlternateSetting == 0)
                        found = &config->interface[i].altsetting[a];
            if (!found) {
                const int count = config->bNumInterfaces;
                libusb_free_config_descriptor(config);
                return unexpected(ErrorCode::NotFound, describe_ + ": has no interface " + std::to_string(number) +
                                                           " (it has " + std::to_string(count) + ")");
            }
            for (int e = 0; e < found->bNumEndpoints; ++e) {
                const libusb_endpoint_descriptor& ep = found->endpoint[e];
                // Bits 10..0 of wMaxPacketSize are the size; 12..11 are high-bandwidth extras.
                max_packet_[ep.bEndpointAddress] = static_cast<size_t>(ep.wMaxPacketSize & 0x7ff);
                if ((ep.bmAttributes & LIBUSB_TRANSFER_TYPE_MASK) == LIBUSB_TRANSFER_TYPE_BULK)
                    bulk_endpoints.push_back(ep.bEndpointAddress);
            }
        }
        libusb_free_config_descriptor(config);

        for (int number : interfaces) {
            r = libusb_claim_interface(handle_, number);
            if (r != LIBUSB_SUCCESS) {
                const ErrorCode code = r == LIBUSB_ERROR_NO_DEVICE ? ErrorCode::NotConnected : ErrorCode::Io;
                return unexpected(code, describe_ + ": cannot claim interface " + std::to_string(number) + ": " +
                                            libusb_error_text(r) +
                                            (r == LIBUSB_ERROR_BUSY ? " — another program holds it" : ""));
            }
            claimed_.push_back(number);
        }
        // docs/usb_testing.md: a replugged device may keep a halted endpoint or a stale data
        // toggle (Aravis issue #301); clearing the halt resets both.
        for (uint8_t ep : bulk_endpoints) {
            r = libusb_clear_halt(handle_, ep);
            if (r == LIBUSB_ERROR_NO_DEVICE) return dead("clearing the halt on endpoint " + hex(ep, 2));
            if (r != LIBUSB_SUCCESS)
                kLog.warning(describe_ + ": clearing the halt on endpoint " + hex(ep, 2) +
                             " at open failed: " + libusb_error_text(r));
        }
        return {};
    }

    Result<void> bulk_out(uint8_t endpoint, std::span<const uint8_t> data, int timeout_ms) override {
        if (auto e = check_usable()) return *e;
        if (endpoint & LIBUSB_ENDPOINT_IN)
            return unexpected(ErrorCode::InvalidArgument, describe_ + ": bulk OUT on IN endpoint " + hex(endpoint, 2));
        if (data.size() > static_cast<size_t>(std::numeric_limits<int>::max()))
            return unexpected(ErrorCode::InvalidArgument, describe_ + ": bulk OUT of " + std::to_string(data.size()) + " bytes is too large");
        warn_usbfs_limit(data.size());
        for (int attempt = 0;; ++attempt) {
            int transferred = 0;
            // libusb's buffer is non-const but an OUT transfer only reads it.
            const int r = libusb_bulk_transfer(handle_, endpoint, const_cast<uint8_t*>(data.data()),
                                               static_cast<int>(data.size()), &transferred, clamp_timeout_ms(timeout_ms));
            if (r == LIBUSB_SUCCESS) {
                if (static_cast<size_t>(transferred) != data.size())
                    return unexpected(ErrorCode::Transfer, describe_ + ": bulk OUT on " + hex(endpoint, 2) + " sent " +
                                                               std::to_string(transferred) + " of " +
                                                               std::to_string(data.size()) + " bytes");
                return {};
            }
            // Repeating an OUT is safe only when nothing of it reached the device.
            if (r == LIBUSB_ERROR_INTERRUPTED && transferred == 0 && attempt < kMaxInterruptedRetries) continue;
            if (r == LIBUSB_ERROR_TIMEOUT)
                return unexpected(ErrorCode::Timeout, describe_ + ": bulk OUT on " + hex(endpoint, 2) +
                                                          " timed out after " + std::to_string(timeout_ms) + " ms (" +
                                                          std::to_string(transferred) + " of " +
                                                          std::to_string(data.size()) + " bytes sent)");
            return transfer_error(r, "bulk OUT", endpoint);
        }
    }

    Result<size_t> bulk_in(uint8_t endpoint, std::span<uint8_t> buffer, int timeout_ms) override {
        if (auto e = check_usable()) return *e;
        if (!(endpoint & LIBUSB_ENDPOINT_IN))
            return unexpected(ErrorCode::InvalidArgument, describe_ + ": bulk IN on OUT endpoint " + hex(endpoint, 2));
        if (buffer.size() > static_cast<size_t>(std::numeric_limits<int>::max()))
            return unexpected(ErrorCode::InvalidArgument, describe_ + ": bulk IN of " + std::to_string(buffer.size()) + " bytes is too large");
        warn_usbfs_limit(buffer.size());
        for (int attempt = 0;; ++attempt) {
            int transferred = 0;
            const int r = libusb_bulk_transfer(handle_, endpoint, buffer.data(), static_cast<int>(buffer.size()),
                                               &transferred, clamp_timeout_ms(timeout_ms));
            if (r == LIBUSB_SUCCESS) return static_cast<size_t>(transferred);
            // Bytes that did arrive before the deadline are the device's answer, not lost.
            if (r == LIBUSB_ERROR_TIMEOUT && transferred > 0) return static_cast<size_t>(transferred);
            if (r == LIBUSB_ERROR_INTERRUPTED && transferred == 0 && attempt < kMaxInterruptedRetries) continue;
            if (r == LIBUSB_ERROR_TIMEOUT)
                return unexpected(ErrorCode::Timeout, describe_ + ": no data on endpoint " + hex(endpoint, 2) +
                                                          " within " + std::to_string(timeout_ms) + " ms");
            return transfer_error(r, "bulk IN", endpoint);
        }
    }

    Result<size_t> control(const ControlSetup& setup, std::span<uint8_t> data, int timeout_ms) override {
        if (auto e = check_usable()) return *e;
        if (data.size() > 0xffff)
            return unexpected(ErrorCode::InvalidArgument, describe_ + ": control transfer of " +
                                                              std::to_string(data.size()) + " bytes (max 65535)");
        for (int attempt = 0;; ++attempt) {
            const int r = libusb_control_transfer(handle_, setup.request_type, setup.request, setup.value, setup.index,
                                                  data.data(), static_cast<uint16_t>(data.size()),
                                                  static_cast<unsigned>(clamp_timeout_ms(timeout_ms)));
            if (r >= 0) return static_cast<size_t>(r);
            // A control request may have side effects on the device; only an interrupted wait
            // for an IN request (a read) is repeated.
            if (r == LIBUSB_ERROR_INTERRUPTED && (setup.request_type & 0x80) && attempt < kMaxInterruptedRetries) continue;
            if (r == LIBUSB_ERROR_TIMEOUT)
                return unexpected(ErrorCode::Timeout, describe_ + ": control request " + std::to_string(setup.request) +
                                                          " timed out after " + std::to_string(timeout_ms) + " ms");
            if (r == LIBUSB_ERROR_PIPE)
                return unexpected(ErrorCode::Transfer, describe_ + ": control request " + std::to_string(setup.request) +
                                                           " (bmRequestType " + hex(setup.request_type, 2) +
                                                           ") stalled: the device refused it");
            return transfer_error(r, "control", 0);
        }
    }

    Result<void> clear_halt(uint8_t endpoint) override {
        if (auto e = check_usable()) return *e;
        const int r = libusb_clear_halt(handle_, endpoint);
        if (r == LIBUSB_SUCCESS) return {};
        return transfer_error(r, "clear halt", endpoint);
    }

    size_t max_packet_size(uint8_t endpoint) const override {
        auto it = max_packet_.find(endpoint);
        // Only endpoints of claimed interfaces are known; 512 is the high-speed bulk size.
        return it != max_packet_.end() && it->second > 0 ? it->second : 512;
    }

    void close() override {
        if (!handle_) return;
        if (!dead_)
            for (int number : claimed_) libusb_release_interface(handle_, number);
        claimed_.clear();
        libusb_close(handle_);
        handle_ = nullptr;
    }

    const UsbDeviceInfo& info() const override { return info_; }
    std::string describe() const override { return describe_; }

    // Marks the device gone, drops the handle and returns the error to report.
    Error dead(const std::string& during) {
        dead_ = true;
        close();
        return Error{ErrorCode::NotConnected,
                     describe_ + ": device unplugged during " + during + " (re-open it by VID:PID and serial)"};
    }

  private:
    static ErrorCode map_code(int r) {
        switch (r) {
            case LIBUSB_ERROR_TIMEOUT: return ErrorCode::Timeout;
            case LIBUSB_ERROR_NO_DEVICE: return ErrorCode::NotConnected;
            case LIBUSB_ERROR_ACCESS:
            case LIBUSB_ERROR_BUSY:
            case LIBUSB_ERROR_IO:
            case LIBUSB_ERROR_NO_MEM: return ErrorCode::Io;
            case LIBUSB_ERROR_INVALID_PARAM: return ErrorCode::InvalidArgument;
            case LIBUSB_ERROR_NOT_FOUND: return ErrorCode::NotFound;
            default: return ErrorCode::Transfer;
        }
    }

    std::optional<Error> check_usable() const {
        if (dead_) return Error{ErrorCode::NotConnected, describe_ + ": device was unplugged; re-open it by VID:PID and serial"};
        if (!handle_) return Error{ErrorCode::NotConnected, describe_ + ": transport is closed"};
        return std::nullopt;
    }

    Error transfer_error(int r, const char* what, uint8_t endpoint) {
        const std::string where = std::string(what) + " on endpoint " + hex(endpoint, 2);
        switch (r) {
            case LIBUSB_ERROR_NO_DEVICE: return dead(where);
            case LIBUSB_ERROR_PIPE:
                return Error{ErrorCode::Transfer, describe_ + ": " + where + " stalled (clear the halt and retry)"};
            case LIBUSB_ERROR_OVERFLOW:
                return Error{ErrorCode::Transfer, describe_ + ": " + where +
                                                      " overflowed: the device sent more than the buffer holds"};
            case LIBUSB_ERROR_NO_MEM:
                return Error{ErrorCode::Io, describe_ + ": " + where + " refused for lack of memory (" +
                                                libusb_error_text(r) +
                                                "); on Linux check /sys/module/usbcore/parameters/usbfs_memory_mb"};
            default: return Error{map_code(r), describe_ + ": " + where + " failed: " + libusb_error_text(r)};
        }
    }

    void warn_usbfs_limit(size_t bytes) {
        if (usbfs_limit_bytes_ <= 0 || bytes <= static_cast<size_t>(usbfs_limit_bytes_) || usbfs_warned_) return;
        usbfs_warned_ = true;
        kLog.warning(str(describe_, ": a transfer of ", bytes, " bytes exceeds Linux's usbfs memory limit of ",
                         usbfs_limit_bytes_ / (1024 * 1024),
                         " MB and will likely fail; raise it (as root: echo 0 > "
                         "/sys/module/usbcore/parameters/usbfs_memory_mb) or transfer in smaller pieces"));
    }

    std::unique_ptr<LibusbContext> context_;
    libusb_device_handle* handle_ = nullptr;
    UsbDeviceInfo info_;
    std::string describe_;
    std::map<uint8_t, size_t> max_packet_;
    std::vector<int> claimed_;
    long usbfs_limit_bytes_ = 0;
    bool usbfs_warned_ = false;
    bool dead_ = false;
};

struct DeviceList {
    libusb_device** list = nullptr;
    ssize_t count = 0;
    DeviceList() = default;
    DeviceList(const DeviceList&) = delete;
    DeviceList& operator=(const DeviceList&) = delete;
    ~DeviceList() { reset(); }
    void reset() {
        if (list) libusb_free_device_list(list, 1);
        list = nullptr;
        count = 0;
    }
};

Result<void> get_devices(libusb_context* ctx, DeviceList& devices) {
    devices.count = libusb_get_device_list(ctx, &devices.list);
    if (devices.count < 0) {
        devices.list = nullptr;
        return unexpected(ErrorCode::Io, "cannot list USB devices: " + libusb_error_text(static_cast<int>(devices.count)));
    }
    return {};
}

}  // namespace

Result<std::vector<UsbDeviceInfo>> enumerate_usb_devices(uint16_t vendor_id, uint16_t product_id) {
    LibusbContext context;
    BRDFKIT_TRY(init_context(context));
    DeviceList devices;
    BRDFKIT_TRY(get_devices(context.ctx, devices));
    std::vector<UsbDeviceInfo> found;
    for (ssize_t i = 0; i < devices.count; ++i) {
        libusb_device_descriptor d;
        if (libusb_get_device_descriptor(devices.list[i], &d) != LIBUSB_SUCCESS) continue;
        if (!matches(d, vendor_id, product_id)) continue;
        found.push_back(describe_device(devices.list[i], d, nullptr));
    }
    return found;
}

Result<std::unique_ptr<Transport>> open_usb_transport(const UsbDeviceSelector& selector) {
    if (selector.interfaces.empty())
        return unexpected(ErrorCode::InvalidArgument, "usb " + selector.to_string() + ": no interface to claim given");
    auto context = std::make_unique<LibusbContext>();
    BRDFKIT_TRY(init_context(*context));
    DeviceList devices;
    BRDFKIT_TRY(get_devices(context->ctx, devices));

    std::vector<std::string> seen;  // what matched VID:PID, for the error message
    std::optional<Error> open_error;
    for (ssize_t i = 0; i < devices.count; ++i) {
        libusb_device* dev = devices.list[i];
        libusb_device_descriptor d;
        if (libusb_get_device_descriptor(dev, &d) != LIBUSB_SUCCESS) continue;
        if (d.idVendor != selector.vendor_id || d.idProduct != selector.product_id) continue;
        const std::string port = port_path(dev);
        libusb_device_handle* handle = nullptr;
        const int r = libusb_open(dev, &handle);
        if (r != LIBUSB_SUCCESS) {
            std::string why = libusb_error_text(r);
            if (r == LIBUSB_ERROR_ACCESS) why += " — no permission on its /dev/bus/usb node (a udev rule grants it)";
            seen.push_back("usb " + port + " (cannot open: " + why + ")");
            open_error = Error{r == LIBUSB_ERROR_NO_DEVICE ? ErrorCode::NotConnected : ErrorCode::Io,
                               "usb " + port + " " + selector.to_string() + ": cannot open: " + why};
            continue;
        }
        UsbDeviceInfo info = describe_device(dev, d, handle);
        if (!selector.serial.empty() && info.serial != selector.serial) {
            seen.push_back("usb " + port + " serial " + (info.serial.empty() ? "(none)" : info.serial));
            libusb_close(handle);
            continue;
        }
        // The handle holds its own reference to the device: drop the list now, while the
        // context lives (a failed setup below destroys the context with the transport).
        devices.reset();
        auto transport = std::make_unique<LibusbTransport>(std::move(context), handle, std::move(info), port);
        BRDFKIT_TRY(transport->setup(selector.interfaces));
        kLog.debug("opened " + transport->describe());
        return std::unique_ptr<Transport>(std::move(transport));
    }
    // Only one candidate and it could not be opened: that error says most.
    if (open_error && seen.size() == 1) return unexpected(*open_error);
    std::string message = "no USB device " + selector.to_string() + " connected";
    if (!seen.empty()) {
        message += "; found with this VID:PID:";
        for (const std::string& s : seen) message += " [" + s + "]";
    }
    return unexpected(ErrorCode::NotFound, message);
}

}  // namespace brdfkit
