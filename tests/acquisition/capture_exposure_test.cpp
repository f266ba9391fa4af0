// A camera that rounds exposures (as GenICam cameras do, to their ExposureTime increment): the
// capture must divide by the exposure the camera reports, never by the one it asked for.
#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/acquisition/sim_instruments.h>
#include <brdfkit/data_formats/sample_set.h>

#include "capture_fixtures.h"
#include "sample_compare.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>

namespace brdfkit {
namespace {

// The simulated bench's camera with a coarse exposure increment: a request is rounded up to a
// multiple of `increment_us` (up, so the camera's 10 µs minimum holds), which it then reports.
class RoundingCamera final : public CameraDevice {
  public:
    RoundingCamera(std::unique_ptr<CameraDevice> inner, double increment_us)
        : inner_(std::move(inner)), increment_us_(increment_us) {}
    const CameraIdentity& identify() const override { return inner_->identify(); }
    std::string describe() const override { return inner_->describe(); }
    Result<void> set_exposure_us(double us) override {
        return inner_->set_exposure_us(std::ceil(us / increment_us_) * increment_us_);
    }
    Result<double> exposure_us() override { return inner_->exposure_us(); }
    Result<void> set_gain_db(double db) override { return inner_->set_gain_db(db); }
    Result<void> set_pixel_format(PixelFormat f) override { return inner_->set_pixel_format(f); }
    Result<void> set_roi(const Roi& r) override { return inner_->set_roi(r); }
    Result<void> set_filter(ColorFilter f) override { return inner_->set_filter(f); }
    Result<double> temperature_c() override { return inner_->temperature_c(); }
    Result<void> stop_acquisition() override { return inner_->stop_acquisition(); }
    bool acquiring() const override { return inner_->acquiring(); }
    Result<void> grab(Frame& frame) override { return inner_->grab(frame); }
    const CameraStats& stats() const override { return inner_->stats(); }
    void close() override { inner_->close(); }

  private:
    std::unique_ptr<CameraDevice> inner_;
    double increment_us_;
};

class RoundingBench final : public Instruments {
  public:
    RoundingBench(std::unique_ptr<SimInstruments> sim, double increment_us)
        : sim_(std::move(sim)), increment_us_(increment_us) {}
    std::string describe() const override { return sim_->describe(); }
    Result<Gonio> open_gonio() override { return sim_->open_gonio(); }
    Result<std::unique_ptr<CameraDevice>> open_camera() override {
        auto c = sim_->open_camera();
        if (!c) return c.error();
        return std::unique_ptr<CameraDevice>(std::make_unique<RoundingCamera>(std::move(*c), increment_us_));
    }
    double now_s() const override { return sim_->now_s(); }
    void wait_s(double s) override { sim_->wait_s(s); }
    bool simulated() const override { return true; }
    void key_measurement(uint64_t key) override { sim_->key_measurement(key); }

  private:
    std::unique_ptr<SimInstruments> sim_;
    double increment_us_;
};

// Exposures rounded up to 7 µs (10 → 14, 40 → 42, 160 → 161 µs, …): the samples still agree with
// those of an exact camera (another seed: independent noise) within their uncertainties.
// Dividing by the requested exposures instead would put whatever is measured at 10 µs 40 % high.
TEST(Capture, ACameraThatRoundsExposuresIsRecordedAsItReports) {
    const MeasurementPlan plan = test::uniform_plan(6, 6, 4);
    test::TempDir dir;
    CaptureOptions o;
    o.session = dir / "exact";
    auto exact = test::sim_bench("analytic:metallic-blue", 21, /*cooled=*/true);
    ASSERT_TRUE(run_capture(*exact, plan, o));
    o.session = dir / "rounding";
    RoundingBench rounding(test::sim_bench("analytic:metallic-blue", 22, /*cooled=*/true), 7.0);
    auto r = run_capture(rounding, plan, o);
    ASSERT_TRUE(r) << r.error().to_string();
    const test::UncertaintyAgreement g =
        test::agreement_within_uncertainty(test::read_journal(dir / "exact"), test::read_journal(dir / "rounding"));
    ASSERT_GT(g.values, 150);
    EXPECT_LT(g.rms_z, 1.3);
    EXPECT_LE(g.beyond_3, g.values / 100 + 1);
}

}  // namespace
}  // namespace brdfkit
