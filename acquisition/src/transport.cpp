#include <brdfkit/acquisition/transport.h>

#include <algorithm>
#include <cstdio>

namespace brdfkit {

std::string usb_id_string(uint16_t vendor_id, uint16_t product_id) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%04x:%04x", vendor_id, product_id);
    return buf;
}

std::string UsbDeviceSelector::to_string() const {
    const std::string id = usb_id_string(vendor_id, product_id);
    return serial.empty() ? id : id + " serial " + serial;
}

std::string UsbDeviceInfo::to_string() const {
    char buf[64];
    std::snprintf(buf, sizeof buf, "bus %d address %d %04x:%04x", bus, address, vendor_id, product_id);
    std::string s = buf;
    if (!serial.empty()) s += " serial " + serial;
    if (!manufacturer.empty() || !product.empty()) s += " (" + manufacturer + " " + product + ")";
    return s;
}

int TimeoutPolicy::effective(int device_reported_ms) const {
    return std::min(cap_ms, std::max(floor_ms, device_reported_ms > 0 ? device_reported_ms : default_ms));
}

}  // namespace brdfkit
