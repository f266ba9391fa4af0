// merl.h — MERL binary BRDFs (Matusik et al. 2003): 90 θh × 90 θd × 180 φd bins of doubles per
// channel (R, G, B in that order), preceded by three int32 dimensions. Bins:
//   θh index = floor(90·sqrt(θh/(π/2)))   (non-linear: dense near the specular peak)
//   θd index = floor(90·θd/(π/2)),  φd index = floor(180·φd/π) with φd folded into [0, π)
//   (φd and φd + π are the same geometry by reciprocity). Stored value × channel scale =
//   f in 1/sr with scales 1/1500, 1.15/1500, 1.66/1500; negative values mark unmeasured bins.
//
// Where inside its bin does a stored value stand? By default, at the bin's centre:
//   θh = (π/2)·((i+½)/90)², θd = (i+½)·(π/2)/90, φd = (i+½)·π/180.
// Some readers (libbsdf) take the lower bin edge instead (i in place of i+½); files written that
// way are read correctly with MerlPositions::Edge. The two differ by ~2.5 % median on a glossy
// paint, so the choice is recorded wherever MERL data is imported or exported.
#pragma once
#include <brdfkit/core/coords.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/progress.h>
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/brdf_table.h>

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

enum class MerlPositions { Center, Edge };
const char* to_string(MerlPositions p);
// "center" or "edge". Errors: InvalidArgument.
[[nodiscard]] Result<MerlPositions> parse_merl_positions(std::string_view name);

inline constexpr int kMerlThetaH = 90, kMerlThetaD = 90, kMerlPhiD = 180;
inline constexpr int64_t kMerlBins = int64_t(kMerlThetaH) * kMerlThetaD * kMerlPhiD;
inline constexpr double kMerlScale[3] = {1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0};

class MerlBrdf {
  public:
    // All bins unmeasured.
    MerlBrdf();
    // `stored` holds 3·kMerlBins file values (unscaled, R then G then B).
    // Errors: InvalidArgument on a wrong size or NaN/Inf.
    [[nodiscard]] static Result<MerlBrdf> from_stored(std::vector<double> stored);

    static int64_t bin_index(int i_theta_h, int i_theta_d, int i_phi_d) {
        return (int64_t(i_theta_h) * kMerlThetaD + i_theta_d) * kMerlPhiD + i_phi_d;
    }
    // f in 1/sr of `channel` in a bin; negative for an unmeasured bin.
    double bin_value(int channel, int64_t bin) const {
        return stored_[size_t(channel * kMerlBins + bin)] * kMerlScale[channel];
    }
    void set_bin_value(int channel, int64_t bin, double f_per_sr) {
        stored_[size_t(channel * kMerlBins + bin)] = f_per_sr < 0 ? -1.0 : f_per_sr / kMerlScale[channel];
    }
    const std::vector<double>& stored() const { return stored_; }

    // The half/difference angles a bin's value stands for.
    static HalfDiffCoords<double> bin_position(int i_theta_h, int i_theta_d, int i_phi_d,
                                               MerlPositions positions);

    // f (1/sr, RGB) at a geometry: trilinear between bin positions in (√θh, θd, φd) index
    // space, φd periodic over π, unmeasured bins left out of the weights. `measured` (optional)
    // is false where no neighbouring bin is measured; f is then 0.
    Rgb eval(const Vec3d& wi, const Vec3d& wo, MerlPositions positions, bool* measured = nullptr) const;

    // Counts of measured bins and value ranges for `brdfkit info`.
    struct Stats {
        int64_t measured_bins = 0;
        double max[3] = {0, 0, 0};
        double mean[3] = {0, 0, 0};
    };
    Stats stats() const;

  private:
    std::vector<double> stored_;  // 3·kMerlBins, file order and units
};

// Errors: NotFound, Io, Malformed (size, dimensions or values, naming the file),
// Unsupported (dimensions other than 90×90×180).
[[nodiscard]] Result<MerlBrdf> read_merl(const std::filesystem::path& file);
[[nodiscard]] Result<void> write_merl(const MerlBrdf& merl, const std::filesystem::path& file);
[[nodiscard]] Result<MerlBrdf> parse_merl(std::string_view bytes, std::string_view name);
bool looks_like_merl(std::string_view bytes);

// Fills every bin with `f(wi, wo)` at the bin's position (φh = 0); bins whose geometry lies
// below the horizon are marked unmeasured, as in real MERL files.
using BrdfFunction = std::function<Rgb(const Vec3d& wi, const Vec3d& wo)>;
MerlBrdf merl_from_function(const BrdfFunction& f, MerlPositions positions);

// Resamples a MERL BRDF into a table on `grid`. Nodes outside the reflection domain (and nodes
// whose geometry is unmeasured) take the value at the same (ωi, view azimuth) with the view
// lifted to θo = 89.5° — a constant-along-the-horizon extrapolation that keeps interpolation
// near the horizon well behaved. The table interpolates log f by default (brdf_table.h,
// TableInterpolation): a resampled lobe keeps its shape between the nodes.
[[nodiscard]] Result<BrdfTable> merl_to_table(const MerlBrdf& merl, const TableGrid& grid,
                                              MerlPositions positions,
                                              const ProgressCallback& progress = {},
                                              TableInterpolation interpolation = TableInterpolation::Log);

// Evaluates a 3-band table at every bin position.
[[nodiscard]] Result<MerlBrdf> table_to_merl(const BrdfTable& table, MerlPositions positions);

// Geometry of a table node and the value a BRDF function gives there, with the same
// horizon extrapolation as merl_to_table — for tabulating analytic BRDFs.
[[nodiscard]] Result<BrdfTable> tabulate_function(const BrdfFunction& f, const TableGrid& grid,
                                                  nlohmann::json metadata = nlohmann::json::object(),
                                                  const ProgressCallback& progress = {},
                                                  TableInterpolation interpolation = TableInterpolation::Log);

}  // namespace brdfkit
