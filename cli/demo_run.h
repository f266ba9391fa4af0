// demo_run.h — what the stages of `brdfkit demo` share: its options, the sizes of its stages,
// the stage timer, the report being written and report.json's numbers (cmd_demo.cpp runs the
// stages); an analysed map; and the render stage (demo_renders.cpp), which lights the fitted
// paint with one of the analysed maps.
#pragma once
#include "report_sections.h"

#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/daylight/sun_extraction.h>
#include <brdfkit/report/html_report.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace brdfkit::cli {

// `brdfkit demo`'s command line (cmd_demo.cpp).
struct DemoOptions {
    std::string out = "demo-out";
    bool quick = false;
    std::string paint = "pearl-colorshift";
    std::string hdri = "syferfontein_18d_clear_1k.hdr";
    uint64_t seed = 1;
    bool json = false;  // the closing summary as JSON
};

// Sizes of each stage: --quick keeps the whole run under a minute on two loaded cores.
struct DemoSizes {
    int n_sigma, n_vartheta, n_phi;  // uniform plan
    std::string preset;              // fit
    int sky_width;                   // generated CIE sky, px
    int render_width, render_height, spp, mesh_resolution, max_depth;
};

// Runs one stage with its name on stderr and keeps its wall time (the report's timings).
class StageTimer {
  public:
    template <typename F>
    auto run(const std::string& name, F&& f) {
        std::fprintf(stderr, "demo: %s ...\n", name.c_str());
        const auto t0 = std::chrono::steady_clock::now();
        auto result = f();
        stages.push_back({name, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()});
        return result;
    }
    std::vector<StageTiming> stages;
};

// One run of the demo: where its files go, the sizes of its stages, the report being written,
// the stage timer, and what report.json will hold. A stage failure: the report still gets
// written with what worked, and the demo exits 1.
struct DemoRun {
    DemoRun(const DemoOptions& o, DemoSizes s)
        : options(o), sizes(std::move(s)), dir(o.out), report("brdfkit demo: a simulated lab session") {}
    const DemoOptions& options;
    const DemoSizes sizes;
    const std::filesystem::path dir;
    HtmlReport report;
    StageTimer timer;
    std::vector<std::string> errors;                  // "stage: message" of every failed stage
    nlohmann::json json = nlohmann::json::object();  // report.json

    bool check(const Result<void>& r, const std::string& stage) {
        if (r) return true;
        errors.push_back(stage + ": " + r.error().message);
        return false;
    }
};

// The fitted table, in DIR (the file a scene would name).
inline constexpr const char* kDemoTableFile = "paint.bkt";

// The HDRI stage of one map: analysis (with its extraction), overlay, correction.
struct AnalysedMap {
    HdriReportEntry entry;
    ExtractionResult extraction;  // as found (uncorrected)
    ExtractionResult corrected;
};

// The map the renders are lit by (none when both analyses failed).
struct DemoLight {
    const AnalysedMap* map = nullptr;
    const HdrImage* image = nullptr;  // the map as read: "HDRI only" and the backplate
    bool generated_sky = false;       // the clipped CIE sky rather than the real HDRI
    bool real_analysed = false;       // the real HDRI was there and analysed
};

// The renders of the fitted paint under the map alone, the extracted and the corrected sun,
// and of the truth; the difference image; the render section and its numbers (demo_renders.cpp).
// Failing to read the fitted table back ends the demo (the error); a failed render is a stage
// error. Returns the images in the report.
[[nodiscard]] Result<std::vector<RenderReportImage>> render_stage(DemoRun& run, const DemoLight& light,
                                                                  const BrdfTable& table,
                                                                  const std::shared_ptr<const AnalyticBrdf>& truth);

}  // namespace brdfkit::cli
