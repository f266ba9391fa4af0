// camera_sim_sensor.cpp — what the simulated camera images (camera_sim.h): the EMVA 1288
// sensor model (docs/camera.md, "Sensor model"), the light source and optics, the lit spot of the
// sample or the white tile, the sensor's temperature and each frame's reproducible noise.
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/hash.h>
#include <brdfkit/core/vec.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace brdfkit {

namespace {

constexpr double kPlanck = 6.62607015e-34;      // J s
constexpr double kLightSpeed = 299792458.0;     // m/s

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

Result<std::vector<uint16_t>> CameraSimulator::expose(const SensorExposure& e) {
    std::lock_guard lock(mutex_);
    const SensorModel& sm = config_.sensor;
    if (e.width < 1 || e.height < 1 || e.offset_x < 0 || e.offset_y < 0 || e.offset_x + e.width > sm.width ||
        e.offset_y + e.height > sm.height)
        return unexpected(ErrorCode::InvalidArgument, "simulated sensor: window " + std::to_string(e.width) + "x" +
                                                          std::to_string(e.height) + "+" + std::to_string(e.offset_x) +
                                                          "+" + std::to_string(e.offset_y) + " is off the " +
                                                          std::to_string(sm.width) + "x" + std::to_string(sm.height) +
                                                          " sensor");
    if (!(e.exposure_us > 0 && e.exposure_us <= 60e6))
        return unexpected(ErrorCode::InvalidArgument,
                          "simulated sensor: exposure " + std::to_string(e.exposure_us) + " us outside (0, 60 s]");
    update_temperature();
    acquiring_ = true;
    const bool saturate = stream_faults_.fire(SimFault::FrameSaturation);
    if (stream_faults_.fire(SimFault::DarkDrift)) dark_drift_dn_ += 2;
    std::vector<uint16_t> codes;
    render(codes, e, e.exposure_us * 1e-6, temperature_c_, block_id_++, saturate);
    clock_->advance_by(e.exposure_us * 1e-6 + e.height * sm.line_time_us * 1e-6);
    return codes;
}

double CameraSimulator::sensor_temperature_c() {
    std::lock_guard lock(mutex_);
    update_temperature();
    return temperature_c_;
}

void CameraSimulator::render(std::vector<uint16_t>& codes, const SensorExposure& window, double exposure_s,
                             double temperature_c, uint64_t block_id, bool saturate) {
    const SensorModel& sm = config_.sensor;
    const int filter = window.filter;
    const size_t w = size_t(window.width), h = size_t(window.height);
    codes.assign(w * h, 0);
    const double adc_max = sm.adc_max();
    if (saturate) {
        std::fill(codes.begin(), codes.end(), uint16_t(adc_max));
        return;
    }
    const double k = sm.system_gain_at(window.gain_db);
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
        const size_t sy = size_t(window.offset_y) + y;
        for (size_t x = 0; x < w; ++x) {
            const size_t sx = size_t(window.offset_x) + x;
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

}  // namespace brdfkit
