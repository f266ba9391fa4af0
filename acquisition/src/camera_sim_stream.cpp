// camera_sim_stream.cpp — the simulated camera's stream interface (camera_sim.h): frames
// produced when the host reads, split into leader, payload transfers on the host's SIRM schedule
// and trailer, with the stream faults injected per frame.
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/core/log.h>

#include "u3v_protocol.h"

#include <algorithm>
#include <cmath>

namespace brdfkit {

namespace u3v = internal::u3v;

namespace {

const Logger kLog("acquisition.camera_sim");

}  // namespace

// --- stream ---------------------------------------------------------------------------------------

void CameraSimulator::schedule_frame() {
    update_temperature();
    const double now = clock_->now_s();
    const double exposure_s = exposure_us_ * 1e-6;
    const double start = std::max({now, next_frame_start_s_, filter_busy_until_s_});
    const double ready = start + exposure_s + height_ * config_.sensor.line_time_us * 1e-6;
    next_frame_start_s_ = ready;
    const uint64_t id = block_id_++;

    const bool missing_leader = stream_faults_.fire(SimFault::MissingHeader);
    const bool short_read = stream_faults_.fire(SimFault::ShortRead);
    const bool garbled = stream_faults_.fire(SimFault::GarbledReply);
    const bool partial = stream_faults_.fire(SimFault::PartialFrame);
    const bool saturate = stream_faults_.fire(SimFault::FrameSaturation);
    if (stream_faults_.fire(SimFault::DarkDrift)) dark_drift_dn_ += 2;
    const bool stall = stream_faults_.fire(SimFault::StallIn);
    const bool unplug = stream_faults_.fire(SimFault::Unplug);

    // The sensor temperature during this exposure (it changes slowly against a frame time).
    std::vector<uint16_t> codes;
    const SensorExposure window{exposure_us_ * 1.0, gain_centi_db_ * 0.01, int(filter_), int(width_), int(height_),
                                int(offset_x_), int(offset_y_)};
    render(codes, window, exposure_s, temperature_c_, id, saturate);
    const size_t bpp = u3v::bytes_per_pixel(pixel_format_);
    std::vector<uint8_t> payload(codes.size() * bpp);
    for (size_t i = 0; i < codes.size(); ++i) {
        if (pixel_format_ == u3v::kPfncMono8)
            payload[i] = uint8_t(codes[i] >> (config_.sensor.adc_bits - 8));
        else if (pixel_format_ == u3v::kPfncMono16)
            u3v::put_u16(payload.data() + 2 * i, uint16_t(codes[i] << (16 - config_.sensor.adc_bits)));
        else
            u3v::put_u16(payload.data() + 2 * i, codes[i]);
    }
    const size_t full = payload.size();
    size_t valid = full;
    if (partial) valid = std::max<size_t>(u3v::kMaxPacketSize, full / 2 / u3v::kMaxPacketSize * u3v::kMaxPacketSize);
    valid = std::min(valid, full);

    PendingFrame pf;
    pf.ready_s = ready;
    if (!missing_leader) {
        u3v::Leader l;
        l.block_id = id;
        l.timestamp_ns = uint64_t(std::llround(start * 1e9));
        l.pixel_format = pixel_format_;
        l.width = width_;
        l.height = height_;
        l.offset_x = offset_x_;
        l.offset_y = offset_y_;
        pf.segments.push_back(u3v::encode_leader(l));
    }
    // Payload in the host's transfer schedule: count × transfer size, final1, final2.
    size_t at = 0;
    auto take = [&](size_t n) {
        n = std::min(n, valid - at);
        if (n == 0) return;
        pf.segments.emplace_back(payload.begin() + std::ptrdiff_t(at), payload.begin() + std::ptrdiff_t(at + n));
        at += n;
    };
    for (uint32_t i = 0; i < si_transfer_count_ && at < valid; ++i) take(si_transfer_size_);
    take(si_final1_);
    take(si_final2_);
    if (short_read) {
        const size_t first = missing_leader ? 0 : 1;
        if (pf.segments.size() > first) {
            auto& seg = pf.segments[first];
            seg.resize(seg.size() - std::max<size_t>(1, seg.size() / 4));
        }
    }
    u3v::Trailer t;
    t.block_id = id;
    t.status = valid < full ? u3v::kStatusDataDiscarded : u3v::kStatusSuccess;
    t.valid_payload_size = valid + (garbled ? 4096 : 0);
    t.size_y = uint32_t(valid / std::max<size_t>(1, size_t(width_) * bpp));
    pf.segments.push_back(u3v::encode_trailer(t));
    if (stall) pf.stall_after = int(pf.segments.size() / 2);
    if (unplug) pf.unplug_after = std::min<int>(2, int(pf.segments.size()) - 1);
    frame_ = std::move(pf);
}

UsbTransferStatus CameraSimulator::serve_stream(size_t max_length, double deadline_s, std::vector<uint8_t>& data) {
    if (halted_[2]) return UsbTransferStatus::Stall;
    if (!(si_control_ & u3v::sirm::kControlStreamEnable) || !acquiring_) return UsbTransferStatus::NotReady;
    if (!frame_) schedule_frame();
    if (frame_->ready_s > deadline_s) return UsbTransferStatus::NotReady;
    clock_->advance_to(frame_->ready_s);
    if (frame_->unplug_after == 0) {
        frame_.reset();
        connected_ = false;
        kLog.debug("fault: unplugged mid-frame");
        return UsbTransferStatus::NoDevice;
    }
    if (frame_->stall_after == 0) {
        frame_.reset();
        halted_[2] = true;
        return UsbTransferStatus::Stall;
    }
    std::vector<uint8_t>& seg = frame_->segments.front();
    if (seg.size() > max_length) {
        // The host's buffer ends inside this transfer: it gets what fits, the rest follows.
        data.assign(seg.begin(), seg.begin() + std::ptrdiff_t(max_length));
        seg.erase(seg.begin(), seg.begin() + std::ptrdiff_t(max_length));
    } else {
        data = std::move(seg);
        frame_->segments.pop_front();
    }
    if (frame_->unplug_after > 0) --frame_->unplug_after;
    if (frame_->stall_after > 0) --frame_->stall_after;
    if (frame_->segments.empty()) frame_.reset();
    return UsbTransferStatus::Ok;
}

}  // namespace brdfkit
