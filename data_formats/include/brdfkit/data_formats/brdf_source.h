// brdf_source.h — any BRDF named on a command line or in a scene: a .bkt table, a MERL
// .binary file, or a built-in analytic model "analytic:NAME" (analytic_brdf.h presets). One
// interface so `brdfkit eval`, the camera simulator and the renderer evaluate them alike.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/merl.h>

#include <memory>
#include <span>
#include <string>
#include <vector>

namespace brdfkit {

class BrdfSource {
  public:
    virtual ~BrdfSource() = default;
    // One name per band: "r","g","b", or the table's own bands.
    virtual std::vector<std::string> band_names() const = 0;
    // f in 1/sr per band, for unit directions in the local frame (normal +z) above the horizon;
    // `out` holds band_names().size() values. Thread-safe.
    virtual void eval(const Vec3d& wi, const Vec3d& wo, std::span<double> out) const = 0;
    virtual std::string describe() const = 0;
};

// `spec` is "analytic:NAME", or a file: a .bkt table (by its magic) or a MERL file (by its
// dimensions or the .binary extension), read with `positions` for MERL bins.
// Errors: those of the readers; NotFound for an unknown analytic name (listing the valid ones);
// Unsupported for other files.
[[nodiscard]] Result<std::unique_ptr<BrdfSource>> open_brdf_source(const std::string& spec,
                                                                   MerlPositions positions = MerlPositions::Center);

}  // namespace brdfkit
