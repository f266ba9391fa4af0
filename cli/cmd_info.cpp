// brdfkit info FILE [--json] — what a file (or a session or report folder) is, for every kind
// brdfkit writes or reads (docs/formats.md): dimensions, bands, units, value statistics, and for
// plans, sessions, scenes, lights files and checkpoints what they hold. Detection by content
// where the format has a signature (file_kind.h); the facts come from describe.h.
#include "cli_util.h"
#include "describe.h"

#include <cstdio>

namespace brdfkit::cli {

void add_info_command(CLI::App& root, CommandList& commands) {
    struct Options {
        std::string file;
        bool json = false;
        std::string merl_positions = "center";
        double nits_per_unit = 179.0;
    };
    auto opt = std::make_shared<Options>();
    CLI::App* app = root.add_subcommand("info", "Describe any file brdfkit writes or reads: table, MERL, image, sample set, "
                                                "plan, session, scene, lights, checkpoint, manifest");
    app->add_option("file", opt->file, "The file (or session or report folder) to describe")->required();
    app->add_flag("--json", opt->json, "Print JSON instead of text");
    app->add_option("--merl-positions", opt->merl_positions, "MERL bin positions: center (default) or edge")
        ->check(CLI::IsMember({"center", "edge"}));
    app->add_option("--nits-scale", opt->nits_per_unit, "cd/m2 per unit of an HDR image's Y (default 179)")
        ->check(CLI::PositiveNumber);
    commands.push_back({app, [opt] {
        DescribeOptions options;
        options.merl_positions = parse_merl_positions(opt->merl_positions).value();
        options.nits_per_unit = opt->nits_per_unit;
        auto facts = describe_file(opt->file, options);
        if (!facts) return fail(facts.error());
        const std::string out = opt->json ? facts->dump(2) + "\n" : render_text(*facts);
        std::fputs(out.c_str(), stdout);
        return kExitOk;
    }});
}

}  // namespace brdfkit::cli
