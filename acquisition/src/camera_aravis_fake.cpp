// camera_aravis_fake.cpp — the simulated bench's GigE Vision camera (camera_aravis.h): Aravis' fake
// GV camera on 127.0.0.1 with brdfkit's SFNC feature XML, each frame the camera simulator's
// sensor answer for the exposure, gain, window, pixel format and filter the fake camera's
// registers hold. docs/camera.md, "The Aravis fake GigE Vision camera".
#include <brdfkit/acquisition/camera_aravis.h>
#include <brdfkit/core/log.h>

#include "aravis_util.h"

#include <glib/gstdio.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

namespace brdfkit {

namespace {

using internal::GObjectPtr;

const Logger kLog("acquisition.aravis");

// brdfkit's registers in the fake camera's memory (acquisition/genicam/brdfkit-gv-sim.xml).
constexpr guint32 kTemperatureRegister = 0x1000;  // hundredths of a degree Celsius, signed
constexpr guint32 kBlackLevelRegister = 0x1004;   // hundredths of a 12-bit DN
constexpr guint32 kFilterWheelRegister = 0x1008;  // 0 clear, 1 red, 2 green, 3 blue
// GigE Vision bootstrap registers (GigE Vision 2.0, table 28) holding the identity strings.
constexpr guint32 kManufacturerNameOffset = 0x48, kModelNameOffset = 0x68;

constexpr const char* kLoopback = "127.0.0.1";

void write_string(ArvFakeCamera* fake, guint32 address, const std::string& s, size_t field) {
    std::string padded = s.substr(0, field - 1);
    padded.resize(field, '\0');
    arv_fake_camera_write_memory(fake, address, guint32(field), padded.data());
}

}  // namespace

struct AravisFakeGvCamera::Impl {
    std::shared_ptr<CameraSimulator> sensor;
    GObjectPtr<ArvGvFakeCamera> gv;
    ArvFakeCamera* fake = nullptr;  // owned by gv
    std::atomic<int64_t> served{0};
    std::atomic<int> delay_ms{0};

    void publish_temperature() {
        const double t = sensor->sensor_temperature_c();
        arv_fake_camera_write_register(fake, kTemperatureRegister, guint32(gint32(std::lround(t * 100))));
    }

    // Called by the fake camera's thread for every frame it sends (the fill-pattern hook).
    static void fill(ArvBuffer* buffer, void* data, guint32 exposure_us, guint32 gain, ArvPixelFormat format) {
        auto* self = static_cast<Impl*>(data);
        if (const int delay = self->delay_ms.exchange(0); delay > 0) g_usleep(gulong(delay) * 1000);
        gint x = 0, y = 0, w = 0, h = 0;
        arv_buffer_get_image_region(buffer, &x, &y, &w, &h);
        guint32 filter = 0;
        arv_fake_camera_read_register(self->fake, kFilterWheelRegister, &filter);
        SensorExposure e;
        e.exposure_us = std::max<guint32>(exposure_us, 1);
        e.gain_db = gain * 0.01;
        e.filter = int(std::min<guint32>(filter, 3));
        e.width = w;
        e.height = h;
        e.offset_x = x;
        e.offset_y = y;
        auto codes = self->sensor->expose(e);
        if (!codes) {
            kLog.error("fake GigE Vision camera: " + codes.error().message);
            return;
        }
        // The fake camera checked that the buffer holds its payload (width × height × the
        // format's bytes) before calling; Aravis' own fill patterns write it the same way.
        size_t ignored = 0;
        auto* out = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &ignored)));
        const int adc_bits = self->sensor->sensor().adc_bits;
        for (size_t i = 0; i < codes->size(); ++i) {
            const uint16_t c = (*codes)[i];
            if (format == ARV_PIXEL_FORMAT_MONO_8) {
                out[i] = uint8_t(c >> (adc_bits - 8));
            } else {
                const uint16_t v = format == ARV_PIXEL_FORMAT_MONO_16 ? uint16_t(c << (16 - adc_bits)) : c;
                out[2 * i] = uint8_t(v & 0xff);
                out[2 * i + 1] = uint8_t(v >> 8);
            }
        }
        self->publish_temperature();
        ++self->served;
    }
};

AravisFakeGvCamera::AravisFakeGvCamera(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

AravisFakeGvCamera::~AravisFakeGvCamera() { stop(); }

Result<std::unique_ptr<AravisFakeGvCamera>> AravisFakeGvCamera::start(std::shared_ptr<CameraSimulator> sensor,
                                                                      const std::string& serial) {
    // Aravis' fake camera reads its XML from a file: the embedded one, written out for it.
    gchar* path = nullptr;
    internal::GErrorHolder e;
    const gint fd = g_file_open_tmp("brdfkit-gv-sim-XXXXXX.xml", &path, e.out());
    if (fd < 0) return internal::aravis_error(e, "fake GigE Vision camera: writing its GenICam XML");
    const std::span<const uint8_t> xml = internal::embedded::gv_sim_genicam_xml();
    const bool written = write(fd, xml.data(), xml.size()) == ssize_t(xml.size());
    close(fd);
    auto impl = std::make_unique<Impl>();
    impl->sensor = std::move(sensor);
    if (written) impl->gv.reset(arv_gv_fake_camera_new_full(kLoopback, serial.c_str(), path));
    g_unlink(path);
    g_free(path);
    if (!impl->gv || !arv_gv_fake_camera_is_running(impl->gv.get()))
        return unexpected(ErrorCode::Unsupported,
                          std::string("fake GigE Vision camera on ") + kLoopback +
                              ": Aravis could not start it (is the GVCP port 3956 taken by another one?)");
    impl->fake = arv_gv_fake_camera_get_fake_camera(impl->gv.get());
    ArvFakeCamera* fake = impl->fake;
    const SensorModel& sm = impl->sensor->sensor();
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_WIDTH, guint32(sm.width));
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_HEIGHT, guint32(sm.height));
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, guint32(sm.width));
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, guint32(sm.height));
    arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT, ARV_PIXEL_FORMAT_MONO_12);
    arv_fake_camera_write_register(fake, kBlackLevelRegister, guint32(std::lround(sm.black_offset_dn * 100)));
    arv_fake_camera_write_register(fake, kFilterWheelRegister, 0);
    write_string(fake, kManufacturerNameOffset, "brdfkit", 32);
    write_string(fake, kModelNameOffset, "GV-SIM-1", 32);
    // A software trigger is served at the fake camera's next tick: 1 ms, not its default 40 ms.
    arv_fake_camera_set_trigger_frequency(fake, 1000.0);
    arv_fake_camera_set_fill_pattern(fake, &Impl::fill, impl.get());
    impl->publish_temperature();
    kLog.info(std::string("fake GigE Vision camera serial ") + serial + " on " + kLoopback);
    return std::unique_ptr<AravisFakeGvCamera>(new AravisFakeGvCamera(std::move(impl)));
}

std::string AravisFakeGvCamera::device_id() const { return kLoopback; }

void AravisFakeGvCamera::stop() {
    if (impl_ && impl_->gv) {
        impl_->gv.reset();  // joins the GVCP/GVSP thread
        impl_->fake = nullptr;
    }
}

bool AravisFakeGvCamera::running() const { return impl_ && impl_->gv; }

void AravisFakeGvCamera::delay_next_frame_ms(int ms) { impl_->delay_ms = ms; }

int64_t AravisFakeGvCamera::frames_served() const { return impl_->served; }

}  // namespace brdfkit
