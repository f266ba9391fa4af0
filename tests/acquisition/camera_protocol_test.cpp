// Byte-level tests of the camera driver (camera.h) against the camera simulator (camera_sim.h)
// over the in-process transport: U3VC headers, request ids, READMEM/WRITEMEM acknowledgements,
// PENDING_ACK, stream framing, and what happens when the device misbehaves.
#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/acquisition/transport_sim.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <functional>
#include <random>

namespace brdfkit {
namespace {

constexpr uint8_t kOut = 0x01, kAckIn = 0x81, kStreamIn = 0x83;
const std::string kDevice = "sim 1209:b0a2 serial CAM-0001";

uint16_t u16(const std::vector<uint8_t>& b, size_t at) { return uint16_t(b[at] | (b[at + 1] << 8)); }
uint32_t u32(const std::vector<uint8_t>& b, size_t at) { return uint32_t(u16(b, at)) | (uint32_t(u16(b, at + 2)) << 16); }
uint64_t u64(const std::vector<uint8_t>& b, size_t at) { return uint64_t(u32(b, at)) | (uint64_t(u32(b, at + 4)) << 32); }

struct Rig {
    std::shared_ptr<VirtualClock> clock = std::make_shared<VirtualClock>();
    std::shared_ptr<CameraSimulator> sim;
};

Rig make_rig(uint64_t seed = 7, CameraSimConfig config = {}) {
    Rig rig;
    auto sim = CameraSimulator::create(rig.clock, "CAM-0001", seed, "analytic:lambert-grey", nullptr, config);
    EXPECT_TRUE(sim) << sim.error().to_string();
    rig.sim = *sim;
    return rig;
}

Camera open_camera(const std::shared_ptr<UsbDeviceModel>& model, CameraOptions options = {}) {
    auto transport = open_simulated_transport(model);
    EXPECT_TRUE(transport) << transport.error().to_string();
    auto camera = Camera::open(std::move(*transport), options);
    if (!camera) ADD_FAILURE() << camera.error().to_string();
    return std::move(*camera);
}

std::vector<SimTransfer> on(const std::vector<SimTransfer>& log, uint8_t endpoint, bool ok_only = true) {
    std::vector<SimTransfer> out;
    for (const SimTransfer& t : log)
        if (t.endpoint == endpoint && (!ok_only || t.status == UsbTransferStatus::Ok)) out.push_back(t);
    return out;
}

FaultInjector faults(SimFault fault, std::vector<int64_t> schedule, double rate = 0) {
    return FaultInjector({FaultRule{fault, rate, std::move(schedule)}}, 99);
}

// A device between the host and the simulator that rewrites what the simulator sends (wrong
// magic, corrupted bytes), for replies the simulator's fault menu does not produce.
class TamperingModel final : public UsbDeviceModel {
  public:
    using Tamper = std::function<void(uint8_t endpoint, std::vector<uint8_t>& data)>;
    TamperingModel(std::shared_ptr<CameraSimulator> inner, Tamper tamper)
        : inner_(std::move(inner)), tamper_(std::move(tamper)) {}
    const UsbDescriptors& descriptors() const override { return inner_->descriptors(); }
    UsbTransferStatus bulk_out(uint8_t ep, std::span<const uint8_t> data) override { return inner_->bulk_out(ep, data); }
    UsbTransferStatus bulk_in(uint8_t ep, size_t max, double deadline, std::vector<uint8_t>& data) override {
        const UsbTransferStatus s = inner_->bulk_in(ep, max, deadline, data);
        if (s == UsbTransferStatus::Ok && enabled) tamper_(ep, data);
        return s;
    }
    UsbTransferStatus control(uint8_t a, uint8_t b, uint16_t c, uint16_t d, size_t e, std::vector<uint8_t>& f) override {
        return inner_->control(a, b, c, d, e, f);
    }
    UsbTransferStatus clear_halt(uint8_t ep) override { return inner_->clear_halt(ep); }
    bool connected() const override { return inner_->connected(); }
    VirtualClock& clock() override { return inner_->clock(); }
    bool enabled = false;

  private:
    std::shared_ptr<CameraSimulator> inner_;
    Tamper tamper_;
};

TEST(CameraProtocol, OpenBootstrapsWithU3vcReadMemAndIncrementingRequestIds) {
    Rig rig = make_rig();
    Camera camera = open_camera(rig.sim);
    const CameraIdentity& id = camera.identify();
    EXPECT_EQ(id.manufacturer, "brdfkit");
    EXPECT_EQ(id.model, "U3V-SIM-1");
    EXPECT_EQ(id.serial, "CAM-0001");
    EXPECT_EQ(id.device_version, "1.0");
    EXPECT_EQ(id.gencp_version, 0x00010000u);
    EXPECT_EQ(id.max_device_response_ms, 50);
    EXPECT_EQ(id.max_command_transfer, 1024u);
    EXPECT_EQ(id.max_ack_transfer, 1024u);
    EXPECT_EQ(id.sbrm_address, 0x1000u);
    EXPECT_EQ(id.sirm_address, 0x2000u);
    EXPECT_EQ(id.sensor_width, 640);
    EXPECT_EQ(id.sensor_height, 480);
    EXPECT_EQ(camera.describe(), kDevice);

    const auto log = rig.sim->transfer_log();
    const auto out = on(log, kOut);
    const auto in = on(log, kAckIn);
    ASSERT_GE(out.size(), 10u);
    ASSERT_EQ(out.size(), in.size());
    // The first command, byte by byte: READMEM of the GenCP version at address 0.
    const std::vector<uint8_t> first_cmd = {0x55, 0x33, 0x56, 0x43,  // "U3VC" little-endian
                                            0x00, 0x40,              // flags: REQUEST_ACK
                                            0x00, 0x08,              // READMEM_CMD 0x0800
                                            0x0c, 0x00,              // payload 12 bytes
                                            0x01, 0x00,              // request id 1
                                            0, 0, 0, 0, 0, 0, 0, 0,  // address 0
                                            0x00, 0x00,              // reserved
                                            0x04, 0x00};             // 4 bytes
    EXPECT_EQ(out[0].head, first_cmd);
    const std::vector<uint8_t> first_ack = {0x55, 0x33, 0x56, 0x43, 0x00, 0x00,  // status success
                                            0x01, 0x08, 0x04, 0x00, 0x01, 0x00,  // READMEM_ACK, 4 bytes, id 1
                                            0x00, 0x00, 0x01, 0x00};             // GenCP 1.0
    EXPECT_EQ(in[0].head, first_ack);
    // Request ids count up by one per command, and every ack carries its command's id.
    for (size_t i = 0; i < out.size(); ++i) {
        EXPECT_EQ(u16(out[i].head, 10), uint16_t(i + 1)) << "command " << i;
        EXPECT_EQ(u16(in[i].head, 10), uint16_t(i + 1)) << "ack " << i;
        EXPECT_EQ(u16(in[i].head, 6), uint16_t(u16(out[i].head, 6) + 1)) << "ack code of command " << i;
    }
    EXPECT_EQ(camera.last_request_id(), uint16_t(out.size()));
    // The 64-byte strings were read in one READMEM each (the bootstrap chunk limit).
    EXPECT_EQ(u16(out[1].head, 22), 64);
    EXPECT_EQ(u64(out[1].head, 12), 0x4u);
}

TEST(CameraProtocol, WriteMemAckReportsBytesWritten) {
    Rig rig = make_rig();
    Camera camera = open_camera(rig.sim);
    rig.sim->clear_transfer_log();
    ASSERT_TRUE(camera.set_exposure_us(2500));
    const auto log = rig.sim->transfer_log();
    const auto out = on(log, kOut);
    const auto in = on(log, kAckIn);
    ASSERT_EQ(out.size(), 1u);
    ASSERT_EQ(in.size(), 1u);
    EXPECT_EQ(out[0].length, 24u);
    EXPECT_EQ(u32(out[0].head, 0), 0x43563355u);
    EXPECT_EQ(u16(out[0].head, 4), 0x4000);      // REQUEST_ACK
    EXPECT_EQ(u16(out[0].head, 6), 0x0802);      // WRITEMEM_CMD
    EXPECT_EQ(u16(out[0].head, 8), 12);          // address + 4 data bytes
    EXPECT_EQ(u64(out[0].head, 12), 0x10010u);   // ExposureTime
    EXPECT_EQ(u32(out[0].head, 20), 2500u);
    const std::vector<uint8_t> ack = {0x55, 0x33, 0x56, 0x43, 0, 0, 0x03, 0x08, 0x04, 0x00, 0, 0, 0, 0, 0x04, 0x00};
    std::vector<uint8_t> expected = ack;
    expected[10] = uint8_t(camera.last_request_id());
    expected[11] = uint8_t(camera.last_request_id() >> 8);
    EXPECT_EQ(in[0].head, expected);
    auto back = camera.exposure_us();
    ASSERT_TRUE(back);
    EXPECT_EQ(*back, 2500);
    auto gain = camera.set_gain_db(6.02);
    ASSERT_TRUE(gain);
    EXPECT_NEAR(*camera.gain_db(), 6.02, 1e-9);
}

TEST(CameraProtocol, PendingAckExtendsTheDeadlineForTheFilterWheel) {
    Rig rig = make_rig();
    Camera camera = open_camera(rig.sim);
    rig.sim->clear_transfer_log();
    const double t0 = rig.clock->now_s();
    ASSERT_TRUE(camera.set_filter(ColorFilter::Green));  // two slots from clear: 300 ms > 50 ms
    const double elapsed = rig.clock->now_s() - t0;
    EXPECT_GE(elapsed, 0.30);
    EXPECT_LT(elapsed, 0.35);
    EXPECT_EQ(camera.stats().pending_acks, 1);
    EXPECT_EQ(camera.stats().control_retries, 0);  // waited, did not resend
    const auto in = on(rig.sim->transfer_log(), kAckIn);
    ASSERT_EQ(in.size(), 2u);
    EXPECT_EQ(u16(in[0].head, 6), 0x0805);  // PENDING_ACK
    EXPECT_EQ(u16(in[0].head, 8), 4);
    EXPECT_EQ(u16(in[0].head, 10), camera.last_request_id());
    EXPECT_GE(u16(in[0].head, 14), 300);    // promised ms
    EXPECT_EQ(u16(in[1].head, 6), 0x0803);  // then the WRITEMEM_ACK, same id
    EXPECT_EQ(u16(in[1].head, 10), camera.last_request_id());
    EXPECT_EQ(*camera.filter(), ColorFilter::Green);

    // The slow-pending-ack fault: two PENDING_ACKs, the ack 180 ms late (beyond the 50 ms the
    // device claims); the driver follows the extensions instead of giving up.
    rig.sim->set_faults(faults(SimFault::SlowPendingAck, {0}));
    const double t1 = rig.clock->now_s();
    ASSERT_TRUE(camera.set_exposure_us(1000));
    EXPECT_GE(rig.clock->now_s() - t1, 0.18);
    EXPECT_EQ(camera.stats().pending_acks, 3);
    EXPECT_EQ(camera.stats().control_retries, 0);
}

TEST(CameraProtocol, DeviceStatusErrorsAreNamed) {
    Rig rig = make_rig();
    Camera camera = open_camera(rig.sim);
    auto w = camera.write_u32(0x10010, 3);  // exposure below 10 µs, past the driver's own check
    ASSERT_FALSE(w);
    EXPECT_EQ(w.error().code, ErrorCode::Unsupported);
    EXPECT_NE(w.error().message.find(kDevice), std::string::npos) << w.error().message;
    EXPECT_NE(w.error().message.find("ExposureTime"), std::string::npos) << w.error().message;
    EXPECT_NE(w.error().message.find("invalid parameter"), std::string::npos) << w.error().message;
    auto ro = camera.write_u32(0x10030, 1);
    ASSERT_FALSE(ro);
    EXPECT_NE(ro.error().message.find("write protected"), std::string::npos) << ro.error().message;
    auto hole = camera.read_u32(0x9000);
    ASSERT_FALSE(hole);
    EXPECT_NE(hole.error().message.find("invalid address (0x8003)"), std::string::npos) << hole.error().message;
    auto unaligned = camera.read_memory(0x10012, 4);
    ASSERT_FALSE(unaligned);
    EXPECT_NE(unaligned.error().message.find("bad alignment"), std::string::npos);
    // Refused by the driver before anything is sent.
    EXPECT_EQ(camera.set_exposure_us(5).error().code, ErrorCode::InvalidArgument);
    EXPECT_EQ(camera.set_gain_db(30).error().code, ErrorCode::InvalidArgument);
    EXPECT_EQ(camera.set_roi({700, 10, 0, 0}).error().code, ErrorCode::InvalidArgument);
    // Locked while acquiring: the device says so.
    ASSERT_TRUE(camera.set_roi({16, 16, 0, 0}));
    ASSERT_TRUE(camera.start_acquisition());
    auto locked = camera.write_u32(0x10020, 32);
    ASSERT_FALSE(locked);
    EXPECT_NE(locked.error().message.find("access denied"), std::string::npos) << locked.error().message;
    ASSERT_TRUE(camera.stop_acquisition());
}

TEST(CameraProtocol, SimulatorParsesCommandsStrictly) {
    Rig rig = make_rig();
    auto t = open_simulated_transport(rig.sim);
    ASSERT_TRUE(t);
    Transport& tr = **t;
    std::vector<uint8_t> ack(1024);
    auto send = [&](std::vector<uint8_t> cmd) {
        ASSERT_TRUE(tr.bulk_out(kOut, cmd, 100));
    };
    auto header = [](uint32_t magic, uint16_t flags, uint16_t cmd, uint16_t size, uint16_t id) {
        std::vector<uint8_t> b(12);
        for (int i = 0; i < 4; ++i) b[size_t(i)] = uint8_t(magic >> (8 * i));
        b[4] = uint8_t(flags), b[5] = uint8_t(flags >> 8), b[6] = uint8_t(cmd), b[7] = uint8_t(cmd >> 8);
        b[8] = uint8_t(size), b[9] = uint8_t(size >> 8), b[10] = uint8_t(id), b[11] = uint8_t(id >> 8);
        return b;
    };
    auto readmem = [&](uint16_t id, uint64_t address, uint16_t size, uint16_t size_field = 12) {
        auto b = header(0x43563355, 0x4000, 0x0800, size_field, id);
        for (int i = 0; i < 8; ++i) b.push_back(uint8_t(address >> (8 * i)));
        b.push_back(0), b.push_back(0), b.push_back(uint8_t(size)), b.push_back(uint8_t(size >> 8));
        return b;
    };
    auto status_of = [&](uint16_t id) -> int {
        auto n = tr.bulk_in(kAckIn, ack, 100);
        if (!n) return -1;
        EXPECT_GE(*n, 12u);
        EXPECT_EQ(ack[10] | (ack[11] << 8), id);
        return ack[4] | (ack[5] << 8);
    };
    // Wrong magic: not a GenCP command, no answer at all.
    auto bad = readmem(1, 0, 4);
    bad[3] = 0x44;
    send(bad);
    auto none = tr.bulk_in(kAckIn, ack, 100);
    ASSERT_FALSE(none);
    EXPECT_EQ(none.error().code, ErrorCode::Timeout);
    // Size field disagreeing with the transfer: INVALID_HEADER.
    send(readmem(2, 0, 4, 13));
    EXPECT_EQ(status_of(2), 0x800E);
    // Unknown command: NOT_IMPLEMENTED, acknowledged as command | 1.
    send(header(0x43563355, 0x4000, 0x0900, 0, 3));
    EXPECT_EQ(status_of(3), 0x8001);
    EXPECT_EQ(ack[6] | (ack[7] << 8), 0x0901);
    // Zero-byte read, oversized read, unaligned feature read, unmapped address.
    send(readmem(4, 0, 0));
    EXPECT_EQ(status_of(4), 0x8002);
    send(readmem(5, 0, 1020));
    EXPECT_EQ(status_of(5), 0x8002);
    send(readmem(6, 0x10011, 4));
    EXPECT_EQ(status_of(6), 0x8005);
    send(readmem(7, 0x3000, 4));
    EXPECT_EQ(status_of(7), 0x8003);
    // A good one still works, and a command without REQUEST_ACK gets no answer.
    send(readmem(8, 0x1CC, 4));
    EXPECT_EQ(status_of(8), 0);
    EXPECT_EQ(u32(ack, 12), 50u);
    auto quiet = readmem(9, 0x1CC, 4);
    quiet[5] = 0;
    send(quiet);
    EXPECT_EQ(status_of(9), -1);
    // Enabling the stream before the SIRM transfer sizes are set: registers inconsistent.
    auto enable = header(0x43563355, 0x4000, 0x0802, 12, 10);
    for (int i = 0; i < 8; ++i) enable.push_back(uint8_t(uint64_t(0x2004) >> (8 * i)));
    enable.insert(enable.end(), {1, 0, 0, 0});
    send(enable);
    EXPECT_EQ(status_of(10), 0xA004);
}

// Frames from a 60x50 Mono12 ROI (6000 payload bytes) with 2048-byte transfers: the SIRM
// schedule is 2 × 2048, final1 1536, final2 512 (carrying 368 bytes).
TEST(CameraProtocol, StreamFramingLeaderPayloadTrailerWithBlockIds) {
    Rig rig = make_rig();
    CameraOptions options;
    options.max_transfer_size = 2048;
    Camera camera = open_camera(rig.sim, options);
    ASSERT_TRUE(camera.set_roi({60, 50, 100, 40}));
    ASSERT_TRUE(camera.set_exposure_us(1000));
    ASSERT_TRUE(camera.start_acquisition());
    EXPECT_EQ(*camera.read_u32(0x2000 + 0x1C), 2048u);
    EXPECT_EQ(*camera.read_u32(0x2000 + 0x20), 2u);
    EXPECT_EQ(*camera.read_u32(0x2000 + 0x24), 1536u);
    EXPECT_EQ(*camera.read_u32(0x2000 + 0x28), 512u);
    EXPECT_EQ(*camera.read_u64(0x2000 + 0x08), 6000u);
    rig.sim->clear_transfer_log();
    std::vector<Frame> frames(3);
    for (Frame& f : frames) ASSERT_TRUE(camera.grab(f));
    for (size_t i = 0; i < frames.size(); ++i) {
        EXPECT_EQ(frames[i].width, 60);
        EXPECT_EQ(frames[i].height, 50);
        EXPECT_EQ(frames[i].offset_x, 100);
        EXPECT_EQ(frames[i].offset_y, 40);
        EXPECT_EQ(frames[i].pixel_format, PixelFormat::Mono12);
        EXPECT_EQ(frames[i].block_id, i);
        EXPECT_EQ(frames[i].pixels.size(), 3000u);
        EXPECT_EQ(frames[i].exposure_us, 1000);
        if (i > 0) {
            // exposure 1 ms + readout 50 lines × 10 µs
            EXPECT_NEAR(double(frames[i].timestamp_ns - frames[i - 1].timestamp_ns), 1.5e6, 2);
        }
    }
    const auto stream = on(rig.sim->transfer_log(), kStreamIn);
    ASSERT_EQ(stream.size(), 18u);
    const size_t lengths[] = {52, 2048, 2048, 1536, 368, 32};
    for (size_t f = 0; f < 3; ++f) {
        for (size_t k = 0; k < 6; ++k) EXPECT_EQ(stream[6 * f + k].length, lengths[k]) << "frame " << f << " transfer " << k;
        const auto& leader = stream[6 * f].head;
        EXPECT_EQ(u32(leader, 0), 0x4C563355u);  // "U3VL"
        EXPECT_EQ(u16(leader, 6), 52);
        EXPECT_EQ(u64(leader, 8), f);            // block id
        EXPECT_EQ(u16(leader, 18), 1);           // image
        EXPECT_EQ(u32(leader, 28), 0x01100005u); // Mono12
        EXPECT_EQ(u32(leader, 32), 60u);
        EXPECT_EQ(u32(leader, 36), 50u);
        EXPECT_EQ(u32(leader, 40), 100u);
        EXPECT_EQ(u32(leader, 44), 40u);
        const auto& trailer = stream[6 * f + 5].head;
        EXPECT_EQ(u32(trailer, 0), 0x54563355u);  // "U3VT"
        EXPECT_EQ(u64(trailer, 8), f);
        EXPECT_EQ(u32(trailer, 16), 0u);
        EXPECT_EQ(u64(trailer, 20), 6000u);
        EXPECT_EQ(u32(trailer, 28), 50u);
    }
    // The payload bytes are the frame's pixels, little-endian.
    const auto& first_payload = stream[1].head;
    for (size_t i = 0; i < 32; ++i) EXPECT_EQ(u16(first_payload, 2 * i), frames[0].pixels[i]);
    EXPECT_EQ(camera.stats().frames, 3);
    EXPECT_EQ(camera.stats().lost_frames, 0);
}

TEST(CameraProtocol, PixelFormatsScaleTheSame12BitValue) {
    std::vector<std::vector<uint16_t>> pixels;
    for (PixelFormat format : {PixelFormat::Mono12, PixelFormat::Mono16, PixelFormat::Mono8}) {
        Rig rig = make_rig(21);
        rig.sim->set_flat_field(2e5);
        Camera camera = open_camera(rig.sim);
        ASSERT_TRUE(camera.set_roi({32, 16, 0, 0}));
        ASSERT_TRUE(camera.set_pixel_format(format));
        EXPECT_EQ(*camera.pixel_format(), format);
        EXPECT_EQ(*camera.read_u64(0x2008), 32u * 16u * (format == PixelFormat::Mono8 ? 1 : 2));
        auto frames = camera.acquire(1);
        ASSERT_TRUE(frames) << frames.error().to_string();
        EXPECT_EQ((*frames)[0].pixel_format, format);
        pixels.push_back((*frames)[0].pixels);
    }
    for (size_t i = 0; i < pixels[0].size(); ++i) {
        EXPECT_EQ(pixels[1][i], uint16_t(pixels[0][i] << 4));
        EXPECT_EQ(pixels[2][i], uint16_t(pixels[0][i] >> 4));
    }
}

// One fault of each kind on the control channel: the driver recovers by resending (or
// clearing the halt), and the value is right.
TEST(CameraProtocol, RecoversFromSingleControlFaults) {
    for (SimFault fault : {SimFault::WrongTag, SimFault::GarbledReply, SimFault::ShortRead, SimFault::MissingHeader,
                           SimFault::Silent, SimFault::StallIn, SimFault::StallOut}) {
        SCOPED_TRACE(to_string(fault));
        Rig rig = make_rig();
        Camera camera = open_camera(rig.sim);
        ASSERT_TRUE(camera.set_exposure_us(1234));
        rig.sim->set_faults(faults(fault, {0}));
        const double t0 = rig.clock->now_s();
        auto e = camera.exposure_us();
        ASSERT_TRUE(e) << e.error().to_string();
        EXPECT_EQ(*e, 1234);
        EXPECT_EQ(rig.sim->control_faults_fired(fault), 1);
        EXPECT_EQ(camera.stats().control_retries, 1);
        EXPECT_LE(rig.clock->now_s() - t0, 0.2);  // one 50 ms wait at most
        // The retry reused the request id with COMMAND_RESEND set.
        const auto out = on(rig.sim->transfer_log(), kOut, false);
        ASSERT_GE(out.size(), 2u);
        const auto& resent = out.back();
        EXPECT_EQ(u16(resent.head, 4), 0xC000);
        EXPECT_EQ(u16(resent.head, 10), camera.last_request_id());
    }
}

// Persistent faults: a clear error naming the device and the problem, in bounded (virtual) time.
TEST(CameraProtocol, PersistentlyMalformedRepliesGiveClearErrors) {
    struct Case {
        SimFault fault;
        ErrorCode code;
        const char* says;
    };
    const Case cases[] = {
        {SimFault::WrongTag, ErrorCode::Protocol, "request id"},
        {SimFault::GarbledReply, ErrorCode::Protocol, "garbled"},
        {SimFault::ShortRead, ErrorCode::Protocol, "short or garbled"},
        {SimFault::MissingHeader, ErrorCode::Protocol, "shorter than the 12-byte U3VC header"},
        {SimFault::Silent, ErrorCode::Timeout, "no acknowledgement within 50 ms"},
        {SimFault::StallIn, ErrorCode::Transfer, "stalled"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(to_string(c.fault));
        Rig rig = make_rig();
        Camera camera = open_camera(rig.sim);
        rig.sim->set_faults(faults(c.fault, {}, 1.0));
        const double t0 = rig.clock->now_s();
        auto e = camera.temperature_c();
        ASSERT_FALSE(e);
        EXPECT_EQ(e.error().code, c.code) << e.error().message;
        EXPECT_NE(e.error().message.find(kDevice), std::string::npos) << e.error().message;
        EXPECT_NE(e.error().message.find("DeviceTemperature"), std::string::npos) << e.error().message;
        EXPECT_NE(e.error().message.find(c.says), std::string::npos) << e.error().message;
        EXPECT_NE(e.error().message.find("after 5 attempts"), std::string::npos) << e.error().message;
        EXPECT_EQ(camera.stats().control_retries, 4);
        EXPECT_LE(rig.clock->now_s() - t0, 5 * 0.05 * 17 + 0.1);
        // Once the device behaves again, so does the driver.
        rig.sim->set_faults({});
        EXPECT_TRUE(camera.temperature_c());
    }
}

TEST(CameraProtocol, WrongMagicIsRejectedNamingTheDevice) {
    Rig rig = make_rig();
    auto tamper = std::make_shared<TamperingModel>(rig.sim, [](uint8_t ep, std::vector<uint8_t>& d) {
        if (ep == kAckIn && d.size() >= 4) d[3] = 0x58;  // "U3VX"
    });
    Camera camera = open_camera(tamper);
    tamper->enabled = true;
    auto e = camera.exposure_us();
    ASSERT_FALSE(e);
    EXPECT_EQ(e.error().code, ErrorCode::Protocol);
    EXPECT_NE(e.error().message.find(kDevice), std::string::npos);
    EXPECT_NE(e.error().message.find("wrong magic 0x58563355"), std::string::npos) << e.error().message;
    // And at open: a device that never speaks U3VC is not a camera.
    Rig rig2 = make_rig();
    auto bad = std::make_shared<TamperingModel>(rig2.sim, [](uint8_t ep, std::vector<uint8_t>& d) {
        if (ep == kAckIn && d.size() >= 4) d[0] ^= 0xFF;
    });
    bad->enabled = true;
    auto tr = open_simulated_transport(bad);
    ASSERT_TRUE(tr);
    auto cam = Camera::open(std::move(*tr));
    ASSERT_FALSE(cam);
    EXPECT_NE(cam.error().message.find("wrong magic"), std::string::npos) << cam.error().message;
}

TEST(CameraProtocol, MalformedStreamsGiveClearErrorsAndResynchronise) {
    struct Case {
        SimFault fault;
        ErrorCode code;
        const char* says;
    };
    const Case cases[] = {
        {SimFault::MissingHeader, ErrorCode::Protocol, "missing frame leader"},
        {SimFault::ShortRead, ErrorCode::Protocol, "payload size disagrees with the trailer"},
        {SimFault::GarbledReply, ErrorCode::Protocol, "payload size disagrees with the trailer"},
        {SimFault::PartialFrame, ErrorCode::Transfer, "partial frame"},
        {SimFault::StallIn, ErrorCode::Transfer, "stalled"},
    };
    for (const Case& c : cases) {
        SCOPED_TRACE(to_string(c.fault));
        Rig rig = make_rig();
        Camera camera = open_camera(rig.sim);
        ASSERT_TRUE(camera.set_roi({64, 32, 0, 0}));
        ASSERT_TRUE(camera.set_exposure_us(500));
        rig.sim->set_stream_faults(faults(c.fault, {1}));
        Frame f;
        ASSERT_TRUE(camera.grab(f));
        auto bad = camera.grab(f);
        ASSERT_FALSE(bad);
        EXPECT_EQ(bad.error().code, c.code) << bad.error().message;
        EXPECT_NE(bad.error().message.find(kDevice), std::string::npos) << bad.error().message;
        EXPECT_NE(bad.error().message.find(c.says), std::string::npos) << bad.error().message;
        // The next frames arrive whole.
        for (int i = 0; i < 2; ++i) {
            auto good = camera.grab(f);
            ASSERT_TRUE(good) << good.error().to_string();
            EXPECT_EQ(f.pixels.size(), 64u * 32u);
        }
        if (c.fault == SimFault::PartialFrame) {
            EXPECT_EQ(camera.stats().partial_frames, 1);
        }
    }
}

TEST(CameraProtocol, PayloadSizeDisagreeingWithTheTrailerIsAnError) {
    Rig rig = make_rig();
    auto tamper = std::make_shared<TamperingModel>(rig.sim, [](uint8_t ep, std::vector<uint8_t>& d) {
        if (ep == kStreamIn && d.size() == 32 && d[3] == 0x54) d[20] ^= 0x02;  // trailer: valid size ± 2
    });
    Camera camera = open_camera(tamper);
    ASSERT_TRUE(camera.set_roi({16, 16, 0, 0}));
    tamper->enabled = true;
    Frame f;
    auto r = camera.grab(f);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Protocol);
    EXPECT_NE(r.error().message.find("received 512 bytes, trailer says 514"), std::string::npos) << r.error().message;
    EXPECT_EQ(camera.stats().stream_errors, 1);
}

TEST(CameraProtocol, AcquireSkipsPartialFrames) {
    Rig rig = make_rig();
    Camera camera = open_camera(rig.sim);
    ASSERT_TRUE(camera.set_roi({32, 32, 0, 0}));
    rig.sim->set_stream_faults(faults(SimFault::PartialFrame, {1, 3}));
    auto frames = camera.acquire(4);
    ASSERT_TRUE(frames) << frames.error().to_string();
    ASSERT_EQ(frames->size(), 4u);
    EXPECT_EQ(camera.stats().partial_frames, 2);
    EXPECT_EQ((*frames)[0].block_id, 0u);
    EXPECT_EQ((*frames)[1].block_id, 2u);
    EXPECT_EQ((*frames)[3].block_id, 5u);
    EXPECT_FALSE(camera.acquiring());
    EXPECT_FALSE(rig.sim->acquiring());
    // Too many partial frames: the error says so.
    rig.sim->set_stream_faults(faults(SimFault::PartialFrame, {}, 1.0));
    auto none = camera.acquire(2, 1);
    ASSERT_FALSE(none);
    EXPECT_NE(none.error().message.find("partial frame"), std::string::npos);
}

TEST(CameraProtocol, UnplugIsNotConnectedAndReplugNeedsTheStreamHaltCleared) {
    Rig rig = make_rig();
    {
        Camera camera = open_camera(rig.sim);
        ASSERT_TRUE(camera.set_exposure_us(777));
        rig.sim->unplug();
        auto e = camera.exposure_us();
        ASSERT_FALSE(e);
        EXPECT_EQ(e.error().code, ErrorCode::NotConnected);
        EXPECT_NE(e.error().message.find(kDevice), std::string::npos);
        Frame f;
        EXPECT_EQ(camera.grab(f).error().code, ErrorCode::NotConnected);
        EXPECT_EQ(open_simulated_transport(rig.sim).error().code, ErrorCode::NotFound);
    }
    rig.sim->replug();
    {
        // A power-cycled camera halts its stream endpoint until the host clears it.
        auto t = open_simulated_transport(rig.sim);
        ASSERT_TRUE(t);
        std::vector<uint8_t> buf(512);
        auto r = (*t)->bulk_in(kStreamIn, buf, 10);
        ASSERT_FALSE(r);
        EXPECT_EQ(r.error().code, ErrorCode::Transfer);
    }
    Camera camera = open_camera(rig.sim);  // clears the halt at open
    EXPECT_EQ(*camera.exposure_us(), 10000);  // power-on default: settings must be re-applied
    ASSERT_TRUE(camera.set_roi({16, 16, 0, 0}));
    Frame f;
    ASSERT_TRUE(camera.grab(f));
    EXPECT_EQ(f.block_id, 0u);

    // Unplug in the middle of a frame.
    rig.sim->set_stream_faults(faults(SimFault::Unplug, {0}));
    auto mid = camera.grab(f);
    ASSERT_FALSE(mid);
    EXPECT_EQ(mid.error().code, ErrorCode::NotConnected);
    EXPECT_FALSE(rig.sim->connected());
    // And during a command.
    rig.sim->replug();
    Camera again = open_camera(rig.sim);
    rig.sim->set_faults(faults(SimFault::Unplug, {0}));
    EXPECT_EQ(again.temperature_c().error().code, ErrorCode::NotConnected);
}

// Random corruption of every byte stream the host receives: each call ends with a value or an
// error, never a crash or a hang (ASan/UBSan builds check the "never crash" part too).
TEST(CameraProtocol, SurvivesRandomlyCorruptedReplies) {
    Rig rig = make_rig();
    std::mt19937_64 rng(5);
    auto tamper = std::make_shared<TamperingModel>(rig.sim, [&rng](uint8_t, std::vector<uint8_t>& d) {
        if (d.empty() || rng() % 4 != 0) return;
        switch (rng() % 3) {
            case 0: d[rng() % d.size()] ^= uint8_t(1u << (rng() % 8)); break;
            case 1: d.resize(rng() % d.size()); break;
            default:
                for (size_t i = 0; i < std::min<size_t>(d.size(), 32); ++i) d[i] = uint8_t(rng());
        }
    });
    Camera camera = open_camera(tamper);
    ASSERT_TRUE(camera.set_roi({16, 16, 0, 0}));
    tamper->enabled = true;
    int ok = 0, failed = 0;
    for (int i = 0; i < 200; ++i) {
        Frame f;
        const bool good = (i % 3 == 0) ? bool(camera.grab(f)) : (i % 3 == 1) ? bool(camera.temperature_c())
                                                                             : bool(camera.set_exposure_us(100 + i));
        (good ? ok : failed)++;
        if (good && i % 3 == 0) {
            EXPECT_EQ(f.pixels.size(), 256u);
        }
    }
    EXPECT_GT(ok, 0);
    EXPECT_GT(failed, 0);
    std::printf("corrupted replies: %d calls succeeded, %d failed cleanly; %s\n", ok, failed,
                camera.stats().to_string().c_str());
}

}  // namespace
}  // namespace brdfkit
