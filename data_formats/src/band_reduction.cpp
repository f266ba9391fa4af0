// band_reduction.cpp — reduce_bands of sample_set.h: spectral bands to CIE 1931 XYZ and linear
// Rec.709, and RGB and XYZ into each other, with uncertainties propagated.
#include <brdfkit/core/color.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/sample_set.h>

#include "sample_set_rows.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

namespace brdfkit {
namespace {

using Matrix3 = std::array<std::array<double, 3>, 3>;

// The matrix of a linear map between colour triples (Rgb, Xyz), from its action on the unit
// vectors.
template <typename In, typename Map>
Matrix3 matrix_of(Map map) {
    Matrix3 m{};
    for (size_t c = 0; c < 3; ++c) {
        const auto [v0, v1, v2] = map(In{c == 0 ? 1.0 : 0.0, c == 1 ? 1.0 : 0.0, c == 2 ? 1.0 : 0.0});
        m[0][c] = v0;
        m[1][c] = v1;
        m[2][c] = v2;
    }
    return m;
}
Matrix3 rgb_to_xyz_matrix() { return matrix_of<Rgb>(linear_rec709_to_xyz); }
Matrix3 xyz_to_rgb_matrix() { return matrix_of<Xyz>(xyz_to_linear_rec709); }

bool names_are(const std::vector<Band>& bands, std::string_view a, std::string_view b, std::string_view c) {
    return bands.size() == 3 && bands[0].name == a && bands[1].name == b && bands[2].name == c;
}

// weights[j][k]: output j from input band k.
using BandWeights = std::array<std::vector<double>, 3>;

BandWeights compose(const Matrix3& m, const BandWeights& in) {
    BandWeights out;
    for (size_t j = 0; j < 3; ++j) {
        out[j].assign(in[0].size(), 0.0);
        for (size_t k = 0; k < in[0].size(); ++k)
            for (size_t i = 0; i < 3; ++i) out[j][k] += m[j][i] * in[i][k];
    }
    return out;
}

BandWeights identity() {
    BandWeights id;
    for (size_t j = 0; j < 3; ++j) {
        id[j].assign(3, 0.0);
        id[j][j] = 1.0;
    }
    return id;
}

// The reduction's weights and how they were made (for the metadata).
struct Reduction {
    BandWeights weights;
    std::string method;
};

// Spectral bands to CIE 1931 2° XYZ under D65, then to RGB when asked.
Result<Reduction> spectral_reduction(const std::vector<Band>& bands, BandReduction to) {
    const size_t n = bands.size();
    // The colour code wants increasing wavelengths; keep a permutation back to our order.
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), size_t(0));
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return bands[a].center_nm < bands[b].center_nm; });
    std::vector<double> wl(n);
    for (size_t k = 0; k < n; ++k) wl[k] = bands[order[k]].center_nm;
    auto sw = spectral_to_xyz_weights(wl, Observer::Cie1931_2deg);
    if (!sw) return unexpected(ErrorCode::InvalidArgument, "cannot reduce bands: " + sw.error().message);
    BandWeights xyz;
    for (auto& v : xyz) v.assign(n, 0.0);
    for (size_t k = 0; k < n; ++k) {
        xyz[0][order[k]] = sw->x[k];
        xyz[1][order[k]] = sw->y[k];
        xyz[2][order[k]] = sw->z[k];
    }
    Reduction r;
    r.method = str("spectral (", n, " bands) to CIE 1931 2 deg XYZ under D65, f=1 gives Y=1");
    if (to == BandReduction::Xyz) {
        r.weights = std::move(xyz);
    } else {
        r.weights = compose(xyz_to_rgb_matrix(), xyz);
        r.method += ", then linear Rec.709 RGB (D65 white)";
    }
    return r;
}

Result<Reduction> reduction_of(const std::vector<Band>& bands, BandReduction to) {
    const bool all_spectral =
        !bands.empty() && std::all_of(bands.begin(), bands.end(), [](const Band& b) { return b.spectral(); });
    if (all_spectral) return spectral_reduction(bands, to);
    if (names_are(bands, "r", "g", "b"))
        return Reduction{to == BandReduction::Rgb ? identity() : compose(rgb_to_xyz_matrix(), identity()),
                         to == BandReduction::Rgb ? "identity" : "linear Rec.709 RGB to CIE XYZ (D65)"};
    if (names_are(bands, "x", "y", "z"))
        return Reduction{to == BandReduction::Xyz ? identity() : compose(xyz_to_rgb_matrix(), identity()),
                         to == BandReduction::Xyz ? "identity" : "CIE XYZ to linear Rec.709 RGB (D65)"};
    std::string names;
    for (const Band& b : bands) names += (names.empty() ? "" : ",") + b.name;
    return unexpected(ErrorCode::InvalidArgument,
                      "cannot reduce bands [" + names + "]: need all spectral bands, r,g,b or x,y,z");
}

// `s` with its n values replaced by the 3 weighted sums, u² = Σ w² u² (independent bands).
Sample reduced_sample(const Sample& s, const BandWeights& w, size_t n) {
    Sample r = s;
    r.f.assign(3, 0.0);
    r.u.assign(3, 0.0);
    for (size_t j = 0; j < 3; ++j) {
        double f = 0, u2 = 0;
        for (size_t k = 0; k < n; ++k) {
            if (w[j][k] == 0) continue;  // an unknown u of an unused band stays out
            f += w[j][k] * s.f[k];
            u2 += w[j][k] * w[j][k] * s.u[k] * s.u[k];  // NaN (unknown) propagates
        }
        r.f[j] = f;
        r.u[j] = std::sqrt(u2);
    }
    return r;
}

}  // namespace

Result<SampleSet> reduce_bands(const SampleSet& set, BandReduction to) {
    const size_t n = set.bands.size();
    auto reduction = reduction_of(set.bands, to);
    if (!reduction) return reduction.error();
    SampleSet out;
    out.metadata = set.metadata;
    if (!out.metadata.is_object()) out.metadata = nlohmann::json::object();
    out.metadata["band_reduction"] = {{"to", to == BandReduction::Rgb ? "rgb" : "xyz"},
                                      {"from_bands", internal::bands_json(set.bands)},
                                      {"method", reduction->method},
                                      {"uncertainty", "propagated as independent: u^2 = sum w^2 u^2"}};
    out.bands = to == BandReduction::Rgb
                    ? std::vector<Band>{{"r", 0}, {"g", 0}, {"b", 0}}
                    : std::vector<Band>{{"x", 0}, {"y", 0}, {"z", 0}};
    out.samples.reserve(set.samples.size());
    for (const Sample& s : set.samples) {
        if (s.f.size() != n || s.u.size() != n)
            return unexpected(ErrorCode::InvalidArgument,
                              str("cannot reduce bands: sample ", s.index, " has ", s.f.size(),
                                  " values for ", n, " bands"));
        out.samples.push_back(reduced_sample(s, reduction->weights, n));
    }
    return out;
}

}  // namespace brdfkit
