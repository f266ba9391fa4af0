#include <brdfkit/core/color.h>

#include <gtest/gtest.h>

#include "test_util.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace brdfkit {
namespace {

const std::string kColourDir = std::string(BRDFKIT_SHARED_DATA_DIR) + "/colour/";

// Numeric rows of a CSV with one header line; fails the test if the file is missing.
std::vector<std::vector<double>> read_csv(const std::string& name) {
    std::ifstream in(kColourDir + name);
    EXPECT_TRUE(in) << "cannot open " << kColourDir + name;
    std::vector<std::vector<double>> rows;
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
        if (line.empty()) continue;
        std::vector<double> row;
        std::stringstream ss(line);
        std::string field;
        while (std::getline(ss, field, ',')) row.push_back(std::strtod(field.c_str(), nullptr));
        rows.push_back(std::move(row));
    }
    return rows;
}

// Rows keyed by integer wavelength (nm).
std::map<int, std::vector<double>> read_by_nm(const std::string& name) {
    std::map<int, std::vector<double>> by_nm;
    for (auto& row : read_csv(name)) by_nm[int(std::lround(row[0]))] = row;
    return by_nm;
}

std::vector<double> cornell_wavelengths() {  // 31 bands, 400..700 nm step 10
    std::vector<double> nm;
    for (int k = 0; k <= 30; ++k) nm.push_back(400 + 10 * k);
    return nm;
}

double chroma_x(const Xyz& c) { return c.x / (c.x + c.y + c.z); }
double chroma_y(const Xyz& c) { return c.y / (c.x + c.y + c.z); }

// ---- CIEDE2000 ---------------------------------------------------------------------------------

// All 34 pairs of Sharma, Wu, Dalal (2005) Table 1, which exercise the hue wrap-around and
// achromatic branches; the paper lists ΔE00 to 4 decimals, so |err| < 5e-5.
TEST(Ciede2000, MatchesSharma2005Pairs) {
    const auto rows = read_csv("ciede2000_sharma2005_pairs.csv");
    ASSERT_EQ(rows.size(), 34u);
    double max_err = 0;
    for (const auto& r : rows) {
        ASSERT_EQ(r.size(), 8u);
        const double de = ciede2000({r[1], r[2], r[3]}, {r[4], r[5], r[6]});
        EXPECT_NEAR(de, r[7], 5e-5) << "pair " << r[0];
        max_err = std::max(max_err, std::abs(de - r[7]));
    }
    test::record_measurement("max_abs_error", max_err);
    std::cout << "CIEDE2000 max |error| over 34 Sharma pairs: " << max_err << "\n";
}

TEST(Ciede2000, IsSymmetricAndZeroForEqualColours) {
    std::vector<std::pair<Lab, Lab>> pairs;
    for (const auto& r : read_csv("ciede2000_sharma2005_pairs.csv"))
        pairs.push_back({{r[1], r[2], r[3]}, {r[4], r[5], r[6]}});
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> l(0, 100), ab(-120, 120);
    for (int k = 0; k < 1000; ++k)
        pairs.push_back({{l(rng), ab(rng), ab(rng)}, {l(rng), ab(rng), ab(rng)}});
    pairs.push_back({{50, 0, 0}, {60, 10, -10}});  // one achromatic colour
    double max_asym = 0;
    for (const auto& [p, q] : pairs) {
        max_asym = std::max(max_asym, std::abs(ciede2000(p, q) - ciede2000(q, p)));
        EXPECT_EQ(ciede2000(p, p), 0.0) << p.to_string();
    }
    EXPECT_LE(max_asym, 1e-12);
}

// Two greys differ in lightness only: ΔE00 = |ΔL| / (kL · S_L), with S_L from the mean L'.
TEST(Ciede2000, LightnessOnlyDifferenceFollowsSlAndKl) {
    const double lbar = 70, dl = 4;
    const double sl = 1 + 0.015 * 400 / std::sqrt(20 + 400.0);
    EXPECT_NEAR(ciede2000({lbar - dl / 2, 0, 0}, {lbar + dl / 2, 0, 0}), dl / sl, 1e-12);
    EXPECT_NEAR(ciede2000({lbar - dl / 2, 0, 0}, {lbar + dl / 2, 0, 0}, 2), dl / sl / 2, 1e-12);
}

// ---- CIELAB and RGB ----------------------------------------------------------------------------

TEST(Cielab, RoundTripsIncludingLinearSegment) {
    const Xyz white = d65_white();
    const Lab w = xyz_to_lab(white, white);
    EXPECT_NEAR(w.l, 100, 1e-12);
    EXPECT_NEAR(w.a, 0, 1e-12);
    EXPECT_NEAR(w.b, 0, 1e-12);
    // Y/Yn = ε is where the two branches meet: L* = κε = 8 from either side.
    EXPECT_NEAR(xyz_to_lab({0, 216.0 / 24389.0, 0}, {1, 1, 1}).l, 8, 1e-12);

    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0, 1.2);
    std::uniform_real_distribution<double> tiny(0, 0.02);  // below and around ε ≈ 0.00886
    double max_err = 0;
    for (int k = 0; k < 10000; ++k) {
        const bool dark = k % 2;
        const Xyz c = dark ? Xyz{tiny(rng), tiny(rng), tiny(rng)} : Xyz{u(rng), u(rng), u(rng)};
        const Xyz back = lab_to_xyz(xyz_to_lab(c, white), white);
        max_err = std::max({max_err, std::abs(back.x - c.x), std::abs(back.y - c.y),
                            std::abs(back.z - c.z)});
    }
    EXPECT_LE(max_err, 1e-12);
}

TEST(Rec709, RoundTripsWithXyz) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-0.5, 1.5);
    double max_err = 0;
    for (int k = 0; k < 10000; ++k) {
        const Rgb c{u(rng), u(rng), u(rng)};
        const Rgb back = xyz_to_linear_rec709(linear_rec709_to_xyz(c));
        max_err = std::max({max_err, std::abs(back.r - c.r), std::abs(back.g - c.g),
                            std::abs(back.b - c.b)});
        const Xyz x{u(rng), u(rng), u(rng)};
        const Xyz xback = linear_rec709_to_xyz(xyz_to_linear_rec709(x));
        max_err = std::max({max_err, std::abs(xback.x - x.x), std::abs(xback.y - x.y),
                            std::abs(xback.z - x.z)});
        // rec709_luminance is the matrix's Y row.
        EXPECT_NEAR(rec709_luminance(c), linear_rec709_to_xyz(c).y, 1e-15);
    }
    EXPECT_LE(max_err, 1e-12);
    // The standard's primaries: pure red has chromaticity (0.64, 0.33) to the matrix's 4 decimals.
    const Xyz red = linear_rec709_to_xyz({1, 0, 0});
    EXPECT_NEAR(chroma_x(red), 0.64, 1e-4);
    EXPECT_NEAR(chroma_y(red), 0.33, 1e-4);
}

// The spectral D65 white in Rec.709. Tolerance 1e-3: the matrix encodes the white as the rounded
// chromaticity (0.3127, 0.3290) at 4 decimals, while the 5 nm tables give (0.31272, 0.32903);
// that difference alone moves RGB by ~3e-4 (measured: max 2.95e-4, in B).
TEST(Rec709, SpectralD65WhiteIsRgbOne) {
    const Rgb c = xyz_to_linear_rec709(d65_white());
    std::cout << "D65 white (2 deg, 5 nm tables) in Rec.709: " << c.to_string() << "\n";
    test::record_measurement("r", c.r);
    test::record_measurement("g", c.g);
    test::record_measurement("b", c.b);
    EXPECT_NEAR(c.r, 1, 1e-3);
    EXPECT_NEAR(c.g, 1, 1e-3);
    EXPECT_NEAR(c.b, 1, 1e-3);
}

// ---- Spectra -----------------------------------------------------------------------------------

TEST(CieTables, MatchTheOneNanometreCsvAtFiveNanometres) {
    const auto cmf2 = read_by_nm("cie1931_2deg_xyz_cmf_1nm.csv");
    const auto cmf10 = read_by_nm("cie1964_10deg_xyz_cmf_1nm.csv");
    const auto d65 = read_by_nm("cie_d65_relative_spd_1nm.csv");
    for (const auto& [observer, csv] : {std::pair{Observer::Cie1931_2deg, &cmf2},
                                        std::pair{Observer::Cie1964_10deg, &cmf10}}) {
        const auto table = cie_table_5nm(observer);
        ASSERT_EQ(table.size(), 81u);
        EXPECT_EQ(table.front().wavelength_nm, 380);
        EXPECT_EQ(table.back().wavelength_nm, 780);
        for (const CieSample& s : table) {
            const int nm = int(s.wavelength_nm);
            ASSERT_EQ(nm % 5, 0);
            ASSERT_TRUE(csv->count(nm) && d65.count(nm)) << nm << " nm";
            // Same decimal strings → the same doubles, so compare exactly.
            EXPECT_EQ(s.xbar, csv->at(nm)[1]) << nm << " nm";
            EXPECT_EQ(s.ybar, csv->at(nm)[2]) << nm << " nm";
            EXPECT_EQ(s.zbar, csv->at(nm)[3]) << nm << " nm";
            EXPECT_EQ(s.d65, d65.at(nm)[1]) << nm << " nm";
        }
    }
}

TEST(SpectralWeights, ConstantOneGivesYOneAndD65White) {
    for (Observer obs : {Observer::Cie1931_2deg, Observer::Cie1964_10deg}) {
        const auto nm = cornell_wavelengths();
        const auto w = spectral_to_xyz_weights(nm, obs);
        ASSERT_TRUE(w) << w.error().to_string();
        ASSERT_EQ(w->x.size(), 31u);
        const std::vector<double> ones(31, 1.0);
        const Xyz c = apply(*w, ones), white = d65_white(obs);
        EXPECT_NEAR(c.y, 1, 1e-12);
        EXPECT_NEAR(c.x, white.x, 1e-12);
        EXPECT_NEAR(c.z, white.z, 1e-12);
    }
    // The CIE's D65 chromaticity (x, y) = (0.31271, 0.32902) comes from 1 nm sums over the full
    // range; 5 nm steps and the 380–780 nm cut move it by ~3e-5 (SOURCES.md), hence 5e-5.
    const Xyz white = d65_white();
    std::cout << "D65 white 2 deg: " << white.to_string() << " xy " << chroma_x(white) << " "
              << chroma_y(white) << "\n";
    EXPECT_NEAR(chroma_x(white), 0.31271, 5e-5);
    EXPECT_NEAR(chroma_y(white), 0.32902, 5e-5);
}

// Piecewise-linear reconstruction: a spectrum linear in λ over the data range is represented
// exactly by any grid spanning that range, so 31 bands and 7 bands must give the same XYZ.
TEST(SpectralWeights, LinearSpectrumIsGridIndependent) {
    auto line = [](double nm) { return 0.2 + 0.6 * (nm - 400) / 300; };
    auto xyz_on = [&](std::vector<double> nm) {
        std::vector<double> v;
        for (double l : nm) v.push_back(line(l));
        return apply(spectral_to_xyz_weights(nm).value(), v);
    };
    const Xyz fine = xyz_on(cornell_wavelengths());
    const Xyz coarse = xyz_on({400, 450, 500, 550, 600, 650, 700});
    const Xyz odd = xyz_on({400, 403.7, 521.2, 700});  // knots off the 5 nm grid
    for (const Xyz& c : {coarse, odd}) {
        EXPECT_NEAR(c.x, fine.x, 1e-12);
        EXPECT_NEAR(c.y, fine.y, 1e-12);
        EXPECT_NEAR(c.z, fine.z, 1e-12);
    }
    // Flat extrapolation: two bands {500, 600} nm mean 0.3 below 500 and 0.9 above 600, which
    // the 31-band grid represents exactly.
    std::vector<double> ramp;
    for (double l : cornell_wavelengths())
        ramp.push_back(std::clamp(0.3 + 0.6 * (l - 500) / 100, 0.3, 0.9));
    const Xyz two = apply(spectral_to_xyz_weights(std::vector<double>{500, 600}).value(),
                          std::vector<double>{0.3, 0.9});
    const Xyz many = apply(spectral_to_xyz_weights(cornell_wavelengths()).value(), ramp);
    EXPECT_NEAR(two.x, many.x, 1e-12);
    EXPECT_NEAR(two.y, many.y, 1e-12);
    EXPECT_NEAR(two.z, many.z, 1e-12);
}

// Against an independent sum on the 1 nm CSV tables (CIE's 1 nm summation), for a smooth
// reflectance on the Cornell grid. What separates the two is the 5 nm tables' resolution: z̄ is
// curved between 5 nm nodes. CIE's own 5 nm summation of this spectrum is off by 3.8e-4,
// ours by 4.7e-4; 1e-3 allows for that and still catches a wrong weight or normalisation.
TEST(SpectralWeights, AgreesWithOneNanometreSummation) {
    const auto cmf = read_by_nm("cie1931_2deg_xyz_cmf_1nm.csv");
    const auto d65 = read_by_nm("cie_d65_relative_spd_1nm.csv");
    const auto nm = cornell_wavelengths();
    std::vector<double> v;
    for (double l : nm) v.push_back(0.5 + 0.4 * std::sin(l / 40));
    auto reconstruct = [&](double l) {  // piecewise linear, flat beyond the ends
        if (l <= nm.front()) return v.front();
        if (l >= nm.back()) return v.back();
        const std::size_t k = std::size_t((l - 400) / 10);
        const double u = (l - nm[k]) / 10;
        return k + 1 < nm.size() ? v[k] + u * (v[k + 1] - v[k]) : v[k];
    };
    auto cie_summation = [&](int step_nm) {
        Xyz sum;
        double norm = 0;
        for (int l = 380; l <= 780; l += step_nm) {
            const double s = d65.at(l)[1], r = reconstruct(l);
            sum.x += r * s * cmf.at(l)[1];
            sum.y += r * s * cmf.at(l)[2];
            sum.z += r * s * cmf.at(l)[3];
            norm += s * cmf.at(l)[2];
        }
        return Xyz{sum.x / norm, sum.y / norm, sum.z / norm};
    };
    auto max_abs_difference = [](const Xyz& a, const Xyz& b) {
        return std::max({std::abs(a.x - b.x), std::abs(a.y - b.y), std::abs(a.z - b.z)});
    };
    const Xyz ref = cie_summation(1);
    const Xyz c = apply(spectral_to_xyz_weights(nm).value(), v);
    const double err = max_abs_difference(c, ref);
    const double cie_5nm_err = max_abs_difference(cie_summation(5), ref);
    std::cout << "5 nm weights vs 1 nm summation, max |dXYZ|: " << err << " (the CIE's 5 nm summation: "
              << cie_5nm_err << ")\n";
    test::record_measurement("max_abs_dxyz", err);
    test::record_measurement("cie_5nm_summation_max_abs_dxyz", cie_5nm_err);
    EXPECT_LE(err, 1e-3);
}

TEST(SpectralWeights, RejectsBadWavelengths) {
    const std::vector<std::pair<std::vector<double>, std::string>> bad = {
        {{}, "no wavelengths"},
        {{400, 500, 500}, "strictly increasing"},
        {{400, 390}, "strictly increasing"},
        {{299, 400}, "outside"},
        {{400, 831}, "outside"},
        {{400, std::nan("")}, "outside"},
    };
    for (const auto& [nm, what] : bad) {
        const auto w = spectral_to_xyz_weights(nm);
        ASSERT_FALSE(w) << what;
        EXPECT_EQ(w.error().code, ErrorCode::InvalidArgument);
        EXPECT_NE(w.error().message.find(what), std::string::npos) << w.error().message;
    }
    EXPECT_TRUE(spectral_to_xyz_weights(std::vector<double>{300, 830}));
    EXPECT_TRUE(spectral_to_xyz_weights(std::vector<double>{550}));  // one band: a constant
}

// A 0.2 nm wide triangle at 550 nm sits on the spectral locus: (x, y) of the CMF at 550 nm.
TEST(SpectralWeights, NarrowbandAt550IsOnSpectralLocus) {
    const auto cmf = read_by_nm("cie1931_2deg_xyz_cmf_1nm.csv");
    const auto& r = cmf.at(550);
    const Xyz locus{r[1], r[2], r[3]};
    const std::vector<double> nm = {549.9, 550, 550.1}, v = {0, 1, 0};
    const Xyz c = apply(spectral_to_xyz_weights(nm).value(), v);
    const double dist = std::hypot(chroma_x(c) - chroma_x(locus), chroma_y(c) - chroma_y(locus));
    std::cout << "narrowband 550 nm: xy " << chroma_x(c) << " " << chroma_y(c) << ", locus "
              << chroma_x(locus) << " " << chroma_y(locus) << ", distance " << dist << "\n";
    // What separates the two: the tables are linear on 545–550 and 550–555 with different
    // slopes, which adds (slope_right − slope_left) · w² / 6 to each tristimulus value of a
    // triangle of half-width w. That is ~9e-5 in (x, y) at w = 0.5 nm and ~2e-5 at w = 0.1 nm.
    EXPECT_LE(dist, 5e-5);
    // Its Y is the band's true area (0.1 nm) × ȳS(550) / ∫ȳS dλ, not the 5 nm table spacing's
    // (which would be 50× larger). ∫ȳS by the trapezoid on the table, good to well under 1%.
    double norm = 0;
    for (const CieSample& s : cie_table_5nm(Observer::Cie1931_2deg))
        norm += s.ybar * s.d65 * (s.wavelength_nm == 380 || s.wavelength_nm == 780 ? 2.5 : 5.0);
    const double s550 = read_by_nm("cie_d65_relative_spd_1nm.csv").at(550)[1];
    const double y_expected = 0.1 * r[2] * s550 / norm;
    EXPECT_NEAR(c.y / y_expected, 1, 1e-2) << c.y << " vs " << y_expected;
}

// The 10° observer sees D65 at a different but close chromaticity (SOURCES.md, 1 nm: (0.31382,
// 0.33100), versus (0.31273, 0.32902) for 2°).
TEST(SpectralWeights, TenDegreeObserverWhiteIsDifferentButClose) {
    const Xyz w2 = d65_white(Observer::Cie1931_2deg), w10 = d65_white(Observer::Cie1964_10deg);
    const double dist = std::hypot(chroma_x(w10) - chroma_x(w2), chroma_y(w10) - chroma_y(w2));
    std::cout << "D65 white 10 deg: " << w10.to_string() << " xy " << chroma_x(w10) << " "
              << chroma_y(w10) << ", distance from 2 deg " << dist << "\n";
    EXPECT_GT(dist, 1e-3);
    EXPECT_LT(dist, 5e-3);
    EXPECT_NEAR(chroma_x(w10), 0.31382, 1e-4);
    EXPECT_NEAR(chroma_y(w10), 0.33100, 1e-4);
}

}  // namespace
}  // namespace brdfkit
