#include <brdfkit/core/angles.h>
#include <brdfkit/data_formats/brdf_table.h>

#include "test_util.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <functional>

#include <zlib.h>

namespace brdfkit {
namespace {


// A table whose value is a known linear function of the node indices, so trilinear
// interpolation must reproduce it exactly between nodes.
BrdfTable linear_table(TableGrid grid, int bands = 3) {
    std::vector<float> values;
    for (int is = 0; is < grid.sigma.count; ++is)
        for (int iv = 0; iv < grid.vartheta.count; ++iv)
            for (int ip = 0; ip < grid.phi.count; ++ip)
                for (int b = 0; b < bands; ++b)
                    values.push_back(float(1 + is + 2 * iv + 0.5 * ip + 10 * b));
    std::vector<TableBand> names;
    for (int b = 0; b < bands; ++b) names.push_back({"b" + std::to_string(b), 400.0 + 10 * b});
    return BrdfTable::create(grid, names, values, {{"source", "test"}}).value();
}

TableGrid small_grid() { return parse_table_grid("5x7x4").value(); }

TEST(TableAxis, SquareWarpNodesAndInverse) {
    const TableAxis a{64, kPi, AxisWarp::Square};
    EXPECT_EQ(a.node(0), 0.0);
    EXPECT_DOUBLE_EQ(a.node(63), kPi);
    EXPECT_NEAR(a.node(1), kPi / (63.0 * 63.0), 1e-15);
    for (int i = 0; i < 64; ++i) EXPECT_NEAR(a.continuous_index(a.node(i)), i, 1e-9);
    EXPECT_EQ(a.continuous_index(-1.0), 0.0);
    EXPECT_EQ(a.continuous_index(10.0), 63.0);
}

TEST(TableGrid, ParsesPresetsAndCustomSizes) {
    EXPECT_EQ(parse_table_grid("fast")->node_count(), 16 * 48 * 8);
    EXPECT_EQ(parse_table_grid("balanced")->node_count(), 23 * 64 * 16);
    const TableGrid acc = parse_table_grid("accurate").value();
    EXPECT_EQ(acc.sigma.count, 45);
    EXPECT_EQ(acc.vartheta.count, 96);
    EXPECT_EQ(acc.phi.count, 24);
    EXPECT_EQ(acc.vartheta.warp, AxisWarp::Square);
    EXPECT_EQ(parse_table_grid("60x48x24")->vartheta.count, 48);
    for (const char* bad : {"", "fastest", "10x10", "10x10x", "1x10x10", "10x10x10x", "5000x2x2", "axbxc"})
        EXPECT_FALSE(parse_table_grid(bad)) << bad;
}

TEST(BrdfTable, InterpolatesTrilinearFunctionsExactly) {
    const BrdfTable t = linear_table(small_grid());
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(0, 1);
    const TableGrid& g = t.grid();
    for (int k = 0; k < 1000; ++k) {
        const double fs = u(rng) * (g.sigma.count - 1), fv = u(rng) * (g.vartheta.count - 1),
                     fp = u(rng) * (g.phi.count - 1);
        // Angles at fractional node positions, through the inverse warp.
        const double sigma = g.sigma.max_rad * fs / (g.sigma.count - 1);
        const double uv = fv / (g.vartheta.count - 1);
        const double vartheta = g.vartheta.max_rad * uv * uv;
        const double phi = g.phi.max_rad * fp / (g.phi.count - 1);
        for (int b = 0; b < 3; ++b)
            EXPECT_NEAR(t.eval({sigma, vartheta, phi}, b), 1 + fs + 2 * fv + 0.5 * fp + 10 * b, 1e-4);
    }
}

// The corners eval() interpolates between are the ones TableGrid::corners lists (what the
// fitter's residuals use): their weighted sum is eval's value and the weights sum to 1.
TEST(TableCorners, ReproduceBrdfTableEval) {
    auto grid = parse_table_grid("fast");
    ASSERT_TRUE(grid);
    std::vector<float> v(size_t(grid->node_count()) * 2);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0, 1);
    for (float& x : v) x = float(u(rng));
    auto table = BrdfTable::create(*grid, {{"a", 0}, {"b", 0}}, v);
    ASSERT_TRUE(table);
    for (int n = 0; n < 5000; ++n) {
        // Include points beyond the axes' ends (clamped) and negative φ (folded).
        const SpecularCoordsd c{1.7 * u(rng), 3.3 * u(rng), 7 * (u(rng) - 0.5)};
        const TableCorners k = grid->corners(c);
        double sum_w = 0;
        for (int band = 0; band < 2; ++band) {
            double f = 0;
            for (int j = 0; j < 8; ++j) f += k.weight[size_t(j)] * table->values()[size_t(k.node[size_t(j)] * 2 + band)];
            EXPECT_NEAR(f, table->eval(c, band), 2e-6);
        }
        for (double x : k.weight) sum_w += x;
        EXPECT_NEAR(sum_w, 1, 1e-12);
    }
}

TEST(BrdfTable, FoldsPhiByIsotropy) {
    const BrdfTable t = linear_table(small_grid());
    EXPECT_FLOAT_EQ(t.eval({0.3, 0.7, -1.2}, 0), t.eval({0.3, 0.7, 1.2}, 0));
    EXPECT_FLOAT_EQ(t.eval({0.3, 0.7, 2 * kPi - 0.4}, 1), t.eval({0.3, 0.7, 0.4}, 1));
}

TEST(BrdfTable, CreateRejectsBadValues) {
    const TableGrid g = small_grid();
    std::vector<float> v(size_t(g.node_count() * 3), 1.0f);
    EXPECT_TRUE(BrdfTable::create(g, rgb_bands(), v));
    v[17] = NAN;
    auto nan = BrdfTable::create(g, rgb_bands(), v);
    ASSERT_FALSE(nan);
    EXPECT_NE(nan.error().message.find("finite"), std::string::npos) << nan.error().message;
    v[17] = -1;
    EXPECT_FALSE(BrdfTable::create(g, rgb_bands(), v));
    v.pop_back();
    EXPECT_FALSE(BrdfTable::create(g, rgb_bands(), v));
}

TEST(BrdfTable, RoundTripsThroughFile) {
    test::TempDir dir;
    const BrdfTable t = linear_table(parse_table_grid("fast").value(), 31);
    ASSERT_TRUE(write_brdf_table(t, dir / "t.bkt"));
    auto back = read_brdf_table(dir / "t.bkt");
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->grid().to_string(), t.grid().to_string());
    ASSERT_EQ(back->band_count(), 31);
    EXPECT_EQ(back->bands()[30].name, "b30");
    EXPECT_DOUBLE_EQ(back->bands()[30].center_nm, 700.0);
    EXPECT_EQ(back->metadata()["source"], "test");
    ASSERT_EQ(back->values().size(), t.values().size());
    EXPECT_EQ(std::memcmp(back->values().data(), t.values().data(), t.values().size() * 4), 0);
}

void expect_error_contains(const Result<BrdfTable>& r, const std::string& needle) {
    ASSERT_FALSE(r) << "accepted a bad file";
    EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("bad.bkt"), std::string::npos) << r.error().message;
}

TEST(BrdfTable, RejectsTruncationAtEveryByte) {
    const std::string bytes = serialize_brdf_table(linear_table(small_grid()));
    for (size_t n = 0; n < bytes.size(); ++n) {
        auto r = parse_brdf_table(std::string_view(bytes).substr(0, n), "bad.bkt");
        ASSERT_FALSE(r) << "accepted a file truncated to " << n << " bytes";
        ASSERT_NE(r.error().message.find("bad.bkt"), std::string::npos);
    }
    EXPECT_TRUE(parse_brdf_table(bytes, "good.bkt"));
}

TEST(BrdfTable, RejectsEveryFlippedByte) {
    const std::string bytes = serialize_brdf_table(linear_table(small_grid()));
    for (size_t k = 0; k < bytes.size(); ++k) {
        std::string damaged = bytes;
        damaged[k] = char(damaged[k] ^ 0x10);
        ASSERT_FALSE(parse_brdf_table(damaged, "bad.bkt")) << "accepted a flip at byte " << k;
    }
}

TEST(BrdfTable, RejectsBadMagicVersionAndTrailingBytes) {
    std::string bytes = serialize_brdf_table(linear_table(small_grid()));
    std::string magic = bytes;
    magic[1] = 'X';
    expect_error_contains(parse_brdf_table(magic, "bad.bkt"), "magic");
    expect_error_contains(parse_brdf_table("hello world, not a table", "bad.bkt"), "magic");
    std::string version = bytes;
    version[8] = 3;
    auto v = parse_brdf_table(version, "bad.bkt");
    ASSERT_FALSE(v);
    EXPECT_EQ(v.error().code, ErrorCode::Unsupported);
    EXPECT_NE(v.error().message.find("reads versions 1 and 2"), std::string::npos) << v.error().message;
    expect_error_contains(parse_brdf_table(bytes + "x", "bad.bkt"), "unexpected bytes");
}

// Rebuilds a file around an edited header, with a valid checksum, so only the edit is wrong.
std::string with_header(const std::string& bytes, const std::function<void(nlohmann::json&)>& edit,
                        int64_t value_count_override = -1) {
    uint32_t len;
    std::memcpy(&len, bytes.data() + 12, 4);
    nlohmann::json header = nlohmann::json::parse(bytes.substr(16, len));
    edit(header);
    const std::string json = header.dump();
    std::string out = bytes.substr(0, 12);
    const uint32_t new_len = uint32_t(json.size());
    out.append(reinterpret_cast<const char*>(&new_len), 4);
    out += json;
    uint64_t count;
    std::memcpy(&count, bytes.data() + 16 + len, 8);
    if (value_count_override >= 0) count = uint64_t(value_count_override);
    out.append(reinterpret_cast<const char*>(&count), 8);
    out += bytes.substr(16 + len + 8, bytes.size() - (16 + len + 8) - 4);
    const uint32_t crc = uint32_t(::crc32(0, reinterpret_cast<const unsigned char*>(out.data()), unsigned(out.size())));
    out.append(reinterpret_cast<const char*>(&crc), 4);
    return out;
}

TEST(BrdfTable, RejectsHeaderSizeDisagreement) {
    const std::string bytes = serialize_brdf_table(linear_table(small_grid()));
    ASSERT_TRUE(parse_brdf_table(with_header(bytes, [](nlohmann::json&) {}), "good.bkt"));
    expect_error_contains(parse_brdf_table(with_header(bytes, [](nlohmann::json& h) {
                                               h["axes"]["phi"]["count"] = 5;
                                           }), "bad.bkt"),
                          "disagrees");
    expect_error_contains(parse_brdf_table(with_header(bytes, [](nlohmann::json& h) {
                                               h["axes"]["phi"]["count"] = 5;
                                           }, 5 * 7 * 5 * 3), "bad.bkt"),
                          "truncated");
    expect_error_contains(parse_brdf_table(with_header(bytes, [](nlohmann::json& h) {
                                               h["axes"].erase("vartheta");
                                           }), "bad.bkt"),
                          "vartheta");
    expect_error_contains(parse_brdf_table(with_header(bytes, [](nlohmann::json& h) {
                                               h["axes"]["sigma"]["warp"] = "cubic";
                                           }), "bad.bkt"),
                          "cubic");
}

TEST(BrdfTable, RejectsAbsurdDimensionsBeforeAllocating) {
    const std::string bytes = serialize_brdf_table(linear_table(small_grid()));
    // 4096³ × 3 floats would be 824 GB; the reader must refuse from the header alone.
    auto r = parse_brdf_table(with_header(bytes, [](nlohmann::json& h) {
                                  for (const char* a : {"sigma", "vartheta", "phi"}) h["axes"][a]["count"] = 4096;
                              }, int64_t(4096) * 4096 * 4096 * 3), "bad.bkt");
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::LimitExceeded) << r.error().message;
    auto huge_axis = parse_brdf_table(with_header(bytes, [](nlohmann::json& h) {
                                          h["axes"]["sigma"]["count"] = 1000000000;
                                      }), "bad.bkt");
    ASSERT_FALSE(huge_axis);
    EXPECT_EQ(huge_axis.error().code, ErrorCode::LimitExceeded);
}

TEST(BrdfTable, RejectsChecksumMismatchAndNaNValues) {
    const BrdfTable t = linear_table(small_grid());
    std::string bytes = serialize_brdf_table(t);
    std::string flipped = bytes;
    flipped[bytes.size() - 40] ^= 0x01;  // inside the values
    expect_error_contains(parse_brdf_table(flipped, "bad.bkt"), "checksum");
    // A NaN written with a valid checksum (a buggy writer) is still refused.
    std::string nan_file = bytes;
    const float nan = NAN;
    std::memcpy(nan_file.data() + bytes.size() - 8, &nan, 4);
    nan_file = with_header(nan_file, [](nlohmann::json&) {});
    expect_error_contains(parse_brdf_table(nan_file, "bad.bkt"), "finite");
}

// Regression (review while writing fuzz/fuzz_brdf_table.cpp): a header whose "format" is not a
// string made nlohmann's value() throw out of the parser; a byte-swapped version is named.
TEST(BrdfTable, RejectsNonStringFormatAndNamesBigEndianFiles) {
    const std::string bytes = serialize_brdf_table(linear_table(small_grid()));
    for (const nlohmann::json& format : {nlohmann::json(1), nlohmann::json::array(), nlohmann::json(nullptr)})
        expect_error_contains(parse_brdf_table(with_header(bytes, [&](nlohmann::json& h) { h["format"] = format; }),
                                               "bad.bkt"),
                              "'format'");
    std::string swapped = bytes;
    const uint32_t be_version = 0x01000000u;
    std::memcpy(swapped.data() + 8, &be_version, 4);
    auto r = parse_brdf_table(swapped, "bad.bkt");
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::Unsupported);
    EXPECT_NE(r.error().message.find("big-endian"), std::string::npos) << r.error().message;
    auto empty = parse_brdf_table(std::string_view(), "bad.bkt");  // a null data pointer
    ASSERT_FALSE(empty);
    EXPECT_NE(empty.error().message.find("empty"), std::string::npos) << empty.error().message;
}

// A Log table (format version 2) with offset 0 interpolates log f: at the nodes it is the node
// values, between two nodes along one axis the geometric mean, and a zero node is taken at the
// band's floor. With offset c it interpolates log(f + c).
TEST(BrdfTable, LogInterpolationIsGeometricBetweenNodes) {
    const TableGrid g = parse_table_grid("2x2x2").value();
    std::vector<float> v(8);
    // Node (iσ, iϑ, iφ): σ = 0 holds 4 (φ = 0) and 1 (φ = π); σ = π/2 holds 0 and 100.
    for (int is = 0; is < 2; ++is)
        for (int iv = 0; iv < 2; ++iv)
            for (int ip = 0; ip < 2; ++ip) v[size_t(g.node_id(is, iv, ip))] = is == 0 ? (ip ? 1.f : 4.f) : (ip ? 100.f : 0.f);
    const BrdfTable log = BrdfTable::create(g, {{"y", 0, 0.0}}, v, {}, TableInterpolation::Log).value();
    const BrdfTable lin = BrdfTable::create(g, {{"y", 0}}, v).value();
    const BrdfTable offset = BrdfTable::create(g, {{"y", 0, 1.0}}, v, {}, TableInterpolation::Log).value();
    EXPECT_NEAR(offset.eval({0, 1.0, kPi / 2}, 0), std::sqrt(5.0 * 2.0) - 1, 1e-5);  // exp(mean of log 5, log 2) − 1
    EXPECT_FLOAT_EQ(offset.eval({0, 1.0, kPi}, 0), 1.f);
    // Unset, the offset is the median node value (of 4, 4, 1, 1, 0, 0, 100, 100: the 5th smallest, 4).
    const BrdfTable median = BrdfTable::create(g, {{"y", 0}}, v, {}, TableInterpolation::Log).value();
    ASSERT_TRUE(median.bands()[0].log_offset);
    EXPECT_EQ(*median.bands()[0].log_offset, 4.0);
    EXPECT_FALSE(BrdfTable::create(g, {{"y", 0, -1.0}}, v, {}, TableInterpolation::Log));
    EXPECT_FALSE(BrdfTable::create(g, {{"y", 0, 1.0}}, v)) << "an offset on a linear table";
    // Values and offset near FLT_MAX: their sum overflows a float, the lookup stays finite.
    const float big = std::numeric_limits<float>::max();
    const BrdfTable huge =
        BrdfTable::create(g, {{"y", 0, double(big)}}, std::vector<float>(8, big), {}, TableInterpolation::Log).value();
    EXPECT_TRUE(std::isfinite(huge.eval({0.4, 1.0, 0.3}, 0)));
    EXPECT_EQ(log.interpolation(), TableInterpolation::Log);
    EXPECT_FLOAT_EQ(log.eval({0, 1.0, 0}, 0), 4.f);
    EXPECT_FLOAT_EQ(log.eval({0, 1.0, kPi}, 0), 1.f);
    EXPECT_NEAR(log.eval({0, 1.0, kPi / 2}, 0), 2.0, 1e-5);   // sqrt(4 · 1)
    EXPECT_NEAR(lin.eval({0, 1.0, kPi / 2}, 0), 2.5, 1e-5);   // (4 + 1) / 2
    // The zero node at (π/2, ·, 0) is taken at 1e-12 × 100: positive and finite beside it, and
    // the midpoint to its neighbour 100 is sqrt(1e-10 · 100) = 1e-4.
    EXPECT_NEAR(log.eval({kPi / 2, 1.0, kPi / 2}, 0), 1e-4, 1e-8);
    EXPECT_NEAR(log.eval({kPi / 2, 1.0, 0}, 0), 1e-10, 1e-14);
    EXPECT_EQ(log.values()[size_t(g.node_id(1, 0, 0))], 0.f) << "the stored value stays what was given";
    // TableCorners' weights give eval in log f.
    const SpecularCoordsd c{0.3, 2.0, 1.1};
    const TableCorners k = g.corners(c);
    double l = 0;
    for (int j = 0; j < 8; ++j)
        l += k.weight[size_t(j)] * std::log(std::max(1e-10, double(v[size_t(k.node[size_t(j)])])));
    EXPECT_NEAR(log.eval(c, 0), std::exp(l), 1e-5 * std::exp(l));
    l = 0;
    for (int j = 0; j < 8; ++j) l += k.weight[size_t(j)] * std::log(1 + double(v[size_t(k.node[size_t(j)])]));
    EXPECT_NEAR(offset.eval(c, 0), std::exp(l) - 1, 1e-5 * std::exp(l));
}

TEST(BrdfTable, LogTablesAreVersionTwoAndRoundTrip) {
    TableGrid g = parse_table_grid("fast").value();
    std::vector<float> v(size_t(g.node_count()) * 3);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-6, 3);
    for (float& x : v) x = float(std::pow(10.0, u(rng)));
    const BrdfTable t = BrdfTable::create(g, rgb_bands(), v, {{"source", "test"}}, TableInterpolation::Log).value();
    const std::string bytes = serialize_brdf_table(t);
    uint32_t version;
    std::memcpy(&version, bytes.data() + 8, 4);
    EXPECT_EQ(version, 2u);
    auto back = parse_brdf_table(bytes, "log.bkt");
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->interpolation(), TableInterpolation::Log);
    for (int b = 0; b < 3; ++b) EXPECT_EQ(back->bands()[size_t(b)].log_offset, t.bands()[size_t(b)].log_offset);
    // A version-2 band without its offset, or with a negative one, is refused.
    for (const nlohmann::json& bad : {nlohmann::json(nullptr), nlohmann::json(-0.5), nlohmann::json("1")}) {
        const std::string edited = with_header(bytes, [&](nlohmann::json& h) {
            if (bad.is_null())
                h["bands"][1].erase("log_offset");
            else
                h["bands"][1]["log_offset"] = bad;
        });
        expect_error_contains(parse_brdf_table(edited, "bad.bkt"), "'log_offset'");
    }
    std::uniform_real_distribution<double> a(0, 1);
    for (int n = 0; n < 200; ++n) {
        const SpecularCoordsd c{1.5 * a(rng), 3 * a(rng), 3 * a(rng)};
        EXPECT_EQ(back->eval(c, 1), t.eval(c, 1));
    }
    // A linear table stays version 1, byte for byte what it was.
    const std::string lin = serialize_brdf_table(linear_table(small_grid()));
    std::memcpy(&version, lin.data() + 8, 4);
    EXPECT_EQ(version, 1u);
    EXPECT_EQ(parse_brdf_table(lin, "lin.bkt")->interpolation(), TableInterpolation::Linear);
}

// The interpolation belongs to the version: a header naming another is refused, not read as
// whatever the reader implements; a version-2 header must say it.
TEST(BrdfTable, RefusesAnInterpolationItsVersionDoesNotDefine) {
    const std::string lin = serialize_brdf_table(linear_table(small_grid()));
    auto cubic = parse_brdf_table(with_header(lin, [](nlohmann::json& h) { h["interpolation"] = "tricubic"; }), "bad.bkt");
    ASSERT_FALSE(cubic);
    EXPECT_EQ(cubic.error().code, ErrorCode::Unsupported);
    expect_error_contains(cubic, "tricubic");
    auto not_string = parse_brdf_table(with_header(lin, [](nlohmann::json& h) { h["interpolation"] = 7; }), "bad.bkt");
    expect_error_contains(not_string, "'interpolation'");
    EXPECT_TRUE(parse_brdf_table(with_header(lin, [](nlohmann::json& h) { h.erase("interpolation"); }), "ok.bkt"))
        << "version 1 without the informative field reads as before";
    // Version 2 with version 1's interpolation, and version 2 without one.
    std::string v2 = lin;
    v2[8] = 2;
    v2 = with_header(v2, [](nlohmann::json&) {});
    auto wrong = parse_brdf_table(v2, "bad.bkt");
    ASSERT_FALSE(wrong);
    EXPECT_EQ(wrong.error().code, ErrorCode::Unsupported);
    expect_error_contains(wrong, "trilinear in log(f + log_offset)");
    expect_error_contains(parse_brdf_table(with_header(v2, [](nlohmann::json& h) { h.erase("interpolation"); }), "bad.bkt"),
                          "must declare its 'interpolation'");
    std::string swapped = lin;
    const uint32_t be_two = 0x02000000u;
    std::memcpy(swapped.data() + 8, &be_two, 4);
    expect_error_contains(parse_brdf_table(swapped, "bad.bkt"), "version 2 byte-swapped");
}

TEST(BrdfTable, ReportsMissingFile) {
    auto r = read_brdf_table("/nonexistent/brdfkit/bad.bkt");
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::NotFound);
    EXPECT_NE(r.error().message.find("bad.bkt"), std::string::npos);
}

}  // namespace
}  // namespace brdfkit
