// hue_travel.cpp — in-plane colour paths of measured samples and models (hue_travel.h).
#include <brdfkit/fitting/hue_travel.h>

#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace brdfkit {
namespace {

// Hue difference folded into (−180°, 180°].
double wrap_deg(double d) {
    while (d > 180) d -= 360;
    while (d <= -180) d += 360;
    return d;
}

}  // namespace

double HuePathPoint::chroma() const { return std::hypot(lab.a, lab.b); }
double HuePathPoint::hue_deg() const { return std::atan2(lab.b, lab.a) / kRadPerDeg; }

std::string HuePathPoint::to_string() const {
    std::ostringstream s;
    s << "HuePathPoint{sigma " << sigma_deg << " deg, aspecular " << aspecular_deg << " deg, Lab (" << lab.l << ", "
      << lab.a << ", " << lab.b << ")}";
    return s.str();
}

std::vector<HuePathPoint> measured_hue_path(const SampleSet& set, const BandColor& color, double sigma_deg,
                                            double tolerance_deg) {
    std::vector<HuePathPoint> out;
    const double max_out = std::sin(tolerance_deg * kRadPerDeg);
    for (size_t i = 0; i < set.samples.size(); ++i) {
        const Sample& s = set.samples[i];
        if (!(std::abs(s.sigma_deg - sigma_deg) <= tolerance_deg)) continue;
        const double v = s.vartheta_deg * kRadPerDeg, p = s.phi_deg * kRadPerDeg;
        // The out-of-plane component of ωo in the (r, t1, t2) basis is sin ϑ sin φ.
        if (!(std::abs(std::sin(v) * std::sin(p)) <= max_out)) continue;
        if (s.f.size() != set.bands.size()) continue;
        HuePathPoint h;
        h.sigma_deg = s.sigma_deg;
        h.aspecular_deg = std::cos(p) >= 0 ? s.vartheta_deg : -s.vartheta_deg;
        h.lab = color.lab(std::span<const double>(s.f));
        h.sample = i;
        out.push_back(h);
    }
    std::sort(out.begin(), out.end(), [](const HuePathPoint& a, const HuePathPoint& b) { return a.aspecular_deg < b.aspecular_deg; });
    return out;
}

std::vector<HuePathPoint> model_hue_path(const BandEvaluator& eval, int bands, const BandColor& color, double sigma_deg,
                                         std::span<const double> aspecular_deg) {
    std::vector<HuePathPoint> ref;
    for (double g : aspecular_deg) {
        HuePathPoint h;
        h.sigma_deg = sigma_deg;
        h.aspecular_deg = g;
        ref.push_back(h);
    }
    return model_hue_path(eval, bands, color, ref);
}

std::vector<HuePathPoint> model_hue_path(const BandEvaluator& eval, int bands, const BandColor& color,
                                         std::span<const HuePathPoint> reference) {
    BRDFKIT_CHECK(bands > 0);
    std::vector<double> f(static_cast<size_t>(bands));
    std::vector<HuePathPoint> out;
    out.reserve(reference.size());
    for (const HuePathPoint& r : reference) {
        HuePathPoint h;
        h.sigma_deg = r.sigma_deg;
        h.aspecular_deg = r.aspecular_deg;
        eval(aspecular_coords(r.sigma_deg * kRadPerDeg, r.aspecular_deg * kRadPerDeg), std::span<double>(f));
        h.lab = color.lab(std::span<const double>(f));
        out.push_back(h);
    }
    return out;
}

double hue_range_deg(std::span<const HuePathPoint> path, double min_chroma) {
    double lo = 0, hi = 0, prev = 0;
    int n = 0;
    for (const HuePathPoint& p : path) {
        if (!(p.chroma() >= min_chroma)) continue;
        const double h = n == 0 ? p.hue_deg() : prev + wrap_deg(p.hue_deg() - prev);
        lo = n == 0 ? h : std::min(lo, h);
        hi = n == 0 ? h : std::max(hi, h);
        prev = h;
        ++n;
    }
    return n >= 2 ? hi - lo : 0;
}

HueTravelComparison compare_hue_paths(std::span<const HuePathPoint> reference, std::span<const HuePathPoint> model,
                                      double min_chroma) {
    BRDFKIT_CHECK_MSG(reference.size() == model.size(), reference.size() << " vs " << model.size());
    HueTravelComparison c;
    c.points = int(reference.size());
    double sum = 0, sum_h = 0;
    std::vector<double> de;
    // The model's hue range is taken over the points where both hues are defined, so a model
    // cannot score travel where the paint is grey (a dark, noisy region turning through every hue).
    std::vector<HuePathPoint> model_hued;
    for (size_t i = 0; i < reference.size(); ++i) {
        de.push_back(ciede2000(model[i].lab, reference[i].lab));
        sum += de.back();
        c.max_delta_e00 = std::max(c.max_delta_e00, de.back());
        if (reference[i].chroma() >= min_chroma && model[i].chroma() >= min_chroma) {
            sum_h += std::abs(wrap_deg(model[i].hue_deg() - reference[i].hue_deg()));
            ++c.hue_points;
            model_hued.push_back(model[i]);
        }
    }
    c.mean_delta_e00 = c.points ? sum / c.points : 0;
    if (!de.empty()) {
        std::sort(de.begin(), de.end());
        c.median_delta_e00 = de.size() % 2 ? de[de.size() / 2] : 0.5 * (de[de.size() / 2 - 1] + de[de.size() / 2]);
    }
    c.mean_abs_hue_difference_deg = c.hue_points ? sum_h / c.hue_points : 0;
    c.reference_hue_range_deg = hue_range_deg(reference, min_chroma);
    c.model_hue_range_deg = hue_range_deg(model_hued, min_chroma);
    return c;
}

std::string HueTravelComparison::to_string() const {
    std::ostringstream s;
    s << "HueTravelComparison{" << points << " points, dE00 mean " << mean_delta_e00 << " median " << median_delta_e00
      << " max " << max_delta_e00
      << ", h_ab range " << model_hue_range_deg << " deg (reference " << reference_hue_range_deg << "), mean |dh| "
      << mean_abs_hue_difference_deg << " deg over " << hue_points << "}";
    return s.str();
}

}  // namespace brdfkit
