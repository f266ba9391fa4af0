// brdfkit info FILE [--json] — what a file is: dimensions, bands, units, value statistics.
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
    CLI::App* app = root.add_subcommand("info", "Describe a BRDF table, MERL file, HDR image or sample set");
    app->add_option("file", opt->file, "The file to describe")->required();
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
