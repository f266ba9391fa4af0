#include "cli_util.h"

#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>

namespace brdfkit::cli {

int fail(const Error& error) { return fail(error.message); }

int fail(const std::string& message) {
    std::fprintf(stderr, "brdfkit: error: %s\n", message.c_str());
    return kExitRuntimeError;
}

ProgressCallback progress_bar() {
    const bool tty = ::isatty(STDERR_FILENO) != 0;
    auto last_decile = std::make_shared<int64_t>(-1);
    auto start = std::make_shared<std::chrono::steady_clock::time_point>(std::chrono::steady_clock::now());
    return [tty, last_decile, start](const Progress& p) {
        if (p.total <= 0) return;
        const double frac = double(p.done) / double(p.total);
        const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - *start).count();
        const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
        if (tty) {
            const int width = 30, filled = int(frac * width);
            std::fprintf(stderr, "\r%.*s [%-*s] %3d%% eta %.0fs", int(p.stage.size()), p.stage.data(), width,
                         std::string(size_t(filled), '#').c_str(), int(frac * 100), eta);
            if (p.done >= p.total) std::fprintf(stderr, "\n");
        } else {
            const int64_t decile = int64_t(frac * 10);
            if (decile == *last_decile) return;
            *last_decile = decile;
            std::fprintf(stderr, "%.*s: %d%% (eta %.0fs)\n", int(p.stage.size()), p.stage.data(),
                         int(frac * 100), eta);
        }
        std::fflush(stderr);
    };
}

namespace {

class AnalyticSource : public BrdfSource {
  public:
    explicit AnalyticSource(std::unique_ptr<AnalyticBrdf> brdf) : brdf_(std::move(brdf)) {}
    std::vector<std::string> band_names() const override { return {"r", "g", "b"}; }
    void eval(const Vec3d& wi, const Vec3d& wo, std::span<double> out) const override {
        const Rgb v = brdf_->eval(wi, wo);
        out[0] = v.r, out[1] = v.g, out[2] = v.b;
    }
    std::string describe() const override { return "analytic " + brdf_->to_string(); }

  private:
    std::unique_ptr<AnalyticBrdf> brdf_;
};

class TableSource : public BrdfSource {
  public:
    explicit TableSource(BrdfTable table) : table_(std::move(table)) {}
    std::vector<std::string> band_names() const override {
        std::vector<std::string> names;
        for (const TableBand& b : table_.bands()) names.push_back(b.name);
        return names;
    }
    void eval(const Vec3d& wi, const Vec3d& wo, std::span<double> out) const override {
        std::vector<float> v(size_t(table_.band_count()));
        table_.eval(to_specular(wi, wo), v);
        for (size_t b = 0; b < v.size(); ++b) out[b] = v[b];
    }
    std::string describe() const override { return table_.to_string(); }

  private:
    BrdfTable table_;
};

class MerlSource : public BrdfSource {
  public:
    MerlSource(MerlBrdf merl, MerlPositions positions) : merl_(std::move(merl)), positions_(positions) {}
    std::vector<std::string> band_names() const override { return {"r", "g", "b"}; }
    void eval(const Vec3d& wi, const Vec3d& wo, std::span<double> out) const override {
        const Rgb v = merl_.eval(wi, wo, positions_);
        out[0] = v.r, out[1] = v.g, out[2] = v.b;
    }
    std::string describe() const override {
        return std::string("MERL 90x90x180, bin positions ") + to_string(positions_);
    }

  private:
    MerlBrdf merl_;
    MerlPositions positions_;
};

}  // namespace

Result<std::unique_ptr<BrdfSource>> open_brdf_source(const std::string& spec, MerlPositions positions) {
    constexpr std::string_view kAnalytic = "analytic:";
    if (spec.rfind(kAnalytic, 0) == 0) {
        auto brdf = make_analytic_brdf(std::string_view(spec).substr(kAnalytic.size()));
        if (!brdf) return brdf.error();
        return std::unique_ptr<BrdfSource>(new AnalyticSource(std::move(*brdf)));
    }
    auto bytes = read_file_bytes(spec, uint64_t(kMaxTableValues) * 4 + (32u << 20));
    if (!bytes) return bytes.error();
    if (looks_like_brdf_table(*bytes)) {
        auto table = parse_brdf_table(*bytes, spec);
        if (!table) return table.error();
        return std::unique_ptr<BrdfSource>(new TableSource(std::move(*table)));
    }
    if (looks_like_merl(*bytes) || lower_extension(spec) == "binary") {
        auto merl = parse_merl(*bytes, spec);
        if (!merl) return merl.error();
        return std::unique_ptr<BrdfSource>(new MerlSource(std::move(*merl), positions));
    }
    return unexpected(ErrorCode::Unsupported,
                      spec + ": not a BRDF this command evaluates (a .bkt table, a MERL .binary file, or "
                             "analytic:NAME)");
}

std::filesystem::path shared_data_dir() {
    if (const char* env = std::getenv("BRDFKIT_SHARED_DATA")) return env;
    std::error_code ec;
    if (std::filesystem::is_directory("../shared/data", ec)) return std::filesystem::absolute("../shared/data");
    // The binary lives in <checkout>/build*/cli/brdfkit.
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const std::filesystem::path beside = exe.parent_path().parent_path().parent_path().parent_path() / "shared" / "data";
        if (std::filesystem::is_directory(beside, ec)) return beside;
    }
    return "../shared/data";
}

}  // namespace brdfkit::cli
