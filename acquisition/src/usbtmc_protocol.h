// usbtmc_protocol.h — private: the USBTMC (USB Test & Measurement Class, rev 1.0) bulk message
// layout and class control requests, shared by the gonio driver (gonio.cpp) and its simulator
// (gonio_sim_usbtmc.cpp) so both sides agree byte for byte. Nothing here talks to a transport.
//
// Bulk-OUT header (12 bytes, little-endian):
//   [0] MsgID  [1] bTag  [2] ~bTag  [3] 0x00  [4..7] u32 TransferSize  [8] bmTransferAttributes
//   [9] TermChar (REQUEST_DEV_DEP_MSG_IN only)  [10..11] reserved 0
// DEV_DEP_MSG_OUT (MsgID 1) carries TransferSize (> 0) payload bytes after the header, zero-padded
// so the whole message is a multiple of 4 bytes; attribute bit 0 = EOM (last part of the message).
// REQUEST_DEV_DEP_MSG_IN (MsgID 2) asks the device for at most TransferSize bytes; attribute
// bit 1 = TermChar enabled, [9] = TermChar. The device answers on bulk-IN with DEV_DEP_MSG_IN
// (MsgID 2, same bTag): header with TransferSize = the bytes in this reply, attribute bit 0 = EOM,
// then the data, padded to a multiple of 4. bTag cycles 1..255 (never 0) and differs from the
// previous message's. (USBTMC 1.0 §3.2; Linux drivers/usb/class/usbtmc.c; python-usbtmc.)
#pragma once
#include <brdfkit/core/result.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <span>
#include <string>
#include <vector>

namespace brdfkit::internal::usbtmc {

inline constexpr size_t kHeaderSize = 12;

// MsgID values.
inline constexpr uint8_t kDevDepMsgOut = 1;
inline constexpr uint8_t kRequestDevDepMsgIn = 2;
inline constexpr uint8_t kDevDepMsgIn = 2;  // the device's reply uses the same MsgID as the request

// bmTransferAttributes bits.
inline constexpr uint8_t kAttrEom = 0x01;            // DEV_DEP_MSG_OUT / DEV_DEP_MSG_IN
inline constexpr uint8_t kAttrTermCharEnabled = 0x02;  // REQUEST_DEV_DEP_MSG_IN

// Class-specific control requests (bRequest). bmRequestType 0xA1 (IN | class | interface) for
// INITIATE_CLEAR, CHECK_CLEAR_STATUS, GET_CAPABILITIES (wIndex = interface number); 0xA2
// (IN | class | endpoint) for the abort requests (wIndex = the endpoint address, wValue = bTag).
inline constexpr uint8_t kRequestTypeInterface = 0xA1;
inline constexpr uint8_t kRequestTypeEndpoint = 0xA2;
inline constexpr uint8_t kInitiateAbortBulkOut = 1;
inline constexpr uint8_t kCheckAbortBulkOutStatus = 2;
inline constexpr uint8_t kInitiateAbortBulkIn = 3;
inline constexpr uint8_t kCheckAbortBulkInStatus = 4;
inline constexpr uint8_t kInitiateClear = 5;
inline constexpr uint8_t kCheckClearStatus = 6;
inline constexpr uint8_t kGetCapabilities = 7;

// wLength of each request's reply (USBTMC 1.0 tables 19, 21, 25, 27, 31, 33, 37).
inline constexpr uint16_t kInitiateAbortLength = 2;   // {status, bTag}
inline constexpr uint16_t kCheckAbortLength = 8;      // {status, bmAbortBulkIn | reserved, 2 reserved, u32 NBYTES_RXD}
inline constexpr uint16_t kInitiateClearLength = 1;   // {status}
inline constexpr uint16_t kCheckClearLength = 2;      // {status, bmClear}
inline constexpr uint16_t kGetCapabilitiesLength = 0x18;

// USBTMC_status values (docs/gonio.md#usbtmc-framing): SUCCESS/PENDING/FAILED; TRANSFER_NOT_IN_PROGRESS
// (USBTMC 1.0 table 16) is what a device answers to an abort whose bTag is not the active one.
inline constexpr uint8_t kStatusSuccess = 0x01;
inline constexpr uint8_t kStatusPending = 0x02;
inline constexpr uint8_t kStatusFailed = 0x80;
inline constexpr uint8_t kStatusTransferNotInProgress = 0x81;

// bmAbortBulkIn bit 0 in CHECK_ABORT_BULK_IN_STATUS: the device still has data queued on bulk-IN
// (the host must read it before the abort can complete).
inline constexpr uint8_t kAbortBulkInFifoHasData = 0x01;

// GET_CAPABILITIES device capability bit 0: the device honours TermChar in REQUEST_DEV_DEP_MSG_IN.
inline constexpr uint8_t kCapTermChar = 0x01;

// Replies whose header claims more than this are refused before anything is allocated.
inline constexpr uint32_t kMaxTransferSize = 1u << 20;

// The tag after `previous`: 1..255, never 0, never equal to the previous one.
inline uint8_t next_tag(uint8_t previous) { return previous >= 255 ? uint8_t(1) : uint8_t(previous + 1); }

inline constexpr size_t padded_size(size_t n) { return (n + 3) & ~size_t(3); }

inline void put_u32(uint8_t* p, uint32_t v) {
    p[0] = uint8_t(v);
    p[1] = uint8_t(v >> 8);
    p[2] = uint8_t(v >> 16);
    p[3] = uint8_t(v >> 24);
}
inline uint32_t get_u32(const uint8_t* p) {
    return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}

// A decoded 12-byte bulk header (either direction).
struct BulkHeader {
    uint8_t msg_id = 0;
    uint8_t tag = 0;
    uint32_t transfer_size = 0;
    uint8_t attributes = 0;
    uint8_t term_char = 0;
    bool eom() const { return (attributes & kAttrEom) != 0; }
};

inline void encode_header(uint8_t* out, uint8_t msg_id, uint8_t tag, uint32_t size, uint8_t attributes,
                          uint8_t term_char) {
    out[0] = msg_id;
    out[1] = tag;
    out[2] = uint8_t(~tag);
    out[3] = 0;
    put_u32(out + 4, size);
    out[8] = attributes;
    out[9] = term_char;
    out[10] = 0;
    out[11] = 0;
}

// DEV_DEP_MSG_OUT: header + payload + zero padding to a multiple of 4.
inline std::vector<uint8_t> encode_dev_dep_msg_out(uint8_t tag, std::span<const uint8_t> payload, bool eom) {
    std::vector<uint8_t> out(kHeaderSize + padded_size(payload.size()), 0);
    encode_header(out.data(), kDevDepMsgOut, tag, uint32_t(payload.size()), eom ? kAttrEom : 0, 0);
    std::copy(payload.begin(), payload.end(), out.begin() + kHeaderSize);
    return out;
}

// REQUEST_DEV_DEP_MSG_IN: 12 bytes; term_char < 0 disables TermChar.
inline std::vector<uint8_t> encode_request_dev_dep_msg_in(uint8_t tag, uint32_t max_size, int term_char) {
    std::vector<uint8_t> out(kHeaderSize, 0);
    encode_header(out.data(), kRequestDevDepMsgIn, tag, max_size, term_char >= 0 ? kAttrTermCharEnabled : 0,
                  term_char >= 0 ? uint8_t(term_char) : 0);
    return out;
}

// DEV_DEP_MSG_IN header for a reply of `size` bytes.
inline void encode_dev_dep_msg_in_header(uint8_t* out, uint8_t tag, uint32_t size, bool eom) {
    encode_header(out, kDevDepMsgIn, tag, size, eom ? kAttrEom : 0, 0);
}

inline std::string hex_bytes(std::span<const uint8_t> bytes, size_t max_count = 12) {
    std::string s;
    char buf[4];
    for (size_t i = 0; i < bytes.size() && i < max_count; ++i) {
        std::snprintf(buf, sizeof buf, "%02x", bytes[i]);
        if (!s.empty()) s += ' ';
        s += buf;
    }
    if (bytes.size() > max_count) s += " ...";
    return s;
}

// Decodes and validates the fixed part of a 12-byte header: bTag != 0, bTagInverse == ~bTag,
// byte 3 == 0. Does not judge MsgID or TransferSize (the caller knows what it expects).
// Errors: Protocol with the offending bytes.
[[nodiscard]] inline Result<BulkHeader> decode_header(std::span<const uint8_t> bytes) {
    if (bytes.size() < kHeaderSize)
        return unexpected(ErrorCode::Protocol, "USBTMC header needs 12 bytes, got " + std::to_string(bytes.size()) +
                                                   " (" + hex_bytes(bytes) + ")");
    if (bytes[1] == 0 || bytes[2] != uint8_t(~bytes[1]) || bytes[3] != 0)
        return unexpected(ErrorCode::Protocol,
                          "not a USBTMC header (bTag/~bTag/reserved bytes wrong): " + hex_bytes(bytes.first(12)));
    BulkHeader h;
    h.msg_id = bytes[0];
    h.tag = bytes[1];
    h.transfer_size = get_u32(bytes.data() + 4);
    h.attributes = bytes[8];
    h.term_char = bytes[9];
    return h;
}

}  // namespace brdfkit::internal::usbtmc
