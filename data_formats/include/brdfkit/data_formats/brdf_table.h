// brdf_table.h — an isotropic BRDF tabulated on the (σ, ϑ, φ) grid of coords.h, and its file
// format (`.bkt`). Values are f in 1/sr (no cosine factor), one channel per band, stored in
// [σ][ϑ][φ][band] order. Immutable once built; fitting/ writes tables, render/ reads them;
// eval() is thread-safe.
//
// File layout (all little-endian):
//   8 bytes  magic  89 'B' 'K' 'T' 0D 0A 1A 0A   (PNG-style: catches text-mode and 7-bit damage)
//   u32      format version (1: trilinear in f; 2: trilinear in log f, TableInterpolation)
//   u32      header length H (≤ 16 MiB)
//   H bytes  JSON header: axes with warps, bands with centres, units, domain, provenance
//   u64      value count N (must equal Nσ·Nϑ·Nφ·bands)
//   N × f32  values
//   u32      CRC-32 (zlib polynomial) of every byte before it
#pragma once
#include <brdfkit/core/coords.h>
#include <brdfkit/core/result.h>

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace brdfkit {

// How node i of n maps to an angle: u = i/(n−1); Linear: angle = max·u; Square: angle = max·u².
// The square warp puts nodes densely near 0 — for ϑ, where clearcoat lobes are 1–2° wide.
enum class AxisWarp { Linear, Square };

struct TableAxis {
    int count = 0;       // ≥ 2 nodes, the first at 0 and the last at max_rad
    double max_rad = 0;  // σ: π/2, ϑ: π, φ: π (isotropy folds φ into [0, π])
    AxisWarp warp = AxisWarp::Linear;

    double node(int i) const;
    // Inverse of node(): the fractional node index of `angle`, clamped to [0, count − 1].
    double continuous_index(double angle) const;
};

// The 8 grid nodes around a point and their trilinear weights, as BrdfTable::eval() uses them
// (φ folded, σ and ϑ clamped to the grid): eval(c, b) == Σ_k weight[k]·value(node[k], b) for a
// Linear table, exp(Σ_k weight[k]·log(value(node[k], b) + c_b)) − c_b for a Log one (c_b the
// band's log_offset), up to float rounding.
// Weights are ≥ 0 and sum to 1; corners with weight 0 are still listed (always 8 distinct
// nodes). The fitter's residuals go through these weights, so the nodes it fits are right for
// the table's own interpolation.
struct TableCorners {
    std::array<int64_t, 8> node{};    // TableGrid::node_id numbering
    std::array<double, 8> weight{};
};

struct TableGrid {
    TableAxis sigma, vartheta, phi;

    int64_t node_count() const { return int64_t(sigma.count) * vartheta.count * phi.count; }
    // Id of node (iσ, iϑ, iφ): (iσ·Nϑ + iϑ)·Nφ + iφ, i.e. BrdfTable::index(iσ, iϑ, iφ, 0) / bands.
    int64_t node_id(int i_sigma, int i_vartheta, int i_phi) const {
        return (int64_t(i_sigma) * vartheta.count + i_vartheta) * phi.count + i_phi;
    }
    // The nodes and weights BrdfTable::eval() interpolates between at `c`.
    TableCorners corners(const SpecularCoordsd& c) const;
    std::string to_string() const;  // "45x32x16 (vartheta warp square)"
};

// Named sizes (docs/formats.md#brdf-table): fast 23×16×8, balanced 45×32×16, accurate 90×64×32, all with
// the square ϑ warp. `spec` is a preset name or "NσxNϑxNφ" (e.g. "60x48x24").
// Errors: InvalidArgument naming the spec and what is wrong.
[[nodiscard]] Result<TableGrid> parse_table_grid(std::string_view spec);
TableGrid table_grid_preset_balanced();

// What a table interpolates between its nodes (docs/formats.md, "Evaluation"). Linear: f
// itself (format version 1). Log: log(f + c), c the band's log_offset, so
// f = exp(Σ w log(f_k + c)) − c (format version 2). Where f ≫ c — a lobe — that is log
// interpolation, exact for a lobe exponential in the node index: near the mirror, where a clear
// coat's f falls by decades within a few nodes, the chord of f lies far above the curve (MERL
// import of the layered paints, near-mirror p95 12–27 % linear, 3–6 % in log, docs/accuracy.md).
// Where f ≲ c — the diffuse body — it is nearly linear, which follows a diffuse level plus a
// lobe's tail better than log does (pure log raised the p95 of random geometries 2.4 → 3.0 %).
// With c = 0, values below kLogInterpolationFloor × the band's largest are taken at that floor,
// so a zero node does not send its neighbours' cells to 0.
enum class TableInterpolation { Linear, Log };
inline constexpr double kLogInterpolationFloor = 1e-12;
const char* to_string(TableInterpolation interpolation);

struct TableBand {
    std::string name;       // "r", "g", "b", "x", "y", "z", or "550nm"
    double center_nm = 0;   // 0 when the band is not a wavelength (RGB, XYZ)
    // Log tables: c of log(f + c) in 1/sr, ≥ 0; left unset, BrdfTable::create sets it to the
    // median of the band's node values (the diffuse level of a paint). Linear tables: unset.
    std::optional<double> log_offset;
};
std::vector<TableBand> rgb_bands();

// Upper bounds on what a table may hold; a header beyond them is refused before any allocation.
inline constexpr int kMaxAxisNodes = 4096;
inline constexpr int kMaxTableBands = 1024;
inline constexpr int64_t kMaxTableValues = int64_t(1) << 28;  // 1 GiB of float32

class BrdfTable {
  public:
    // Fails with InvalidArgument if an axis has < 2 nodes or a non-positive max, the sizes are
    // beyond the caps above, `values` does not hold node_count()·bands floats, or any value is
    // negative, NaN or infinite, or a band's log_offset is negative or not finite (or set on a
    // Linear table). `metadata` is kept as the header's "provenance" (fit report, source
    // session, ...).
    [[nodiscard]] static Result<BrdfTable> create(TableGrid grid, std::vector<TableBand> bands,
                                                  std::vector<float> values,
                                                  nlohmann::json metadata = nlohmann::json::object(),
                                                  TableInterpolation interpolation = TableInterpolation::Linear);

    const TableGrid& grid() const { return grid_; }
    const std::vector<TableBand>& bands() const { return bands_; }
    int band_count() const { return int(bands_.size()); }
    std::span<const float> values() const { return values_; }
    const nlohmann::json& metadata() const { return metadata_; }
    TableInterpolation interpolation() const { return interpolation_; }

    int64_t index(int i_sigma, int i_vartheta, int i_phi, int band) const {
        return grid_.node_id(i_sigma, i_vartheta, i_phi) * band_count() + band;
    }
    float at(int i_sigma, int i_vartheta, int i_phi, int band) const {
        return values_[size_t(index(i_sigma, i_vartheta, i_phi, band))];
    }

    // Trilinear value (in f or in log f: interpolation()) of every band at `c` (φ folded by
    // isotropy, σ and ϑ clamped to the grid: the weights of TableGrid::corners) into `out`
    // (band_count() floats). Points outside
    // the reflection domain get the table's extrapolated values; callers decide visibility with
    // cos_theta_o().
    void eval(const SpecularCoordsd& c, std::span<float> out) const;
    float eval(const SpecularCoordsd& c, int band) const;

    // Statistics over the nodes inside the reflection domain (cos θo ≥ 0).
    struct Stats {
        double min = 0, max = 0, mean = 0;
        int64_t nodes_in_domain = 0;
    };
    Stats stats(int band) const;

    std::string to_string() const;

  private:
    BrdfTable() = default;
    void prepare_log_values();
    TableGrid grid_;
    std::vector<TableBand> bands_;
    std::vector<float> values_;
    std::vector<float> log_values_;   // Log tables: log max(value + offset, floor), same order
    std::vector<float> log_offsets_;  // Log tables: each band's offset c
    nlohmann::json metadata_;
    TableInterpolation interpolation_ = TableInterpolation::Linear;
};

// Errors: NotFound, Io, Malformed (names the file and the field or byte range, e.g. "truncated:
// header says 884736 values, file holds 1200"), Unsupported (a version other than 1 and 2, an
// interpolation the version does not define), LimitExceeded (sizes
// above the caps), and checksum mismatches as Malformed.
[[nodiscard]] Result<BrdfTable> read_brdf_table(const std::filesystem::path& file);
// Written atomically (temporary file, fsync, rename).
[[nodiscard]] Result<void> write_brdf_table(const BrdfTable& table, const std::filesystem::path& file);

// The same, from and to bytes in memory (for fuzzing and tests). `name` labels errors.
[[nodiscard]] Result<BrdfTable> parse_brdf_table(std::string_view bytes, std::string_view name);
std::string serialize_brdf_table(const BrdfTable& table);

// True when `bytes` start with the table magic.
bool looks_like_brdf_table(std::string_view bytes);

}  // namespace brdfkit
