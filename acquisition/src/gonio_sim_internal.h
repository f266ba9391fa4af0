// gonio_sim_internal.h — what the simulated gonio's files share (gonio_sim.cpp: construction,
// power cycles, the error queue and the test hooks; gonio_sim_motion.cpp: the axes' trapezoidal
// motion and the faults of a move; gonio_sim_scpi.cpp: the SCPI commands; gonio_sim_usbtmc.cpp:
// USBTMC framing on the bulk endpoints and the class requests): its USB endpoints and the text
// forms of angles and mnemonics.
#pragma once
#include <brdfkit/core/angles.h>

#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace brdfkit::internal::gonio_sim {

inline constexpr uint8_t kBulkOut = 0x01;
inline constexpr uint8_t kBulkIn = 0x82;
inline constexpr uint8_t kInterruptIn = 0x83;
inline constexpr size_t kMaxPacket = 512;

// An angle in degrees with three decimals, for error messages.
inline std::string fmt_deg(double rad) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.3f", rad / kRadPerDeg);
    return buf;
}

inline std::string upper(std::string_view s) {
    std::string r(s);
    for (char& c : r) c = char(std::toupper(static_cast<unsigned char>(c)));
    return r;
}

}  // namespace brdfkit::internal::gonio_sim
