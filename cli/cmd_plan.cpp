// brdfkit plan --kind uniform|multiangle|mirror-dense|file [...] --out PLAN [--json] — a
// measurement plan: the geometries, the gonio pose for each, ordered to minimise motor time on
// the simulator's kinematics; prints the estimated motor time (given order, ordered, lower
// bound), the coverage, and every unreachable geometry with the reason. --report DIR|R.json
// writes the plan's part of the lab report (counts, motor times, coverage of the planned
// geometries, unreachable ones).
#include "cli_util.h"
#include "report_sections.h"

#include <brdfkit/acquisition/gonio_kinematics.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/acquisition/plan.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <optional>

namespace brdfkit::cli {
namespace {

struct PlanCliOptions {
    std::string kind = "uniform";
    std::string from;  // --kind file: an existing plan to re-check and re-order
    std::string out;
    int n_sigma = 10, n_vartheta = 12, n_phi = 8;
    bool keep_order = false;
    std::string report;
    bool json = false;
};

void print_plan_text(const MeasurementPlan& plan, const std::string& out) {
    std::printf("plan %s: %zu positions, %zu unreachable (coverage %.1f %%)\n", plan.kind.c_str(), plan.positions.size(),
                plan.unreachable.size(), 100 * plan.coverage());
    std::printf("motor time: %.1f s ordered, %.1f s in the given order, lower bound %.1f s (minimum spanning tree)\n",
                plan.motor_time_s, plan.motor_time_given_order_s, plan.motor_time_lower_bound_s);
    for (const UnreachableGeometry& u : plan.unreachable)
        std::printf("unreachable %s: %s\n", u.label.c_str(), u.reason.c_str());
    std::printf("wrote %s\n", out.c_str());
}

// --json: the report's numbers, the file written, every unreachable geometry with its reason.
nlohmann::json plan_json(const MeasurementPlan& plan, const std::string& out, const std::optional<ReportTarget>& target) {
    nlohmann::json j = plan_numbers(plan);
    j["out"] = out;
    j["unreachable_geometries"] = nlohmann::json::array();
    for (const UnreachableGeometry& u : plan.unreachable)
        j["unreachable_geometries"].push_back({{"label", u.label}, {"reason", u.reason}});
    if (target) j["report"] = target->main_file().string();
    return j;
}

int run_plan(const PlanCliOptions& o) {
    if (o.kind == "file" && o.from.empty()) return usage_error("brdfkit plan", "--kind file needs --from PLAN");
    auto opened = open_report_target(o.report);
    if (!opened) return fail(opened.error());
    const GonioKinematics kinematics;
    const PlanMotion motion = plan_motion_from(GonioSimOptions{});
    Result<MeasurementPlan> plan = Error{};
    if (o.kind == "file") {
        plan = read_plan(o.from, kinematics, motion);
    } else {
        auto kind = parse_plan_kind(o.kind);
        if (!kind) return fail(kind.error());
        PlanOptions options;
        options.kind = *kind;
        options.n_sigma = o.n_sigma;
        options.n_vartheta = o.n_vartheta;
        options.n_phi = o.n_phi;
        options.optimise_order = !o.keep_order;
        plan = make_plan(options, kinematics, motion);
    }
    if (!plan) return fail(plan.error());
    if (auto w = write_plan(*plan, o.out); !w) return fail(w.error());
    if (!o.json) print_plan_text(*plan, o.out);
    const std::optional<ReportTarget>& target = *opened;
    if (target) {
        HtmlReport report("brdfkit plan: " + std::filesystem::path(o.out).filename().string());
        report.set_subtitle(command_report_subtitle("plan --kind " + o.kind));
        write_plan_section(report, *plan, "the simulated gonioreflectometer's kinematics and motion");
        if (auto w = write_report(*target, report, "plan_report.json", plan_numbers(*plan)); !w) return fail(w.error());
        std::fprintf(o.json ? stderr : stdout, "wrote %s\n", target->main_file().c_str());
    }
    if (o.json) std::printf("%s\n", plan_json(*plan, o.out, target).dump(2).c_str());
    return kExitOk;
}

}  // namespace

void add_plan_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<PlanCliOptions>();
    CLI::App* app = root.add_subcommand("plan", "Make a measurement plan ordered for minimum motor time");
    app->add_option("--kind", o->kind, "uniform (default), multiangle, mirror-dense, or file")
        ->check(CLI::IsMember({"uniform", "multiangle", "mirror-dense", "file"}));
    app->add_option("--from", o->from, "With --kind file: the plan file to re-check and re-order");
    app->add_option("--out", o->out, "Plan file to write (CSV)")->required();
    app->add_option("--n-sigma", o->n_sigma, "Uniform/mirror-dense: sigma nodes (default 10)")->check(CLI::Range(1, 512));
    app->add_option("--n-vartheta", o->n_vartheta, "Uniform/mirror-dense: vartheta nodes (default 12)")->check(CLI::Range(1, 512));
    app->add_option("--n-phi", o->n_phi, "Uniform/mirror-dense: phi nodes (default 8)")->check(CLI::Range(1, 512));
    app->add_flag("--keep-order", o->keep_order, "Do not reorder the positions");
    app->add_option("--report", o->report,
                    "Also write the plan's report: a folder DIR (DIR/index.html, DIR/plan_report.json) or R.json");
    app->add_flag("--json", o->json,
                  "Print JSON instead of the text: plan_kind, positions, unreachable, coverage, motor_time_s, "
                  "motor_time_given_order_s, motor_time_lower_bound_s, out, unreachable_geometries [{label, reason}], "
                  "report");
    commands.push_back({app, [o] { return run_plan(*o); }});
}

}  // namespace brdfkit::cli
