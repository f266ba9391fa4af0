#include <brdfkit/acquisition/device_ids.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/hash.h>
#include <brdfkit/core/text.h>

#include "usbtmc_protocol.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace brdfkit {

namespace tmc = internal::usbtmc;

namespace {

constexpr uint8_t kBulkOut = 0x01;
constexpr uint8_t kBulkIn = 0x82;
constexpr uint8_t kInterruptIn = 0x83;
constexpr size_t kMaxPacket = 512;
constexpr size_t kMaxCommandBytes = 4096;  // longest SCPI command line accepted (-223 beyond)
constexpr size_t kMaxOutMessage = 65536;   // largest DEV_DEP_MSG_OUT TransferSize accepted
constexpr size_t kErrorQueueSize = 16;
constexpr const char* kScpiNan = "9.91E+37";  // SCPI's NaN: position unknown (not homed)

std::string fmt_deg(double rad) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.3f", rad / kRadPerDeg);
    return buf;
}

// Exact decimal of a value in degrees: the driver parses it back without loss.
std::string exact_deg(double rad) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", rad / kRadPerDeg);
    return buf;
}

std::string upper(std::string_view s) {
    std::string r(s);
    for (char& c : r) c = char(std::toupper(static_cast<unsigned char>(c)));
    return r;
}

// SCPI mnemonic match: `token` (upper case) equals the short form (the upper-case letters of
// `mnemonic`) or the whole long form.
bool match(std::string_view token, std::string_view mnemonic) {
    std::string short_form;
    for (char c : mnemonic)
        if (std::isupper(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c))) short_form += c;
    return token == short_form || token == upper(mnemonic);
}

const char* kHelpHeaders =
    "*IDN?,*RST,*CLS,*OPC,*OPC?,*WAI,:SYSTem:ERRor[:NEXT]?,:SYSTem:HELP:HEADers?,:SYSTem:SEParation?,"
    ":HOMe,:HOMe?,:STOP,:POSition?,:BUSY?,"
    ":LIGHt:POSition <deg>,:LIGHt:POSition?,:LIGHt:LIMits?,:LIGHt:VELocity?,:LIGHt:ACCeleration?,:LIGHt:HOMed?,"
    ":DETector:POSition <deg>,:DETector:POSition?,:DETector:LIMits?,:DETector:VELocity?,:DETector:ACCeleration?,"
    ":DETector:HOMed?,"
    ":TILT:POSition <deg>,:TILT:POSition?,:TILT:LIMits?,:TILT:VELocity?,:TILT:ACCeleration?,:TILT:HOMed?,"
    ":ROTation:POSition <deg>,:ROTation:POSition?,:ROTation:LIMits?,:ROTation:VELocity?,:ROTation:ACCeleration?,"
    ":ROTation:HOMed?,"
    ":SOURce:SHUTter OPEN|CLOSe,:SOURce:SHUTter?,:SAMPle:SLOT SAMPle|REFerence,:SAMPle:SLOT?";

}  // namespace

// ---------------------------------------------------------------------------------------------

double GonioSimulator::Axis::position(double t) const {
    if (t >= t0 + duration) return target;
    const double d = target - start;
    const double s = trapezoidal_travelled(d, dynamics, t - t0);
    return start + (d >= 0 ? s : -s);
}

GonioSimulator::GonioSimulator(std::shared_ptr<VirtualClock> clock, std::string serial, uint64_t seed,
                               GonioSimOptions options)
    : clock_(clock ? std::move(clock) : std::make_shared<VirtualClock>()),
      options_(std::move(options)),
      kinematics_(options_.kinematics),
      seed_(seed),
      rng_(seed) {
    descriptors_.vendor_id = kGonioVendorId;
    descriptors_.product_id = kGonioProductId;
    descriptors_.manufacturer = options_.manufacturer;
    descriptors_.product = options_.model;
    descriptors_.serial = std::move(serial);
    UsbInterfaceDescriptor intf;
    intf.number = 0;
    intf.interface_class = 0xFE;
    intf.interface_subclass = 0x03;
    intf.interface_protocol = 0x01;  // USB488
    intf.endpoints = {{kBulkOut, 2, kMaxPacket}, {kBulkIn, 2, kMaxPacket}, {kInterruptIn, 3, 8}};
    descriptors_.interfaces.push_back(intf);
    axes_[int(GonioAxis::Light)].dynamics = options_.arm;
    axes_[int(GonioAxis::Detector)].dynamics = options_.arm;
    axes_[int(GonioAxis::Tilt)].dynamics = options_.tilt;
    axes_[int(GonioAxis::Rotation)].dynamics = options_.rotation;
    power_on(true);
}

GonioSimulator::~GonioSimulator() = default;

std::string GonioSimulator::describe() const { return "simulated gonio " + descriptors_.serial; }

void GonioSimulator::power_on(bool first) {
    const double now = clock_->now_s();
    GonioPose p;
    if (first) {
        // Where the arms happen to stand when the controller is switched on: anywhere valid.
        std::uniform_real_distribution<double> u(0, 1);
        p.light = (u(rng_) * 60) * kRadPerDeg;
        p.detector = p.light - (10 + u(rng_) * 50) * kRadPerDeg;
        p.tilt = (u(rng_) * 40 - 20) * kRadPerDeg;
        p.rotation = (u(rng_) * 180 - 90) * kRadPerDeg;
    }
    for (int i = 0; i < kGonioAxisCount; ++i) {
        Axis& a = axes_[i];
        const double pos = first ? p[GonioAxis(i)] : a.position(now);
        a.start = a.target = pos;
        a.t0 = now;
        a.duration = 0;
        a.homed = a.homing = a.limit_hit = false;
    }
    // The lamp shutter fails safe (closed without power); the sample changer stays where it was
    // and knows it (end switches), finishing a change cut short by the power loss.
    shutter_open_ = false;
    slot_end_s_ = std::min(slot_end_s_, now);
    errors_.clear();
    output_.clear();
    halted_out_ = halted_in_ = false;
    out_buffer_.clear();
    command_buffer_.clear();
    last_out_tag_ = -1;
    nak_out_ = false;
    in_request_.reset();
    tx_.clear();
    tx_sent_ = 0;
    front_partial_ = false;
    abort_in_zlp_ = abort_in_active_ = abort_out_active_ = clear_active_ = false;
}

void GonioSimulator::update(double now) {
    for (int i = 0; i < kGonioAxisCount; ++i) {
        Axis& a = axes_[i];
        if (now < a.end_time()) continue;
        if (a.homing) {
            a.homing = false;
            a.homed = true;
        }
        if (a.limit_hit) {
            a.limit_hit = false;
            a.homed = false;  // a limit switch stop loses the reference
            push_error(104, std::string("Limit switch hit;") + upper(scpi_name(GonioAxis(i))) + " stopped at " +
                                fmt_deg(a.target) + " deg, re-home");
        }
    }
}

void GonioSimulator::push_error(int code, std::string message) {
    if (errors_.size() >= kErrorQueueSize) {
        // SCPI-99 21.8: a full queue replaces its most recent entry with -350.
        errors_.back() = {-350, "Queue overflow"};
        return;
    }
    errors_.push_back({code, std::move(message)});
}

void GonioSimulator::violation(std::string what) { violations_.push_back(std::move(what)); }

void GonioSimulator::log(UsbTransferRecord record) {
    // Bounded for long runs (a capture under umockdev): keep the most recent records.
    constexpr size_t kMaxLog = 1 << 16;
    if (log_.size() >= kMaxLog) log_.erase(log_.begin(), log_.begin() + kMaxLog / 2);
    record.time_s = clock_->now_s();
    log_.push_back(std::move(record));
}

// ---- SCPI ------------------------------------------------------------------------------------

void GonioSimulator::execute(const std::string& text) {
    std::string_view s = text;
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.remove_suffix(1);
    for (std::string_view part : split(s, ';')) {
        part = trim(part);
        if (!part.empty()) execute_one(std::string(part));
    }
}

void GonioSimulator::execute_one(std::string command) {
    const double now = clock_->now_s();
    const size_t space = command.find_first_of(" \t");
    std::string header = upper(command.substr(0, space));
    const std::string args = space == std::string::npos ? std::string() : std::string(trim(command.substr(space)));
    const bool query = !header.empty() && header.back() == '?';
    if (query) {
        header.pop_back();
        if (!output_.empty()) {
            push_error(-410, "Query INTERRUPTED");
            output_.clear();
            front_partial_ = false;
        }
    }
    auto respond = [&](std::string text, double ready = 0) { output_.push_back({std::move(text) + "\n", ready}); };
    auto no_args = [&]() {
        if (args.empty()) return true;
        push_error(-108, "Parameter not allowed;" + command);
        return false;
    };
    const auto undefined = [&]() { push_error(-113, "Undefined header;" + command); };

    if (header.size() > 0 && header[0] == '*') {
        if (header == "*IDN" && query) {
            if (no_args())
                respond(options_.manufacturer + "," + options_.model + "," + descriptors_.serial + "," +
                        options_.firmware);
        } else if (header == "*RST" && !query) {
            if (!no_args()) return;
            for (Axis& a : axes_) {
                a.start = a.target = a.position(now);
                a.t0 = now;
                a.duration = 0;
                if (a.homing) a.homing = false;  // an interrupted homing run leaves the axis un-homed
                a.limit_hit = false;
            }
        } else if (header == "*CLS" && !query) {
            if (no_args()) errors_.clear();
        } else if (header == "*OPC" && query) {
            if (no_args()) respond("1", motion_end_unlocked());
        } else if ((header == "*OPC" || header == "*WAI") && !query) {
            // Commands run to completion as they arrive; motion is overlapped, *OPC? waits for it.
            (void)no_args();
        } else {
            undefined();
        }
        return;
    }

    if (!header.empty() && header[0] == ':') header.erase(0, 1);
    const std::vector<std::string_view> nodes = split(header, ':');
    auto is = [&](std::initializer_list<const char*> path) {
        if (nodes.size() != path.size()) return false;
        size_t i = 0;
        for (const char* m : path)
            if (!match(nodes[i++], m)) return false;
        return true;
    };

    if (query && (is({"SYSTem", "ERRor"}) || is({"SYSTem", "ERRor", "NEXT"}))) {
        if (!no_args()) return;
        if (errors_.empty()) {
            respond("0,\"No error\"");
        } else {
            const GonioSimError e = errors_.front();
            errors_.pop_front();
            respond(std::to_string(e.code) + ",\"" + e.message + "\"");
        }
    } else if (query && is({"SYSTem", "HELP", "HEADers"})) {
        if (no_args()) respond(kHelpHeaders);
    } else if (query && is({"SYSTem", "SEParation"})) {
        if (no_args()) respond(exact_deg(kinematics_.config().min_arm_separation));
    } else if (is({"HOMe"})) {
        if (!no_args()) return;
        if (query) {
            bool all = true;
            for (const Axis& a : axes_) all = all && a.homed;
            respond(all ? "1" : "0");
            return;
        }
        // All axes run to their index switches together; same start time and (for the arms) the
        // same dynamics keep the arm separation monotonic between two valid end points.
        const GonioPose& home = options_.home;
        for (int i = 0; i < kGonioAxisCount; ++i) {
            Axis& a = axes_[i];
            a.start = a.position(now);
            a.target = home[GonioAxis(i)];
            a.t0 = now;
            a.duration = trapezoidal_move_time(a.target - a.start, a.dynamics) + options_.homing_search_s;
            a.homed = false;
            a.homing = true;
            a.limit_hit = false;
        }
    } else if (!query && is({"STOP"})) {
        if (!no_args()) return;
        for (Axis& a : axes_) {
            a.start = a.target = a.position(now);
            a.t0 = now;
            a.duration = 0;
            a.homing = a.limit_hit = false;
        }
    } else if (query && is({"POSition"})) {
        if (!no_args()) return;
        std::string r;
        for (int i = 0; i < kGonioAxisCount; ++i) {
            if (i) r += ",";
            r += axes_[i].homed ? exact_deg(axes_[i].position(now)) : kScpiNan;
        }
        respond(r);
    } else if (query && is({"BUSY"})) {
        if (no_args()) respond(busy_unlocked() ? "1" : "0");
    } else if (is({"SOURce", "SHUTter"})) {
        if (query) {
            if (no_args()) respond(shutter_open_ ? "1" : "0");
            return;
        }
        const std::string a = upper(args);
        if (a == "OPEN" || a == "ON" || a == "1")
            shutter_open_ = true;
        else if (match(a, "CLOSe") || a == "OFF" || a == "0")
            shutter_open_ = false;
        else
            push_error(-224, "Illegal parameter value;expected OPEN or CLOSE, got '" + args + "'");
    } else if (is({"SAMPle", "SLOT"})) {
        if (query) {
            if (no_args()) respond(slot_ == SampleSlot::WhiteReference ? "REF" : "SAMP");
            return;
        }
        const std::string a = upper(args);
        SampleSlot want;
        if (match(a, "SAMPle"))
            want = SampleSlot::Sample;
        else if (match(a, "REFerence"))
            want = SampleSlot::WhiteReference;
        else
            return push_error(-224, "Illegal parameter value;expected SAMPLE or REFERENCE, got '" + args + "'");
        if (now < slot_end_s_) return push_error(105, "Axis busy;the sample changer is moving");
        if (want != slot_) {
            slot_ = want;
            slot_end_s_ = now + options_.slot_change_s;
        }
    } else if (nodes.size() == 2) {
        int axis = -1;
        for (GonioAxis a : kGonioAxes)
            if (match(nodes[0], scpi_name(a))) axis = int(a);
        if (axis < 0) return undefined();
        const Axis& ax = axes_[axis];
        const AxisLimits& lim = kinematics_.config().limits(GonioAxis(axis));
        if (match(nodes[1], "POSition")) {
            if (query) {
                if (no_args()) respond(ax.homed ? exact_deg(ax.position(now)) : kScpiNan);
                return;
            }
            if (args.empty()) return push_error(-109, "Missing parameter;" + command);
            if (args.find(',') != std::string::npos) return push_error(-108, "Parameter not allowed;" + command);
            double deg = 0;
            const auto [p, ec] = std::from_chars(args.data(), args.data() + args.size(), deg);
            if (ec != std::errc() || p != args.data() + args.size())
                return push_error(-104, "Data type error;expected a number of degrees, got '" + args + "'");
            start_move(axis, deg * kRadPerDeg);
        } else if (query && match(nodes[1], "LIMits")) {
            if (no_args()) respond(exact_deg(lim.min) + "," + exact_deg(lim.max));
        } else if (query && match(nodes[1], "VELocity")) {
            if (no_args()) respond(exact_deg(ax.dynamics.max_velocity));
        } else if (query && match(nodes[1], "ACCeleration")) {
            if (no_args()) respond(exact_deg(ax.dynamics.acceleration));
        } else if (query && match(nodes[1], "HOMed")) {
            if (no_args()) respond(ax.homed ? "1" : "0");
        } else {
            undefined();
        }
    } else {
        undefined();
    }
}

bool GonioSimulator::separation_ok_during(int moving_axis, double target, double now, double& worst) const {
    const int light = int(GonioAxis::Light), det = int(GonioAxis::Detector);
    Axis cand = axes_[moving_axis];
    cand.start = cand.position(now);
    cand.target = target;
    cand.t0 = now;
    cand.duration = trapezoidal_move_time(target - cand.start, cand.dynamics);
    const Axis& other = axes_[moving_axis == light ? det : light];
    const double end = std::max(cand.end_time(), other.end_time());
    worst = INFINITY;
    // Sampled along the whole of both trajectories; with equal arm dynamics the minimum is at an
    // end point anyway (the separation changes monotonically), the samples cover retargeting.
    constexpr int kSamples = 512;
    for (int k = 0; k <= kSamples; ++k) {
        const double t = now + (end - now) * k / kSamples;
        const double l = moving_axis == light ? cand.position(t) : other.position(t);
        const double d = moving_axis == light ? other.position(t) : cand.position(t);
        worst = std::min(worst, l - d);
    }
    return worst >= kinematics_.config().min_arm_separation - 1e-12;
}

void GonioSimulator::start_move(int axis, double target) {
    const double now = clock_->now_s();
    Axis& a = axes_[axis];
    const std::string name = upper(scpi_name(GonioAxis(axis)));
    const AxisLimits& lim = kinematics_.config().limits(GonioAxis(axis));
    if (!std::isfinite(target) || std::abs(target) > 720 * kRadPerDeg)
        return push_error(-222, "Data out of range;" + name + " target is not an angle");
    if (!a.homed) return push_error(101, "Axis not homed;" + name + ", send HOMe first");
    if (now < a.end_time()) return push_error(105, "Axis busy;" + name + " is still moving");
    if (!lim.contains(target))
        return push_error(102, "Target beyond travel limit;" + name + " " + fmt_deg(target) + " deg outside [" +
                                   fmt_deg(lim.min) + ", " + fmt_deg(lim.max) + "]");
    const bool arm = axis == int(GonioAxis::Light) || axis == int(GonioAxis::Detector);
    double worst = 0;
    if (arm && !separation_ok_during(axis, target, now, worst))
        return push_error(103, "Arm separation violated;light-detector would reach " + fmt_deg(worst) +
                                   " deg, minimum " + fmt_deg(kinematics_.config().min_arm_separation));
    double actual = target;
    bool limit_hit = false;
    const double from = a.position(now);
    std::uniform_real_distribution<double> u(0, 1);
    if (faults_.fire(SimFault::LimitHit) && target != from) {
        // A limit switch trips part way (a misplaced switch, a cable snag): the axis stops there.
        actual = from + (0.3 + 0.6 * u(rng_)) * (target - from);
        limit_hit = true;
    } else if (faults_.fire(SimFault::LostSteps)) {
        // The stepper loses steps: the encoder (POS?) shows where it really is.
        double err = (0.05 + 0.45 * u(rng_)) * kRadPerDeg * (u(rng_) < 0.5 ? -1 : 1);
        if (axis == int(GonioAxis::Light) && err < 0) err = -err;    // lose steps away from the
        if (axis == int(GonioAxis::Detector) && err > 0) err = -err;  // other arm, not into it
        actual = std::clamp(target + err, lim.min, lim.max);
    }
    a.start = from;
    a.target = actual;
    a.t0 = now;
    a.duration = trapezoidal_move_time(actual - from, a.dynamics);
    a.limit_hit = limit_hit;
    a.homing = false;
}

// ---- USBTMC device side ------------------------------------------------------------------------

UsbTransferStatus GonioSimulator::handle_out_bytes(std::span<const uint8_t> data) {
    out_buffer_.insert(out_buffer_.end(), data.begin(), data.end());
    auto halt = [&](std::string why) {
        violation(std::move(why));
        halted_out_ = true;  // USBTMC: an invalid Bulk-OUT header halts the endpoint
        out_buffer_.clear();
        return UsbTransferStatus::Stall;
    };
    while (out_buffer_.size() >= tmc::kHeaderSize) {
        auto h = tmc::decode_header(out_buffer_);
        if (!h) return halt(h.error().message);
        const uint8_t* b = out_buffer_.data();
        if (h->msg_id == tmc::kDevDepMsgOut) {
            if (h->transfer_size == 0 || h->transfer_size > kMaxOutMessage)
                return halt("DEV_DEP_MSG_OUT TransferSize " + std::to_string(h->transfer_size) + " out of range");
            if ((h->attributes & ~tmc::kAttrEom) != 0 || b[9] != 0 || b[10] != 0 || b[11] != 0)
                violation("DEV_DEP_MSG_OUT reserved bits/bytes not zero: " + tmc::hex_bytes(out_buffer_));
            const size_t total = tmc::kHeaderSize + tmc::padded_size(h->transfer_size);
            if (out_buffer_.size() < total) break;  // the rest comes in the next transfer
            for (size_t i = tmc::kHeaderSize + h->transfer_size; i < total; ++i)
                if (b[i] != 0) violation("DEV_DEP_MSG_OUT alignment byte " + std::to_string(i) + " is not zero");
            if (h->tag == last_out_tag_) violation("bTag " + std::to_string(h->tag) + " repeats the previous one");
            last_out_tag_ = h->tag;
            if (command_buffer_.size() + h->transfer_size > kMaxCommandBytes) {
                push_error(-223, "Too much data;command longer than " + std::to_string(kMaxCommandBytes) + " bytes");
                command_buffer_.clear();
            } else {
                command_buffer_.append(reinterpret_cast<const char*>(b + tmc::kHeaderSize), h->transfer_size);
                if (h->eom()) {
                    const std::string cmd = std::move(command_buffer_);
                    command_buffer_.clear();
                    execute(cmd);
                }
            }
            out_buffer_.erase(out_buffer_.begin(), out_buffer_.begin() + std::ptrdiff_t(total));
        } else if (h->msg_id == tmc::kRequestDevDepMsgIn) {
            if (h->transfer_size == 0) return halt("REQUEST_DEV_DEP_MSG_IN with TransferSize 0");
            if ((h->attributes & ~tmc::kAttrTermCharEnabled) != 0 || b[10] != 0 || b[11] != 0 ||
                (!(h->attributes & tmc::kAttrTermCharEnabled) && b[9] != 0))
                violation("REQUEST_DEV_DEP_MSG_IN reserved bits/bytes not zero: " + tmc::hex_bytes(out_buffer_));
            if (h->tag == last_out_tag_) violation("bTag " + std::to_string(h->tag) + " repeats the previous one");
            last_out_tag_ = h->tag;
            InRequest r;
            r.tag = h->tag;
            r.max_size = h->transfer_size;
            r.term_char_enabled = (h->attributes & tmc::kAttrTermCharEnabled) != 0;
            r.term_char = h->term_char;
            in_request_ = r;
            tx_.clear();  // a new request supersedes a reply the host stopped reading
            tx_sent_ = 0;
            out_buffer_.erase(out_buffer_.begin(), out_buffer_.begin() + tmc::kHeaderSize);
        } else {
            return halt("unknown MsgID " + std::to_string(h->msg_id));
        }
    }
    if (out_buffer_.size() > kMaxOutMessage + tmc::kHeaderSize + 4) return halt("bulk-OUT message too long");
    return UsbTransferStatus::Ok;
}

UsbTransferStatus GonioSimulator::bulk_out(uint8_t endpoint, std::span<const uint8_t> data) {
    std::lock_guard lock(mutex_);
    update(clock_->now_s());
    UsbTransferRecord rec;
    rec.kind = UsbTransferRecord::Kind::BulkOut;
    rec.endpoint = endpoint;
    rec.data.assign(data.begin(), data.end());
    auto finish = [&](UsbTransferStatus s) {
        rec.status = s;
        log(std::move(rec));
        return s;
    };
    if (!connected_) return finish(UsbTransferStatus::NoDevice);
    if (endpoint != kBulkOut) {
        violation("bulk OUT to endpoint " + std::to_string(endpoint));
        return finish(UsbTransferStatus::Stall);
    }
    if (halted_out_) return finish(UsbTransferStatus::Stall);
    if (nak_out_) return finish(UsbTransferStatus::NotReady);  // still NAKing until aborted
    if (faults_.fire(SimFault::StallOut)) {
        halted_out_ = true;
        out_buffer_.clear();
        return finish(UsbTransferStatus::Stall);
    }
    const bool silent = faults_.fire(SimFault::Silent);
    if (silent && out_buffer_.empty() && data.size() >= tmc::kHeaderSize && data[0] == tmc::kDevDepMsgOut) {
        // The device takes the header into its FIFO and then stops accepting packets.
        nak_out_ = true;
        nak_out_tag_ = data[1];
        return finish(UsbTransferStatus::NotReady);
    }
    const UsbTransferStatus s = handle_out_bytes(data);
    if (silent && s == UsbTransferStatus::Ok && in_request_ && data.size() >= 1 && data[0] == tmc::kRequestDevDepMsgIn)
        in_request_->silent = true;
    return finish(s);
}

UsbTransferStatus GonioSimulator::frame_reply(double deadline_s) {
    InRequest& req = *in_request_;
    if (req.silent || output_.empty()) return UsbTransferStatus::NotReady;
    if (output_.front().ready_s > deadline_s) return UsbTransferStatus::NotReady;  // *OPC? still waiting
    clock_->advance_to(output_.front().ready_s);
    update(clock_->now_s());
    if (faults_.fire(SimFault::StallIn)) {
        halted_in_ = true;  // the reply stays queued; clear_halt forgets the request
        return UsbTransferStatus::Stall;
    }
    Response& r = output_.front();
    size_t take = std::min<size_t>(r.text.size(), req.max_size);
    if (req.term_char_enabled) {
        const size_t p = r.text.find(char(req.term_char));
        if (p != std::string::npos && p + 1 < take) take = p + 1;  // the transfer ends at TermChar
    }
    std::vector<uint8_t> payload(r.text.begin(), r.text.begin() + std::ptrdiff_t(take));
    const bool eom = take == r.text.size() && !options_.omit_eom;
    if (take == r.text.size()) {
        output_.pop_front();
        front_partial_ = false;
    } else {
        r.text.erase(0, take);
        front_partial_ = true;
    }

    uint8_t tag = req.tag;
    bool header = true;
    size_t send = payload.size();
    if (faults_.fire(SimFault::WrongTag)) tag = tmc::next_tag(tag);
    if (faults_.fire(SimFault::MissingHeader)) header = false;
    if (faults_.fire(SimFault::ShortRead)) send = payload.size() / 2;  // header claims more than follows
    if (faults_.fire(SimFault::GarbledReply)) {
        std::uniform_int_distribution<size_t> pick(0, payload.size() - 1);
        payload[pick(rng_)] ^= 0x80;
        for (uint8_t& c : payload)
            if (std::uniform_real_distribution<double>(0, 1)(rng_) < 0.2) c ^= 0x80;
    }
    tx_.clear();
    if (header) {
        tx_.resize(tmc::kHeaderSize);
        tmc::encode_dev_dep_msg_in_header(tx_.data(), tag, uint32_t(payload.size()), eom);
    }
    tx_.insert(tx_.end(), payload.begin(), payload.begin() + std::ptrdiff_t(send));
    if (send == payload.size()) tx_.resize(tmc::padded_size(tx_.size()), 0);
    tx_sent_ = 0;
    return UsbTransferStatus::Ok;
}

UsbTransferStatus GonioSimulator::bulk_in(uint8_t endpoint, size_t max_length, double deadline_s,
                                          std::vector<uint8_t>& data) {
    std::lock_guard lock(mutex_);
    update(clock_->now_s());
    data.clear();
    UsbTransferRecord rec;
    rec.kind = UsbTransferRecord::Kind::BulkIn;
    rec.endpoint = endpoint;
    rec.max_length = max_length;
    auto finish = [&](UsbTransferStatus s) {
        rec.status = s;
        if (s == UsbTransferStatus::Ok) rec.data = data;
        log(std::move(rec));
        return s;
    };
    if (!connected_) return finish(UsbTransferStatus::NoDevice);
    if (endpoint == kInterruptIn) return finish(UsbTransferStatus::NotReady);  // no SRQs raised
    if (endpoint != kBulkIn) {
        violation("bulk IN from endpoint " + std::to_string(endpoint));
        return finish(UsbTransferStatus::Stall);
    }
    if (faults_.fire(SimFault::Unplug)) {
        connected_ = false;
        return finish(UsbTransferStatus::NoDevice);
    }
    if (halted_in_) return finish(UsbTransferStatus::Stall);
    if (abort_in_zlp_) {
        abort_in_zlp_ = false;  // the short packet that ends an aborted transfer
        rec.packets = {0};
        return finish(UsbTransferStatus::Ok);
    }
    if (tx_.empty()) {
        if (!in_request_) return finish(UsbTransferStatus::NotReady);  // nothing asked: NAK
        const UsbTransferStatus s = frame_reply(deadline_s);
        if (s != UsbTransferStatus::Ok) return finish(s);
    }
    size_t cap = max_length;
    if (options_.max_transfer_bytes > 0) cap = std::min(cap, options_.max_transfer_bytes);
    const size_t remaining = tx_.size() - tx_sent_;
    const size_t n = std::min(remaining, cap);
    data.assign(tx_.begin() + std::ptrdiff_t(tx_sent_), tx_.begin() + std::ptrdiff_t(tx_sent_ + n));
    for (size_t left = n; left > 0; left -= std::min(left, kMaxPacket)) rec.packets.push_back(std::min(left, kMaxPacket));
    // A transfer that ends exactly on a packet boundary before the host's buffer is full is
    // terminated by a zero-length packet.
    if (n == remaining && n % kMaxPacket == 0 && n < max_length) rec.packets.push_back(0);
    tx_sent_ += n;
    if (tx_sent_ >= tx_.size()) {
        tx_.clear();
        tx_sent_ = 0;
        in_request_.reset();
    }
    return finish(UsbTransferStatus::Ok);
}

UsbTransferStatus GonioSimulator::control(uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                                          size_t max_length, std::vector<uint8_t>& data) {
    std::lock_guard lock(mutex_);
    update(clock_->now_s());
    UsbTransferRecord rec;
    rec.kind = UsbTransferRecord::Kind::Control;
    rec.request_type = request_type;
    rec.request = request;
    rec.value = value;
    rec.index = index;
    rec.max_length = max_length;
    auto finish = [&](UsbTransferStatus s) {
        rec.status = s;
        rec.data = data;
        log(std::move(rec));
        return s;
    };
    if (!connected_) return finish(UsbTransferStatus::NoDevice);
    data.clear();
    auto expect = [&](uint8_t type, uint16_t idx, size_t len) {
        if (request_type == type && index == idx && max_length == len) return true;
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      "class request %u: bmRequestType 0x%02x wIndex 0x%04x wLength %zu, expected 0x%02x 0x%04x %zu",
                      request, request_type, index, max_length, type, idx, len);
        violation(buf);
        return false;
    };
    const uint8_t tag = uint8_t(value & 0xFF);
    switch (request) {
        case tmc::kInitiateAbortBulkIn: {
            if (!expect(tmc::kRequestTypeEndpoint, kBulkIn, tmc::kInitiateAbortLength)) break;
            if (!in_request_ && tx_.empty()) {
                data = {tmc::kStatusFailed, 0};  // nothing in progress: nothing to abort
            } else if (!in_request_ || in_request_->tag != tag) {
                data = {tmc::kStatusTransferNotInProgress, in_request_ ? in_request_->tag : uint8_t(0)};
            } else {
                abort_in_bytes_ = uint32_t(tx_sent_);
                // The reply this request awaited (or what is left of it) goes.
                if (!output_.empty() && (tx_.empty() || front_partial_)) output_.pop_front();
                front_partial_ = false;
                tx_.clear();
                tx_sent_ = 0;
                in_request_.reset();
                abort_in_zlp_ = true;
                abort_in_active_ = true;
                abort_in_checks_ = options_.abort_pending_checks;
                data = {tmc::kStatusSuccess, tag};
            }
            return finish(UsbTransferStatus::Ok);
        }
        case tmc::kCheckAbortBulkInStatus: {
            if (!expect(tmc::kRequestTypeEndpoint, kBulkIn, tmc::kCheckAbortLength)) break;
            data.assign(8, 0);
            if (abort_in_active_ && abort_in_zlp_) {
                data[0] = tmc::kStatusPending;
                data[1] = tmc::kAbortBulkInFifoHasData;  // the host must read the short packet
            } else if (abort_in_active_ && abort_in_checks_ > 0) {
                --abort_in_checks_;
                data[0] = tmc::kStatusPending;
            } else {
                data[0] = tmc::kStatusSuccess;
                tmc::put_u32(data.data() + 4, abort_in_bytes_);
                abort_in_active_ = false;
            }
            return finish(UsbTransferStatus::Ok);
        }
        case tmc::kInitiateAbortBulkOut: {
            if (!expect(tmc::kRequestTypeEndpoint, kBulkOut, tmc::kInitiateAbortLength)) break;
            const bool partial = nak_out_ || !out_buffer_.empty();
            const int partial_tag = nak_out_ ? nak_out_tag_ : (out_buffer_.size() > 1 ? out_buffer_[1] : -1);
            if (partial && partial_tag == tag) {
                nak_out_ = false;
                out_buffer_.clear();
                command_buffer_.clear();
                abort_out_active_ = true;
                abort_out_checks_ = options_.abort_pending_checks;
                data = {tmc::kStatusSuccess, tag};
            } else {
                data = {partial ? tmc::kStatusTransferNotInProgress : tmc::kStatusFailed, 0};
            }
            return finish(UsbTransferStatus::Ok);
        }
        case tmc::kCheckAbortBulkOutStatus: {
            if (!expect(tmc::kRequestTypeEndpoint, kBulkOut, tmc::kCheckAbortLength)) break;
            data.assign(8, 0);
            if (abort_out_active_ && abort_out_checks_ > 0) {
                --abort_out_checks_;
                data[0] = tmc::kStatusPending;
            } else {
                data[0] = tmc::kStatusSuccess;
                abort_out_active_ = false;
            }
            return finish(UsbTransferStatus::Ok);
        }
        case tmc::kInitiateClear: {
            if (!expect(tmc::kRequestTypeInterface, 0, tmc::kInitiateClearLength)) break;
            out_buffer_.clear();
            command_buffer_.clear();
            nak_out_ = false;
            in_request_.reset();
            tx_.clear();
            tx_sent_ = 0;
            output_.clear();
            front_partial_ = false;
            clear_active_ = true;
            data = {tmc::kStatusSuccess};
            return finish(UsbTransferStatus::Ok);
        }
        case tmc::kCheckClearStatus: {
            if (!expect(tmc::kRequestTypeInterface, 0, tmc::kCheckClearLength)) break;
            data = {tmc::kStatusSuccess, 0};
            clear_active_ = false;
            return finish(UsbTransferStatus::Ok);
        }
        case tmc::kGetCapabilities: {
            if (!expect(tmc::kRequestTypeInterface, 0, tmc::kGetCapabilitiesLength)) break;
            data.assign(tmc::kGetCapabilitiesLength, 0);
            data[0] = tmc::kStatusSuccess;
            data[2] = 0x00;  // bcdUSBTMC 1.00
            data[3] = 0x01;
            data[4] = 0x00;  // interface: not talk-only, not listen-only, no indicator pulse
            data[5] = tmc::kCapTermChar;
            data[12] = 0x00;  // bcdUSB488 1.00
            data[13] = 0x01;
            return finish(UsbTransferStatus::Ok);
        }
        default: {
            char buf[96];
            std::snprintf(buf, sizeof buf, "unsupported control request 0x%02x/0x%02x", request_type, request);
            violation(buf);
            break;
        }
    }
    return finish(UsbTransferStatus::Stall);
}

UsbTransferStatus GonioSimulator::clear_halt(uint8_t endpoint) {
    std::lock_guard lock(mutex_);
    UsbTransferRecord rec;
    rec.kind = UsbTransferRecord::Kind::ClearHalt;
    rec.endpoint = endpoint;
    UsbTransferStatus s = UsbTransferStatus::Ok;
    if (!connected_) {
        s = UsbTransferStatus::NoDevice;
    } else if (endpoint == kBulkOut) {
        halted_out_ = false;
        nak_out_ = false;
        out_buffer_.clear();
    } else if (endpoint == kBulkIn) {
        // Resets the data toggle and ends the transfer in progress; a reply not yet framed stays
        // queued for the next REQUEST_DEV_DEP_MSG_IN.
        halted_in_ = false;
        in_request_.reset();
        tx_.clear();
        tx_sent_ = 0;
    } else if (endpoint != kInterruptIn) {
        s = UsbTransferStatus::Stall;
    }
    rec.status = s;
    log(std::move(rec));
    return s;
}

bool GonioSimulator::connected() const {
    std::lock_guard lock(mutex_);
    return connected_;
}

std::optional<DirectionPair<double>> GonioSimulator::sample_geometry() const {
    std::lock_guard lock(mutex_);
    const double now = clock_->now_s();
    if (!shutter_open_ || now < slot_end_s_) return std::nullopt;  // dark, or the changer moving
    GonioPose p;
    for (int i = 0; i < kGonioAxisCount; ++i) {
        const Axis& a = axes_[i];
        if (now < a.end_time()) return std::nullopt;  // moving
        if (!a.homed && !a.homing) return std::nullopt;
        p[GonioAxis(i)] = a.position(now);
    }
    return kinematics_.forward(p);
}

void GonioSimulator::unplug() {
    std::lock_guard lock(mutex_);
    connected_ = false;
}

void GonioSimulator::replug() {
    std::lock_guard lock(mutex_);
    connected_ = true;
    power_on(false);
}

void GonioSimulator::set_faults(std::vector<FaultRule> rules) {
    std::lock_guard lock(mutex_);
    ++fault_sets_;
    faults_ = FaultInjector(std::move(rules), seed_ * kGoldenGamma + uint64_t(fault_sets_));
}

std::vector<UsbTransferRecord> GonioSimulator::transfer_log() const {
    std::lock_guard lock(mutex_);
    return log_;
}

void GonioSimulator::clear_transfer_log() {
    std::lock_guard lock(mutex_);
    log_.clear();
}

std::vector<std::string> GonioSimulator::protocol_violations() const {
    std::lock_guard lock(mutex_);
    return violations_;
}

std::vector<GonioSimError> GonioSimulator::error_queue() const {
    std::lock_guard lock(mutex_);
    return {errors_.begin(), errors_.end()};
}

GonioPose GonioSimulator::true_pose() const {
    std::lock_guard lock(mutex_);
    GonioPose p;
    for (int i = 0; i < kGonioAxisCount; ++i) p[GonioAxis(i)] = axes_[i].position(clock_->now_s());
    return p;
}

bool GonioSimulator::homed() const {
    std::lock_guard lock(mutex_);
    const double now = clock_->now_s();
    for (const Axis& a : axes_)
        if (!(a.homed || (a.homing && now >= a.end_time())) || (a.limit_hit && now >= a.end_time())) return false;
    return true;
}

bool GonioSimulator::busy() const {
    std::lock_guard lock(mutex_);
    return busy_unlocked();
}

double GonioSimulator::motion_end_time_s() const {
    std::lock_guard lock(mutex_);
    return motion_end_unlocked();
}

SampleSlot GonioSimulator::target() const {
    std::lock_guard lock(mutex_);
    return slot_;
}

bool GonioSimulator::shutter_open() const {
    std::lock_guard lock(mutex_);
    return shutter_open_;
}

bool GonioSimulator::busy_unlocked() const {
    const double now = clock_->now_s();
    if (now < slot_end_s_) return true;
    for (const Axis& a : axes_)
        if (now < a.end_time()) return true;
    return false;
}

double GonioSimulator::motion_end_unlocked() const {
    double end = std::max(clock_->now_s(), slot_end_s_);
    for (const Axis& a : axes_) end = std::max(end, a.end_time());
    return end;
}

}  // namespace brdfkit
