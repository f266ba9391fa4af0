// device_fuzz.h — fuzzing the host side of the device protocols (gonio.h: SCPI over USBTMC;
// camera.h: GenCP over U3V bulk, stream leader/payload/trailer) through the Transport interface.
//
// FuzzTransport answers every bulk-IN transfer and every IN control transfer with the next
// chunk of the fuzz input; bulk-OUT and OUT control transfers succeed. Chunk format:
//   u16 LE length L, then L bytes          — delivered (cut to the host's buffer size)
//   L = 0xFFFF                             — Timeout
//   L = 0xFFFE                             — Transfer error (stall)
//   L = 0xFFFD                             — NotConnected (unplug)
// When the input runs out, every further read times out. So the real header/tag/length/EOM,
// acknowledgement and leader/trailer parsing sees arbitrary bytes, split at arbitrary transfer
// boundaries, with transport errors at arbitrary points.
//
// RecordingTransport wraps a real (simulated) transport and writes what it returned in the same
// format: fuzz/corpus_gen runs the scripts below against the simulators through it, so the seed
// corpora are the simulators' real replies, which replay exactly through FuzzTransport.
//
// The scripts are the same for recording and fuzzing (a deterministic sequence of driver calls);
// each call may fail, but a failure must be a Result naming the device, and once the driver
// reports the device gone every later call must fail with NotConnected.
#pragma once
#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/gonio.h>
#include <brdfkit/acquisition/transport.h>

#include "fuzz_util.h"

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace brdfkit::fuzz {

inline constexpr uint16_t kChunkTimeout = 0xFFFF, kChunkStall = 0xFFFE, kChunkUnplug = 0xFFFD;
inline constexpr size_t kMaxChunk = 0xFFFC;

class FuzzTransport final : public Transport {
  public:
    FuzzTransport(const uint8_t* data, size_t size, UsbDeviceInfo info)
        : data_(data), size_(size), info_(std::move(info)) {}

    Result<void> bulk_out(uint8_t endpoint, std::span<const uint8_t>, int) override {
        if (closed_ || gone_) return gone(endpoint);
        return {};
    }
    Result<size_t> bulk_in(uint8_t endpoint, std::span<uint8_t> buffer, int) override { return next(endpoint, buffer); }
    Result<size_t> control(const ControlSetup& setup, std::span<uint8_t> data, int) override {
        if (setup.request_type & 0x80) return next(0, data);
        if (closed_ || gone_) return gone(0);
        return data.size();
    }
    Result<void> clear_halt(uint8_t endpoint) override {
        if (closed_ || gone_) return gone(endpoint);
        return {};
    }
    size_t max_packet_size(uint8_t) const override { return 512; }
    void close() override { closed_ = true; }
    const UsbDeviceInfo& info() const override { return info_; }
    std::string describe() const override { return "fuzz " + info_.serial; }

  private:
    Error gone(uint8_t endpoint) const {
        return Error{ErrorCode::NotConnected, describe() + ": device unplugged (endpoint " + std::to_string(endpoint) + ")"};
    }
    Result<size_t> next(uint8_t endpoint, std::span<uint8_t> buffer) {
        if (closed_ || gone_) return gone(endpoint);
        if (size_ - pos_ < 2) return unexpected(ErrorCode::Timeout, describe() + ": no data (input exhausted)");
        const uint16_t len = uint16_t(data_[pos_] | data_[pos_ + 1] << 8);
        pos_ += 2;
        if (len == kChunkTimeout) return unexpected(ErrorCode::Timeout, describe() + ": timeout");
        if (len == kChunkStall) return unexpected(ErrorCode::Transfer, describe() + ": stall");
        if (len == kChunkUnplug) {
            gone_ = true;
            return gone(endpoint);
        }
        const size_t n = std::min({size_t(len), size_ - pos_, buffer.size()});
        if (n > 0) std::memcpy(buffer.data(), data_ + pos_, n);
        pos_ += std::min(size_t(len), size_ - pos_);  // the rest of a chunk longer than the buffer is lost
        return n;
    }

    const uint8_t* data_;
    size_t size_;
    size_t pos_ = 0;
    UsbDeviceInfo info_;
    bool closed_ = false, gone_ = false;
};

class RecordingTransport final : public Transport {
  public:
    RecordingTransport(std::unique_ptr<Transport> inner, std::string* out) : inner_(std::move(inner)), out_(out) {}

    Result<void> bulk_out(uint8_t endpoint, std::span<const uint8_t> data, int timeout_ms) override {
        return inner_->bulk_out(endpoint, data, timeout_ms);
    }
    Result<size_t> bulk_in(uint8_t endpoint, std::span<uint8_t> buffer, int timeout_ms) override {
        return record(inner_->bulk_in(endpoint, buffer, timeout_ms), buffer);
    }
    Result<size_t> control(const ControlSetup& setup, std::span<uint8_t> data, int timeout_ms) override {
        auto r = inner_->control(setup, data, timeout_ms);
        if (setup.request_type & 0x80) return record(std::move(r), data);
        return r;
    }
    Result<void> clear_halt(uint8_t endpoint) override { return inner_->clear_halt(endpoint); }
    size_t max_packet_size(uint8_t endpoint) const override { return inner_->max_packet_size(endpoint); }
    void close() override { inner_->close(); }
    const UsbDeviceInfo& info() const override { return inner_->info(); }
    std::string describe() const override { return inner_->describe(); }

  private:
    Result<size_t> record(Result<size_t> r, std::span<uint8_t> buffer) {
        auto put16 = [&](uint16_t v) {
            out_->push_back(char(v & 0xff));
            out_->push_back(char(v >> 8));
        };
        if (!r) {
            put16(r.error().code == ErrorCode::Timeout     ? kChunkTimeout
                  : r.error().code == ErrorCode::NotConnected ? kChunkUnplug
                                                              : kChunkStall);
        } else {
            BRDFKIT_CHECK_MSG(*r <= kMaxChunk, "recorded transfer of " << *r << " bytes is too long for a chunk");
            put16(uint16_t(*r));
            out_->append(reinterpret_cast<const char*>(buffer.data()), *r);
        }
        return r;
    }
    std::unique_ptr<Transport> inner_;
    std::string* out_;
};

// A failed call: a Result naming the device; after an unplug every call fails NotConnected.
inline void check_device_error(const Error& e, const std::string& device, bool dead) {
    BRDFKIT_CHECK_MSG(e.message.find(device) != std::string::npos,
                      "device error does not name '" << device << "': " << e.to_string());
    if (dead) BRDFKIT_CHECK_MSG(e.code == ErrorCode::NotConnected, "dead device answered " << e.to_string());
}

// The gonio script: open, identify, error queue, home, a move, shutter, sample changer, a raw
// query. `sleep_ms` is how waits between abort polls pass (virtual time on the simulator,
// nothing when fuzzing).
// Returns the number of calls that failed (0 against a healthy simulator).
inline int run_gonio_script(std::unique_ptr<Transport> transport, std::function<void(int)> sleep_ms) {
    const std::string device = transport->describe();
    GonioOptions options;
    options.sleep_ms = std::move(sleep_ms);
    auto g = Gonio::open(std::move(transport), options);
    if (!g) {
        check_device_error(g.error(), device, false);
        return 1;
    }
    bool was_dead = false;
    int failed = 0;
    auto guarded = [&](const auto& r) {
        failed += !r;
        // Once the driver knows the device is gone, nothing may succeed any more.
        if (!r) check_device_error(r.error(), device, was_dead);
        else BRDFKIT_CHECK_MSG(!was_dead, "a gonio that reported an unplug answered a call");
        was_dead = !g->connected();
    };
    guarded(g->identify());
    guarded(g->errors());
    guarded(g->home());
    guarded(g->homed());
    guarded(g->busy());
    if (auto p = g->position()) {
        for (GonioAxis a : kGonioAxes) BRDFKIT_CHECK_MSG(std::isfinite((*p)[a]), "position not finite: " << p->to_string());
    } else {
        guarded(p);
    }
    GonioPose target;
    target.light = 0.7;
    target.detector = -0.5;
    guarded(g->move_to(target));
    guarded(g->set_shutter(true));
    guarded(g->shutter_open());
    guarded(g->select_slot(SampleSlot::WhiteReference));
    guarded(g->slot());
    guarded(g->query("*IDN?"));
    guarded(g->wait_complete(1000));
    return failed;
}

// The camera script: open (bootstrap), settings, a small ROI, two frames, a raw register read.
// Returns the number of calls that failed (0 against a healthy simulator).
inline int run_camera_script(std::unique_ptr<Transport> transport) {
    const std::string device = transport->describe();
    CameraOptions options;
    options.max_transfer_size = 4096;  // keeps every recorded transfer inside one chunk
    auto cam = Camera::open(std::move(transport), options);
    if (!cam) {
        check_device_error(cam.error(), device, false);
        return 1;
    }
    int failed = 0;
    auto step = [&](const auto& r) {
        failed += !r;
        if (!r) check_device_error(r.error(), device, false);
        return bool(r);
    };
    step(cam->set_exposure_us(1000));
    step(cam->exposure_us());
    step(cam->set_gain_db(6));
    step(cam->set_pixel_format(PixelFormat::Mono12));
    step(cam->set_roi(Roi{16, 8, 0, 0}));
    if (auto roi = cam->roi()) BRDFKIT_CHECK(roi->width >= 0 && roi->height >= 0);
    step(cam->set_filter(ColorFilter::Green));
    step(cam->temperature_c());
    Frame frame;
    for (int i = 0; i < 2; ++i) {
        auto r = cam->grab(frame);
        if (r) {
            BRDFKIT_CHECK_MSG(frame.pixels.size() == size_t(frame.width) * size_t(frame.height),
                              "frame " << frame.width << "x" << frame.height << " with " << frame.pixels.size()
                                       << " pixels");
        } else {
            step(r);
        }
    }
    step(cam->stop_acquisition());
    step(cam->read_memory(0, 64));
    const CameraStats& s = cam->stats();
    BRDFKIT_CHECK(s.frames >= 0 && s.lost_frames >= 0 && s.partial_frames >= 0);
    return failed;
}

inline UsbDeviceInfo fuzz_device_info(uint16_t pid, const char* serial) {
    UsbDeviceInfo info;
    info.vendor_id = 0x1209;
    info.product_id = pid;
    info.serial = serial;
    return info;
}

}  // namespace brdfkit::fuzz
