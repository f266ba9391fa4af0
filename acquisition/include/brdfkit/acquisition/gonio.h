// gonio.h — the gonioreflectometer driver: SCPI text over USBTMC bulk framing (docs/gonio.md)
// on any Transport — libusb (real hardware, umockdev) or the in-process simulator — plus the
// high-level moves a capture needs (home, move to a pose, move to a sample-frame geometry).
//
// Wire protocol, as the Linux usbtmc driver speaks it:
//   * every command is one DEV_DEP_MSG_OUT (12-byte header, bTag 1..255 never 0 and never the
//     previous one, payload "COMMAND\n" zero-padded to 4 bytes, EOM set);
//   * a query then sends REQUEST_DEV_DEP_MSG_IN (TransferSize = options.request_size, TermChar
//     '\n' when GET_CAPABILITIES says the device supports it) and reads bulk-IN until the header's
//     TransferSize bytes have arrived, then repeats for the next part until EOM. It tolerates the
//     quirks of real instruments: the header only in the first transfer of a long reply, devices
//     that deliver at most 63 bytes per transfer, and a missing EOM bit when the reply is shorter
//     than asked for and ends in '\n'. Replies over options.max_reply_bytes are refused.
//   * a bulk-IN timeout is recovered as the kernel does: INITIATE_ABORT_BULK_IN (wValue = bTag),
//     drain bulk-IN until a short packet, then CHECK_ABORT_BULK_IN_STATUS while PENDING (draining
//     again when the device says its FIFO has data); a bulk-OUT timeout by INITIATE_ABORT_BULK_OUT,
//     CHECK_ABORT_BULK_OUT_STATUS every 50 ms while PENDING, then clear halt on bulk-OUT. The same
//     abort resynchronises the pipe after a malformed reply. A stall (Transfer error) is cleared
//     with clear_halt and the message retried, at most options.stall_retries times.
//   * NotConnected (unplug) marks the driver dead: every later call fails with NotConnected; drop
//     it, re-open a transport by VID:PID and serial, open a new Gonio and home() again.
//
// Errors (Result codes; messages start with Transport::describe()): Timeout, Protocol (malformed
// reply: wrong bTag, missing header, short read, non-text bytes, unparseable answer), Transfer
// (stall that would not clear), NotConnected, LimitExceeded (reply too long), InvalidArgument
// (the device or the kinematics refused a move: travel limit, arm separation, not homed — the
// message quotes the device's SYST:ERR? entries), MechanicalFault (after a move a limit switch
// tripped or an axis ended off target, i.e. lost steps; homing did not finish; the shutter or the
// sample changer did not reach its position: re-home).
//
// SCPI command set and error numbers: docs/gonio.md and gonio_sim.h.
#pragma once
#include <brdfkit/acquisition/gonio_kinematics.h>
#include <brdfkit/acquisition/transport.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/result.h>

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

// *IDN? split into its four fields.
struct GonioIdentity {
    std::string manufacturer, model, serial, firmware;
    std::string to_string() const;  // "brdfkit GONIO-SIM-4 serial GONIO-0001 firmware 1.0.0"
};

// One SYST:ERR? entry: SCPI number (negative: standard, positive: device-specific) and text.
struct ScpiError {
    int code = 0;
    std::string message;
    std::string to_string() const;  // "-222,\"Data out of range;...\""
};

// What GET_CAPABILITIES reported at open.
struct UsbtmcCapabilities {
    uint16_t bcd_usbtmc = 0;
    uint8_t interface_capabilities = 0, device_capabilities = 0;
    bool term_char = false;  // device honours TermChar
    bool usb488 = false;     // USB488 subclass fields present (bcdUSB488 != 0)
};

struct GonioOptions {
    TimeoutPolicy timeouts;               // per-transfer timeouts (default 5000 ms, floor 100, cap 30000)
    int stall_retries = 1;                // clear halt and retry this often per transfer
    uint32_t request_size = 1024;         // TransferSize of each REQUEST_DEV_DEP_MSG_IN
    size_t max_reply_bytes = 65536;       // longer replies are refused (LimitExceeded)
    int max_abort_polls = 100;            // bound on CHECK_ABORT_* polls and drain reads
    double position_tolerance = 0.01 * kRadPerDeg;  // |position − target| after a move, radians
    double motion_timeout_margin = 1.5;   // wait for *OPC? this many times the expected move time
    int motion_timeout_extra_ms = 1000;   // ... plus this
    int homing_timeout_ms = 30000;        // homing from an unknown pose
    uint8_t interface_number = 0;
    uint8_t bulk_out_endpoint = 0x01;
    uint8_t bulk_in_endpoint = 0x82;
    GonioKinematicsConfig kinematics;     // the machine's geometry (matches the device's LIM?)
    // Waits between CHECK_ABORT_BULK_OUT_STATUS polls; default sleeps in real time. Tests on the
    // simulator pass one that advances the virtual clock instead.
    std::function<void(int ms)> sleep_ms;
};

class Gonio {
  public:
    // Takes the transport, issues GET_CAPABILITIES. Errors: those of the transport; Protocol if
    // the device answers the request malformed or not SUCCESS.
    [[nodiscard]] static Result<Gonio> open(std::unique_ptr<Transport> transport, GonioOptions options = {});

    Gonio(Gonio&&) noexcept;
    Gonio& operator=(Gonio&&) noexcept;
    ~Gonio();

    // ---- SCPI ----
    // Sends `command` (without the '\n'; ASCII, ≤ 4096 bytes) as one DEV_DEP_MSG_OUT.
    [[nodiscard]] Result<void> write(std::string_view command);
    // write() then read the reply (without its trailing '\n'). timeout_ms ≤ 0: the policy's
    // default. On a timeout the bulk-IN transfer is aborted and drained, and the message quotes
    // the device's error queue (a query the device rejected is never answered).
    [[nodiscard]] Result<std::string> query(std::string_view command, int timeout_ms = 0);

    [[nodiscard]] Result<GonioIdentity> identify();             // *IDN?
    [[nodiscard]] Result<void> reset();                         // *RST: stops motion, keeps homing
    [[nodiscard]] Result<void> wait_complete(int timeout_ms);   // *OPC?: returns when motion is done
    [[nodiscard]] Result<std::vector<ScpiError>> errors();      // SYST:ERR? until 0,"No error"

    // ---- motion ----
    // HOMe, wait (options.homing_timeout_ms), verify HOMe? = 1 (MechanicalFault when it is not).
    [[nodiscard]] Result<void> home();
    [[nodiscard]] Result<bool> homed();
    [[nodiscard]] Result<bool> busy();                          // BUSY?
    // POS?; fails with InvalidArgument when an axis is not homed (the device reports NaN).
    [[nodiscard]] Result<GonioPose> position();
    // Per-axis absolute moves (only the axes that change, the arms ordered so that every
    // intermediate state keeps the separation), then *OPC? with a timeout from the trapezoidal
    // move time, then SYST:ERR? and POS? to verify. A refused command stops all axes and fails
    // with InvalidArgument quoting the device's errors; a limit-switch stop or lost steps fail
    // with MechanicalFault. The pose is not pre-checked here: the device is the authority on its limits.
    [[nodiscard]] Result<void> move_to(const GonioPose& pose);
    // Inverse kinematics (refusing unreachable geometry — separation zone, horizon, travel — with
    // InvalidArgument before anything moves), then move_to. Isotropic mode keeps the sample
    // rotation where it is. Returns the pose reached.
    [[nodiscard]] Result<GonioPose> move_to_geometry(const DirectionPair<double>& sample_frame_dirs,
                                                     AzimuthMode mode = AzimuthMode::Isotropic);

    // ---- light and sample changer ----
    // The lamp shutter (closed at power-up): closed for dark frames. Verified by SOUR:SHUT?
    // (MechanicalFault when it did not move).
    [[nodiscard]] Result<void> set_shutter(bool open);
    [[nodiscard]] Result<bool> shutter_open();
    // Puts the sample or the white reference tile in the beam and waits for the changer
    // (MechanicalFault when it did not get there).
    [[nodiscard]] Result<void> select_slot(SampleSlot slot);
    [[nodiscard]] Result<SampleSlot> slot();

    const UsbtmcCapabilities& capabilities() const { return capabilities_; }
    const GonioKinematics& kinematics() const { return kinematics_; }
    // False once the device was reported unplugged (or the transport closed).
    bool connected() const { return !dead_; }
    std::string describe() const;
    // Closes the transport; later calls fail with NotConnected.
    void close();

  private:
    Gonio(std::unique_ptr<Transport> transport, GonioOptions options);

    [[nodiscard]] Result<void> get_capabilities();
    // Sends one bulk-OUT message built for a fresh bTag (rebuilt with a new tag on a stall retry).
    [[nodiscard]] Result<void> send_message(const std::function<std::vector<uint8_t>(uint8_t tag)>& build,
                                            std::string_view what, int timeout_ms, uint8_t* tag_used);
    [[nodiscard]] Result<void> send_command(std::string_view command, int timeout_ms);
    [[nodiscard]] Result<std::string> read_reply(std::string_view command, int timeout_ms);
    // One DEV_DEP_MSG_IN of a reply, appended to `reply`: its TransferSize and whether it ends
    // the reply (EOM).
    struct ReplyPart {
        size_t size = 0;
        bool eom = false;
    };
    [[nodiscard]] Result<ReplyPart> read_reply_part(std::string_view command, const std::string& what,
                                                    int timeout_ms, std::vector<uint8_t>& buf, std::string& reply);
    // Sends REQUEST_DEV_DEP_MSG_IN and reads the first transfer of the answer into `buf` (a stall
    // is cleared and the request sent again; a timeout aborts and drains bulk-IN).
    [[nodiscard]] Result<size_t> request_reply(std::string_view command, const std::string& what, int timeout_ms,
                                               std::vector<uint8_t>& buf, uint8_t& tag);
    // After a malformed reply: aborts whatever the device still holds so the next query starts
    // clean, and returns `e` (or the unplug met during the abort, the only failure that matters).
    Error resync_after(uint8_t tag, Error e);
    [[nodiscard]] Result<std::string> query_raw(std::string_view command, int timeout_ms, bool explain_timeout);
    [[nodiscard]] Result<void> abort_bulk_in(uint8_t tag);
    [[nodiscard]] Result<void> abort_bulk_out(uint8_t tag);
    [[nodiscard]] Result<size_t> control_in(uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                                            std::span<uint8_t> data);
    [[nodiscard]] Result<void> load_dynamics();
    [[nodiscard]] Result<void> check_refusals(std::string_view what);
    uint8_t next_tag();
    int timeout(int requested_ms) const;
    Error fail(Error e);
    std::string error_queue_text();

    std::unique_ptr<Transport> transport_;
    GonioOptions options_;
    GonioKinematics kinematics_;
    UsbtmcCapabilities capabilities_;
    uint8_t last_tag_ = 0;
    bool dead_ = false;
    std::optional<std::array<AxisDynamics, 4>> dynamics_;  // from the device's VEL?/ACC?
};

// Parses "*IDN?" replies ("maker,model,serial,firmware"). Errors: Protocol.
[[nodiscard]] Result<GonioIdentity> parse_identity(std::string_view reply);
// Parses a SYST:ERR? reply ("-113,\"Undefined header\""). Errors: Protocol.
[[nodiscard]] Result<ScpiError> parse_scpi_error(std::string_view reply);

}  // namespace brdfkit
