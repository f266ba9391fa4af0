// transport_libusb_test.cpp — the libusb transport (transport_libusb.cpp) against a test-only
// echo device served by umockdev (umockdev_bench.h): enumeration, open by VID:PID and serial,
// bulk round trips, control transfers, and the faults — timeout, stall + clear halt, unplug,
// replug — as the real libusb code sees them. Runs under umockdev-wrapper (see
// tests/CMakeLists.txt); skipped, not passed, without it.
#include "echo_device.h"
#include "umockdev_bench.h"

#include <brdfkit/acquisition/transport.h>
#include <brdfkit/core/log.h>

#include <gtest/gtest.h>
#include <libusb.h>

#include <chrono>
#include <cstdio>
#include <mutex>
#include <numeric>

namespace brdfkit::test {
namespace {

constexpr uint16_t kEchoVid = 0x1209, kEchoPid = 0x0001;

std::vector<uint8_t> bytes(std::string_view s) { return std::vector<uint8_t>(s.begin(), s.end()); }

class UmockdevEcho : public ::testing::Test {
  protected:
    void SetUp() override {
        if (const std::string why = umockdev_unavailable_reason(); !why.empty()) GTEST_SKIP() << why;
        bench_ = std::make_unique<UmockdevBench>();
        echo_ = std::make_shared<EchoDevice>();
        id_ = bench_->add_device(echo_, 3);
    }
    void TearDown() override { bench_.reset(); }

    std::unique_ptr<Transport> open(std::string serial = {}) {
        UsbDeviceSelector sel;
        sel.vendor_id = kEchoVid;
        sel.product_id = kEchoPid;
        sel.serial = std::move(serial);
        auto t = open_usb_transport(sel);
        EXPECT_TRUE(t.has_value()) << (t ? "" : t.error().to_string());
        return t ? std::move(*t) : nullptr;
    }

    // Round trip of `message` through the echo device.
    void expect_echo(Transport& t, const std::vector<uint8_t>& message) {
        ASSERT_TRUE(t.bulk_out(0x01, message, 1000)) << t.describe();
        std::vector<uint8_t> buffer(message.size() + 512);
        auto n = t.bulk_in(0x81, buffer, 1000);
        ASSERT_TRUE(n.has_value()) << n.error().to_string();
        buffer.resize(*n);
        EXPECT_EQ(buffer, message);
    }

    std::unique_ptr<UmockdevBench> bench_;
    std::shared_ptr<EchoDevice> echo_;
    int id_ = -1;
};

TEST_F(UmockdevEcho, EnumeratesByVidPidWithStrings) {
    auto found = enumerate_usb_devices(kEchoVid, kEchoPid);
    ASSERT_TRUE(found.has_value()) << found.error().to_string();
    ASSERT_EQ(found->size(), 1u);
    const UsbDeviceInfo& info = found->front();
    EXPECT_EQ(info.vendor_id, kEchoVid);
    EXPECT_EQ(info.product_id, kEchoPid);
    EXPECT_EQ(info.serial, "ECHO-0001");
    EXPECT_EQ(info.manufacturer, "brdfkit tests");
    EXPECT_EQ(info.product, "Echo device");
    EXPECT_EQ(info.bus, 1);
    EXPECT_EQ(info.address, 2);
    std::printf("enumerated: %s\n", info.to_string().c_str());

    // Other ids find nothing (the root hub 1d6b:0002 is on the bus too).
    auto none = enumerate_usb_devices(0x1209, 0xB0A1);
    ASSERT_TRUE(none.has_value());
    EXPECT_TRUE(none->empty());
    auto hub = enumerate_usb_devices(0x1d6b, 0x0002);
    ASSERT_TRUE(hub.has_value());
    EXPECT_EQ(hub->size(), 1u);
}

TEST_F(UmockdevEcho, OpensClaimsClearsHaltsAndRoundTrips) {
    auto t = open();
    ASSERT_TRUE(t);
    EXPECT_EQ(t->describe(), "usb 1-3 1209:0001 serial ECHO-0001");
    EXPECT_EQ(t->info().serial, "ECHO-0001");
    const UmockdevBench::Stats s = bench_->stats(id_);
    EXPECT_EQ(s.claims, 1);
    EXPECT_EQ(s.clear_halts, 2) << "both bulk endpoints are reset at open, the interrupt one is not";
    EXPECT_EQ(echo_->clear_halts(), 2);
    EXPECT_EQ(t->max_packet_size(0x81), 512u);
    EXPECT_EQ(t->max_packet_size(0x83), 16u);

    expect_echo(*t, bytes("*IDN?\n"));
    // 100 kB in one transfer (one URB: the bench grants NO_PACKET_SIZE_LIM).
    std::vector<uint8_t> big(100000);
    std::iota(big.begin(), big.end(), uint8_t{0});
    expect_echo(*t, big);
    // The bridge let the device run its clock to a generous deadline for the IN transfer.
    EXPECT_GE(echo_->last_deadline_s(), kVirtualWaitS);
}

TEST_F(UmockdevEcho, ControlTransfersBothDirections) {
    auto t = open();
    ASSERT_TRUE(t);
    std::vector<uint8_t> in(16);
    auto n = t->control({0xC0, 0x01, 0x2A, 0}, in, 1000);
    ASSERT_TRUE(n.has_value()) << n.error().to_string();
    ASSERT_EQ(*n, 9u);
    EXPECT_EQ(std::string(in.begin(), in.begin() + 8), "echo-ctl");
    EXPECT_EQ(in[8], 0x2A);

    std::vector<uint8_t> out = bytes("stored");
    auto w = t->control({0x40, 0x02, 0, 0}, out, 1000);
    ASSERT_TRUE(w.has_value()) << w.error().to_string();
    EXPECT_EQ(*w, out.size());
    std::vector<uint8_t> back(32);
    auto r = t->control({0xC0, 0x03, 0, 0}, back, 1000);
    ASSERT_TRUE(r.has_value());
    back.resize(*r);
    EXPECT_EQ(back, out);

    // A request the device does not know stalls the control pipe: Transfer, and the pipe works
    // again for the next request (a control stall clears itself at the next SETUP).
    auto bad = t->control({0xC0, 0x77, 0, 0}, in, 1000);
    ASSERT_FALSE(bad.has_value());
    EXPECT_EQ(bad.error().code, ErrorCode::Transfer);
    EXPECT_NE(bad.error().message.find("stalled"), std::string::npos) << bad.error().message;
    EXPECT_TRUE(t->control({0xC0, 0x01, 0, 0}, in, 1000).has_value());
}

TEST_F(UmockdevEcho, OpensBySerialAndListsWhatItFound) {
    auto second = std::make_shared<EchoDevice>("ECHO-0002");
    const int id2 = bench_->add_device(second, 4);
    auto found = enumerate_usb_devices(kEchoVid, kEchoPid);
    ASSERT_TRUE(found.has_value());
    EXPECT_EQ(found->size(), 2u);

    auto t = open("ECHO-0002");
    ASSERT_TRUE(t);
    EXPECT_EQ(t->describe(), "usb 1-4 1209:0001 serial ECHO-0002");
    expect_echo(*t, bytes("to the second one"));
    EXPECT_EQ(second->out_transfers(), 1);
    EXPECT_EQ(echo_->out_transfers(), 0);
    EXPECT_EQ(bench_->stats(id2).claims, 1);

    UsbDeviceSelector sel{kEchoVid, kEchoPid, "ECHO-9999", {0}};
    auto missing = open_usb_transport(sel);
    ASSERT_FALSE(missing.has_value());
    EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
    const std::string& m = missing.error().message;
    EXPECT_NE(m.find("ECHO-9999"), std::string::npos) << m;
    EXPECT_NE(m.find("ECHO-0001"), std::string::npos) << m;
    EXPECT_NE(m.find("ECHO-0002"), std::string::npos) << m;
    std::printf("wrong serial: %s\n", m.c_str());

    UsbDeviceSelector none{0x1209, 0xB0A1, "", {0}};
    auto absent = open_usb_transport(none);
    ASSERT_FALSE(absent.has_value());
    EXPECT_EQ(absent.error().code, ErrorCode::NotFound);
    EXPECT_NE(absent.error().message.find("1209:b0a1"), std::string::npos) << absent.error().message;

    UsbDeviceSelector bad_iface{kEchoVid, kEchoPid, "ECHO-0001", {5}};
    auto no_iface = open_usb_transport(bad_iface);
    ASSERT_FALSE(no_iface.has_value());
    EXPECT_NE(no_iface.error().message.find("interface 5"), std::string::npos) << no_iface.error().message;
}

TEST_F(UmockdevEcho, SilentDeviceTimesOutAndRecovers) {
    auto t = open();
    ASSERT_TRUE(t);
    echo_->set_silent(true);
    ASSERT_TRUE(t->bulk_out(0x01, bytes("swallowed"), 1000));
    std::vector<uint8_t> buffer(512);
    const auto start = std::chrono::steady_clock::now();
    auto r = t->bulk_in(0x81, buffer, 200);
    const double elapsed_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, ErrorCode::Timeout);
    EXPECT_NE(r.error().message.find("usb 1-3 1209:0001 serial ECHO-0001"), std::string::npos) << r.error().message;
    // libusb's own timer fired (real time) and the pending URB was discarded and reaped.
    EXPECT_GE(elapsed_ms, 190.0);
    EXPECT_LT(elapsed_ms, 3000.0);
    EXPECT_EQ(bench_->stats(id_).discarded, 1);
    std::printf("timeout of 200 ms reported after %.1f ms: %s\n", elapsed_ms, r.error().message.c_str());

    // No stale URB is left behind: the next exchange gets its own answer.
    echo_->set_silent(false);
    expect_echo(*t, bytes("after the timeout"));
    const UmockdevBench::Stats s = bench_->stats(id_);
    EXPECT_EQ(s.submitted, s.reaped);
}

TEST_F(UmockdevEcho, StallIsTransferAndClearHaltRecovers) {
    auto t = open();
    ASSERT_TRUE(t);
    const int halts_at_open = echo_->clear_halts();
    echo_->halt(0x81);
    ASSERT_TRUE(t->bulk_out(0x01, bytes("queued before the stall"), 1000));
    std::vector<uint8_t> buffer(512);
    auto r = t->bulk_in(0x81, buffer, 1000);
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, ErrorCode::Transfer);
    EXPECT_NE(r.error().message.find("stalled"), std::string::npos) << r.error().message;
    // Still halted until cleared.
    EXPECT_EQ(t->bulk_in(0x81, buffer, 1000).error().code, ErrorCode::Transfer);
    ASSERT_TRUE(t->clear_halt(0x81));
    EXPECT_EQ(echo_->clear_halts(), halts_at_open + 1);
    auto n = t->bulk_in(0x81, buffer, 1000);
    ASSERT_TRUE(n.has_value()) << n.error().to_string();
    EXPECT_EQ(std::string(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(*n)), "queued before the stall");

    echo_->halt(0x01);
    auto w = t->bulk_out(0x01, bytes("x"), 1000);
    ASSERT_FALSE(w.has_value());
    EXPECT_EQ(w.error().code, ErrorCode::Transfer);
    ASSERT_TRUE(t->clear_halt(0x01));
    expect_echo(*t, bytes("after the OUT stall"));
}

TEST_F(UmockdevEcho, UnplugIsNotConnectedAndReplugReopens) {
    auto t = open();
    ASSERT_TRUE(t);
    expect_echo(*t, bytes("before"));
    echo_->set_connected(false);
    bench_->unplug(id_);
    auto r = t->bulk_out(0x01, bytes("into the void"), 1000);
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, ErrorCode::NotConnected);
    std::printf("unplug: %s\n", r.error().message.c_str());
    // The handle is dead for good: no call reaches libusb again.
    const int submitted = bench_->stats(id_).submitted;
    std::vector<uint8_t> buffer(64);
    EXPECT_EQ(t->bulk_in(0x81, buffer, 100).error().code, ErrorCode::NotConnected);
    EXPECT_EQ(t->clear_halt(0x81).error().code, ErrorCode::NotConnected);
    EXPECT_EQ(bench_->stats(id_).submitted, submitted);
    auto gone = enumerate_usb_devices(kEchoVid, kEchoPid);
    ASSERT_TRUE(gone.has_value());
    EXPECT_TRUE(gone->empty());
    t.reset();

    echo_->set_connected(true);
    bench_->replug(id_);
    auto back = enumerate_usb_devices(kEchoVid, kEchoPid);
    ASSERT_TRUE(back.has_value());
    ASSERT_EQ(back->size(), 1u);
    EXPECT_EQ(back->front().address, 3) << "a replugged device gets the next address";
    auto t2 = open("ECHO-0001");
    ASSERT_TRUE(t2);
    EXPECT_EQ(t2->describe(), "usb 1-3 1209:0001 serial ECHO-0001");
    expect_echo(*t2, bytes("after the replug"));
}

TEST_F(UmockdevEcho, UnplugMidTransferIsNotConnected) {
    auto t = open();
    ASSERT_TRUE(t);
    ASSERT_TRUE(t->bulk_out(0x01, bytes("pending"), 1000));
    // The device vanishes while the host waits for its answer: the URB ends with -ENODEV.
    echo_->set_connected(false);
    std::vector<uint8_t> buffer(64);
    auto r = t->bulk_in(0x81, buffer, 1000);
    ASSERT_FALSE(r.has_value());
    EXPECT_EQ(r.error().code, ErrorCode::NotConnected);
    EXPECT_FALSE(bench_->plugged(id_));
    EXPECT_EQ(t->bulk_out(0x01, bytes("x"), 100).error().code, ErrorCode::NotConnected);
}

TEST_F(UmockdevEcho, WarnsWhenATransferExceedsTheUsbfsLimit) {
    bench_->set_usbfs_memory_mb(1);
    std::mutex m;
    std::vector<std::string> warnings;
    set_log_sink([&](LogLevel level, std::string_view, std::string_view message) {
        std::lock_guard<std::mutex> lock(m);
        if (level >= LogLevel::Warning) warnings.emplace_back(message);
    });
    auto t = open();
    ASSERT_TRUE(t);
    ASSERT_TRUE(t->bulk_out(0x01, bytes("small"), 1000));
    std::vector<uint8_t> frame(2 * 1024 * 1024);  // a 2 MB frame buffer over a 1 MB limit
    auto n = t->bulk_in(0x81, frame, 1000);
    set_log_sink(nullptr);
    ASSERT_TRUE(n.has_value()) << n.error().to_string();  // the emulated kernel has no limit
    EXPECT_EQ(*n, 5u);
    ASSERT_EQ(warnings.size(), 1u);
    EXPECT_NE(warnings[0].find("usbfs_memory_mb"), std::string::npos) << warnings[0];
    EXPECT_NE(warnings[0].find("2097152 bytes"), std::string::npos) << warnings[0];
    std::printf("usbfs warning: %s\n", warnings[0].c_str());
}

// libusb's own hotplug machinery sees the bench's uevents: LEFT on unplug, ARRIVED on replug.
TEST_F(UmockdevEcho, HotplugEventsReachLibusb) {
    libusb_context* ctx = nullptr;
    ASSERT_EQ(libusb_init(&ctx), LIBUSB_SUCCESS);
    if (!libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
        libusb_exit(ctx);
        GTEST_SKIP() << "this libusb has no hotplug support";
    }
    struct Events {
        int arrived = 0, left = 0;
    } events;
    auto callback = [](libusb_context*, libusb_device*, libusb_hotplug_event event, void* user) -> int {
        auto* e = static_cast<Events*>(user);
        if (event == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED) ++e->arrived;
        if (event == LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT) ++e->left;
        return 0;
    };
    libusb_hotplug_callback_handle handle = 0;
    ASSERT_EQ(libusb_hotplug_register_callback(
                  ctx, static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
                  LIBUSB_HOTPLUG_NO_FLAGS, kEchoVid, kEchoPid, LIBUSB_HOTPLUG_MATCH_ANY, callback, &events, &handle),
              LIBUSB_SUCCESS);
    auto pump_until = [&](auto done) {
        for (int i = 0; i < 100 && !done(); ++i) {
            timeval tv{0, 20000};
            libusb_handle_events_timeout_completed(ctx, &tv, nullptr);
        }
    };
    bench_->unplug(id_);
    pump_until([&] { return events.left > 0; });
    bench_->replug(id_);
    pump_until([&] { return events.arrived > 0; });
    libusb_hotplug_deregister_callback(ctx, handle);
    libusb_exit(ctx);
    EXPECT_EQ(events.left, 1);
    EXPECT_EQ(events.arrived, 1);
}

}  // namespace
}  // namespace brdfkit::test
