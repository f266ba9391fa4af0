// gonio_sim.cpp — the simulated gonioreflectometer (gonio_sim.h): construction (USB descriptors,
// axis dynamics, the power-up pose), power cycles, the SCPI error queue and the test hooks. The
// SCPI commands are gonio_sim_scpi.cpp's, the USBTMC framing gonio_sim_usbtmc.cpp's, the motion
// gonio_sim_motion.cpp's.
#include <brdfkit/acquisition/device_ids.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/hash.h>

#include "gonio_sim_internal.h"

#include <algorithm>
#include <cmath>

namespace brdfkit {

using internal::gonio_sim::kBulkIn;
using internal::gonio_sim::kBulkOut;
using internal::gonio_sim::kInterruptIn;
using internal::gonio_sim::kMaxPacket;

namespace {

constexpr size_t kErrorQueueSize = 16;

}  // namespace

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
    abort_in_zlp_ = abort_in_active_ = abort_out_active_ = false;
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

SampleSlot GonioSimulator::target() const {
    std::lock_guard lock(mutex_);
    return slot_;
}

bool GonioSimulator::shutter_open() const {
    std::lock_guard lock(mutex_);
    return shutter_open_;
}

}  // namespace brdfkit
