// Bad input through the brdfkit binary (docs/fuzzing.md): `info FILE`, `convert IN OUT`,
// `render SCENE` and `plan --kind file --from PLAN` on truncated, oversized, NaN-laden and garbage
// files must exit with code 1 (a runtime error, never a crash or a usage error), print one line
// that names the file, write no output file, and stay below a peak-RSS bound: a header that
// claims 1e9 × 1e9 pixels or 1e12 table nodes must not make the process allocate for it.
//
// Peak RSS is measured with getrusage(RUSAGE_CHILDREN) in a forked helper that runs the command
// (so each measurement sees only its own child, not the largest of all earlier ones).
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/hdr_image.h>

#include "cli_run.h"
#include "test_util.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <numbers>

namespace brdfkit {
namespace {

using test::quoted;
using test::RunResult;

// The stated cap (docs/fuzzing.md): a bad file never makes the CLI's peak RSS exceed this. It is
// the process's own footprint (libraries, Embree/TBB/OpenCV at start-up, under ASan its shadow
// and quarantine) plus the readers' 64 MiB header budget, far below what any of these headers
// claims (1e9 × 1e9 pixels are 1.2e19 bytes; 1e12 table values 4 TB).
constexpr long kMaxPeakRssMiB = 400;

struct Measured {
    RunResult result;
    long peak_rss_kib = -1;
};

Measured run_measured(const test::TempDir& dir, const std::string& args) {
    int fds[2];
    EXPECT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::close(fds[0]);
        const RunResult r = test::run_cli(dir, args);
        rusage ru{};
        ::getrusage(RUSAGE_CHILDREN, &ru);
        const long out[2] = {long(r.exit_code), long(ru.ru_maxrss)};
        const ssize_t n = ::write(fds[1], out, sizeof out);
        ::_exit(n == ssize_t(sizeof out) ? 0 : 1);
    }
    ::close(fds[1]);
    long in[2] = {-1, -1};
    const ssize_t n = ::read(fds[0], in, sizeof in);
    ::close(fds[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    Measured m;
    EXPECT_EQ(n, ssize_t(sizeof in));
    m.result.exit_code = int(in[0]);
    m.result.out = test::read_bytes(dir / "stdout.txt");
    m.result.err = test::read_bytes(dir / "stderr.txt");
    m.peak_rss_kib = in[1];
    return m;
}

std::string table_bytes() {
    const double pi = std::numbers::pi;
    const TableGrid grid{{4, pi / 2}, {5, pi, AxisWarp::Square}, {3, pi}};
    std::vector<float> v(size_t(grid.node_count()) * 3, 0.2f);
    return serialize_brdf_table(BrdfTable::create(grid, rgb_bands(), std::move(v)).value());
}

// A table whose header claims 4096³ nodes × 3 bands (2e11 values) and a count to match.
std::string huge_table() {
    std::string b = table_bytes();
    uint32_t hlen;
    std::memcpy(&hlen, b.data() + 12, 4);
    nlohmann::json h = nlohmann::json::parse(b.substr(16, hlen));
    for (const char* a : {"sigma", "vartheta", "phi"}) h["axes"][a]["count"] = 4096;
    const std::string hs = h.dump();
    std::string out = b.substr(0, 12);
    const uint32_t n = uint32_t(hs.size());
    out.append(reinterpret_cast<const char*>(&n), 4);
    out += hs;
    const uint64_t count = uint64_t(4096) * 4096 * 4096 * 3;
    out.append(reinterpret_cast<const char*>(&count), 8);
    out += std::string(64, '\0');
    return out;
}

// A valid small EXR whose display and data windows are rewritten to (0,0)-(max,max).
std::string exr_with_windows(const test::TempDir& dir, int32_t max) {
    HdrImage img(16, 8);
    for (float& p : img.pixels) p = 0.5f;
    EXPECT_TRUE(write_exr(img, dir / "small.exr", {ExrPixelType::Half, "zip"}));
    std::string b = test::read_bytes(dir / "small.exr");
    for (const char* a : {"displayWindow", "dataWindow"}) {
        const std::string key = std::string(a) + '\0' + "box2i" + '\0';
        const size_t at = b.find(key);
        EXPECT_NE(at, std::string::npos);
        std::memcpy(b.data() + at + key.size() + 4 + 8, &max, 4);
        std::memcpy(b.data() + at + key.size() + 4 + 12, &max, 4);
    }
    return b;
}

std::string merl_header(int32_t a, int32_t b, int32_t c) {
    std::string s(4096, '\0');
    const int32_t d[3] = {a, b, c};
    std::memcpy(s.data(), d, 12);
    return s;
}

struct CliCase {
    std::string what;
    std::string file;   // written into the test folder
    std::string bytes;
    std::string command;  // with FILE for the file's quoted path and DIR for the folder
    std::string names{};  // the bad file the error must name, if not `file` (a scene's table)
};

std::string substitute(std::string s, const std::string& from, const std::string& to) {
    for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) s.replace(at, from.size(), to);
    return s;
}

TEST(BadInputCli, InfoConvertRenderAndPlanExitOneNamingTheFileWithBoundedMemory) {
    test::TempDir dir;
    const std::string rgbe_huge = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1000000000 +X 1000000000\n" + std::string(64, '\x02');
    const std::string table = table_bytes();
    const std::string scene_prefix =
        R"({"materials": {"m": {"type": "table", "file": "truncated.bkt"}}, "objects": [{"type": "sphere", "material": "m"}],)";
    test::write_bytes(dir / "truncated.bkt", table.substr(0, table.size() / 2));
    test::write_bytes(dir / "huge_window.exr", exr_with_windows(dir, 999999999));
    const std::vector<CliCase> cases = {
        {"info: table truncated", "truncated.bkt", table.substr(0, table.size() / 2), "info FILE"},
        {"info: table claiming 2e11 values", "huge.bkt", huge_table(), "info FILE"},
        {"info: RGBE 1e9 x 1e9", "huge.hdr", rgbe_huge, "info FILE"},
        {"info: EXR windows 1e9 x 1e9", "huge_window.exr", exr_with_windows(dir, 999999999), "info FILE"},
        {"info: EXR 16384 x 16384 in a tiny file", "big_window.exr", exr_with_windows(dir, 16383), "info FILE"},
        {"info: MERL with huge dimensions", "huge.binary", merl_header(90000, 90000, 180000), "info FILE"},
        {"info: MERL truncated", "short.binary", merl_header(90, 90, 180), "info FILE"},
        {"info: sample set with NaN", "nan.samples.csv",
         "# brdfkit-samples v1 {\"units\":\"1/sr\",\"bands\":[{\"name\":\"y\",\"center_nm\":0}]}\n"
         "index,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi,f_y,u_y,exposure_us,saturated,t_s\n"
         "0,10,0,10,180,10,0,0,nan,,,0,\n1,20,0,20,180,20,0,0,0.5,,,0,\n",
         "info FILE"},
        {"info: Cornell claiming 1e9 bands", "huge.brdf", "# num wls\n1000000000\n# wls\n400 500\n", "info FILE"},
        {"info: ALTA claiming 1e9 outputs", "huge.alta", "#DIM 3 1000000000\n#VS 0\n#PARAM_IN ISOTROPIC_TL_TV_PROJ_DPHI\n"
                                                       "#PARAM_OUT INV_STERADIAN\n0.1 0.2 0.3 0.4\n", "info FILE"},
        {"info: ASTM with Inf", "inf.astm", "VARS theta_i,phi_i,theta_s,phi_s,BRDF\n10,0,10,180,inf\n", "info FILE"},
        {"info: garbage .bkt", "garbage.bkt", std::string(4096, '\xa5'), "info FILE"},
        {"convert: truncated MERL to a table", "short2.binary", merl_header(90, 90, 180), "convert FILE DIR/out.bkt"},
        {"convert: RGBE 1e9 x 1e9 to EXR", "huge2.hdr", rgbe_huge, "convert FILE DIR/out.exr"},
        {"convert: Cornell with NaN to a sample set", "nan.brdf",
         "# num wls\n2\n# wls\n400 500\n0.1 0 0.2 3.1 nan 0.5\n", "convert FILE DIR/out.samples.csv"},
        {"render: a scene whose table is truncated", "truncated_table.json",
         scene_prefix + R"("environment": {"uniform": [1, 1, 1]}, "camera": {"resolution": [16, 16]}, "render": {"spp": 1}})",
         "render FILE --out DIR/out.exr", "truncated.bkt"},
        {"render: a scene asking for 1e9 x 1e9 pixels", "huge_scene.json",
         R"({"materials": {"m": {"type": "lambert"}}, "objects": [{"type": "sphere", "material": "m"}],
             "camera": {"resolution": [1000000000, 1000000000]}})",
         "render FILE --out DIR/out.exr"},
        {"render: a scene whose HDRI claims 1e9 x 1e9", "huge_hdri.json",
         R"({"materials": {"m": {"type": "lambert"}}, "objects": [{"type": "sphere", "material": "m"}],
             "environment": {"hdri": "huge_window.exr"}, "camera": {"resolution": [16, 16]}, "render": {"spp": 1}})",
         "render FILE --out DIR/out.exr", "huge_window.exr"},
        {"render: truncated scene JSON", "cut.json", R"({"materials": {"m": {"type": "lamb)", "render FILE --out DIR/out.exr"},
        {"plan: a plan file with garbage rows", "bad.plan.csv",
         "# brdfkit-plan v1 {\"kind\":\"file\",\"positions\":2}\n"
         "index,label,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi,light,detector,tilt,rotation,move_s\n"
         "0,a,nan,0,0,0,0,0,0,0,0,0,0,0\n",
         "plan --kind file --from FILE --out DIR/out.plan.csv"},
        {"plan: a plan header claiming 1e12 positions", "huge.plan.csv",
         "# brdfkit-plan v1 {\"kind\":\"file\",\"positions\":1000000000000}\n"
         "index,label,theta_i,phi_i,theta_o,phi_o,sigma,vartheta,phi,light,detector,tilt,rotation,move_s\n",
         "plan --kind file --from FILE --out DIR/out.plan.csv"},
    };
    long worst_kib = 0;
    for (const CliCase& c : cases) {
        SCOPED_TRACE(c.what);
        const auto file = dir / c.file;
        if (!std::filesystem::exists(file)) test::write_bytes(file, c.bytes);
        for (const char* out : {"out.bkt", "out.exr", "out.samples.csv", "out.plan.csv"})
            std::filesystem::remove(dir / out);
        const std::string args = substitute(substitute(c.command, "FILE", quoted(file)), "DIR", dir.path().string());
        const Measured m = run_measured(dir, args);
        const RunResult& r = m.result;
        std::printf("%-48s exit %d, peak RSS %6.1f MiB: %s", c.what.c_str(), r.exit_code, double(m.peak_rss_kib) / 1024,
                    r.err.c_str());
        EXPECT_EQ(r.exit_code, 1) << r.err;
        const std::string& named = c.names.empty() ? c.file : c.names;
        EXPECT_NE(r.err.find(named), std::string::npos) << "the error does not name " << named << ": " << r.err;
        // One error line, and it is the last thing printed (progress lines of the stages that
        // ran before the failure, e.g. "loading scene: 14%", may precede it).
        size_t error_lines = 0;
        for (size_t at = r.err.find("brdfkit: error:"); at != std::string::npos; at = r.err.find("brdfkit: error:", at + 1))
            ++error_lines;
        EXPECT_EQ(error_lines, 1u) << "one error line: " << r.err;
        const size_t last_line = r.err.rfind('\n', r.err.size() >= 2 ? r.err.size() - 2 : 0);
        EXPECT_NE(r.err.find("brdfkit: error:", last_line == std::string::npos ? 0 : last_line), std::string::npos)
            << "the error is not the last line: " << r.err;
        for (const char* out : {"out.bkt", "out.exr", "out.samples.csv", "out.plan.csv"})
            EXPECT_FALSE(std::filesystem::exists(dir / out)) << out << " written despite the error";
        EXPECT_GT(m.peak_rss_kib, 0);
        EXPECT_LT(m.peak_rss_kib, kMaxPeakRssMiB * 1024) << "peak RSS " << m.peak_rss_kib / 1024 << " MiB";
        worst_kib = std::max(worst_kib, m.peak_rss_kib);
    }
    std::printf("largest peak RSS over %zu bad inputs: %.1f MiB (bound %ld MiB)\n", cases.size(), double(worst_kib) / 1024,
                kMaxPeakRssMiB);
}

}  // namespace
}  // namespace brdfkit
