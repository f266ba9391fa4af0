#include <brdfkit/data_formats/brdf_source.h>

#include <brdfkit/core/analytic_brdf.h>
#include <brdfkit/core/coords.h>
#include <brdfkit/data_formats/brdf_table.h>
#include <brdfkit/data_formats/file_io.h>

namespace brdfkit {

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
        float v[kMaxTableBands];  // no allocation per evaluation
        const size_t n = size_t(table_.band_count());
        table_.eval(to_specular(wi, wo), std::span<float>(v, n));
        for (size_t b = 0; b < n; ++b) out[b] = v[b];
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

}  // namespace brdfkit
