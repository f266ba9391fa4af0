// u3v_protocol.h — private: the USB3 Vision-style wire formats shared by the camera driver
// (camera.cpp) and the camera simulator (camera_sim*.cpp), as docs/camera.md describes them (Aravis
// src/arvuvcpprivate.h, src/arvuvspprivate.h; GenCP and U3V status codes). All multi-byte fields
// are little-endian. Nothing here allocates from an untrusted size: decoders take the bytes
// received and report what is wrong.
#pragma once
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace brdfkit::internal::u3v {

// --- little-endian helpers -------------------------------------------------------------------
inline uint16_t get_u16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
inline uint32_t get_u32(const uint8_t* p) {
    return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}
inline uint64_t get_u64(const uint8_t* p) { return uint64_t(get_u32(p)) | (uint64_t(get_u32(p + 4)) << 32); }
inline void put_u16(uint8_t* p, uint16_t v) {
    p[0] = uint8_t(v);
    p[1] = uint8_t(v >> 8);
}
inline void put_u32(uint8_t* p, uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = uint8_t(v >> (8 * i));
}
inline void put_u64(uint8_t* p, uint64_t v) {
    put_u32(p, uint32_t(v));
    put_u32(p + 4, uint32_t(v >> 32));
}

// --- endpoints (device_ids.h / docs/camera.md) ------------------------------------------------
inline constexpr uint8_t kControlOut = 0x01;  // interface 0, bulk OUT: commands
inline constexpr uint8_t kControlIn = 0x81;   // interface 0, bulk IN: acknowledgements
inline constexpr uint8_t kEventIn = 0x82;     // interface 1 (unused by brdfkit)
inline constexpr uint8_t kStreamIn = 0x83;    // interface 2, bulk IN: leader/payload/trailer
inline constexpr size_t kMaxPacketSize = 512;  // high speed bulk

// --- control channel (GenCP over bulk) --------------------------------------------------------
inline constexpr uint32_t kControlMagic = 0x43563355;  // "U3VC"
inline constexpr size_t kHeaderSize = 12;  // magic u32, flags/status u16, command u16, size u16, id u16

inline constexpr uint16_t kReadMemCmd = 0x0800;
inline constexpr uint16_t kReadMemAck = 0x0801;
inline constexpr uint16_t kWriteMemCmd = 0x0802;
inline constexpr uint16_t kWriteMemAck = 0x0803;
inline constexpr uint16_t kPendingAck = 0x0805;

inline constexpr uint16_t kFlagRequestAck = 1u << 14;
inline constexpr uint16_t kFlagCommandResend = 1u << 15;

// GenCP status (0x8001..0x8FFF) and U3V-specific status (0xA0xx) in acknowledgements and trailers.
enum Status : uint16_t {
    kStatusSuccess = 0x0000,
    kStatusNotImplemented = 0x8001,
    kStatusInvalidParameter = 0x8002,
    kStatusInvalidAddress = 0x8003,
    kStatusWriteProtect = 0x8004,
    kStatusBadAlignment = 0x8005,
    kStatusAccessDenied = 0x8006,
    kStatusBusy = 0x8007,
    kStatusMsgTimeout = 0x800B,
    kStatusInvalidHeader = 0x800E,
    kStatusWrongConfig = 0x800F,
    kStatusGenericError = 0x8FFF,
    kStatusResendNotSupported = 0xA001,
    kStatusDsiEndpointHalted = 0xA002,
    kStatusSiPayloadSizeNotAligned = 0xA003,
    kStatusSiRegistersInconsistent = 0xA004,
    kStatusDataDiscarded = 0xA100,
    kStatusDataOverrun = 0xA101,
};

// "invalid address" etc.; "status 0x1234" for unknown codes.
inline std::string status_name(uint16_t status) {
    switch (status) {
        case kStatusSuccess: return "success";
        case kStatusNotImplemented: return "command not implemented";
        case kStatusInvalidParameter: return "invalid parameter (value out of range)";
        case kStatusInvalidAddress: return "invalid address";
        case kStatusWriteProtect: return "write protected (read-only register)";
        case kStatusBadAlignment: return "bad alignment";
        case kStatusAccessDenied: return "access denied (register locked, e.g. while acquiring)";
        case kStatusBusy: return "device busy";
        case kStatusMsgTimeout: return "message timeout";
        case kStatusInvalidHeader: return "invalid command header";
        case kStatusWrongConfig: return "wrong configuration";
        case kStatusGenericError: return "generic device error";
        case kStatusResendNotSupported: return "resend not supported";
        case kStatusDsiEndpointHalted: return "stream endpoint halted";
        case kStatusSiPayloadSizeNotAligned: return "stream transfer size not aligned";
        case kStatusSiRegistersInconsistent: return "stream interface registers inconsistent";
        case kStatusDataDiscarded: return "data discarded";
        case kStatusDataOverrun: return "data overrun";
        default: break;
    }
    char buf[24];
    std::snprintf(buf, sizeof buf, "status 0x%04x", status);
    return buf;
}

struct Header {
    uint32_t magic = kControlMagic;
    uint16_t flags = 0;  // flags in commands, status in acknowledgements
    uint16_t command = 0;
    uint16_t size = 0;   // payload bytes after the header
    uint16_t id = 0;     // request id
};

inline void encode_header(const Header& h, uint8_t* out) {
    put_u32(out, h.magic);
    put_u16(out + 4, h.flags);
    put_u16(out + 6, h.command);
    put_u16(out + 8, h.size);
    put_u16(out + 10, h.id);
}
// Requires at least kHeaderSize bytes.
inline Header decode_header(const uint8_t* in) {
    return Header{get_u32(in), get_u16(in + 4), get_u16(in + 6), get_u16(in + 8), get_u16(in + 10)};
}

// READMEM_CMD {u64 address; u16 reserved; u16 size}.
inline std::vector<uint8_t> encode_readmem(uint16_t id, uint16_t flags, uint64_t address, uint16_t size) {
    std::vector<uint8_t> out(kHeaderSize + 12, 0);
    encode_header(Header{kControlMagic, flags, kReadMemCmd, 12, id}, out.data());
    put_u64(out.data() + 12, address);
    put_u16(out.data() + 22, size);
    return out;
}
// WRITEMEM_CMD {u64 address; data}.
inline std::vector<uint8_t> encode_writemem(uint16_t id, uint16_t flags, uint64_t address,
                                            std::span<const uint8_t> data) {
    std::vector<uint8_t> out(kHeaderSize + 8 + data.size(), 0);
    encode_header(Header{kControlMagic, flags, kWriteMemCmd, uint16_t(8 + data.size()), id}, out.data());
    put_u64(out.data() + 12, address);
    std::copy(data.begin(), data.end(), out.begin() + 20);
    return out;
}
// An acknowledgement: header (status in the flags field) + payload.
inline std::vector<uint8_t> encode_ack(uint16_t status, uint16_t command, uint16_t id,
                                       std::span<const uint8_t> payload) {
    std::vector<uint8_t> out(kHeaderSize + payload.size(), 0);
    encode_header(Header{kControlMagic, status, command, uint16_t(payload.size()), id}, out.data());
    std::copy(payload.begin(), payload.end(), out.begin() + kHeaderSize);
    return out;
}
// WRITEMEM_ACK payload {u16 reserved; u16 bytes written}; PENDING_ACK payload {u16 reserved; u16 ms}.
inline std::array<uint8_t, 4> encode_reserved_u16(uint16_t value) {
    std::array<uint8_t, 4> out{};
    put_u16(out.data() + 2, value);
    return out;
}

// --- bootstrap register maps ------------------------------------------------------------------
// ABRM (technology agnostic bootstrap register map), at address 0.
namespace abrm {
inline constexpr uint64_t kGenCpVersion = 0x0000;           // u32, major << 16 | minor
inline constexpr uint64_t kManufacturerName = 0x0004;       // char[64]
inline constexpr uint64_t kModelName = 0x0044;              // char[64]
inline constexpr uint64_t kFamilyName = 0x0084;             // char[64]
inline constexpr uint64_t kDeviceVersion = 0x00C4;          // char[64]
inline constexpr uint64_t kManufacturerInfo = 0x0104;       // char[64]
inline constexpr uint64_t kSerialNumber = 0x0144;           // char[64]
inline constexpr uint64_t kUserDefinedName = 0x0184;        // char[64]
inline constexpr uint64_t kDeviceCapability = 0x01C4;       // u64
inline constexpr uint64_t kMaxDeviceResponseTime = 0x01CC;  // u32, ms
inline constexpr uint64_t kManifestTableAddress = 0x01D0;   // u64
inline constexpr uint64_t kSbrmAddress = 0x01D8;            // u64
inline constexpr uint64_t kDeviceConfiguration = 0x01E0;    // u64
inline constexpr uint64_t kTimestamp = 0x01F0;              // u64, ns
inline constexpr size_t kStringSize = 64;
inline constexpr uint64_t kSize = 0x0400;  // the block the simulator maps
}  // namespace abrm

// SBRM (technology specific, U3V), at the address in ABRM 0x1D8.
namespace sbrm {
inline constexpr uint64_t kU3vVersion = 0x00;              // u32
inline constexpr uint64_t kU3vcpCapability = 0x04;         // u64
inline constexpr uint64_t kU3vcpConfiguration = 0x0C;      // u64
inline constexpr uint64_t kMaxCommandTransfer = 0x14;      // u32, bytes (header included)
inline constexpr uint64_t kMaxAckTransfer = 0x18;          // u32, bytes (header included)
inline constexpr uint64_t kNumStreamChannels = 0x1C;       // u32
inline constexpr uint64_t kSirmAddress = 0x20;             // u64
inline constexpr uint64_t kSirmLength = 0x28;              // u32
inline constexpr uint64_t kEirmAddress = 0x2C;             // u64
inline constexpr uint64_t kEirmLength = 0x34;              // u32
inline constexpr uint64_t kIidc2Address = 0x38;            // u64
inline constexpr uint64_t kCurrentSpeed = 0x40;            // u32
inline constexpr uint64_t kSize = 0x44;
}  // namespace sbrm

// Device capability bits (ABRM 0x1C4, GenCP; bit 0 = least significant).
namespace capability {
inline constexpr uint64_t kFamilyName = 1ull << 8;      // ABRM FamilyName is implemented
inline constexpr uint64_t kSbrm = 1ull << 9;            // a technology-specific SBRM exists
inline constexpr uint64_t kWrittenLength = 1ull << 11;  // WRITEMEM_ACK carries the bytes written
}  // namespace capability

// Manifest table (at the address in ABRM 0x1D0): u64 entry count, then 64-byte entries, one per
// GenICam file. Entry: u32 file version (major << 24 | minor << 16 | subminor), u32 file format
// info (bits 0..2 file type: 0 device XML; bits 10..15 compression: 0 uncompressed, 1 ZIP;
// bits 16..23 / 24..31 GenApi schema minor / major), u64 register address of the file, u64 file
// size, 20-byte SHA-1 of the file (all zero: none), reserved to 64 bytes. (Aravis
// src/arvuvcpprivate.h ArvUvcpManifestEntry.)
namespace manifest {
inline constexpr uint64_t kEntryCount = 0x00;   // u64
inline constexpr uint64_t kFirstEntry = 0x08;
inline constexpr uint64_t kEntrySize = 64;
// Offsets inside an entry.
inline constexpr uint64_t kFileVersion = 0x00;     // u32
inline constexpr uint64_t kFileFormatInfo = 0x04;  // u32
inline constexpr uint64_t kRegisterAddress = 0x08;  // u64
inline constexpr uint64_t kFileSize = 0x10;        // u64
inline constexpr uint64_t kSha1 = 0x18;            // 20 bytes
inline constexpr size_t kSha1Size = 20;
inline constexpr uint32_t kFileTypeDeviceXml = 0;
inline constexpr uint32_t kCompressionNone = 0;
inline constexpr uint32_t file_format_info(uint32_t file_type, uint32_t compression, uint32_t schema_major,
                                           uint32_t schema_minor) {
    return (schema_major << 24) | (schema_minor << 16) | (compression << 10) | file_type;
}
inline constexpr uint32_t file_version(uint32_t major, uint32_t minor, uint32_t subminor) {
    return (major << 24) | (minor << 16) | subminor;
}
}  // namespace manifest

// SIRM (streaming interface register map), at the address in SBRM +0x20.
namespace sirm {
inline constexpr uint64_t kInfo = 0x00;               // u32 (bits 31..24: log2 payload alignment)
inline constexpr uint64_t kControl = 0x04;            // u32, bit 0 stream enable
inline constexpr uint64_t kRequiredPayloadSize = 0x08;  // u64
inline constexpr uint64_t kRequiredLeaderSize = 0x10;   // u32
inline constexpr uint64_t kRequiredTrailerSize = 0x14;  // u32
inline constexpr uint64_t kMaxLeaderSize = 0x18;        // u32 (host writes)
inline constexpr uint64_t kPayloadTransferSize = 0x1C;  // u32 (host writes)
inline constexpr uint64_t kPayloadTransferCount = 0x20;  // u32 (host writes)
inline constexpr uint64_t kPayloadFinalTransfer1Size = 0x24;  // u32 (host writes)
inline constexpr uint64_t kPayloadFinalTransfer2Size = 0x28;  // u32 (host writes)
inline constexpr uint64_t kMaxTrailerSize = 0x2C;       // u32 (host writes)
inline constexpr uint64_t kSize = 0x30;
inline constexpr uint32_t kControlStreamEnable = 1;
}  // namespace sirm

// --- feature registers -----------------------------------------------------------------------
// The simulator's GenICam XML (acquisition/genicam/brdfkit-u3v-sim.xml, served through the
// manifest table) describes these registers, so a GenICam host (Aravis) finds them there; they
// also stay at these fixed, documented addresses (docs/camera.md), which brdfkit's own driver
// uses without parsing the XML. Every one is a 32-bit little-endian word, accessed whole and
// 4-aligned.
namespace feature {
inline constexpr uint64_t kBase = 0x10000;
inline constexpr uint64_t kAcquisitionStart = 0x10000;   // WO: write 1
inline constexpr uint64_t kAcquisitionStop = 0x10004;    // WO: write 1
inline constexpr uint64_t kAcquisitionStatus = 0x10008;  // RO: 1 while acquiring
inline constexpr uint64_t kExposureTime = 0x10010;       // RW: µs, [kExposureMinUs, kExposureMaxUs]
inline constexpr uint64_t kGain = 0x10014;               // RW: analog gain in 0.01 dB, [0, 2400]
inline constexpr uint64_t kPixelFormat = 0x10018;        // RW: PFNC code (Mono8/Mono12/Mono16)
inline constexpr uint64_t kWidth = 0x10020;              // RW: pixels
inline constexpr uint64_t kHeight = 0x10024;             // RW: pixels
inline constexpr uint64_t kOffsetX = 0x10028;            // RW: pixels
inline constexpr uint64_t kOffsetY = 0x1002C;            // RW: pixels
inline constexpr uint64_t kSensorWidth = 0x10030;        // RO
inline constexpr uint64_t kSensorHeight = 0x10034;       // RO
inline constexpr uint64_t kDeviceTemperature = 0x10040;  // RO: int32, milli-degrees Celsius
inline constexpr uint64_t kFilterSelect = 0x10050;       // RW: 0 clear, 1 red, 2 green, 3 blue (slow)
inline constexpr uint64_t kEnd = 0x10054;

inline constexpr uint32_t kExposureMinUs = 10;
inline constexpr uint32_t kExposureMaxUs = 60'000'000;
inline constexpr uint32_t kGainMaxCentiDb = 2400;
inline constexpr uint32_t kMinRoiSize = 8;

inline const char* name(uint64_t address) {
    switch (address) {
        case kAcquisitionStart: return "AcquisitionStart";
        case kAcquisitionStop: return "AcquisitionStop";
        case kAcquisitionStatus: return "AcquisitionStatus";
        case kExposureTime: return "ExposureTime";
        case kGain: return "Gain";
        case kPixelFormat: return "PixelFormat";
        case kWidth: return "Width";
        case kHeight: return "Height";
        case kOffsetX: return "OffsetX";
        case kOffsetY: return "OffsetY";
        case kSensorWidth: return "SensorWidth";
        case kSensorHeight: return "SensorHeight";
        case kDeviceTemperature: return "DeviceTemperature";
        case kFilterSelect: return "FilterSelect";
        default: return nullptr;
    }
}
}  // namespace feature

// PFNC pixel format codes.
inline constexpr uint32_t kPfncMono8 = 0x01080001;
inline constexpr uint32_t kPfncMono12 = 0x01100005;
inline constexpr uint32_t kPfncMono16 = 0x01100007;
inline constexpr size_t bytes_per_pixel(uint32_t pfnc) { return pfnc == kPfncMono8 ? 1 : 2; }

// --- streaming --------------------------------------------------------------------------------
inline constexpr uint32_t kLeaderMagic = 0x4C563355;   // "U3VL"
inline constexpr uint32_t kTrailerMagic = 0x54563355;  // "U3VT"
inline constexpr uint16_t kPayloadTypeImage = 0x0001;

// Leader: magic u32, reserved u16, leader size u16, block id u64, reserved u16, payload type u16,
// timestamp u64, pixel format u32, width u32, height u32, x offset u32, y offset u32,
// x padding u16, reserved u16 — 52 bytes.
inline constexpr size_t kLeaderSize = 52;
struct Leader {
    uint64_t block_id = 0;
    uint16_t payload_type = kPayloadTypeImage;
    uint64_t timestamp_ns = 0;
    uint32_t pixel_format = 0;
    uint32_t width = 0, height = 0, offset_x = 0, offset_y = 0;
    uint16_t padding_x = 0;
};
inline std::vector<uint8_t> encode_leader(const Leader& l) {
    std::vector<uint8_t> out(kLeaderSize, 0);
    uint8_t* p = out.data();
    put_u32(p, kLeaderMagic);
    put_u16(p + 6, uint16_t(kLeaderSize));
    put_u64(p + 8, l.block_id);
    put_u16(p + 18, l.payload_type);
    put_u64(p + 20, l.timestamp_ns);
    put_u32(p + 28, l.pixel_format);
    put_u32(p + 32, l.width);
    put_u32(p + 36, l.height);
    put_u32(p + 40, l.offset_x);
    put_u32(p + 44, l.offset_y);
    put_u16(p + 48, l.padding_x);
    return out;
}
// Empty when `bytes` is not a leader (wrong magic, too short, or a size field beyond the bytes).
inline std::optional<Leader> decode_leader(std::span<const uint8_t> bytes) {
    if (bytes.size() < kLeaderSize || get_u32(bytes.data()) != kLeaderMagic) return std::nullopt;
    const uint8_t* p = bytes.data();
    const uint16_t size = get_u16(p + 6);
    if (size < kLeaderSize || size > bytes.size()) return std::nullopt;
    Leader l;
    l.block_id = get_u64(p + 8);
    l.payload_type = get_u16(p + 18);
    l.timestamp_ns = get_u64(p + 20);
    l.pixel_format = get_u32(p + 28);
    l.width = get_u32(p + 32);
    l.height = get_u32(p + 36);
    l.offset_x = get_u32(p + 40);
    l.offset_y = get_u32(p + 44);
    l.padding_x = get_u16(p + 48);
    return l;
}

// Trailer: magic u32, reserved u16, trailer size u16, block id u64, status u32 (a U3V status in
// its low 16 bits), valid payload size u64 — 28 bytes — then, as the U3V image trailer has it,
// u32 size_y (lines actually delivered): 32 bytes. Decoders accept ≥ 28 (size_y optional).
inline constexpr size_t kTrailerMinSize = 28;
inline constexpr size_t kTrailerSize = 32;
struct Trailer {
    uint64_t block_id = 0;
    uint32_t status = 0;
    uint64_t valid_payload_size = 0;
    uint32_t size_y = 0;
};
inline std::vector<uint8_t> encode_trailer(const Trailer& t) {
    std::vector<uint8_t> out(kTrailerSize, 0);
    uint8_t* p = out.data();
    put_u32(p, kTrailerMagic);
    put_u16(p + 6, uint16_t(kTrailerSize));
    put_u64(p + 8, t.block_id);
    put_u32(p + 16, t.status);
    put_u64(p + 20, t.valid_payload_size);
    put_u32(p + 28, t.size_y);
    return out;
}
inline bool looks_like_trailer(std::span<const uint8_t> bytes) {
    return bytes.size() >= kTrailerMinSize && bytes.size() < kMaxPacketSize && get_u32(bytes.data()) == kTrailerMagic;
}
inline std::optional<Trailer> decode_trailer(std::span<const uint8_t> bytes) {
    if (bytes.size() < kTrailerMinSize || get_u32(bytes.data()) != kTrailerMagic) return std::nullopt;
    const uint8_t* p = bytes.data();
    const uint16_t size = get_u16(p + 6);
    if (size < kTrailerMinSize || size > bytes.size()) return std::nullopt;
    Trailer t;
    t.block_id = get_u64(p + 8);
    t.status = get_u32(p + 16);
    t.valid_payload_size = get_u64(p + 20);
    t.size_y = size >= kTrailerSize ? get_u32(p + 28) : 0;
    return t;
}

}  // namespace brdfkit::internal::u3v
