#include <brdfkit/acquisition/transport.h>

#include <algorithm>
#include <cstdio>

namespace brdfkit {

std::string UsbDeviceSelector::to_string() const {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%04x:%04x", vendor_id, product_id);
    return serial.empty() ? std::string(buf) : std::string(buf) + " serial " + serial;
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
