// gonio_sim.h — a simulated gonioreflectometer motion controller: a USB device (USBTMC
// interface, VID:PID 1209:b0a1) that speaks SCPI, moves four axes with acceleration-limited
// profiles on a virtual clock, and injects the faults of docs/gonio.md's fault menu. It implements
// UsbDeviceModel, so the same driver (gonio.h) talks to it through open_simulated_transport()
// in process or through the real libusb path under umockdev; and GeometrySource, so the camera
// simulator can ask where the arms are.
//
// Usage:
//     auto clock = std::make_shared<VirtualClock>();
//     auto sim = std::make_shared<GonioSimulator>(clock, "GONIO-0001", /*seed=*/7);
//     auto gonio = Gonio::open(*open_simulated_transport(sim));
//     sim->set_faults(*parse_fault_rules("stall-in@3,unplug:0.001"));
//     sim->unplug();  sim->replug();   // power cycle: homing required again
//
// The device (docs/gonio.md has the full command list):
//   * USB: interface 0, class 0xFE/0x03/0x01 (USBTMC, USB488), bulk-OUT 0x01, bulk-IN 0x82,
//     interrupt-IN 0x83 (declared, unused), max packet 512. Parses the host's headers strictly
//     (MsgID, bTag ≠ 0, ~bTag, reserved bytes, TransferSize, zero padding): a bad header stalls
//     bulk-OUT, as USBTMC requires, and is recorded in protocol_violations().
//   * Replies: DEV_DEP_MSG_IN with the request's bTag, at most the requested TransferSize per
//     message (EOM only on the last), padded to 4 bytes, sent as max-packet-size packets ending
//     with a short (or zero-length) packet; the transfer log records the packet split.
//   * Class requests: INITIATE/CHECK_ABORT_BULK_OUT/IN (PENDING then SUCCESS; bulk-IN abort queues
//     a zero-length packet the host must drain), INITIATE_CLEAR/CHECK_CLEAR_STATUS,
//     GET_CAPABILITIES (TermChar supported). Unknown requests stall the control pipe.
//   * SCPI: *IDN?, *RST, *CLS, *OPC?, *WAI, SYSTem:ERRor[:NEXT]?, SYSTem:HELP:HEADers?,
//     SYSTem:SEParation?, HOMe, HOMe?, STOP, POSition?, BUSY?, SOURce:SHUTter OPEN|CLOSe (the
//     lamp shutter, closed at power-up; SOURce:SHUTter? answers 1/0), SAMPle:SLOT SAMPle|REFerence
//     (a two-position changer that puts the sample or the white reference tile in the beam,
//     slot_change_s per change, counted by BUSY? and *OPC?; SAMPle:SLOT? answers SAMP/REF), and
//     per axis (LIGHt, DETector,
//     TILT, ROTation) :POSition <deg>, :POSition?, :LIMits?, :VELocity?, :ACCeleration?, :HOMed?.
//     Error queue (16 entries, -350 on overflow) with SCPI numbers (-113 undefined header, -222
//     data out of range, ...) and device errors 101 not homed, 102 beyond travel, 103 arm
//     separation, 104 limit switch hit, 105 axis busy.
//   * Time: each axis moves on a trapezoidal profile (AxisDynamics); *OPC? is answered when all
//     motion has finished — the simulator runs the clock forward within the host's bulk-IN
//     deadline, or answers NotReady (the host times out) when the move takes longer.
//   * Power-up and replug: axes are where they were (a seeded random pose at first power-up) but
//     the controller does not know it: moves are refused (101) until HOMe.
//
// Fault menu (FaultInjector opportunities, counted per kind):
//   stall-in      each bulk-IN reply start: the endpoint halts (reply kept until clear_halt)
//   stall-out     each bulk-OUT transfer: the endpoint halts, the message is dropped
//   silent        each bulk-OUT transfer: a DEV_DEP_MSG_OUT is NAKed (host bulk-OUT times out);
//                 a REQUEST_DEV_DEP_MSG_IN is accepted but never answered (host bulk-IN times out)
//   unplug        each bulk-IN transfer: the device vanishes mid-transfer until replug()
//   missing-header / short-read / wrong-tag / garbled-reply: each reply framed
//   limit-hit     each accepted axis move: stops at a limit switch part way (104, axis un-homed)
//   lost-steps    each accepted axis move: ends 0.05°–0.5° off target, silently (POS? shows it)
//
// Thread-safety: every public method locks one mutex, so a umockdev worker thread and the test
// thread may call it concurrently. Deterministic for a seed.
#pragma once
#include <brdfkit/acquisition/gonio_kinematics.h>
#include <brdfkit/acquisition/sim_bench.h>
#include <brdfkit/acquisition/sim_faults.h>
#include <brdfkit/acquisition/usb_device_model.h>
#include <brdfkit/core/angles.h>

#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace brdfkit {

struct GonioSimOptions {
    GonioKinematicsConfig kinematics;
    // Both arms share one set of dynamics: then a simultaneous two-arm move changes their
    // separation monotonically, so checking its ends suffices (the simulator still samples it).
    AxisDynamics arm{30 * kRadPerDeg, 60 * kRadPerDeg};       // 30°/s, 60°/s²
    AxisDynamics tilt{20 * kRadPerDeg, 40 * kRadPerDeg};      // 20°/s, 40°/s²
    AxisDynamics rotation{45 * kRadPerDeg, 90 * kRadPerDeg};  // 45°/s, 90°/s²
    GonioPose home{20 * kRadPerDeg, -20 * kRadPerDeg, 0, 0};  // where the home switches are
    double homing_search_s = 0.5;                           // extra time to find each index mark
    double slot_change_s = 2.0;  // the sample changer's travel between the sample and the white tile

    // Real-device quirks the host must tolerate:
    size_t max_transfer_bytes = 0;  // > 0: no bulk-IN transfer carries more (63 mimics some devices)
    bool omit_eom = false;          // never set EOM in replies
    int abort_pending_checks = 1;   // CHECK_ABORT_* answers PENDING this often after the drain

    std::string manufacturer = "brdfkit";
    std::string model = "GONIO-SIM-4";
    std::string firmware = "1.0.0";
};

// One transfer as the simulator saw it (for byte-level tests).
struct UsbTransferRecord {
    enum class Kind { BulkOut, BulkIn, Control, ClearHalt };
    Kind kind = Kind::BulkOut;
    uint8_t endpoint = 0;
    uint8_t request_type = 0, request = 0;  // control only
    uint16_t value = 0, index = 0;          // control only
    size_t max_length = 0;                  // bulk-IN / control IN: what the host asked for
    std::vector<uint8_t> data;              // host → device (OUT) or device → host (IN)
    std::vector<size_t> packets;            // bulk-IN: the packet sizes the data went out in
    UsbTransferStatus status = UsbTransferStatus::Ok;
    double time_s = 0;
};

// A SCPI error as queued by the device.
struct GonioSimError {
    int code = 0;
    std::string message;
};

class GonioSimulator : public UsbDeviceModel, public GeometrySource {
  public:
    // `clock` is shared with the other simulated instruments; `seed` drives the power-up pose
    // and the fault streams.
    GonioSimulator(std::shared_ptr<VirtualClock> clock, std::string serial = "GONIO-0001", uint64_t seed = 1,
                   GonioSimOptions options = {});
    ~GonioSimulator() override;

    // UsbDeviceModel
    const UsbDescriptors& descriptors() const override { return descriptors_; }
    UsbTransferStatus bulk_out(uint8_t endpoint, std::span<const uint8_t> data) override;
    UsbTransferStatus bulk_in(uint8_t endpoint, size_t max_length, double deadline_s,
                              std::vector<uint8_t>& data) override;
    UsbTransferStatus control(uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                              size_t max_length, std::vector<uint8_t>& data) override;
    UsbTransferStatus clear_halt(uint8_t endpoint) override;
    bool connected() const override;
    VirtualClock& clock() override { return *clock_; }

    // GeometrySource: forward kinematics of the true pose; nothing while moving, not homed, with
    // the shutter closed or while the sample changer moves.
    std::optional<DirectionPair<double>> sample_geometry() const override;
    SampleSlot target() const override;  // what the changer has in the beam
    bool shutter_open() const;

    // ---- test hooks ----
    void unplug();   // connected() false; every transfer answers NoDevice
    void replug();   // power cycle: connected again, buffers and errors cleared, homing required
    // Replaces the fault rules (seeded from the constructor's seed and the call count).
    void set_faults(std::vector<FaultRule> rules);
    const FaultInjector& faults() const { return faults_; }

    // Every transfer since the last clear (the most recent 32768–65536 once it grows past 65536).
    std::vector<UsbTransferRecord> transfer_log() const;
    void clear_transfer_log();
    // Host mistakes seen (bad headers, repeated bTag, non-zero padding, wrong wLength, ...).
    std::vector<std::string> protocol_violations() const;

    GonioPose true_pose() const;   // where the axes physically are now, radians
    bool homed() const;            // all axes homed
    bool busy() const;             // any axis moving now
    const GonioKinematics& kinematics() const { return kinematics_; }
    const GonioSimOptions& options() const { return options_; }

  private:
    struct Axis {
        AxisDynamics dynamics;
        double start = 0, target = 0, t0 = 0, duration = 0;  // current/last move, radians / s
        bool homed = false;
        bool homing = false;               // this move is a homing run
        bool limit_hit = false;            // this move stops at a limit switch (error at its end)
        double position(double t) const;
        double end_time() const { return t0 + duration; }
    };
    struct Response {
        std::string text;
        double ready_s = 0;  // deferred (*OPC?): not before this virtual time
    };

    struct Scpi;          // one SCPI command and its handlers (gonio_sim_scpi.cpp)
    struct ClassRequest;  // the USBTMC class requests (gonio_sim_usbtmc.cpp)

    // All private helpers expect mutex_ held.
    void power_on(bool first);
    void update(double now);
    void push_error(int code, std::string message);
    void execute(const std::string& command);
    void execute_one(std::string command);
    void start_move(int axis, double target_rad);
    bool separation_ok_during(int moving_axis, double target, double now, double& worst) const;
    UsbTransferStatus handle_out_bytes(std::span<const uint8_t> data);
    UsbTransferStatus frame_reply(double deadline_s);
    void violation(std::string what);
    void log(UsbTransferRecord record);
    std::string describe() const;
    bool busy_unlocked() const;
    double motion_end_unlocked() const;

    std::shared_ptr<VirtualClock> clock_;
    GonioSimOptions options_;
    GonioKinematics kinematics_;
    UsbDescriptors descriptors_;
    uint64_t seed_;
    mutable std::mutex mutex_;
    FaultInjector faults_;
    int fault_sets_ = 0;
    std::mt19937_64 rng_;

    bool connected_ = true;
    Axis axes_[kGonioAxisCount];
    bool shutter_open_ = false;
    SampleSlot slot_ = SampleSlot::Sample;
    double slot_end_s_ = 0;  // the changer moves until this virtual time
    std::deque<GonioSimError> errors_;
    std::deque<Response> output_;

    // USBTMC state.
    bool halted_out_ = false, halted_in_ = false;
    std::vector<uint8_t> out_buffer_;      // bytes of an incomplete bulk-OUT message
    std::string command_buffer_;           // DEV_DEP_MSG_OUT payloads until EOM
    int last_out_tag_ = -1;
    bool nak_out_ = false;                 // a silent fault: the current OUT message is NAKed
    int nak_out_tag_ = -1;
    struct InRequest {
        uint8_t tag = 0;
        uint32_t max_size = 0;
        bool term_char_enabled = false;
        uint8_t term_char = 0;
        bool silent = false;  // never answered
    };
    std::optional<InRequest> in_request_;  // REQUEST_DEV_DEP_MSG_IN awaiting its reply
    std::vector<uint8_t> tx_;              // framed reply bytes not yet sent
    size_t tx_sent_ = 0;
    bool front_partial_ = false;           // output_.front() is a reply already partly sent
    bool abort_in_zlp_ = false;            // after INITIATE_ABORT_BULK_IN: a ZLP to drain
    bool abort_in_active_ = false;
    int abort_in_checks_ = 0;
    uint32_t abort_in_bytes_ = 0;
    bool abort_out_active_ = false;
    int abort_out_checks_ = 0;

    std::vector<UsbTransferRecord> log_;
    std::vector<std::string> violations_;
};

}  // namespace brdfkit
