// Tests of the *.samples.csv format, its torn-row handling, the journal and band reduction.
#include <brdfkit/core/angles.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/sample_set.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <numbers>
#include <string>

namespace brdfkit {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using test::QuietLog;
using test::read_bytes;
using test::TempDir;
using test::write_bytes;

// Bitwise equality, so NaN == NaN and -0 != +0.
bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

Sample make(int64_t index, double ti, double pi, double to, double po, size_t bands) {
    Sample s;
    s.index = index;
    s.theta_i_deg = ti;
    s.phi_i_deg = pi;
    s.theta_o_deg = to;
    s.phi_o_deg = po;
    fill_specular_coords(s);
    for (size_t b = 0; b < bands; ++b) {
        s.f.push_back(0.1 * double(index + 1) / double(b + 3));
        s.u.push_back(0.001 * double(b + 1));
    }
    s.exposure_us = 1000.0 + double(index);
    s.t_s = 0.25 * double(index);
    return s;
}

SampleSet small_set(int rows = 6) {
    SampleSet set;
    set.metadata = {{"material", "test paint"}, {"session", {{"id", 7}}}};
    set.bands = {{"r", 0}, {"g", 0}, {"b", 0}, spectral_band(550), spectral_band(412.5)};
    for (int i = 0; i < rows; ++i) set.samples.push_back(make(i, 5.0 * i, 0, 40.0 - i, 180.0 - 7 * i, 5));
    return set;
}

void expect_same_sample(const Sample& a, const Sample& b) {
    EXPECT_EQ(a.index, b.index);
    for (auto [x, y] : {std::pair{a.theta_i_deg, b.theta_i_deg}, {a.phi_i_deg, b.phi_i_deg},
                        {a.theta_o_deg, b.theta_o_deg}, {a.phi_o_deg, b.phi_o_deg},
                        {a.sigma_deg, b.sigma_deg}, {a.vartheta_deg, b.vartheta_deg},
                        {a.phi_deg, b.phi_deg}, {a.exposure_us, b.exposure_us}, {a.t_s, b.t_s}})
        EXPECT_TRUE(same(x, y)) << x << " vs " << y << " in " << a.to_string();
    ASSERT_EQ(a.f.size(), b.f.size());
    ASSERT_EQ(a.u.size(), b.u.size());
    for (size_t i = 0; i < a.f.size(); ++i) {
        EXPECT_TRUE(same(a.f[i], b.f[i])) << a.f[i] << " vs " << b.f[i];
        EXPECT_TRUE(same(a.u[i], b.u[i])) << a.u[i] << " vs " << b.u[i];
    }
    EXPECT_EQ(a.saturated, b.saturated);
}

TEST(SampleSet, WriteReadRoundTripIsExact) {
    TempDir dir;
    SampleSet set = small_set();
    // Doubles that a %.6g writer would lose, and the special values the format allows.
    Sample& s = set.samples[2];
    s.f = {1.0 / 3.0, 0.1, 4.9406564584124654e-324, 1.7976931348623157e308, -2.5e-17};
    s.u = {kNaN, 0.0, 1e-300, std::nextafter(1.0, 2.0), 3.0};
    s.phi_o_deg = -0.0;
    s.exposure_us = kNaN;
    s.t_s = kNaN;
    s.saturated = true;
    s.index = std::numeric_limits<int64_t>::max();
    set.metadata["note"] = "line1\nline2 \"quoted\", unicode \u00e9";
    const fs::path file = dir / "a.samples.csv";
    ASSERT_TRUE(write_sample_set(set, file));

    SampleReadReport report;
    auto back = read_sample_set(file, &report);
    ASSERT_TRUE(back) << back.error().to_string();
    EXPECT_FALSE(report.dropped_torn_row);
    EXPECT_EQ(report.rows, int64_t(set.samples.size()));
    EXPECT_EQ(back->bands, set.bands);
    EXPECT_EQ(back->metadata["material"], "test paint");
    EXPECT_EQ(back->metadata["session"]["id"], 7);
    EXPECT_EQ(back->metadata["note"], set.metadata["note"]);
    EXPECT_EQ(back->metadata["units"], "1/sr");
    ASSERT_EQ(back->samples.size(), set.samples.size());
    for (size_t i = 0; i < set.samples.size(); ++i) expect_same_sample(back->samples[i], set.samples[i]);

    // The first line is one line, and the header row is exactly the specified columns.
    const std::string text = read_bytes(file);
    const size_t eol1 = text.find('\n');
    EXPECT_EQ(text.rfind("# brdfkit-samples v1 {", 0), 0u);
    const size_t eol2 = text.find('\n', eol1 + 1);
    EXPECT_EQ(text.substr(eol1 + 1, eol2 - eol1 - 1),
              "index,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi,f_r,u_r,f_g,u_g,f_b,u_b,"
              "f_550nm,u_550nm,f_412.5nm,u_412.5nm,exposure_us,saturated,t_s");
    // Unknown uncertainty is an empty field.
    EXPECT_NE(text.find(",0.3333333333333333,,"), std::string::npos);
    // Writing what was read gives the same bytes.
    ASSERT_TRUE(write_sample_set(*back, dir / "b.samples.csv"));
    EXPECT_EQ(read_bytes(dir / "b.samples.csv"), text);
}

TEST(SampleSet, TornLastRowAtEveryByteOffset) {
    TempDir dir;
    QuietLog quiet;  // every cut provokes a torn-row warning
    const SampleSet set = small_set(5);
    const fs::path full = dir / "full.samples.csv";
    ASSERT_TRUE(write_sample_set(set, full));
    const std::string text = read_bytes(full);
    ASSERT_EQ(text.back(), '\n');
    const size_t last_start = text.rfind('\n', text.size() - 2) + 1;
    int torn_seen = 0;
    for (size_t cut = last_start; cut <= text.size(); ++cut) {
        const fs::path file = dir / "cut.samples.csv";
        write_bytes(file, text.substr(0, cut));
        SampleReadReport report;
        auto back = read_sample_set(file, &report);
        ASSERT_TRUE(back) << "cut at " << cut << ": " << back.error().to_string();
        const bool at_row_end = cut == last_start || cut == text.size();
        const size_t want = cut == text.size() ? 5 : 4;
        ASSERT_EQ(back->samples.size(), want) << "cut at " << cut;
        EXPECT_EQ(report.rows, int64_t(want));
        EXPECT_EQ(report.dropped_torn_row, !at_row_end) << "cut at " << cut;
        if (!at_row_end) {
            EXPECT_FALSE(report.torn_row_reason.empty());
            EXPECT_EQ(report.valid_bytes, last_start);
            ++torn_seen;
        }
        for (size_t i = 0; i < want; ++i) expect_same_sample(back->samples[i], set.samples[i]);
    }
    EXPECT_EQ(torn_seen, int(text.size() - last_start - 1));
}

TEST(SampleSet, LastRowWithNewlineButWrongFieldsIsTorn) {
    TempDir dir;
    const fs::path file = dir / "x.samples.csv";
    ASSERT_TRUE(write_sample_set(small_set(3), file));
    write_bytes(file, read_bytes(file) + "3,1,2\n");
    SampleReadReport report;
    auto back = read_sample_set(file, &report);
    ASSERT_TRUE(back);
    EXPECT_EQ(back->samples.size(), 3u);
    EXPECT_TRUE(report.dropped_torn_row);
    EXPECT_NE(report.torn_row_reason.find("line 6"), std::string::npos) << report.torn_row_reason;
}

// Replaces the first occurrence of `from` in line `line_no` (1-based) of the file.
void edit_line(const fs::path& file, int line_no, const std::string& from, const std::string& to) {
    std::string text = read_bytes(file);
    size_t pos = 0;
    for (int i = 1; i < line_no; ++i) pos = text.find('\n', pos) + 1;
    const size_t at = text.find(from, pos);
    ASSERT_NE(at, std::string::npos);
    ASSERT_LT(at, text.find('\n', pos));
    text.replace(at, from.size(), to);
    write_bytes(file, text);
}

struct BadCase {
    const char* what;
    int line;
    const char* from;
    const char* to;
    ErrorCode code;
    const char* message_part;
};

TEST(SampleSet, RejectsMalformedFilesWithFileLineAndColumn) {
    const BadCase cases[] = {
        {"wrong magic", 1, "# brdfkit-samples", "# brdfkit-sample", ErrorCode::Malformed, "line 1"},
        {"other version", 1, "v1 ", "v2 ", ErrorCode::Unsupported, "v2"},
        {"bad json", 1, "{", "{,", ErrorCode::Malformed, "JSON"},
        {"other units", 1, "\"1/sr\"", "\"W/sr\"", ErrorCode::Unsupported, "units"},
        {"renamed column", 2, "vartheta", "theta", ErrorCode::Malformed, "vartheta"},
        {"u column missing", 2, ",u_g", "", ErrorCode::Malformed, "line 2"},
        {"unknown band", 2, "f_r,u_r", "f_q,u_q", ErrorCode::Malformed, "'q'"},
        {"nan angle in a middle row", 4, ",0,", ",nan,", ErrorCode::Malformed, "line 4 column 'phi_i'"},
        {"nan f in a middle row", 4, ",0.05,", ",nan,", ErrorCode::Malformed, "column 'f_g'"},
        {"theta above 90", 5, "10,0,38", "10,0,95", ErrorCode::Malformed, "theta_o"},
        {"garbage index", 3, "0,0,0", "zero,0,0", ErrorCode::Malformed, "line 3 column 'index'"},
        {"too few fields", 4, ",0,", ",", ErrorCode::Malformed, "line 4 has 20 fields, expected 21"},
        {"negative u", 4, ",0.001,", ",-0.001,", ErrorCode::Malformed, "column 'u_r'"},
        {"saturated not 0/1", 4, ",0,0.25", ",2,0.25", ErrorCode::Malformed, "column 'saturated'"},
    };
    for (const BadCase& c : cases) {
        TempDir dir;
        const fs::path file = dir / "bad.samples.csv";
        ASSERT_TRUE(write_sample_set(small_set(4), file));
        edit_line(file, c.line, c.from, c.to);
        auto r = read_sample_set(file);
        ASSERT_FALSE(r) << c.what;
        EXPECT_EQ(r.error().code, c.code) << c.what << ": " << r.error().message;
        EXPECT_NE(r.error().message.find(file.string()), std::string::npos) << r.error().message;
        EXPECT_NE(r.error().message.find(c.message_part), std::string::npos)
            << c.what << ": " << r.error().message;
    }
}

TEST(SampleSet, RejectsEmptyAndHeaderOnlyCutFiles) {
    TempDir dir;
    const fs::path file = dir / "e.samples.csv";
    write_bytes(file, "");
    auto r = read_sample_set(file);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("empty"), std::string::npos);
    ASSERT_TRUE(write_sample_set(small_set(1), file));
    const std::string text = read_bytes(file);
    write_bytes(file, text.substr(0, text.find('\n') + 5));  // cut inside the header row
    r = read_sample_set(file);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().message.find("line 2"), std::string::npos) << r.error().message;
    EXPECT_EQ(read_sample_set(dir / "missing.samples.csv").error().code, ErrorCode::NotFound);
}

TEST(SampleSet, WriterRefusesInvalidSets) {
    TempDir dir;
    SampleSet set = small_set(2);
    set.samples[1].f[0] = kNaN;
    EXPECT_EQ(write_sample_set(set, dir / "n.samples.csv").error().code, ErrorCode::InvalidArgument);
    set = small_set(2);
    set.samples[0].u.pop_back();
    EXPECT_FALSE(write_sample_set(set, dir / "n.samples.csv"));
    set = small_set(2);
    set.bands[3].center_nm = 551;  // disagrees with "550nm"
    EXPECT_FALSE(write_sample_set(set, dir / "n.samples.csv"));
    set = small_set(2);
    set.metadata = nlohmann::json::array();
    EXPECT_FALSE(write_sample_set(set, dir / "n.samples.csv"));
    EXPECT_FALSE(fs::exists(dir / "n.samples.csv"));
}

TEST(SampleSet, BandNames) {
    EXPECT_EQ(parse_band_name("550nm")->center_nm, 550);
    EXPECT_EQ(parse_band_name("412.5nm")->center_nm, 412.5);
    EXPECT_EQ(parse_band_name("g")->center_nm, 0);
    EXPECT_FALSE(parse_band_name("nm"));
    EXPECT_FALSE(parse_band_name("-5nm"));
    EXPECT_FALSE(parse_band_name("nannm"));
    EXPECT_FALSE(parse_band_name("R"));
    EXPECT_EQ(spectral_band(700).name, "700nm");
}

TEST(SampleSet, FillSpecularCoordsMatchesCoords) {
    Sample s;
    s.theta_i_deg = 45, s.phi_i_deg = 0, s.theta_o_deg = 45, s.phi_o_deg = 180;  // mirror
    fill_specular_coords(s);
    EXPECT_NEAR(s.sigma_deg, 45, 1e-12);
    EXPECT_NEAR(s.vartheta_deg, 0, 1e-12);
    s.theta_o_deg = 0;  // view along the normal: tilted from r toward n, φ = 0
    fill_specular_coords(s);
    EXPECT_NEAR(s.vartheta_deg, 45, 1e-12);
    EXPECT_NEAR(s.phi_deg, 0, 1e-12);
    s.theta_o_deg = 60, s.phi_o_deg = 180 + 0;  // beyond the mirror, toward grazing: φ = 180
    fill_specular_coords(s);
    EXPECT_NEAR(s.vartheta_deg, 15, 1e-12);
    EXPECT_NEAR(std::abs(s.phi_deg), 180, 1e-9);
    s.theta_i_deg = 30, s.phi_i_deg = 20, s.theta_o_deg = 50, s.phi_o_deg = -100;
    fill_specular_coords(s);
    const auto d = from_specular(
        SpecularCoordsd{s.sigma_deg * kRadPerDeg, s.vartheta_deg * kRadPerDeg, s.phi_deg * kRadPerDeg}, 20 * kRadPerDeg);
    const Vec3d wo = spherical_direction(50 * kRadPerDeg, -100 * kRadPerDeg);
    EXPECT_LT(length(d.wo - wo), 1e-12);
}

TEST(SampleJournal, CreateAppendResume) {
    TempDir dir;
    const fs::path file = dir / "run.samples.csv";
    const SampleSet ref = small_set(8);
    {
        auto j = SampleJournal::create(file, {{"material", "journal paint"}}, ref.bands);
        ASSERT_TRUE(j) << j.error().to_string();
        for (int i = 0; i < 5; ++i) ASSERT_TRUE(j->append(ref.samples[size_t(i)]));
        EXPECT_EQ(j->samples_count(), 5);
        // A second writer is refused while this one holds the file.
        auto other = SampleJournal::open_append(file);
        ASSERT_FALSE(other);
        EXPECT_EQ(other.error().code, ErrorCode::Io);
        // A bad sample writes nothing.
        Sample bad = ref.samples[5];
        bad.f[1] = kNaN;
        EXPECT_EQ(j->append(bad).error().code, ErrorCode::InvalidArgument);
        bad = ref.samples[5];
        bad.f.pop_back();
        EXPECT_FALSE(j->append(bad));
    }
    auto again = SampleJournal::create(file, nlohmann::json::object(), ref.bands);
    ASSERT_FALSE(again);
    EXPECT_NE(again.error().message.find("already exists"), std::string::npos);
    {
        SampleReadReport report;
        SampleSet existing;
        auto j = SampleJournal::open_append(file, &report, &existing);
        ASSERT_TRUE(j) << j.error().to_string();
        EXPECT_FALSE(report.dropped_torn_row);
        EXPECT_EQ(j->samples_count(), 5);
        EXPECT_EQ(j->next_index(), 5);
        EXPECT_EQ(existing.samples.size(), 5u);
        EXPECT_EQ(j->metadata()["material"], "journal paint");
        for (int i = 5; i < 8; ++i) ASSERT_TRUE(j->append(ref.samples[size_t(i)]));
    }
    auto back = read_sample_set(file);
    ASSERT_TRUE(back);
    ASSERT_EQ(back->samples.size(), 8u);
    for (size_t i = 0; i < 8; ++i) expect_same_sample(back->samples[i], ref.samples[i]);
    // The journal's bytes are those of a whole-file write of the same set.
    SampleSet whole = ref;
    whole.metadata = {{"material", "journal paint"}};
    ASSERT_TRUE(write_sample_set(whole, dir / "whole.samples.csv"));
    EXPECT_EQ(read_bytes(file), read_bytes(dir / "whole.samples.csv"));
}

TEST(SampleJournal, ResumeTruncatesTornTail) {
    TempDir dir;
    const fs::path file = dir / "run.samples.csv";
    const SampleSet ref = small_set(4);
    {
        auto j = SampleJournal::create(file, nlohmann::json::object(), ref.bands);
        ASSERT_TRUE(j);
        for (int i = 0; i < 3; ++i) ASSERT_TRUE(j->append(ref.samples[size_t(i)]));
    }
    const std::string good = read_bytes(file);
    write_bytes(file, good + "3,15,0,37,15");  // a crash in the middle of the fourth row
    {
        SampleReadReport report;
        auto j = SampleJournal::open_append(file, &report);
        ASSERT_TRUE(j) << j.error().to_string();
        EXPECT_TRUE(report.dropped_torn_row);
        EXPECT_EQ(report.rows, 3);
        EXPECT_EQ(fs::file_size(file), good.size());  // the garbage is gone before any append
        ASSERT_TRUE(j->append(ref.samples[3]));
    }
    SampleReadReport report;
    auto back = read_sample_set(file, &report);
    ASSERT_TRUE(back);
    EXPECT_FALSE(report.dropped_torn_row);
    ASSERT_EQ(back->samples.size(), 4u);
    expect_same_sample(back->samples[3], ref.samples[3]);
}

TEST(SampleJournal, OpenAppendRejectsNonJournals) {
    TempDir dir;
    EXPECT_EQ(SampleJournal::open_append(dir / "none.samples.csv").error().code, ErrorCode::NotFound);
    write_bytes(dir / "x.samples.csv", "hello\n");
    EXPECT_EQ(SampleJournal::open_append(dir / "x.samples.csv").error().code, ErrorCode::Malformed);
    EXPECT_EQ(SampleJournal::create(dir / "y.samples.csv", nlohmann::json::object(), {{"q", 0}}).error().code,
              ErrorCode::InvalidArgument);
    EXPECT_FALSE(fs::exists(dir / "y.samples.csv"));
}

// --- band reduction ----------------------------------------------------------------------------

SampleSet spectral_set(double value, double u) {
    SampleSet set;
    for (int nm = 400; nm <= 700; nm += 10) set.bands.push_back(spectral_band(nm));
    Sample s = make(0, 30, 0, 20, 180, 0);
    s.f.assign(set.bands.size(), value);
    s.u.assign(set.bands.size(), u);
    set.samples.push_back(s);
    return set;
}

TEST(ReduceBands, ConstantSpectrumIsWhite) {
    const SampleSet set = spectral_set(0.5, 0.01);
    auto xyz = reduce_bands(set, BandReduction::Xyz);
    ASSERT_TRUE(xyz) << xyz.error().to_string();
    ASSERT_EQ(xyz->bands.size(), 3u);
    EXPECT_EQ(xyz->bands[1].name, "y");
    // f ≡ 0.5 reflects as Y = 0.5 (the colour code's normalisation), with the D65 chromaticity.
    const Xyz white = d65_white();
    EXPECT_NEAR(xyz->samples[0].f[1], 0.5, 1e-9);
    EXPECT_NEAR(xyz->samples[0].f[0], 0.5 * white.x, 1e-6);
    EXPECT_NEAR(xyz->samples[0].f[2], 0.5 * white.z, 1e-6);
    auto rgb = reduce_bands(set, BandReduction::Rgb);
    ASSERT_TRUE(rgb);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(rgb->samples[0].f[size_t(c)], 0.5, 2e-3) << c;
    // Independent propagation: u_Y = 0.01 * sqrt(sum w_y^2), from the colour code's own weights.
    std::vector<double> wl;
    for (const Band& b : set.bands) wl.push_back(b.center_nm);
    auto w = spectral_to_xyz_weights(wl);
    ASSERT_TRUE(w);
    double s2 = 0;
    for (double v : w->y) s2 += v * v;
    EXPECT_NEAR(xyz->samples[0].u[1], 0.01 * std::sqrt(s2), 1e-15);
    EXPECT_GT(xyz->samples[0].u[1], 0);
    EXPECT_LT(xyz->samples[0].u[1], 0.01);  // averaging many bands shrinks the uncertainty
    EXPECT_EQ(rgb->metadata["band_reduction"]["to"], "rgb");
}

TEST(ReduceBands, RgbXyzRoundTripAndUnknownUncertainty) {
    SampleSet set = small_set(1);
    set.bands = {{"r", 0}, {"g", 0}, {"b", 0}};
    set.samples[0].f = {0.2, 0.5, 0.1};
    set.samples[0].u = {0.01, kNaN, 0.02};
    auto xyz = reduce_bands(set, BandReduction::Xyz);
    ASSERT_TRUE(xyz);
    EXPECT_NEAR(xyz->samples[0].f[1], rec709_luminance(Rgb{0.2, 0.5, 0.1}), 1e-12);
    EXPECT_TRUE(std::isnan(xyz->samples[0].u[1]));  // depends on the unknown u_g
    auto rgb = reduce_bands(*xyz, BandReduction::Rgb);
    ASSERT_TRUE(rgb);
    for (size_t c = 0; c < 3; ++c) EXPECT_NEAR(rgb->samples[0].f[c], set.samples[0].f[c], 1e-9);
    auto same_rgb = reduce_bands(set, BandReduction::Rgb);
    ASSERT_TRUE(same_rgb);
    EXPECT_EQ(same_rgb->samples[0].u[0], 0.01);  // identity keeps known u's known
    SampleSet mixed = small_set(1);  // r,g,b plus two wavelengths
    EXPECT_EQ(reduce_bands(mixed, BandReduction::Rgb).error().code, ErrorCode::InvalidArgument);
}

}  // namespace
}  // namespace brdfkit
