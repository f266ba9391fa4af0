// The bad-input catalogue (docs/fuzzing.md): every data_formats reader × every class of
// bad input, in one table. Each case is written to a file and read through the reader's real
// path entry point, as a user's file would be; the answer must be an error with an expected code,
// a message that names the file and says what is wrong (a keyword of the problem), and no crash.
// A few classes are not errors by design (a torn last journal row is dropped; OpenEXR stores
// NaN/Inf and the reader keeps them) — those cases state what must hold instead.
//
// Classes: truncated (several cut points), oversized dimensions (headers claiming 1e9 × 1e9
// pixels, 1e12 table nodes, huge MERL dimensions, 1e9 bands), NaN/Inf payloads, wrong version,
// wrong byte order (big-endian binary headers; UTF-16 text), empty, garbage.
// The readers' own test files hold the finer-grained corruption loops (every byte flipped,
// every cut point); this file is the one place that lists them all side by side.
//
// The plan reader lives in acquisition/ (not linked here); its bad inputs are in
// tests/cli/bad_input_cli_test.cpp and tests/acquisition/plan_test.cpp.
#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/data_formats/scene.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace brdfkit {
namespace {

namespace fs = std::filesystem;

// ---- valid inputs, written by our own writers ---------------------------------------------------

BrdfTable small_table() {
    const TableGrid grid{{4, kPi / 2}, {5, kPi, AxisWarp::Square}, {3, kPi}};
    std::vector<float> v(size_t(grid.node_count()) * 3);
    for (size_t i = 0; i < v.size(); ++i) v[i] = 0.1f + 0.01f * float(i % 17);
    return BrdfTable::create(grid, rgb_bands(), std::move(v), {{"source", "catalogue"}}).value();
}
std::string table_bytes() { return serialize_brdf_table(small_table()); }

uint32_t get_u32(const std::string& b, size_t at) {
    uint32_t v;
    std::memcpy(&v, b.data() + at, 4);
    return v;
}
void put_u32(std::string& b, size_t at, uint32_t v) { std::memcpy(b.data() + at, &v, 4); }
void put_u64(std::string& b, size_t at, uint64_t v) { std::memcpy(b.data() + at, &v, 8); }
uint32_t bswap32(uint32_t v) { return __builtin_bswap32(v); }

// Rewrites the CRC-32 at the end of a table so only the intended damage remains.
void fix_table_crc(std::string& b) {
    const uint32_t crc = uint32_t(::crc32(0L, reinterpret_cast<const Bytef*>(b.data()), uInt(b.size() - 4)));
    put_u32(b, b.size() - 4, crc);
}

// A table whose JSON header is edited (value count and CRC rewritten to match the edit).
std::string table_with_header(const std::function<void(nlohmann::json&)>& edit, std::optional<uint64_t> count = {}) {
    const std::string b = table_bytes();
    const uint32_t hlen = get_u32(b, 12);
    nlohmann::json h = nlohmann::json::parse(b.substr(16, hlen));
    edit(h);
    const std::string hs = h.dump();
    std::string out = b.substr(0, 12);
    out.resize(16);
    put_u32(out, 12, uint32_t(hs.size()));
    out += hs;
    std::string rest = b.substr(16 + hlen);
    if (count) put_u64(rest, 0, *count);
    out += rest;
    fix_table_crc(out);
    return out;
}

Sample sample(int i, size_t bands) {
    Sample s;
    s.index = i;
    s.theta_i_deg = 10.0 + 5 * i;
    s.theta_o_deg = 40.0 - 3 * i;
    s.phi_o_deg = 180;
    fill_specular_coords(s);
    s.f.assign(bands, 0.2 + 0.01 * i);
    s.u.assign(bands, 0.001);
    s.exposure_us = 1000;
    s.t_s = i;
    return s;
}
std::string sample_set_text() {
    SampleSet set;
    set.metadata = {{"source", "catalogue"}};
    set.bands = {{"r", 0}, {"g", 0}, {"b", 0}};
    for (int i = 0; i < 5; ++i) set.samples.push_back(sample(i, 3));
    return format_sample_set(set).value();
}

const std::string kCornell =
    "# catalogue\n# num wls\n3\n# wls\n450 550 650\n# theta i, phi i, theta s, phi_s, spectrum\n"
    "0.1 0 0.2 3.14159 0.1 0.2 0.3\n0.7 0 0.7 3.0 1.5 1.6 1.7\n0.4 0 0.3 2.0 0.5 0.6 0.7\n";
const std::string kAlta =
    "#DIM 3 1\n#VS 0\n#PARAM_IN ISOTROPIC_TL_TV_PROJ_DPHI\n#PARAM_OUT INV_STERADIAN\n"
    "0.5 0.3 0.1 0.25\n0.2 -0.4 0.2 0.5\n0.3 0.1 0.1 0.75\n";
const std::string kAstm =
    "SOURCE catalogue\nNUM_POINTS 3\nVARS theta_i,phi_i,theta_s,phi_s,R,G,B\n"
    "45,0,30,180,0.1,0.2,0.3\n45,0,20,0,0.5,0.5,0.4\n60,0,60,180,2.5,2.4,2.2\n";

constexpr size_t kMerlBytes = 12 + size_t(3 * kMerlBins) * 8;
std::string merl_bytes() {
    std::string b(kMerlBytes, '\0');
    const int32_t dims[3] = {kMerlThetaH, kMerlThetaD, kMerlPhiD};
    std::memcpy(b.data(), dims, 12);
    const double v = 0.5;
    for (size_t k = 0; k < size_t(3 * kMerlBins); ++k) std::memcpy(b.data() + 12 + 8 * k, &v, 8);
    return b;
}

HdrImage small_image(int channels = 3) {
    HdrImage img(16, 8, channels);
    for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = 0.25f + float(i % 11);
    return img;
}
std::string rgbe_bytes() { return encode_rgbe(small_image(), RgbeEncoding::RunLength, "catalogue").value(); }

std::string exr_bytes(const test::TempDir& dir, const HdrImage& img = small_image()) {
    const fs::path f = dir / "valid.exr";
    EXPECT_TRUE(write_exr(img, f, {ExrPixelType::Float, "zip"}));
    return test::read_bytes(f);
}
// The 16 bytes of a box2i attribute's value (xMin, yMin, xMax, yMax).
size_t exr_box(const std::string& b, const char* attribute) {
    const std::string key = std::string(attribute) + '\0' + "box2i" + '\0';
    const size_t at = b.find(key);
    EXPECT_NE(at, std::string::npos) << attribute;
    return at + key.size() + 4;  // after the int32 size (16)
}

const std::string kScene =
    R"({"materials": {"m": {"type": "lambert", "albedo": 0.5}}, "objects": [{"type": "sphere", "material": "m"}],
        "environment": {"uniform": [1, 1, 1]}, "camera": {"resolution": [64, 48]}})";

std::string utf16le(const std::string& s) {
    std::string out = "\xff\xfe";
    for (char c : s) {
        out.push_back(c);
        out.push_back('\0');
    }
    return out;
}
std::string replace(std::string s, const std::string& from, const std::string& to) {
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
    return s;
}
std::string garbage(size_t n, uint32_t seed) {
    std::string s(n, '\0');
    for (size_t i = 0; i < n; ++i) {
        seed = seed * 1664525u + 1013904223u;
        s[i] = char(seed >> 24);
    }
    return s;
}

// ---- the readers, by their path entry points ------------------------------------------------

// What a reader returned: an error, or (for the accepted-by-design cases) a check of the value.
struct Outcome {
    std::optional<Error> error;
    std::string accepted_note;  // filled by the reader wrapper on success
    bool accepted_ok = false;   // the case's acceptance check held
};

enum class Reader { Table, SampleSet, Cornell, Alta, Astm, Merl, Rgbe, Exr, Scene };
const char* name_of(Reader r) {
    switch (r) {
        case Reader::Table: return "brdf table";
        case Reader::SampleSet: return "sample set";
        case Reader::Cornell: return "cornell";
        case Reader::Alta: return "alta";
        case Reader::Astm: return "astm";
        case Reader::Merl: return "merl";
        case Reader::Rgbe: return "rgbe";
        case Reader::Exr: return "openexr";
        case Reader::Scene: return "scene";
    }
    return "?";
}
const char* extension_of(Reader r) {
    switch (r) {
        case Reader::Table: return ".bkt";
        case Reader::SampleSet: return ".samples.csv";
        case Reader::Cornell: return ".brdf";
        case Reader::Alta: return ".alta";
        case Reader::Astm: return ".astm";
        case Reader::Merl: return ".binary";
        case Reader::Rgbe: return ".hdr";
        case Reader::Exr: return ".exr";
        case Reader::Scene: return ".json";
    }
    return "";
}

// When a class is accepted by design, this says what must hold of the result.
using SampleCheck = std::function<bool(const SampleSet&, const SampleReadReport&)>;
using ImageCheck = std::function<bool(const HdrImage&)>;

struct Case {
    Reader reader;
    std::string klass;  // truncated, oversized, nan/inf, version, byte order, empty, garbage
    std::string what;   // this case
    std::string bytes;
    std::set<ErrorCode> codes;          // allowed error codes (empty: accepted by design)
    std::vector<std::string> keywords;  // one of them (case-insensitive) must be in the message
    SampleCheck sample_check{};
    ImageCheck image_check{};
};

Outcome run(const Case& c, const fs::path& file) {
    Outcome o;
    auto take = [&](const auto& r) {
        if (!r) o.error = r.error();
    };
    switch (c.reader) {
        case Reader::Table: take(read_brdf_table(file)); break;
        case Reader::SampleSet: {
            SampleReadReport report;
            auto r = read_sample_set(file, &report);
            take(r);
            if (r && c.sample_check) o.accepted_ok = c.sample_check(*r, report);
            if (r) o.accepted_note = report.dropped_torn_row ? "torn row dropped: " + report.torn_row_reason : "read";
            break;
        }
        case Reader::Cornell: take(read_cornell_brdf(file)); break;
        case Reader::Alta: take(read_alta(file)); break;
        case Reader::Astm: take(read_astm(file)); break;
        case Reader::Merl: take(read_merl(file)); break;
        case Reader::Rgbe: take(read_rgbe(file)); break;
        case Reader::Exr: {
            auto r = read_exr(file);
            take(r);
            if (r && c.image_check) o.accepted_ok = c.image_check(*r);
            if (r) o.accepted_note = luminance_stats(*r).to_string();
            break;
        }
        case Reader::Scene: take(read_scene(file)); break;
    }
    return o;
}

std::string lower(std::string s) {
    for (char& ch : s) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return s;
}

// ---- the catalogue --------------------------------------------------------------------------

std::vector<Case> catalogue(const test::TempDir& dir) {
    using C = ErrorCode;
    const std::set<ErrorCode> malformed{C::Malformed};
    std::vector<Case> cases;
    auto add = [&](Case c) { cases.push_back(std::move(c)); };

    // BRDF table ----------------------------------------------------------------------------
    {
        const std::string b = table_bytes();
        const uint32_t hlen = get_u32(b, 12);
        add({Reader::Table, "truncated", "inside the magic", b.substr(0, 5), malformed, {"magic", "truncated"}});
        add({Reader::Table, "truncated", "inside the JSON header", b.substr(0, 16 + hlen / 2), malformed, {"truncated"}});
        add({Reader::Table, "truncated", "inside the values", b.substr(0, b.size() / 2 + hlen / 2), malformed, {"truncated"}});
        add({Reader::Table, "truncated", "checksum cut", b.substr(0, b.size() - 2), malformed, {"truncated"}});
        add({Reader::Table, "oversized", "axes 4096^3 (6.9e10 nodes, 1e12 values... claimed)",
             table_with_header([](nlohmann::json& h) {
                 for (const char* a : {"sigma", "vartheta", "phi"}) h["axes"][a]["count"] = 4096;
             }, uint64_t(1e12)),
             {C::LimitExceeded}, {"cap"}});
        add({Reader::Table, "oversized", "axis of 1e9 nodes",
             table_with_header([](nlohmann::json& h) { h["axes"]["sigma"]["count"] = 1000000000; }),
             {C::LimitExceeded}, {"cap", "limit", "allowed"}});
        add({Reader::Table, "oversized", "header length 4 GiB", [&] {
                 std::string x = b;
                 put_u32(x, 12, 0xffffffffu);
                 return x;
             }(), {C::LimitExceeded}, {"header length"}});
        add({Reader::Table, "nan/inf", "a NaN value with a valid checksum", [&] {
                 std::string x = b;
                 const float nan = std::numeric_limits<float>::quiet_NaN();
                 std::memcpy(x.data() + x.size() - 8, &nan, 4);
                 fix_table_crc(x);
                 return x;
             }(), malformed, {"finite"}});
        add({Reader::Table, "nan/inf", "+Inf value with a valid checksum", [&] {
                 std::string x = b;
                 const float inf = std::numeric_limits<float>::infinity();
                 std::memcpy(x.data() + x.size() - 12, &inf, 4);
                 fix_table_crc(x);
                 return x;
             }(), malformed, {"finite"}});
        add({Reader::Table, "version", "version 2", [&] {
                 std::string x = b;
                 put_u32(x, 8, 2);
                 return x;
             }(), {C::Unsupported}, {"version 2"}});
        add({Reader::Table, "byte order", "big-endian version and lengths", [&] {
                 std::string x = b;
                 put_u32(x, 8, bswap32(get_u32(x, 8)));
                 put_u32(x, 12, bswap32(get_u32(x, 12)));
                 return x;
             }(), {C::Unsupported}, {"big-endian"}});
        add({Reader::Table, "empty", "0 bytes", "", malformed, {"empty", "magic"}});
        add({Reader::Table, "garbage", "4 KiB of noise", garbage(4096, 1), malformed, {"magic"}});
    }
    // Sample set ----------------------------------------------------------------------------
    {
        const std::string t = sample_set_text();
        const size_t line1 = t.find('\n'), line2 = t.find('\n', line1 + 1);
        add({Reader::SampleSet, "truncated", "inside the metadata JSON", t.substr(0, line1 / 2), malformed,
             {"json", "metadata", "line 1"}});
        add({Reader::SampleSet, "truncated", "inside the header row", t.substr(0, (line1 + line2) / 2), malformed,
             {"header"}});
        Case torn{Reader::SampleSet, "truncated", "inside the last row (a torn journal row)", t.substr(0, t.size() - 5),
                  {}, {}};
        torn.sample_check = [](const SampleSet& s, const SampleReadReport& r) {
            return r.dropped_torn_row && s.samples.size() == 4;
        };
        add(torn);
        {
            std::string mid = t;
            const size_t row3 = mid.find("\n2,") + 1;
            mid = mid.substr(0, row3 + 6) + "\n" + mid.substr(mid.find('\n', row3) + 1);
            add({Reader::SampleSet, "truncated", "a row cut short before the last", mid, malformed, {"line 5"}});
        }
        {
            std::string header = "index,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi";
            nlohmann::json bands = nlohmann::json::array();
            for (int i = 0; i < 5000; ++i) {
                header += ",f_" + std::to_string(400 + i) + "nm,u_" + std::to_string(400 + i) + "nm";
                bands.push_back({{"name", std::to_string(400 + i) + "nm"}, {"center_nm", 400 + i}});
            }
            header += ",exposure_us,saturated,t_s";
            const std::string first = std::string(kSampleSetMagic) + " " +
                                      nlohmann::json{{"units", "1/sr"}, {"bands", bands}}.dump();
            add({Reader::SampleSet, "oversized", "5000 bands (cap 4096)", first + "\n" + header + "\n",
                 {C::LimitExceeded, C::Malformed}, {"4096", "bands"}});
        }
        {
            // Replace field `column` (0-based) of the row starting with `row_prefix`.
            auto edit_field = [](std::string s, const std::string& row_prefix, int column, const std::string& value) {
                const size_t row = s.find(row_prefix) + 1;
                size_t begin = row;
                for (int k = 0; k < column; ++k) begin = s.find(',', begin) + 1;
                const size_t end = s.find_first_of(",\n", begin);
                s.replace(begin, end - begin, value);
                return s;
            };
            add({Reader::SampleSet, "nan/inf", "f_r = nan", edit_field(t, "\n1,", 8, "nan"), malformed,
                 {"finite", "nan"}});
            add({Reader::SampleSet, "nan/inf", "u_g = inf", edit_field(t, "\n2,", 11, "inf"), malformed,
                 {"finite", "inf", "uncertainty"}});
        }
        add({Reader::SampleSet, "version", "brdfkit-samples v2", replace(t, "brdfkit-samples v1", "brdfkit-samples v2"),
             {C::Unsupported}, {"v2", "version"}});
        add({Reader::SampleSet, "byte order", "UTF-16LE text", utf16le(t), malformed, {"magic", "brdfkit-samples", "utf-16"}});
        add({Reader::SampleSet, "empty", "0 bytes", "", malformed, {"empty"}});
        add({Reader::SampleSet, "garbage", "4 KiB of noise", garbage(4096, 2), malformed, {"magic", "brdfkit-samples"}});
    }
    // Cornell -------------------------------------------------------------------------------
    {
        const std::string& t = kCornell;
        add({Reader::Cornell, "truncated", "after the band count", t.substr(0, t.find("# wls")), malformed,
             {"wavelength", "ends"}});
        add({Reader::Cornell, "truncated", "inside the wavelengths", t.substr(0, t.find("550") + 3) + "\n", malformed,
             {"wavelength"}});
        add({Reader::Cornell, "truncated", "a row cut after 5 of 7 values", t.substr(0, t.rfind("0.6")) + "\n", malformed,
             {"values", "fields", "expected"}});
        add({Reader::Cornell, "oversized", "1e9 bands", replace(t, "\n3\n", "\n1000000000\n"),
             {C::LimitExceeded, C::Malformed}, {"4096", "band"}});
        add({Reader::Cornell, "nan/inf", "a NaN value", replace(t, "1.5 1.6", "nan 1.6"), malformed, {"finite", "nan"}});
        add({Reader::Cornell, "nan/inf", "an Inf angle", replace(t, "0.7 0 0.7", "inf 0 0.7"), malformed,
             {"finite", "inf", "angle"}});
        add({Reader::Cornell, "byte order", "UTF-16LE text", utf16le(t), malformed, {"line", "utf-16"}});
        add({Reader::Cornell, "empty", "0 bytes", "", malformed, {"empty"}});
        add({Reader::Cornell, "garbage", "4 KiB of noise", garbage(4096, 3), malformed, {"line"}});
    }
    // ALTA ----------------------------------------------------------------------------------
    {
        const std::string& t = kAlta;
        add({Reader::Alta, "truncated", "header only", t.substr(0, t.find("0.5 0.3")), malformed, {"no data"}});
        add({Reader::Alta, "truncated", "a row cut after 2 of 4 values", t.substr(0, t.find(" 0.1 0.25")) + "\n", malformed,
             {"values", "columns", "expected"}});
        add({Reader::Alta, "oversized", "#DIM 3 1000000000", replace(t, "#DIM 3 1", "#DIM 3 1000000000"),
             {C::LimitExceeded, C::Malformed, C::Unsupported}, {"#dim", "output", "cap"}});
        add({Reader::Alta, "nan/inf", "an Inf value", replace(t, "0.5\n", "inf\n"), malformed, {"finite", "inf"}});
        add({Reader::Alta, "version", "#FORMAT binary", "#FORMAT binary\n" + t, {C::Unsupported}, {"binary", "format"}});
        add({Reader::Alta, "byte order", "UTF-16LE text", utf16le(t), malformed, {"line", "utf-16", "#dim"}});
        add({Reader::Alta, "empty", "0 bytes", "", malformed, {"empty"}});
        add({Reader::Alta, "garbage", "4 KiB of noise", garbage(4096, 4), {C::Malformed, C::Unsupported}, {"line", "#dim"}});
    }
    // ASTM ----------------------------------------------------------------------------------
    {
        const std::string& t = kAstm;
        add({Reader::Astm, "truncated", "before VARS", t.substr(0, t.find("VARS")), malformed, {"vars"}});
        add({Reader::Astm, "truncated", "after 2 of 3 rows (NUM_POINTS 3)", t.substr(0, t.rfind("60,0")), malformed,
             {"num_points"}});
        add({Reader::Astm, "truncated", "a row cut after 5 of 7 values", t.substr(0, t.rfind(",2.4")) + "\n", malformed,
             {"values", "columns", "fields", "expected"}});
        add({Reader::Astm, "oversized", "NUM_POINTS 1e12", replace(t, "NUM_POINTS 3", "NUM_POINTS 1000000000000"),
             malformed, {"num_points"}});
        {
            std::string vars = "VARS theta_i,phi_i,theta_s,phi_s";
            for (int i = 0; i < 5000; ++i) vars += "," + std::to_string(300 + i * 0.1) + "nm";
            add({Reader::Astm, "oversized", "5000 channels (cap 4096)", vars + "\n", {C::LimitExceeded, C::Malformed},
                 {"4096", "channel", "band"}});
        }
        add({Reader::Astm, "nan/inf", "a NaN value", replace(t, "0.5,0.5,0.4", "NaN,0.5,0.4"), malformed, {"finite", "nan"}});
        add({Reader::Astm, "byte order", "UTF-16LE text", utf16le(t), malformed, {"vars", "utf-16", "line"}});
        add({Reader::Astm, "empty", "0 bytes", "", malformed, {"empty"}});
        add({Reader::Astm, "garbage", "4 KiB of noise", garbage(4096, 5), {C::Malformed, C::Unsupported}, {"vars", "line"}});
    }
    // MERL ----------------------------------------------------------------------------------
    {
        const std::string b = merl_bytes();
        add({Reader::Merl, "truncated", "inside the dimension header", b.substr(0, 7), malformed, {"truncated"}});
        add({Reader::Merl, "truncated", "half the values", b.substr(0, b.size() / 2), malformed, {"truncated"}});
        add({Reader::Merl, "truncated", "last byte missing", b.substr(0, b.size() - 1), malformed, {"truncated"}});
        add({Reader::Merl, "oversized", "dimensions 90000 x 90000 x 180000", [&] {
                 std::string x = b.substr(0, 4096);
                 const int32_t d[3] = {90000, 90000, 180000};
                 std::memcpy(x.data(), d, 12);
                 return x;
             }(), malformed, {"dimensions"}});
        add({Reader::Merl, "nan/inf", "a NaN value", [&] {
                 std::string x = b;
                 const double nan = std::numeric_limits<double>::quiet_NaN();
                 std::memcpy(x.data() + 12 + 8 * 12345, &nan, 8);
                 return x;
             }(), malformed, {"finite"}});
        add({Reader::Merl, "nan/inf", "-Inf value", [&] {
                 std::string x = b;
                 const double inf = -std::numeric_limits<double>::infinity();
                 std::memcpy(x.data() + x.size() - 8, &inf, 8);
                 return x;
             }(), malformed, {"finite"}});
        add({Reader::Merl, "byte order", "big-endian dimensions", [&] {
                 std::string x = b;
                 for (int k = 0; k < 3; ++k) put_u32(x, size_t(4 * k), bswap32(get_u32(x, size_t(4 * k))));
                 return x;
             }(), {C::Unsupported, C::Malformed}, {"big-endian"}});
        add({Reader::Merl, "empty", "0 bytes", "", malformed, {"truncated"}});
        add({Reader::Merl, "garbage", "4 KiB of noise", garbage(4096, 6), malformed, {"dimensions"}});
    }
    // RGBE ----------------------------------------------------------------------------------
    {
        const std::string b = rgbe_bytes();
        const size_t res = b.find("-Y 8 +X 16\n");
        add({Reader::Rgbe, "truncated", "inside the header", b.substr(0, 12), malformed, {"header", "truncated"}});
        add({Reader::Rgbe, "truncated", "inside the resolution line", b.substr(0, res + 5), malformed,
             {"resolution", "truncated"}});
        add({Reader::Rgbe, "truncated", "half the scanlines", b.substr(0, (res + b.size()) / 2), malformed,
             {"scanline", "truncated"}});
        add({Reader::Rgbe, "truncated", "last byte missing", b.substr(0, b.size() - 1), malformed,
             {"scanline", "truncated"}});
        add({Reader::Rgbe, "oversized", "1e9 x 1e9 pixels", replace(b, "-Y 8 +X 16", "-Y 1000000000 +X 1000000000"),
             {C::LimitExceeded}, {"limit"}});
        add({Reader::Rgbe, "oversized", "60000 x 60000 (sides within, pixels above the cap)",
             replace(b, "-Y 8 +X 16", "-Y 60000 +X 60000"), {C::LimitExceeded}, {"limit"}});
        add({Reader::Rgbe, "nan/inf", "EXPOSURE=nan", replace(b, "FORMAT=", "EXPOSURE=nan\nFORMAT="), malformed,
             {"exposure"}});
        add({Reader::Rgbe, "nan/inf", "EXPOSURE=1e-300 (pixels would overflow to Inf)",
             replace(b, "FORMAT=", "EXPOSURE=1e-300\nFORMAT="), {C::Malformed, C::LimitExceeded}, {"exposure", "float range"}});
        add({Reader::Rgbe, "version", "FORMAT=32-bit_rle_xyze", replace(b, "32-bit_rle_rgbe", "32-bit_rle_xyze"),
             {C::Unsupported}, {"xyze"}});
        add({Reader::Rgbe, "byte order", "UTF-16LE header", utf16le(b.substr(0, res)), malformed, {"magic", "radiance"}});
        add({Reader::Rgbe, "empty", "0 bytes", "", malformed, {"empty"}});
        add({Reader::Rgbe, "garbage", "4 KiB of noise", garbage(4096, 7), malformed, {"magic", "radiance"}});
    }
    // OpenEXR -------------------------------------------------------------------------------
    {
        const std::string b = exr_bytes(dir);
        add({Reader::Exr, "truncated", "inside the header", b.substr(0, 40), malformed, {"corrupt", "truncated", "end of file"}});
        add({Reader::Exr, "truncated", "inside the offset table", b.substr(0, exr_box(b, "dataWindow") + 200),
             malformed, {"corrupt", "truncated", "end of file"}});
        add({Reader::Exr, "truncated", "half the pixel data", b.substr(0, b.size() / 2 + 200), malformed,
             {"corrupt", "truncated", "end of file", "read error"}});
        add({Reader::Exr, "truncated", "last byte missing", b.substr(0, b.size() - 1), malformed,
             {"corrupt", "truncated", "end of file", "read error"}});
        auto windows = [&](int32_t max_x, int32_t max_y) {
            std::string x = b;
            for (const char* a : {"displayWindow", "dataWindow"}) {
                const size_t at = exr_box(x, a);
                put_u32(x, at + 8, uint32_t(max_x));
                put_u32(x, at + 12, uint32_t(max_y));
            }
            return x;
        };
        add({Reader::Exr, "oversized", "display and data window 1e9 x 1e9", windows(999999999, 999999999),
             {C::LimitExceeded, C::Malformed}, {"limit", "maximum"}});
        add({Reader::Exr, "oversized", "16384 x 16384 (within the caps) in a 1 KB file", windows(16383, 16383),
             {C::LimitExceeded, C::Malformed}, {"limit", "file holds", "corrupt"}});
        Case nan{Reader::Exr, "nan/inf", "NaN and Inf pixels (kept by design, counted)", "", {}, {}};
        {
            HdrImage img = small_image();
            img.at(1, 1, 0) = std::numeric_limits<float>::quiet_NaN();
            img.at(2, 1, 1) = std::numeric_limits<float>::infinity();
            nan.bytes = exr_bytes(dir, img);
        }
        nan.image_check = [](const HdrImage& img) { return luminance_stats(img).nonfinite == 2; };
        add(nan);
        add({Reader::Exr, "version", "file format version 3", [&] {
                 std::string x = b;
                 x[4] = 3;
                 return x;
             }(), malformed, {"version"}});
        add({Reader::Exr, "byte order", "big-endian magic", [&] {
                 std::string x = b;
                 std::reverse(x.begin(), x.begin() + 4);
                 return x;
             }(), malformed, {"big-endian", "magic"}});
        add({Reader::Exr, "empty", "0 bytes", "", malformed, {"empty"}});
        add({Reader::Exr, "garbage", "4 KiB of noise", garbage(4096, 8), malformed, {"magic"}});
    }
    // Scene ---------------------------------------------------------------------------------
    {
        const std::string& t = kScene;
        add({Reader::Scene, "truncated", "half the JSON", t.substr(0, t.size() / 2), malformed, {"json", "syntax", "parse"}});
        add({Reader::Scene, "truncated", "last brace missing", t.substr(0, t.size() - 1), malformed, {"json", "syntax", "parse"}});
        add({Reader::Scene, "oversized", "resolution 1e9 x 1e9", replace(t, "[64, 48]", "[1000000000, 1000000000]"),
             {C::LimitExceeded, C::InvalidArgument}, {"resolution"}});
        add({Reader::Scene, "oversized", "spp 1e12", replace(t, "\"camera\"", "\"render\": {\"spp\": 1000000000000}, \"camera\""),
             {C::LimitExceeded, C::InvalidArgument, C::Malformed}, {"spp"}});
        add({Reader::Scene, "nan/inf", "a number that overflows to Inf (1e999)", replace(t, "0.5", "1e999"),
             {C::Malformed, C::InvalidArgument}, {"albedo", "json", "number"}});
        add({Reader::Scene, "version", "an unknown top-level key \"version\"", replace(t, "{\"materials\"", "{\"version\": 2, \"materials\""),
             malformed, {"unknown key"}});
        add({Reader::Scene, "byte order", "UTF-16LE JSON", utf16le(t), malformed, {"json", "syntax", "parse"}});
        add({Reader::Scene, "empty", "0 bytes", "", malformed, {"json", "empty", "syntax"}});
        add({Reader::Scene, "garbage", "4 KiB of noise", garbage(4096, 9), malformed, {"json", "syntax", "parse"}});
    }
    return cases;
}

TEST(BadInputCatalogue, EveryReaderAnswersEveryClassWithAClearError) {
    test::TempDir dir;
    test::LogCapture quiet;  // readers log warnings for some cases; keep the output to the table
    const std::vector<Case> cases = catalogue(dir);
    std::set<std::pair<std::string, std::string>> covered;
    int index = 0;
    std::printf("%-11s %-10s %-58s -> %s\n", "reader", "class", "case", "answer");
    for (const Case& c : cases) {
        const fs::path file = dir.write("case" + std::to_string(index++) + extension_of(c.reader), c.bytes);
        SCOPED_TRACE(std::string(name_of(c.reader)) + " / " + c.klass + " / " + c.what);
        const Outcome o = run(c, file);
        covered.insert({name_of(c.reader), c.klass});
        if (c.codes.empty()) {
            EXPECT_FALSE(o.error) << "accepted by design, but: " << o.error->to_string();
            EXPECT_TRUE(o.accepted_ok) << "accepted, but the result is not as stated: " << o.accepted_note;
            std::printf("%-11s %-10s %-58s -> accepted (%s)\n", name_of(c.reader), c.klass.c_str(), c.what.c_str(),
                        o.accepted_note.c_str());
            continue;
        }
        if (!o.error) {
            ADD_FAILURE() << "the reader accepted bad input";
            continue;
        }
        const Error& e = *o.error;
        std::printf("%-11s %-10s %-58s -> %s: %s\n", name_of(c.reader), c.klass.c_str(), c.what.c_str(),
                    to_string(e.code), e.message.substr(e.message.find(file.filename().string())).c_str());
        EXPECT_TRUE(c.codes.count(e.code)) << "unexpected code " << to_string(e.code) << ": " << e.message;
        EXPECT_NE(e.message.find(file.filename().string()), std::string::npos)
            << "the message does not name the file: " << e.message;
        const std::string m = lower(e.message);
        EXPECT_TRUE(std::any_of(c.keywords.begin(), c.keywords.end(),
                                [&](const std::string& k) { return m.find(lower(k)) != std::string::npos; }))
            << "the message does not say what is wrong (expected one of the keywords): " << e.message;
    }
    // Every reader has every class that applies to it (RGBE has no version field beyond FORMAT,
    // text formats no byte order beyond their encoding: those rows are what the table lists).
    for (Reader r : {Reader::Table, Reader::SampleSet, Reader::Cornell, Reader::Alta, Reader::Astm, Reader::Merl,
                     Reader::Rgbe, Reader::Exr, Reader::Scene})
        for (const char* k : {"truncated", "oversized", "nan/inf", "byte order", "empty", "garbage"})
            EXPECT_TRUE(covered.count({name_of(r), k})) << name_of(r) << " lacks class " << k;
}

}  // namespace
}  // namespace brdfkit
