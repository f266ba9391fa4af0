// Byte-level tests of the gonio driver (USBTMC framing, tags, padding, EOM, aborts, stalls,
// unplug) against the gonio simulator through the in-process transport.
#include <brdfkit/acquisition/gonio.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/acquisition/transport_sim.h>

#include "../../acquisition/src/usbtmc_protocol.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <optional>

namespace brdfkit {
namespace {

namespace tmc = internal::usbtmc;
using Kind = UsbTransferRecord::Kind;

const char* kDevice = "sim 1209:b0a1 serial GONIO-0001";

struct Bench {
    std::shared_ptr<VirtualClock> clock = std::make_shared<VirtualClock>();
    std::shared_ptr<GonioSimulator> sim;
    std::optional<Gonio> gonio;

    explicit Bench(GonioSimOptions so = {}, GonioOptions go = {}, uint64_t seed = 7) {
        sim = std::make_shared<GonioSimulator>(clock, "GONIO-0001", seed, so);
        open(go);
    }
    void open(GonioOptions go = {}) {
        gonio.reset();
        // Waiting between CHECK_ABORT_BULK_OUT polls costs virtual time only.
        go.sleep_ms = [c = clock](int ms) { c->advance_by(ms * 1e-3); };
        auto t = open_simulated_transport(sim);
        ASSERT_TRUE(t) << t.error().to_string();
        auto g = Gonio::open(std::move(*t), go);
        ASSERT_TRUE(g) << g.error().to_string();
        gonio.emplace(std::move(*g));
    }
    Gonio& g() { return *gonio; }
    std::vector<UsbTransferRecord> log(Kind kind) const {
        std::vector<UsbTransferRecord> out;
        for (const auto& r : sim->transfer_log())
            if (r.kind == kind) out.push_back(r);
        return out;
    }
};

std::vector<uint8_t> bytes(std::initializer_list<int> v) {
    std::vector<uint8_t> out;
    for (int b : v) out.push_back(uint8_t(b));
    return out;
}

std::vector<uint8_t> with_text(std::vector<uint8_t> head, std::string_view text, size_t pad_to) {
    head.insert(head.end(), text.begin(), text.end());
    head.resize(pad_to, 0);
    return head;
}

TEST(GonioProtocol, OpenIssuesGetCapabilities) {
    Bench b;
    const auto ctl = b.log(Kind::Control);
    ASSERT_EQ(ctl.size(), 1u);
    EXPECT_EQ(ctl[0].request_type, 0xA1);
    EXPECT_EQ(ctl[0].request, 7);  // GET_CAPABILITIES
    EXPECT_EQ(ctl[0].value, 0);
    EXPECT_EQ(ctl[0].index, 0);
    EXPECT_EQ(ctl[0].max_length, 0x18u);
    EXPECT_EQ(b.g().capabilities().bcd_usbtmc, 0x0100);
    EXPECT_TRUE(b.g().capabilities().term_char);
    EXPECT_TRUE(b.g().capabilities().usb488);
    EXPECT_TRUE(b.log(Kind::BulkOut).empty());
}

TEST(GonioProtocol, IdnExactBytes) {
    Bench b;
    b.sim->clear_transfer_log();
    auto id = b.g().identify();
    ASSERT_TRUE(id) << id.error().to_string();
    EXPECT_EQ(id->manufacturer, "brdfkit");
    EXPECT_EQ(id->model, "GONIO-SIM-4");
    EXPECT_EQ(id->serial, "GONIO-0001");
    EXPECT_EQ(id->firmware, "1.0.0");

    const auto log = b.sim->transfer_log();
    ASSERT_EQ(log.size(), 3u);
    // DEV_DEP_MSG_OUT, bTag 1, TransferSize 6 ("*IDN?\n"), EOM, padded to 8 payload bytes.
    EXPECT_EQ(log[0].kind, Kind::BulkOut);
    EXPECT_EQ(log[0].endpoint, 0x01);
    EXPECT_EQ(log[0].data, with_text(bytes({0x01, 0x01, 0xFE, 0x00, 6, 0, 0, 0, 0x01, 0, 0, 0}), "*IDN?\n", 20));
    // REQUEST_DEV_DEP_MSG_IN, bTag 2, TransferSize 1024, TermChar '\n' enabled.
    EXPECT_EQ(log[1].data, bytes({0x02, 0x02, 0xFD, 0x00, 0x00, 0x04, 0, 0, 0x02, 0x0A, 0, 0}));
    // The device's reply: MsgID 2, the same bTag, TransferSize of the text, EOM, padded to 4.
    EXPECT_EQ(log[2].kind, Kind::BulkIn);
    EXPECT_EQ(log[2].endpoint, 0x82);
    EXPECT_EQ(log[2].max_length, 1536u);  // 12 + 1024 rounded up to whole 512-byte packets
    const std::string text = "brdfkit,GONIO-SIM-4,GONIO-0001,1.0.0\n";
    const size_t total = 12 + tmc::padded_size(text.size());
    EXPECT_EQ(log[2].data, with_text(bytes({0x02, 0x02, 0xFD, 0x00, int(text.size()), 0, 0, 0, 0x01, 0, 0, 0}),
                                     text, total));
    EXPECT_EQ(log[2].data.size() % 4, 0u);
    EXPECT_EQ(log[2].packets, std::vector<size_t>{total});
    EXPECT_TRUE(b.sim->protocol_violations().empty());
}

TEST(GonioProtocol, TagsCycleAndWrap255To1) {
    Bench b;
    b.sim->clear_transfer_log();
    for (int i = 0; i < 140; ++i) ASSERT_TRUE(b.g().wait_complete(1000));  // 280 messages
    std::vector<int> tags;
    for (const auto& r : b.log(Kind::BulkOut)) {
        ASSERT_GE(r.data.size(), 12u);
        EXPECT_EQ(r.data[2], uint8_t(~r.data[1]));
        tags.push_back(r.data[1]);
    }
    ASSERT_EQ(tags.size(), 280u);
    for (size_t i = 0; i < tags.size(); ++i) {
        EXPECT_EQ(tags[i], int(i % 255) + 1) << "message " << i;
        EXPECT_NE(tags[i], 0);
        if (i) {
            EXPECT_NE(tags[i], tags[i - 1]);
        }
    }
    EXPECT_EQ(tags[254], 255);
    EXPECT_EQ(tags[255], 1);
    // The replies carried the request's tag each time.
    const auto in = b.log(Kind::BulkIn);
    ASSERT_EQ(in.size(), 140u);
    for (size_t i = 0; i < in.size(); ++i) EXPECT_EQ(in[i].data[1], uint8_t(tags[2 * i + 1]));
    EXPECT_TRUE(b.sim->protocol_violations().empty());
}

TEST(GonioProtocol, PaddingToMultipleOfFour) {
    Bench b;
    const std::string commands[] = {"*CLS", "STOP", "*RST", "HOME?", "*OPC", "BUSY?", "LIGH:POS?", "SYST:ERR?"};
    for (const std::string& c : commands) {
        b.sim->clear_transfer_log();
        ASSERT_TRUE(b.g().write(c));
        const auto out = b.log(Kind::BulkOut);
        ASSERT_EQ(out.size(), 1u);
        const size_t n = c.size() + 1;  // with '\n'
        EXPECT_EQ(out[0].data.size(), 12 + tmc::padded_size(n)) << c;
        EXPECT_EQ(tmc::get_u32(out[0].data.data() + 4), n) << c;
        EXPECT_EQ(out[0].data[8], 0x01) << c;  // EOM
        EXPECT_EQ(std::string(out[0].data.begin() + 12, out[0].data.begin() + 12 + std::ptrdiff_t(n)), c + "\n");
        for (size_t i = 12 + n; i < out[0].data.size(); ++i) EXPECT_EQ(out[0].data[i], 0) << c;
    }
    // The queries above were written without reading: the device says so, nothing else broke.
    EXPECT_TRUE(b.sim->protocol_violations().empty());
}

TEST(GonioProtocol, LongReplyPacketsAndParts) {
    Bench b;
    b.sim->clear_transfer_log();
    auto help = b.g().query("SYST:HELP:HEAD?");
    ASSERT_TRUE(help) << help.error().to_string();
    EXPECT_GT(help->size(), 512u);
    EXPECT_NE(help->find(":LIGHt:POSition <deg>"), std::string::npos);
    const auto in = b.log(Kind::BulkIn);
    ASSERT_EQ(in.size(), 1u);
    // Whole packets then a short one.
    ASSERT_GE(in[0].packets.size(), 2u);
    for (size_t i = 0; i + 1 < in[0].packets.size(); ++i) EXPECT_EQ(in[0].packets[i], 512u);
    EXPECT_LT(in[0].packets.back(), 512u);

    // A request size smaller than the reply: several DEV_DEP_MSG_IN parts, EOM only on the last.
    GonioOptions small;
    small.request_size = 100;
    b.open(small);
    b.sim->clear_transfer_log();
    auto again = b.g().query("SYST:HELP:HEAD?");
    ASSERT_TRUE(again) << again.error().to_string();
    EXPECT_EQ(*again, *help);
    const auto parts = b.log(Kind::BulkIn);
    ASSERT_EQ(parts.size(), (help->size() + 1 + 99) / 100);
    for (size_t i = 0; i < parts.size(); ++i) {
        const bool last = i + 1 == parts.size();
        EXPECT_EQ(parts[i].data[8] & 1, last ? 1 : 0) << "part " << i;
        if (!last) {
            EXPECT_EQ(tmc::get_u32(parts[i].data.data() + 4), 100u);
        }
    }
    EXPECT_TRUE(b.sim->protocol_violations().empty());
}

TEST(GonioProtocol, Tolerates63ByteTransfersAndHeaderOnlyFirst) {
    GonioSimOptions so;
    so.max_transfer_bytes = 63;
    Bench b(so);
    b.sim->clear_transfer_log();
    auto help = b.g().query("SYST:HELP:HEAD?");
    ASSERT_TRUE(help) << help.error().to_string();
    const auto in = b.log(Kind::BulkIn);
    ASSERT_GE(in.size(), (help->size() + 12) / 63);
    for (const auto& r : in) EXPECT_LE(r.data.size(), 63u);
    EXPECT_EQ(in[0].data[0], 0x02);  // header in the first transfer only
    EXPECT_NE(in[1].data[0], 0x02);
    auto id = b.g().identify();
    ASSERT_TRUE(id) << id.error().to_string();
    EXPECT_EQ(id->serial, "GONIO-0001");
}

TEST(GonioProtocol, ToleratesMissingEom) {
    GonioSimOptions so;
    so.omit_eom = true;
    Bench b(so);
    auto id = b.g().identify();
    ASSERT_TRUE(id) << id.error().to_string();
    EXPECT_EQ(id->model, "GONIO-SIM-4");
    for (const auto& r : b.log(Kind::BulkIn)) EXPECT_EQ(r.data[8] & 1, 0);
}

struct MalformedCase {
    const char* fault;
    const char* expect;
};

class GonioMalformed : public ::testing::TestWithParam<MalformedCase> {};

TEST_P(GonioMalformed, ClearErrorThenRecovers) {
    Bench b;
    b.sim->set_faults(*parse_fault_rules(std::string(GetParam().fault) + "@0"));
    const double t0 = b.clock->now_s();
    auto id = b.g().identify();
    ASSERT_FALSE(id);
    EXPECT_EQ(id.error().code, ErrorCode::Protocol) << id.error().to_string();
    EXPECT_NE(id.error().message.find(kDevice), std::string::npos) << id.error().message;
    EXPECT_NE(id.error().message.find(GetParam().expect), std::string::npos) << id.error().message;
    EXPECT_NE(id.error().message.find("*IDN?"), std::string::npos) << id.error().message;
    // Bounded: at most one read timeout of virtual time (the short read waits for the rest).
    EXPECT_LE(b.clock->now_s() - t0, 5.0 + 0.5);
    EXPECT_TRUE(b.g().connected());
    auto again = b.g().identify();
    ASSERT_TRUE(again) << again.error().to_string();
    EXPECT_EQ(again->serial, "GONIO-0001");
}

INSTANTIATE_TEST_SUITE_P(Faults, GonioMalformed,
                         ::testing::Values(MalformedCase{"wrong-tag", "carries bTag 3, expected 2"},
                                           MalformedCase{"missing-header", "does not start with a DEV_DEP_MSG_IN header"},
                                           MalformedCase{"short-read", "cut short"},
                                           MalformedCase{"garbled-reply", "garbled"}),
                         [](const ::testing::TestParamInfo<MalformedCase>& param_info) {
                             std::string n = param_info.param.fault;
                             for (char& c : n)
                                 if (c == '-') c = '_';
                             return n;
                         });

TEST(GonioProtocol, TimeoutAbortsDrainsAndRecovers) {
    Bench b;
    ASSERT_TRUE(b.g().home());
    ASSERT_TRUE(b.g().write("LIGH:POS 80"));  // 60° at 30°/s: 2.5 s
    b.sim->clear_transfer_log();
    const double t0 = b.clock->now_s();
    auto r = b.g().wait_complete(500);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Timeout);
    EXPECT_NE(r.error().message.find(kDevice), std::string::npos);
    EXPECT_NE(r.error().message.find("aborted and drained"), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("device error queue: empty"), std::string::npos) << r.error().message;

    const auto log = b.sim->transfer_log();
    // *OPC? out, REQUEST (tag), bulk-IN timed out, then the exact recovery sequence.
    ASSERT_GE(log.size(), 8u);
    EXPECT_EQ(log[0].kind, Kind::BulkOut);
    EXPECT_EQ(log[1].kind, Kind::BulkOut);
    const uint8_t tag = log[1].data[1];
    EXPECT_EQ(log[2].kind, Kind::BulkIn);
    EXPECT_EQ(log[2].status, UsbTransferStatus::NotReady);
    EXPECT_NEAR(log[3].time_s - t0, 0.5, 1e-12);  // the host waited exactly its deadline
    // INITIATE_ABORT_BULK_IN, wValue = bTag, wIndex = bulk-IN endpoint, wLength 2 → SUCCESS, tag.
    EXPECT_EQ(log[3].kind, Kind::Control);
    EXPECT_EQ(log[3].request_type, 0xA2);
    EXPECT_EQ(log[3].request, 3);
    EXPECT_EQ(log[3].value, tag);
    EXPECT_EQ(log[3].index, 0x82);
    EXPECT_EQ(log[3].max_length, 2u);
    EXPECT_EQ(log[3].data, bytes({0x01, tag}));
    // Drain: one max-packet read that gets the terminating zero-length packet.
    EXPECT_EQ(log[4].kind, Kind::BulkIn);
    EXPECT_EQ(log[4].max_length, 512u);
    EXPECT_TRUE(log[4].data.empty());
    EXPECT_EQ(log[4].packets, std::vector<size_t>{0});
    // CHECK_ABORT_BULK_IN_STATUS: PENDING once, then SUCCESS.
    for (int i : {5, 6}) {
        EXPECT_EQ(log[size_t(i)].kind, Kind::Control);
        EXPECT_EQ(log[size_t(i)].request_type, 0xA2);
        EXPECT_EQ(log[size_t(i)].request, 4);
        EXPECT_EQ(log[size_t(i)].index, 0x82);
        EXPECT_EQ(log[size_t(i)].max_length, 8u);
    }
    EXPECT_EQ(log[5].data[0], 0x02);
    EXPECT_EQ(log[6].data[0], 0x01);
    // Then SYST:ERR? to explain the timeout.
    EXPECT_EQ(log[7].kind, Kind::BulkOut);

    // Recovery: the stale "1" is gone; the next query gets its own reply.
    auto id = b.g().identify();
    ASSERT_TRUE(id) << id.error().to_string();
    EXPECT_EQ(id->serial, "GONIO-0001");
    auto busy = b.g().busy();
    ASSERT_TRUE(busy);
    EXPECT_TRUE(*busy);
    ASSERT_TRUE(b.g().wait_complete(10000));
    EXPECT_FALSE(b.sim->busy());
    auto pos = b.g().position();
    ASSERT_TRUE(pos);
    EXPECT_NEAR(pos->light, 80 * kRadPerDeg, 1e-12);
    EXPECT_TRUE(b.sim->protocol_violations().empty());
}

TEST(GonioProtocol, RejectedQueryTimesOutAndQuotesErrorQueue) {
    Bench b;
    auto r = b.g().query("FOO:BAR?", 200);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Timeout);
    EXPECT_NE(r.error().message.find("-113,\"Undefined header;FOO:BAR?\""), std::string::npos) << r.error().message;
    ASSERT_TRUE(b.g().identify());
}

TEST(GonioProtocol, SilentReplyTakesTheAbortPath) {
    Bench b;
    b.sim->set_faults(*parse_fault_rules("silent@1"));  // opportunity 1: the REQUEST_DEV_DEP_MSG_IN
    auto r = b.g().identify();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Timeout);
    int aborts = 0;
    for (const auto& c : b.log(Kind::Control)) aborts += c.request == 3;
    EXPECT_EQ(aborts, 1);
    ASSERT_TRUE(b.g().identify());
}

TEST(GonioProtocol, BulkOutTimeoutAbortsBulkOut) {
    Bench b;
    b.sim->set_faults(*parse_fault_rules("silent@0"));  // the DEV_DEP_MSG_OUT is NAKed
    b.sim->clear_transfer_log();
    const double t0 = b.clock->now_s();
    auto r = b.g().write("*CLS");
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Timeout);
    EXPECT_NE(r.error().message.find("aborted the bulk-OUT transfer (bTag 1)"), std::string::npos)
        << r.error().message;
    const auto log = b.sim->transfer_log();
    ASSERT_EQ(log.size(), 5u);
    EXPECT_EQ(log[0].status, UsbTransferStatus::NotReady);
    EXPECT_EQ(log[1].request, 1);  // INITIATE_ABORT_BULK_OUT
    EXPECT_EQ(log[1].request_type, 0xA2);
    EXPECT_EQ(log[1].value, 1);
    EXPECT_EQ(log[1].index, 0x01);
    EXPECT_EQ(log[1].data, bytes({0x01, 0x01}));
    EXPECT_EQ(log[2].request, 2);  // CHECK_ABORT_BULK_OUT_STATUS: PENDING
    EXPECT_EQ(log[2].data[0], 0x02);
    EXPECT_EQ(log[3].request, 2);  // ... 50 ms later: SUCCESS
    EXPECT_EQ(log[3].data[0], 0x01);
    EXPECT_NEAR(log[3].time_s - log[2].time_s, 0.050, 1e-12);
    EXPECT_EQ(log[4].kind, Kind::ClearHalt);
    EXPECT_EQ(log[4].endpoint, 0x01);
    EXPECT_GE(b.clock->now_s() - t0, 0.05);
    ASSERT_TRUE(b.g().identify());
    EXPECT_TRUE(b.sim->protocol_violations().empty());
}

TEST(GonioProtocol, StallOutClearsHaltAndRetries) {
    Bench b;
    b.sim->set_faults(*parse_fault_rules("stall-out@0"));
    b.sim->clear_transfer_log();
    auto id = b.g().identify();
    ASSERT_TRUE(id) << id.error().to_string();
    const auto log = b.sim->transfer_log();
    ASSERT_GE(log.size(), 3u);
    EXPECT_EQ(log[0].kind, Kind::BulkOut);
    EXPECT_EQ(log[0].status, UsbTransferStatus::Stall);
    EXPECT_EQ(log[1].kind, Kind::ClearHalt);
    EXPECT_EQ(log[1].endpoint, 0x01);
    EXPECT_EQ(log[2].kind, Kind::BulkOut);
    EXPECT_EQ(log[2].status, UsbTransferStatus::Ok);
    EXPECT_NE(log[2].data[1], log[0].data[1]);  // retried with a fresh bTag
}

TEST(GonioProtocol, StallInClearsHaltAndAsksAgain) {
    Bench b;
    b.sim->set_faults(*parse_fault_rules("stall-in@0"));
    b.sim->clear_transfer_log();
    auto id = b.g().identify();
    ASSERT_TRUE(id) << id.error().to_string();
    const auto log = b.sim->transfer_log();
    ASSERT_EQ(log.size(), 6u);
    EXPECT_EQ(log[2].kind, Kind::BulkIn);
    EXPECT_EQ(log[2].status, UsbTransferStatus::Stall);
    EXPECT_EQ(log[3].kind, Kind::ClearHalt);
    EXPECT_EQ(log[3].endpoint, 0x82);
    EXPECT_EQ(log[4].kind, Kind::BulkOut);  // a new REQUEST_DEV_DEP_MSG_IN
    EXPECT_EQ(log[4].data[0], 0x02);
    EXPECT_EQ(log[5].status, UsbTransferStatus::Ok);
    EXPECT_EQ(log[5].data[1], log[4].data[1]);
}

TEST(GonioProtocol, PersistentStallIsBoundedError) {
    Bench b;
    b.sim->set_faults(*parse_fault_rules("stall-out@0@1@2@3"));
    auto r = b.g().identify();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Transfer);
    EXPECT_NE(r.error().message.find(kDevice), std::string::npos);
    EXPECT_NE(r.error().message.find("stalled"), std::string::npos);
    EXPECT_EQ(b.sim->faults().fired(SimFault::StallOut), 2);  // one try + one retry
}

TEST(GonioProtocol, UnplugNotConnectedReplugNeedsNewHandleAndHoming) {
    test::LogCapture logs;
    Bench b;
    ASSERT_TRUE(b.g().home());
    b.sim->unplug();
    auto r = b.g().identify();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::NotConnected);
    EXPECT_NE(r.error().message.find(kDevice), std::string::npos);
    EXPECT_FALSE(b.g().connected());
    EXPECT_NE(logs.warnings().find("device gone"), std::string::npos);
    EXPECT_FALSE(open_simulated_transport(b.sim));  // nothing to open while it is away

    b.sim->replug();
    // The old handle stays dead even though the device is back: never reuse it.
    auto stale = b.g().identify();
    ASSERT_FALSE(stale);
    EXPECT_EQ(stale.error().code, ErrorCode::NotConnected);

    b.open();
    ASSERT_TRUE(b.g().identify());
    auto h = b.g().homed();
    ASSERT_TRUE(h);
    EXPECT_FALSE(*h);  // power cycle: the reference is lost
    GonioPose target{30 * kRadPerDeg, -30 * kRadPerDeg, 0, 0};
    auto m = b.g().move_to(target);
    ASSERT_FALSE(m);
    EXPECT_EQ(m.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(m.error().message.find("101,\"Axis not homed"), std::string::npos) << m.error().message;
    ASSERT_TRUE(b.g().home());
    auto ok = b.g().move_to(target);
    ASSERT_TRUE(ok) << ok.error().to_string();
}

TEST(GonioProtocol, UnplugMidTransfer) {
    test::QuietLog quiet;
    Bench b;
    b.sim->set_faults(*parse_fault_rules("unplug@0"));
    auto r = b.g().identify();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::NotConnected);
    EXPECT_FALSE(b.sim->connected());
    EXPECT_FALSE(b.g().connected());
    EXPECT_EQ(b.g().busy().error().code, ErrorCode::NotConnected);
}

TEST(GonioProtocol, SimulatorRejectsBadHostHeaders) {
    auto clock = std::make_shared<VirtualClock>();
    auto sim = std::make_shared<GonioSimulator>(clock);
    auto t = open_simulated_transport(sim);
    ASSERT_TRUE(t);
    // ~bTag wrong: the device must halt bulk-OUT.
    const auto bad = bytes({0x01, 0x05, 0x05, 0x00, 4, 0, 0, 0, 1, 0, 0, 0, '*', 'R', 'S', 'T'});
    auto r = (*t)->bulk_out(0x01, bad, 100);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Transfer);
    ASSERT_EQ(sim->protocol_violations().size(), 1u);
    // Still halted until cleared.
    EXPECT_FALSE((*t)->bulk_out(0x01, tmc::encode_dev_dep_msg_out(6, bytes({'*', 'C', 'L', 'S'}), true), 100));
    ASSERT_TRUE((*t)->clear_halt(0x01));
    EXPECT_TRUE((*t)->bulk_out(0x01, tmc::encode_dev_dep_msg_out(7, bytes({'*', 'C', 'L', 'S'}), true), 100));
    // Non-zero alignment bytes, and a repeated bTag, are recorded.
    auto msg = tmc::encode_dev_dep_msg_out(7, bytes({'*', 'C', 'L', 'S', '\n'}), true);
    msg.back() = 0xAA;
    EXPECT_TRUE((*t)->bulk_out(0x01, msg, 100));
    EXPECT_EQ(sim->protocol_violations().size(), 3u);
    // A wrong wLength on a class request stalls the control pipe.
    uint8_t buf[4];
    EXPECT_FALSE((*t)->control(ControlSetup{0xA1, 7, 0, 0}, buf, 100));
}

}  // namespace
}  // namespace brdfkit
