// Tests of the measured-data readers on the real files in ../shared/data/brdf and on small
// generated fixtures (ASTM, and every bad-input case).
#include <brdfkit/core/angles.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/data_formats/sample_set.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>
#include <set>
#include <string>

namespace brdfkit {
namespace {

namespace fs = std::filesystem;

fs::path shared(const std::string& name) { return fs::path(BRDFKIT_SHARED_DATA_DIR) / "brdf" / name; }

using test::QuietLog;
using test::read_bytes;
using test::TempDir;

// Every row's σ/ϑ/φ must describe the same direction pair as its θ/φ angles.
void expect_coords_consistent(const SampleSet& set) {
    double worst = 0;
    for (const Sample& s : set.samples) {
        const SpecularCoordsd c{s.sigma_deg * kRadPerDeg, s.vartheta_deg * kRadPerDeg, s.phi_deg * kRadPerDeg};
        const auto d = from_specular(c, s.phi_i_deg * kRadPerDeg);
        const Vec3d wi = spherical_direction(s.theta_i_deg * kRadPerDeg, s.phi_i_deg * kRadPerDeg);
        const Vec3d wo = spherical_direction(s.theta_o_deg * kRadPerDeg, s.phi_o_deg * kRadPerDeg);
        worst = std::max({worst, length(d.wi - wi), length(d.wo - wo)});
        ASSERT_LT(length(d.wo - wo), 1e-9) << s.to_string();
        ASSERT_LT(length(d.wi - wi), 1e-9) << s.to_string();
    }
    std::printf("  [coords] worst direction mismatch over %zu rows: %.3g\n", set.samples.size(), worst);
}

double max_f(const SampleSet& set) {
    double m = -1;
    for (const Sample& s : set.samples)
        for (double v : s.f) m = std::max(m, v);
    return m;
}

// --- Cornell ------------------------------------------------------------------------------------

TEST(CornellBrdf, ReadsGarnetRed) {
    auto set = read_cornell_brdf(shared("cornell_garnet_red.brdf"));
    ASSERT_TRUE(set) << set.error().to_string();
    ASSERT_EQ(set->samples.size(), 1439u);
    ASSERT_EQ(set->bands.size(), 31u);
    EXPECT_EQ(set->bands.front().name, "400nm");
    EXPECT_EQ(set->bands.front().center_nm, 400);
    EXPECT_EQ(set->bands.back().name, "700nm");
    std::set<long> incidences;
    for (const Sample& s : set->samples) {
        incidences.insert(std::lround(s.theta_i_deg));
        EXPECT_EQ(s.phi_i_deg, 0);
        EXPECT_NEAR(s.sigma_deg, s.theta_i_deg, 1e-9);  // σ = θi by definition
        EXPECT_NEAR(s.theta_i_deg, double(std::lround(s.theta_i_deg)), 1e-4);
        for (double u : s.u) EXPECT_TRUE(std::isnan(u));  // the file has no uncertainties
    }
    EXPECT_EQ(incidences, (std::set<long>{10, 20, 30, 40, 50, 60, 70, 80}));
    const double peak = max_f(*set);
    std::printf("  [cornell] garnet_red: %zu samples, %zu bands, max f = %.6g 1/sr\n", set->samples.size(),
                set->bands.size(), peak);
    EXPECT_GT(peak, 30);
    EXPECT_LT(peak, 45);
    EXPECT_EQ(set->metadata["source_file"], "cornell_garnet_red.brdf");
    EXPECT_EQ(set->metadata["units"], "1/sr");
    EXPECT_NE(set->metadata["material"].get<std::string>().find("Garnet Red"), std::string::npos);
    EXPECT_TRUE(set->metadata.contains("units_note"));
    expect_coords_consistent(*set);
}

TEST(CornellBrdf, GarnetRedReducesToRed) {
    auto set = read_cornell_brdf(shared("cornell_garnet_red.brdf"));
    ASSERT_TRUE(set);
    auto rgb = reduce_bands(*set, BandReduction::Rgb);
    ASSERT_TRUE(rgb) << rgb.error().to_string();
    ASSERT_EQ(rgb->bands.size(), 3u);
    // A diffuse geometry: far (> 40°) from the mirror direction.
    int diffuse = 0, red = 0;
    const Sample* shown = nullptr;
    for (const Sample& s : rgb->samples) {
        if (s.vartheta_deg < 40) continue;
        ++diffuse;
        if (s.f[0] > s.f[1] && s.f[0] > s.f[2]) ++red;
        if (!shown && s.theta_i_deg < 15) shown = &s;
    }
    ASSERT_NE(shown, nullptr);
    std::printf("  [cornell] garnet_red rgb at theta_i %.1f theta_o %.1f (vartheta %.1f): (%.4g, %.4g, %.4g); "
                "red at %d of %d diffuse rows\n",
                shown->theta_i_deg, shown->theta_o_deg, shown->vartheta_deg, shown->f[0], shown->f[1], shown->f[2],
                red, diffuse);
    EXPECT_GT(shown->f[0], shown->f[1]);
    EXPECT_GT(shown->f[0], shown->f[2]);
    EXPECT_GT(diffuse, 100);
    EXPECT_GE(red, diffuse * 95 / 100);
}

TEST(CornellBrdf, ReadsMystique) {
    auto set = read_cornell_brdf(shared("cornell_mystique.brdf"));
    ASSERT_TRUE(set) << set.error().to_string();
    EXPECT_EQ(set->samples.size(), 1439u);
    EXPECT_EQ(set->bands.size(), 31u);
    const double peak = max_f(*set);
    std::printf("  [cornell] mystique max f = %.6g 1/sr\n", peak);
    EXPECT_GT(peak, 600);
    EXPECT_LT(peak, 700);
    EXPECT_NE(set->metadata["material"].get<std::string>().find("Ford Mystic"), std::string::npos);
}

TEST(CornellBrdf, ImportWriteReadIsExact) {
    TempDir dir;
    auto set = read_cornell_brdf(shared("cornell_garnet_red.brdf"));
    ASSERT_TRUE(set);
    const fs::path out = dir / "garnet.samples.csv";
    ASSERT_TRUE(write_sample_set(*set, out));
    auto back = read_measured(out);
    ASSERT_TRUE(back) << back.error().to_string();
    ASSERT_EQ(back->samples.size(), set->samples.size());
    EXPECT_EQ(back->bands, set->bands);
    // Every metadata entry of the import survives; the writer adds the band list.
    for (auto it = set->metadata.begin(); it != set->metadata.end(); ++it)
        EXPECT_EQ(back->metadata[it.key()], it.value()) << it.key();
    EXPECT_EQ(back->metadata["bands"].size(), 31u);
    for (size_t i = 0; i < set->samples.size(); ++i) {
        const Sample &a = set->samples[i], &b = back->samples[i];
        ASSERT_EQ(a.f, b.f);
        ASSERT_EQ(a.theta_o_deg, b.theta_o_deg);
        ASSERT_EQ(a.phi_deg, b.phi_deg);
        ASSERT_EQ(a.vartheta_deg, b.vartheta_deg);
    }
    std::printf("  [cornell] garnet_red as .samples.csv: %ju bytes\n", std::uintmax_t(fs::file_size(out)));
}

const char* kCornellHeader =
    "# Test lab\n# Test paint\n\n# num wls\n3\n\n# wls\n400 550\n700\n\n# theta i, phi i, theta s, phi_s, values\n";

struct Bad {
    const char* what;
    std::string text;
    const char* message_part;
};

void expect_all_rejected(const std::vector<Bad>& cases, const std::string& file_name,
                         Result<SampleSet> (*reader)(const fs::path&)) {
    for (const Bad& c : cases) {
        TempDir dir;
        const fs::path p = dir.write(file_name, c.text);
        auto r = reader(p);
        ASSERT_FALSE(r) << c.what;
        EXPECT_NE(r.error().message.find(p.string()), std::string::npos) << c.what << ": " << r.error().message;
        EXPECT_NE(r.error().message.find(c.message_part), std::string::npos) << c.what << ": " << r.error().message;
    }
}

TEST(CornellBrdf, ReadsFixtureAndRejectsBadInput) {
    TempDir dir;
    const std::string good = std::string(kCornellHeader) + "0.5 0 0.3 3.14159 0.1 0.2 0.3\n0.2 0 0.2 0 1 2 3\n";
    auto set = read_cornell_brdf(dir.write("t.brdf", good));
    ASSERT_TRUE(set) << set.error().to_string();
    ASSERT_EQ(set->samples.size(), 2u);
    EXPECT_EQ(set->bands[1].name, "550nm");
    EXPECT_NEAR(set->samples[0].theta_i_deg, 0.5 / kRadPerDeg, 1e-12);
    EXPECT_EQ(set->samples[1].f, (std::vector<double>{1, 2, 3}));
    EXPECT_EQ(set->metadata["material"], "Test paint");

    const std::string h = kCornellHeader;
    expect_all_rejected(
        {
            {"empty", "", "empty"},
            {"only comments", "# a\n# b\n", "no band count"},
            {"count not a number", "# num wls\nthree\n", "line 2"},
            {"absurd count", "# num wls\n100000000\n", "line 2"},
            {"too few wavelengths", "# num wls\n3\n400 500\n", "ends after 2 of 3"},
            {"decreasing wavelengths", "# num wls\n3\n400 390 700\n", "must increase"},
            {"no samples", h, "no samples"},
            {"truncated last row", h + "0.5 0 0.3 3.14159 0.1 0.2 0.3\n0.5 0 0.3 3.1", "line 13: the row has 4 values, expected 7"},
            {"too few columns", h + "0.5 0 0.3 3.14159 0.1 0.2\n", "line 12: the row has 6 values"},
            {"nan value", h + "0.5 0 0.3 3.14159 0.1 nan 0.3\n", "line 12: value 2 (550nm)"},
            {"nan angle", h + "nan 0 0.3 3.14159 0.1 0.2 0.3\n", "line 12: theta_i"},
            {"inf value", h + "0.5 0 0.3 3.14159 0.1 inf 0.3\n", "line 12"},
            {"theta beyond horizon", h + "0.5 0 1.7 0 0.1 0.2 0.3\n", "line 12: theta_s"},
        },
        "bad.brdf", &read_cornell_brdf);
    EXPECT_EQ(read_cornell_brdf(dir / "missing.brdf").error().code, ErrorCode::NotFound);
}

// --- ALTA ---------------------------------------------------------------------------------------

// Regression (bad-input catalogue, docs/fuzzing.md): a binary or UTF-16 file used to put its raw
// bytes — NULs, control characters — into the message. They are escaped now, and the in-memory
// entry points answer exactly as the path functions do.
TEST(MeasuredImport, MessagesEscapeBinaryBytesAndParseMatchesRead) {
    TempDir dir;
    std::string utf16 = "\xff\xfe";
    for (char c : std::string("# num wls\n3\n")) utf16 += std::string{c, '\0'};
    const auto file = dir.write("utf16.brdf", utf16);
    auto r = read_cornell_brdf(file);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().message.find('\0'), std::string::npos) << "raw NUL in the message";
    EXPECT_NE(r.error().message.find("\\xff\\xfe"), std::string::npos) << r.error().message;
    auto p = parse_cornell_brdf(utf16, file.string());
    ASSERT_FALSE(p);
    EXPECT_EQ(p.error().message, r.error().message);
    auto alta = parse_alta("#DIM 1 1\n#VS 0\n#PARAM_IN COS_TH\n#PARAM_OUT INV_STERADIAN\n1.0 2.0\n", "mem.alta");
    ASSERT_TRUE(alta) << alta.error().to_string();
    EXPECT_EQ(alta->metadata["source_file"], "mem.alta");
    auto astm = parse_astm("VARS theta_i,phi_i,theta_s,phi_s,BRDF\n0.5,0,0.5,3.14159,1\n", "mem.astm",
                           AstmOptions{AngleUnit::Radians});
    ASSERT_TRUE(astm) << astm.error().to_string();
    EXPECT_NEAR(astm->samples[0].theta_i_deg, 0.5 * 180 / 3.141592653589793, 1e-9);
    auto empty = parse_astm("", "empty.astm");
    ASSERT_FALSE(empty);
    EXPECT_NE(empty.error().message.find("empty.astm: the file is empty"), std::string::npos) << empty.error().message;
}

TEST(AltaData, ReadsRetroReflectiveTape) {
    auto set = read_alta(shared("alta_retro-3M-jaune.dat"));
    ASSERT_TRUE(set) << set.error().to_string();
    const int64_t rows = set->metadata["import"]["rows_read"];
    const int64_t dropped = set->metadata["import"]["rows_dropped_grazing"];
    std::printf("  [alta] retro-3M-jaune: %lld rows, %lld dropped at theta_o = 90 deg, %zu samples\n",
                (long long)rows, (long long)dropped, set->samples.size());
    EXPECT_EQ(rows, 7397);
    // 86 rows sit exactly on the horizon (θv = 90°), where f·cos θo carries no f.
    EXPECT_EQ(dropped, 86);
    EXPECT_EQ(int64_t(set->samples.size()) + dropped, rows);
    ASSERT_EQ(set->bands.size(), 1u);
    EXPECT_EQ(set->metadata["material"], "3M Yellow");
    std::set<long> incidences;
    for (const Sample& s : set->samples) incidences.insert(std::lround(s.theta_i_deg));
    EXPECT_EQ(incidences, (std::set<long>{15, 30, 60}));
    expect_coords_consistent(*set);
    // Retro-reflection: at 30° incidence the value near ωo = ωi (ϑ = 2θi from the mirror, φ = 0)
    // is as strong as at the mirror and far above the diffuse level.
    double retro = 0, diffuse = 1e9;
    for (const Sample& s : set->samples) {
        if (std::lround(s.theta_i_deg) != 30) continue;
        const Vec3d wi = spherical_direction(s.theta_i_deg * kRadPerDeg, s.phi_i_deg * kRadPerDeg);
        const Vec3d wo = spherical_direction(s.theta_o_deg * kRadPerDeg, s.phi_o_deg * kRadPerDeg);
        if (angle_between(wi, wo) < 2 * kRadPerDeg) retro = std::max(retro, s.f[0]);
        if (s.vartheta_deg > 40 && angle_between(wi, wo) > 40 * kRadPerDeg) diffuse = std::min(diffuse, s.f[0]);
    }
    std::printf("  [alta] retro peak at 30 deg incidence %.4g 1/sr, lowest off-peak %.4g 1/sr\n", retro, diffuse);
    EXPECT_GT(retro, 10);
    EXPECT_GT(retro, 20 * diffuse);
}

TEST(AltaData, ReadsPinkFeltSlice) {
    auto set = read_alta(shared("alta_pink-felt-1d.alta"));
    ASSERT_TRUE(set) << set.error().to_string();
    ASSERT_EQ(set->samples.size(), 90u);
    ASSERT_EQ(set->bands.size(), 3u);
    EXPECT_EQ(set->bands[0].name, "r");
    const Sample& first = set->samples.front();
    EXPECT_NEAR(first.f[0], 0.109704419970512, 1e-15);
    EXPECT_NEAR(std::cos(first.theta_i_deg * kRadPerDeg), 0.999984567305837, 1e-12);
    for (const Sample& s : set->samples) {
        // θd = 0: light and view both along the half vector.
        EXPECT_EQ(s.theta_i_deg, s.theta_o_deg);
        EXPECT_NEAR(s.vartheta_deg, 2 * s.theta_i_deg, 1e-9);
        EXPECT_GT(s.f[0], s.f[2]);  // pink: red above blue
    }
    std::printf("  [alta] pink-felt: %zu rows, f at theta_h %.2f deg = (%.4g, %.4g, %.4g)\n", set->samples.size(),
                first.theta_i_deg, first.f[0], first.f[1], first.f[2]);
    expect_coords_consistent(*set);
}

TEST(AltaData, FixturesWithConfidenceIntervalsAndBadInput) {
    TempDir dir;
    // #VS 2 with INV_STERADIAN_COSINE_FACTOR: u is half the interval, divided by cos θo like f.
    const std::string vs2 =
        "#DIM 3 1\n#VS 2\n#PARAM_IN ISOTROPIC_TL_TV_PROJ_DPHI\n#PARAM_OUT INV_STERADIAN_COSINE_FACTOR\n"
        "0.5 0 1.0471975511965976 0.25 0.2 0.3\n";
    auto set = read_alta(dir.write("vs2.alta", vs2));
    ASSERT_TRUE(set) << set.error().to_string();
    ASSERT_EQ(set->samples.size(), 1u);
    EXPECT_NEAR(set->samples[0].theta_o_deg, 60, 1e-12);
    EXPECT_NEAR(set->samples[0].phi_o_deg, 90, 1e-12);
    EXPECT_NEAR(set->samples[0].f[0], 0.5, 1e-12);   // 0.25 / cos 60°
    EXPECT_NEAR(set->samples[0].u[0], 0.1, 1e-12);   // (0.3 − 0.2)/2 / cos 60°
    const std::string vs1 = "#DIM 1 3\n#VS 1\n#PARAM_IN COS_TH\n#PARAM_OUT RGB_COLOR\n1 0.1 0.2 0.3 0.01 0.02 0.03\n";
    set = read_alta(dir.write("vs1.alta", vs1));
    ASSERT_TRUE(set) << set.error().to_string();
    EXPECT_EQ(set->samples[0].u, (std::vector<double>{0.01, 0.02, 0.03}));
    EXPECT_EQ(set->samples[0].theta_i_deg, 0);

    const std::string head = "#DIM 1 3\n#PARAM_IN COS_TH\n#PARAM_OUT RGB_COLOR\n";
    expect_all_rejected(
        {
            {"empty", "", "empty"},
            {"no dim", "#PARAM_IN COS_TH\n#PARAM_OUT RGB_COLOR\n0.5 1 2 3\n", "line 3: data before a '#DIM"},
            {"bad dim", "#DIM one 3\n", "line 1: #DIM"},
            {"unsupported param", "#DIM 2 3\n#PARAM_IN RUSIN_TH_TD\n#PARAM_OUT RGB_COLOR\n0.1 0.2 1 2 3\n",
             "RUSIN_TH_TD"},
            {"unsupported output", "#DIM 1 1\n#PARAM_IN COS_TH\n#PARAM_OUT ENERGY\n0.5 1\n", "ENERGY"},
            {"dim mismatch", "#DIM 1 1\n#PARAM_IN COS_TH\n#PARAM_OUT RGB_COLOR\n0.5 1\n", "does not fit"},
            {"binary", "#DIM 1 3\n#FORMAT binary\n", "binary"},
            {"header only", head, "no data rows"},
            {"too few columns", head + "0.5 1 2 3\n0.4 1 2\n", "line 5: the row has 3 values, expected 4"},
            {"truncated", head + "0.5 1 2 3\n0.4 1 2 3\n0.3 1", "line 6: the row has 2 values"},
            {"nan", head + "0.5 1 nan 3\n", "line 4: value 3"},
            {"cos out of range", head + "1.5 1 2 3\n", "line 4: COS_TH"},
            {"bad vs", "#DIM 1 3\n#VS 3\n", "#VS must be"},
        },
        "bad.alta", &read_alta);
}

// --- ASTM ---------------------------------------------------------------------------------------

const char* kAstmRgb =
    "SOURCE Test goniometer\n"
    "SAMPLE Blue paint\n"
    "DATE 2026-01-02\n"
    "NUM_POINTS 3\n"
    "VARS theta_i,phi_i,theta_s,phi_s,R,G,B\n"
    "45,0,45,180,0.5,0.6,0.9\n"
    "45, 0, 0, 0, 0.05, 0.06, 0.2\n"
    "30,0,-20,0,0.04,0.05,0.15\n";

AstmOptions radians() {
    AstmOptions o;
    o.angle_unit = AngleUnit::Radians;
    return o;
}

TEST(AstmData, ReadsRgbFixtureInDegrees) {
    TempDir dir;
    auto set = read_astm(dir.write("paint.astm", kAstmRgb));
    ASSERT_TRUE(set) << set.error().to_string();
    ASSERT_EQ(set->samples.size(), 3u);
    ASSERT_EQ(set->bands.size(), 3u);
    EXPECT_EQ(set->bands[2].name, "b");
    EXPECT_EQ(set->metadata["material"], "Blue paint");
    EXPECT_EQ(set->metadata["astm_header"]["SOURCE"], "Test goniometer");
    const Sample& mirror = set->samples[0];
    EXPECT_NEAR(mirror.sigma_deg, 45, 1e-12);
    EXPECT_NEAR(mirror.vartheta_deg, 0, 1e-9);
    EXPECT_EQ(mirror.f, (std::vector<double>{0.5, 0.6, 0.9}));
    EXPECT_NEAR(set->samples[1].vartheta_deg, 45, 1e-12);
    // θs = −20° is the far side: (20°, φ 180°).
    EXPECT_EQ(set->samples[2].theta_o_deg, 20);
    EXPECT_EQ(set->samples[2].phi_o_deg, 180);
    EXPECT_NEAR(set->samples[2].vartheta_deg, 10, 1e-9);
    expect_coords_consistent(*set);
    // Through read_measured and the sample-set format, unchanged.
    auto via = read_measured(dir / "paint.astm");
    ASSERT_TRUE(via);
    EXPECT_EQ(via->samples.size(), 3u);
}

TEST(AstmData, ReadsSpectralFixtureInRadians) {
    TempDir dir;
    const std::string text =
        "SAMPLE grey\nVARS theta_i,phi_i,theta_s,phi_s,450nm,550nm,650 nm\n"
        "0.5235987755982988,0,0.5235987755982988,3.141592653589793,0.2,0.2,0.2\n";
    auto set = read_astm(dir.write("s.astm", text), radians());
    ASSERT_TRUE(set) << set.error().to_string();
    ASSERT_EQ(set->bands.size(), 3u);
    EXPECT_EQ(set->bands[2].name, "650nm");
    EXPECT_NEAR(set->samples[0].theta_i_deg, 30, 1e-12);
    EXPECT_NEAR(set->samples[0].vartheta_deg, 0, 1e-9);
    // Read as degrees the same file is a very different (but valid) geometry: the unit matters.
    auto deg = read_astm(dir / "s.astm");
    ASSERT_TRUE(deg);
    EXPECT_NEAR(deg->samples[0].theta_i_deg, 0.5235987755982988, 1e-15);
}

Result<SampleSet> read_astm_default(const fs::path& p) { return read_astm(p); }

TEST(AstmData, RejectsBadInput) {
    const std::string head = "SAMPLE x\nVARS theta_i,phi_i,theta_s,phi_s,R,G,B\n";
    expect_all_rejected(
        {
            {"empty", "", "empty"},
            {"no vars", "SAMPLE x\nDATE today\n", "no 'VARS"},
            {"data before vars", "SAMPLE x\n45,0,45,180,1,2,3\n", "line 2: data before"},
            {"wrong angle names", "VARS theta_in,phi_i,theta_s,phi_s,R\n", "line 1: VARS column 1"},
            {"no channels", "VARS theta_i,phi_i,theta_s,phi_s\n", "line 1: VARS needs"},
            {"unknown channel", "VARS theta_i,phi_i,theta_s,phi_s,Q\n", "'Q'"},
            {"header only", head, "no data rows"},
            {"too few columns", head + "45,0,45,180,1,2\n", "line 3: the row has 6"},
            {"nan", head + "45,0,45,180,1,nan,3\n", "line 3: value 6"},
            {"empty field", head + "45,0,45,180,1,,3\n", "line 3: value 6"},
            {"transmission", head + "45,0,120,180,1,2,3\n", "line 3"},
            {"truncated (NUM_POINTS)", "NUM_POINTS 3\n" + head + "45,0,45,180,1,2,3\n45,0,40,180,1,2,3\n",
             "line 1: NUM_POINTS says 3 but the file has 2 rows"},
            {"bad NUM_POINTS", "NUM_POINTS lots\n" + head, "line 1: NUM_POINTS"},
        },
        "bad.astm", &read_astm_default);
}

// --- robustness -------------------------------------------------------------------------------

// Every reader, fed cut and corrupted copies of real files and pure noise, answers with a value or
// an error and never crashes (run under ASan/UBSan in the sanitizer build). Fixed seed.
TEST(MeasuredImport, CorruptedInputsNeverCrash) {
    QuietLog quiet;
    TempDir dir;
    std::mt19937 rng(20260102);
    SampleSet felt = *read_alta(shared("alta_pink-felt-1d.alta"));
    ASSERT_TRUE(write_sample_set(felt, dir / "felt.samples.csv"));
    const std::vector<std::pair<std::string, std::string>> sources = {
        {"x.brdf", read_bytes(shared("cornell_garnet_red.brdf")).substr(0, 20000)},
        {"x.alta", read_bytes(shared("alta_pink-felt-1d.alta"))},
        {"x.astm", kAstmRgb},
        {"x.samples.csv", read_bytes(dir / "felt.samples.csv")},
    };
    int ok = 0, errors = 0;
    for (const auto& [name, text] : sources) {
        for (int trial = 0; trial < 150; ++trial) {
            std::string t = text;
            const int kind = trial % 3;
            if (kind == 0) {  // truncate anywhere
                t.resize(std::uniform_int_distribution<size_t>(0, t.size())(rng));
            } else if (kind == 1) {  // flip a few bytes
                for (int k = 0; k < 4; ++k)
                    t[std::uniform_int_distribution<size_t>(0, t.size() - 1)(rng)] =
                        char(std::uniform_int_distribution<int>(0, 255)(rng));
            } else {  // noise after the first line
                const size_t keep = t.find('\n') + 1;
                t.resize(keep);
                for (int k = 0; k < 300; ++k) t += char(std::uniform_int_distribution<int>(0, 255)(rng));
            }
            const fs::path p = dir.write(name, t);
            auto r = read_measured(p);
            if (r) {
                ++ok;
                for (const Sample& s : r->samples)
                    for (double f : s.f) ASSERT_TRUE(std::isfinite(f));
            } else {
                ++errors;
                EXPECT_NE(r.error().message.find(p.string()), std::string::npos) << r.error().message;
            }
        }
    }
    std::printf("  [robustness] %d corrupted inputs read, %d rejected with a message, none crashed\n", ok, errors);
    EXPECT_GT(errors, 0);
}

// --- dispatch -----------------------------------------------------------------------------------

TEST(ReadMeasured, DispatchesByNameAndContent) {
    TempDir dir;
    auto cornell = read_measured(shared("cornell_garnet_red.brdf"));
    ASSERT_TRUE(cornell);
    EXPECT_EQ(cornell->bands.size(), 31u);
    auto alta = read_measured(shared("alta_pink-felt-1d.alta"));
    ASSERT_TRUE(alta);
    EXPECT_EQ(alta->samples.size(), 90u);
    // Unknown extensions are sniffed.
    dir.write("felt.txt", read_bytes(shared("alta_pink-felt-1d.alta")));
    auto sniffed = read_measured(dir / "felt.txt");
    ASSERT_TRUE(sniffed) << sniffed.error().to_string();
    EXPECT_EQ(sniffed->samples.size(), 90u);
    dir.write("paint.txt", kAstmRgb);
    ASSERT_TRUE(read_measured(dir / "paint.txt"));
    ASSERT_TRUE(write_sample_set(*alta, dir / "felt.csv"));
    auto csv = read_measured(dir / "felt.csv");
    ASSERT_TRUE(csv) << csv.error().to_string();
    EXPECT_EQ(csv->samples.size(), 90u);
    dir.write("junk.bin", "\x01\x02 random bytes\n");
    auto junk = read_measured(dir / "junk.bin");
    ASSERT_FALSE(junk);
    EXPECT_EQ(junk.error().code, ErrorCode::Unsupported);
}

}  // namespace
}  // namespace brdfkit
