// aravis_u3v_test.cpp — Aravis' own USB3 Vision driver (libaravis, through its C API only) on the
// camera simulator (camera_sim.h) over the real libusb path under umockdev: enumeration, the
// GenICam XML read through the ABRM manifest table, features set by their SFNC names, and frames
// streamed and checked against the EMVA 1288 sensor model (docs/camera.md, "GenICam XML").
#include "umockdev_bench.h"

#include <brdfkit/acquisition/camera_sim.h>

#include <arv.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

namespace brdfkit::test {
namespace {

constexpr const char* kSerial = "CAM-0001";

// Owning handles for the GObjects the test creates (released in reverse order of creation:
// buffers and stream before the camera, the camera before arv_shutdown).
struct GObjectUnref {
    void operator()(gpointer object) const { g_object_unref(object); }
};
template <class T>
using GPtr = std::unique_ptr<T, GObjectUnref>;

struct GErrorFree {
    void operator()(GError* error) const { g_error_free(error); }
};
using ErrorPtr = std::unique_ptr<GError, GErrorFree>;

std::string message(const ErrorPtr& error) { return error ? error->message : "no error"; }

// The frame statistics the test compares with the sensor model.
struct FrameStats {
    int frames = 0;
    double mean_dn = 0;  // mean over every pixel of every frame, in the format's own DN
};

// The ROI the test streams: 64 × 64 at (96, 40). Its payload (8192 bytes at 2 bytes per pixel)
// is a multiple of the simulator's 512-byte SIRM alignment, which Aravis' transfer size assumes
// (docs/camera.md, "GenICam XML").
constexpr int kRoiX = 96, kRoiY = 40, kRoiSize = 64;
constexpr int kFrames = 4;
constexpr double kExposureUs = 10000;
constexpr double kFlatFieldPhotonsPerS = 3e5;

class AravisU3v : public ::testing::Test {
  protected:
    void SetUp() override {
        if (const std::string why = umockdev_unavailable_reason(); !why.empty()) GTEST_SKIP() << why;
        bench_ = std::make_unique<UmockdevBench>();
        CameraSimConfig config;
        // Aravis waits max(5 ms, MaxDeviceResponseTime) of real time for each acknowledgement.
        // Under umockdev every transfer is a socket round trip on a loaded 2-core machine (and
        // slower under ASan), so the simulated device claims 500 ms instead of 50 ms.
        config.max_device_response_ms = 500;
        auto sim = CameraSimulator::create(std::make_shared<VirtualClock>(), kSerial, 11, "analytic:lambert-grey",
                                           nullptr, config);
        ASSERT_TRUE(sim.has_value()) << sim.error().to_string();
        sim_ = *sim;
        bench_->add_device(sim_, 4);
    }
    void TearDown() override {
        camera_.reset();
        arv_shutdown();  // Aravis' interface singletons (and their libusb contexts) go here
        bench_.reset();
    }

    // Aravis' enumeration index of the simulator, or -1.
    static int find_simulator() {
        arv_update_device_list();
        for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
            const char* serial = arv_get_device_serial_nbr(i);
            if (serial && std::string(serial) == kSerial) return int(i);
        }
        return -1;
    }

    void open_camera() {
        const int index = find_simulator();
        ASSERT_GE(index, 0) << "Aravis did not enumerate " << kSerial;
        GError* error = nullptr;
        camera_.reset(arv_camera_new(arv_get_device_id(unsigned(index)), &error));
        ErrorPtr owned(error);
        ASSERT_TRUE(camera_ && !owned) << "arv_camera_new: " << message(owned);
    }

    // Sets the ROI and pixel format by their SFNC names, checks them back.
    void configure(ArvPixelFormat format) {
        GError* error = nullptr;
        arv_camera_set_pixel_format(camera_.get(), format, &error);
        ErrorPtr e1(error);
        ASSERT_FALSE(e1) << "PixelFormat: " << message(e1);
        error = nullptr;
        arv_camera_set_region(camera_.get(), kRoiX, kRoiY, kRoiSize, kRoiSize, &error);
        ErrorPtr e2(error);
        ASSERT_FALSE(e2) << "region: " << message(e2);
        error = nullptr;
        EXPECT_EQ(arv_camera_get_pixel_format(camera_.get(), &error), format);
        gint x = 0, y = 0, w = 0, h = 0;
        arv_camera_get_region(camera_.get(), &x, &y, &w, &h, &error);
        ErrorPtr e3(error);
        ASSERT_FALSE(e3) << message(e3);
        EXPECT_EQ(x, kRoiX);
        EXPECT_EQ(y, kRoiY);
        EXPECT_EQ(w, kRoiSize);
        EXPECT_EQ(h, kRoiSize);
    }

    // Streams kFrames frames through an Aravis stream; every one must be complete and carry the
    // configured geometry and format.
    FrameStats stream(ArvPixelFormat format) {
        FrameStats stats;
        GError* error = nullptr;
        const guint payload = arv_camera_get_payload(camera_.get(), &error);
        ErrorPtr e0(error);
        EXPECT_FALSE(e0) << "PayloadSize: " << message(e0);
        EXPECT_EQ(payload, guint(kRoiSize * kRoiSize * 2));
        error = nullptr;
        GPtr<ArvStream> stream(arv_camera_create_stream(camera_.get(), nullptr, nullptr, &error));
        ErrorPtr e1(error);
        EXPECT_TRUE(stream && !e1) << "arv_camera_create_stream: " << message(e1);
        if (!stream) return stats;
        for (int i = 0; i < kFrames + 2; ++i) arv_stream_push_buffer(stream.get(), arv_buffer_new(payload, nullptr));
        error = nullptr;
        arv_camera_start_acquisition(camera_.get(), &error);
        ErrorPtr e2(error);
        EXPECT_FALSE(e2) << "AcquisitionStart: " << message(e2);
        double sum = 0;
        size_t pixels = 0;
        for (int i = 0; i < kFrames; ++i) {
            GPtr<ArvBuffer> buffer(arv_stream_timeout_pop_buffer(stream.get(), 10'000'000));
            if (!buffer) {
                ADD_FAILURE() << "frame " << i << ": none within 10 s";
                break;
            }
            EXPECT_EQ(arv_buffer_get_status(buffer.get()), ARV_BUFFER_STATUS_SUCCESS) << "frame " << i;
            if (arv_buffer_get_status(buffer.get()) != ARV_BUFFER_STATUS_SUCCESS) continue;
            EXPECT_EQ(arv_buffer_get_image_width(buffer.get()), kRoiSize);
            EXPECT_EQ(arv_buffer_get_image_height(buffer.get()), kRoiSize);
            EXPECT_EQ(arv_buffer_get_image_x(buffer.get()), kRoiX);
            EXPECT_EQ(arv_buffer_get_image_y(buffer.get()), kRoiY);
            EXPECT_EQ(arv_buffer_get_image_pixel_format(buffer.get()), format);
            size_t size = 0;
            const auto* data = static_cast<const uint8_t*>(arv_buffer_get_image_data(buffer.get(), &size));
            EXPECT_EQ(size, size_t(payload));
            for (size_t p = 0; p + 1 < size; p += 2) sum += double(data[p] | (data[p + 1] << 8));
            pixels += size / 2;
            ++stats.frames;
        }
        error = nullptr;
        arv_camera_stop_acquisition(camera_.get(), &error);
        ErrorPtr e3(error);
        EXPECT_FALSE(e3) << "AcquisitionStop: " << message(e3);
        guint64 completed = 0, failures = 0, underruns = 0;
        arv_stream_get_statistics(stream.get(), &completed, &failures, &underruns);
        std::printf("  %s: %d frames, stream statistics: %llu completed, %llu failures, %llu underruns\n",
                    arv_camera_get_pixel_format_as_string(camera_.get(), nullptr), stats.frames,
                    static_cast<unsigned long long>(completed), static_cast<unsigned long long>(failures),
                    static_cast<unsigned long long>(underruns));
        EXPECT_EQ(failures, 0u);
        stats.mean_dn = pixels ? sum / double(pixels) : 0;
        return stats;
    }

    // The sensor model's mean over the ROI and the standard error of a kFrames-frame mean, in
    // 12-bit DN, for a flat field of `photons_per_s` (docs/camera.md, "Sensor model"). The fixed
    // DSNU/PRNU maps are taken over the ROI exactly, so only temporal noise is left:
    // σ²_y = K² (σ²_read + μ_dark + μ_e) + 1/12 per pixel and frame.
    struct Expected {
        double mean_dn = 0, standard_error_dn = 0;
    };
    Expected expected_12bit(double photons_per_s) const {
        const SensorModel& s = sim_->config().sensor;
        const double t = kExposureUs * 1e-6;
        const double k = s.system_gain_at(0);
        const double qe = s.quantum_efficiency[0];  // clear filter, the power-on default
        const double dark_e = s.dark_current_at(s.ambient_temperature_c) * t;
        double signal_e = 0;
        for (int y = kRoiY; y < kRoiY + kRoiSize; ++y)
            for (int x = kRoiX; x < kRoiX + kRoiSize; ++x) {
                const size_t i = size_t(y) * size_t(s.width) + size_t(x);
                signal_e += qe * photons_per_s * t * sim_->prnu_map()[i] + sim_->dsnu_map()[i];
            }
        const double n = double(kRoiSize) * kRoiSize;
        signal_e /= n;
        const double photo_e = qe * photons_per_s * t;
        const double variance = k * k * (s.read_noise_e * s.read_noise_e + dark_e + photo_e) + 1.0 / 12;
        return {s.black_offset_dn + k * (signal_e + dark_e), std::sqrt(variance / (n * kFrames))};
    }

    void set_exposure_and_gain() {
        GError* error = nullptr;
        arv_camera_set_acquisition_mode(camera_.get(), ARV_ACQUISITION_MODE_CONTINUOUS, &error);
        if (!error) arv_camera_set_exposure_time(camera_.get(), kExposureUs, &error);
        if (!error) arv_camera_set_gain(camera_.get(), 0, &error);
        ErrorPtr owned(error);
        ASSERT_FALSE(owned) << message(owned);
    }

    // Streams `format` with the simulator's flat field at `photons_per_s` (0: lens cap) and
    // compares the mean with the model within 5 standard errors (a false failure once in 1.7
    // million runs; the seed is fixed, so a run is repeatable anyway).
    void check_frame_means(ArvPixelFormat format, double photons_per_s) {
        const bool mono16 = format == ARV_PIXEL_FORMAT_MONO_16;
        SCOPED_TRACE(std::string(mono16 ? "Mono16" : "Mono12") + (photons_per_s > 0 ? ", flat field" : ", lens cap"));
        configure(format);
        sim_->set_flat_field(photons_per_s);
        const FrameStats stats = stream(format);
        ASSERT_EQ(stats.frames, kFrames);
        const Expected model = expected_12bit(photons_per_s);
        const double mean_12bit = stats.mean_dn / (mono16 ? 16 : 1);  // Mono16 = the 12-bit code << 4
        std::printf("  mean %.3f DN (12-bit) against the model's %.3f ± %.3f (1 SE)\n", mean_12bit, model.mean_dn,
                    model.standard_error_dn);
        EXPECT_NEAR(mean_12bit, model.mean_dn, 5 * model.standard_error_dn);
        if (photons_per_s == 0) {
            EXPECT_NEAR(mean_12bit, sim_->config().sensor.black_offset_dn, 0.05);
        }
    }

    std::unique_ptr<UmockdevBench> bench_;
    std::shared_ptr<CameraSimulator> sim_;
    GPtr<ArvCamera> camera_;
};

std::string file_contents(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST_F(AravisU3v, EnumeratesTheSimulatorAndReadsItsGenicamXml) {
    const int index = find_simulator();
    ASSERT_GE(index, 0) << "Aravis did not enumerate " << kSerial;
    EXPECT_STREQ(arv_get_device_protocol(unsigned(index)), "USB3Vision");
    // The USB strings (manufacturer, product, serial), as the simulator's descriptors give them.
    EXPECT_STREQ(arv_get_device_vendor(unsigned(index)), "brdfkit");
    EXPECT_STREQ(arv_get_device_model(unsigned(index)), "brdfkit simulated U3V camera");
    EXPECT_STREQ(arv_get_device_serial_nbr(unsigned(index)), kSerial);
    std::printf("  Aravis device id: %s\n", arv_get_device_id(unsigned(index)));

    open_camera();
    ASSERT_TRUE(camera_);
    // The ABRM strings, read through the XML's SFNC features.
    GError* error = nullptr;
    EXPECT_STREQ(arv_camera_get_vendor_name(camera_.get(), &error), "brdfkit");
    EXPECT_STREQ(arv_camera_get_model_name(camera_.get(), &error), "U3V-SIM-1");
    EXPECT_STREQ(arv_camera_get_device_serial_number(camera_.get(), &error), kSerial);
    ErrorPtr owned(error);
    EXPECT_FALSE(owned) << message(owned);

    // The XML Aravis fetched through the manifest table (in READMEMs of at most the SBRM's
    // 1024-byte acknowledgement) is the repository's file, byte for byte.
    ArvDevice* device = arv_camera_get_device(camera_.get());
    size_t size = 0;
    const char* xml = arv_device_get_genicam_xml(device, &size);
    ASSERT_NE(xml, nullptr);
    const std::string expected = file_contents(BRDFKIT_SOURCE_DIR "/acquisition/genicam/brdfkit-u3v-sim.xml");
    ASSERT_FALSE(expected.empty());
    EXPECT_EQ(std::string(xml, size), expected);
    std::printf("  GenICam XML: %zu bytes through the manifest table\n", size);

    // Every feature the XML declares resolves to a node Aravis can evaluate.
    for (const char* name : {"DeviceFamilyName", "DeviceVersion", "DeviceManufacturerInfo", "DeviceUserID",
                             "SensorWidth", "SensorHeight", "WidthMax", "HeightMax", "PayloadSize",
                             "DeviceSFNCVersionMajor"}) {
        ArvGcNode* node = arv_device_get_feature(device, name);
        EXPECT_NE(node, nullptr) << name;
    }
    EXPECT_EQ(arv_device_get_integer_feature_value(device, "SensorWidth", nullptr), 640);
    EXPECT_EQ(arv_device_get_integer_feature_value(device, "SensorHeight", nullptr), 480);
    EXPECT_STREQ(arv_device_get_string_feature_value(device, "DeviceFamilyName", nullptr),
                 "brdfkit simulated cameras");
    const double temperature_c = arv_device_get_float_feature_value(device, "DeviceTemperature", nullptr);
    EXPECT_NEAR(temperature_c, sim_->config().sensor.ambient_temperature_c, 0.01);
}

TEST_F(AravisU3v, SetsFeaturesByTheirSfncNames) {
    open_camera();
    ASSERT_TRUE(camera_);
    GError* error = nullptr;
    double lo = 0, hi = 0;
    arv_camera_get_exposure_time_bounds(camera_.get(), &lo, &hi, &error);
    EXPECT_EQ(lo, 10.0);
    EXPECT_EQ(hi, 60e6);
    arv_camera_set_exposure_time(camera_.get(), 2500, &error);
    EXPECT_EQ(arv_camera_get_exposure_time(camera_.get(), &error), 2500.0);
    arv_camera_get_gain_bounds(camera_.get(), &lo, &hi, &error);
    EXPECT_EQ(lo, 0.0);
    EXPECT_EQ(hi, 24.0);
    // 0.01 dB steps: 6.02 dB is register value 602, read back exactly.
    arv_camera_set_gain(camera_.get(), 6.02, &error);
    EXPECT_NEAR(arv_camera_get_gain(camera_.get(), &error), 6.02, 1e-9);
    ErrorPtr owned(error);
    ASSERT_FALSE(owned) << message(owned);

    // Out of range: the device refuses (INVALID_PARAMETER), Aravis reports it.
    ArvDevice* device = arv_camera_get_device(camera_.get());
    error = nullptr;
    arv_device_set_integer_feature_value(device, "Width", 4, &error);
    ErrorPtr refused(error);
    EXPECT_TRUE(refused) << "Width 4 (below the simulator's minimum of 8) was accepted";

    // The vendor feature: the filter wheel, by its entry names.
    error = nullptr;
    arv_device_set_string_feature_value(device, "FilterSelect", "Green", &error);
    ErrorPtr e2(error);
    ASSERT_FALSE(e2) << "FilterSelect: " << message(e2);
    EXPECT_STREQ(arv_device_get_string_feature_value(device, "FilterSelect", nullptr), "Green");
    const char* mode = arv_device_get_string_feature_value(device, "AcquisitionMode", nullptr);
    EXPECT_STREQ(mode, "Continuous");
}

// Flat field of 3·10⁵ photons/s at 10 ms: μ_e = 1950 e⁻ (QE 0.65), 766 DN with the 64 DN black
// level, well below the 10.5 ke⁻ full well. Mono12 carries the 12-bit code, Mono16 the code
// shifted left by 4 (docs/camera.md, "Pixel formats"). The lens cap gives the black level plus
// K · (DSNU + dark current) ≈ 64.01 DN.
TEST_F(AravisU3v, EnumeratesAndStreamsFromTheSimulator) {
    open_camera();
    ASSERT_TRUE(camera_);
    set_exposure_and_gain();
    check_frame_means(ARV_PIXEL_FORMAT_MONO_12, kFlatFieldPhotonsPerS);
    check_frame_means(ARV_PIXEL_FORMAT_MONO_16, kFlatFieldPhotonsPerS);
    check_frame_means(ARV_PIXEL_FORMAT_MONO_12, 0);
}

// Aravis' asynchronous mode queues the leader, every payload transfer and the trailer of each
// buffer as libusb transfers at once (several URBs in flight on the stream endpoint).
TEST_F(AravisU3v, StreamsWithAsynchronousUsbTransfers) {
    open_camera();
    ASSERT_TRUE(camera_);
    ArvDevice* device = arv_camera_get_device(camera_.get());
    ASSERT_TRUE(ARV_IS_UV_DEVICE(device));
    arv_uv_device_set_usb_mode(ARV_UV_DEVICE(device), ARV_UV_USB_MODE_ASYNC);
    set_exposure_and_gain();
    check_frame_means(ARV_PIXEL_FORMAT_MONO_16, kFlatFieldPhotonsPerS);
}

// The statuses of the simulator's acknowledgements (bytes 4..5 of each on the control IN
// endpoint), from its transfer log.
std::vector<uint16_t> ack_statuses(const CameraSimulator& sim) {
    std::vector<uint16_t> out;
    for (const SimTransfer& t : sim.transfer_log())
        if (t.endpoint == 0x81 && t.head.size() >= 12) out.push_back(uint16_t(t.head[4] | (t.head[5] << 8)));
    return out;
}

// Aravis 0.8.26 writes SIRM payload transfer size = the payload (here 60 × 60 Mono8 = 3600
// bytes) without rounding it to the 512-byte alignment SIRM info declares; the U3V standard
// requires a multiple of it, so the simulator refuses the write (SI_PAYLOAD_SIZE_NOT_ALIGNED)
// and, with no transfer size set, the stream enable (SI_REGISTERS_INCONSISTENT): no frames.
// docs/camera.md, "GenICam XML", says why the simulator keeps the standard here.
TEST_F(AravisU3v, UnalignedPayloadTransferSizeIsRefusedAsTheStandardRequires) {
    open_camera();
    ASSERT_TRUE(camera_);
    GError* error = nullptr;
    arv_camera_set_pixel_format(camera_.get(), ARV_PIXEL_FORMAT_MONO_8, &error);
    if (!error) arv_camera_set_region(camera_.get(), 0, 0, 60, 60, &error);
    ErrorPtr owned(error);
    ASSERT_FALSE(owned) << message(owned);
    sim_->clear_transfer_log();
    GPtr<ArvStream> stream(arv_camera_create_stream(camera_.get(), nullptr, nullptr, nullptr));
    ASSERT_TRUE(stream);
    for (int i = 0; i < 2; ++i) arv_stream_push_buffer(stream.get(), arv_buffer_new(3600, nullptr));
    arv_camera_start_acquisition(camera_.get(), nullptr);
    GPtr<ArvBuffer> buffer(arv_stream_timeout_pop_buffer(stream.get(), 1'000'000));
    EXPECT_FALSE(buffer) << "a frame streamed with an unaligned payload transfer size";
    arv_camera_stop_acquisition(camera_.get(), nullptr);
    const std::vector<uint16_t> statuses = ack_statuses(*sim_);
    auto count = [&](uint16_t status) { return std::count(statuses.begin(), statuses.end(), status); };
    EXPECT_EQ(count(0xA003), 1) << "SI_PAYLOAD_SIZE_NOT_ALIGNED for the 3600-byte transfer size";
    EXPECT_EQ(count(0xA004), 1) << "SI_REGISTERS_INCONSISTENT for the stream enable";
}

}  // namespace
}  // namespace brdfkit::test
