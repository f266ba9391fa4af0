// color.h — colour science for BRDF values: spectra → CIE XYZ under D65, XYZ ⇄ linear Rec.709
// RGB, CIELAB and CIEDE2000. A BRDF is a reflectance quantity, so "the colour of f" is the
// colour of f(λ) as a reflectance under D65, normalised so that f(λ) ≡ 1 gives Y = 1 and, in
// Rec.709 (whose white is D65), RGB ≈ (1, 1, 1).
//
// The CIE tables (1931 2° and 1964 10° observers, D65) are embedded at 5 nm, 380–780 nm, generated
// from ../shared/data/colour/ by scripts/gen_cie_tables.py (source: CIE, CC BY-SA 4.0; see
// core/src/cie_tables.inc for the citation).
#pragma once
#include <brdfkit/core/result.h>

#include <concepts>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace brdfkit {

enum class Observer { Cie1931_2deg, Cie1964_10deg };

struct Xyz {  // CIE XYZ tristimulus values, scaled so the white of interest has Y = 1
    double x = 0, y = 0, z = 0;
    std::string to_string() const;
};
struct Rgb {  // linear, Rec.709 / sRGB primaries, D65 white
    double r = 0, g = 0, b = 0;
    std::string to_string() const;
};
struct Lab {  // CIE 1976 L*a*b*
    double l = 0, a = 0, b = 0;
    std::string to_string() const;
};

// One row of the embedded tables: wavelength (nm, in air), the colour-matching functions of one
// observer (dimensionless, ȳ peak = 1) and the D65 relative spectral power (S(560) = 100).
struct CieSample {
    double wavelength_nm = 0, xbar = 0, ybar = 0, zbar = 0, d65 = 0;
};
// The embedded table of `observer`: 81 rows, 380–780 nm in 5 nm steps. Beyond these ends the
// observer × D65 product is taken as 0 (for D65, 3e-6 of Y lies outside; (x, y) moves ~3e-5).
std::span<const CieSample> cie_table_5nm(Observer observer);

// Linear weights from a sampled spectrum to XYZ: X = Σ_k x[k]·v[k], likewise Y and Z.
// The spectrum is taken piecewise linear between the given wavelengths and constant beyond the
// first and last (an approximation, named here: bands outside the data are extrapolated flat).
// Integrated against observer × D65 at the embedded 5 nm resolution and normalised so a
// constant spectrum of 1 gives Y = 1.
// Quadrature: the products x̄·S, ȳ·S, z̄·S are formed at the 5 nm table nodes and interpolated
// linearly between them; (hat basis) × that — a quadratic between consecutive nodes of the
// merged wavelength grids — is integrated exactly (Simpson per sub-interval). For a constant
// spectrum this is the trapezoid rule on the 5 nm grid (CIE 15 summation); narrow bands (< 5 nm)
// are weighted by their true width, not by the table spacing. d65_white() uses the same integral.
struct SpectralWeights {
    std::vector<double> x, y, z;  // one weight per input wavelength
    Observer observer = Observer::Cie1931_2deg;
};

// Errors: InvalidArgument if the wavelengths are empty, not strictly increasing, or outside
// 300–830 nm.
[[nodiscard]] Result<SpectralWeights> spectral_to_xyz_weights(std::span<const double> wavelengths_nm,
                                                              Observer observer = Observer::Cie1931_2deg);
// XYZ of `values` (one per wavelength given to spectral_to_xyz_weights; the sizes must match,
// which is checked: a mismatch is a bug).
Xyz apply(const SpectralWeights& w, std::span<const double> values);
// Why this overload: called unqualified with a std::vector or std::array, argument-dependent
// lookup also finds std::apply, a template that matches exactly and then fails to compile. This
// more constrained template wins over std::apply and forwards to the span version above.
template <typename Weights, typename Values>
    requires std::same_as<std::remove_cvref_t<Weights>, SpectralWeights> &&
             std::convertible_to<Values&&, std::span<const double>>
Xyz apply(Weights&& w, Values&& values) {
    return apply(std::as_const(w), std::span<const double>(values));
}

// The D65 white point of `observer`, normalised to Y = 1.
Xyz d65_white(Observer observer = Observer::Cie1931_2deg);

// XYZ ⇄ linear Rec.709 RGB (IEC 61966-2-1 matrix, D65 white). RGB → XYZ is the standard's
// 4-decimal matrix (its Y row is rec709_luminance's weights); XYZ → RGB is its exact inverse in
// double, so round trips hold to rounding error. The matrix's white is (0.9505, 1, 1.0890), which
// the 5 nm tables. d65_white() matches to ~3e-4 (rounded chromaticities in the standard).
Rgb xyz_to_linear_rec709(const Xyz& c);
Xyz linear_rec709_to_xyz(const Rgb& c);
// Y of linear Rec.709 RGB: 0.2126 R + 0.7152 G + 0.0722 B (the Y row of the matrix above).
inline constexpr double kRec709LuminanceWeights[3] = {0.2126, 0.7152, 0.0722};
constexpr double rec709_luminance(double r, double g, double b) { return 0.2126 * r + 0.7152 * g + 0.0722 * b; }
double rec709_luminance(const Rgb& c);

// CIELAB relative to `white` (Y of white = 1, inputs on the same scale), with the CIE constants
// ε = 216/24389 and κ = 24389/27 (the linear segment below t = ε). lab_to_xyz is the inverse.
Lab xyz_to_lab(const Xyz& c, const Xyz& white);
Xyz lab_to_xyz(const Lab& c, const Xyz& white);

// CIEDE2000 colour difference (Sharma, Wu, Dalal 2005) with parametric factors kL, kC, kH
// (all > 0). Symmetric in a and b; 1.0 is about a just-noticeable difference.
double ciede2000(const Lab& a, const Lab& b, double kL = 1, double kC = 1, double kH = 1);

}  // namespace brdfkit
