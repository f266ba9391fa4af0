// corpus_gen — writes the seed corpora of every fuzz target (docs/fuzzing.md):
//   corpus_gen OUT_DIR SHARED_DATA_DIR
// OUT_DIR/<target>/ receives:
//   * pieces of the real files in SHARED_DATA_DIR (the Cornell and ALTA measurements cut to their
//     first rows at a line boundary, the HDRIs box-filtered down to small images and re-encoded),
//   * files written by our own writers: small tables, sample sets, plans, scenes, RGBE in both
//     encodings and several orientations, EXR in every compression, MERL patch inputs,
//   * the simulators' replies to the gonio and camera scripts, recorded through
//     RecordingTransport (device_fuzz.h), so they replay exactly through FuzzTransport.
// Every seed is checked to parse before it is written (a seed that fails would teach the fuzzer
// nothing about the accepting paths); exits non-zero if one does not.
#include <brdfkit/acquisition/camera_sim.h>
#include <brdfkit/acquisition/gonio_sim.h>
#include <brdfkit/acquisition/plan.h>
#include <brdfkit/acquisition/transport_sim.h>
#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/hdr_image.h>
#include <brdfkit/data_formats/measured_import.h>
#include <brdfkit/data_formats/merl.h>
#include <brdfkit/data_formats/sample_set.h>
#include <brdfkit/data_formats/scene.h>

#include "device_fuzz.h"
#include "scene_fixture.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <unistd.h>

using namespace brdfkit;
namespace fs = std::filesystem;

namespace {

fs::path g_out;
int g_failures = 0;
int g_written = 0;

void fail(const std::string& what) {
    std::fprintf(stderr, "corpus_gen: %s\n", what.c_str());
    ++g_failures;
}

void put(const std::string& target, const std::string& name, std::string_view bytes) {
    const fs::path dir = g_out / target;
    fs::create_directories(dir);
    std::ofstream f(dir / name, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), std::streamsize(bytes.size()));
    if (!f) fail("cannot write " + (dir / name).string());
    ++g_written;
}

template <typename R>
void expect_ok(const R& r, const std::string& what) {
    if (!r) fail(what + ": " + r.error().to_string());
}

// The first `rows` non-comment lines after `skip_lines` lines of header, cut at a line end.
std::string head_lines(const std::string& text, size_t lines) {
    size_t pos = 0;
    for (size_t i = 0; i < lines && pos < text.size(); ++i) {
        const size_t eol = text.find('\n', pos);
        if (eol == std::string::npos) return text;
        pos = eol + 1;
    }
    return text.substr(0, pos);
}

std::string read_or_empty(const fs::path& file) {
    auto bytes = read_file_bytes(file);
    if (!bytes) {
        fail(bytes.error().to_string());
        return {};
    }
    return *bytes;
}

// ---- BRDF tables -----------------------------------------------------------------------------

void tables() {
    auto table = [](TableGrid grid, std::vector<TableBand> bands, nlohmann::json meta, float base) {
        std::vector<float> v(size_t(grid.node_count()) * bands.size());
        for (size_t i = 0; i < v.size(); ++i) v[i] = base * float(1 + i % 5);
        return BrdfTable::create(grid, std::move(bands), std::move(v), std::move(meta));
    };
    const double half_pi = std::numbers::pi / 2, pi = std::numbers::pi;
    struct Case {
        const char* name;
        TableGrid grid;
        std::vector<TableBand> bands;
    } cases[] = {
        {"tiny_1band", {{2, half_pi}, {2, pi}, {2, pi}}, {{"y", 0}}},
        {"rgb_square", {{4, half_pi}, {5, pi, AxisWarp::Square}, {3, pi}}, rgb_bands()},
        {"spectral", {{3, half_pi}, {3, pi, AxisWarp::Square}, {2, pi}}, {{"450nm", 450}, {"550nm", 550}, {"650nm", 650}}},
    };
    for (auto& c : cases) {
        auto t = table(c.grid, c.bands, {{"fit", {{"preset", "fast"}, {"log_rmse", 0.05}}}}, 0.125f);
        expect_ok(t, c.name);
        if (t) put("brdf_table", std::string(c.name) + ".bkt", serialize_brdf_table(*t));
    }
    // An analytic paint tabulated on a small grid: realistic dynamic range (glossy peak).
    auto paint = make_analytic_brdf("ggx-glossy");
    expect_ok(paint, "ggx-glossy");
    if (paint) {
        const AnalyticBrdf& b = **paint;
        auto t = tabulate_function([&](const Vec3d& wi, const Vec3d& wo) { return b.eval(wi, wo); },
                                   TableGrid{{6, half_pi}, {8, pi, AxisWarp::Square}, {4, pi}});
        expect_ok(t, "tabulated ggx");
        if (t) put("brdf_table", "ggx_6x8x4.bkt", serialize_brdf_table(*t));
    }
}

// ---- sample sets and measured imports ----------------------------------------------------------

SampleSet small_sample_set(std::vector<Band> bands, bool unknown_u) {
    SampleSet set;
    set.metadata = {{"source", "corpus_gen"}, {"material", "grey"}};
    set.bands = std::move(bands);
    for (int i = 0; i < 6; ++i) {
        Sample s;
        s.index = i;
        s.theta_i_deg = 10.0 * i;
        s.phi_i_deg = 0;
        s.theta_o_deg = 45 - 5.0 * i;
        s.phi_o_deg = 180 - 30.0 * i;
        fill_specular_coords(s);
        for (size_t b = 0; b < set.bands.size(); ++b) {
            s.f.push_back(0.05 + 0.01 * double(b) + 1e-3 * i);
            s.u.push_back(unknown_u ? std::numeric_limits<double>::quiet_NaN() : 1e-4 * double(i + 1));
        }
        if (!unknown_u) {
            s.exposure_us = 1000.0 * (i + 1);
            s.t_s = 2.5 * i;
            s.saturated = i == 3;
        }
        set.samples.push_back(std::move(s));
    }
    return set;
}

void sample_sets(const fs::path& shared) {
    const std::vector<Band> rgb = {{"r", 0}, {"g", 0}, {"b", 0}};
    for (auto [name, set] : {std::pair{"rgb", small_sample_set(rgb, false)},
                             std::pair{"rgb_unknown_u", small_sample_set(rgb, true)},
                             std::pair{"spectral", small_sample_set({spectral_band(450), spectral_band(550.5)}, false)}}) {
        auto text = format_sample_set(set);
        expect_ok(text, name);
        if (!text) continue;
        put("sample_set", std::string(name) + ".samples.csv", *text);
        // A journal cut inside its last row: the torn-row path.
        put("sample_set", std::string(name) + "_torn.samples.csv", text->substr(0, text->size() - 7));
    }
    // A real measurement, imported and written as a sample set (first rows only).
    auto real = read_cornell_brdf(shared / "brdf/cornell_garnet_red.brdf");
    expect_ok(real, "cornell_garnet_red.brdf");
    if (real) {
        real->samples.resize(std::min<size_t>(real->samples.size(), 8));
        auto text = format_sample_set(*real);
        expect_ok(text, "cornell as sample set");
        if (text) put("sample_set", "cornell_garnet_red_head.samples.csv", *text);
    }

    // Cornell: the real files' first rows.
    for (const char* f : {"cornell_mystique.brdf", "cornell_garnet_red.brdf"}) {
        const std::string head = head_lines(read_or_empty(shared / "brdf" / f), 40);
        expect_ok(parse_cornell_brdf(head, f), std::string("head of ") + f);
        put("cornell", f, head);
    }
    const std::string tiny_cornell =
        "# generated by corpus_gen\n# num wls\n3\n# wls\n450 550 650\n"
        "# theta i, phi i, theta s, phi_s, spectrum\n"
        "0.1 0 0.2 3.14159 0.1 0.2 0.3\n0.7 0 0.7 3.0 1.5 1.6 1.7\n";
    expect_ok(parse_cornell_brdf(tiny_cornell, "tiny.brdf"), "tiny cornell");
    put("cornell", "tiny.brdf", tiny_cornell);

    // ALTA: the real files' first rows, and generated ones with every #VS and output kind.
    for (const char* f : {"alta_pink-felt-1d.alta", "alta_retro-3M-jaune.dat"}) {
        const std::string head = head_lines(read_or_empty(shared / "brdf" / f), 40);
        expect_ok(parse_alta(head, f), std::string("head of ") + f);
        put("alta", f, head);
    }
    const std::string alta_rgb_vs1 =
        "#DIM 3 3\n#VS 1\n#PARAM_IN ISOTROPIC_TL_TV_PROJ_DPHI\n#PARAM_OUT RGB_COLOR\n"
        "0.5 0.3 0.1 0.2 0.3 0.4 0.01 0.01 0.01\n0.2 -0.4 0.2 0.5 0.5 0.5 0.02 0.02 0.02\n";
    const std::string alta_xyz_vs2 =
        "#DIM 3 3\n#VS 2\n#PARAM_IN ISOTROPIC_TL_TV_PROJ_DPHI\n#PARAM_OUT XYZ_COLOR\n"
        "0.5 0.3 0.1 0.2 0.3 0.4 0.1 0.3 0.2 0.4 0.3 0.5\n";
    const std::string alta_costh =
        "#DIM 1 1\n#VS 0\n#PARAM_IN COS_TH\n#PARAM_OUT INV_STERADIAN\n1.0 3.5\n0.9 1.2\n0.5 0.3\n";
    for (auto [name, text] : {std::pair{"rgb_vs1.alta", alta_rgb_vs1}, std::pair{"xyz_vs2.alta", alta_xyz_vs2},
                              std::pair{"costh.alta", alta_costh}}) {
        expect_ok(parse_alta(text, name), name);
        put("alta", name, text);
    }

    // ASTM E1392: no real file in the shared data; generated in degrees (even length) and in
    // radians (odd length: fuzz_measured.cpp reads the parity as the angle unit).
    std::string astm_rgb =
        "SOURCE corpus_gen\nSAMPLE grey paint\nNUM_POINTS 3\nVARS theta_i,phi_i,theta_s,phi_s,R,G,B\n"
        "45,0,30,180,0.1,0.2,0.3\n45,0,-20,0,0.5,0.5,0.4\n60,0,60,180,2.5,2.4,2.2\n";
    if (astm_rgb.size() % 2) astm_rgb += "\n";
    std::string astm_spectral = "SAMPLE felt\nVARS theta_i,phi_i,theta_s,phi_s,450nm,550,650nm\n"
                                "0.5,0,0.3,3.1,0.1,0.2,0.3\n0.2,0,0.9,3.1,0.4,0.5,0.6\n";
    if (astm_spectral.size() % 2 == 0) astm_spectral += "\n";
    std::string astm_brdf = "VARS theta_i,phi_i,theta_s,phi_s,BRDF\n10,0,10,180,1.5\n";
    if (astm_brdf.size() % 2) astm_brdf += "\n";
    AstmOptions rad;
    rad.angle_unit = AngleUnit::Radians;
    expect_ok(parse_astm(astm_rgb, "rgb.astm"), "rgb.astm");
    expect_ok(parse_astm(astm_spectral, "spectral.astm", rad), "spectral.astm");
    expect_ok(parse_astm(astm_brdf, "brdf.astm"), "brdf.astm");
    put("astm", "rgb.astm", astm_rgb);
    put("astm", "spectral_radians.astm", astm_spectral);
    put("astm", "brdf.astm", astm_brdf);
}

// ---- MERL (patch-mode inputs of fuzz_merl.cpp) -------------------------------------------------

void merl_seeds() {
    auto patch = [](std::string& s, uint32_t slot, double v) {
        char b[12];
        std::memcpy(b, &slot, 4);
        std::memcpy(b + 4, &v, 8);
        s.append(b, 12);
    };
    std::string dims(12, '\0');
    const int32_t d[3] = {kMerlThetaH, kMerlThetaD, kMerlPhiD};
    std::memcpy(dims.data(), d, 12);
    std::string p = "\x01" + dims;
    for (uint32_t k = 0; k < 16; ++k) patch(p, k * 90001u, 1500.0 * (k + 1) / 16);
    patch(p, uint32_t(kMerlBins) + 5, 3.0);
    put("merl", "patched_values", p);
    put("merl", "all_unmeasured", "\x01" + dims);
    put("merl", "raw_header_only", "\x00" + dims);
    std::string wrong = dims;
    const int32_t w[3] = {180, 90, 90};
    std::memcpy(wrong.data(), w, 12);
    put("merl", "patched_wrong_dims", "\x01" + wrong);
}

// ---- HDR images ------------------------------------------------------------------------------

// Box filter down to `w`×`h` (the real panoramas are 1024×512).
HdrImage downsample(const HdrImage& src, int w, int h) {
    HdrImage out(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) {
                double sum = 0;
                int n = 0;
                for (int sy = y * src.height / h; sy < (y + 1) * src.height / h; ++sy)
                    for (int sx = x * src.width / w; sx < (x + 1) * src.width / w; ++sx, ++n)
                        sum += src.at(sx, sy, c);
                out.at(x, y, c) = float(n ? sum / n : 0);
            }
    return out;
}

void hdr_seeds(const fs::path& shared) {
    std::vector<HdrImage> small;
    for (const char* f : {"syferfontein_18d_clear_1k.hdr", "venice_sunset_1k.hdr"}) {
        auto img = read_rgbe(shared / "hdri" / f);
        expect_ok(img, f);
        if (img) small.push_back(downsample(*img, 32, 16));
    }
    if (small.empty()) return;
    // RGBE: new-style RLE (width ≥ 8), flat, and the other orientations by rewriting the
    // resolution line of a flat file (flat pixels are laid out the same for every orientation).
    for (size_t i = 0; i < small.size(); ++i) {
        for (auto enc : {RgbeEncoding::RunLength, RgbeEncoding::Flat}) {
            auto bytes = encode_rgbe(small[i], enc, "seed");
            expect_ok(bytes, "encode_rgbe");
            if (!bytes) continue;
            put("rgbe", "real" + std::to_string(i) + (enc == RgbeEncoding::Flat ? "_flat.hdr" : "_rle.hdr"), *bytes);
            if (enc == RgbeEncoding::Flat && i == 0) {
                const std::string line = "-Y 16 +X 32\n";
                const size_t at = bytes->find(line);
                for (const char* o : {"+Y 16 +X 32\n", "-Y 16 -X 32\n", "+X 32 -Y 16\n", "-X 32 +Y 16\n"}) {
                    std::string b = *bytes;
                    b.replace(at, line.size(), o);
                    expect_ok(parse_rgbe(b, "oriented"), std::string("orientation ") + o);
                    put("rgbe", std::string("oriented_") + std::to_string(o[0] == '+') + o[1] + ".hdr", b);
                }
            }
        }
    }
    // Old-style RLE: a pixel (1,1,1,n) repeats the previous one n times; and EXPOSURE lines.
    {
        std::string b = "#?RGBE\nEXPOSURE=0.5\nCOLORCORR=1 1.2 0.9\nFORMAT=32-bit_rle_rgbe\n\n-Y 2 +X 6\n";
        const unsigned char row[] = {200, 100, 50, 130, 1, 1, 1, 4, 10, 20, 30, 131};
        for (int y = 0; y < 2; ++y) b.append(reinterpret_cast<const char*>(row), sizeof row);
        expect_ok(parse_rgbe(b, "old-rle"), "old rle");
        put("rgbe", "old_rle_exposure.hdr", b);
    }
    // EXR: every compression, half and float, RGB and RGBA.
    const fs::path tmp = fs::temp_directory_path() / ("brdfkit-corpus-" + std::to_string(::getpid()) + ".exr");
    HdrImage rgba(16, 8, 4);
    for (int y = 0; y < 8; ++y)
        for (int x = 0; x < 16; ++x)
            for (int c = 0; c < 4; ++c) rgba.at(x, y, c) = c == 3 ? 1.0f : small[0].at(x * 2, y * 2, c);
    int n = 0;
    for (const char* comp : {"none", "rle", "zips", "zip", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab"})
        for (auto type : {ExrPixelType::Half, ExrPixelType::Float}) {
            ExrWriteOptions o;
            o.compression = comp;
            o.pixel_type = type;
            const HdrImage& img = (n++ % 3 == 0) ? rgba : small[size_t(n) % small.size()];
            auto w = write_exr(img, tmp, o);
            expect_ok(w, std::string("write_exr ") + comp);
            if (!w) continue;
            std::string bytes = read_or_empty(tmp);
            expect_ok(parse_exr(bytes, "seed.exr"), std::string("parse_exr ") + comp);
            put("exr", std::string(comp) + (type == ExrPixelType::Half ? "_half" : "_float") + ".exr", bytes);
        }
    std::error_code ec;
    fs::remove(tmp, ec);
}

// ---- scenes ----------------------------------------------------------------------------------

void scene_seeds() {
    const fs::path dir = fs::temp_directory_path() / ("brdfkit-corpus-scene-" + std::to_string(::getpid()));
    fuzz::write_scene_fixture(dir);
    const std::string scenes[] = {
        R"({"camera": {"position": [0, -6, 2], "target": [0, 0, 0.8], "hfov_deg": 40, "resolution": [64, 48], "exposure_ev": -1},
  "materials": {"white": {"type": "lambert", "albedo": 0.8}, "gloss": {"type": "ggx", "alpha": 0.05, "eta": 1.5, "tint": [1, 0.9, 0.8]},
                "paint": {"type": "analytic", "preset": "pearl-colorshift"}, "tab": {"type": "table", "file": "table.bkt"}},
  "objects": [{"type": "sphere", "center": [0, 0, 0.8], "radius": 0.8, "material": "gloss"},
              {"type": "box", "center": [-1.8, 0.6, 0.45], "size": [0.9, 0.9, 0.9], "material": "white", "rotate_deg": [0, 0, 30]},
              {"type": "torus", "center": [1.8, 0.4, 0.18], "major_radius": 0.5, "minor_radius": 0.18, "material": "tab"},
              {"type": "car", "name": "car", "center": [0, 3, 0], "material": "paint", "resolution": 16},
              {"type": "obj", "file": "mesh.obj", "normals": "smooth", "scale": [1, 2, 1], "material": "white"},
              {"type": "plane", "center": [0, 0, 0], "size": [40, 40], "material": "white"}],
  "environment": {"hdri": "sky.hdr", "rotation_deg": 90, "scale": 2,
                  "extract_sources": {"peak_factor": 20, "max_radius_deg": 3, "member_factor": 3, "sun_ratio": "fixed:4", "day_of_year": 100}},
  "lights": [{"type": "directional", "elevation_deg": 30, "azimuth_deg": 45, "irradiance": [1000, 900, 800], "angular_radius_deg": 0.265},
             {"type": "directional", "direction": [0, 1, 1], "irradiance": 5}],
  "render": {"spp": 4, "max_depth": 6, "rr_depth": 2, "seed": 7, "threads": 1}})",
        R"({"materials": {"m": {"type": "lambert", "albedo": [0.2, 0.3, 0.4]}},
  "objects": [{"type": "sphere", "material": "m"}], "environment": {"uniform": [1, 1, 1]},
  "render": {"time_s": 0.5}, "shadow_catcher": {"height": 0, "size": 10}})",
        R"({"camera": {"vfov_deg": 30, "resolution": [32, 32]}, "materials": {"m": {"type": "ggx", "alpha": 0.3}},
  "objects": [{"type": "plane", "size": [2, 2], "material": "m"}],
  "environment": {"hdri": "sky.hdr", "extract_sources": true},
  "backplate": {"file": "plate.hdr", "hfov_deg": 50, "yaw_deg": 10, "pitch_deg": -5, "roll_deg": 1, "scale": 2}})",
        R"({"materials": {"m": {"type": "lambert"}}, "objects": [{"type": "sphere", "material": "m"}],
  "environment": {"hdri": "sky.hdr"}, "backplate": {"file": "plate.hdr", "hfov_deg": 70, "align": true, "scale": "auto"}})",
    };
    int i = 0;
    for (const std::string& s : scenes) {
        expect_ok(parse_scene(s, dir, "seed.json"), "scene seed " + std::to_string(i));
        put("scene", "scene" + std::to_string(i++) + ".json", s);
    }
    std::error_code ec;
    fs::remove_all(dir, ec);
}

// ---- plans -----------------------------------------------------------------------------------

void plan_seeds() {
    const GonioKinematics kinematics{};
    const PlanMotion motion = default_plan_motion();
    int i = 0;
    for (PlanKind kind : {PlanKind::Uniform, PlanKind::MultiAngle, PlanKind::MirrorDense}) {
        PlanOptions o;
        o.kind = kind;
        o.n_sigma = 3;
        o.n_vartheta = 3;
        o.n_phi = 2;
        o.max_2opt_passes = 5;
        auto plan = make_plan(o, kinematics, motion);
        expect_ok(plan, std::string("plan ") + to_string(kind));
        if (!plan) continue;
        const std::string text = serialize_plan(*plan);
        expect_ok(parse_plan(text, "seed.plan", kinematics, motion), "parse plan seed");
        put("plan", std::string(to_string(kind)) + std::to_string(i++) + ".plan.csv", text);
    }
}

// ---- devices (recorded simulator replies) ------------------------------------------------------

void device_seeds() {
    {
        auto clock = std::make_shared<VirtualClock>();
        auto sim = std::make_shared<GonioSimulator>(clock, "GONIO-0001", 7);
        auto t = open_simulated_transport(sim);
        expect_ok(t, "gonio transport");
        if (t) {
            std::string rec;
            const int failed = fuzz::run_gonio_script(std::make_unique<fuzz::RecordingTransport>(std::move(*t), &rec),
                                                      [clock](int ms) { clock->advance_by(ms * 1e-3); });
            if (failed) fail(std::to_string(failed) + " calls of the gonio script failed on the simulator");
            put("gonio", "sim_script", rec);
            // The same replies cut short: every later read times out.
            put("gonio", "sim_script_half", rec.substr(0, rec.size() / 2));
        }
    }
    {
        auto clock = std::make_shared<VirtualClock>();
        auto sim = CameraSimulator::create(clock, "CAM-0001", 7, "analytic:lambert-grey");
        expect_ok(sim, "camera simulator");
        if (sim) {
            auto t = open_simulated_transport(*sim);
            expect_ok(t, "camera transport");
            if (t) {
                std::string rec;
                const int failed = fuzz::run_camera_script(std::make_unique<fuzz::RecordingTransport>(std::move(*t), &rec));
                if (failed) fail(std::to_string(failed) + " calls of the camera script failed on the simulator");
                put("camera", "sim_script", rec);
                put("camera", "sim_script_half", rec.substr(0, rec.size() / 2));
            }
        }
    }
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 3) {
        std::fprintf(stderr, "usage: corpus_gen OUT_DIR SHARED_DATA_DIR\n");
        return 2;
    }
    g_out = argv[1];
    const fs::path shared = argv[2];
    tables();
    sample_sets(shared);
    merl_seeds();
    hdr_seeds(shared);
    scene_seeds();
    plan_seeds();
    device_seeds();
    std::fprintf(stderr, "corpus_gen: %d seed files in %s, %d problems\n", g_written, g_out.c_str(), g_failures);
    return g_failures == 0 ? 0 : 1;
}
