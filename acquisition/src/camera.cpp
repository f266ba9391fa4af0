// camera.cpp — the U3V-style camera driver (camera.h). Wire formats in u3v_protocol.h.
#include <brdfkit/acquisition/camera.h>
#include <brdfkit/core/text.h>
#include <brdfkit/core/log.h>

#include "u3v_protocol.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>

namespace brdfkit {

namespace u3v = internal::u3v;

namespace {

const Logger kLog("acquisition.camera");

// Bounds on what the device may tell us, so nothing is sized from an untrusted register alone.
constexpr uint32_t kMaxTransferCap = 65536 + u3v::kHeaderSize;  // control transfers
constexpr uint32_t kBootstrapChunk = 64;     // READMEM size before SBRM says more
constexpr int kMaxIgnoredReplies = 16;       // stray replies per attempt before resending
constexpr int kMaxPendingAcks = 64;          // PENDING_ACKs per command
constexpr uint32_t kMaxLeaderCap = 4096;
constexpr uint32_t kMaxTrailerCap = 4096;
constexpr uint64_t kMaxPayloadCap = 256ull << 20;
constexpr int kMaxSensorSide = 65536;

std::string register_label(uint64_t address) {
    if (const char* n = u3v::feature::name(address)) return hex(address) + " (" + n + ")";
    return hex(address);
}

std::string trim_string(const std::vector<uint8_t>& bytes) {
    size_t n = 0;
    while (n < bytes.size() && bytes[n] != 0) ++n;
    std::string s(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
    for (char& c : s)
        if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
    return s;
}

size_t round_up(size_t v, size_t to) { return (v + to - 1) / to * to; }

}  // namespace

const char* to_string(PixelFormat format) {
    switch (format) {
        case PixelFormat::Mono8: return "Mono8";
        case PixelFormat::Mono12: return "Mono12";
        case PixelFormat::Mono16: return "Mono16";
    }
    return "unknown";
}

const char* to_string(ColorFilter filter) {
    switch (filter) {
        case ColorFilter::Clear: return "clear";
        case ColorFilter::Red: return "red";
        case ColorFilter::Green: return "green";
        case ColorFilter::Blue: return "blue";
    }
    return "unknown";
}

std::string Roi::to_string() const {
    return std::to_string(width) + "x" + std::to_string(height) + "+" + std::to_string(offset_x) + "+" +
           std::to_string(offset_y);
}

std::string CameraIdentity::to_string() const {
    return manufacturer + " " + model + " serial " + serial + " (version " + device_version + ")";
}

std::string CameraStats::to_string() const {
    return str("frames ", frames, ", partial ", partial_frames, ", lost ", lost_frames, ", stream errors ",
               stream_errors, ", control retries ", control_retries, ", pending acks ", pending_acks);
}

struct Camera::Impl {
    std::unique_ptr<Transport> transport;
    CameraOptions options;
    CameraIdentity identity;
    CameraStats stats;
    uint16_t request_id = 0;
    int ack_timeout_ms = 0;
    uint32_t max_cmd = 0, max_ack = 0;
    std::vector<uint8_t> rx;  // acknowledgement buffer

    // Settings as last written (the frame tags) and the stream configuration.
    double exposure_us = 0, gain_db = 0;
    ColorFilter filter = ColorFilter::Clear;
    PixelFormat format = PixelFormat::Mono12;
    Roi roi;
    bool acquiring = false;
    uint64_t payload_size = 0;
    uint32_t transfer_size = 0, max_leader = 0, max_trailer = 0;
    bool have_block_id = false;
    uint64_t last_block_id = 0;
    std::vector<uint8_t> stream_buf;

    std::string name() const { return transport ? transport->describe() : std::string("camera (closed)"); }

    Result<void> check_open() const {
        if (!transport) return unexpected(ErrorCode::NotConnected, "camera: the transport is closed");
        return {};
    }

    // One GenCP transaction: send `command`, wait for the acknowledgement `ack_command` with the
    // same request id; PENDING_ACK extends the wait; stray or malformed replies are ignored (and
    // remembered) until the wait ends; then the command is resent with COMMAND_RESEND, up to
    // options.max_attempts sends in all. Returns the acknowledgement's payload.
    Result<std::vector<uint8_t>> transact(std::vector<uint8_t> packet, uint16_t ack_code,
                                          const std::string& what) {
        BRDFKIT_TRY(check_open());
        const uint16_t id = ++request_id;
        u3v::put_u16(packet.data() + 10, id);
        Error last{ErrorCode::Timeout, "no acknowledgement"};
        for (int attempt = 0; attempt < options.max_attempts; ++attempt) {
            uint16_t flags = u3v::kFlagRequestAck;
            if (attempt > 0) {
                flags |= u3v::kFlagCommandResend;
                ++stats.control_retries;
            }
            u3v::put_u16(packet.data() + 4, flags);
            auto sent = transport->bulk_out(u3v::kControlOut, packet, ack_timeout_ms);
            if (!sent) {
                if (sent.error().code == ErrorCode::NotConnected) return sent.error();
                last = sent.error();
                if (sent.error().code == ErrorCode::Transfer) (void)transport->clear_halt(u3v::kControlOut);
                continue;
            }
            if (auto outcome = await_ack(id, ack_code, what, last)) return std::move(*outcome);
        }
        return unexpected(last.code, name() + ": " + what + ": no valid acknowledgement after " +
                                         std::to_string(options.max_attempts) + " attempts; last problem: " +
                                         last.message);
    }

    // Reads replies after one send of request `id` until its acknowledgement comes or the wait
    // ends. Returns the transaction's outcome (the acknowledgement's payload, an unplug, a refusal),
    // or nothing when the command is to be sent again; `last` keeps the latest problem seen.
    std::optional<Result<std::vector<uint8_t>>> await_ack(uint16_t id, uint16_t ack_code, const std::string& what,
                                                          Error& last) {
        int timeout_ms = ack_timeout_ms;
        int ignored = 0, pendings = 0;
        while (ignored <= kMaxIgnoredReplies) {
            rx.resize(max_ack);
            auto got = transport->bulk_in(u3v::kControlIn, rx, timeout_ms);
            if (!got) {
                if (got.error().code == ErrorCode::NotConnected) return Result<std::vector<uint8_t>>(got.error());
                if (got.error().code == ErrorCode::Transfer) (void)transport->clear_halt(u3v::kControlIn);
                // A timeout after stray replies: the stray reply is the better diagnosis.
                if (got.error().code != ErrorCode::Timeout)
                    last = got.error();
                else if (ignored == 0)
                    last = Error{ErrorCode::Timeout, "no acknowledgement within " + std::to_string(timeout_ms) + " ms"};
                break;
            }
            if (auto stray = stray_reply(*got, id)) {
                last = std::move(*stray);
                ++ignored;
                continue;
            }
            const u3v::Header h = u3v::decode_header(rx.data());
            const uint8_t* payload = rx.data() + u3v::kHeaderSize;
            if (h.command == u3v::kPendingAck) {
                if (h.size != 4) {
                    last = Error{ErrorCode::Protocol, "PENDING_ACK with " + std::to_string(h.size) +
                                                          " payload bytes (expected 4)"};
                    ++ignored;
                    continue;
                }
                ++stats.pending_acks;
                if (++pendings > kMaxPendingAcks) {
                    last = Error{ErrorCode::Timeout, "device kept answering PENDING_ACK (" +
                                                         std::to_string(kMaxPendingAcks) + " times)"};
                    break;
                }
                // The device promises the real acknowledgement within timeout_ms from now.
                timeout_ms = options.control_timeouts.effective(u3v::get_u16(payload + 2));
                continue;
            }
            if (h.command != ack_code) {
                last = Error{ErrorCode::Protocol, "acknowledgement command " + hex(h.command, 4) +
                                                      ", expected " + hex(ack_code, 4)};
                ++ignored;
                continue;
            }
            if (h.flags != u3v::kStatusSuccess) {
                if (h.flags == u3v::kStatusBusy) {
                    last = Error{ErrorCode::Timeout, "device busy"};
                    break;  // resend
                }
                return Result<std::vector<uint8_t>>(unexpected(
                    ErrorCode::Unsupported,
                    name() + ": " + what + " refused: " + u3v::status_name(h.flags) + " (" + hex(h.flags, 4) + ")"));
            }
            return Result<std::vector<uint8_t>>(std::vector<uint8_t>(payload, payload + h.size));
        }
        if (ignored > kMaxIgnoredReplies) kLog.debug(name() + ": too many stray replies; resending");
        return std::nullopt;
    }

    // Why the `n`-byte reply in rx is not an acknowledgement of request `id` (too short, wrong
    // magic, a size that disagrees with the transfer, another request id), or nothing.
    std::optional<Error> stray_reply(size_t n, uint16_t id) const {
        if (n < u3v::kHeaderSize)
            return Error{ErrorCode::Protocol,
                         "acknowledgement of " + std::to_string(n) + " bytes, shorter than the 12-byte U3VC header"};
        const u3v::Header h = u3v::decode_header(rx.data());
        if (h.magic != u3v::kControlMagic)
            return Error{ErrorCode::Protocol, "acknowledgement with wrong magic " + hex(h.magic, 8) +
                                                  " (expected U3VC " + hex(u3v::kControlMagic, 8) + ")"};
        if (size_t(h.size) + u3v::kHeaderSize != n)
            return Error{ErrorCode::Protocol, "acknowledgement header announces " + std::to_string(h.size) +
                                                  " payload bytes but the transfer carried " +
                                                  std::to_string(n - u3v::kHeaderSize) + " (short or garbled reply)"};
        if (h.id != id)
            return Error{ErrorCode::Protocol,
                         "acknowledgement with request id " + std::to_string(h.id) + ", expected " + std::to_string(id)};
        return std::nullopt;
    }

    size_t read_chunk_limit() const { return max_ack - u3v::kHeaderSize; }
    size_t write_chunk_limit() const { return max_cmd - u3v::kHeaderSize - 8; }

    Result<std::vector<uint8_t>> read_memory(uint64_t address, size_t size) {
        if (size > kMaxPayloadCap)
            return unexpected(ErrorCode::InvalidArgument, name() + ": READMEM of " + std::to_string(size) + " bytes");
        std::vector<uint8_t> out;
        out.reserve(size);
        while (out.size() < size) {
            const size_t chunk = std::min(size - out.size(), std::min<size_t>(read_chunk_limit(), 0xFFFF));
            const uint64_t at = address + out.size();
            auto ack = transact(u3v::encode_readmem(0, 0, at, uint16_t(chunk)), u3v::kReadMemAck,
                                "READMEM " + register_label(at) + " (" + std::to_string(chunk) + " bytes)");
            if (!ack) return ack.error();
            if (ack->size() != chunk)
                return unexpected(ErrorCode::Protocol, name() + ": READMEM " + register_label(at) + " returned " +
                                                           std::to_string(ack->size()) + " bytes, asked for " +
                                                           std::to_string(chunk));
            out.insert(out.end(), ack->begin(), ack->end());
        }
        return out;
    }

    Result<void> write_memory(uint64_t address, std::span<const uint8_t> data) {
        size_t done = 0;
        while (done < data.size()) {
            const size_t chunk = std::min(data.size() - done, write_chunk_limit());
            const uint64_t at = address + done;
            const std::string what = "WRITEMEM " + register_label(at) + " (" + std::to_string(chunk) + " bytes)";
            auto ack = transact(u3v::encode_writemem(0, 0, at, data.subspan(done, chunk)),
                                u3v::kWriteMemAck, what);
            if (!ack) return ack.error();
            if (ack->size() != 4 || u3v::get_u16(ack->data() + 2) != chunk)
                return unexpected(ErrorCode::Protocol,
                                  name() + ": " + what + ": acknowledgement reports " +
                                      (ack->size() == 4 ? std::to_string(u3v::get_u16(ack->data() + 2)) : std::string("?")) +
                                      " bytes written");
            done += chunk;
        }
        return {};
    }

    Result<uint32_t> read_u32(uint64_t address) {
        auto b = read_memory(address, 4);
        if (!b) return b.error();
        return u3v::get_u32(b->data());
    }
    Result<uint64_t> read_u64(uint64_t address) {
        auto b = read_memory(address, 8);
        if (!b) return b.error();
        return u3v::get_u64(b->data());
    }
    Result<void> write_u32(uint64_t address, uint32_t value) {
        uint8_t b[4];
        u3v::put_u32(b, value);
        return write_memory(address, b);
    }

    Result<void> bootstrap() {
        ack_timeout_ms = options.control_timeouts.effective(options.control_timeouts.default_ms);
        max_cmd = kBootstrapChunk + u3v::kHeaderSize + 8;
        max_ack = kBootstrapChunk + u3v::kHeaderSize;
        auto read_string = [&](uint64_t address) -> Result<std::string> {
            auto b = read_memory(address, u3v::abrm::kStringSize);
            if (!b) return b.error();
            return trim_string(*b);
        };
        auto version = read_u32(u3v::abrm::kGenCpVersion);
        if (!version) return version.error();
        identity.gencp_version = *version;
        auto s = read_string(u3v::abrm::kManufacturerName);
        if (!s) return s.error();
        identity.manufacturer = *s;
        if (!(s = read_string(u3v::abrm::kModelName))) return s.error();
        identity.model = *s;
        if (!(s = read_string(u3v::abrm::kDeviceVersion))) return s.error();
        identity.device_version = *s;
        if (!(s = read_string(u3v::abrm::kSerialNumber))) return s.error();
        identity.serial = *s;
        auto response = read_u32(u3v::abrm::kMaxDeviceResponseTime);
        if (!response) return response.error();
        identity.max_device_response_ms = int(std::min<uint32_t>(*response, 600000));
        // Aravis: wait for an acknowledgement max(5 ms, MaxDeviceResponseTime), here capped too.
        ack_timeout_ms = options.control_timeouts.effective(identity.max_device_response_ms);
        auto sbrm = read_u64(u3v::abrm::kSbrmAddress);
        if (!sbrm) return sbrm.error();
        identity.sbrm_address = *sbrm;
        auto mc = read_u32(*sbrm + u3v::sbrm::kMaxCommandTransfer);
        if (!mc) return mc.error();
        auto ma = read_u32(*sbrm + u3v::sbrm::kMaxAckTransfer);
        if (!ma) return ma.error();
        if (*mc < u3v::kHeaderSize + 8 + 4 || *ma < u3v::kHeaderSize + 8)
            return unexpected(ErrorCode::Protocol, name() + ": implausible SBRM transfer sizes (max command " +
                                                       std::to_string(*mc) + ", max ack " + std::to_string(*ma) +
                                                       " bytes)");
        identity.max_command_transfer = *mc;
        identity.max_ack_transfer = *ma;
        max_cmd = std::min(*mc, kMaxTransferCap);
        max_ack = std::min(*ma, kMaxTransferCap);
        auto sirm = read_u64(*sbrm + u3v::sbrm::kSirmAddress);
        if (!sirm) return sirm.error();
        if (*sirm == 0) return unexpected(ErrorCode::Unsupported, name() + ": device has no streaming interface (SIRM address 0)");
        identity.sirm_address = *sirm;
        auto sw = read_u32(u3v::feature::kSensorWidth);
        if (!sw) return sw.error();
        auto sh = read_u32(u3v::feature::kSensorHeight);
        if (!sh) return sh.error();
        if (*sw == 0 || *sh == 0 || *sw > uint32_t(kMaxSensorSide) || *sh > uint32_t(kMaxSensorSide))
            return unexpected(ErrorCode::Protocol, name() + ": implausible sensor size " + std::to_string(*sw) + "x" +
                                                       std::to_string(*sh));
        identity.sensor_width = int(*sw);
        identity.sensor_height = int(*sh);
        // Start from a known stream state: stopped, disabled, endpoint halt cleared (Aravis #301).
        BRDFKIT_TRY(write_u32(u3v::feature::kAcquisitionStop, 1));
        BRDFKIT_TRY(write_u32(identity.sirm_address + u3v::sirm::kControl, 0));
        BRDFKIT_TRY(transport->clear_halt(u3v::kStreamIn));
        return refresh_settings();
    }

    Result<void> refresh_settings() {
        auto e = read_u32(u3v::feature::kExposureTime);
        if (!e) return e.error();
        exposure_us = *e;
        auto g = read_u32(u3v::feature::kGain);
        if (!g) return g.error();
        gain_db = *g * 0.01;
        auto f = read_u32(u3v::feature::kFilterSelect);
        if (!f) return f.error();
        filter = ColorFilter(std::min<uint32_t>(*f, 3));
        auto p = read_u32(u3v::feature::kPixelFormat);
        if (!p) return p.error();
        if (*p != u3v::kPfncMono8 && *p != u3v::kPfncMono12 && *p != u3v::kPfncMono16)
            return unexpected(ErrorCode::Unsupported, name() + ": pixel format " + hex(*p, 8) + " is not Mono8/12/16");
        format = PixelFormat(*p);
        auto r = read_roi();
        if (!r) return r.error();
        roi = *r;
        return {};
    }

    Result<Roi> read_roi() {
        auto b = read_memory(u3v::feature::kWidth, 16);
        if (!b) return b.error();
        Roi r;
        r.width = int(std::min<uint32_t>(u3v::get_u32(b->data()), kMaxSensorSide));
        r.height = int(std::min<uint32_t>(u3v::get_u32(b->data() + 4), kMaxSensorSide));
        r.offset_x = int(std::min<uint32_t>(u3v::get_u32(b->data() + 8), kMaxSensorSide));
        r.offset_y = int(std::min<uint32_t>(u3v::get_u32(b->data() + 12), kMaxSensorSide));
        return r;
    }

    // SIRM: the transfer schedule for the current payload, then stream enable.
    Result<void> configure_stream() {
        const uint64_t sirm = identity.sirm_address;
        auto payload = read_u64(sirm + u3v::sirm::kRequiredPayloadSize);
        if (!payload) return payload.error();
        auto leader = read_u32(sirm + u3v::sirm::kRequiredLeaderSize);
        if (!leader) return leader.error();
        auto trailer = read_u32(sirm + u3v::sirm::kRequiredTrailerSize);
        if (!trailer) return trailer.error();
        const uint64_t expected = uint64_t(roi.width) * uint64_t(roi.height) *
                                  u3v::bytes_per_pixel(static_cast<uint32_t>(format));
        if (*payload < expected || *payload > kMaxPayloadCap || *leader < u3v::kLeaderSize ||
            *leader > kMaxLeaderCap || *trailer < u3v::kTrailerMinSize || *trailer > kMaxTrailerCap)
            return unexpected(ErrorCode::Protocol,
                              name() + ": implausible stream sizes (payload " + std::to_string(*payload) +
                                  " bytes for a " + roi.to_string() + " " + to_string(format) + " image, leader " +
                                  std::to_string(*leader) + ", trailer " + std::to_string(*trailer) + ")");
        payload_size = *payload;
        const size_t mps = transport->max_packet_size(u3v::kStreamIn);
        const size_t packet = mps == 0 ? u3v::kMaxPacketSize : mps;
        max_leader = uint32_t(round_up(*leader, packet));
        max_trailer = uint32_t(round_up(*trailer, packet));
        // Aravis' schedule: N transfers of T bytes, then final1 (whole packets) and final2 (the
        // rest, in one more packet-sized buffer).
        size_t t = std::min<size_t>(options.max_transfer_size / packet * packet, payload_size / packet * packet);
        if (t == 0) t = packet;
        const uint64_t count = payload_size / t;
        const uint64_t rem = payload_size - count * t;
        const uint64_t final1 = rem / packet * packet;
        const uint64_t final2 = round_up(rem - final1, packet) * (rem > final1 ? 1 : 0);
        transfer_size = uint32_t(t);
        BRDFKIT_TRY(write_u32(sirm + u3v::sirm::kMaxLeaderSize, max_leader));
        BRDFKIT_TRY(write_u32(sirm + u3v::sirm::kMaxTrailerSize, max_trailer));
        BRDFKIT_TRY(write_u32(sirm + u3v::sirm::kPayloadTransferSize, transfer_size));
        BRDFKIT_TRY(write_u32(sirm + u3v::sirm::kPayloadTransferCount, uint32_t(count)));
        BRDFKIT_TRY(write_u32(sirm + u3v::sirm::kPayloadFinalTransfer1Size, uint32_t(final1)));
        BRDFKIT_TRY(write_u32(sirm + u3v::sirm::kPayloadFinalTransfer2Size, uint32_t(final2)));
        BRDFKIT_TRY(write_u32(sirm + u3v::sirm::kControl, u3v::sirm::kControlStreamEnable));
        return {};
    }

    Result<void> start() {
        BRDFKIT_TRY(check_open());
        if (acquiring) return {};
        BRDFKIT_TRY(configure_stream());
        BRDFKIT_TRY(write_u32(u3v::feature::kAcquisitionStart, 1));
        acquiring = true;
        have_block_id = false;
        return {};
    }

    Result<void> stop() {
        BRDFKIT_TRY(check_open());
        acquiring = false;
        BRDFKIT_TRY(write_u32(u3v::feature::kAcquisitionStop, 1));
        return write_u32(identity.sirm_address + u3v::sirm::kControl, 0);
    }

    // After a stream error the device may be mid-frame: disable the stream (the device drops
    // what it had queued), clear the endpoint halt, enable again.
    void resync() {
        ++stats.stream_errors;
        if (!transport) return;
        (void)write_u32(identity.sirm_address + u3v::sirm::kControl, 0);
        (void)transport->clear_halt(u3v::kStreamIn);
        (void)write_u32(identity.sirm_address + u3v::sirm::kControl, u3v::sirm::kControlStreamEnable);
        have_block_id = false;
    }

    Error stream_error(ErrorCode code, const std::string& message) {
        Error e{code, name() + ": " + message};
        if (code != ErrorCode::NotConnected) resync();
        return e;
    }

    Result<void> grab(Frame& frame) {
        BRDFKIT_TRY(check_open());
        if (!acquiring) BRDFKIT_TRY(start());
        auto leader = read_leader();
        if (!leader) return leader.error();
        const size_t image_bytes = size_t(leader->width) * leader->height * u3v::bytes_per_pixel(leader->pixel_format);
        std::optional<u3v::Trailer> trailer;
        auto received = read_payload(*leader, image_bytes, trailer);
        if (!received) return received.error();
        if (!trailer) {
            auto t = read_trailer(*leader);
            if (!t) return t.error();
            trailer = *t;
        }
        if (trailer->block_id != leader->block_id)
            return stream_error(ErrorCode::Protocol, "trailer block id " + std::to_string(trailer->block_id) +
                                                         " does not match the leader's " +
                                                         std::to_string(leader->block_id));
        if (trailer->valid_payload_size != *received)
            return stream_error(ErrorCode::Protocol,
                                "payload size disagrees with the trailer for block " + std::to_string(leader->block_id) +
                                    ": received " + std::to_string(*received) + " bytes, trailer says " +
                                    std::to_string(trailer->valid_payload_size));
        if (have_block_id && leader->block_id > last_block_id + 1)
            stats.lost_frames += int64_t(leader->block_id - last_block_id - 1);
        have_block_id = true;
        last_block_id = leader->block_id;
        if (*received < image_bytes || (trailer->status & 0xFFFF) != u3v::kStatusSuccess) {
            ++stats.partial_frames;
            return unexpected(ErrorCode::Transfer,
                              name() + ": partial frame, block " + std::to_string(leader->block_id) + ": " +
                                  std::to_string(*received) + " of " + std::to_string(image_bytes) +
                                  " payload bytes (trailer status: " + u3v::status_name(uint16_t(trailer->status)) + ")");
        }
        fill_frame(*leader, frame);
        ++stats.frames;
        return {};
    }

    // The frame leader, checked against the configured stream: an image of the configured ROI and
    // pixel format that fits the payload size.
    Result<u3v::Leader> read_leader() {
        // The device needs the exposure plus readout before the leader can come.
        const int frame_timeout_ms = int(std::min(std::ceil(exposure_us * 1e-3) + options.stream_margin_ms, 2.0e9));
        stream_buf.resize(std::max<size_t>(max_leader, transfer_size));
        auto got = transport->bulk_in(u3v::kStreamIn, std::span<uint8_t>(stream_buf.data(), max_leader), frame_timeout_ms);
        if (!got) return stream_error(got.error().code, "waiting for a frame leader: " + got.error().message);
        const std::span<const uint8_t> leader_bytes(stream_buf.data(), *got);
        const auto leader = u3v::decode_leader(leader_bytes);
        if (!leader) {
            const uint32_t magic = *got >= 4 ? u3v::get_u32(stream_buf.data()) : 0;
            return stream_error(ErrorCode::Protocol, "missing frame leader: got " + std::to_string(*got) +
                                                         " bytes starting " + hex(magic, 8) + " instead of U3VL " +
                                                         hex(u3v::kLeaderMagic, 8));
        }
        if (leader->payload_type != u3v::kPayloadTypeImage)
            return stream_error(ErrorCode::Unsupported, "leader payload type " + hex(leader->payload_type, 4) + " is not an image");
        if (leader->pixel_format != static_cast<uint32_t>(format) || int64_t(leader->width) != roi.width ||
            int64_t(leader->height) != roi.height)
            return stream_error(ErrorCode::Protocol,
                                "leader of block " + std::to_string(leader->block_id) + " describes a " +
                                    std::to_string(leader->width) + "x" + std::to_string(leader->height) + " " +
                                    hex(leader->pixel_format, 8) + " image; configured " + roi.to_string() + " " +
                                    to_string(format));
        const size_t bpp = u3v::bytes_per_pixel(leader->pixel_format);
        const size_t image_bytes = size_t(leader->width) * leader->height * bpp;
        if (image_bytes > payload_size)
            return stream_error(ErrorCode::Protocol, "leader image of " + std::to_string(image_bytes) +
                                                         " bytes exceeds the stream payload size " +
                                                         std::to_string(payload_size));
        return *leader;
    }

    // The payload into payload_buf, until the image is complete or the trailer arrives early (a
    // partial frame: then `trailer` is set). Returns the payload bytes received.
    Result<size_t> read_payload(const u3v::Leader& leader, size_t image_bytes, std::optional<u3v::Trailer>& trailer) {
        std::vector<uint8_t>& payload = payload_buf;
        payload.resize(image_bytes);
        size_t received = 0;
        int empty_transfers = 0;
        while (received < image_bytes) {
            auto n = transport->bulk_in(u3v::kStreamIn, std::span<uint8_t>(stream_buf.data(), transfer_size),
                                        options.stream_margin_ms);
            if (!n) return stream_error(n.error().code, "reading the payload of block " + std::to_string(leader.block_id) +
                                                            " after " + std::to_string(received) + " bytes: " +
                                                            n.error().message);
            const std::span<const uint8_t> chunk(stream_buf.data(), *n);
            if (u3v::looks_like_trailer(chunk)) {
                trailer = u3v::decode_trailer(chunk);
                if (trailer) break;
            }
            if (*n >= 4 && u3v::get_u32(chunk.data()) == u3v::kLeaderMagic && *n == u3v::kLeaderSize)
                return stream_error(ErrorCode::Protocol, "a new leader arrived inside the payload of block " +
                                                             std::to_string(leader.block_id) + " (trailer lost)");
            if (received + *n > image_bytes)
                return stream_error(ErrorCode::Protocol, "payload of block " + std::to_string(leader.block_id) +
                                                             " longer than the " + std::to_string(image_bytes) +
                                                             "-byte image the leader announced");
            if (*n == 0 && ++empty_transfers > 16)
                return stream_error(ErrorCode::Protocol, "the device sends empty transfers inside the payload of block " +
                                                             std::to_string(leader.block_id));
            std::memcpy(payload.data() + received, chunk.data(), *n);
            received += *n;
        }
        return received;
    }

    // The trailer after a complete payload.
    Result<u3v::Trailer> read_trailer(const u3v::Leader& leader) {
        auto n = transport->bulk_in(u3v::kStreamIn, std::span<uint8_t>(stream_buf.data(), max_trailer),
                                    options.stream_margin_ms);
        if (!n) return stream_error(n.error().code, "waiting for the trailer of block " +
                                                        std::to_string(leader.block_id) + ": " + n.error().message);
        const auto trailer = u3v::decode_trailer(std::span<const uint8_t>(stream_buf.data(), *n));
        if (!trailer) {
            const uint32_t magic = *n >= 4 ? u3v::get_u32(stream_buf.data()) : 0;
            return stream_error(ErrorCode::Protocol, "missing trailer after the payload of block " +
                                                         std::to_string(leader.block_id) + ": got " +
                                                         std::to_string(*n) + " bytes starting " + hex(magic, 8));
        }
        return *trailer;
    }

    // The complete image in payload_buf as a Frame, tagged with the settings it was taken with.
    void fill_frame(const u3v::Leader& leader, Frame& frame) const {
        const std::vector<uint8_t>& payload = payload_buf;
        frame.width = int(leader.width);
        frame.height = int(leader.height);
        frame.pixel_format = PixelFormat(leader.pixel_format);
        frame.block_id = leader.block_id;
        frame.timestamp_ns = leader.timestamp_ns;
        frame.offset_x = int(leader.offset_x);
        frame.offset_y = int(leader.offset_y);
        frame.exposure_us = exposure_us;
        frame.gain_db = gain_db;
        frame.filter = filter;
        const size_t pixels = size_t(frame.width) * size_t(frame.height);
        frame.pixels.resize(pixels);
        if (u3v::bytes_per_pixel(leader.pixel_format) == 1)
            for (size_t i = 0; i < pixels; ++i) frame.pixels[i] = payload[i];
        else
            for (size_t i = 0; i < pixels; ++i) frame.pixels[i] = u3v::get_u16(payload.data() + 2 * i);
    }

    std::vector<uint8_t> payload_buf;
};

Camera::Camera(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Camera::Camera(Camera&&) noexcept = default;
Camera& Camera::operator=(Camera&&) noexcept = default;
Camera::~Camera() = default;

Result<Camera> Camera::open(std::unique_ptr<Transport> transport, CameraOptions options) {
    if (!transport) return unexpected(ErrorCode::InvalidArgument, "camera: no transport given");
    if (options.max_attempts < 1) options.max_attempts = 1;
    auto impl = std::make_unique<Impl>();
    impl->transport = std::move(transport);
    impl->options = options;
    if (auto r = impl->bootstrap(); !r) return r.error();
    kLog.debug(impl->name() + ": " + impl->identity.to_string());
    return Camera(std::move(impl));
}

const CameraIdentity& Camera::identify() const { return impl_->identity; }
std::string Camera::describe() const { return impl_->name(); }

Result<void> Camera::set_exposure_us(double exposure_us) {
    if (!(exposure_us >= u3v::feature::kExposureMinUs && exposure_us <= u3v::feature::kExposureMaxUs))
        return unexpected(ErrorCode::InvalidArgument,
                          describe() + ": exposure " + std::to_string(exposure_us) + " µs outside [" +
                              std::to_string(u3v::feature::kExposureMinUs) + ", " +
                              std::to_string(u3v::feature::kExposureMaxUs) + "] µs");
    const uint32_t v = uint32_t(std::lround(exposure_us));
    BRDFKIT_TRY(impl_->write_u32(u3v::feature::kExposureTime, v));
    impl_->exposure_us = v;
    return {};
}

Result<double> Camera::exposure_us() {
    auto v = impl_->read_u32(u3v::feature::kExposureTime);
    if (!v) return v.error();
    impl_->exposure_us = *v;
    return double(*v);
}

Result<void> Camera::set_gain_db(double gain_db) {
    if (!(gain_db >= 0 && gain_db <= u3v::feature::kGainMaxCentiDb * 0.01))
        return unexpected(ErrorCode::InvalidArgument,
                          describe() + ": gain " + std::to_string(gain_db) + " dB outside [0, 24] dB");
    const uint32_t v = uint32_t(std::lround(gain_db * 100));
    BRDFKIT_TRY(impl_->write_u32(u3v::feature::kGain, v));
    impl_->gain_db = v * 0.01;
    return {};
}

Result<double> Camera::gain_db() {
    auto v = impl_->read_u32(u3v::feature::kGain);
    if (!v) return v.error();
    impl_->gain_db = *v * 0.01;
    return impl_->gain_db;
}

Result<void> Camera::set_pixel_format(PixelFormat format) {
    if (impl_->acquiring)
        return unexpected(ErrorCode::InvalidArgument, describe() + ": stop acquisition before changing the pixel format");
    BRDFKIT_TRY(impl_->write_u32(u3v::feature::kPixelFormat, static_cast<uint32_t>(format)));
    impl_->format = format;
    return {};
}

Result<PixelFormat> Camera::pixel_format() {
    auto v = impl_->read_u32(u3v::feature::kPixelFormat);
    if (!v) return v.error();
    if (*v != u3v::kPfncMono8 && *v != u3v::kPfncMono12 && *v != u3v::kPfncMono16)
        return unexpected(ErrorCode::Unsupported, describe() + ": pixel format " + hex(*v, 8) + " is not Mono8/12/16");
    impl_->format = PixelFormat(*v);
    return impl_->format;
}

Result<void> Camera::set_roi(const Roi& roi) {
    const CameraIdentity& id = impl_->identity;
    if (roi.width < int(u3v::feature::kMinRoiSize) || roi.height < int(u3v::feature::kMinRoiSize) ||
        roi.offset_x < 0 || roi.offset_y < 0 || roi.offset_x + int64_t(roi.width) > id.sensor_width ||
        roi.offset_y + int64_t(roi.height) > id.sensor_height)
        return unexpected(ErrorCode::InvalidArgument, describe() + ": ROI " + roi.to_string() + " does not fit the " +
                                                          std::to_string(id.sensor_width) + "x" +
                                                          std::to_string(id.sensor_height) +
                                                          " sensor (width and height at least 8)");
    if (impl_->acquiring)
        return unexpected(ErrorCode::InvalidArgument, describe() + ": stop acquisition before changing the ROI");
    // Offsets to 0 first so that every intermediate state lies on the sensor.
    BRDFKIT_TRY(impl_->write_u32(u3v::feature::kOffsetX, 0));
    BRDFKIT_TRY(impl_->write_u32(u3v::feature::kOffsetY, 0));
    BRDFKIT_TRY(impl_->write_u32(u3v::feature::kWidth, uint32_t(roi.width)));
    BRDFKIT_TRY(impl_->write_u32(u3v::feature::kHeight, uint32_t(roi.height)));
    BRDFKIT_TRY(impl_->write_u32(u3v::feature::kOffsetX, uint32_t(roi.offset_x)));
    BRDFKIT_TRY(impl_->write_u32(u3v::feature::kOffsetY, uint32_t(roi.offset_y)));
    impl_->roi = roi;
    return {};
}

Result<Roi> Camera::roi() {
    auto r = impl_->read_roi();
    if (!r) return r.error();
    impl_->roi = *r;
    return *r;
}

Result<void> Camera::set_filter(ColorFilter filter) {
    BRDFKIT_TRY(impl_->write_u32(u3v::feature::kFilterSelect, static_cast<uint32_t>(filter)));
    impl_->filter = filter;
    return {};
}

Result<ColorFilter> Camera::filter() {
    auto v = impl_->read_u32(u3v::feature::kFilterSelect);
    if (!v) return v.error();
    if (*v > 3) return unexpected(ErrorCode::Protocol, describe() + ": FilterSelect reads " + std::to_string(*v));
    impl_->filter = ColorFilter(*v);
    return impl_->filter;
}

Result<double> Camera::temperature_c() {
    auto v = impl_->read_u32(u3v::feature::kDeviceTemperature);
    if (!v) return v.error();
    return static_cast<int32_t>(*v) * 1e-3;
}

Result<void> Camera::start_acquisition() { return impl_->start(); }
Result<void> Camera::stop_acquisition() { return impl_->stop(); }
bool Camera::acquiring() const { return impl_->acquiring; }

Result<void> Camera::grab(Frame& frame) { return impl_->grab(frame); }

Result<std::vector<Frame>> Camera::acquire(int count, int max_partial) {
    if (count < 0) return unexpected(ErrorCode::InvalidArgument, describe() + ": negative frame count");
    const bool was_acquiring = impl_->acquiring;
    std::vector<Frame> frames;
    frames.reserve(size_t(count));
    int partial = 0;
    Result<void> outcome;
    while (int(frames.size()) < count) {
        Frame f;
        auto r = impl_->grab(f);
        if (!r) {
            if (r.error().code == ErrorCode::Transfer && r.error().message.find("partial frame") != std::string::npos &&
                partial++ < max_partial) {
                kLog.warning(r.error().message + "; retrying");
                continue;
            }
            outcome = r.error();
            break;
        }
        frames.push_back(std::move(f));
    }
    if (!was_acquiring && impl_->acquiring) {
        auto s = impl_->stop();
        if (outcome && !s) outcome = s.error();
    }
    if (!outcome) return outcome.error();
    return frames;
}

Result<std::vector<uint8_t>> Camera::read_memory(uint64_t address, size_t size) { return impl_->read_memory(address, size); }
Result<void> Camera::write_memory(uint64_t address, std::span<const uint8_t> data) {
    return impl_->write_memory(address, data);
}
Result<uint32_t> Camera::read_u32(uint64_t address) { return impl_->read_u32(address); }
Result<uint64_t> Camera::read_u64(uint64_t address) { return impl_->read_u64(address); }
Result<void> Camera::write_u32(uint64_t address, uint32_t value) { return impl_->write_u32(address, value); }

const CameraStats& Camera::stats() const { return impl_->stats; }
uint16_t Camera::last_request_id() const { return impl_->request_id; }

void Camera::close() {
    if (impl_->transport) {
        impl_->transport->close();
        impl_->transport.reset();
    }
    impl_->acquiring = false;
}

}  // namespace brdfkit
