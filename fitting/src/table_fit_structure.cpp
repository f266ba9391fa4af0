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

// Each sample's corners in unknown space, and into `own` the interpolation weight every unknown
// receives from the samples.
std::vector<Merged> sample_corners(const FitSamples& s, const TableGrid& g, const Unknowns& unknowns,
                                   std::vector<double>& own) {
    std::vector<Merged> corners(s.size());
    for (size_t i = 0; i < s.size(); ++i) {
        const TableCorners c = g.corners(s.coords[i]);
        Merged m;
        for (int k = 0; k < 8; ++k) {
            if (c.weight[size_t(k)] == 0) continue;
            const int id = unknowns.of_node[size_t(c.node[size_t(k)])];
            m.add(id, c.weight[size_t(k)], 0);
            own[size_t(id)] += c.weight[size_t(k)];
        }
        corners[i] = m;
    }
    return corners;
}

// "Has data" judged over the node's neighbourhood (±1 node on every axis, reflecting at φ's
// ends, clamped elsewhere), not the node alone: with more nodes than samples (the accurate
// grid) most nodes between the samples of a plan carry no interpolation weight of their own,
// yet the smoothness term ties them to samples one cell away; pulling them to the prior
// there put the prior's missing colour travel back between the samples.
std::vector<double> neighbourhood_density(const TableGrid& g, const Unknowns& unknowns, const std::vector<double>& own) {
    std::vector<double> density(unknowns.rep_node.size(), 0.0);
    for (size_t k = 0; k < density.size(); ++k) {
        const int64_t rep = unknowns.rep_node[k];
        const int ip = int(rep % g.phi.count), iv = int((rep / g.phi.count) % g.vartheta.count),
                  is = int(rep / (int64_t(g.phi.count) * g.vartheta.count));
        double d = 0;
        for (int ds = -1; ds <= 1; ++ds)
            for (int dv = -1; dv <= 1; ++dv)
                for (int dp = -1; dp <= 1; ++dp) {
                    const int js = std::clamp(is + ds, 0, g.sigma.count - 1);
                    const int jv = std::clamp(iv + dv, 0, g.vartheta.count - 1);
                    int jp = ip + dp;
                    if (jp < 0) jp = 1;
                    if (jp > g.phi.count - 1) jp = g.phi.count - 2;
                    d += own[size_t(unknowns.of_node[size_t(g.node_id(js, jv, jp))])];
                }
        density[k] = d;
    }
    return density;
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
    std::vector<double> own(nu, 0.0);
    st.sample_corners = sample_corners(s, g, st.unknowns, own);
    st.density = neighbourhood_density(g, st.unknowns, own);
    add_smoothness_stencils(g, o, s.size(), st);
    if (o.reciprocity_sigma > 0) st.reciprocity = reciprocity_pairs(g, st);
    return st;
}

}  // namespace brdfkit::internal
