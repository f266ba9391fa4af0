// camera_sim.cpp — the simulated U3V-style camera (camera_sim.h). Wire formats in
// u3v_protocol.h; the sensor model is EMVA 1288 as in docs/camera.md ("Sensor model").
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/acquisition/device_ids.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/hash.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/vec.h>

#include "u3v_protocol.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>

namespace brdfkit {

namespace u3v = internal::u3v;

namespace {

const Logger kLog("acquisition.camera_sim");

constexpr double kPlanck = 6.62607015e-34;      // J s
constexpr double kLightSpeed = 299792458.0;     // m/s
constexpr uint64_t kSbrmAddress = 0x1000;
constexpr uint64_t kSirmAddress = 0x2000;
constexpr uint32_t kSiAlignment = 512;           // SIRM sizes must be multiples of this
constexpr uint32_t kSiAlignmentLog2 = 9;
constexpr size_t kLogCapacity = 20000;
constexpr size_t kLogHead = 64;

void put_string(std::vector<uint8_t>& image, uint64_t at, const std::string& s) {
    const size_t n = std::min(s.size(), u3v::abrm::kStringSize - 1);
    std::memcpy(image.data() + at, s.data(), n);
}

int index_of(uint8_t endpoint) {
    switch (endpoint) {
        case u3v::kControlOut: return 0;
        case u3v::kControlIn: return 1;
        case u3v::kStreamIn: return 2;
        default: return -1;
    }
}

// Which filter a ground-truth band belongs to: 1 red, 2 green, 3 blue, 0 only the clear filter
// (e.g. "y"), -1 unknown.
int filter_of_band(const std::string& raw) {
    std::string name;
    for (char c : raw) name += char(std::tolower(static_cast<unsigned char>(c)));
    if (name == "r" || name == "red") return 1;
    if (name == "g" || name == "green") return 2;
    if (name == "b" || name == "blue") return 3;
    if (name == "y") return 0;
    if (name.size() > 2 && name.compare(name.size() - 2, 2, "nm") == 0) {
        char* end = nullptr;
        const double nm = std::strtod(name.c_str(), &end);
        if (end == name.c_str() + name.size() - 2) {
            if (nm >= 580 && nm <= 720) return 1;
            if (nm >= 490 && nm < 580) return 2;
            if (nm >= 400 && nm < 490) return 3;
            return 0;
        }
    }
    return -1;
}

}  // namespace

double SensorModel::dark_current_at(double temperature_c) const {
    return dark_current_e_per_s * std::exp2((temperature_c - dark_reference_temperature_c) / dark_doubling_c);
}
double SensorModel::system_gain_at(double gain_db) const { return system_gain_dn_per_e * std::pow(10.0, gain_db / 20.0); }
double SensorModel::adc_max() const { return std::exp2(adc_bits) - 1; }

double LightSource::photon_irradiance(int filter) const {
    const int f = std::clamp(filter, 0, 3);
    const double photon_energy_j = kPlanck * kLightSpeed / (wavelength_nm[size_t(f)] * 1e-9);
    return irradiance_w_m2[size_t(f)] / photon_energy_j;
}

double Optics::pixel_etendue_m2_sr(double pixel_pitch_um) const {
    const double area = (pixel_pitch_um * 1e-6) * (pixel_pitch_um * 1e-6);
    return kPi * area * transmission / (4 * f_number * f_number * (1 + magnification) * (1 + magnification));
}

// --- construction -------------------------------------------------------------------------------

Result<std::shared_ptr<CameraSimulator>> CameraSimulator::create(std::shared_ptr<VirtualClock> clock, std::string serial,
                                                                 uint64_t seed, const std::string& ground_truth,
                                                                 std::shared_ptr<const GeometrySource> geometry,
                                                                 CameraSimConfig config) {
    const SensorModel& s = config.sensor;
    auto bad = [&](const std::string& what) {
        return unexpected(ErrorCode::InvalidArgument, "camera simulator " + serial + ": " + what);
    };
    if (!clock) return bad("no virtual clock given");
    if (s.width < 8 || s.height < 8 || s.width > 8192 || s.height > 8192) return bad("sensor size outside 8..8192");
    if (!(s.pixel_pitch_um > 0) || !(s.full_well_e > 0) || !(s.read_noise_e >= 0) || !(s.dark_current_e_per_s >= 0) ||
        !(s.dark_doubling_c > 0) || !(s.dsnu_e >= 0) || !(s.prnu >= 0 && s.prnu < 0.5) ||
        !(s.system_gain_dn_per_e > 0) || !(s.black_offset_dn >= 0) || s.adc_bits < 8 || s.adc_bits > 16 ||
        !(s.line_time_us >= 0) || !(s.thermal_time_constant_s > 0))
        return bad("sensor model parameter outside its domain");
    for (double qe : s.quantum_efficiency)
        if (!(qe > 0 && qe <= 1)) return bad("quantum efficiency outside (0, 1]");
    if (!(config.optics.f_number > 0) || !(config.optics.magnification > 0) ||
        !(config.optics.transmission > 0 && config.optics.transmission <= 1))
        return bad("optics parameter outside its domain");
    if (!(config.light.beam_diameter_mm > 0)) return bad("beam diameter must be positive");
    for (int f = 0; f < 4; ++f)
        if (!(config.light.irradiance_w_m2[size_t(f)] >= 0) || !(config.light.wavelength_nm[size_t(f)] > 0))
            return bad("light source band outside its domain");
    if (config.max_command_transfer < 64 || config.max_ack_transfer < 64 || config.max_command_transfer > 65535 ||
        config.max_ack_transfer > 65535)
        return bad("SBRM transfer sizes outside 64..65535");
    auto truth = open_brdf_source(ground_truth);
    if (!truth) return truth.error();
    return std::make_shared<CameraSimulator>(std::move(clock), std::move(serial), seed, std::move(*truth),
                                             std::move(geometry), config);
}

CameraSimulator::CameraSimulator(std::shared_ptr<VirtualClock> clock, std::string serial, uint64_t seed,
                                 std::unique_ptr<BrdfSource> ground_truth,
                                 std::shared_ptr<const GeometrySource> geometry, CameraSimConfig config)
    : clock_(std::move(clock)), truth_(std::move(ground_truth)), geometry_(std::move(geometry)),
      config_(config), seed_(seed) {
    BRDFKIT_CHECK(clock_ && truth_);
    descriptors_.vendor_id = kCameraVendorId;
    descriptors_.product_id = kCameraProductId;
    descriptors_.device_class = 0xEF;
    descriptors_.device_subclass = 0x02;
    descriptors_.device_protocol = 0x01;
    descriptors_.manufacturer = "brdfkit";
    descriptors_.product = "brdfkit simulated U3V camera";
    descriptors_.serial = serial;
    descriptors_.interfaces = {
        {0, 0xEF, 0x05, 0x00, {{u3v::kControlOut, 2, 512}, {u3v::kControlIn, 2, 512}}},
        {1, 0xEF, 0x05, 0x01, {{u3v::kEventIn, 2, 512}}},
        {2, 0xEF, 0x05, 0x02, {{u3v::kStreamIn, 2, 512}}},
    };

    // ABRM + SBRM image.
    bootstrap_.assign(kSbrmAddress + u3v::sbrm::kSize, 0);
    uint8_t* b = bootstrap_.data();
    u3v::put_u32(b + u3v::abrm::kGenCpVersion, 0x00010000);  // GenCP 1.0
    put_string(bootstrap_, u3v::abrm::kManufacturerName, "brdfkit");
    put_string(bootstrap_, u3v::abrm::kModelName, "U3V-SIM-1");
    put_string(bootstrap_, u3v::abrm::kFamilyName, "brdfkit simulated cameras");
    put_string(bootstrap_, u3v::abrm::kDeviceVersion, "1.0");
    put_string(bootstrap_, u3v::abrm::kManufacturerInfo, "EMVA 1288 sensor model, filter wheel");
    put_string(bootstrap_, u3v::abrm::kSerialNumber, serial);
    // Capability: bit 6 family name, bit 7 SBRM present, bit 9 written length in WRITEMEM_ACK.
    u3v::put_u64(b + u3v::abrm::kDeviceCapability, (1u << 6) | (1u << 7) | (1u << 9));
    u3v::put_u32(b + u3v::abrm::kMaxDeviceResponseTime, uint32_t(config_.max_device_response_ms));
    u3v::put_u64(b + u3v::abrm::kManifestTableAddress, 0);  // no GenICam XML: fixed registers
    u3v::put_u64(b + u3v::abrm::kSbrmAddress, kSbrmAddress);
    uint8_t* s = b + kSbrmAddress;
    u3v::put_u32(s + u3v::sbrm::kU3vVersion, 0x00010000);
    u3v::put_u64(s + u3v::sbrm::kU3vcpCapability, 1);  // bit 0: SIRM available
    u3v::put_u32(s + u3v::sbrm::kMaxCommandTransfer, config_.max_command_transfer);
    u3v::put_u32(s + u3v::sbrm::kMaxAckTransfer, config_.max_ack_transfer);
    u3v::put_u32(s + u3v::sbrm::kNumStreamChannels, 1);
    u3v::put_u64(s + u3v::sbrm::kSirmAddress, kSirmAddress);
    u3v::put_u32(s + u3v::sbrm::kSirmLength, uint32_t(u3v::sirm::kSize));
    u3v::put_u32(s + u3v::sbrm::kCurrentSpeed, 4);  // SuperSpeed

    // Fixed-pattern maps, from the seed alone.
    const SensorModel& sm = config_.sensor;
    const size_t n = size_t(sm.width) * size_t(sm.height);
    std::mt19937_64 rng(splitmix64(seed ^ 0xD5A0F1E7ull));
    std::normal_distribution<double> normal(0, 1);
    dsnu_e_.resize(n);
    prnu_.resize(n);
    for (size_t i = 0; i < n; ++i) dsnu_e_[i] = float(sm.dsnu_e * normal(rng));
    for (size_t i = 0; i < n; ++i) prnu_[i] = float(std::max(0.0, 1 + sm.prnu * normal(rng)));

    // Ground-truth bands per filter: r/g/b (or wavelengths) to the colour filters, the clear
    // filter sees the mean of the r, g, b bands (or "y", or every band).
    const std::vector<std::string> names = truth_->band_names();
    std::vector<int> rgb, y, all;
    for (int i = 0; i < int(names.size()); ++i) {
        const int f = filter_of_band(names[size_t(i)]);
        all.push_back(i);
        if (f >= 1) {
            band_of_filter_[f].push_back(i);
            rgb.push_back(i);
        } else if (f == 0) {
            y.push_back(i);
        }
    }
    band_of_filter_[0] = !rgb.empty() ? rgb : !y.empty() ? y : all;
    for (int f = 1; f < 4; ++f)
        if (band_of_filter_[f].empty()) band_of_filter_[f] = band_of_filter_[0];

    const double c45 = std::sqrt(0.5);
    fixed_geometry_ = {Vec3d{c45, 0, c45}, Vec3d{0, 0, 1}};
    ambient_c_ = sm.ambient_temperature_c;
    temperature_c_ = ambient_c_;
    temperature_time_s_ = clock_->now_s();
    power_on_defaults();
}

CameraSimulator::~CameraSimulator() = default;

void CameraSimulator::power_on_defaults() {
    acquiring_ = false;
    exposure_us_ = 10000;
    gain_centi_db_ = 0;
    pixel_format_ = u3v::kPfncMono12;
    filter_ = 0;
    width_ = uint32_t(config_.sensor.width);
    height_ = uint32_t(config_.sensor.height);
    offset_x_ = offset_y_ = 0;
    si_control_ = si_max_leader_ = si_transfer_size_ = si_transfer_count_ = si_final1_ = si_final2_ = si_max_trailer_ = 0;
    filter_busy_until_s_ = 0;
    frame_.reset();
    replies_.clear();
    have_last_ = false;
    last_reply_.clear();
    block_id_ = 0;
    dark_drift_dn_ = 0;
    next_frame_start_s_ = 0;
    update_stream_requirements();
}

void CameraSimulator::update_stream_requirements() {
    si_required_payload_ = uint64_t(width_) * height_ * u3v::bytes_per_pixel(pixel_format_);
}

// --- UsbDeviceModel -------------------------------------------------------------------------------

const UsbDescriptors& CameraSimulator::descriptors() const { return descriptors_; }
bool CameraSimulator::connected() const {
    std::lock_guard lock(mutex_);
    return connected_;
}
VirtualClock& CameraSimulator::clock() { return *clock_; }

void CameraSimulator::log_transfer(uint8_t endpoint, UsbTransferStatus status, std::span<const uint8_t> bytes) {
    SimTransfer t;
    t.time_s = clock_->now_s();
    t.endpoint = endpoint;
    t.status = status;
    t.length = bytes.size();
    t.head.assign(bytes.begin(), bytes.begin() + std::ptrdiff_t(std::min(bytes.size(), kLogHead)));
    log_.push_back(std::move(t));
    if (log_.size() > kLogCapacity) log_.pop_front();
}

UsbTransferStatus CameraSimulator::bulk_out(uint8_t endpoint, std::span<const uint8_t> data) {
    std::lock_guard lock(mutex_);
    auto done = [&](UsbTransferStatus s) {
        log_transfer(endpoint, s, data);
        return s;
    };
    if (!connected_) return done(UsbTransferStatus::NoDevice);
    if (endpoint != u3v::kControlOut || halted_[0]) return done(UsbTransferStatus::Stall);
    if (control_faults_.fire(SimFault::Unplug)) {
        connected_ = false;
        kLog.debug("fault: unplugged during a command");
        return done(UsbTransferStatus::NoDevice);
    }
    if (control_faults_.fire(SimFault::StallOut)) {
        halted_[0] = true;
        return done(UsbTransferStatus::Stall);
    }
    handle_command(data);
    return done(UsbTransferStatus::Ok);
}

UsbTransferStatus CameraSimulator::bulk_in(uint8_t endpoint, size_t max_length, double deadline_s,
                                           std::vector<uint8_t>& data) {
    std::lock_guard lock(mutex_);
    data.clear();
    UsbTransferStatus status = UsbTransferStatus::NotReady;
    if (!connected_) {
        status = UsbTransferStatus::NoDevice;
    } else if (endpoint == u3v::kControlIn) {
        if (halted_[1]) {
            status = UsbTransferStatus::Stall;
        } else if (!replies_.empty() && replies_.front().ready_s <= deadline_s) {
            clock_->advance_to(replies_.front().ready_s);
            std::vector<uint8_t> bytes = std::move(replies_.front().bytes);
            replies_.pop_front();
            if (control_faults_.fire(SimFault::StallIn)) {
                halted_[1] = true;  // the acknowledgement is lost with the halt
                status = UsbTransferStatus::Stall;
            } else {
                if (bytes.size() > max_length) bytes.resize(max_length);
                data = std::move(bytes);
                status = UsbTransferStatus::Ok;
            }
        }
    } else if (endpoint == u3v::kStreamIn) {
        status = serve_stream(max_length, deadline_s, data);
    } else if (endpoint == u3v::kEventIn) {
        status = UsbTransferStatus::NotReady;  // no events are ever sent
    } else {
        status = UsbTransferStatus::Stall;
    }
    log_transfer(endpoint, status, data);
    return status;
}

UsbTransferStatus CameraSimulator::control(uint8_t, uint8_t, uint16_t, uint16_t, size_t, std::vector<uint8_t>& data) {
    std::lock_guard lock(mutex_);
    data.clear();
    return connected_ ? UsbTransferStatus::Stall : UsbTransferStatus::NoDevice;
}

UsbTransferStatus CameraSimulator::clear_halt(uint8_t endpoint) {
    std::lock_guard lock(mutex_);
    if (!connected_) return UsbTransferStatus::NoDevice;
    const int i = index_of(endpoint);
    if (i < 0) return endpoint == u3v::kEventIn ? UsbTransferStatus::Ok : UsbTransferStatus::Stall;
    halted_[i] = false;
    if (i == 2) frame_.reset();  // a halted stream loses the frame in flight
    return UsbTransferStatus::Ok;
}

// --- control channel ------------------------------------------------------------------------------

void CameraSimulator::handle_command(std::span<const uint8_t> data) {
    const double now = clock_->now_s();
    if (data.size() < u3v::kHeaderSize) {
        kLog.debug(str("dropped a ", data.size(), "-byte command (shorter than the U3VC header)"));
        return;
    }
    const u3v::Header h = u3v::decode_header(data.data());
    if (h.magic != u3v::kControlMagic) {
        kLog.debug("dropped a command with wrong magic");
        return;  // not addressed to a GenCP device: no answer possible
    }
    const bool wants_ack = (h.flags & u3v::kFlagRequestAck) != 0;
    const bool resend = (h.flags & u3v::kFlagCommandResend) != 0;
    const uint16_t ack_code = uint16_t(h.command | 1);

    auto queue = [&](std::vector<uint8_t> reply, double delay_s) {
        // Reply faults, one opportunity per acknowledgement sent.
        if (control_faults_.fire(SimFault::MissingHeader)) reply.erase(reply.begin(), reply.begin() + u3v::kHeaderSize);
        if (control_faults_.fire(SimFault::ShortRead))
            reply.resize(reply.size() > u3v::kHeaderSize ? u3v::kHeaderSize + (reply.size() - u3v::kHeaderSize) / 2
                                                         : reply.size() / 2);
        if (reply.size() >= u3v::kHeaderSize && control_faults_.fire(SimFault::WrongTag))
            u3v::put_u16(reply.data() + 10, uint16_t(u3v::get_u16(reply.data() + 10) + 1));
        if (reply.size() >= u3v::kHeaderSize && control_faults_.fire(SimFault::GarbledReply)) {
            reply[6] ^= 0x5A;  // command
            reply[8] ^= 0x33;  // payload size
        }
        if (control_faults_.fire(SimFault::SlowPendingAck)) {
            // Two PENDING_ACKs 90 ms apart, each promising 100 ms; the ack comes 180 ms late,
            // beyond MaxDeviceResponseTime: a host that does not extend its wait gives up.
            const auto p = u3v::encode_reserved_u16(100);
            replies_.push_back({now + config_.command_time_s, u3v::encode_ack(0, u3v::kPendingAck, h.id, p)});
            replies_.push_back({now + config_.command_time_s + 0.09, u3v::encode_ack(0, u3v::kPendingAck, h.id, p)});
            delay_s += 0.18;
        } else if (delay_s > config_.max_device_response_ms * 1e-3) {
            const int ms = int(std::ceil(delay_s * 1e3)) + 10;
            const auto p = u3v::encode_reserved_u16(uint16_t(std::min(ms, 65535)));
            replies_.push_back({now + config_.command_time_s, u3v::encode_ack(0, u3v::kPendingAck, h.id, p)});
        }
        replies_.push_back({now + delay_s, std::move(reply)});
    };

    if (resend && have_last_ && h.id == last_id_) {
        // The host did not get our acknowledgement: send it again without re-executing, unless
        // it is still on its way.
        if (replies_.empty() && wants_ack) queue(last_reply_, config_.command_time_s);
        return;
    }
    replies_.clear();  // a new command: the host has given up on anything still queued
    if (control_faults_.fire(SimFault::Silent)) {
        kLog.debug("fault: swallowed a command");
        return;
    }
    const size_t payload_size = data.size() - u3v::kHeaderSize;
    const uint8_t* payload = data.data() + u3v::kHeaderSize;
    uint16_t status = u3v::kStatusSuccess;
    std::vector<uint8_t> ack_payload;
    double busy_s = 0;
    if (h.size != payload_size || data.size() > config_.max_command_transfer) {
        status = u3v::kStatusInvalidHeader;
    } else if (h.command == u3v::kReadMemCmd) {
        if (payload_size != 12) {
            status = u3v::kStatusInvalidHeader;
        } else {
            const uint64_t address = u3v::get_u64(payload);
            const uint16_t size = u3v::get_u16(payload + 10);
            if (size == 0 || size + u3v::kHeaderSize > config_.max_ack_transfer)
                status = u3v::kStatusInvalidParameter;
            else
                status = read_memory(address, size, ack_payload);
            if (status != u3v::kStatusSuccess) ack_payload.clear();
        }
    } else if (h.command == u3v::kWriteMemCmd) {
        if (payload_size <= 8) {
            status = u3v::kStatusInvalidHeader;
        } else {
            const uint64_t address = u3v::get_u64(payload);
            const std::span<const uint8_t> bytes(payload + 8, payload_size - 8);
            status = write_memory(address, bytes, busy_s);
            const auto written = u3v::encode_reserved_u16(uint16_t(status == u3v::kStatusSuccess ? bytes.size() : 0));
            ack_payload.assign(written.begin(), written.end());
        }
    } else {
        status = u3v::kStatusNotImplemented;
    }
    std::vector<uint8_t> reply = u3v::encode_ack(status, ack_code, h.id, ack_payload);
    last_id_ = h.id;
    have_last_ = true;
    last_reply_ = reply;
    if (wants_ack) queue(std::move(reply), config_.command_time_s + busy_s);
}

uint16_t CameraSimulator::read_memory(uint64_t address, size_t size, std::vector<uint8_t>& out) {
    const uint64_t end = address + size;
    if (end < address) return u3v::kStatusInvalidAddress;
    auto in = [&](uint64_t lo, uint64_t hi) { return address >= lo && end <= hi; };
    if (in(0, u3v::abrm::kSize) || in(kSbrmAddress, kSbrmAddress + u3v::sbrm::kSize)) {
        // The ABRM timestamp (ns of the device clock) is live; everything else is the image.
        u3v::put_u64(bootstrap_.data() + u3v::abrm::kTimestamp, uint64_t(std::llround(clock_->now_s() * 1e9)));
        out.assign(bootstrap_.begin() + std::ptrdiff_t(address), bootstrap_.begin() + std::ptrdiff_t(end));
        return u3v::kStatusSuccess;
    }
    if (in(kSirmAddress, kSirmAddress + u3v::sirm::kSize) || in(u3v::feature::kBase, u3v::feature::kEnd)) {
        if (address % 4 != 0 || size % 4 != 0) return u3v::kStatusBadAlignment;
        out.resize(size);
        for (size_t i = 0; i < size; i += 4) {
            const auto word = read_word(address + i);
            if (!word) return u3v::kStatusInvalidAddress;
            u3v::put_u32(out.data() + i, *word);
        }
        return u3v::kStatusSuccess;
    }
    return u3v::kStatusInvalidAddress;
}

std::optional<uint32_t> CameraSimulator::read_word(uint64_t address) {
    namespace f = u3v::feature;
    if (address >= kSirmAddress && address < kSirmAddress + u3v::sirm::kSize) {
        switch (address - kSirmAddress) {
            case u3v::sirm::kInfo: return kSiAlignmentLog2 << 24;
            case u3v::sirm::kControl: return si_control_;
            case u3v::sirm::kRequiredPayloadSize: return uint32_t(si_required_payload_);
            case u3v::sirm::kRequiredPayloadSize + 4: return uint32_t(si_required_payload_ >> 32);
            case u3v::sirm::kRequiredLeaderSize: return uint32_t(u3v::kLeaderSize);
            case u3v::sirm::kRequiredTrailerSize: return uint32_t(u3v::kTrailerSize);
            case u3v::sirm::kMaxLeaderSize: return si_max_leader_;
            case u3v::sirm::kPayloadTransferSize: return si_transfer_size_;
            case u3v::sirm::kPayloadTransferCount: return si_transfer_count_;
            case u3v::sirm::kPayloadFinalTransfer1Size: return si_final1_;
            case u3v::sirm::kPayloadFinalTransfer2Size: return si_final2_;
            case u3v::sirm::kMaxTrailerSize: return si_max_trailer_;
            default: return std::nullopt;
        }
    }
    switch (address) {
        case f::kAcquisitionStart:
        case f::kAcquisitionStop: return 0u;  // write-only commands read as 0
        case f::kAcquisitionStatus: return acquiring_ ? 1u : 0u;
        case f::kExposureTime: return exposure_us_;
        case f::kGain: return gain_centi_db_;
        case f::kPixelFormat: return pixel_format_;
        case f::kWidth: return width_;
        case f::kHeight: return height_;
        case f::kOffsetX: return offset_x_;
        case f::kOffsetY: return offset_y_;
        case f::kSensorWidth: return uint32_t(config_.sensor.width);
        case f::kSensorHeight: return uint32_t(config_.sensor.height);
        case f::kDeviceTemperature:
            update_temperature();
            return uint32_t(int32_t(std::lround(temperature_c_ * 1000)));
        case f::kFilterSelect: return filter_;
        default: return std::nullopt;
    }
}

uint16_t CameraSimulator::write_memory(uint64_t address, std::span<const uint8_t> data, double& busy_s) {
    const uint64_t end = address + data.size();
    if (end < address) return u3v::kStatusInvalidAddress;
    auto in = [&](uint64_t lo, uint64_t hi) { return address >= lo && end <= hi; };
    if (in(0, u3v::abrm::kSize) || in(kSbrmAddress, kSbrmAddress + u3v::sbrm::kSize)) return u3v::kStatusWriteProtect;
    const bool sirm = in(kSirmAddress, kSirmAddress + u3v::sirm::kSize);
    if (!sirm && !in(u3v::feature::kBase, u3v::feature::kEnd)) return u3v::kStatusInvalidAddress;
    if (address % 4 != 0 || data.size() % 4 != 0) return u3v::kStatusBadAlignment;
    for (size_t i = 0; i < data.size(); i += 4) {
        const uint32_t value = u3v::get_u32(data.data() + i);
        const uint16_t s = sirm ? write_sirm(address + i - kSirmAddress, value) : write_feature(address + i, value, busy_s);
        if (s != u3v::kStatusSuccess) return s;
    }
    return u3v::kStatusSuccess;
}

uint16_t CameraSimulator::write_sirm(uint64_t offset, uint32_t value) {
    namespace s = u3v::sirm;
    if (offset == s::kControl) {
        const bool enable = (value & s::kControlStreamEnable) != 0;
        if (enable && !(si_control_ & s::kControlStreamEnable)) {
            const uint64_t capacity = uint64_t(si_transfer_size_) * si_transfer_count_ + si_final1_ + si_final2_;
            if (si_max_leader_ < u3v::kLeaderSize || si_max_trailer_ < u3v::kTrailerSize || si_transfer_size_ == 0 ||
                capacity < si_required_payload_)
                return u3v::kStatusSiRegistersInconsistent;
        }
        if (!enable) frame_.reset();
        si_control_ = value & s::kControlStreamEnable;
        return u3v::kStatusSuccess;
    }
    uint32_t* target = nullptr;
    bool aligned = true;
    switch (offset) {
        case s::kMaxLeaderSize: target = &si_max_leader_; break;
        case s::kMaxTrailerSize: target = &si_max_trailer_; break;
        case s::kPayloadTransferSize: target = &si_transfer_size_; break;
        case s::kPayloadFinalTransfer1Size: target = &si_final1_; break;
        case s::kPayloadFinalTransfer2Size: target = &si_final2_; break;
        case s::kPayloadTransferCount:
            target = &si_transfer_count_;
            aligned = false;
            break;
        case s::kInfo:
        case s::kRequiredPayloadSize:
        case s::kRequiredPayloadSize + 4:
        case s::kRequiredLeaderSize:
        case s::kRequiredTrailerSize: return u3v::kStatusWriteProtect;
        default: return u3v::kStatusInvalidAddress;
    }
    if (si_control_ & s::kControlStreamEnable) return u3v::kStatusAccessDenied;
    if (aligned && value % kSiAlignment != 0) return u3v::kStatusSiPayloadSizeNotAligned;
    *target = value;
    return u3v::kStatusSuccess;
}

uint16_t CameraSimulator::write_feature(uint64_t address, uint32_t value, double& busy_s) {
    namespace f = u3v::feature;
    const SensorModel& sm = config_.sensor;
    switch (address) {
        case f::kAcquisitionStart:
            if (value != 0 && !acquiring_) {
                update_temperature();
                acquiring_ = true;
                next_frame_start_s_ = clock_->now_s();
            }
            return u3v::kStatusSuccess;
        case f::kAcquisitionStop:
            if (value != 0 && acquiring_) {
                update_temperature();
                acquiring_ = false;
                frame_.reset();
            }
            return u3v::kStatusSuccess;
        case f::kExposureTime:
            if (value < f::kExposureMinUs || value > f::kExposureMaxUs) return u3v::kStatusInvalidParameter;
            exposure_us_ = value;
            return u3v::kStatusSuccess;
        case f::kGain:
            if (value > f::kGainMaxCentiDb) return u3v::kStatusInvalidParameter;
            gain_centi_db_ = value;
            return u3v::kStatusSuccess;
        case f::kPixelFormat:
            if (acquiring_) return u3v::kStatusAccessDenied;
            if (value != u3v::kPfncMono8 && value != u3v::kPfncMono12 && value != u3v::kPfncMono16)
                return u3v::kStatusInvalidParameter;
            pixel_format_ = value;
            update_stream_requirements();
            return u3v::kStatusSuccess;
        case f::kWidth:
        case f::kHeight:
        case f::kOffsetX:
        case f::kOffsetY: {
            if (acquiring_) return u3v::kStatusAccessDenied;
            uint32_t w = width_, h = height_, x = offset_x_, y = offset_y_;
            (address == f::kWidth ? w : address == f::kHeight ? h : address == f::kOffsetX ? x : y) = value;
            if (w < f::kMinRoiSize || h < f::kMinRoiSize || uint64_t(x) + w > uint64_t(sm.width) ||
                uint64_t(y) + h > uint64_t(sm.height))
                return u3v::kStatusInvalidParameter;
            width_ = w, height_ = h, offset_x_ = x, offset_y_ = y;
            update_stream_requirements();
            return u3v::kStatusSuccess;
        }
        case f::kFilterSelect: {
            if (value > 3) return u3v::kStatusInvalidParameter;
            const int d = std::abs(int(value) - int(filter_));
            const int slots = std::min(d, 4 - d);
            busy_s += slots * config_.filter_slot_time_s;
            filter_ = value;
            filter_busy_until_s_ = std::max(filter_busy_until_s_, clock_->now_s() + busy_s);
            return u3v::kStatusSuccess;
        }
        case f::kAcquisitionStatus:
        case f::kSensorWidth:
        case f::kSensorHeight:
        case f::kDeviceTemperature: return u3v::kStatusWriteProtect;
        default: return u3v::kStatusInvalidAddress;
    }
}

// --- temperature, geometry, rendering -------------------------------------------------------------

void CameraSimulator::update_temperature() {
    const double now = clock_->now_s();
    const double dt = now - temperature_time_s_;
    if (dt > 0) {
        const SensorModel& sm = config_.sensor;
        const double target = ambient_c_ + (acquiring_ ? sm.self_heating_c : 0);
        temperature_c_ = target + (temperature_c_ - target) * std::exp(-dt / sm.thermal_time_constant_s);
    }
    temperature_time_s_ = now;
}

std::optional<DirectionPair<double>> CameraSimulator::current_geometry() const {
    if (geometry_) return geometry_->sample_geometry();
    return fixed_geometry_;
}

double CameraSimulator::spot_photon_rate(const DirectionPair<double>& g, int filter, double* brdf_value,
                                         SampleSlot slot) const {
    const int fi = std::clamp(filter, 0, 3);
    const Vec3d wi = normalize(g.wi), wo = normalize(g.wo);
    if (brdf_value) *brdf_value = 0;
    if (!(wi.z > 0) || !(wo.z > 0)) return 0;
    double f = 0;
    if (slot == SampleSlot::WhiteReference) {
        // The reference tile: a Lambertian standard, spectrally flat (Spectralon-like).
        f = config_.white_reference_reflectance / kPi;
    } else {
        std::vector<double> bands(truth_->band_names().size());
        truth_->eval(wi, wo, bands);
        for (int b : band_of_filter_[fi]) f += bands[size_t(b)];
        f /= double(band_of_filter_[fi].size());
    }
    if (!std::isfinite(f) || f < 0) f = 0;
    if (brdf_value) *brdf_value = f;
    // L = f E cos θi (photons/s/m²/sr); photons per pixel per second = L · G.
    const double radiance = f * config_.light.photon_irradiance(fi) * wi.z;
    return radiance * config_.optics.pixel_etendue_m2_sr(config_.sensor.pixel_pitch_um);
}

void CameraSimulator::set_noise_key(std::optional<uint64_t> key) {
    std::lock_guard lock(mutex_);
    noise_key_ = key;
    frames_since_key_ = 0;
}

void CameraSimulator::render(std::vector<uint16_t>& codes, int filter, double exposure_s, double temperature_c,
                             uint64_t block_id, bool saturate) {
    const SensorModel& sm = config_.sensor;
    const size_t w = width_, h = height_;
    codes.assign(w * h, 0);
    const double adc_max = sm.adc_max();
    if (saturate) {
        std::fill(codes.begin(), codes.end(), uint16_t(adc_max));
        return;
    }
    const double k = sm.system_gain_at(gain_centi_db_ * 0.01);
    const double mu_dark = sm.dark_current_at(temperature_c) * exposure_s;
    const double qe = sm.quantum_efficiency[size_t(std::clamp(filter, 0, 3))];

    // Illumination: flat field, or the lit spot of the sample (orthographic view along ωo).
    double spot_rate = 0;
    bool spot = false;
    Vec3d wi{0, 0, 1}, wo{0, 0, 1}, eu{1, 0, 0}, ev{0, 1, 0};
    if (flat_field_) {
        spot_rate = *flat_field_;
    } else if (const auto g = current_geometry()) {
        spot_rate = spot_photon_rate(*g, filter, nullptr, geometry_ ? geometry_->target() : SampleSlot::Sample);
        spot = spot_rate > 0;
        wi = normalize(g->wi);
        wo = normalize(g->wo);
        // Image axes perpendicular to ωo: ev the projection of the sample normal (or +y when
        // looking straight down), eu completing the frame.
        const Vec3d up = Vec3d{0, 0, 1} - wo * wo.z;
        if (length(up) > 1e-9) {
            ev = normalize(up);
            eu = normalize(cross(ev, wo));
        }
    }
    const double pitch_m = sm.pixel_pitch_um * 1e-6;
    const double m = config_.optics.magnification;
    const double r2 = std::pow(config_.light.beam_diameter_mm * 0.5e-3, 2);

    // The noise of a frame comes from (seed, block id), or from (seed, key, frames since the key
    // was set) when a host simulation asked for reproducible streams (set_noise_key).
    const uint64_t stream = noise_key_ ? splitmix64(*noise_key_ ^ 0xD1B54A32D192ED03ull) + frames_since_key_++
                                       : block_id + 1;
    std::mt19937_64 rng(splitmix64(seed_ * kGoldenGamma + stream));
    std::normal_distribution<double> read_noise(0, sm.read_noise_e > 0 ? sm.read_noise_e : 1);
    std::poisson_distribution<int64_t> dark(mu_dark > 0 ? mu_dark : 1);
    for (size_t y = 0; y < h; ++y) {
        const size_t sy = offset_y_ + y;
        for (size_t x = 0; x < w; ++x) {
            const size_t sx = offset_x_ + x;
            const size_t p = sy * size_t(sm.width) + sx;
            double rate = flat_field_ ? spot_rate : 0;
            if (spot) {
                // Object-plane point seen by this pixel, traced along −ωo to the sample plane,
                // then tested against the beam cylinder (radius D/2 along ωi).
                const double a = ((double(sx) + 0.5) - sm.width * 0.5) * pitch_m / m;
                const double b = ((double(sy) + 0.5) - sm.height * 0.5) * pitch_m / m;
                const Vec3d p0 = eu * a + ev * b;
                const Vec3d hit = p0 - wo * (p0.z / wo.z);
                const Vec3d q = hit - wi * dot(hit, wi);
                if (dot(q, q) <= r2) rate = spot_rate;
            }
            double electrons = 0;
            if (mu_dark > 0) electrons += double(dark(rng));
            const double mean_photo = qe * prnu_[p] * rate * exposure_s;
            if (mean_photo > 0) {
                // Beyond 1e7 e⁻ the full-well clip decides anyway; skip the sampler there.
                electrons += mean_photo > 1e7 ? mean_photo
                                              : double(std::poisson_distribution<int64_t>(mean_photo)(rng));
            }
            if (sm.read_noise_e > 0) electrons += read_noise(rng);
            electrons += dsnu_e_[p];
            electrons = std::min(electrons, sm.full_well_e);
            const double dn = std::floor(k * electrons + 0.5) + sm.black_offset_dn + dark_drift_dn_;
            codes[y * w + x] = uint16_t(std::clamp(dn, 0.0, adc_max));
        }
    }
}

// --- stream ---------------------------------------------------------------------------------------

void CameraSimulator::schedule_frame() {
    update_temperature();
    const double now = clock_->now_s();
    const double exposure_s = exposure_us_ * 1e-6;
    const double start = std::max({now, next_frame_start_s_, filter_busy_until_s_});
    const double ready = start + exposure_s + height_ * config_.sensor.line_time_us * 1e-6;
    next_frame_start_s_ = ready;
    const uint64_t id = block_id_++;
    ++frames_produced_;

    const bool missing_leader = stream_faults_.fire(SimFault::MissingHeader);
    const bool short_read = stream_faults_.fire(SimFault::ShortRead);
    const bool garbled = stream_faults_.fire(SimFault::GarbledReply);
    const bool partial = stream_faults_.fire(SimFault::PartialFrame);
    const bool saturate = stream_faults_.fire(SimFault::FrameSaturation);
    if (stream_faults_.fire(SimFault::DarkDrift)) dark_drift_dn_ += 2;
    const bool stall = stream_faults_.fire(SimFault::StallIn);
    const bool unplug = stream_faults_.fire(SimFault::Unplug);

    // The sensor temperature during this exposure (it changes slowly against a frame time).
    std::vector<uint16_t> codes;
    render(codes, int(filter_), exposure_s, temperature_c_, id, saturate);
    const size_t bpp = u3v::bytes_per_pixel(pixel_format_);
    std::vector<uint8_t> payload(codes.size() * bpp);
    for (size_t i = 0; i < codes.size(); ++i) {
        if (pixel_format_ == u3v::kPfncMono8)
            payload[i] = uint8_t(codes[i] >> (config_.sensor.adc_bits - 8));
        else if (pixel_format_ == u3v::kPfncMono16)
            u3v::put_u16(payload.data() + 2 * i, uint16_t(codes[i] << (16 - config_.sensor.adc_bits)));
        else
            u3v::put_u16(payload.data() + 2 * i, codes[i]);
    }
    const size_t full = payload.size();
    size_t valid = full;
    if (partial) valid = std::max<size_t>(u3v::kMaxPacketSize, full / 2 / u3v::kMaxPacketSize * u3v::kMaxPacketSize);
    valid = std::min(valid, full);

    PendingFrame pf;
    pf.ready_s = ready;
    if (!missing_leader) {
        u3v::Leader l;
        l.block_id = id;
        l.timestamp_ns = uint64_t(std::llround(start * 1e9));
        l.pixel_format = pixel_format_;
        l.width = width_;
        l.height = height_;
        l.offset_x = offset_x_;
        l.offset_y = offset_y_;
        pf.segments.push_back(u3v::encode_leader(l));
    }
    // Payload in the host's transfer schedule: count × transfer size, final1, final2.
    size_t at = 0;
    auto take = [&](size_t n) {
        n = std::min(n, valid - at);
        if (n == 0) return;
        pf.segments.emplace_back(payload.begin() + std::ptrdiff_t(at), payload.begin() + std::ptrdiff_t(at + n));
        at += n;
    };
    for (uint32_t i = 0; i < si_transfer_count_ && at < valid; ++i) take(si_transfer_size_);
    take(si_final1_);
    take(si_final2_);
    if (short_read) {
        const size_t first = missing_leader ? 0 : 1;
        if (pf.segments.size() > first) {
            auto& seg = pf.segments[first];
            seg.resize(seg.size() - std::max<size_t>(1, seg.size() / 4));
        }
    }
    u3v::Trailer t;
    t.block_id = id;
    t.status = valid < full ? u3v::kStatusDataDiscarded : u3v::kStatusSuccess;
    t.valid_payload_size = valid + (garbled ? 4096 : 0);
    t.size_y = uint32_t(valid / std::max<size_t>(1, size_t(width_) * bpp));
    pf.segments.push_back(u3v::encode_trailer(t));
    if (stall) pf.stall_after = int(pf.segments.size() / 2);
    if (unplug) pf.unplug_after = std::min<int>(2, int(pf.segments.size()) - 1);
    frame_ = std::move(pf);
}

UsbTransferStatus CameraSimulator::serve_stream(size_t max_length, double deadline_s, std::vector<uint8_t>& data) {
    if (halted_[2]) return UsbTransferStatus::Stall;
    if (!(si_control_ & u3v::sirm::kControlStreamEnable) || !acquiring_) return UsbTransferStatus::NotReady;
    if (!frame_) schedule_frame();
    if (frame_->ready_s > deadline_s) return UsbTransferStatus::NotReady;
    clock_->advance_to(frame_->ready_s);
    if (frame_->unplug_after == 0) {
        frame_.reset();
        connected_ = false;
        kLog.debug("fault: unplugged mid-frame");
        return UsbTransferStatus::NoDevice;
    }
    if (frame_->stall_after == 0) {
        frame_.reset();
        halted_[2] = true;
        return UsbTransferStatus::Stall;
    }
    std::vector<uint8_t>& seg = frame_->segments.front();
    if (seg.size() > max_length) {
        // The host's buffer ends inside this transfer: it gets what fits, the rest follows.
        data.assign(seg.begin(), seg.begin() + std::ptrdiff_t(max_length));
        seg.erase(seg.begin(), seg.begin() + std::ptrdiff_t(max_length));
    } else {
        data = std::move(seg);
        frame_->segments.pop_front();
    }
    if (frame_->unplug_after > 0) --frame_->unplug_after;
    if (frame_->stall_after > 0) --frame_->stall_after;
    if (frame_->segments.empty()) frame_.reset();
    return UsbTransferStatus::Ok;
}

// --- test hooks -----------------------------------------------------------------------------------

void CameraSimulator::unplug() {
    std::lock_guard lock(mutex_);
    connected_ = false;
}

void CameraSimulator::replug() {
    std::lock_guard lock(mutex_);
    update_temperature();
    connected_ = true;
    power_on_defaults();
    halted_[0] = halted_[1] = false;
    halted_[2] = true;  // Aravis #301: the stream endpoint needs a clear halt after a replug
}

void CameraSimulator::set_faults(FaultInjector faults) {
    std::lock_guard lock(mutex_);
    control_faults_ = std::move(faults);
}
void CameraSimulator::set_stream_faults(FaultInjector faults) {
    std::lock_guard lock(mutex_);
    stream_faults_ = std::move(faults);
}
int64_t CameraSimulator::control_faults_fired(SimFault fault) const {
    std::lock_guard lock(mutex_);
    return control_faults_.fired(fault);
}
int64_t CameraSimulator::stream_faults_fired(SimFault fault) const {
    std::lock_guard lock(mutex_);
    return stream_faults_.fired(fault);
}

void CameraSimulator::set_fixed_geometry(const DirectionPair<double>& geometry) {
    std::lock_guard lock(mutex_);
    fixed_geometry_ = geometry;
}
void CameraSimulator::set_flat_field(double photons_per_s) {
    std::lock_guard lock(mutex_);
    flat_field_ = std::max(0.0, photons_per_s);
}
void CameraSimulator::clear_flat_field() {
    std::lock_guard lock(mutex_);
    flat_field_.reset();
}
void CameraSimulator::set_ambient_temperature_c(double temperature_c) {
    std::lock_guard lock(mutex_);
    update_temperature();
    ambient_c_ = temperature_c;
    temperature_c_ = temperature_c;  // the test bench soaks the camera at the new temperature
}
double CameraSimulator::sensor_temperature_c() const {
    std::lock_guard lock(mutex_);
    const_cast<CameraSimulator*>(this)->update_temperature();
    return temperature_c_;
}

std::vector<SimTransfer> CameraSimulator::transfer_log() const {
    std::lock_guard lock(mutex_);
    return {log_.begin(), log_.end()};
}
void CameraSimulator::clear_transfer_log() {
    std::lock_guard lock(mutex_);
    log_.clear();
}
bool CameraSimulator::acquiring() const {
    std::lock_guard lock(mutex_);
    return acquiring_;
}
uint64_t CameraSimulator::frames_produced() const {
    std::lock_guard lock(mutex_);
    return frames_produced_;
}

}  // namespace brdfkit
