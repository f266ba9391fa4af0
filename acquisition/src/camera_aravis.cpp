// camera_aravis.cpp — GenICam cameras through Aravis (camera_aravis.h): enumeration, features by
// their SFNC names with fallbacks, limits read from the camera's nodes, and software-triggered
// single frames from a stream with timeouts and retries. docs/camera.md, "Cameras through Aravis".
#include <brdfkit/acquisition/camera_aravis.h>
#include <brdfkit/core/log.h>

#include "aravis_util.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <optional>

namespace brdfkit {

namespace internal {

ErrorCode GErrorHolder::code() const {
    if (!error_) return ErrorCode::Protocol;
    if (error_->domain == ARV_DEVICE_ERROR) {
        switch (error_->code) {
            case ARV_DEVICE_ERROR_NOT_FOUND: return ErrorCode::NotFound;
            case ARV_DEVICE_ERROR_NOT_CONNECTED: return ErrorCode::NotConnected;
            case ARV_DEVICE_ERROR_TIMEOUT: return ErrorCode::Timeout;
            case ARV_DEVICE_ERROR_TRANSFER_ERROR: return ErrorCode::Transfer;
            case ARV_DEVICE_ERROR_FEATURE_NOT_FOUND: return ErrorCode::Unsupported;
            case ARV_DEVICE_ERROR_PROTOCOL_ERROR_ACCESS_DENIED:
            case ARV_DEVICE_ERROR_PROTOCOL_ERROR_WRITE_PROTECT:
            case ARV_DEVICE_ERROR_NOT_CONTROLLER: return ErrorCode::Unsupported;
            default: return ErrorCode::Protocol;
        }
    }
    if (error_->domain == ARV_GC_ERROR) {
        switch (error_->code) {
            case ARV_GC_ERROR_OUT_OF_RANGE: return ErrorCode::InvalidArgument;
            case ARV_GC_ERROR_NODE_NOT_FOUND:
            case ARV_GC_ERROR_PROPERTY_NOT_DEFINED:
            case ARV_GC_ERROR_ENUM_ENTRY_NOT_FOUND: return ErrorCode::Unsupported;
            default: return ErrorCode::Protocol;
        }
    }
    return ErrorCode::Protocol;
}

Unexpected aravis_error(const GErrorHolder& error, const std::string& what) {
    return unexpected(error.code(), what + ": " + error.message());
}

}  // namespace internal

namespace {

using internal::aravis_error;
using internal::GErrorHolder;
using internal::GObjectPtr;

const Logger kLog("acquisition.aravis");

std::string or_empty(const char* s) { return s ? s : ""; }

// A feature under its SFNC name or, on older cameras, the name before SFNC 2.0.
struct FeatureNames {
    const char* sfnc;
    const char* fallback;  // nullptr: no fallback
};
constexpr FeatureNames kExposure{"ExposureTime", "ExposureTimeAbs"};
constexpr FeatureNames kGain{"Gain", "GainRaw"};  // GainRaw: device units, not dB (see set_gain_db)
constexpr FeatureNames kTemperature{"DeviceTemperature", "SensorTemperature"};
constexpr FeatureNames kFilterWheel{"FilterSelect", nullptr};  // brdfkit's, docs/camera.md

class AravisCamera final : public CameraDevice {
  public:
    static Result<std::unique_ptr<CameraDevice>> open(const std::string& device_id, AravisCameraOptions options);
    ~AravisCamera() override { close(); }

    const CameraIdentity& identify() const override { return identity_; }
    std::string describe() const override { return name_; }

    Result<void> set_exposure_us(double exposure_us) override;
    Result<double> exposure_us() override;
    Result<void> set_gain_db(double gain_db) override;
    Result<void> set_pixel_format(PixelFormat format) override;
    Result<void> set_roi(const Roi& roi) override;
    Result<void> set_filter(ColorFilter filter) override;
    Result<double> temperature_c() override;
    Result<void> stop_acquisition() override;
    bool acquiring() const override { return acquiring_; }
    Result<void> grab(Frame& frame) override;
    const CameraStats& stats() const override { return stats_; }
    void close() override;

  private:
    AravisCamera(GObjectPtr<ArvCamera> camera, std::string name, AravisCameraOptions options)
        : camera_(std::move(camera)), name_(std::move(name)), options_(options) {}

    Result<void> connected() const {
        if (!camera_) return unexpected(ErrorCode::NotConnected, name_ + ": closed");
        if (control_lost_) return unexpected(ErrorCode::NotConnected, name_ + ": control lost (no heartbeat answer)");
        return {};
    }
    // A control access that timed out after Aravis' own resends (GVCP: each 3 times) is a camera
    // that stopped answering — powered off, cable pulled — not a slow one: NotConnected, so the
    // capture re-opens the camera instead of retrying a dead handle.
    Unexpected control_error(const GErrorHolder& e, const std::string& what) const {
        if (e.code() == ErrorCode::Timeout)
            return unexpected(ErrorCode::NotConnected, what + ": the camera stopped answering (" + e.message() + ")");
        return aravis_error(e, what);
    }
    static void on_control_lost(ArvDevice*, gpointer self) {
        static_cast<AravisCamera*>(self)->control_lost_ = true;
    }
    // The first of `names` the camera offers, or nullptr.
    const char* feature(const FeatureNames& names) const;
    Result<const char*> required_feature(const FeatureNames& names) const;
    Result<void> set_float_within_limits(const char* name, double value, const char* unit);
    // The value of the first of `names` the camera offers.
    Result<double> read_float(const FeatureNames& names);
    Result<void> configure();
    Result<void> start();
    Result<void> grab_once(Frame& frame, int timeout_ms);

    GObjectPtr<ArvCamera> camera_;
    GObjectPtr<ArvStream> stream_;
    std::string name_;
    AravisCameraOptions options_;
    CameraIdentity identity_;
    CameraStats stats_;
    bool acquiring_ = false;
    bool software_trigger_ = false;
    std::atomic<bool> control_lost_{false};  // set from Aravis' heartbeat thread
    double exposure_us_ = 0, gain_db_ = 0;
    ColorFilter filter_ = ColorFilter::Clear;
    Roi roi_;
};

const char* AravisCamera::feature(const FeatureNames& names) const {
    for (const char* n : {names.sfnc, names.fallback}) {
        if (!n) continue;
        GErrorHolder e;
        if (arv_camera_is_feature_available(camera_.get(), n, e.out())) return n;
    }
    return nullptr;
}

Result<const char*> AravisCamera::required_feature(const FeatureNames& names) const {
    BRDFKIT_TRY(connected());
    if (const char* n = feature(names)) return n;
    return unexpected(ErrorCode::Unsupported, name_ + ": the camera has no feature " + names.sfnc +
                                                  (names.fallback ? std::string(" nor ") + names.fallback : ""));
}

// The camera's declared [min, max] and increment, checked before writing: Aravis writes what it
// is given, and a camera clamps or refuses an out-of-range value in its own way.
Result<void> AravisCamera::set_float_within_limits(const char* name, double value, const char* unit) {
    GErrorHolder e;
    double lo = 0, hi = 0;
    arv_camera_get_float_bounds(camera_.get(), name, &lo, &hi, e.out());
    if (e) return control_error(e, name_ + ": reading the limits of " + name);
    if (!(value >= lo && value <= hi))
        return unexpected(ErrorCode::InvalidArgument, name_ + ": " + name + " " + str(value) + " " + unit +
                                                          " is outside the camera's range [" + str(lo) +
                                                          ", " + str(hi) + "] " + unit);
    const double inc = arv_camera_get_float_increment(camera_.get(), name, e.out());
    if (!e && inc > 0) value = std::clamp(lo + std::round((value - lo) / inc) * inc, lo, hi);
    arv_camera_set_float(camera_.get(), name, value, e.out());
    if (e) return control_error(e, name_ + ": setting " + name + " to " + str(value) + " " + unit);
    return {};
}

Result<double> AravisCamera::read_float(const FeatureNames& names) {
    auto name = required_feature(names);
    if (!name) return name.error();
    GErrorHolder e;
    const double v = arv_camera_get_float(camera_.get(), *name, e.out());
    if (e) return control_error(e, name_ + ": reading " + std::string(*name));
    return v;
}

Result<void> AravisCamera::set_exposure_us(double requested_us) {
    auto name = required_feature(kExposure);
    if (!name) return name.error();
    BRDFKIT_TRY(set_float_within_limits(*name, requested_us, "us"));
    // What the camera applies, which is what a frame is tagged with (never the request).
    auto applied = exposure_us();
    if (!applied) return applied.error();
    exposure_us_ = *applied;
    return {};
}

Result<double> AravisCamera::exposure_us() { return read_float(kExposure); }

Result<void> AravisCamera::set_gain_db(double gain_db) {
    BRDFKIT_TRY(connected());
    if (feature({kGain.sfnc, nullptr})) {
        BRDFKIT_TRY(set_float_within_limits(kGain.sfnc, gain_db, "dB"));
        GErrorHolder e;
        gain_db_ = arv_camera_get_float(camera_.get(), kGain.sfnc, e.out());
        if (e) return control_error(e, name_ + ": reading Gain");
        return {};
    }
    // GainRaw is in device units whose scale only the vendor documents: only 0 dB (the raw
    // minimum) is meaningful without it.
    if (feature({kGain.fallback, nullptr}) && gain_db == 0) {
        GErrorHolder e;
        gint64 lo = 0, hi = 0;
        arv_camera_get_integer_bounds(camera_.get(), kGain.fallback, &lo, &hi, e.out());
        if (!e) arv_camera_set_integer(camera_.get(), kGain.fallback, lo, e.out());
        if (e) return control_error(e, name_ + ": setting GainRaw to its minimum");
        gain_db_ = 0;
        return {};
    }
    return unexpected(ErrorCode::Unsupported,
                      name_ + ": the camera has no Gain in dB (GainRaw's unit is the vendor's); only 0 dB can be set");
}

Result<void> AravisCamera::set_pixel_format(PixelFormat format) {
    BRDFKIT_TRY(connected());
    if (acquiring_) BRDFKIT_TRY(stop_acquisition());
    GErrorHolder e;
    arv_camera_set_pixel_format(camera_.get(), ArvPixelFormat(format), e.out());
    if (e) return control_error(e, name_ + ": setting PixelFormat " + to_string(format));
    return {};
}

// Width, height and offsets rounded to the camera's increments would be another window than the
// one asked for; a window that is not on the increments is refused instead.
Result<void> AravisCamera::set_roi(const Roi& roi) {
    BRDFKIT_TRY(connected());
    if (acquiring_) BRDFKIT_TRY(stop_acquisition());
    const struct {
        const char* name;
        int value;
    } axes[] = {{"Width", roi.width}, {"Height", roi.height}, {"OffsetX", roi.offset_x}, {"OffsetY", roi.offset_y}};
    for (const auto& a : axes) {
        GErrorHolder e;
        const gint64 inc = arv_camera_get_integer_increment(camera_.get(), a.name, e.out());
        if (!e && inc > 1 && a.value % inc != 0)
            return unexpected(ErrorCode::InvalidArgument, name_ + ": " + a.name + " " + std::to_string(a.value) +
                                                              " is not a multiple of the camera's increment " +
                                                              std::to_string(inc));
    }
    if (roi.offset_x + roi.width > identity_.sensor_width || roi.offset_y + roi.height > identity_.sensor_height ||
        roi.width < 1 || roi.height < 1 || roi.offset_x < 0 || roi.offset_y < 0)
        return unexpected(ErrorCode::InvalidArgument, name_ + ": window " + roi.to_string() + " is off the " +
                                                          std::to_string(identity_.sensor_width) + "x" +
                                                          std::to_string(identity_.sensor_height) + " sensor");
    GErrorHolder e;
    arv_camera_set_region(camera_.get(), roi.offset_x, roi.offset_y, roi.width, roi.height, e.out());
    if (e) return control_error(e, name_ + ": setting the window " + roi.to_string());
    roi_ = roi;
    return {};
}

Result<void> AravisCamera::set_filter(ColorFilter filter) {
    BRDFKIT_TRY(connected());
    const char* name = feature(kFilterWheel);
    if (!name) {
        if (filter == ColorFilter::Clear) return {};
        return unexpected(ErrorCode::Unsupported, name_ + ": no filter wheel (feature " + kFilterWheel.sfnc +
                                                      "): a monochrome camera without one measures one band, clear");
    }
    // The entries of brdfkit's FilterSelect enumeration (acquisition/genicam/brdfkit-gv-sim.xml).
    static constexpr const char* kEntries[] = {"Clear", "Red", "Green", "Blue"};
    const char* entry = kEntries[std::min<size_t>(size_t(filter), 3)];
    GErrorHolder e;
    arv_camera_set_string(camera_.get(), name, entry, e.out());
    if (e) return control_error(e, name_ + ": setting " + std::string(name) + " to " + entry);
    filter_ = filter;
    return {};
}

Result<double> AravisCamera::temperature_c() { return read_float(kTemperature); }

Result<void> AravisCamera::configure() {
    GErrorHolder e;
    arv_camera_set_acquisition_mode(camera_.get(), ARV_ACQUISITION_MODE_CONTINUOUS, e.out());
    if (e) return control_error(e, name_ + ": setting AcquisitionMode Continuous");
    // One frame per exposure: the camera exposes when told, so no frame taken with the previous
    // settings is mistaken for one with the new (docs/camera.md, "Cameras through Aravis").
    software_trigger_ = arv_camera_is_software_trigger_supported(camera_.get(), e.out());
    if (software_trigger_) {
        arv_camera_set_trigger(camera_.get(), "Software", e.out());
        if (e) return control_error(e, name_ + ": setting TriggerMode On, TriggerSource Software");
    } else {
        kLog.warning(name_ + ": no software trigger; frames are taken from the free-running stream");
    }
    if (arv_camera_is_gv_device(camera_.get())) {
        if (options_.gige_packet_size > 0)
            arv_camera_gv_set_packet_size(camera_.get(), options_.gige_packet_size, e.out());
        else
            arv_camera_gv_auto_packet_size(camera_.get(), e.out());
        if (e) kLog.warning(name_ + ": packet size: " + e.message());
    }
    return {};
}

Result<std::unique_ptr<CameraDevice>> AravisCamera::open(const std::string& device_id, AravisCameraOptions options) {
    GErrorHolder e;
    GObjectPtr<ArvCamera> camera(arv_camera_new(device_id.empty() ? nullptr : device_id.c_str(), e.out()));
    const std::string label = "camera aravis:" + (device_id.empty() ? std::string("<first>") : device_id);
    if (!camera) {
        if (!e) return unexpected(ErrorCode::NotFound, label + ": Aravis found no such camera");
        return aravis_error(e, label);
    }
    std::unique_ptr<AravisCamera> c(new AravisCamera(std::move(camera), label, options));
    ArvCamera* cam = c->camera_.get();
    CameraIdentity& id = c->identity_;
    id.manufacturer = or_empty(arv_camera_get_vendor_name(cam, e.out()));
    id.model = or_empty(arv_camera_get_model_name(cam, e.out()));
    id.serial = or_empty(arv_camera_get_device_serial_number(cam, e.out()));
    if (id.serial.empty()) id.serial = or_empty(arv_camera_get_device_id(cam, e.out()));
    id.device_version = "aravis " + std::to_string(arv_get_major_version()) + "." +
                        std::to_string(arv_get_minor_version()) + "." + std::to_string(arv_get_micro_version());
    gint sw = 0, sh = 0;
    arv_camera_get_sensor_size(cam, &sw, &sh, e.out());
    if (e) return aravis_error(e, label + ": reading SensorWidth/SensorHeight");
    id.sensor_width = sw;
    id.sensor_height = sh;
    c->name_ = label + " (" + id.manufacturer + " " + id.model + " serial " + id.serial + ")";
    g_signal_connect(arv_camera_get_device(cam), "control-lost", G_CALLBACK(&AravisCamera::on_control_lost), c.get());
    BRDFKIT_TRY(c->configure());
    kLog.info("opened " + c->name_);
    return std::unique_ptr<CameraDevice>(std::move(c));
}

// A fresh stream each time: stop_acquisition() drops the old one with every buffer it held, so a
// frame that arrives after its wait ended cannot answer a later trigger.
Result<void> AravisCamera::start() {
    GErrorHolder e;
    stream_.reset(arv_camera_create_stream(camera_.get(), nullptr, nullptr, e.out()));
    if (!stream_) return control_error(e, name_ + ": creating the stream");
    const guint payload = arv_camera_get_payload(camera_.get(), e.out());
    if (e) return control_error(e, name_ + ": reading PayloadSize");
    for (int i = 0; i < std::max(1, options_.buffers); ++i)
        arv_stream_push_buffer(stream_.get(), arv_buffer_new(payload, nullptr));
    arv_camera_start_acquisition(camera_.get(), e.out());
    if (e) return control_error(e, name_ + ": AcquisitionStart");
    acquiring_ = true;
    return {};
}

Result<void> AravisCamera::stop_acquisition() {
    BRDFKIT_TRY(connected());
    if (!acquiring_) return {};
    acquiring_ = false;
    GErrorHolder e;
    arv_camera_stop_acquisition(camera_.get(), e.out());
    stream_.reset();  // frees its buffers; the next start queues fresh ones
    if (e) return control_error(e, name_ + ": AcquisitionStop");
    return {};
}

Result<void> AravisCamera::grab_once(Frame& frame, int timeout_ms) {
    GErrorHolder e;
    const guint64 triggered_ns = guint64(g_get_real_time()) * 1000;
    if (software_trigger_) {
        arv_camera_software_trigger(camera_.get(), e.out());
        if (e) return control_error(e, name_ + ": TriggerSoftware");
    }
    const gint64 deadline_us = g_get_monotonic_time() + gint64(timeout_ms) * 1000;
    for (;;) {
        const gint64 left_us = deadline_us - g_get_monotonic_time();
        if (left_us <= 0)
            return unexpected(ErrorCode::Timeout, name_ + ": no frame within " + std::to_string(timeout_ms) + " ms");
        ArvBuffer* raw = arv_stream_timeout_pop_buffer(stream_.get(), guint64(left_us));
        if (!raw)
            return unexpected(ErrorCode::Timeout, name_ + ": no frame within " + std::to_string(timeout_ms) + " ms");
        GObjectPtr<ArvBuffer> buffer(raw);
        const ArvBufferStatus status = arv_buffer_get_status(raw);
        // A frame that began arriving before the trigger answers an earlier one (it was late).
        if (software_trigger_ && arv_buffer_get_system_timestamp(raw) < triggered_ns) {
            ++stats_.lost_frames;
            arv_stream_push_buffer(stream_.get(), buffer.release());
            continue;
        }
        if (status != ARV_BUFFER_STATUS_SUCCESS) {
            ++stats_.partial_frames;
            arv_stream_push_buffer(stream_.get(), buffer.release());
            return unexpected(ErrorCode::Transfer, name_ + ": frame incomplete (Aravis buffer status " +
                                                       std::to_string(int(status)) + ")");
        }
        const int w = arv_buffer_get_image_width(raw), h = arv_buffer_get_image_height(raw);
        size_t size = 0;
        const auto* data = static_cast<const uint8_t*>(arv_buffer_get_data(raw, &size));
        const auto fmt = PixelFormat(uint32_t(arv_buffer_get_image_pixel_format(raw)));
        const size_t bpp = fmt == PixelFormat::Mono8 ? 1 : 2;
        if (w != roi_.width || h != roi_.height || size < size_t(w) * size_t(h) * bpp || !data) {
            ++stats_.stream_errors;
            arv_stream_push_buffer(stream_.get(), buffer.release());
            return unexpected(ErrorCode::Transfer, name_ + ": frame of " + std::to_string(w) + "x" + std::to_string(h) +
                                                       " (" + std::to_string(size) + " bytes), expected the " +
                                                       roi_.to_string() + " window");
        }
        frame.width = w;
        frame.height = h;
        frame.pixel_format = fmt;
        frame.block_id = arv_buffer_get_frame_id(raw);
        frame.timestamp_ns = arv_buffer_get_timestamp(raw);
        frame.pixels.resize(size_t(w) * size_t(h));
        if (bpp == 1) {
            for (size_t i = 0; i < frame.pixels.size(); ++i) frame.pixels[i] = data[i];
        } else {
            for (size_t i = 0; i < frame.pixels.size(); ++i)
                frame.pixels[i] = uint16_t(data[2 * i] | (data[2 * i + 1] << 8));  // PFNC: little-endian
        }
        frame.exposure_us = exposure_us_;
        frame.gain_db = gain_db_;
        frame.filter = filter_;
        frame.offset_x = roi_.offset_x;
        frame.offset_y = roi_.offset_y;
        ++stats_.frames;
        arv_stream_push_buffer(stream_.get(), buffer.release());
        return {};
    }
}

Result<void> AravisCamera::grab(Frame& frame) {
    BRDFKIT_TRY(connected());
    const int timeout_ms = int(std::ceil(exposure_us_ * 1e-3)) + options_.stream_margin_ms;
    Error last{ErrorCode::Timeout, name_ + ": no attempt"};
    for (int attempt = 0; attempt < std::max(1, options_.max_attempts); ++attempt) {
        if (!acquiring_) BRDFKIT_TRY(start());
        auto r = grab_once(frame, timeout_ms);
        if (r) return {};
        last = r.error();
        if (last.code != ErrorCode::Timeout && last.code != ErrorCode::Transfer) return last;
        // The camera may still be busy with the lost frame: start over on a fresh stream.
        ++stats_.control_retries;
        kLog.warning(last.message + "; attempt " + std::to_string(attempt + 1) + " of " +
                     std::to_string(options_.max_attempts));
        (void)stop_acquisition();
    }
    // A camera that stopped answering control is gone, not slow.
    GErrorHolder e;
    (void)arv_camera_get_pixel_format(camera_.get(), e.out());
    if (e && (e.code() == ErrorCode::Timeout || e.code() == ErrorCode::NotConnected))
        return unexpected(ErrorCode::NotConnected, name_ + ": stopped answering (" + e.message() + ")");
    return last;
}

void AravisCamera::close() {
    if (!camera_) return;
    g_signal_handlers_disconnect_by_data(arv_camera_get_device(camera_.get()), this);
    if (acquiring_) {
        GErrorHolder e;
        arv_camera_stop_acquisition(camera_.get(), e.out());
        acquiring_ = false;
    }
    stream_.reset();
    camera_.reset();
}

}  // namespace

std::string AravisDeviceInfo::to_string() const {
    return vendor + " " + model + " serial " + serial + " (" + protocol + ", " + address + "): aravis:" + id;
}

std::vector<AravisDeviceInfo> list_aravis_cameras() {
    arv_update_device_list();
    std::vector<AravisDeviceInfo> out;
    const unsigned n = arv_get_n_devices();
    for (unsigned i = 0; i < n; ++i) {
        AravisDeviceInfo d{or_empty(arv_get_device_id(i)),          or_empty(arv_get_device_vendor(i)),
                           or_empty(arv_get_device_model(i)),       or_empty(arv_get_device_serial_nbr(i)),
                           or_empty(arv_get_device_protocol(i)),    or_empty(arv_get_device_address(i))};
        if (d.protocol == "Fake") continue;  // Aravis' own in-library fake interface
        out.push_back(std::move(d));
    }
    return out;
}

Result<std::unique_ptr<CameraDevice>> open_aravis_camera(const std::string& device_id, AravisCameraOptions options) {
    return AravisCamera::open(device_id, options);
}

}  // namespace brdfkit
