// Fuzz target: the gonio driver's host side (gonio.h) — USBTMC bulk-IN headers, bTag matching,
// TransferSize/EOM handling, the abort and drain sequences, GET_CAPABILITIES and the SCPI reply
// parsers — fed by FuzzTransport (device_fuzz.h). Waits between abort polls cost nothing.
#include "device_fuzz.h"

using namespace brdfkit;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    fuzz::run_gonio_script(std::make_unique<fuzz::FuzzTransport>(data, size, fuzz::fuzz_device_info(0xb0a1, "GONIO-FUZZ")),
                           [](int) {});
    return 0;
}
