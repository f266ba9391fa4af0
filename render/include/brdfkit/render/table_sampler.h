// table_sampler.h — importance sampling of a tabulated BRDF (brdf_table.h) in the (σ, ϑ, φ)
// coordinates of coords.h.
//
// For every σ node k the sampler holds a discrete distribution over the table's (ϑ, φ) cells
// (nodes i..i+1 × j..j+1, φ folded to [0, π] by isotropy) with cell weights
//   W_k(cell) ≈ ∫_cell Y(f(σ_k, ϑ, φ)) · max(cos θ, 0) dω,
// Y the Rec.709 luminance (the mean for non-RGB bands) of the table's own (trilinear in f or log f)
// interpolation, integrated by a 4×4 midpoint rule uniform in solid angle. A sample picks a
// cell, then a direction uniformly in the cell's solid angle (1 − cos ϑ and φ uniform), then the
// sign of φ with probability ½; so within slice k the solid-angle pdf is
//   p_k(ω) = P_k(cell) / (2 Ω_cell),   Ω_cell = Δφ · (cos ϑ_i − cos ϑ_i+1).
// Between σ nodes the sampler picks slice k or k+1 with the table's linear weights (1 − t, t),
// so the pdf is exactly p = (1 − t) p_k + t p_k+1. Directions are placed about the mirror of
// the *known* direction (the one whose σ indexes the table): the renderer knows the view
// direction ωo and samples the light direction ωi, which by reciprocity f(ωi, ωo) = f(ωo, ωi)
// is the same lobe. The distribution covers the whole sphere (cells that straddle the horizon
// keep their mass below it); sample() may return a direction with z <= 0, and pdf()
// integrates to 1 over the sphere.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/render/distribution.h>

#include <vector>

namespace brdfkit {

class TableSampler {
  public:
    // Errors: InvalidArgument for a table whose φ axis does not end at π or ϑ axis at π
    // (the sampler needs the full sphere about the mirror direction).
    [[nodiscard]] static Result<TableSampler> create(const BrdfTable& table);

    // `known`: unit, z >= 0. u_slice, u_cell, u1, u2 uniform in [0, 1). Returns a unit vector.
    Vec3d sample(const Vec3d& known, double u_slice, double u_cell, double u1, double u2) const;
    // Solid-angle density of sample() at unit `dir` given `known`.
    double pdf(const Vec3d& known, const Vec3d& dir) const;

    const TableGrid& grid() const { return grid_; }

  private:
    TableGrid grid_;
    std::vector<Distribution1D> slices_;  // one per σ node, over (Nϑ−1)·(Nφ−1) cells
    std::vector<double> omc_;             // 1 − cos ϑ at the ϑ nodes, cancellation-free
    std::vector<double> phi_;             // φ nodes
    int cells_phi_ = 0;

    double slice_pdf(int k, int iv, int ip) const;
};

}  // namespace brdfkit
