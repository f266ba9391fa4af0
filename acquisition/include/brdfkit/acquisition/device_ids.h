// device_ids.h — the USB identities of brdfkit's instruments. The ids are in the pid.codes
// open-source test range (VID 0x1209), used by the simulators and expected of real devices
// that speak these protocols; other devices are opened by giving their VID:PID explicitly.
#pragma once
#include <cstdint>

namespace brdfkit {

inline constexpr uint16_t kGonioVendorId = 0x1209;
inline constexpr uint16_t kGonioProductId = 0xB0A1;  // USBTMC/USB488 motion controller
inline constexpr uint16_t kCameraVendorId = 0x1209;
inline constexpr uint16_t kCameraProductId = 0xB0A2;  // USB3 Vision-style camera

}  // namespace brdfkit
