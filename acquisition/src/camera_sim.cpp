// camera_sim.cpp — the simulated U3V-style camera (camera_sim.h): construction (bootstrap
// registers, fixed-pattern maps, the ground truth's bands per filter), the USB endpoints and the
// test hooks. The control channel is camera_sim_gencp.cpp's, the sensor camera_sim_sensor.cpp's,
// the stream camera_sim_stream.cpp's; wire formats in u3v_protocol.h.
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/acquisition/device_ids.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/hash.h>
#include <brdfkit/core/log.h>

#include "camera_sim_internal.h"
#include "u3v_protocol.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>

namespace brdfkit {

namespace u3v = internal::u3v;
using internal::camera_sim::kGenicamXmlAddress;
using internal::camera_sim::kManifestAddress;
using internal::camera_sim::kManifestSize;
using internal::camera_sim::kSbrmAddress;
using internal::camera_sim::kSirmAddress;

namespace {

const Logger kLog("acquisition.camera_sim");

constexpr size_t kLogCapacity = 20000;
constexpr size_t kLogHead = 64;

void put_string(std::vector<uint8_t>& image, uint64_t at, const std::string& s) {
    const size_t n = std::min(s.size(), u3v::abrm::kStringSize - 1);
    std::memcpy(image.data() + at, s.data(), n);
}

// One entry: the uncompressed GenApi 1.1 device XML, file version 1.0.0, with its SHA-1.
void write_manifest(uint8_t* table) {
    namespace m = u3v::manifest;
    const std::span<const uint8_t> xml = internal::embedded::camera_sim_genicam_xml();
    const std::span<const uint8_t> sha1 = internal::embedded::camera_sim_genicam_xml_sha1();
    BRDFKIT_CHECK(sha1.size() == m::kSha1Size);
    u3v::put_u64(table + m::kEntryCount, 1);
    uint8_t* e = table + m::kFirstEntry;
    u3v::put_u32(e + m::kFileVersion, m::file_version(1, 0, 0));
    u3v::put_u32(e + m::kFileFormatInfo, m::file_format_info(m::kFileTypeDeviceXml, m::kCompressionNone, 1, 1));
    u3v::put_u64(e + m::kRegisterAddress, kGenicamXmlAddress);
    u3v::put_u64(e + m::kFileSize, xml.size());
    std::copy(sha1.begin(), sha1.end(), e + m::kSha1);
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
    build_bootstrap_image(serial);
    make_fixed_pattern_maps(seed);
    map_bands_to_filters();
    const double c45 = std::sqrt(0.5);
    fixed_geometry_ = {Vec3d{c45, 0, c45}, Vec3d{0, 0, 1}};
    ambient_c_ = config_.sensor.ambient_temperature_c;
    temperature_c_ = ambient_c_;
    temperature_time_s_ = clock_->now_s();
    power_on_defaults();
}

CameraSimulator::~CameraSimulator() = default;

// The ABRM, SBRM and manifest table: identity strings, capabilities, where the SIRM and the
// GenICam XML are.
void CameraSimulator::build_bootstrap_image(const std::string& serial) {
    bootstrap_.assign(kManifestAddress + kManifestSize, 0);
    uint8_t* b = bootstrap_.data();
    u3v::put_u32(b + u3v::abrm::kGenCpVersion, 0x00010000);  // GenCP 1.0
    put_string(bootstrap_, u3v::abrm::kManufacturerName, "brdfkit");
    put_string(bootstrap_, u3v::abrm::kModelName, "U3V-SIM-1");
    put_string(bootstrap_, u3v::abrm::kFamilyName, "brdfkit simulated cameras");
    put_string(bootstrap_, u3v::abrm::kDeviceVersion, "1.0");
    put_string(bootstrap_, u3v::abrm::kManufacturerInfo, "EMVA 1288 sensor model, filter wheel");
    put_string(bootstrap_, u3v::abrm::kSerialNumber, serial);
    // String encoding ASCII (bits 4..7 = 0).
    u3v::put_u64(b + u3v::abrm::kDeviceCapability,
                 u3v::capability::kFamilyName | u3v::capability::kSbrm | u3v::capability::kWrittenLength);
    u3v::put_u32(b + u3v::abrm::kMaxDeviceResponseTime, uint32_t(config_.max_device_response_ms));
    u3v::put_u64(b + u3v::abrm::kManifestTableAddress, kManifestAddress);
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
    write_manifest(b + kManifestAddress);
}

// The DSNU and PRNU maps, from the seed alone.
void CameraSimulator::make_fixed_pattern_maps(uint64_t seed) {
    const SensorModel& sm = config_.sensor;
    const size_t n = size_t(sm.width) * size_t(sm.height);
    std::mt19937_64 rng(splitmix64(seed ^ 0xD5A0F1E7ull));
    std::normal_distribution<double> normal(0, 1);
    dsnu_e_.resize(n);
    prnu_.resize(n);
    for (size_t i = 0; i < n; ++i) dsnu_e_[i] = float(sm.dsnu_e * normal(rng));
    for (size_t i = 0; i < n; ++i) prnu_[i] = float(std::max(0.0, 1 + sm.prnu * normal(rng)));
}

// Ground-truth bands per filter: r/g/b (or wavelengths) to the colour filters, the clear filter
// sees the mean of the r, g, b bands (or "y", or every band).
void CameraSimulator::map_bands_to_filters() {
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
}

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
void CameraSimulator::set_ambient_temperature_c(double temperature_c) {
    std::lock_guard lock(mutex_);
    update_temperature();
    ambient_c_ = temperature_c;
    temperature_c_ = temperature_c;  // the test bench soaks the camera at the new temperature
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

}  // namespace brdfkit
