// table_fit_structure.h (internal to fitting/) — what every band of stage 2 shares, built once
// from the grid and the training samples: the unknowns (nodes tied on the singular lines), each
// sample's interpolation corners, the data density per unknown, the smoothness stencils and the
// reciprocity pairs (table_fit.h describes the terms they become).
#pragma once
#include <brdfkit/core/check.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/fitting/fit_samples.h>
#include <brdfkit/fitting/table_fit.h>

#include "table_fit_costs.h"

#include <cstdint>
#include <vector>

namespace brdfkit::internal {

// Node → unknown: nodes on σ = 0 and on ϑ = 0 share one unknown across φ (docs/design.md: an
// isotropic f cannot depend on φ there). Representative node: the one with iφ = 0.
struct Unknowns {
    std::vector<int> of_node;          // unknown index per node
    std::vector<int64_t> rep_node;     // representative node per unknown
};

// Distinct unknowns of a set of weighted nodes, their weights summed.
struct Merged {
    int n = 0;
    int id[LogInterpCost::kMaxBlocks];
    double a[LogInterpCost::kMaxBlocks], b[LogInterpCost::kMaxBlocks];
    void add(int unknown, double wa, double wb) {
        for (int k = 0; k < n; ++k)
            if (id[k] == unknown) {
                a[k] += wa;
                b[k] += wb;
                return;
            }
        BRDFKIT_CHECK(n < LogInterpCost::kMaxBlocks);
        id[n] = unknown;
        a[n] = wa;
        b[n] = wb;
        ++n;
    }
};

struct Structure {
    Unknowns unknowns;
    std::vector<Merged> sample_corners;  // per training sample
    // Per unknown: the samples' interpolation weight within about one reference cell
    // (kDensityReferenceNodes), the same angular scale on every grid.
    std::vector<double> density;
    double cell_weight = 1;              // the grid's cell volume over the reference grid's
    struct Triple { int a, b, c; double weight; };
    std::vector<Triple> second_differences;
    struct Pair { int a, b; double weight; };
    std::vector<Pair> boundary_differences;
    std::vector<Merged> reciprocity;     // a: the node, b: its reciprocal's corners
    std::vector<SpecularCoordsd> unknown_coords;
};

// The grid (σ × ϑ × φ nodes, the fast preset's) whose cells set the scale of "near the data"
// and the unit of the prior term's weight, whatever grid is fitted.
inline constexpr int kDensityReferenceNodes[3] = {16, 48, 8};

// λ after the sparse-data scaling of TableFitOptions::smoothness_reference_samples.
double effective_smoothness(const TableFitOptions& o, size_t samples);

Structure build_structure(const FitSamples& s, const TableFitOptions& o);

// x = log f at every unknown of `band`, started from the prior: every pass of table_fit.h over
// the terms `st` gives (table_fit.cpp).
TableBandReport solve_band(const FitSamples& s, const AnalyticPrior& prior, const TableFitOptions& o,
                           const Structure& st, int band, int ceres_threads, std::vector<double>& x,
                           const ProgressCallback& progress);

}  // namespace brdfkit::internal
