// umockdev_bench.cpp — see umockdev_bench.h. The usbfs ABI here is Linux's
// <linux/usbdevice_fs.h>; libusb 1.0.26's Linux backend is the client being served.
#include "umockdev_bench.h"

#include <umockdev.h>

#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace brdfkit::test {

namespace {

// g_autoptr-like holder for UMockdevIoctlData references.
struct DataRef {
    UMockdevIoctlData* p = nullptr;
    DataRef() = default;
    explicit DataRef(UMockdevIoctlData* d) : p(d) {}
    DataRef(const DataRef& o) : p(o.p ? umockdev_ioctl_data_ref(o.p) : nullptr) {}
    DataRef(DataRef&& o) noexcept : p(o.p) { o.p = nullptr; }
    DataRef& operator=(DataRef o) noexcept {
        std::swap(p, o.p);
        return *this;
    }
    ~DataRef() {
        if (p) umockdev_ioctl_data_unref(p);
    }
    explicit operator bool() const { return p != nullptr; }
};

void put16(std::vector<uint8_t>& v, uint16_t x) {
    v.push_back(static_cast<uint8_t>(x & 0xff));
    v.push_back(static_cast<uint8_t>(x >> 8));
}

std::string hex_string(const std::vector<uint8_t>& bytes) {
    std::string s;
    char buf[4];
    for (uint8_t b : bytes) {
        std::snprintf(buf, sizeof buf, "%02x", b);
        s += buf;
    }
    return s;
}

std::string three_digits(int n) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "%03d", n);
    return buf;
}

// A URB the client submitted and the device has not finished, or finished and not reaped.
struct Urb {
    DataRef urb;     // the resolved struct usbdevfs_urb (local copy, written back on reap)
    DataRef buffer;  // its resolved buffer
    uint8_t type = 0, endpoint = 0;
    int status = 0;
    int actual_length = 0;
    std::vector<uint8_t> in_data;  // IN: bytes to copy into the buffer at reap
};

}  // namespace

// One plugged-in instance of a device. Kept alive until the bench goes, because a client may
// still hold an fd to a node whose device was unplugged.
struct UmockdevPlug {
    std::shared_ptr<UsbDeviceModel> model;
    std::mutex* mutex = nullptr;  // the device's, shared by all its plugs
    UmockdevBench::Stats* stats = nullptr;
    UMockdevIoctlBase* handler = nullptr;
    std::string devnode;
    int devnum = 0;
    bool gone = false;
    bool retry_pending = false;  // something changed since the pending IN URBs last asked
    std::deque<Urb> pending;     // IN URBs waiting for the device (NotReady)
    std::deque<Urb> finished;    // ready to reap, in completion order

    gboolean handle(UMockdevIoctlClient* client);

  private:
    void complete_in(Urb& u, UsbTransferStatus s, std::vector<uint8_t>&& data);
    void submit(UMockdevIoctlClient* client, UMockdevIoctlData* arg);
    void run_control_urb(Urb& u);
    bool standard_request(const uint8_t* setup, size_t max_length, std::vector<uint8_t>& out) const;
    void retry_pending_in();
    void mark_gone();
};

struct UmockdevBench::Device {
    int id = 0, port = 0;
    std::shared_ptr<UsbDeviceModel> model;
    std::mutex mutex;
    Stats stats;
    std::vector<std::unique_ptr<UmockdevPlug>> plugs;  // the last one is current
    bool plugged = false;
    std::string sysfs_rel() const { return "/devices/usb1/1-" + std::to_string(port); }
};

namespace {

int status_errno(UsbTransferStatus s) {
    switch (s) {
        case UsbTransferStatus::Ok: return 0;
        case UsbTransferStatus::Stall: return EPIPE;
        case UsbTransferStatus::NoDevice: return ENODEV;
        case UsbTransferStatus::NotReady: return EAGAIN;
    }
    return EIO;
}

gboolean on_handle_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer user_data) {
    return static_cast<UmockdevPlug*>(user_data)->handle(client);
}

}  // namespace

std::vector<uint8_t> usb_descriptor_blob(const UsbDescriptors& d) {
    // Device descriptor (USB 2.0 §9.6.1); strings 1 manufacturer, 2 product, 3 serial.
    // Its first two bytes initialise the vector: v.insert(v.end(), {18, 0x01}) into the empty
    // vector makes GCC 12 at -O3 warn a false -Wstringop-overflow (moving the zero old
    // elements, "writing 1 or more bytes into a region of size 0").
    std::vector<uint8_t> v{18, 0x01};
    put16(v, 0x0200);
    v.insert(v.end(), {d.device_class, d.device_subclass, d.device_protocol, 64});
    put16(v, d.vendor_id);
    put16(v, d.product_id);
    put16(v, d.bcd_device);
    v.insert(v.end(), {static_cast<uint8_t>(d.manufacturer.empty() ? 0 : 1),
                       static_cast<uint8_t>(d.product.empty() ? 0 : 2),
                       static_cast<uint8_t>(d.serial.empty() ? 0 : 3), 1});
    // Configuration 1, then (for a 0xEF/0x02/0x01 device) one interface association covering
    // all interfaces, then each interface with its endpoints.
    const size_t config_at = v.size();
    v.insert(v.end(), {9, 0x02, 0, 0, static_cast<uint8_t>(d.interfaces.size()), 1, 0, 0x80, 250});
    if (d.device_class == 0xEF && d.device_subclass == 0x02 && d.device_protocol == 0x01 && !d.interfaces.empty())
        v.insert(v.end(), {8, 0x0B, d.interfaces.front().number, static_cast<uint8_t>(d.interfaces.size()),
                           d.interfaces.front().interface_class, d.interfaces.front().interface_subclass, 0, 0});
    for (const UsbInterfaceDescriptor& i : d.interfaces) {
        v.insert(v.end(), {9, 0x04, i.number, 0, static_cast<uint8_t>(i.endpoints.size()), i.interface_class,
                           i.interface_subclass, i.interface_protocol, 0});
        for (const UsbEndpointDescriptor& e : i.endpoints) {
            v.insert(v.end(), {7, 0x05, e.address, e.attributes});
            put16(v, e.max_packet_size);
            v.push_back(e.attributes == 3 ? 4 : 0);  // bInterval: 2^(4-1) microframes for interrupt
        }
    }
    const size_t total = v.size() - config_at;
    v[config_at + 2] = static_cast<uint8_t>(total & 0xff);
    v[config_at + 3] = static_cast<uint8_t>(total >> 8);
    return v;
}

std::string umockdev_unavailable_reason() {
    // umockdev_in_mock_environment() returned false under umockdev-wrapper here
    // (docs/usb_testing.md), so look for the preload library directly.
    const char* preload = std::getenv("LD_PRELOAD");
    if (!preload || !std::strstr(preload, "umockdev-preload"))
        return "not running under umockdev-wrapper (libumockdev-preload is not in LD_PRELOAD); "
               "run through ctest, or: umockdev-wrapper ./acquisition_umockdev_tests";
    return {};
}

// ---------------------------------------------------------------------------------------------
// The usbfs ioctl handler (runs on the testbed's worker thread).

void UmockdevPlug::mark_gone() {
    if (gone) return;
    gone = true;
    // The kernel kills every URB of a disconnected device; with REAP_AFTER_DISCONNECT they can
    // still be reaped, with -ENODEV.
    for (Urb& u : pending) {
        u.status = -ENODEV;
        u.actual_length = 0;
        finished.push_back(std::move(u));
    }
    pending.clear();
}

void UmockdevPlug::complete_in(Urb& u, UsbTransferStatus s, std::vector<uint8_t>&& data) {
    u.actual_length = 0;
    switch (s) {
        case UsbTransferStatus::Ok:
            if (data.size() > static_cast<size_t>(u.buffer.p->data_len)) {
                // The device sent more than the host asked for: babble, as the kernel reports it.
                u.status = -EOVERFLOW;
                u.in_data.assign(data.begin(), data.begin() + u.buffer.p->data_len);
            } else {
                u.status = 0;
                u.in_data = std::move(data);
            }
            u.actual_length = static_cast<int>(u.in_data.size());
            break;
        case UsbTransferStatus::Stall: u.status = -EPIPE; break;
        case UsbTransferStatus::NoDevice: u.status = -ENODEV; break;
        case UsbTransferStatus::NotReady: break;  // not called for it
    }
}

bool UmockdevPlug::standard_request(const uint8_t* setup, size_t max_length, std::vector<uint8_t>& out) const {
    const uint8_t request_type = setup[0], request = setup[1];
    const uint16_t value = static_cast<uint16_t>(setup[2] | (setup[3] << 8));
    if ((request_type & 0x60) != 0) return false;  // class or vendor: the model's
    if (request == 0x06 && request_type == 0x80) {  // GET_DESCRIPTOR, device recipient
        const UsbDescriptors& d = model->descriptors();
        const uint8_t type = static_cast<uint8_t>(value >> 8), index = static_cast<uint8_t>(value & 0xff);
        const std::vector<uint8_t> blob = usb_descriptor_blob(d);
        if (type == 0x01) {
            out.assign(blob.begin(), blob.begin() + 18);
        } else if (type == 0x02 && index == 0) {
            out.assign(blob.begin() + 18, blob.end());
        } else if (type == 0x03) {
            if (index == 0) {
                out = {4, 0x03, 0x09, 0x04};  // LANGID US English
            } else {
                const std::string* s = index == 1 ? &d.manufacturer : index == 2 ? &d.product
                                                                 : index == 3 ? &d.serial
                                                                              : nullptr;
                if (!s || s->empty()) return false;
                out = {0, 0x03};
                for (char c : *s) out.insert(out.end(), {static_cast<uint8_t>(c), 0});  // ASCII → UTF-16LE
                out[0] = static_cast<uint8_t>(std::min<size_t>(out.size(), 254));
                out.resize(out[0]);
            }
        } else {
            return false;
        }
    } else if (request == 0x00 && (request_type & 0x80)) {  // GET_STATUS
        out = {0, 0};
    } else {
        return false;
    }
    if (out.size() > max_length) out.resize(max_length);
    return true;
}

void UmockdevPlug::run_control_urb(Urb& u) {
    ++stats->control_urbs;
    const uint8_t* buf = u.buffer.p->data;
    const size_t total = static_cast<size_t>(u.buffer.p->data_len);
    if (total < 8) {
        u.status = -EINVAL;
        return;
    }
    const uint16_t length = static_cast<uint16_t>(buf[6] | (buf[7] << 8));
    const size_t max_length = std::min<size_t>(length, total - 8);
    const bool in = (buf[0] & 0x80) != 0;
    std::vector<uint8_t> data;
    UsbTransferStatus s = UsbTransferStatus::Ok;
    if (in && standard_request(buf, max_length, data)) {
        s = UsbTransferStatus::Ok;
    } else if (!in && (buf[0] & 0x60) == 0) {
        s = UsbTransferStatus::Ok;  // standard OUT requests (SET_FEATURE, ...) are accepted
    } else {
        if (!in) data.assign(buf + 8, buf + 8 + max_length);
        s = model->control(buf[0], buf[1], static_cast<uint16_t>(buf[2] | (buf[3] << 8)),
                           static_cast<uint16_t>(buf[4] | (buf[5] << 8)), max_length, data);
        // A standard IN request neither the bench nor the model knows stalls, as on hardware.
    }
    if (s != UsbTransferStatus::Ok) {
        // A control request a device cannot serve now stalls the request (protocol stall).
        u.status = s == UsbTransferStatus::NoDevice ? -ENODEV : -EPIPE;
        if (s == UsbTransferStatus::NoDevice) mark_gone();
        return;
    }
    u.status = 0;
    if (in) {
        if (data.size() > max_length) data.resize(max_length);
        u.in_data.assign(buf, buf + 8);  // the setup stays in front of the data
        u.in_data.insert(u.in_data.end(), data.begin(), data.end());
        u.actual_length = static_cast<int>(data.size());
    } else {
        u.actual_length = static_cast<int>(max_length);
    }
    retry_pending = true;
}

void UmockdevPlug::retry_pending_in() {
    if (!retry_pending) return;
    retry_pending = false;
    // URBs on one endpoint complete in submission order, as the host controller runs them: once
    // one waits, the later ones on its endpoint wait behind it (several are in flight when a host
    // queues asynchronous transfers, as Aravis' U3V stream does).
    std::vector<uint8_t> waiting;
    for (auto it = pending.begin(); it != pending.end();) {
        const bool behind = std::find(waiting.begin(), waiting.end(), it->endpoint) != waiting.end();
        if (!(it->endpoint & 0x80) || behind) {  // a NAKed OUT waits for its discard
            ++it;
            continue;
        }
        std::vector<uint8_t> data;
        const UsbTransferStatus s = model->bulk_in(it->endpoint, static_cast<size_t>(it->buffer.p->data_len),
                                                   model->clock().now_s() + kVirtualWaitS, data);
        if (s == UsbTransferStatus::NotReady) {
            waiting.push_back(it->endpoint);
            ++it;
            continue;
        }
        complete_in(*it, s, std::move(data));
        finished.push_back(std::move(*it));
        it = pending.erase(it);
        if (s == UsbTransferStatus::NoDevice) {
            mark_gone();
            return;
        }
    }
}

void UmockdevPlug::submit(UMockdevIoctlClient* client, UMockdevIoctlData* arg) {
    // Resolve the urb, then its buffer (docs/usb_testing.md).
    DataRef urb_data(umockdev_ioctl_data_resolve(arg, 0, sizeof(struct usbdevfs_urb), nullptr));
    if (!urb_data) {
        umockdev_ioctl_client_complete(client, -1, EFAULT);
        return;
    }
    auto* urb = reinterpret_cast<struct usbdevfs_urb*>(urb_data.p->data);
    if (urb->buffer_length < 0) {
        umockdev_ioctl_client_complete(client, -1, EINVAL);
        return;
    }
    DataRef buffer(umockdev_ioctl_data_resolve(urb_data.p, offsetof(struct usbdevfs_urb, buffer),
                                               static_cast<gsize>(urb->buffer_length), nullptr));
    if (!buffer) {
        umockdev_ioctl_client_complete(client, -1, EFAULT);
        return;
    }
    ++stats->submitted;
    Urb u;
    u.urb = urb_data;
    u.buffer = buffer;
    u.type = urb->type;
    u.endpoint = urb->endpoint;

    if (u.type == USBDEVFS_URB_TYPE_CONTROL) {
        run_control_urb(u);
        finished.push_back(std::move(u));
    } else if (u.type == USBDEVFS_URB_TYPE_BULK || u.type == USBDEVFS_URB_TYPE_INTERRUPT) {
        if (u.endpoint & 0x80) {
            const bool queued_behind = std::any_of(pending.begin(), pending.end(),
                                                   [&](const Urb& p) { return p.endpoint == u.endpoint; });
            if (queued_behind) {  // an earlier URB on this endpoint still waits: keep the order
                pending.push_back(std::move(u));
                retry_pending = true;
                umockdev_ioctl_client_complete(client, 0, 0);
                return;
            }
            std::vector<uint8_t> data;
            const UsbTransferStatus s = model->bulk_in(u.endpoint, static_cast<size_t>(urb->buffer_length),
                                                       model->clock().now_s() + kVirtualWaitS, data);
            if (s == UsbTransferStatus::NotReady) {
                pending.push_back(std::move(u));  // silent: libusb's timeout will discard it
            } else {
                complete_in(u, s, std::move(data));
                finished.push_back(std::move(u));
                if (s == UsbTransferStatus::NoDevice) mark_gone();
            }
        } else {
            const UsbTransferStatus s = model->bulk_out(
                u.endpoint, std::span<const uint8_t>(buffer.p->data, static_cast<size_t>(buffer.p->data_len)));
            if (s == UsbTransferStatus::NotReady) {
                // The device NAKs the data (a silent fault): the URB stays pending until the
                // host's timeout discards it. It is not offered again — with the synchronous
                // libusb API nothing else happens on this device during that wait.
                pending.push_back(std::move(u));
                umockdev_ioctl_client_complete(client, 0, 0);
                return;
            }
            u.status = -status_errno(s);
            u.actual_length = s == UsbTransferStatus::Ok ? buffer.p->data_len : 0;
            finished.push_back(std::move(u));
            if (s == UsbTransferStatus::NoDevice) mark_gone();
            retry_pending = true;
        }
    } else {
        umockdev_ioctl_client_complete(client, -1, EINVAL);  // isochronous: none of our devices
        return;
    }
    umockdev_ioctl_client_complete(client, 0, 0);
}

gboolean UmockdevPlug::handle(UMockdevIoctlClient* client) {
    std::lock_guard<std::mutex> lock(*mutex);
    const gulong request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);

    // Reaping still works after a disconnect (USBDEVFS_CAP_REAP_AFTER_DISCONNECT); everything
    // else fails with ENODEV like on a real unplugged device.
    const bool reap = request == USBDEVFS_REAPURB || request == USBDEVFS_REAPURBNDELAY;
    if (gone && !reap && request != USBDEVFS_GET_CAPABILITIES && request != USBDEVFS_RELEASEINTERFACE) {
        umockdev_ioctl_client_complete(client, -1, ENODEV);
        return TRUE;
    }

    switch (request) {
        case USBDEVFS_GET_CAPABILITIES: {
            DataRef d(umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr));
            if (!d) break;
            // One URB per transfer (no 16 kB split), zero packets, reap after disconnect.
            *reinterpret_cast<guint32*>(d.p->data) =
                USBDEVFS_CAP_ZERO_PACKET | USBDEVFS_CAP_NO_PACKET_SIZE_LIM | USBDEVFS_CAP_REAP_AFTER_DISCONNECT;
            umockdev_ioctl_client_complete(client, 0, 0);
            return TRUE;
        }
        case USBDEVFS_CLAIMINTERFACE:
        case USBDEVFS_RELEASEINTERFACE:
        case USBDEVFS_DISCONNECT_CLAIM: {
            DataRef d(umockdev_ioctl_data_resolve(arg, 0, sizeof(unsigned int), nullptr));
            if (!d) break;
            const unsigned number = *reinterpret_cast<unsigned int*>(d.p->data);
            bool exists = false;
            for (const UsbInterfaceDescriptor& i : model->descriptors().interfaces) exists |= i.number == number;
            if (!exists) {
                umockdev_ioctl_client_complete(client, -1, ENOENT);
                return TRUE;
            }
            if (request != USBDEVFS_RELEASEINTERFACE) ++stats->claims;
            umockdev_ioctl_client_complete(client, 0, 0);
            return TRUE;
        }
        case USBDEVFS_SETINTERFACE:
        case USBDEVFS_SETCONFIGURATION:
        case USBDEVFS_RESET:
        case USBDEVFS_RESETEP:
            umockdev_ioctl_client_complete(client, 0, 0);
            return TRUE;
        case USBDEVFS_GETDRIVER:
            umockdev_ioctl_client_complete(client, -1, ENODATA);  // no kernel driver bound
            return TRUE;
        case USBDEVFS_GET_SPEED:
            umockdev_ioctl_client_complete(client, 3, 0);  // USB_SPEED_HIGH
            return TRUE;
        case USBDEVFS_CONNECTINFO: {
            DataRef d(umockdev_ioctl_data_resolve(arg, 0, sizeof(struct usbdevfs_connectinfo), nullptr));
            if (!d) break;
            auto* ci = reinterpret_cast<struct usbdevfs_connectinfo*>(d.p->data);
            ci->devnum = static_cast<unsigned>(devnum);
            ci->slow = 0;
            umockdev_ioctl_client_complete(client, 0, 0);
            return TRUE;
        }
        case USBDEVFS_CLEAR_HALT: {
            DataRef d(umockdev_ioctl_data_resolve(arg, 0, sizeof(unsigned int), nullptr));
            if (!d) break;
            ++stats->clear_halts;
            const UsbTransferStatus s = model->clear_halt(static_cast<uint8_t>(*reinterpret_cast<unsigned int*>(d.p->data)));
            if (s == UsbTransferStatus::NoDevice) mark_gone();
            if (s == UsbTransferStatus::Ok || s == UsbTransferStatus::NotReady)
                umockdev_ioctl_client_complete(client, 0, 0);
            else
                umockdev_ioctl_client_complete(client, -1, status_errno(s));
            retry_pending = true;
            return TRUE;
        }
        case USBDEVFS_CONTROL: {
            DataRef d(umockdev_ioctl_data_resolve(arg, 0, sizeof(struct usbdevfs_ctrltransfer), nullptr));
            if (!d) break;
            auto* ct = reinterpret_cast<struct usbdevfs_ctrltransfer*>(d.p->data);
            DataRef buf;
            if (ct->wLength > 0) {
                buf = DataRef(umockdev_ioctl_data_resolve(d.p, offsetof(struct usbdevfs_ctrltransfer, data), ct->wLength, nullptr));
                if (!buf) break;
            }
            const uint8_t setup[8] = {ct->bRequestType, ct->bRequest, static_cast<uint8_t>(ct->wValue & 0xff),
                                      static_cast<uint8_t>(ct->wValue >> 8), static_cast<uint8_t>(ct->wIndex & 0xff),
                                      static_cast<uint8_t>(ct->wIndex >> 8), static_cast<uint8_t>(ct->wLength & 0xff),
                                      static_cast<uint8_t>(ct->wLength >> 8)};
            const bool in = (ct->bRequestType & 0x80) != 0;
            std::vector<uint8_t> data;
            UsbTransferStatus s = UsbTransferStatus::Ok;
            if (!(in && standard_request(setup, ct->wLength, data)) && (ct->bRequestType & 0x60) != 0) {
                if (!in && buf) data.assign(buf.p->data, buf.p->data + ct->wLength);
                s = model->control(ct->bRequestType, ct->bRequest, ct->wValue, ct->wIndex, ct->wLength, data);
            }
            if (s != UsbTransferStatus::Ok) {
                if (s == UsbTransferStatus::NoDevice) mark_gone();
                umockdev_ioctl_client_complete(client, -1, s == UsbTransferStatus::NoDevice ? ENODEV : EPIPE);
                return TRUE;
            }
            size_t n = ct->wLength;
            if (in) {
                n = std::min<size_t>(data.size(), ct->wLength);
                if (n > 0) std::memcpy(buf.p->data, data.data(), n);
            }
            retry_pending = true;
            umockdev_ioctl_client_complete(client, static_cast<glong>(n), 0);
            return TRUE;
        }
        case USBDEVFS_SUBMITURB:
            submit(client, arg);
            return TRUE;
        case USBDEVFS_REAPURB:
        case USBDEVFS_REAPURBNDELAY: {
            retry_pending_in();
            if (finished.empty()) {
                umockdev_ioctl_client_complete(client, -1, gone ? ENODEV : EAGAIN);
                return TRUE;
            }
            Urb u = std::move(finished.front());
            finished.pop_front();
            auto* urb = reinterpret_cast<struct usbdevfs_urb*>(u.urb.p->data);
            urb->status = u.status;
            urb->actual_length = u.actual_length;
            if (!u.in_data.empty())
                std::memcpy(u.buffer.p->data, u.in_data.data(),
                            std::min<size_t>(u.in_data.size(), static_cast<size_t>(u.buffer.p->data_len)));
            DataRef ptr(umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr));
            if (!ptr) break;
            umockdev_ioctl_data_set_ptr(ptr.p, 0, u.urb.p);
            ++stats->reaped;
            umockdev_ioctl_client_complete(client, 0, 0);
            return TRUE;
        }
        case USBDEVFS_DISCARDURB: {
            // The argument is the client's urb pointer itself (docs/usb_testing.md).
            const gulong addr = reinterpret_cast<gulong>(*reinterpret_cast<void**>(arg->data));
            for (auto it = pending.begin(); it != pending.end(); ++it) {
                if (it->urb.p->client_addr != addr) continue;
                it->status = -ENOENT;
                it->actual_length = 0;
                finished.push_back(std::move(*it));
                pending.erase(it);
                ++stats->discarded;
                umockdev_ioctl_client_complete(client, 0, 0);
                return TRUE;
            }
            umockdev_ioctl_client_complete(client, -1, EINVAL);  // already finished
            return TRUE;
        }
        default:
            umockdev_ioctl_client_complete(client, -1, ENOTTY);
            return TRUE;
    }
    umockdev_ioctl_client_complete(client, -1, EFAULT);
    return TRUE;
}

// ---------------------------------------------------------------------------------------------

UmockdevBench::UmockdevBench() {
    testbed_ = umockdev_testbed_new();
    if (!testbed_) throw std::runtime_error("umockdev_testbed_new failed");
    // The root hub of bus 1 (Linux Foundation 2.0 root hub, 1d6b:0002): parent of our devices.
    UsbDescriptors hub;
    hub.vendor_id = 0x1d6b;
    hub.product_id = 0x0002;
    hub.device_class = 0x09;
    hub.interfaces.push_back({0, 0x09, 0x00, 0x00, {{0x81, 3, 4}}});
    const std::string record = "P: /devices/usb1\n"
                               "N: bus/usb/001/001\n"
                               "E: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nE: DRIVER=usb\n"
                               "E: BUSNUM=001\nE: DEVNUM=001\nE: DEVNAME=/dev/bus/usb/001/001\n"
                               "A: busnum=1\\n\nA: devnum=1\\n\nA: speed=480\\n\nA: bConfigurationValue=1\\n\n"
                               "H: descriptors=" + hex_string(usb_descriptor_blob(hub)) + "\n";
    GError* error = nullptr;
    if (!umockdev_testbed_add_from_string(testbed_, record.c_str(), &error)) {
        const std::string message = error ? error->message : "unknown error";
        g_clear_error(&error);
        g_object_unref(testbed_);
        throw std::runtime_error("umockdev: cannot add the root hub: " + message);
    }
}

UmockdevBench::~UmockdevBench() {
    for (auto& d : devices_)
        for (auto& p : d->plugs)
            if (p->handler) {
                umockdev_testbed_detach_ioctl(testbed_, p->devnode.c_str(), nullptr);
                g_object_unref(p->handler);
                p->handler = nullptr;
            }
    g_object_unref(testbed_);
}

void UmockdevBench::plug_in(Device& d) {
    auto plug = std::make_unique<UmockdevPlug>();
    plug->model = d.model;
    plug->mutex = &d.mutex;
    plug->stats = &d.stats;
    plug->devnum = next_devnum_++;
    plug->devnode = "/dev/bus/usb/001/" + three_digits(plug->devnum);
    plug->handler = umockdev_ioctl_base_new();
    g_signal_connect(plug->handler, "handle-ioctl", G_CALLBACK(on_handle_ioctl), plug.get());
    // Attach before the record exists, so libusb can open the node as soon as it sees it.
    GError* error = nullptr;
    if (!umockdev_testbed_attach_ioctl(testbed_, plug->devnode.c_str(), plug->handler, &error)) {
        const std::string message = error ? error->message : "unknown error";
        g_clear_error(&error);
        throw std::runtime_error("umockdev: cannot attach the ioctl handler to " + plug->devnode + ": " + message);
    }
    const UsbDescriptors& desc = d.model->descriptors();
    char ids[32];
    std::snprintf(ids, sizeof ids, "%x/%x/%x", desc.vendor_id, desc.product_id, desc.bcd_device);
    char vid[8], pid[8];
    std::snprintf(vid, sizeof vid, "%04x", desc.vendor_id);
    std::snprintf(pid, sizeof pid, "%04x", desc.product_id);
    const std::string num = std::to_string(plug->devnum);
    // Only the device's own record: the root hub is already there (re-adding parents breaks
    // a replug, docs/usb_testing.md).
    std::string record = "P: " + d.sysfs_rel() + "\n" + "N: bus/usb/001/" + three_digits(plug->devnum) + "\n" +
                         "E: SUBSYSTEM=usb\nE: DEVTYPE=usb_device\nE: DRIVER=usb\nE: BUSNUM=001\n"
                         "E: DEVNUM=" + three_digits(plug->devnum) + "\nE: DEVNAME=" + plug->devnode + "\n" +
                         "E: PRODUCT=" + ids + "\n" +
                         "A: busnum=1\\n\nA: devnum=" + num + "\\n\nA: speed=480\\n\nA: bConfigurationValue=1\\n\n" +
                         "A: idVendor=" + vid + "\\n\nA: idProduct=" + pid + "\\n\n";
    if (!desc.serial.empty()) record += "A: serial=" + desc.serial + "\\n\n";
    if (!desc.manufacturer.empty()) record += "A: manufacturer=" + desc.manufacturer + "\\n\n";
    if (!desc.product.empty()) record += "A: product=" + desc.product + "\\n\n";
    record += "H: descriptors=" + hex_string(usb_descriptor_blob(desc)) + "\n";
    if (!umockdev_testbed_add_from_string(testbed_, record.c_str(), &error)) {
        const std::string message = error ? error->message : "unknown error";
        g_clear_error(&error);
        throw std::runtime_error("umockdev: cannot add " + d.sysfs_rel() + ": " + message);
    }
    {
        std::lock_guard<std::mutex> lock(d.mutex);
        d.plugs.push_back(std::move(plug));
        d.plugged = true;
    }
    umockdev_testbed_uevent(testbed_, ("/sys" + d.sysfs_rel()).c_str(), "add");
}

int UmockdevBench::add_device(std::shared_ptr<UsbDeviceModel> model, int port) {
    if (!model) throw std::invalid_argument("UmockdevBench::add_device: no model");
    if (port < 1 || port > 15) throw std::invalid_argument("UmockdevBench::add_device: port must be 1..15");
    for (auto& d : devices_)
        if (d->port == port) throw std::invalid_argument("UmockdevBench::add_device: port in use");
    auto d = std::make_unique<Device>();
    d->id = static_cast<int>(devices_.size());
    d->port = port;
    d->model = std::move(model);
    plug_in(*d);
    devices_.push_back(std::move(d));
    return devices_.back()->id;
}

void UmockdevBench::unplug(int id) {
    Device& d = *devices_.at(static_cast<size_t>(id));
    {
        std::lock_guard<std::mutex> lock(d.mutex);
        if (!d.plugged) return;
        d.plugged = false;
        UmockdevPlug& p = *d.plugs.back();
        if (!p.gone) {
            p.gone = true;
            for (Urb& u : p.pending) {
                u.status = -ENODEV;
                u.actual_length = 0;
                p.finished.push_back(std::move(u));
            }
            p.pending.clear();
        }
    }
    // The uevent first, while the record still exists (libusb reads its properties), then
    // the record and node go.
    const std::string sys = "/sys" + d.sysfs_rel();
    umockdev_testbed_uevent(testbed_, sys.c_str(), "remove");
    umockdev_testbed_remove_device(testbed_, sys.c_str());
}

void UmockdevBench::replug(int id) {
    Device& d = *devices_.at(static_cast<size_t>(id));
    unplug(id);
    plug_in(d);
}

bool UmockdevBench::plugged(int id) const {
    Device& d = *devices_.at(static_cast<size_t>(id));
    std::lock_guard<std::mutex> lock(d.mutex);
    return d.plugged && !d.plugs.back()->gone;
}

std::string UmockdevBench::sysfs_path(int id) const { return "/sys" + devices_.at(static_cast<size_t>(id))->sysfs_rel(); }

std::string UmockdevBench::devnode(int id) const {
    Device& d = *devices_.at(static_cast<size_t>(id));
    std::lock_guard<std::mutex> lock(d.mutex);
    return d.plugs.back()->devnode;
}

UmockdevBench::Stats UmockdevBench::stats(int id) const {
    Device& d = *devices_.at(static_cast<size_t>(id));
    std::lock_guard<std::mutex> lock(d.mutex);
    return d.stats;
}

void UmockdevBench::set_usbfs_memory_mb(int mb) {
    gchar* sys = umockdev_testbed_get_sys_dir(testbed_);
    const std::filesystem::path dir = std::filesystem::path(sys) / "module/usbcore/parameters";
    g_free(sys);
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "usbfs_memory_mb") << mb << "\n";
}

}  // namespace brdfkit::test
