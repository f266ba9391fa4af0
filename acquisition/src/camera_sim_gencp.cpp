// camera_sim_gencp.cpp — the simulated camera's control channel (camera_sim.h): GenCP commands
// over bulk with their acknowledgements (PENDING_ACK for slow ones, resends, the reply faults),
// READMEM/WRITEMEM on the ABRM/SBRM bootstrap image, the manifest table and the GenICam XML
// (read-only), the SIRM and the feature registers of docs/camera.md.
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/core/log.h>

#include "camera_sim_internal.h"
#include "u3v_protocol.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace brdfkit {

namespace u3v = internal::u3v;
using internal::camera_sim::kGenicamXmlAddress;
using internal::camera_sim::kManifestAddress;
using internal::camera_sim::kManifestSize;
using internal::camera_sim::kSbrmAddress;
using internal::camera_sim::kSirmAddress;

namespace {

const Logger kLog("acquisition.camera_sim");

constexpr uint32_t kSiAlignment = 512;           // SIRM sizes must be multiples of this
constexpr uint32_t kSiAlignmentLog2 = 9;

}  // namespace

// --- control channel ------------------------------------------------------------------------------

void CameraSimulator::handle_command(std::span<const uint8_t> data) {
    const double now = clock_->now_s();
    if (data.size() < u3v::kHeaderSize) {
        kLog.debug(str("dropped a ", data.size(), "-byte command (shorter than the U3VC header)"));
        return;
    }
    const u3v::Header h = u3v::decode_header(data.data());
    if (h.magic != u3v::kControlMagic) {
        kLog.debug("dropped a command with wrong magic");
        return;  // not addressed to a GenCP device: no answer possible
    }
    const bool wants_ack = (h.flags & u3v::kFlagRequestAck) != 0;
    const bool resend = (h.flags & u3v::kFlagCommandResend) != 0;
    if (resend && have_last_ && h.id == last_id_) {
        // The host did not get our acknowledgement: send it again without re-executing, unless
        // it is still on its way.
        if (replies_.empty() && wants_ack) queue_ack(last_reply_, h.id, now, config_.command_time_s);
        return;
    }
    replies_.clear();  // a new command: the host has given up on anything still queued
    if (control_faults_.fire(SimFault::Silent)) {
        kLog.debug("fault: swallowed a command");
        return;
    }
    double busy_s = 0;
    std::vector<uint8_t> reply = execute_command(data, busy_s);
    last_id_ = h.id;
    have_last_ = true;
    last_reply_ = reply;
    if (wants_ack) queue_ack(std::move(reply), h.id, now, config_.command_time_s + busy_s);
}

std::vector<uint8_t> CameraSimulator::execute_command(std::span<const uint8_t> data, double& busy_s) {
    const u3v::Header h = u3v::decode_header(data.data());
    const uint16_t ack_code = uint16_t(h.command | 1);
    const size_t payload_size = data.size() - u3v::kHeaderSize;
    const uint8_t* payload = data.data() + u3v::kHeaderSize;
    uint16_t status = u3v::kStatusSuccess;
    std::vector<uint8_t> ack_payload;
    if (h.size != payload_size || data.size() > config_.max_command_transfer) {
        status = u3v::kStatusInvalidHeader;
    } else if (h.command == u3v::kReadMemCmd) {
        if (payload_size != 12) {
            status = u3v::kStatusInvalidHeader;
        } else {
            const uint64_t address = u3v::get_u64(payload);
            const uint16_t size = u3v::get_u16(payload + 10);
            if (size == 0 || size + u3v::kHeaderSize > config_.max_ack_transfer)
                status = u3v::kStatusInvalidParameter;
            else
                status = read_memory(address, size, ack_payload);
            if (status != u3v::kStatusSuccess) ack_payload.clear();
        }
    } else if (h.command == u3v::kWriteMemCmd) {
        if (payload_size <= 8) {
            status = u3v::kStatusInvalidHeader;
        } else {
            const uint64_t address = u3v::get_u64(payload);
            const std::span<const uint8_t> bytes(payload + 8, payload_size - 8);
            status = write_memory(address, bytes, busy_s);
            const auto written = u3v::encode_reserved_u16(uint16_t(status == u3v::kStatusSuccess ? bytes.size() : 0));
            ack_payload.assign(written.begin(), written.end());
        }
    } else {
        status = u3v::kStatusNotImplemented;
    }
    return u3v::encode_ack(status, ack_code, h.id, ack_payload);
}

void CameraSimulator::queue_ack(std::vector<uint8_t> reply, uint16_t id, double now, double delay_s) {
    // Reply faults, one opportunity per acknowledgement sent.
    if (control_faults_.fire(SimFault::MissingHeader)) reply.erase(reply.begin(), reply.begin() + u3v::kHeaderSize);
    if (control_faults_.fire(SimFault::ShortRead))
        reply.resize(reply.size() > u3v::kHeaderSize ? u3v::kHeaderSize + (reply.size() - u3v::kHeaderSize) / 2
                                                     : reply.size() / 2);
    if (reply.size() >= u3v::kHeaderSize && control_faults_.fire(SimFault::WrongTag))
        u3v::put_u16(reply.data() + 10, uint16_t(u3v::get_u16(reply.data() + 10) + 1));
    if (reply.size() >= u3v::kHeaderSize && control_faults_.fire(SimFault::GarbledReply)) {
        reply[6] ^= 0x5A;  // command
        reply[8] ^= 0x33;  // payload size
    }
    if (control_faults_.fire(SimFault::SlowPendingAck)) {
        // Two PENDING_ACKs 90 ms apart, each promising 100 ms; the ack comes 180 ms late,
        // beyond MaxDeviceResponseTime: a host that does not extend its wait gives up.
        const auto p = u3v::encode_reserved_u16(100);
        replies_.push_back({now + config_.command_time_s, u3v::encode_ack(0, u3v::kPendingAck, id, p)});
        replies_.push_back({now + config_.command_time_s + 0.09, u3v::encode_ack(0, u3v::kPendingAck, id, p)});
        delay_s += 0.18;
    } else if (delay_s > config_.max_device_response_ms * 1e-3) {
        const int ms = int(std::ceil(delay_s * 1e3)) + 10;
        const auto p = u3v::encode_reserved_u16(uint16_t(std::min(ms, 65535)));
        replies_.push_back({now + config_.command_time_s, u3v::encode_ack(0, u3v::kPendingAck, id, p)});
    }
    replies_.push_back({now + delay_s, std::move(reply)});
}

uint16_t CameraSimulator::read_memory(uint64_t address, size_t size, std::vector<uint8_t>& out) {
    const uint64_t end = address + size;
    if (end < address) return u3v::kStatusInvalidAddress;
    auto in = [&](uint64_t lo, uint64_t hi) { return address >= lo && end <= hi; };
    if (in(0, u3v::abrm::kSize) || in(kSbrmAddress, kSbrmAddress + u3v::sbrm::kSize) ||
        in(kManifestAddress, kManifestAddress + kManifestSize)) {
        // The ABRM timestamp (ns of the device clock) is live; everything else is the image.
        u3v::put_u64(bootstrap_.data() + u3v::abrm::kTimestamp, uint64_t(std::llround(clock_->now_s() * 1e9)));
        out.assign(bootstrap_.begin() + std::ptrdiff_t(address), bootstrap_.begin() + std::ptrdiff_t(end));
        return u3v::kStatusSuccess;
    }
    const std::span<const uint8_t> xml = internal::embedded::camera_sim_genicam_xml();
    if (in(kGenicamXmlAddress, kGenicamXmlAddress + xml.size())) {
        // Any byte range of the file, in as many READMEMs as the host needs (each bounded by
        // the SBRM max ack transfer).
        const auto from = xml.begin() + std::ptrdiff_t(address - kGenicamXmlAddress);
        out.assign(from, from + std::ptrdiff_t(size));
        return u3v::kStatusSuccess;
    }
    if (in(kSirmAddress, kSirmAddress + u3v::sirm::kSize) || in(u3v::feature::kBase, u3v::feature::kEnd)) {
        if (address % 4 != 0 || size % 4 != 0) return u3v::kStatusBadAlignment;
        out.resize(size);
        for (size_t i = 0; i < size; i += 4) {
            const auto word = read_word(address + i);
            if (!word) return u3v::kStatusInvalidAddress;
            u3v::put_u32(out.data() + i, *word);
        }
        return u3v::kStatusSuccess;
    }
    return u3v::kStatusInvalidAddress;
}

std::optional<uint32_t> CameraSimulator::read_word(uint64_t address) {
    namespace f = u3v::feature;
    if (address >= kSirmAddress && address < kSirmAddress + u3v::sirm::kSize) {
        switch (address - kSirmAddress) {
            case u3v::sirm::kInfo: return kSiAlignmentLog2 << 24;
            case u3v::sirm::kControl: return si_control_;
            case u3v::sirm::kRequiredPayloadSize: return uint32_t(si_required_payload_);
            case u3v::sirm::kRequiredPayloadSize + 4: return uint32_t(si_required_payload_ >> 32);
            case u3v::sirm::kRequiredLeaderSize: return uint32_t(u3v::kLeaderSize);
            case u3v::sirm::kRequiredTrailerSize: return uint32_t(u3v::kTrailerSize);
            case u3v::sirm::kMaxLeaderSize: return si_max_leader_;
            case u3v::sirm::kPayloadTransferSize: return si_transfer_size_;
            case u3v::sirm::kPayloadTransferCount: return si_transfer_count_;
            case u3v::sirm::kPayloadFinalTransfer1Size: return si_final1_;
            case u3v::sirm::kPayloadFinalTransfer2Size: return si_final2_;
            case u3v::sirm::kMaxTrailerSize: return si_max_trailer_;
            default: return std::nullopt;
        }
    }
    switch (address) {
        case f::kAcquisitionStart:
        case f::kAcquisitionStop: return 0u;  // write-only commands read as 0
        case f::kAcquisitionStatus: return acquiring_ ? 1u : 0u;
        case f::kExposureTime: return exposure_us_;
        case f::kGain: return gain_centi_db_;
        case f::kPixelFormat: return pixel_format_;
        case f::kWidth: return width_;
        case f::kHeight: return height_;
        case f::kOffsetX: return offset_x_;
        case f::kOffsetY: return offset_y_;
        case f::kSensorWidth: return uint32_t(config_.sensor.width);
        case f::kSensorHeight: return uint32_t(config_.sensor.height);
        case f::kDeviceTemperature:
            update_temperature();
            return uint32_t(int32_t(std::lround(temperature_c_ * 1000)));
        case f::kFilterSelect: return filter_;
        default: return std::nullopt;
    }
}

uint16_t CameraSimulator::write_memory(uint64_t address, std::span<const uint8_t> data, double& busy_s) {
    const uint64_t end = address + data.size();
    if (end < address) return u3v::kStatusInvalidAddress;
    auto in = [&](uint64_t lo, uint64_t hi) { return address >= lo && end <= hi; };
    if (in(0, u3v::abrm::kSize) || in(kSbrmAddress, kSbrmAddress + u3v::sbrm::kSize) ||
        in(kManifestAddress, kManifestAddress + kManifestSize) ||
        in(kGenicamXmlAddress, kGenicamXmlAddress + internal::embedded::camera_sim_genicam_xml().size()))
        return u3v::kStatusWriteProtect;
    const bool sirm = in(kSirmAddress, kSirmAddress + u3v::sirm::kSize);
    if (!sirm && !in(u3v::feature::kBase, u3v::feature::kEnd)) return u3v::kStatusInvalidAddress;
    if (address % 4 != 0 || data.size() % 4 != 0) return u3v::kStatusBadAlignment;
    for (size_t i = 0; i < data.size(); i += 4) {
        const uint32_t value = u3v::get_u32(data.data() + i);
        const uint16_t s = sirm ? write_sirm(address + i - kSirmAddress, value) : write_feature(address + i, value, busy_s);
        if (s != u3v::kStatusSuccess) return s;
    }
    return u3v::kStatusSuccess;
}

uint16_t CameraSimulator::write_sirm(uint64_t offset, uint32_t value) {
    namespace s = u3v::sirm;
    if (offset == s::kControl) {
        const bool enable = (value & s::kControlStreamEnable) != 0;
        if (enable && !(si_control_ & s::kControlStreamEnable)) {
            const uint64_t capacity = uint64_t(si_transfer_size_) * si_transfer_count_ + si_final1_ + si_final2_;
            if (si_max_leader_ < u3v::kLeaderSize || si_max_trailer_ < u3v::kTrailerSize || si_transfer_size_ == 0 ||
                capacity < si_required_payload_)
                return u3v::kStatusSiRegistersInconsistent;
        }
        if (!enable) frame_.reset();
        si_control_ = value & s::kControlStreamEnable;
        return u3v::kStatusSuccess;
    }
    uint32_t* target = nullptr;
    bool aligned = true;
    switch (offset) {
        case s::kMaxLeaderSize: target = &si_max_leader_; break;
        case s::kMaxTrailerSize: target = &si_max_trailer_; break;
        case s::kPayloadTransferSize: target = &si_transfer_size_; break;
        case s::kPayloadFinalTransfer1Size: target = &si_final1_; break;
        case s::kPayloadFinalTransfer2Size: target = &si_final2_; break;
        case s::kPayloadTransferCount:
            target = &si_transfer_count_;
            aligned = false;
            break;
        case s::kInfo:
        case s::kRequiredPayloadSize:
        case s::kRequiredPayloadSize + 4:
        case s::kRequiredLeaderSize:
        case s::kRequiredTrailerSize: return u3v::kStatusWriteProtect;
        default: return u3v::kStatusInvalidAddress;
    }
    if (si_control_ & s::kControlStreamEnable) return u3v::kStatusAccessDenied;
    if (aligned && value % kSiAlignment != 0) return u3v::kStatusSiPayloadSizeNotAligned;
    *target = value;
    return u3v::kStatusSuccess;
}

uint16_t CameraSimulator::write_feature(uint64_t address, uint32_t value, double& busy_s) {
    namespace f = u3v::feature;
    const SensorModel& sm = config_.sensor;
    switch (address) {
        case f::kAcquisitionStart:
            if (value != 0 && !acquiring_) {
                update_temperature();
                acquiring_ = true;
                next_frame_start_s_ = clock_->now_s();
            }
            return u3v::kStatusSuccess;
        case f::kAcquisitionStop:
            if (value != 0 && acquiring_) {
                update_temperature();
                acquiring_ = false;
                frame_.reset();
            }
            return u3v::kStatusSuccess;
        case f::kExposureTime:
            if (value < f::kExposureMinUs || value > f::kExposureMaxUs) return u3v::kStatusInvalidParameter;
            exposure_us_ = value;
            return u3v::kStatusSuccess;
        case f::kGain:
            if (value > f::kGainMaxCentiDb) return u3v::kStatusInvalidParameter;
            gain_centi_db_ = value;
            return u3v::kStatusSuccess;
        case f::kPixelFormat:
            if (acquiring_) return u3v::kStatusAccessDenied;
            if (value != u3v::kPfncMono8 && value != u3v::kPfncMono12 && value != u3v::kPfncMono16)
                return u3v::kStatusInvalidParameter;
            pixel_format_ = value;
            update_stream_requirements();
            return u3v::kStatusSuccess;
        case f::kWidth:
        case f::kHeight:
        case f::kOffsetX:
        case f::kOffsetY: {
            if (acquiring_) return u3v::kStatusAccessDenied;
            uint32_t w = width_, h = height_, x = offset_x_, y = offset_y_;
            (address == f::kWidth ? w : address == f::kHeight ? h : address == f::kOffsetX ? x : y) = value;
            if (w < f::kMinRoiSize || h < f::kMinRoiSize || uint64_t(x) + w > uint64_t(sm.width) ||
                uint64_t(y) + h > uint64_t(sm.height))
                return u3v::kStatusInvalidParameter;
            width_ = w, height_ = h, offset_x_ = x, offset_y_ = y;
            update_stream_requirements();
            return u3v::kStatusSuccess;
        }
        case f::kFilterSelect: {
            if (value > 3) return u3v::kStatusInvalidParameter;
            const int d = std::abs(int(value) - int(filter_));
            const int slots = std::min(d, 4 - d);
            busy_s += slots * config_.filter_slot_time_s;
            filter_ = value;
            filter_busy_until_s_ = std::max(filter_busy_until_s_, clock_->now_s() + busy_s);
            return u3v::kStatusSuccess;
        }
        case f::kAcquisitionStatus:
        case f::kSensorWidth:
        case f::kSensorHeight:
        case f::kDeviceTemperature: return u3v::kStatusWriteProtect;
        default: return u3v::kStatusInvalidAddress;
    }
}

}  // namespace brdfkit
