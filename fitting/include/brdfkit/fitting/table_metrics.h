// table_metrics.h — what the fit measures on a BrdfTable: the directional albedo integrated
// from the table, reciprocity, and colour under D65 at given geometries. (The interpolation
// weights stage 2's residuals go through are the table's own: TableGrid::corners in
// data_formats/brdf_table.h.)
#pragma once
#include <brdfkit/core/color.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/result.h>
#include <brdfkit/data_formats/brdf_table.h>

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace brdfkit {

// Directional albedo ρ(σ) = ∫ f(σ, ϑ, φ) cos θo dω of `band` over the visible hemisphere
// (dimensionless), integrated in (ϑ, φ) about the mirror direction with the sin ϑ Jacobian:
// midpoint rule with `subdivisions`² points per table cell in the warped variable u (ϑ = π u²,
// dϑ = 2π u du), so every trilinear cell — and a lobe narrower than a cell at ϑ ≈ 0 — is
// integrated to the interpolant's own accuracy; the horizon (cos θo = 0) cuts through cells and
// is resolved by the subdivision. `cosine_weighted` = false integrates f alone (the "energy" of a
// lobe: ∫ f dω). `subdivisions` in 1..64.
double table_directional_albedo(const BrdfTable& table, double sigma, int band, int subdivisions = 8,
                                bool cosine_weighted = true);

// The largest albedo over σ ∈ {0°, 5°, ..., 85°, 89°} and all bands; where (σ, band).
struct AlbedoMax {
    double albedo = 0;
    double sigma_deg = 0;
    int band = 0;
};
AlbedoMax table_max_albedo(const BrdfTable& table, int subdivisions = 4);

// Energy conservation as a projection on node values (BrdfTable order, as fit_table_values
// returns them): where the directional albedo ρ(σ) of a band exceeds `max_albedo` (checked at
// table_max_albedo's incidences and at every σ node, with its 4×4 integration), the σ slices
// bracketing that incidence are scaled down by the factor that brings ρ(σ) to the bound. ρ is
// linear in the values and slices only ever shrink, so a fix never creates a violation
// elsewhere; three rounds settle neighbouring incidences. Why a fit needs it: beyond the data
// (σ above the largest measured incidence) the table is the prior's extrapolation, and a GGX
// prior tabulated at grazing incidence piles its peak onto the horizon nodes, whose trilinear
// spread over the horizon cells integrates to ρ > 1 (3.4 at σ = 89° for the pearl-colorshift
// prior). `values` must hold grid.node_count()·bands.size() finite values ≥ 0.
struct EnergyBound {
    int slices = 0;              // (σ node, band) pairs scaled
    double min_factor = 1;       // the strongest scaling
    double from_sigma_deg = 90;  // the lowest σ node scaled
};
EnergyBound enforce_energy_bound(const TableGrid& grid, const std::vector<TableBand>& bands,
                                 std::vector<float>& values, double max_albedo = 1.0);

// Reciprocity of the table: for `pairs` random direction pairs with θi, θo ≤ 80° (seeded), the
// relative difference |f(ωi, ωo) − f(ωo, ωi)| / max(mean of the two, floor_b) pooled over bands.
// floor_b = 1e-3 × the band's mean value in the domain keeps near-zero values from dominating.
struct ReciprocityError {
    double median = 0, p95 = 0, max = 0;
};
ReciprocityError table_reciprocity_error(const BrdfTable& table, int pairs = 20000, uint64_t seed = 7);

// The colour of f as a reflectance factor π·f under D65 (color.h): spectral bands through the CIE
// 1964 10° observer (white: D65 under 10°); r,g,b bands through the Rec.709 matrix (whose
// observer is the 1931 2°: for RGB data the 10° observer is not recoverable, which the report
// says); x,y,z bands as they are (2°). Errors: Unsupported for other band sets.
class BandColor {
  public:
    [[nodiscard]] static Result<BandColor> create(std::span<const TableBand> bands);
    Lab lab(std::span<const double> f) const;
    Lab lab(std::span<const float> f) const;
    const char* observer_note() const;

  private:
    enum class Kind { Spectral, Rgb, Xyz } kind_ = Kind::Rgb;
    SpectralWeights weights_;
    Xyz white_;
};

// The six car-paint multi-angle geometries (45as-15, 45as15, 45as25, 45as45, 45as75, 45as110).
struct MultiAngleGeometry {
    std::string name;
    SpecularCoordsd coords;
};
std::vector<MultiAngleGeometry> multi_angle_geometries();

}  // namespace brdfkit
