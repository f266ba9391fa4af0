// brdfkit backplate align HDRI PLATE --hfov DEG [--json] [--check OUT.png] — the orientation of
// a backplate's camera in the HDRI's frame, found by feature matching (daylight/backplate_alignment.h), ready
// to paste into a scene file's "backplate" block. The check image is the HDRI seen through the
// found camera, blended half and half with the backplate: a good fit shows no double edges.
#include "cli_util.h"

#include <brdfkit/data_formats/ldr_image.h>
#include <brdfkit/daylight/backplate_alignment.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>

namespace brdfkit::cli {
namespace {

struct BackplateCliOptions {
    std::string hdri, plate, check;
    double hfov_deg = 0;
    bool json = false;
};

// Median luminance of an image's finite pixels (the exposure match of the check image).
double median_luminance(const HdrImage& img) { return std::max(luminance_stats(img).median, 1e-12); }

int run_align(const BackplateCliOptions& o) {
    auto hdri = read_hdr_image(o.hdri);
    if (!hdri) return fail(hdri.error());
    auto plate = read_backplate(o.plate);
    if (!plate) return fail(plate.error());
    if (plate->pixel_count() < 4'000'000)
        std::fprintf(stderr, "warning: %s has %.1f MP; a backplate is meant to be sharper than the HDRI (>= 4 MP)\n",
                     o.plate.c_str(), plate->pixel_count() / 1e6);
    AlignOptions options;
    options.hfov_deg = o.hfov_deg;
    auto found = align_backplate(*hdri, *plate, options);
    if (!found) return fail(o.plate + ": " + found.error().message);
    const CameraOrientation& c = found->orientation;
    nlohmann::json block = {{"file", o.plate},         {"hfov_deg", o.hfov_deg}, {"yaw_deg", c.yaw_deg()},
                            {"pitch_deg", c.pitch_deg()}, {"roll_deg", c.roll_deg()}};
    if (o.json) {
        nlohmann::json out = {{"backplate", block},
                              {"inliers", found->inliers},
                              {"matches", found->matches},
                              {"rms_residual_deg", found->rms_residual_deg},
                              {"seconds", found->seconds}};
        std::printf("%s\n", out.dump(2).c_str());
    } else {
        std::printf("backplate camera: %s\n", found->to_string().c_str());
        std::printf("scene file block: \"backplate\": %s\n", block.dump().c_str());
    }
    if (!o.check.empty()) {
        const ViewCamera view{c, o.hfov_deg, std::min(plate->width, 1600),
                              int(std::lround(std::min(plate->width, 1600) * double(plate->height) / plate->width))};
        HdrImage seen = reproject_equirect(*hdri, view);
        const double k = median_luminance(seen) / median_luminance(*plate);
        for (int y = 0; y < view.height; ++y)
            for (int x = 0; x < view.width; ++x) {
                // The plate pixel under this check-image pixel (nearest: it is a visual check).
                const int px = std::min(plate->width - 1, int((x + 0.5) * plate->width / view.width));
                const int py = std::min(plate->height - 1, int((y + 0.5) * plate->height / view.height));
                for (int ch = 0; ch < 3; ++ch)
                    seen.at(x, y, ch) = float(0.5 * seen.at(x, y, ch) + 0.5 * k * plate->at(px, py, ch));
            }
        ToneMapOptions tone;
        tone.exposure_ev = std::log2(0.18 / median_luminance(seen));
        if (auto w = write_tonemapped_png(seen, tone, o.check); !w) return fail(w.error());
        if (!o.json) std::printf("wrote %s\n", o.check.c_str());
    }
    return kExitOk;
}

}  // namespace

void add_backplate_command(CLI::App& root, CommandList& commands) {
    CLI::App* app = root.add_subcommand("backplate", "Backplates: the double frame's background photograph");
    app->require_subcommand(1);
    auto o = std::make_shared<BackplateCliOptions>();
    CLI::App* align = app->add_subcommand("align", "Find the backplate camera's orientation in the HDRI by feature matching");
    align->add_option("hdri", o->hdri, "The HDRI (equirect .hdr/.exr) shot from the backplate's position")->required();
    align->add_option("plate", o->plate, "The backplate (PNG, JPEG or EXR)")->required();
    align->add_option("--hfov", o->hfov_deg, "The backplate's horizontal field of view in degrees (from its lens)")
        ->required()
        ->check(CLI::Range(1.0, 179.0));
    align->add_flag("--json", o->json, "Print the result as JSON");
    align->add_option("--check", o->check, "Write a check image (HDRI through the found camera blended with the plate)");
    commands.push_back({align, [o] { return run_align(*o); }});
}

}  // namespace brdfkit::cli
