// Fuzz target: the MERL binary BRDF reader (parse_merl, merl.h). A MERL file has one valid size
// (12 + 3·1458000·8 bytes, 35 MB), far beyond what libFuzzer mutates well, so the input drives
// two modes (chosen by its first byte):
//   even: the bytes after the first are the whole file (dimension header, size checks);
//   odd:  a valid all-unmeasured file is patched: the next 12 bytes (if present) replace the
//         dimension header, then each 12-byte group (u32 LE slot, f64 LE value) overwrites one
//         stored double — NaN/Inf, negative, huge and denormal values land in real bins.
// Invariants on success: stats are finite and eval() gives finite RGB at a few geometries.
#include <brdfkit/data_formats/merl.h>

#include "fuzz_util.h"

#include <cstring>
#include <vector>

using namespace brdfkit;

namespace {

constexpr size_t kFileBytes = 12 + size_t(3 * kMerlBins) * 8;

std::string& base_file() {
    static std::string bytes = [] {
        std::string b(kFileBytes, '\0');
        const int32_t dims[3] = {kMerlThetaH, kMerlThetaD, kMerlPhiD};
        std::memcpy(b.data(), dims, 12);
        const double unmeasured = -1.0;
        for (size_t k = 0; k < size_t(3 * kMerlBins); ++k) std::memcpy(b.data() + 12 + 8 * k, &unmeasured, 8);
        return b;
    }();
    return bytes;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    if (size == 0) return 0;
    Result<MerlBrdf> merl = unexpected(ErrorCode::Malformed, "unset");
    if ((data[0] & 1) == 0) {
        merl = parse_merl(fuzz::as_view(data + 1, size - 1), fuzz::kInputName);
    } else {
        // Patched in place and restored afterwards: copying 35 MB per input would dominate.
        std::string& file = base_file();
        std::vector<size_t> touched;
        size_t at = 1;
        if (size - at >= 12) {
            std::memcpy(file.data(), data + at, 12);
            at += 12;
        }
        for (; size - at >= 12; at += 12) {
            uint32_t slot;
            std::memcpy(&slot, data + at, 4);
            const size_t offset = 12 + 8 * (size_t(slot) % size_t(3 * kMerlBins));
            std::memcpy(file.data() + offset, data + at + 4, 8);
            touched.push_back(offset);
        }
        merl = parse_merl(file, fuzz::kInputName);
        const int32_t dims[3] = {kMerlThetaH, kMerlThetaD, kMerlPhiD};
        std::memcpy(file.data(), dims, 12);
        const double unmeasured = -1.0;
        for (size_t offset : touched) std::memcpy(file.data() + offset, &unmeasured, 8);
    }
    if (!merl) {
        fuzz::check_error(merl.error());
        return 0;
    }
    const MerlBrdf::Stats stats = merl->stats();
    BRDFKIT_CHECK(stats.measured_bins >= 0 && stats.measured_bins <= kMerlBins);
    for (int c = 0; c < 3; ++c) BRDFKIT_CHECK(std::isfinite(stats.max[c]) && std::isfinite(stats.mean[c]));
    const Vec3d wi{0.6, 0.0, 0.8}, wo{-0.36, 0.48, 0.8}, wo_grazing{0.0, -std::sqrt(1.0 - 1e-8), 1e-4};
    for (const Vec3d& o : {wi, wo, wo_grazing})
        for (MerlPositions p : {MerlPositions::Center, MerlPositions::Edge}) {
            const Rgb f = merl->eval(wi, o, p);
            BRDFKIT_CHECK_MSG(std::isfinite(f.r) && std::isfinite(f.g) && std::isfinite(f.b), "eval not finite");
        }
    return 0;
}
