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

#include <span>
#include <string>
#include <vector>

namespace brdfkit {

enum class Observer { Cie1931_2deg, Cie1964_10deg };

struct Xyz {
    double x = 0, y = 0, z = 0;
};
struct Rgb {  // linear, Rec.709 / sRGB primaries, D65 white
    double r = 0, g = 0, b = 0;
};
struct Lab {  // CIE 1976 L*a*b*
    double l = 0, a = 0, b = 0;
};

// Linear weights from a sampled spectrum to XYZ: X = Σ_k x[k]·v[k], likewise Y and Z.
// The spectrum is taken piecewise linear between the given wavelengths and constant beyond the
// first and last (an approximation, named here: bands outside the data are extrapolated flat).
// Integrated against observer × D65 at the embedded 5 nm resolution and normalised so a
// constant spectrum of 1 gives Y = 1.
struct SpectralWeights {
    std::vector<double> x, y, z;  // one weight per input wavelength
    Observer observer = Observer::Cie1931_2deg;
};

// Errors: InvalidArgument if the wavelengths are empty, not strictly increasing, or outside
// 300–830 nm.
[[nodiscard]] Result<SpectralWeights> spectral_to_xyz_weights(std::span<const double> wavelengths_nm,
                                                              Observer observer = Observer::Cie1931_2deg);
Xyz apply(const SpectralWeights& w, std::span<const double> values);

// The D65 white point of `observer`, normalised to Y = 1.
Xyz d65_white(Observer observer = Observer::Cie1931_2deg);

// XYZ ⇄ linear Rec.709 RGB (IEC 61966-2-1 matrix, D65 white).
Rgb xyz_to_linear_rec709(const Xyz& c);
Xyz linear_rec709_to_xyz(const Rgb& c);
// Y of linear Rec.709 RGB: 0.2126 R + 0.7152 G + 0.0722 B.
double rec709_luminance(const Rgb& c);

// CIELAB relative to `white` (Y of white = 1, inputs on the same scale).
Lab xyz_to_lab(const Xyz& c, const Xyz& white);
Xyz lab_to_xyz(const Lab& c, const Xyz& white);

// CIEDE2000 colour difference (Sharma, Wu, Dalal 2005) with parametric factors kL, kC, kH.
double ciede2000(const Lab& a, const Lab& b, double kL = 1, double kC = 1, double kH = 1);

}  // namespace brdfkit
