// sim_bench.h — what ties the simulated instruments together on one virtual lab bench: the
// gonio simulator knows where its arms are, the camera simulator needs the illumination and view
// directions in the sample frame to render the spot, and whether the sample or the white
// reference tile is in the beam. Both run on one shared VirtualClock.
#pragma once
#include <brdfkit/acquisition/gonio_kinematics.h>
#include <brdfkit/acquisition/usb_device_model.h>
#include <brdfkit/core/coords.h>

#include <optional>

namespace brdfkit {

class GeometrySource {
  public:
    virtual ~GeometrySource() = default;
    // (ωi toward the light, ωo toward the camera) in the sample frame (normal +z), or nothing
    // while the arms are moving or not homed (a camera cannot measure then).
    virtual std::optional<DirectionPair<double>> sample_geometry() const = 0;
    virtual SampleSlot target() const { return SampleSlot::Sample; }
};

}  // namespace brdfkit
