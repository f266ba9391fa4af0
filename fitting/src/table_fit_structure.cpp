// table_fit_structure.cpp — the shared structure of stage 2 (table_fit_structure.h).
#include "table_fit_structure.h"

#include <brdfkit/core/angles.h>

#include <algorithm>
#include <cmath>
#include <unordered_set>

namespace brdfkit::internal {
namespace {

Unknowns tie_nodes(const TableGrid& g) {
    Unknowns u;
    u.of_node.assign(size_t(g.node_count()), -1);
    for (int is = 0; is < g.sigma.count; ++is)
        for (int iv = 0; iv < g.vartheta.count; ++iv)
            for (int ip = 0; ip < g.phi.count; ++ip) {
                const int64_t n = g.node_id(is, iv, ip);
                const int64_t rep = (is == 0 || iv == 0) ? g.node_id(is, iv, 0) : n;
                if (u.of_node[size_t(rep)] < 0) {
                    u.of_node[size_t(rep)] = int(u.rep_node.size());
                    u.rep_node.push_back(rep);
                }
                u.of_node[size_t(n)] = u.of_node[size_t(rep)];
            }
    return u;
}

SpecularCoordsd node_coords(const TableGrid& g, int64_t n) {
    const int ip = int(n % g.phi.count);
    const int iv = int((n / g.phi.count) % g.vartheta.count);
    const int is = int(n / (int64_t(g.phi.count) * g.vartheta.count));
    return {g.sigma.node(is), g.vartheta.node(iv), g.phi.node(ip)};
}

// Each sample's corners in unknown space.
std::vector<Merged> sample_corners(const FitSamples& s, const TableGrid& g, const Unknowns& unknowns) {
    std::vector<Merged> corners(s.size());
    for (size_t i = 0; i < s.size(); ++i) {
        const TableCorners c = g.corners(s.coords[i]);
        Merged m;
        for (int k = 0; k < 8; ++k) {
            if (c.weight[size_t(k)] == 0) continue;
            const int id = unknowns.of_node[size_t(c.node[size_t(k)])];
            m.add(id, c.weight[size_t(k)], 0);
        }
        corners[i] = m;
    }
    return corners;
}

// The scale at which "a node's neighbourhood carries data" is judged: ±1 node of this grid on
// every axis (the fast preset's spacing in the warped variables). Fixed in angle, not in nodes:
// judged over ±1 node of the table's own grid, a finer grid found more of its nodes "empty"
// between the same samples and pulled them to the prior, so on sparse real data the finer
// presets fitted worse (docs/fitting.md, "Regularisation that does not depend on the grid").
TableGrid density_reference_grid(const TableGrid& g) {
    TableGrid ref = g;
    ref.sigma.count = kDensityReferenceNodes[0];
    ref.vartheta.count = kDensityReferenceNodes[1];
    ref.phi.count = kDensityReferenceNodes[2];
    return ref;
}

// Σ of the samples' interpolation weights over each node of `ref` and its 26 neighbours
// (reflecting at φ's ends, clamped elsewhere): how much data lies within about one reference
// cell of it. The smoothness ties a node to samples a cell away, so a node with none of its own
// weight but samples next to it is not "empty".
std::vector<double> reference_density(const FitSamples& s, const TableGrid& ref) {
    std::vector<double> own(size_t(ref.node_count()), 0.0);
    for (size_t i = 0; i < s.size(); ++i) {
        const TableCorners c = ref.corners(s.coords[i]);
        for (int k = 0; k < 8; ++k) own[size_t(c.node[size_t(k)])] += c.weight[size_t(k)];
    }
    std::vector<double> density(own.size(), 0.0);
    for (int is = 0; is < ref.sigma.count; ++is)
        for (int iv = 0; iv < ref.vartheta.count; ++iv)
            for (int ip = 0; ip < ref.phi.count; ++ip) {
                double d = 0;
                for (int ds = -1; ds <= 1; ++ds)
                    for (int dv = -1; dv <= 1; ++dv)
                        for (int dp = -1; dp <= 1; ++dp) {
                            const int js = std::clamp(is + ds, 0, ref.sigma.count - 1);
                            const int jv = std::clamp(iv + dv, 0, ref.vartheta.count - 1);
                            int jp = ip + dp;
                            if (jp < 0) jp = 1;
                            if (jp > ref.phi.count - 1) jp = ref.phi.count - 2;
                            d += own[size_t(ref.node_id(js, jv, jp))];
                        }
                density[size_t(ref.node_id(is, iv, ip))] = d;
            }
    return density;
}

// The reference density interpolated at each unknown of the table's grid.
std::vector<double> neighbourhood_density(const FitSamples& s, const TableGrid& g, const Structure& st) {
    const TableGrid ref = density_reference_grid(g);
    const std::vector<double> ref_density = reference_density(s, ref);
    std::vector<double> density(st.unknown_coords.size(), 0.0);
    for (size_t k = 0; k < density.size(); ++k) {
        const TableCorners c = ref.corners(st.unknown_coords[k]);
        double d = 0;
        for (int j = 0; j < 8; ++j)
            if (c.weight[size_t(j)] > 0) d += c.weight[size_t(j)] * ref_density[size_t(c.node[size_t(j)])];
        density[k] = d;
    }
    return density;
}

// Each unknown's share of the per-node terms (the prior's pull, reciprocity), so that
// Σ_n w_n r_n² approximates the same integral over the unit cube of warped coordinates on every
// grid: the cell volume of the grid relative to the reference grid's (1 on the fast grid).
// Without it the total pull grew with the node count (6k nodes fast, 104k accurate) while the
// data stayed the same, and the finer presets were held harder to the prior and to reciprocity.
double cell_weight(const TableGrid& g) {
    const TableGrid ref = density_reference_grid(g);
    auto cell = [](const TableGrid& t) {
        return 1.0 / (double(t.sigma.count - 1) * double(t.vartheta.count - 1) * double(t.phi.count - 1));
    };
    return cell(g) / cell(ref);
}

// Second differences in u along each axis, deduplicated in unknown space (tied rows would
// otherwise repeat the same stencil Nφ times), and the reflecting ends of φ.
void add_smoothness_stencils(const TableGrid& g, const TableFitOptions& o, size_t samples, Structure& st) {
    const int n[3] = {g.sigma.count, g.vartheta.count, g.phi.count};
    const double du[3] = {1.0 / (n[0] - 1), 1.0 / (n[1] - 1), 1.0 / (n[2] - 1)};
    const double cell = du[0] * du[1] * du[2];
    std::unordered_set<uint64_t> seen;
    auto key = [](int a, int b, int c) { return (uint64_t(a) << 42) | (uint64_t(b) << 21) | uint64_t(c); };
    for (int axis = 0; axis < 3; ++axis) {
        const double lambda = effective_smoothness(o, samples) * o.smoothness_axis[axis];
        if (!(lambda > 0)) continue;
        const double w = std::sqrt(lambda * cell) / (du[axis] * du[axis]);
        for (int is = 0; is < n[0]; ++is)
            for (int iv = 0; iv < n[1]; ++iv)
                for (int ip = 0; ip < n[2]; ++ip) {
                    int idx[3] = {is, iv, ip};
                    auto unknown_at = [&](int offset) {
                        int j[3] = {idx[0], idx[1], idx[2]};
                        j[axis] += offset;
                        return st.unknowns.of_node[size_t(g.node_id(j[0], j[1], j[2]))];
                    };
                    const int i = idx[axis];
                    if (i > 0 && i < n[axis] - 1) {
                        const int a = unknown_at(-1), b = unknown_at(0), c = unknown_at(1);
                        if (a == b || b == c || a == c) continue;
                        if (!seen.insert(key(a, b, c)).second) continue;
                        st.second_differences.push_back({a, b, c, w});
                    } else if (axis == 2) {
                        // Reflecting ends of φ: the ghost node mirrors the neighbour, so the
                        // second difference is 2(x₁ − x₀); half-cell weight at the boundary.
                        const int a = unknown_at(0), b = unknown_at(i == 0 ? 1 : -1);
                        if (a == b) continue;
                        if (!seen.insert(key(a, b, a)).second) continue;
                        st.boundary_differences.push_back({a, b, 2 * w * std::sqrt(0.5)});
                    }
                }
    }
}

// For each unknown inside the domain with ϑ > 0 and θi, θo ≤ 85°: the node and the corners of
// its reciprocal geometry (ωo, ωi).
std::vector<Merged> reciprocity_pairs(const TableGrid& g, const Structure& st) {
    std::vector<Merged> pairs;
    const double cos_max = std::cos(85 * kPi / 180);
    for (size_t k = 0; k < st.unknown_coords.size(); ++k) {
        const SpecularCoordsd c = st.unknown_coords[k];
        if (c.vartheta <= 0) continue;
        const DirectionPair<double> d = from_specular(c);
        if (d.wo.z < cos_max || d.wi.z < cos_max) continue;
        SpecularCoordsd rc = to_specular(d.wo, d.wi);
        const TableCorners cr = g.corners(rc);
        Merged m;
        m.add(int(k), 1, 0);
        for (int j = 0; j < 8; ++j)
            if (cr.weight[size_t(j)] > 0) m.add(st.unknowns.of_node[size_t(cr.node[size_t(j)])], 0, cr.weight[size_t(j)]);
        if (m.n < 2) continue;  // the reciprocal geometry is the node itself
        pairs.push_back(m);
    }
    return pairs;
}

}  // namespace

double effective_smoothness(const TableFitOptions& o, size_t samples) {
    if (!(o.smoothness_reference_samples > 0)) return o.smoothness;
    return o.smoothness * std::min(1.0, double(samples) / o.smoothness_reference_samples);
}

Structure build_structure(const FitSamples& s, const TableFitOptions& o) {
    const TableGrid& g = o.grid;
    Structure st;
    st.unknowns = tie_nodes(g);
    const size_t nu = st.unknowns.rep_node.size();
    st.unknown_coords.resize(nu);
    for (size_t k = 0; k < nu; ++k) st.unknown_coords[k] = node_coords(g, st.unknowns.rep_node[k]);
    st.sample_corners = sample_corners(s, g, st.unknowns);
    st.density = neighbourhood_density(s, g, st);
    st.cell_weight = cell_weight(g);
    add_smoothness_stencils(g, o, s.size(), st);
    if (o.reciprocity_sigma > 0) st.reciprocity = reciprocity_pairs(g, st);
    return st;
}

}  // namespace brdfkit::internal
