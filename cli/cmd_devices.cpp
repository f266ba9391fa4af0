// brdfkit devices [--sim] [--json] — the gonioreflectometers and cameras that can be opened:
// VID:PID, serial, and identity as the device itself reports it (*IDN? for the gonio, the
// bootstrap registers for the camera), and every GenICam camera Aravis sees (USB3 Vision and
// GigE Vision: vendor, model, serial, protocol, address, and the `--camera aravis:<id>` to use
// it). --sim lists the built-in simulated instruments, opened through the same drivers over the
// simulated transport.
#include "cli_util.h"

#include <brdfkit/acquisition/camera.h>
#include <brdfkit/acquisition/camera_aravis.h>
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/acquisition/device_ids.h>
#include <brdfkit/acquisition/gonio.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/acquisition/transport_sim.h>

#include <nlohmann/json.hpp>

#include <cstdio>

namespace brdfkit::cli {
namespace {

struct DevicesOptions {
    bool sim = false;
    bool json = false;
};

nlohmann::json identify_gonio(Result<std::unique_ptr<Transport>> transport) {
    if (!transport) return {{"error", transport.error().message}};
    const std::string where = (*transport)->describe();
    auto gonio = Gonio::open(std::move(*transport));
    if (!gonio) return {{"device", where}, {"error", gonio.error().message}};
    auto id = gonio->identify();
    if (!id) return {{"device", where}, {"error", id.error().message}};
    return {{"kind", "gonioreflectometer"}, {"device", where}, {"identity", id->to_string()}};
}

nlohmann::json identify_camera(Result<std::unique_ptr<Transport>> transport) {
    if (!transport) return {{"error", transport.error().message}};
    const std::string where = (*transport)->describe();
    auto camera = Camera::open(std::move(*transport));
    if (!camera) return {{"device", where}, {"error", camera.error().message}};
    const CameraIdentity& id = camera->identify();
    return {{"kind", "camera"},
            {"device", where},
            {"identity", id.to_string()},
            {"sensor", std::to_string(id.sensor_width) + "x" + std::to_string(id.sensor_height)}};
}

Result<nlohmann::json> list_usb() {
    nlohmann::json found = nlohmann::json::array();
    struct Kind {
        uint16_t vid, pid;
        bool gonio;
    };
    for (const Kind k : {Kind{kGonioVendorId, kGonioProductId, true}, Kind{kCameraVendorId, kCameraProductId, false}}) {
        auto devices = enumerate_usb_devices(k.vid, k.pid);
        if (!devices) return devices.error();
        for (const UsbDeviceInfo& d : *devices) {
            UsbDeviceSelector selector{d.vendor_id, d.product_id, d.serial, k.gonio ? std::vector<int>{0} : std::vector<int>{0, 2}};
            nlohmann::json j = k.gonio ? identify_gonio(open_usb_transport(selector))
                                       : identify_camera(open_usb_transport(selector));
            j["usb"] = d.to_string();
            found.push_back(j);
        }
    }
    for (const AravisDeviceInfo& d : list_aravis_cameras()) {
        // brdfkit's own U3V camera is listed above by VID:PID; Aravis may see it too.
        found.push_back({{"kind", "camera (GenICam)"},
                         {"device", "aravis:" + d.id},
                         {"identity", d.vendor + " " + d.model + " serial " + d.serial},
                         {"protocol", d.protocol},
                         {"address", d.address}});
    }
    return found;
}

nlohmann::json list_sim() {
    nlohmann::json found = nlohmann::json::array();
    auto clock = std::make_shared<VirtualClock>();
    auto gonio = std::make_shared<GonioSimulator>(clock);
    found.push_back(identify_gonio(open_simulated_transport(gonio)));
    auto camera = CameraSimulator::create(clock, "CAM-0001", 1, "analytic:pearl-colorshift", gonio);
    if (!camera) {
        found.push_back({{"error", camera.error().message}});
    } else {
        found.push_back(identify_camera(open_simulated_transport(*camera)));
    }
    for (auto& j : found) j["usb"] = "simulated (in process)";
    return found;
}

int run_devices(const DevicesOptions& o) {
    nlohmann::json found;
    if (o.sim) {
        found = list_sim();
    } else {
        auto usb = list_usb();
        if (!usb) return fail("cannot scan USB: " + usb.error().message);
        found = *usb;
    }
    if (o.json) {
        std::printf("%s\n", found.dump(2).c_str());
        return kExitOk;
    }
    if (found.empty()) {
        std::printf("no gonioreflectometer (%s), camera (%s) or GenICam camera connected; `brdfkit devices --sim` "
                    "lists the simulated ones\n",
                    usb_id_string(kGonioVendorId, kGonioProductId).c_str(), usb_id_string(kCameraVendorId, kCameraProductId).c_str());
        return kExitOk;
    }
    bool all_ok = true;
    for (const nlohmann::json& d : found) {
        if (d.contains("error")) {
            all_ok = false;
            std::printf("%s: cannot identify: %s\n", d.value("device", d.value("usb", std::string("?"))).c_str(),
                        d["error"].get<std::string>().c_str());
            continue;
        }
        std::string extra;
        if (d.contains("sensor")) extra = "  sensor " + d["sensor"].get<std::string>();
        if (d.contains("protocol"))
            extra = "  " + d["protocol"].get<std::string>() + " at " + d["address"].get<std::string>();
        std::printf("%-18s %s  %s%s\n", d["kind"].get<std::string>().c_str(), d["device"].get<std::string>().c_str(),
                    d["identity"].get<std::string>().c_str(), extra.c_str());
    }
    return all_ok ? kExitOk : kExitRuntimeError;
}

}  // namespace

void add_devices_command(CLI::App& root, CommandList& commands) {
    auto o = std::make_shared<DevicesOptions>();
    CLI::App* app = root.add_subcommand("devices", "List connected gonioreflectometers and cameras");
    app->add_flag("--sim", o->sim, "List the simulated instruments instead");
    app->add_flag("--json", o->json, "Print JSON");
    commands.push_back({app, [o] { return run_devices(*o); }});
}

}  // namespace brdfkit::cli
