// The simulated bench, plans and journals the capture tests share (capture_test.cpp,
// capture_exposure_test.cpp, aravis_gv_test.cpp).
#pragma once
#include <brdfkit/acquisition/capture.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/acquisition/sim_instruments.h>
#include <brdfkit/data_formats/sample_set.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>

namespace brdfkit::test {

// `through_aravis`: the camera behind Aravis' fake GigE Vision camera (sim_instruments.h).
inline std::unique_ptr<SimInstruments> sim_bench(const std::string& material, uint64_t seed = 3, bool cooled = false,
                                                 bool through_aravis = false) {
    SimInstrumentOptions o;
    o.seed = seed;
    o.material = material;
    o.cooled_sensor = cooled;
    o.camera_through_aravis = through_aravis;
    auto b = SimInstruments::create(o);
    EXPECT_TRUE(b.has_value()) << b.error().to_string();
    return b ? std::move(*b) : nullptr;
}

inline MeasurementPlan uniform_plan(int n_sigma, int n_vartheta, int n_phi) {
    PlanOptions po;
    po.n_sigma = n_sigma;
    po.n_vartheta = n_vartheta;
    po.n_phi = n_phi;
    auto plan = make_plan(po, GonioKinematics{}, default_plan_motion());
    EXPECT_TRUE(plan.has_value()) << plan.error().to_string();
    return plan ? *plan : MeasurementPlan{};
}

inline SampleSet read_journal(const std::filesystem::path& session) {
    auto set = read_sample_set(session / kSessionJournalName);
    EXPECT_TRUE(set.has_value()) << set.error().to_string();
    return set ? *set : SampleSet{};
}

}  // namespace brdfkit::test
