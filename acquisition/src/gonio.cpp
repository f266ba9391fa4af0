#include <brdfkit/acquisition/gonio.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/text.h>

#include "usbtmc_protocol.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

namespace brdfkit {

namespace tmc = internal::usbtmc;

namespace {

const Logger kLog("acquisition");

constexpr size_t kMaxCommandBytes = 4096;
constexpr int kMaxReplyMessages = 4096;  // bound on DEV_DEP_MSG_IN parts of one reply
constexpr int kMaxErrorReads = 32;       // SYST:ERR? reads per drain (the queue holds 16)

std::string deg_text(double rad) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.3f°", rad / kRadPerDeg);
    return buf;
}

// The SCPI short form of an axis mnemonic ("LIGHt" → "LIGH").
std::string short_form(GonioAxis a) {
    std::string s;
    for (const char* p = scpi_name(a); *p; ++p)
        if (std::isupper(static_cast<unsigned char>(*p))) s += *p;
    return s;
}

// A SCPI number such as "+1.5E+01". Only spaces around it are stripped (the reply terminator
// is removed before this); any other stray byte, a tab included, makes it "not a number".
Result<double> parse_number(std::string_view s, std::string_view what) {
    s = trim(s, " ");
    double v = 0;
    if (!parse_double(s, v)) {
        if (!s.empty() && s.front() == '+') s.remove_prefix(1);  // the message shows the unsigned text
        return unexpected(ErrorCode::Protocol, std::string(what) + ": '" + std::string(s) + "' is not a number");
    }
    return v;
}

}  // namespace

std::string GonioIdentity::to_string() const {
    return manufacturer + " " + model + " serial " + serial + " firmware " + firmware;
}

std::string ScpiError::to_string() const { return std::to_string(code) + ",\"" + message + "\""; }

Result<GonioIdentity> parse_identity(std::string_view reply) {
    const auto f = split(reply, ',');
    if (f.size() != 4 || f[0].empty() || f[1].empty())
        return unexpected(ErrorCode::Protocol,
                          "*IDN? reply '" + std::string(reply) + "' is not 'manufacturer,model,serial,firmware'");
    return GonioIdentity{std::string(f[0]), std::string(f[1]), std::string(f[2]), std::string(f[3])};
}

Result<ScpiError> parse_scpi_error(std::string_view reply) {
    const size_t comma = reply.find(',');
    if (comma == std::string_view::npos)
        return unexpected(ErrorCode::Protocol, "SYST:ERR? reply '" + std::string(reply) + "' lacks 'code,\"text\"'");
    int code = 0;
    std::string_view num = reply.substr(0, comma);
    if (!num.empty() && num.front() == '+') num.remove_prefix(1);
    const auto [p, ec] = std::from_chars(num.data(), num.data() + num.size(), code);
    if (num.empty() || ec != std::errc() || p != num.data() + num.size())
        return unexpected(ErrorCode::Protocol, "SYST:ERR? reply '" + std::string(reply) + "' has no error number");
    std::string_view text = reply.substr(comma + 1);
    if (text.size() >= 2 && text.front() == '"' && text.back() == '"') text = text.substr(1, text.size() - 2);
    return ScpiError{code, std::string(text)};
}

// ---------------------------------------------------------------------------------------------

Gonio::Gonio(std::unique_ptr<Transport> transport, GonioOptions options)
    : transport_(std::move(transport)), options_(std::move(options)), kinematics_(options_.kinematics) {
    if (!options_.sleep_ms)
        options_.sleep_ms = [](int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); };
}

Gonio::Gonio(Gonio&&) noexcept = default;
Gonio& Gonio::operator=(Gonio&&) noexcept = default;
Gonio::~Gonio() = default;

Result<Gonio> Gonio::open(std::unique_ptr<Transport> transport, GonioOptions options) {
    if (!transport) return unexpected(ErrorCode::InvalidArgument, "Gonio::open: no transport given");
    if (options.request_size < 16 || options.request_size > tmc::kMaxTransferSize)
        return unexpected(ErrorCode::InvalidArgument, "Gonio::open: request_size " +
                                                          std::to_string(options.request_size) + " outside [16, 1 MiB]");
    Gonio g(std::move(transport), std::move(options));
    BRDFKIT_TRY(g.get_capabilities());
    return g;
}

std::string Gonio::describe() const { return transport_ ? transport_->describe() : std::string("gonio (closed)"); }

void Gonio::close() {
    if (transport_) transport_->close();
    dead_ = true;
}

int Gonio::timeout(int requested_ms) const { return options_.timeouts.effective(requested_ms); }

Error Gonio::fail(Error e) {
    if (e.code == ErrorCode::NotConnected) {
        if (!dead_) kLog.warning(describe() + ": device gone; this handle is dead, re-open and re-home");
        dead_ = true;
    }
    return e;
}

uint8_t Gonio::next_tag() {
    last_tag_ = tmc::next_tag(last_tag_);
    return last_tag_;
}

Result<size_t> Gonio::control_in(uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                                 std::span<uint8_t> data) {
    if (dead_) return unexpected(ErrorCode::NotConnected, describe() + ": device was unplugged or closed; re-open it");
    auto r = transport_->control(ControlSetup{request_type, request, value, index}, data, timeout(0));
    if (!r) return fail(r.error());
    return *r;
}

Result<void> Gonio::get_capabilities() {
    uint8_t buf[tmc::kGetCapabilitiesLength] = {};
    auto n = control_in(tmc::kRequestTypeInterface, tmc::kGetCapabilities, 0, options_.interface_number, buf);
    if (!n) return n.error();
    if (*n < 6)
        return unexpected(ErrorCode::Protocol,
                          describe() + ": GET_CAPABILITIES returned " + std::to_string(*n) + " bytes, expected 24");
    if (buf[0] != tmc::kStatusSuccess)
        return unexpected(ErrorCode::Protocol, describe() + ": GET_CAPABILITIES answered status " + hex(buf[0], 2));
    capabilities_.bcd_usbtmc = uint16_t(buf[2] | buf[3] << 8);
    capabilities_.interface_capabilities = buf[4];
    capabilities_.device_capabilities = buf[5];
    capabilities_.term_char = (buf[5] & tmc::kCapTermChar) != 0;
    capabilities_.usb488 = *n >= 14 && (buf[12] | buf[13]) != 0;
    return {};
}

Result<void> Gonio::send_message(const std::function<std::vector<uint8_t>(uint8_t)>& build, std::string_view what,
                                 int timeout_ms, uint8_t* tag_used) {
    for (int attempt = 0;; ++attempt) {
        if (dead_)
            return unexpected(ErrorCode::NotConnected, describe() + ": device was unplugged or closed; re-open it");
        const uint8_t tag = next_tag();
        if (tag_used) *tag_used = tag;
        const std::vector<uint8_t> bytes = build(tag);
        auto r = transport_->bulk_out(options_.bulk_out_endpoint, bytes, timeout_ms);
        if (r) return {};
        const Error& e = r.error();
        if (e.code == ErrorCode::NotConnected) return fail(e);
        if (e.code == ErrorCode::Timeout) {
            auto a = abort_bulk_out(tag);
            std::string how = a ? "aborted the bulk-OUT transfer (bTag " + std::to_string(tag) + ")"
                                : "abort failed: " + a.error().message;
            if (!a && a.error().code == ErrorCode::NotConnected) return a.error();
            return unexpected(ErrorCode::Timeout, describe() + ": sending " + std::string(what) + " timed out after " +
                                                      std::to_string(timeout_ms) + " ms; " + how);
        }
        if (e.code == ErrorCode::Transfer && attempt < options_.stall_retries) {
            kLog.debug(describe() + ": bulk-OUT stalled, clearing the halt and retrying");
            auto c = transport_->clear_halt(options_.bulk_out_endpoint);
            if (!c) return fail(c.error());
            continue;
        }
        return e;
    }
}

Result<void> Gonio::send_command(std::string_view command, int timeout_ms) {
    if (command.empty() || command.size() > kMaxCommandBytes)
        return unexpected(ErrorCode::InvalidArgument, describe() + ": SCPI command of " +
                                                          std::to_string(command.size()) + " bytes (1..4096 allowed)");
    for (char c : command)
        if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e)
            return unexpected(ErrorCode::InvalidArgument, describe() + ": SCPI command contains byte " +
                                                              hex(static_cast<unsigned char>(c), 2));
    std::string payload(command);
    payload += '\n';
    const auto* p = reinterpret_cast<const uint8_t*>(payload.data());
    const std::span<const uint8_t> bytes(p, payload.size());
    return send_message([&](uint8_t tag) { return tmc::encode_dev_dep_msg_out(tag, bytes, true); },
                        "'" + std::string(command) + "'", timeout_ms, nullptr);
}

Result<void> Gonio::abort_bulk_in(uint8_t tag) {
    const uint8_t ep = options_.bulk_in_endpoint;
    uint8_t st[tmc::kInitiateAbortLength] = {};
    auto n = control_in(tmc::kRequestTypeEndpoint, tmc::kInitiateAbortBulkIn, tag, ep, st);
    if (!n) return n.error();
    if (*n < 1) return unexpected(ErrorCode::Protocol, describe() + ": INITIATE_ABORT_BULK_IN returned no status");
    if (st[0] == tmc::kStatusFailed || st[0] == tmc::kStatusTransferNotInProgress) {
        kLog.debug(describe() + ": nothing to abort on bulk-IN (status " + hex(st[0], 2) + ")");
        return {};
    }
    if (st[0] != tmc::kStatusSuccess)
        return unexpected(ErrorCode::Protocol, describe() + ": INITIATE_ABORT_BULK_IN answered status " + hex(st[0], 2));

    // Drain until a short packet: skipping this leaves the aborted reply's tail in the pipe
    // (python-usbtmc's GitHub issue #49; docs/gonio.md#usbtmc-framing).
    const size_t mps = std::max<size_t>(1, transport_->max_packet_size(ep));
    std::vector<uint8_t> buf(mps);
    auto drain = [&]() -> Result<void> {
        for (int i = 0; i < options_.max_abort_polls; ++i) {
            auto r = transport_->bulk_in(ep, buf, timeout(options_.timeouts.floor_ms));
            if (!r) {
                if (r.error().code == ErrorCode::NotConnected) return fail(r.error());
                if (r.error().code == ErrorCode::Transfer) {
                    auto c = transport_->clear_halt(ep);
                    if (!c) return fail(c.error());
                }
                return {};  // nothing more queued
            }
            if (*r < mps) return {};
        }
        return unexpected(ErrorCode::Protocol, describe() + ": bulk-IN kept sending full packets while draining");
    };
    BRDFKIT_TRY(drain());
    for (int i = 0; i < options_.max_abort_polls; ++i) {
        uint8_t cs[tmc::kCheckAbortLength] = {};
        auto c = control_in(tmc::kRequestTypeEndpoint, tmc::kCheckAbortBulkInStatus, 0, ep, cs);
        if (!c) return c.error();
        if (cs[0] == tmc::kStatusSuccess) return {};
        if (cs[0] != tmc::kStatusPending)
            return unexpected(ErrorCode::Protocol, describe() + ": CHECK_ABORT_BULK_IN_STATUS answered " + hex(cs[0], 2));
        if (cs[1] & tmc::kAbortBulkInFifoHasData) BRDFKIT_TRY(drain());
    }
    return unexpected(ErrorCode::Protocol, describe() + ": bulk-IN abort still PENDING after " +
                                               std::to_string(options_.max_abort_polls) + " checks");
}

Result<void> Gonio::abort_bulk_out(uint8_t tag) {
    const uint8_t ep = options_.bulk_out_endpoint;
    uint8_t st[tmc::kInitiateAbortLength] = {};
    auto n = control_in(tmc::kRequestTypeEndpoint, tmc::kInitiateAbortBulkOut, tag, ep, st);
    if (!n) return n.error();
    if (*n >= 1 && st[0] == tmc::kStatusSuccess) {
        int i = 0;
        for (; i < options_.max_abort_polls; ++i) {
            uint8_t cs[tmc::kCheckAbortLength] = {};
            auto c = control_in(tmc::kRequestTypeEndpoint, tmc::kCheckAbortBulkOutStatus, 0, ep, cs);
            if (!c) return c.error();
            if (cs[0] == tmc::kStatusSuccess) break;
            if (cs[0] != tmc::kStatusPending)
                return unexpected(ErrorCode::Protocol,
                                  describe() + ": CHECK_ABORT_BULK_OUT_STATUS answered " + hex(cs[0], 2));
            options_.sleep_ms(50);
        }
        if (i == options_.max_abort_polls)
            return unexpected(ErrorCode::Protocol, describe() + ": bulk-OUT abort still PENDING");
    } else if (*n >= 1 && st[0] != tmc::kStatusFailed && st[0] != tmc::kStatusTransferNotInProgress) {
        return unexpected(ErrorCode::Protocol, describe() + ": INITIATE_ABORT_BULK_OUT answered status " + hex(st[0], 2));
    }
    // Either way the endpoint's data toggle must be reset before the next message.
    auto c = transport_->clear_halt(ep);
    if (!c) return fail(c.error());
    return {};
}

Result<std::string> Gonio::read_reply(std::string_view command, int timeout_ms) {
    const uint8_t ep = options_.bulk_in_endpoint;
    const size_t mps = std::max<size_t>(1, transport_->max_packet_size(ep));
    const size_t request = options_.request_size;
    // Whole packets: a device may fill every byte of them, header and padding included.
    std::vector<uint8_t> buf((tmc::kHeaderSize + tmc::padded_size(request) + mps - 1) / mps * mps);
    const std::string what = "reply to '" + std::string(command) + "'";
    std::string reply;
    for (int part = 0; part < kMaxReplyMessages; ++part) {
        auto p = read_reply_part(command, what, timeout_ms, buf, reply);
        if (!p) return p.error();
        if (p->eom) break;
        // No EOM: either a long reply continues, or a device that never sets EOM. A part shorter
        // than requested that ends in the SCPI terminator is taken as the end.
        if (p->size < request && !reply.empty() && reply.back() == '\n') {
            kLog.debug(describe() + ": " + what + " lacks EOM; accepted at its newline");
            break;
        }
        if (p->size == 0)
            return unexpected(ErrorCode::Protocol, describe() + ": " + what + " has an empty part without EOM");
        if (part + 1 == kMaxReplyMessages)
            return unexpected(ErrorCode::LimitExceeded, describe() + ": " + what + " never sets EOM");
    }
    for (size_t i = 0; i < reply.size(); ++i) {
        const auto c = static_cast<unsigned char>(reply[i]);
        if ((c < 0x20 || c > 0x7e) && c != '\n' && c != '\r' && c != '\t')
            return unexpected(ErrorCode::Protocol, describe() + ": " + what + " contains non-text byte " + hex(c, 2) +
                                                       " at offset " + std::to_string(i) + " (garbled reply)");
    }
    while (!reply.empty() && (reply.back() == '\n' || reply.back() == '\r')) reply.pop_back();
    return reply;
}

Result<Gonio::ReplyPart> Gonio::read_reply_part(std::string_view command, const std::string& what, int timeout_ms,
                                                std::vector<uint8_t>& buf, std::string& reply) {
    const uint8_t ep = options_.bulk_in_endpoint;
    const size_t request = options_.request_size;
    uint8_t tag = 0;
    auto n = request_reply(command, what, timeout_ms, buf, tag);
    if (!n) return n.error();
    const size_t got = *n;
    if (got < tmc::kHeaderSize)
        return resync_after(tag, Error{ErrorCode::Protocol, describe() + ": " + what + " is " + std::to_string(got) +
                                                                " bytes, shorter than a DEV_DEP_MSG_IN header"});
    const std::span<const uint8_t> bytes(buf.data(), got);
    auto h = tmc::decode_header(bytes);
    if (!h || h->msg_id != tmc::kDevDepMsgIn)
        return resync_after(tag, Error{ErrorCode::Protocol, describe() + ": " + what +
                                                                " does not start with a DEV_DEP_MSG_IN header (" +
                                                                tmc::hex_bytes(bytes) + ")"});
    if (h->tag != tag)
        return resync_after(tag, Error{ErrorCode::Protocol, describe() + ": " + what + " carries bTag " +
                                                                std::to_string(h->tag) + ", expected " +
                                                                std::to_string(tag) + " (stale or foreign reply)"});
    if (h->transfer_size > request)
        return resync_after(tag, Error{ErrorCode::Protocol, describe() + ": " + what + " claims " +
                                                                std::to_string(h->transfer_size) +
                                                                " bytes, more than the " + std::to_string(request) +
                                                                " requested"});
    if (reply.size() + h->transfer_size > options_.max_reply_bytes)
        return resync_after(tag, Error{ErrorCode::LimitExceeded, describe() + ": " + what + " exceeds " +
                                                                     std::to_string(options_.max_reply_bytes) +
                                                                     " bytes"});
    const size_t size = h->transfer_size;
    size_t have = std::min(got - tmc::kHeaderSize, size);
    reply.append(reinterpret_cast<const char*>(buf.data() + tmc::kHeaderSize), have);
    // The rest of this message arrives without a header (several transfers for devices that
    // send at most 63 bytes at a time); alignment bytes after it are dropped.
    while (have < size) {
        auto m = transport_->bulk_in(ep, buf, timeout_ms);
        if (!m) {
            if (m.error().code == ErrorCode::NotConnected) return fail(m.error());
            if (m.error().code == ErrorCode::Transfer) {
                auto c = transport_->clear_halt(ep);
                if (!c) return fail(c.error());
            }
            return resync_after(tag, Error{ErrorCode::Protocol,
                                           describe() + ": " + what + " cut short: " + std::to_string(have) +
                                               " of " + std::to_string(size) + " bytes, then " + m.error().message});
        }
        if (*m == 0)
            return resync_after(tag, Error{ErrorCode::Protocol, describe() + ": " + what + " cut short: " +
                                                                    std::to_string(have) + " of " +
                                                                    std::to_string(size) +
                                                                    " bytes, then a zero-length packet"});
        const size_t take = std::min(*m, size - have);
        reply.append(reinterpret_cast<const char*>(buf.data()), take);
        have += take;
    }
    return ReplyPart{size, h->eom()};
}

Result<size_t> Gonio::request_reply(std::string_view command, const std::string& what, int timeout_ms,
                                    std::vector<uint8_t>& buf, uint8_t& tag) {
    const uint8_t ep = options_.bulk_in_endpoint;
    const size_t request = options_.request_size;
    for (int attempt = 0;; ++attempt) {
        const int term = capabilities_.term_char ? '\n' : -1;
        BRDFKIT_TRY(send_message(
            [&](uint8_t t) { return tmc::encode_request_dev_dep_msg_in(t, uint32_t(request), term); },
            "REQUEST_DEV_DEP_MSG_IN for '" + std::string(command) + "'", timeout_ms, &tag));
        auto n = transport_->bulk_in(ep, buf, timeout_ms);
        if (n) return *n;
        const Error e = n.error();
        if (e.code == ErrorCode::NotConnected) return fail(e);
        if (e.code == ErrorCode::Timeout) {
            auto a = abort_bulk_in(tag);
            if (!a && a.error().code == ErrorCode::NotConnected) return a.error();
            return unexpected(ErrorCode::Timeout,
                              describe() + ": no " + what + " within " + std::to_string(timeout_ms) + " ms; " +
                                  (a ? "aborted and drained bulk-IN (bTag " + std::to_string(tag) + ")"
                                     : "abort failed: " + a.error().message));
        }
        if (e.code == ErrorCode::Transfer && attempt < options_.stall_retries) {
            kLog.debug(describe() + ": bulk-IN stalled, clearing the halt and asking again");
            auto c = transport_->clear_halt(ep);
            if (!c) return fail(c.error());
            continue;
        }
        return e;
    }
}

Error Gonio::resync_after(uint8_t tag, Error e) {
    auto a = abort_bulk_in(tag);
    if (!a && a.error().code == ErrorCode::NotConnected) return a.error();
    return e;
}

std::string Gonio::error_queue_text() {
    std::string text;
    for (int i = 0; i < kMaxErrorReads; ++i) {
        auto r = query_raw("SYST:ERR?", 0, false);
        if (!r) return text.empty() ? "unavailable (" + r.error().message + ")" : text;
        auto e = parse_scpi_error(*r);
        if (!e || e->code == 0) break;
        text += (text.empty() ? "" : "; ") + e->to_string();
    }
    return text.empty() ? "empty" : text;
}

Result<std::string> Gonio::query_raw(std::string_view command, int timeout_ms, bool explain_timeout) {
    const int t = timeout(timeout_ms);
    BRDFKIT_TRY(send_command(command, t));
    auto r = read_reply(command, t);
    if (!r && r.error().code == ErrorCode::Timeout && explain_timeout && !dead_) {
        // A query the device rejected is never answered; its error queue says why.
        Error e = r.error();
        e.message += "; device error queue: " + error_queue_text();
        return e;
    }
    return r;
}

Result<void> Gonio::write(std::string_view command) { return send_command(command, timeout(0)); }

Result<std::string> Gonio::query(std::string_view command, int timeout_ms) {
    return query_raw(command, timeout_ms, true);
}

Result<GonioIdentity> Gonio::identify() {
    auto r = query("*IDN?");
    if (!r) return r.error();
    auto id = parse_identity(*r);
    if (!id) return unexpected(ErrorCode::Protocol, describe() + ": " + id.error().message);
    return id;
}

Result<void> Gonio::reset() { return write("*RST"); }

Result<void> Gonio::wait_complete(int timeout_ms) {
    auto r = query("*OPC?", timeout_ms);
    if (!r) return r.error();
    if (*r != "1") return unexpected(ErrorCode::Protocol, describe() + ": *OPC? answered '" + *r + "', expected 1");
    return {};
}

Result<std::vector<ScpiError>> Gonio::errors() {
    std::vector<ScpiError> out;
    for (int i = 0; i < kMaxErrorReads; ++i) {
        auto r = query_raw("SYST:ERR?", 0, false);
        if (!r) return r.error();
        auto e = parse_scpi_error(*r);
        if (!e) return unexpected(ErrorCode::Protocol, describe() + ": " + e.error().message);
        if (e->code == 0) return out;
        out.push_back(*e);
    }
    return unexpected(ErrorCode::Protocol,
                      describe() + ": SYST:ERR? still not empty after " + std::to_string(kMaxErrorReads) + " reads");
}

Result<bool> Gonio::homed() {
    auto r = query("HOME?");
    if (!r) return r.error();
    if (*r != "0" && *r != "1")
        return unexpected(ErrorCode::Protocol, describe() + ": HOME? answered '" + *r + "', expected 0 or 1");
    return *r == "1";
}

Result<bool> Gonio::busy() {
    auto r = query("BUSY?");
    if (!r) return r.error();
    if (*r != "0" && *r != "1")
        return unexpected(ErrorCode::Protocol, describe() + ": BUSY? answered '" + *r + "', expected 0 or 1");
    return *r == "1";
}

Result<GonioPose> Gonio::position() {
    auto r = query("POS?");
    if (!r) return r.error();
    const auto f = split(*r, ',');
    if (f.size() != size_t(kGonioAxisCount))
        return unexpected(ErrorCode::Protocol, describe() + ": POS? answered '" + *r + "', expected 4 positions");
    GonioPose p;
    for (GonioAxis a : kGonioAxes) {
        auto v = parse_number(f[size_t(a)], "POS?");
        if (!v) return unexpected(ErrorCode::Protocol, describe() + ": " + v.error().message);
        if (std::abs(*v) >= 9.9e37)  // SCPI NaN: the controller does not know where the axis is
            return unexpected(ErrorCode::InvalidArgument,
                              describe() + ": " + to_string(a) + " position unknown: not homed (call home())");
        p[a] = *v * kRadPerDeg;
    }
    return p;
}

Result<void> Gonio::home() {
    auto stale = errors();
    if (!stale) return stale.error();
    for (const ScpiError& e : *stale) kLog.debug(describe() + ": stale device error " + e.to_string());
    BRDFKIT_TRY(write("HOME"));
    BRDFKIT_TRY(check_refusals("HOMe"));
    BRDFKIT_TRY(wait_complete(options_.homing_timeout_ms));
    auto h = homed();
    if (!h) return h.error();
    if (!*h) return unexpected(ErrorCode::MechanicalFault, describe() + ": homing finished but HOMe? = 0; errors: " + error_queue_text());
    return {};
}

Result<void> Gonio::set_shutter(bool open) {
    const char* command = open ? "SOUR:SHUT OPEN" : "SOUR:SHUT CLOS";
    BRDFKIT_TRY(write(command));
    BRDFKIT_TRY(check_refusals(command));
    auto state = shutter_open();
    if (!state) return state.error();
    if (*state != open)
        return unexpected(ErrorCode::MechanicalFault, describe() + ": the lamp shutter did not " + (open ? "open" : "close"));
    return {};
}

Result<bool> Gonio::shutter_open() {
    auto r = query("SOUR:SHUT?");
    if (!r) return r.error();
    if (*r != "0" && *r != "1")
        return unexpected(ErrorCode::Protocol, describe() + ": SOUR:SHUT? answered '" + *r + "', expected 0 or 1");
    return *r == "1";
}

Result<void> Gonio::select_slot(SampleSlot slot) {
    const char* command = slot == SampleSlot::WhiteReference ? "SAMP:SLOT REF" : "SAMP:SLOT SAMP";
    // The changer refuses a new command while it moves (105): let an earlier change finish.
    BRDFKIT_TRY(wait_complete(options_.homing_timeout_ms));
    BRDFKIT_TRY(write(command));
    BRDFKIT_TRY(check_refusals(command));
    BRDFKIT_TRY(wait_complete(options_.homing_timeout_ms));
    auto now = this->slot();
    if (!now) return now.error();
    if (*now != slot)
        return unexpected(ErrorCode::MechanicalFault, describe() + ": the sample changer did not reach the " + to_string(slot));
    return {};
}

Result<SampleSlot> Gonio::slot() {
    auto r = query("SAMP:SLOT?");
    if (!r) return r.error();
    if (*r == "SAMP") return SampleSlot::Sample;
    if (*r == "REF") return SampleSlot::WhiteReference;
    return unexpected(ErrorCode::Protocol, describe() + ": SAMP:SLOT? answered '" + *r + "', expected SAMP or REF");
}

Result<void> Gonio::check_refusals(std::string_view what) {
    auto errs = errors();
    if (!errs) return errs.error();
    if (errs->empty()) return {};
    std::string text;
    for (const ScpiError& e : *errs) text += (text.empty() ? "" : "; ") + e.to_string();
    auto s = write("STOP");  // some axes may have started: stop them all
    if (!s && s.error().code == ErrorCode::NotConnected) return s.error();
    // SCPI -400..-499 are query errors (IEEE 488.2 §21.8.9: a reply lost, e.g. -410 "Query
    // INTERRUPTED" when a stalled bulk-IN left an answer unread). They describe an earlier
    // exchange that has already failed, not a refusal of this command, so they are a protocol
    // fault the caller may retry rather than a refused argument.
    const bool only_query_errors = std::all_of(errs->begin(), errs->end(),
                                               [](const ScpiError& e) { return e.code <= -400 && e.code >= -499; });
    if (only_query_errors)
        return unexpected(ErrorCode::Protocol, describe() + ": a reply of an earlier query was lost (" + text +
                                                   ") before " + std::string(what));
    return unexpected(ErrorCode::InvalidArgument, describe() + ": device refused " + std::string(what) + ": " + text);
}

Result<void> Gonio::load_dynamics() {
    std::array<AxisDynamics, 4> dyn;
    for (GonioAxis a : kGonioAxes) {
        const std::string s = short_form(a);
        auto v = query(s + ":VEL?");
        if (!v) return v.error();
        auto acc = query(s + ":ACC?");
        if (!acc) return acc.error();
        auto vv = parse_number(*v, s + ":VEL?");
        auto aa = parse_number(*acc, s + ":ACC?");
        if (!vv || !aa || *vv <= 0 || *aa <= 0)
            return unexpected(ErrorCode::Protocol, describe() + ": " + s + " dynamics '" + *v + "', '" + *acc +
                                                       "' are not positive numbers");
        dyn[size_t(a)] = {*vv * kRadPerDeg, *aa * kRadPerDeg};
    }
    dynamics_ = dyn;
    return {};
}

Result<void> Gonio::move_to(const GonioPose& pose) {
    for (GonioAxis a : kGonioAxes)
        if (!std::isfinite(pose[a]))
            return unexpected(ErrorCode::InvalidArgument, describe() + ": " + to_string(a) + " target is not finite");
    if (!dynamics_) BRDFKIT_TRY(load_dynamics());
    auto stale = errors();
    if (!stale) return stale.error();
    for (const ScpiError& e : *stale) kLog.debug(describe() + ": stale device error " + e.to_string());
    // A move starts from rest: an earlier move (one whose acknowledgement was lost, say) ends first.
    auto moving = busy();
    if (!moving) return moving.error();
    if (*moving) BRDFKIT_TRY(wait_complete(options_.homing_timeout_ms));

    // Where are we? Unknown when not homed: then send every axis and let the device refuse.
    auto cur = position();
    if (!cur && cur.error().code != ErrorCode::InvalidArgument) return cur.error();
    const bool known = cur.has_value();
    // Arms: the one moving away from the other goes first, so every intermediate commanded
    // state keeps light − detector ≥ the separation (the device checks each command alone).
    std::vector<GonioAxis> order;
    if (!known || pose.light > cur->light)
        order = {GonioAxis::Light, GonioAxis::Detector};
    else
        order = {GonioAxis::Detector, GonioAxis::Light};
    order.push_back(GonioAxis::Tilt);
    order.push_back(GonioAxis::Rotation);
    double expected_s = 0;
    for (GonioAxis a : order) {
        const double d = known ? pose[a] - (*cur)[a] : 0.0;
        if (known && std::abs(d) < 1e-12) continue;
        char cmd[80];
        std::snprintf(cmd, sizeof cmd, "%s:POS %.17g", short_form(a).c_str(), pose[a] / kRadPerDeg);
        BRDFKIT_TRY(write(cmd));
        expected_s = std::max(expected_s, trapezoidal_move_time(d, (*dynamics_)[size_t(a)]));
    }
    const std::string what = "the move to " + pose.to_string();
    BRDFKIT_TRY(check_refusals(what));
    const int wait_ms = int(std::ceil(expected_s * options_.motion_timeout_margin * 1000)) + options_.motion_timeout_extra_ms;
    BRDFKIT_TRY(wait_complete(wait_ms));

    auto errs = errors();
    if (!errs) return errs.error();
    if (!errs->empty()) {
        std::string text;
        for (const ScpiError& e : *errs) text += (text.empty() ? "" : "; ") + e.to_string();
        return unexpected(ErrorCode::MechanicalFault, describe() + ": " + what + " failed: " + text);
    }
    auto reached = position();
    if (!reached) return reached.error();
    for (GonioAxis a : kGonioAxes) {
        const double off = (*reached)[a] - pose[a];
        if (std::abs(off) > options_.position_tolerance)
            return unexpected(ErrorCode::MechanicalFault, describe() + ": lost steps: " + to_string(a) + " at " +
                                                              deg_text((*reached)[a]) + ", commanded " +
                                                              deg_text(pose[a]) + " (off by " + deg_text(off) +
                                                              ", tolerance " + deg_text(options_.position_tolerance) +
                                                              "); re-home before measuring");
    }
    return {};
}

Result<GonioPose> Gonio::move_to_geometry(const DirectionPair<double>& dirs, AzimuthMode mode) {
    auto cur = position();
    if (!cur) return cur.error();
    auto pose = kinematics_.inverse(dirs, *cur, mode);
    if (!pose) return unexpected(ErrorCode::InvalidArgument, describe() + ": " + pose.error().message);
    BRDFKIT_TRY(move_to(*pose));
    return *pose;
}

}  // namespace brdfkit
