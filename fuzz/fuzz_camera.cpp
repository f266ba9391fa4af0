// Fuzz target: the camera driver's host side (camera.h) — U3VC acknowledgement parsing (magic,
// status, request id, PENDING_ACK), the ABRM/SBRM/SIRM bootstrap values, and the stream's
// leader/payload/trailer parsing — fed by FuzzTransport (device_fuzz.h).
#include "device_fuzz.h"

using namespace brdfkit;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    fuzz::run_camera_script(std::make_unique<fuzz::FuzzTransport>(data, size, fuzz::fuzz_device_info(0xb0a2, "CAM-FUZZ")));
    return 0;
}
