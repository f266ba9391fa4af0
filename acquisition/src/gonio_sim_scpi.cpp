// gonio_sim_scpi.cpp — the simulated gonio's SCPI commands (gonio_sim.h, docs/gonio.md): a
// program message split into its units, each unit parsed into header, query mark and arguments
// and dispatched through a table of commands to its handler; errors go to the device's queue
// with their SCPI numbers.
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/core/angles.h>
#include <brdfkit/core/text.h>

#include "gonio_sim_internal.h"

#include <cctype>
#include <charconv>
#include <cstdio>

namespace brdfkit {

using internal::gonio_sim::upper;

namespace {

constexpr const char* kScpiNan = "9.91E+37";  // SCPI's NaN: position unknown (not homed)

const char* kHelpHeaders =
    "*IDN?,*RST,*CLS,*OPC,*OPC?,*WAI,:SYSTem:ERRor[:NEXT]?,:SYSTem:HELP:HEADers?,:SYSTem:SEParation?,"
    ":HOMe,:HOMe?,:STOP,:POSition?,:BUSY?,"
    ":LIGHt:POSition <deg>,:LIGHt:POSition?,:LIGHt:LIMits?,:LIGHt:VELocity?,:LIGHt:ACCeleration?,:LIGHt:HOMed?,"
    ":DETector:POSition <deg>,:DETector:POSition?,:DETector:LIMits?,:DETector:VELocity?,:DETector:ACCeleration?,"
    ":DETector:HOMed?,"
    ":TILT:POSition <deg>,:TILT:POSition?,:TILT:LIMits?,:TILT:VELocity?,:TILT:ACCeleration?,:TILT:HOMed?,"
    ":ROTation:POSition <deg>,:ROTation:POSition?,:ROTation:LIMits?,:ROTation:VELocity?,:ROTation:ACCeleration?,"
    ":ROTation:HOMed?,"
    ":SOURce:SHUTter OPEN|CLOSe,:SOURce:SHUTter?,:SAMPle:SLOT SAMPle|REFerence,:SAMPle:SLOT?";

// Exact decimal of a value in degrees: the driver parses it back without loss.
std::string exact_deg(double rad) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", rad / kRadPerDeg);
    return buf;
}

// SCPI mnemonic match: `token` (upper case) equals the short form (the upper-case letters of
// `mnemonic`) or the whole long form.
bool match(std::string_view token, std::string_view mnemonic) {
    std::string short_form;
    for (char c : mnemonic)
        if (std::isupper(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c))) short_form += c;
    return token == short_form || token == upper(mnemonic);
}

// Which forms of a header a command accepts: the query ("HOMe?"), the setting ("HOMe"), or both.
enum class Form { Query, Setting, Either };

bool accepts(Form form, bool query) { return form == Form::Either || (form == Form::Query) == query; }

}  // namespace

// One command unit and its handlers; every handler runs with the simulator's mutex held.
struct GonioSimulator::Scpi {
    GonioSimulator& g;
    const std::string& text;         // the unit as sent, quoted in error messages
    const double now;
    std::string header;              // upper case, without its '?'
    std::string args;                // trimmed
    bool query = false;
    std::vector<std::string> nodes;  // the header's mnemonics, leading ':' dropped

    using Handler = void (Scpi::*)();
    using AxisHandler = void (Scpi::*)(int axis);
    struct Command {
        const char* header;  // "SYSTem:ERRor": mnemonics with their short forms in capitals
        Form form;
        Handler handle;
    };
    struct AxisCommand {
        const char* mnemonic;  // after the axis: "POSition" in "LIGHt:POSition"
        Form form;
        AxisHandler handle;
    };

    Scpi(GonioSimulator& sim, const std::string& command, double t) : g(sim), text(command), now(t) {
        const size_t space = text.find_first_of(" \t");
        header = upper(text.substr(0, space));
        args = space == std::string::npos ? std::string() : std::string(trim(text.substr(space)));
        query = !header.empty() && header.back() == '?';
        if (query) header.pop_back();
    }

    void run();

    // --- replies and errors ---
    void respond(std::string reply, double ready = 0) { g.output_.push_back({std::move(reply) + "\n", ready}); }
    bool no_args() {
        if (args.empty()) return true;
        g.push_error(-108, "Parameter not allowed;" + text);
        return false;
    }
    void undefined() { g.push_error(-113, "Undefined header;" + text); }
    bool is(std::string_view path) const {
        const std::vector<std::string_view> mnemonics = split(path, ':');
        if (mnemonics.size() != nodes.size()) return false;
        for (size_t i = 0; i < nodes.size(); ++i)
            if (!match(nodes[i], mnemonics[i])) return false;
        return true;
    }

    // --- IEEE 488.2 common commands ---
    void identify() {
        if (no_args())
            respond(g.options_.manufacturer + "," + g.options_.model + "," + g.descriptors_.serial + "," +
                    g.options_.firmware);
    }
    void reset() {
        if (!no_args()) return;
        for (Axis& a : g.axes_) {
            a.start = a.target = a.position(now);
            a.t0 = now;
            a.duration = 0;
            if (a.homing) a.homing = false;  // an interrupted homing run leaves the axis un-homed
            a.limit_hit = false;
        }
    }
    void clear_status() {
        if (no_args()) g.errors_.clear();
    }
    void operation_complete() {
        if (no_args()) respond("1", g.motion_end_unlocked());
    }
    // Commands run to completion as they arrive; motion is overlapped, *OPC? waits for it.
    void wait() { (void)no_args(); }

    // --- the device's commands ---
    void next_error() {
        if (!no_args()) return;
        if (g.errors_.empty()) {
            respond("0,\"No error\"");
        } else {
            const GonioSimError e = g.errors_.front();
            g.errors_.pop_front();
            respond(std::to_string(e.code) + ",\"" + e.message + "\"");
        }
    }
    void help_headers() {
        if (no_args()) respond(kHelpHeaders);
    }
    void separation() {
        if (no_args()) respond(exact_deg(g.kinematics_.config().min_arm_separation));
    }
    void home() {
        if (!no_args()) return;
        if (query) {
            bool all = true;
            for (const Axis& a : g.axes_) all = all && a.homed;
            respond(all ? "1" : "0");
            return;
        }
        // All axes run to their index switches together; same start time and (for the arms) the
        // same dynamics keep the arm separation monotonic between two valid end points.
        const GonioPose& home_pose = g.options_.home;
        for (int i = 0; i < kGonioAxisCount; ++i) {
            Axis& a = g.axes_[i];
            a.start = a.position(now);
            a.target = home_pose[GonioAxis(i)];
            a.t0 = now;
            a.duration = trapezoidal_move_time(a.target - a.start, a.dynamics) + g.options_.homing_search_s;
            a.homed = false;
            a.homing = true;
            a.limit_hit = false;
        }
    }
    void stop() {
        if (!no_args()) return;
        for (Axis& a : g.axes_) {
            a.start = a.target = a.position(now);
            a.t0 = now;
            a.duration = 0;
            a.homing = a.limit_hit = false;
        }
    }
    void positions() {
        if (!no_args()) return;
        std::string r;
        for (int i = 0; i < kGonioAxisCount; ++i) {
            if (i) r += ",";
            r += g.axes_[i].homed ? exact_deg(g.axes_[i].position(now)) : kScpiNan;
        }
        respond(r);
    }
    void busy() {
        if (no_args()) respond(g.busy_unlocked() ? "1" : "0");
    }
    void shutter() {
        if (query) {
            if (no_args()) respond(g.shutter_open_ ? "1" : "0");
            return;
        }
        const std::string a = upper(args);
        if (a == "OPEN" || a == "ON" || a == "1")
            g.shutter_open_ = true;
        else if (match(a, "CLOSe") || a == "OFF" || a == "0")
            g.shutter_open_ = false;
        else
            g.push_error(-224, "Illegal parameter value;expected OPEN or CLOSE, got '" + args + "'");
    }
    void slot() {
        if (query) {
            if (no_args()) respond(g.slot_ == SampleSlot::WhiteReference ? "REF" : "SAMP");
            return;
        }
        const std::string a = upper(args);
        SampleSlot want;
        if (match(a, "SAMPle"))
            want = SampleSlot::Sample;
        else if (match(a, "REFerence"))
            want = SampleSlot::WhiteReference;
        else
            return g.push_error(-224, "Illegal parameter value;expected SAMPLE or REFERENCE, got '" + args + "'");
        if (now < g.slot_end_s_) return g.push_error(105, "Axis busy;the sample changer is moving");
        if (want != g.slot_) {
            g.slot_ = want;
            g.slot_end_s_ = now + g.options_.slot_change_s;
        }
    }

    // --- per axis: LIGHt, DETector, TILT, ROTation ---
    void axis_command();
    void axis_position(int axis) {
        if (query) {
            const Axis& ax = g.axes_[axis];
            if (no_args()) respond(ax.homed ? exact_deg(ax.position(now)) : kScpiNan);
            return;
        }
        if (args.empty()) return g.push_error(-109, "Missing parameter;" + text);
        if (args.find(',') != std::string::npos) return g.push_error(-108, "Parameter not allowed;" + text);
        double deg = 0;
        const auto [p, ec] = std::from_chars(args.data(), args.data() + args.size(), deg);
        if (ec != std::errc() || p != args.data() + args.size())
            return g.push_error(-104, "Data type error;expected a number of degrees, got '" + args + "'");
        g.start_move(axis, deg * kRadPerDeg);
    }
    void axis_limits(int axis) {
        const AxisLimits& lim = g.kinematics_.config().limits(GonioAxis(axis));
        if (no_args()) respond(exact_deg(lim.min) + "," + exact_deg(lim.max));
    }
    void axis_velocity(int axis) {
        if (no_args()) respond(exact_deg(g.axes_[axis].dynamics.max_velocity));
    }
    void axis_acceleration(int axis) {
        if (no_args()) respond(exact_deg(g.axes_[axis].dynamics.acceleration));
    }
    void axis_homed(int axis) {
        if (no_args()) respond(g.axes_[axis].homed ? "1" : "0");
    }
};

void GonioSimulator::Scpi::run() {
    if (query && !g.output_.empty()) {
        g.push_error(-410, "Query INTERRUPTED");
        g.output_.clear();
        g.front_partial_ = false;
    }
    if (!header.empty() && header[0] == '*') {
        static constexpr Command kCommon[] = {
            {"*IDN", Form::Query, &Scpi::identify},       {"*RST", Form::Setting, &Scpi::reset},
            {"*CLS", Form::Setting, &Scpi::clear_status}, {"*OPC", Form::Query, &Scpi::operation_complete},
            {"*OPC", Form::Setting, &Scpi::wait},         {"*WAI", Form::Setting, &Scpi::wait},
        };
        for (const Command& c : kCommon)
            if (header == c.header && accepts(c.form, query)) return (this->*c.handle)();
        return undefined();
    }

    if (!header.empty() && header[0] == ':') header.erase(0, 1);
    for (std::string_view node : split(header, ':')) nodes.emplace_back(node);
    static constexpr Command kCommands[] = {
        {"SYSTem:ERRor", Form::Query, &Scpi::next_error},
        {"SYSTem:ERRor:NEXT", Form::Query, &Scpi::next_error},
        {"SYSTem:HELP:HEADers", Form::Query, &Scpi::help_headers},
        {"SYSTem:SEParation", Form::Query, &Scpi::separation},
        {"HOMe", Form::Either, &Scpi::home},
        {"STOP", Form::Setting, &Scpi::stop},
        {"POSition", Form::Query, &Scpi::positions},
        {"BUSY", Form::Query, &Scpi::busy},
        {"SOURce:SHUTter", Form::Either, &Scpi::shutter},
        {"SAMPle:SLOT", Form::Either, &Scpi::slot},
    };
    for (const Command& c : kCommands)
        if (accepts(c.form, query) && is(c.header)) return (this->*c.handle)();
    if (nodes.size() == 2) return axis_command();
    undefined();
}

void GonioSimulator::Scpi::axis_command() {
    int axis = -1;
    for (GonioAxis a : kGonioAxes)
        if (match(nodes[0], scpi_name(a))) axis = int(a);
    if (axis < 0) return undefined();
    static constexpr AxisCommand kAxisCommands[] = {
        {"POSition", Form::Either, &Scpi::axis_position},
        {"LIMits", Form::Query, &Scpi::axis_limits},
        {"VELocity", Form::Query, &Scpi::axis_velocity},
        {"ACCeleration", Form::Query, &Scpi::axis_acceleration},
        {"HOMed", Form::Query, &Scpi::axis_homed},
    };
    for (const AxisCommand& c : kAxisCommands)
        if (accepts(c.form, query) && match(nodes[1], c.mnemonic)) return (this->*c.handle)(axis);
    undefined();
}

void GonioSimulator::execute(const std::string& text) {
    std::string_view s = text;
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.remove_suffix(1);
    for (std::string_view part : split(s, ';')) {
        part = trim(part);
        if (!part.empty()) execute_one(std::string(part));
    }
}

void GonioSimulator::execute_one(std::string command) {
    Scpi unit(*this, command, clock_->now_s());
    unit.run();
}

}  // namespace brdfkit
