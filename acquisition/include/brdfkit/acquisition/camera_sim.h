// camera_sim.h — a simulated USB3 Vision camera (docs/camera.md): the device side of GenCP
// over bulk (strict parsing, PENDING_ACK for slow operations), the ABRM/SBRM/SIRM bootstrap, the
// feature registers of docs/camera.md, a manifest table publishing a GenICam XML that describes
// them by their SFNC names (acquisition/genicam/brdfkit-u3v-sim.xml, embedded at build time; a
// GenICam host such as Aravis drives the simulator through it, docs/camera.md "GenICam XML"),
// and a stream interface that sends leader/payload/trailer transfers split to the host's SIRM
// transfer sizes.
//
// What it images: a sample lit by a collimated beam (LightSource) seen through a lens (Optics)
// by an EMVA 1288 sensor (SensorModel). The sample's BRDF is the ground truth (any spec
// open_brdf_source accepts: a .bkt table, a MERL file, "analytic:NAME"); the geometry comes from
// a GeometrySource (the simulated gonio) or, without one, a fixed geometry settable for tests.
// Radiance of the lit spot L = f(ωi, ωo) · E · cos θi; photons per pixel per second
// = L · G with G = π · A_pixel · τ / (4 N² (1 + m)²) (image-side irradiance of an extended
// Lambertian-equivalent source through an f/N lens at magnification m, lens transmission τ).
// The beam's footprint on the sample is the ellipse where a cylinder of the beam's diameter
// along ωi cuts the sample plane (it grows as 1/cos θi); pixels whose line of sight misses it see
// black. While the GeometrySource has no geometry (arms moving), the spot is not imaged.
//
// Time runs on the shared VirtualClock: each frame takes exposure + readout (height × line time);
// frames are produced when the host reads the stream (host-paced, no dropped frames). The
// filter wheel turns 150 ms per slot (PENDING_ACK). The sensor warms while acquiring, first
// order: T → ambient + self_heating_c with time constant thermal_time_constant_s, cooling back
// to ambient when stopped. Dark current doubles every dark_doubling_c.
//
// Deterministic for a seed: the DSNU/PRNU maps come from the seed, each frame's noise from
// (seed, block id). All public methods are thread-safe (the umockdev bridge calls from its own
// thread).
#pragma once
#include <brdfkit/acquisition/sim_bench.h>
#include <brdfkit/acquisition/sim_faults.h>
#include <brdfkit/acquisition/usb_device_model.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/brdf_source.h>

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace brdfkit {

// EMVA 1288 sensor parameters (defaults: a Sony IMX250-class 12-bit global-shutter sensor,
// docs/camera.md, "Sensor model"). Filters index: 0 clear, 1 red, 2 green, 3 blue.
struct SensorModel {
    int width = 640, height = 480;         // pixels
    double pixel_pitch_um = 3.45;
    std::array<double, 4> quantum_efficiency{0.65, 0.55, 0.70, 0.60};  // effective QE per filter band
    double full_well_e = 10500;            // electrons; clip before the ADC
    double read_noise_e = 2.0;             // σ of the temporal dark noise besides dark shot noise, e⁻
    double dark_current_e_per_s = 3.0;     // at dark_reference_temperature_c, mean over pixels
    double dark_reference_temperature_c = 25;
    double dark_doubling_c = 8;            // dark current doubles every this many °C
    double dsnu_e = 1.0;                   // σ of the fixed per-pixel dark offset map, e⁻
    double prnu = 0.01;                    // σ of the fixed per-pixel relative response map
    double system_gain_dn_per_e = 0.36;    // K at 0 dB, 12-bit DN per electron
    double black_offset_dn = 64;           // 12-bit DN added after quantisation
    int adc_bits = 12;                     // clip to 2^bits − 1 (Mono16 = value << 4)
    double line_time_us = 10;              // readout: height × line time after the exposure
    double ambient_temperature_c = 25;
    double self_heating_c = 6;             // steady-state rise while acquiring
    double thermal_time_constant_s = 300;

    // Mean dark current at `temperature_c`, e⁻/s.
    double dark_current_at(double temperature_c) const;
    // K at `gain_db`: system_gain · 10^(gain_db / 20).
    double system_gain_at(double gain_db) const;
    double adc_max() const;  // 2^bits − 1
};

// A collimated beam: irradiance on a surface perpendicular to the beam, per filter band, at the
// band's effective wavelength (photons/s/m² = E · λ / (h c)).
struct LightSource {
    std::array<double, 4> irradiance_w_m2{30, 10, 10, 10};       // clear, red, green, blue
    std::array<double, 4> wavelength_nm{550, 620, 530, 465};
    double beam_diameter_mm = 2.0;

    double photon_irradiance(int filter) const;  // photons / s / m²
};

struct Optics {
    double f_number = 8;
    double magnification = 0.5;   // image size / object size
    double transmission = 0.9;

    // G = π A_pixel τ / (4 N² (1 + m)²), m²·sr: photons per pixel per second = L_photon · G.
    double pixel_etendue_m2_sr(double pixel_pitch_um) const;
};

struct CameraSimConfig {
    SensorModel sensor;
    LightSource light;
    Optics optics;
    int max_device_response_ms = 50;  // ABRM MaxDeviceResponseTime
    double command_time_s = 200e-6;   // time to execute a register access
    double filter_slot_time_s = 0.150;  // filter wheel, per slot (shortest way round)
    uint32_t max_command_transfer = 1024, max_ack_transfer = 1024;  // SBRM, bytes with header
    // The white reference tile the gonio's sample changer can put in the beam: Lambertian,
    // spectrally flat, with this reflectance (a Spectralon standard: 0.99).
    double white_reference_reflectance = 0.99;
};

// One transfer as the simulator saw it (for byte-level tests).
struct SimTransfer {
    double time_s = 0;
    uint8_t endpoint = 0;            // 0x01 OUT, 0x81/0x83 IN
    UsbTransferStatus status = UsbTransferStatus::Ok;
    size_t length = 0;               // bytes transferred
    std::vector<uint8_t> head;       // the first ≤ 64 bytes
};

// One exposure asked of the sensor by a camera front end other than the simulator's own U3V
// interface (the Aravis fake GigE Vision camera, camera_aravis.h), with the settings that front
// end's registers hold.
struct SensorExposure {
    double exposure_us = 10000;
    double gain_db = 0;
    int filter = 0;  // 0 clear, 1 red, 2 green, 3 blue
    int width = 0, height = 0, offset_x = 0, offset_y = 0;
};

class CameraSimulator final : public UsbDeviceModel {
  public:
    // `ground_truth` as for open_brdf_source. `geometry` may be null: the fixed geometry is used
    // (default ωi at 45° in the xz plane, ωo along the normal). Errors: those of open_brdf_source;
    // InvalidArgument for a config outside its domain (sizes, positive optics, QE in (0, 1]).
    [[nodiscard]] static Result<std::shared_ptr<CameraSimulator>> create(
        std::shared_ptr<VirtualClock> clock, std::string serial, uint64_t seed, const std::string& ground_truth,
        std::shared_ptr<const GeometrySource> geometry = nullptr, CameraSimConfig config = {});

    CameraSimulator(std::shared_ptr<VirtualClock> clock, std::string serial, uint64_t seed,
                    std::unique_ptr<BrdfSource> ground_truth, std::shared_ptr<const GeometrySource> geometry,
                    CameraSimConfig config);
    ~CameraSimulator() override;

    // --- UsbDeviceModel ------------------------------------------------------------------------
    const UsbDescriptors& descriptors() const override;
    UsbTransferStatus bulk_out(uint8_t endpoint, std::span<const uint8_t> data) override;
    UsbTransferStatus bulk_in(uint8_t endpoint, size_t max_length, double deadline_s,
                              std::vector<uint8_t>& data) override;
    // No vendor or class requests: every control transfer stalls, as a device does for
    // requests it does not support.
    UsbTransferStatus control(uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                              size_t max_length, std::vector<uint8_t>& data) override;
    UsbTransferStatus clear_halt(uint8_t endpoint) override;
    bool connected() const override;
    VirtualClock& clock() override;

    // --- test hooks ----------------------------------------------------------------------------
    // The device disappears (every transfer answers NoDevice) until replug(). replug() is a power
    // cycle: registers back to defaults, acquisition stopped, the stream endpoint halted until
    // the host clears it (Aravis issue #301; docs/camera.md, "Streaming"), block ids from 0.
    void unplug();
    void replug();
    // Control-channel faults, one opportunity per command (or per ack read): StallOut, StallIn,
    // Silent, SlowPendingAck, MissingHeader (ack without its header), ShortRead (ack cut short),
    // WrongTag (ack with another request id), GarbledReply (header corrupted), Unplug.
    void set_faults(FaultInjector faults);
    // Stream faults, one opportunity per frame: MissingHeader (no leader), ShortRead (a payload
    // transfer cut short; the trailer still claims the full size), GarbledReply (the trailer's
    // valid payload size corrupted), PartialFrame (payload ends early; the trailer says so with
    // DATA_DISCARDED), FrameSaturation (the whole frame at full scale), DarkDrift (the black
    // level rises by 2 DN from this frame on), StallIn (the stream endpoint halts mid-frame),
    // Unplug (the device vanishes after the first payload transfer).
    void set_stream_faults(FaultInjector faults);
    int64_t control_faults_fired(SimFault fault) const;
    int64_t stream_faults_fired(SimFault fault) const;

    // Geometry used when no GeometrySource was given.
    void set_fixed_geometry(const DirectionPair<double>& geometry);
    // EMVA 1288 style illumination without the sample: every pixel receives `photons_per_s`
    // photons per second (a uniform source in front of the sensor). 0 = lens cap on (dark).
    void set_flat_field(double photons_per_s);
    // The room temperature; the sensor is taken to have soaked at it (its temperature jumps
    // there, then follows the heating model), so dark-current tests can set both at once.
    void set_ambient_temperature_c(double temperature_c);

    const CameraSimConfig& config() const { return config_; }
    // The fixed-pattern maps (row-major over the full sensor): DSNU offset in e⁻, PRNU factor.
    const std::vector<float>& dsnu_map() const { return dsnu_e_; }
    const std::vector<float>& prnu_map() const { return prnu_; }
    // The photon rate a pixel inside the lit spot receives for `filter` at `geometry`
    // (photons/s; 0 outside the upper hemisphere), from the ground-truth BRDF and the stated
    // light source and optics. Also the per-filter BRDF value used (1/sr). `slot`: the sample or
    // the white reference tile (f = ρ/π).
    double spot_photon_rate(const DirectionPair<double>& geometry, int filter, double* brdf_value = nullptr,
                            SampleSlot slot = SampleSlot::Sample) const;
    // Reproducible noise for host-side simulations: from now on each frame's noise comes from
    // (seed, key, frames since this call) instead of (seed, block id), so a host that keys its
    // measurements (a capture run keys by sample index) gets the same noise for the same
    // measurement however the run was interrupted and resumed. Nothing: back to block ids.
    void set_noise_key(std::optional<uint64_t> key);

    // The 12-bit ADC codes of one exposure (row-major, width × height) at the current geometry,
    // with this simulator's fixed pattern, noise (keyed as set_noise_key says), temperature and
    // the stream faults that act on the image (FrameSaturation, DarkDrift); advances the clock by
    // the exposure and the readout. For front ends that carry the frame themselves.
    // Errors: InvalidArgument for a window off the sensor or an exposure outside (0, 60 s].
    // The sensor counts as acquiring from the first expose() on (it warms as when streaming).
    [[nodiscard]] Result<std::vector<uint16_t>> expose(const SensorExposure& exposure);
    const SensorModel& sensor() const { return config_.sensor; }
    double sensor_temperature_c();

    // Every transfer (bounded: the last 20000), oldest first.
    std::vector<SimTransfer> transfer_log() const;
    void clear_transfer_log();

    // Register-level state, for tests.
    bool acquiring() const;

  private:
    struct Reply {
        double ready_s;
        std::vector<uint8_t> bytes;
    };
    struct PendingFrame {
        double ready_s = 0;
        std::deque<std::vector<uint8_t>> segments;  // leader, payload transfers, trailer
        int unplug_after = -1;   // segments to send before vanishing (Unplug fault)
        int stall_after = -1;    // segments to send before halting (StallIn fault)
    };

    void log_transfer(uint8_t endpoint, UsbTransferStatus status, std::span<const uint8_t> bytes);
    void power_on_defaults();
    // The construction steps: the bootstrap registers, the DSNU/PRNU maps, the bands per filter.
    void build_bootstrap_image(const std::string& serial);
    void make_fixed_pattern_maps(uint64_t seed);
    void map_bands_to_filters();
    void handle_command(std::span<const uint8_t> data);
    // Runs one GenCP command (READMEM, WRITEMEM) and returns its acknowledgement; `busy_s` grows
    // by the time the device stays busy after it (the filter wheel turning).
    std::vector<uint8_t> execute_command(std::span<const uint8_t> data, double& busy_s);
    // Queues an acknowledgement for `id` `delay_s` after `now`, with PENDING_ACKs before it when
    // it comes later than MaxDeviceResponseTime, and the reply faults.
    void queue_ack(std::vector<uint8_t> reply, uint16_t id, double now, double delay_s);
    uint16_t read_memory(uint64_t address, size_t size, std::vector<uint8_t>& out);
    uint16_t write_memory(uint64_t address, std::span<const uint8_t> data, double& busy_s);
    uint16_t write_feature(uint64_t address, uint32_t value, double& busy_s);
    uint16_t write_sirm(uint64_t offset, uint32_t value);
    std::optional<uint32_t> read_word(uint64_t address);
    void update_temperature();
    void update_stream_requirements();
    void schedule_frame();
    // `window` gives the size, offset, gain and filter (its exposure is `exposure_s`).
    void render(std::vector<uint16_t>& codes, const SensorExposure& window, double exposure_s, double temperature_c,
                uint64_t block_id, bool saturate);
    std::optional<DirectionPair<double>> current_geometry() const;
    UsbTransferStatus serve_stream(size_t max_length, double deadline_s, std::vector<uint8_t>& data);

    mutable std::mutex mutex_;
    std::shared_ptr<VirtualClock> clock_;
    std::unique_ptr<BrdfSource> truth_;
    std::shared_ptr<const GeometrySource> geometry_;
    CameraSimConfig config_;
    uint64_t seed_;
    UsbDescriptors descriptors_;
    std::vector<uint8_t> bootstrap_;  // ABRM + SBRM image
    std::vector<float> dsnu_e_, prnu_;
    std::vector<int> band_of_filter_[4];  // ground-truth bands averaged per filter
    FaultInjector control_faults_, stream_faults_;
    DirectionPair<double> fixed_geometry_;
    std::optional<double> flat_field_;
    std::optional<uint64_t> noise_key_;
    uint64_t frames_since_key_ = 0;

    bool connected_ = true;
    bool halted_[3] = {false, false, false};  // 0x01, 0x81, 0x83
    std::deque<Reply> replies_;
    uint16_t last_id_ = 0;
    bool have_last_ = false;
    std::vector<uint8_t> last_reply_;

    // Registers.
    bool acquiring_ = false;
    uint32_t exposure_us_ = 10000, gain_centi_db_ = 0, pixel_format_ = 0, filter_ = 0;
    uint32_t width_ = 0, height_ = 0, offset_x_ = 0, offset_y_ = 0;
    uint32_t si_control_ = 0, si_max_leader_ = 0, si_transfer_size_ = 0, si_transfer_count_ = 0, si_final1_ = 0,
             si_final2_ = 0, si_max_trailer_ = 0;
    uint64_t si_required_payload_ = 0;
    double filter_busy_until_s_ = 0;

    // Stream.
    std::optional<PendingFrame> frame_;
    double next_frame_start_s_ = 0;
    uint64_t block_id_ = 0;
    double dark_drift_dn_ = 0;

    // Temperature.
    double temperature_c_ = 25, temperature_time_s_ = 0, ambient_c_ = 25;

    std::deque<SimTransfer> log_;
};

}  // namespace brdfkit
