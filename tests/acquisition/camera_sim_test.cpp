// The camera simulator's physics, measured through the real driver (camera.h) the way a lab
// measures a camera: EMVA 1288 photon transfer on a flat field, dark current against exposure
// and temperature, full-well saturation, determinism, and the rendered sample spot against the
// ground-truth BRDF and the stated light source and optics.
//
// Sample sizes: the temporal variance is estimated per pixel over n frames and averaged over
// the ROI, N = pixels·(n − 1) degrees of freedom, relative standard error √(2/N). With a 64×64
// ROI and n = 8 frames N = 28672, SE = 0.84 %, so the 3 % tolerance is 3.6 standard errors
// (two-sided miss probability ≈ 3·10⁻⁴ per check; the seeds are fixed, so the outcome is fixed).
// Means are far tighter (SE < 0.1 % of the signal).
#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/acquisition/transport_sim.h>
#include <brdfkit/data_formats/brdf_source.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

namespace brdfkit {
namespace {

struct Rig {
    std::shared_ptr<VirtualClock> clock = std::make_shared<VirtualClock>();
    std::shared_ptr<CameraSimulator> sim;
    std::optional<Camera> camera;
};

Rig make_rig(uint64_t seed, const std::string& truth = "analytic:lambert-grey", CameraSimConfig config = {},
             std::shared_ptr<const GeometrySource> geometry = nullptr) {
    Rig rig;
    auto sim = CameraSimulator::create(rig.clock, "CAM-0001", seed, truth, std::move(geometry), config);
    EXPECT_TRUE(sim) << sim.error().to_string();
    rig.sim = *sim;
    auto transport = open_simulated_transport(rig.sim);
    EXPECT_TRUE(transport);
    auto camera = Camera::open(std::move(*transport));
    EXPECT_TRUE(camera) << camera.error().to_string();
    rig.camera.emplace(std::move(*camera));
    return rig;
}

struct FrameStats {
    double mean = 0;      // over pixels and frames, DN
    double temporal_variance = 0;  // per-pixel variance over frames, averaged over pixels, DN²
};

FrameStats stats_of(const std::vector<Frame>& frames) {
    const size_t n = frames.size(), p = frames.at(0).pixels.size();
    FrameStats s;
    double var_sum = 0, mean_sum = 0;
    for (size_t i = 0; i < p; ++i) {
        double m = 0;
        for (const Frame& f : frames) m += f.pixels[i];
        m /= double(n);
        double v = 0;
        for (const Frame& f : frames) v += (f.pixels[i] - m) * (f.pixels[i] - m);
        var_sum += v / double(n - 1);
        mean_sum += m;
    }
    s.mean = mean_sum / double(p);
    s.temporal_variance = var_sum / double(p);
    return s;
}

std::vector<Frame> grab_frames(Rig& rig, int n) {
    auto frames = rig.camera->acquire(n);
    EXPECT_TRUE(frames) << frames.error().to_string();
    return frames ? std::move(*frames) : std::vector<Frame>{};
}

double roi_mean(const std::vector<float>& map, int sensor_width, const Roi& roi) {
    double s = 0;
    for (int y = 0; y < roi.height; ++y)
        for (int x = 0; x < roi.width; ++x) s += map[size_t(roi.offset_y + y) * size_t(sensor_width) + size_t(roi.offset_x + x)];
    return s / double(roi.width * roi.height);
}

const Roi kCentre64{64, 64, 288, 208};

// EMVA 1288 photon transfer: flat field at four exposures, dark frames at each.
TEST(CameraSim, FlatFieldMatchesPhotonTransferRelation) {
    CameraSimConfig config;
    config.sensor.self_heating_c = 0;
    Rig rig = make_rig(11, "analytic:lambert-grey", config);
    Camera& cam = *rig.camera;
    ASSERT_TRUE(cam.set_roi(kCentre64));
    const SensorModel& sm = rig.sim->config().sensor;
    const double k = sm.system_gain_dn_per_e;
    const double prnu_mean = roi_mean(rig.sim->prnu_map(), sm.width, kCentre64);
    const double rate = 4e5;  // photons / s / pixel
    std::vector<double> signal, noise;
    std::printf("  t[ms]  mu_e(model)  mu_y-mu_d[DN]  model   sigma2_y[DN2]  model   dark sigma2  model\n");
    for (double t_ms : {1.0, 3.0, 10.0, 25.0}) {
        ASSERT_TRUE(cam.set_exposure_us(t_ms * 1e3));
        rig.sim->set_flat_field(rate);
        const FrameStats lit = stats_of(grab_frames(rig, 8));
        rig.sim->set_flat_field(0);
        const FrameStats dark = stats_of(grab_frames(rig, 8));
        const double t = t_ms * 1e-3;
        const double mu_e = sm.quantum_efficiency[0] * prnu_mean * rate * t;
        const double sigma2_d = sm.read_noise_e * sm.read_noise_e + sm.dark_current_at(sm.ambient_temperature_c) * t;
        const double model_signal = k * mu_e;
        const double model_var = k * k * (sigma2_d + mu_e) + 1.0 / 12;
        const double model_dark_var = k * k * sigma2_d + 1.0 / 12;
        std::printf("  %5.1f  %11.1f  %13.3f  %6.3f  %13.4f  %6.4f  %11.4f  %6.4f\n", t_ms, mu_e, lit.mean - dark.mean,
                    model_signal, lit.temporal_variance, model_var, dark.temporal_variance, model_dark_var);
        EXPECT_NEAR(lit.mean - dark.mean, model_signal, 0.03 * model_signal) << t_ms << " ms";
        EXPECT_NEAR(lit.temporal_variance, model_var, 0.03 * model_var) << t_ms << " ms";
        EXPECT_NEAR(dark.temporal_variance, model_dark_var, 0.03 * model_dark_var) << t_ms << " ms";
        signal.push_back(lit.mean - dark.mean);
        noise.push_back(lit.temporal_variance - dark.temporal_variance);
    }
    // The photon-transfer slope, as EMVA 1288 measures K: σ²_y − σ²_y.dark = K (μ_y − μ_y.dark).
    double sxx = 0, sxy = 0;
    for (size_t i = 0; i < signal.size(); ++i) sxx += signal[i] * signal[i], sxy += signal[i] * noise[i];
    const double k_fit = sxy / sxx;
    std::printf("  photon-transfer K = %.4f DN/e- (model %.4f)\n", k_fit, k);
    EXPECT_NEAR(k_fit, k, 0.03 * k);
}

// Dark frames: mean grows as K·I_dark(T)·t, I_dark doubling per 8 °C; variance K²(σ²_r + I t) + 1/12.
TEST(CameraSim, DarkFramesMatchTheDarkCurrentModel) {
    CameraSimConfig config;
    config.sensor.self_heating_c = 0;
    Rig rig = make_rig(12, "analytic:lambert-grey", config);
    Camera& cam = *rig.camera;
    ASSERT_TRUE(cam.set_roi(kCentre64));
    rig.sim->set_flat_field(0);  // lens cap
    const SensorModel& sm = rig.sim->config().sensor;
    const double k = sm.system_gain_dn_per_e;
    const double dsnu_mean = roi_mean(rig.sim->dsnu_map(), sm.width, kCentre64);
    const double exposures_s[] = {0.5, 2, 8};
    double slopes[2] = {0, 0};
    int which = 0;
    for (double temperature : {25.0, 33.0}) {
        rig.sim->set_ambient_temperature_c(temperature);
        EXPECT_NEAR(*cam.temperature_c(), temperature, 1e-3);
        const double i_dark = sm.dark_current_at(temperature);
        double st = 0, sm_ = 0, stt = 0, stm = 0;
        for (double t : exposures_s) {
            ASSERT_TRUE(cam.set_exposure_us(t * 1e6));
            const FrameStats d = stats_of(grab_frames(rig, 8));
            const double model_mean = sm.black_offset_dn + k * (i_dark * t + dsnu_mean);
            const double model_var = k * k * (sm.read_noise_e * sm.read_noise_e + i_dark * t) + 1.0 / 12;
            std::printf("  T %4.1f C  t %4.1f s  dark mean %8.3f DN (model %8.3f)  var %7.4f DN2 (model %7.4f)\n",
                        temperature, t, d.mean, model_mean, d.temporal_variance, model_var);
            EXPECT_NEAR(d.mean - sm.black_offset_dn, model_mean - sm.black_offset_dn,
                        0.03 * (model_mean - sm.black_offset_dn) + 0.02);
            EXPECT_NEAR(d.temporal_variance, model_var, 0.03 * model_var);
            st += t, sm_ += d.mean, stt += t * t, stm += t * d.mean;
        }
        const double n = 3;
        const double slope = (n * stm - st * sm_) / (n * stt - st * st);
        const double intercept = (sm_ - slope * st) / n;
        std::printf("  T %4.1f C: dark signal slope %.4f DN/s (model K*I_dark %.4f), intercept %.3f DN (model %.3f)\n",
                    temperature, slope, k * i_dark, intercept, sm.black_offset_dn + k * dsnu_mean);
        EXPECT_NEAR(slope, k * i_dark, 0.03 * k * i_dark);
        EXPECT_NEAR(intercept, sm.black_offset_dn + k * dsnu_mean, 0.05);
        slopes[which++] = slope;
    }
    std::printf("  dark current ratio 33 C / 25 C = %.4f (model 2)\n", slopes[1] / slopes[0]);
    EXPECT_NEAR(slopes[1] / slopes[0], 2.0, 0.06);
}

TEST(CameraSim, SaturatesAtFullWellAndAtTheAdc) {
    Rig rig = make_rig(13);
    Camera& cam = *rig.camera;
    ASSERT_TRUE(cam.set_roi({32, 32, 0, 0}));
    ASSERT_TRUE(cam.set_exposure_us(1000));
    rig.sim->set_flat_field(1e8);  // 65 000 e⁻ expected: far beyond the 10.5 ke⁻ full well
    const SensorModel& sm = rig.sim->config().sensor;
    const uint16_t full_well_dn = uint16_t(std::floor(sm.system_gain_dn_per_e * sm.full_well_e + 0.5) + sm.black_offset_dn);
    EXPECT_EQ(full_well_dn, 3844);  // below the 12-bit ADC's 4095 at 0 dB: the well clips first
    for (const Frame& f : grab_frames(rig, 2))
        for (uint16_t v : f.pixels) ASSERT_EQ(v, full_well_dn);
    ASSERT_TRUE(cam.set_gain_db(6));  // K × 2: the ADC clips first
    for (const Frame& f : grab_frames(rig, 1))
        for (uint16_t v : f.pixels) ASSERT_EQ(v, 4095);
    // The frame-saturation fault: a frame at full scale regardless of light.
    ASSERT_TRUE(cam.set_gain_db(0));
    rig.sim->set_flat_field(0);
    rig.sim->set_stream_faults(FaultInjector({FaultRule{SimFault::FrameSaturation, 0, {1}}}, 1));
    auto frames = grab_frames(rig, 3);
    ASSERT_EQ(frames.size(), 3u);
    EXPECT_LT(stats_of({frames[0]}).mean, 100);
    for (uint16_t v : frames[1].pixels) ASSERT_EQ(v, 4095);
    EXPECT_LT(stats_of({frames[2]}).mean, 100);
}

TEST(CameraSim, DarkDriftFaultRaisesTheBlackLevel) {
    Rig rig = make_rig(14);
    ASSERT_TRUE(rig.camera->set_roi(kCentre64));
    rig.sim->set_flat_field(0);
    rig.sim->set_stream_faults(FaultInjector({FaultRule{SimFault::DarkDrift, 0, {4}}}, 1));
    auto frames = grab_frames(rig, 8);
    ASSERT_EQ(frames.size(), 8u);
    const double before = stats_of({frames.begin(), frames.begin() + 4}).mean;
    const double after = stats_of({frames.begin() + 4, frames.end()}).mean;
    EXPECT_NEAR(after - before, 2.0, 0.05);
}

TEST(CameraSim, DeterministicForASeed) {
    auto run = [](uint64_t seed, bool spot) {
        Rig rig = make_rig(seed, "analytic:solid-red");
        EXPECT_TRUE(rig.camera->set_roi({48, 40, 296, 220}));
        EXPECT_TRUE(rig.camera->set_exposure_us(20000));
        if (!spot) rig.sim->set_flat_field(3e5);
        std::vector<std::vector<uint16_t>> out;
        for (const Frame& f : grab_frames(rig, 3)) out.push_back(f.pixels);
        return out;
    };
    for (bool spot : {false, true}) {
        const auto a = run(42, spot), b = run(42, spot), c = run(43, spot);
        ASSERT_EQ(a.size(), 3u);
        EXPECT_EQ(a, b);
        EXPECT_NE(a, c);
        EXPECT_NE(a[0], a[1]);  // temporal noise differs frame to frame
    }
}

// Photon rate of a pixel in the spot, from first principles (independent of the simulator's
// code): L = f E cos θi, E in photons = E_W λ / (h c), G = π A τ / (4 N² (1 + m)²).
double expected_rate(const CameraSimConfig& c, double f, double cos_theta_i, int filter) {
    const double photon_energy = 6.62607015e-34 * 299792458.0 / (c.light.wavelength_nm[size_t(filter)] * 1e-9);
    const double e_photon = c.light.irradiance_w_m2[size_t(filter)] / photon_energy;
    const double a = std::pow(c.sensor.pixel_pitch_um * 1e-6, 2);
    const double n = c.optics.f_number, m = c.optics.magnification;
    const double g = std::numbers::pi * a * c.optics.transmission / (4 * n * n * (1 + m) * (1 + m));
    return f * e_photon * cos_theta_i * g;
}

TEST(CameraSim, SpotSignalIsProportionalToTheGroundTruthBrdf) {
    const Roi roi{32, 32, 304, 224};  // the sensor's centre: inside the spot at every geometry here
    struct Geometry {
        double theta_i_deg, theta_o_deg;
    };
    const Geometry geometries[] = {{30, 0}, {60, 20}};
    struct Paint {
        const char* spec;
        ColorFilter filter;
        double exposure_us;
    };
    const Paint paints[] = {{"analytic:lambert-grey", ColorFilter::Clear, 10000},
                            {"analytic:solid-red", ColorFilter::Red, 40000}};
    std::printf("  paint                   filter  theta_i theta_o  f[1/sr]    rate measured  rate model  ratio\n");
    for (const Paint& paint : paints) {
        auto truth = open_brdf_source(paint.spec);
        ASSERT_TRUE(truth);
        for (const Geometry& g : geometries) {
            const double ti = g.theta_i_deg * std::numbers::pi / 180, to = g.theta_o_deg * std::numbers::pi / 180;
            const DirectionPair<double> geo{{std::sin(ti), 0, std::cos(ti)}, {-std::sin(to), 0, std::cos(to)}};
            Rig rig = make_rig(15, paint.spec);
            rig.sim->set_fixed_geometry(geo);
            Camera& cam = *rig.camera;
            ASSERT_TRUE(cam.set_roi(roi));
            ASSERT_TRUE(cam.set_exposure_us(paint.exposure_us));
            ASSERT_TRUE(cam.set_filter(paint.filter));
            const FrameStats lit = stats_of(grab_frames(rig, 4));
            rig.sim->set_flat_field(0);
            const FrameStats dark = stats_of(grab_frames(rig, 4));
            const CameraSimConfig& c = rig.sim->config();
            const int fi = int(paint.filter);
            // The filter's band: the clear filter averages r, g, b; a colour filter takes its band.
            std::vector<double> bands(3);
            truth.value()->eval(geo.wi, geo.wo, bands);
            const double f = paint.filter == ColorFilter::Clear ? (bands[0] + bands[1] + bands[2]) / 3 : bands[0];
            const double model = expected_rate(c, f, std::cos(ti), fi);
            double sim_f = 0;
            EXPECT_NEAR(rig.sim->spot_photon_rate(geo, fi, &sim_f), model, 1e-9 * model);
            EXPECT_NEAR(sim_f, f, 1e-12);
            const double prnu = roi_mean(rig.sim->prnu_map(), c.sensor.width, roi);
            const double measured = (lit.mean - dark.mean) /
                                    (c.sensor.system_gain_dn_per_e * c.sensor.quantum_efficiency[size_t(fi)] * prnu *
                                     paint.exposure_us * 1e-6);
            std::printf("  %-22s  %-6s  %7.0f %7.0f  %8.5f  %13.0f  %10.0f  %.4f\n", paint.spec, to_string(paint.filter),
                        g.theta_i_deg, g.theta_o_deg, f, measured, model, measured / model);
            EXPECT_NEAR(measured / model, 1.0, 0.01) << paint.spec << " at θi " << g.theta_i_deg;
        }
    }
}

// The lit footprint: a circle of the beam's diameter at normal incidence, stretched by 1/cos θi
// on the sample, foreshortened by cos θo in the image.
TEST(CameraSim, SpotFootprintGrowsAsOneOverCosThetaI) {
    struct Case {
        double theta_i_deg, theta_o_deg;
    };
    for (const Case c : {Case{0, 0}, Case{60, 0}, Case{0, 40}}) {
        Rig rig = make_rig(16);
        const double ti = c.theta_i_deg * std::numbers::pi / 180, to = c.theta_o_deg * std::numbers::pi / 180;
        const DirectionPair<double> geo{{std::sin(ti), 0, std::cos(ti)}, {std::sin(to), 0, std::cos(to)}};
        rig.sim->set_fixed_geometry(geo);
        ASSERT_TRUE(rig.camera->set_exposure_us(5000));
        auto frames = grab_frames(rig, 1);
        ASSERT_EQ(frames.size(), 1u);
        const CameraSimConfig& cfg = rig.sim->config();
        // Threshold halfway between black and the spot level.
        const double spot_e = rig.sim->spot_photon_rate(geo, 0) * 5e-3 *
                              cfg.sensor.quantum_efficiency[0];
        const double threshold = cfg.sensor.black_offset_dn + 0.5 * cfg.sensor.system_gain_dn_per_e * spot_e;
        int lit = 0;
        for (uint16_t v : frames[0].pixels) lit += v > threshold;
        const double r_px = cfg.light.beam_diameter_mm * 0.5e-3 * cfg.optics.magnification / (cfg.sensor.pixel_pitch_um * 1e-6);
        const double expected = std::numbers::pi * r_px * r_px / std::cos(ti) * std::cos(to);
        std::printf("  theta_i %2.0f theta_o %2.0f: %d lit pixels, expected %.0f\n", c.theta_i_deg, c.theta_o_deg, lit,
                    expected);
        EXPECT_NEAR(lit, expected, 0.01 * expected);
    }
}

class SwitchableGeometry final : public GeometrySource {
  public:
    std::optional<DirectionPair<double>> sample_geometry() const override { return geometry; }
    std::optional<DirectionPair<double>> geometry;
};

TEST(CameraSim, NoSpotWhileTheGeometrySourceHasNoGeometry) {
    auto source = std::make_shared<SwitchableGeometry>();
    Rig rig = make_rig(17, "analytic:white-reference", {}, source);
    ASSERT_TRUE(rig.camera->set_roi({32, 32, 304, 224}));
    ASSERT_TRUE(rig.camera->set_exposure_us(5000));
    const double moving = stats_of(grab_frames(rig, 2)).mean;
    source->geometry = DirectionPair<double>{{0, 0, 1}, {0, 0, 1}};
    const double still = stats_of(grab_frames(rig, 2)).mean;
    EXPECT_LT(moving, 70);   // black offset 64 DN plus a little dark signal
    EXPECT_GT(still, 500);   // the white reference
    source->geometry = DirectionPair<double>{{0, 0, 1}, {0, std::sin(1.7), std::cos(1.7)}};  // camera below the horizon
    EXPECT_LT(stats_of(grab_frames(rig, 1)).mean, 70);
}

TEST(CameraSim, SensorWarmsWhileStreaming) {
    Rig rig = make_rig(18);
    ASSERT_TRUE(rig.camera->set_roi({8, 8, 0, 0}));
    ASSERT_TRUE(rig.camera->set_exposure_us(10e6));
    const SensorModel& sm = rig.sim->config().sensor;
    EXPECT_NEAR(*rig.camera->temperature_c(), sm.ambient_temperature_c, 1e-3);
    const double t0 = rig.clock->now_s();
    ASSERT_EQ(grab_frames(rig, 30).size(), 30u);
    const double streamed = rig.clock->now_s() - t0;
    const double expected = sm.ambient_temperature_c + sm.self_heating_c * (1 - std::exp(-streamed / sm.thermal_time_constant_s));
    const double measured = *rig.camera->temperature_c();
    std::printf("  after %.0f s of streaming: %.3f C (model %.3f C)\n", streamed, measured, expected);
    EXPECT_NEAR(measured, expected, 0.01);
    EXPECT_GT(measured, sm.ambient_temperature_c + 3);
    // Stopped, it cools back toward ambient.
    rig.clock->advance_by(3000);
    EXPECT_NEAR(*rig.camera->temperature_c(), sm.ambient_temperature_c, 0.01);
}

TEST(CameraSim, RejectsBadConfiguration) {
    auto clock = std::make_shared<VirtualClock>();
    auto unknown = CameraSimulator::create(clock, "CAM-0001", 1, "analytic:no-such-paint");
    ASSERT_FALSE(unknown);
    EXPECT_EQ(unknown.error().code, ErrorCode::NotFound);
    CameraSimConfig config;
    config.sensor.quantum_efficiency[2] = 0;
    auto bad = CameraSimulator::create(clock, "CAM-0001", 1, "analytic:lambert-grey", nullptr, config);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(bad.error().message.find("quantum efficiency"), std::string::npos);
    EXPECT_FALSE(CameraSimulator::create(nullptr, "CAM-0001", 1, "analytic:lambert-grey"));
}

TEST(CameraSim, DescriptorsAreUsb3VisionStyle) {
    auto sim = CameraSimulator::create(std::make_shared<VirtualClock>(), "CAM-0042", 1, "analytic:lambert-grey");
    ASSERT_TRUE(sim);
    const UsbDescriptors& d = (*sim)->descriptors();
    EXPECT_EQ(d.vendor_id, 0x1209);
    EXPECT_EQ(d.product_id, 0xB0A2);
    EXPECT_EQ(d.device_class, 0xEF);
    EXPECT_EQ(d.device_subclass, 0x02);
    EXPECT_EQ(d.device_protocol, 0x01);
    EXPECT_EQ(d.serial, "CAM-0042");
    ASSERT_EQ(d.interfaces.size(), 3u);
    for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(d.interfaces[size_t(i)].interface_class, 0xEF);
        EXPECT_EQ(d.interfaces[size_t(i)].interface_subclass, 0x05);
        EXPECT_EQ(d.interfaces[size_t(i)].interface_protocol, i);
    }
    EXPECT_EQ(d.interfaces[0].endpoints[0].address, 0x01);
    EXPECT_EQ(d.interfaces[0].endpoints[1].address, 0x81);
    EXPECT_EQ(d.interfaces[2].endpoints[0].address, 0x83);
}

}  // namespace
}  // namespace brdfkit
