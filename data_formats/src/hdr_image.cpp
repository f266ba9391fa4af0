// hdr_image.cpp — HdrImage basics, format dispatch, luminance statistics and the equirect
// mapping. The codecs live in exr_io.cpp and rgbe_io.cpp.
#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/hdr_image.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace brdfkit {

const char* to_string(HdrFormat format) {
    switch (format) {
        case HdrFormat::Unknown: return "unknown";
        case HdrFormat::OpenExr: return "openexr";
        case HdrFormat::Radiance: return "radiance";
    }
    return "?";
}

std::string HdrSourceInfo::to_string() const {
    std::ostringstream os;
    os << brdfkit::to_string(format);
    if (!compression.empty()) os << " " << compression;
    if (!pixel_type.empty()) os << " " << pixel_type;
    if (format == HdrFormat::Radiance) {
        os << ", exposure " << exposure;
        if (color_correction[0] != 1 || color_correction[1] != 1 || color_correction[2] != 1)
            os << ", colorcorr " << color_correction[0] << " " << color_correction[1] << " "
               << color_correction[2];
        if (!orientation.empty()) os << ", '" << orientation << "'";
    }
    return os.str();
}

HdrImage::HdrImage(int width_, int height_, int channels_)
    : width(width_), height(height_), channels(channels_) {
    BRDFKIT_CHECK_MSG(width_ >= 1 && width_ <= kMaxHdrSide && height_ >= 1 && height_ <= kMaxHdrSide &&
                          int64_t(width_) * height_ <= kMaxHdrPixels,
                      "image size " << width_ << "x" << height_);
    BRDFKIT_CHECK_MSG(channels_ == 3 || channels_ == 4, "channels = " << channels_);
    pixels.assign(size_t(width_) * size_t(height_) * size_t(channels_), 0.0f);
}

Result<void> HdrImage::validate() const {
    if (width < 1 || height < 1 || width > kMaxHdrSide || height > kMaxHdrSide ||
        int64_t(width) * height > kMaxHdrPixels)
        return unexpected(ErrorCode::InvalidArgument,
                          str("image size ", width, "x", height, " is outside 1..", kMaxHdrSide,
                              " per side / ", kMaxHdrPixels, " pixels"));
    if (channels != 3 && channels != 4)
        return unexpected(ErrorCode::InvalidArgument,
                          str("image has ", channels, " channels; expected 3 (RGB) or 4 (RGBA)"));
    if (pixels.size() != pixel_count() * size_t(channels))
        return unexpected(ErrorCode::InvalidArgument,
                          str("image ", width, "x", height, "x", channels, " holds ", pixels.size(),
                              " floats, expected ", pixel_count() * size_t(channels)));
    return {};
}

std::string HdrImage::to_string() const {
    std::ostringstream os;
    os << width << "x" << height << (channels == 4 ? " RGBA" : " RGB");
    if (source.format != HdrFormat::Unknown) os << ", " << source.to_string();
    return os.str();
}

// ---- dispatch --------------------------------------------------------------------------------

namespace {

HdrFormat sniff(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    unsigned char magic[4] = {0, 0, 0, 0};
    in.read(reinterpret_cast<char*>(magic), 4);
    const auto got = in.gcount();
    if (got >= 4 && magic[0] == 0x76 && magic[1] == 0x2f && magic[2] == 0x31 && magic[3] == 0x01)
        return HdrFormat::OpenExr;
    if (got >= 2 && magic[0] == '#' && magic[1] == '?') return HdrFormat::Radiance;
    return HdrFormat::Unknown;
}

HdrFormat by_extension(const std::filesystem::path& file) {
    const std::string ext = lower_extension(file);
    if (ext == "exr") return HdrFormat::OpenExr;
    if (ext == "hdr" || ext == "pic" || ext == "rgbe") return HdrFormat::Radiance;
    return HdrFormat::Unknown;
}

}  // namespace

Result<HdrImage> read_hdr_image(const std::filesystem::path& file) {
    std::error_code ec;
    if (!std::filesystem::exists(file, ec))
        return unexpected(ErrorCode::NotFound, "cannot open '" + file.string() + "': no such file");
    HdrFormat format = sniff(file);
    if (format == HdrFormat::Unknown) format = by_extension(file);
    switch (format) {
        case HdrFormat::OpenExr: return read_exr(file);
        case HdrFormat::Radiance: return read_rgbe(file);
        case HdrFormat::Unknown: break;
    }
    return unexpected(ErrorCode::Unsupported,
                      "'" + file.string() +
                          "' is neither OpenEXR nor Radiance RGBE (no known magic, extension '" +
                          lower_extension(file) + "')");
}

Result<void> write_hdr_image(const HdrImage& image, const std::filesystem::path& file) {
    switch (by_extension(file)) {
        case HdrFormat::OpenExr: return write_exr(image, file);
        case HdrFormat::Radiance: return write_rgbe(image, file);
        case HdrFormat::Unknown: break;
    }
    return unexpected(ErrorCode::Unsupported,
                      "cannot write '" + file.string() + "': extension '" + lower_extension(file) +
                          "' is not .exr or .hdr");
}

// ---- statistics ------------------------------------------------------------------------------

std::string LuminanceStats::to_string() const {
    std::ostringstream os;
    os.precision(6);
    os << "Y min " << min << " max " << max << " (at " << max_x << "," << max_y << ") mean " << mean
       << " median " << median << ", " << finite << " finite, " << nonfinite << " non-finite, "
       << negative << " negative";
    return os.str();
}

LuminanceStats luminance_stats(const HdrImage& image) {
    LuminanceStats s;
    if (!image.validate()) return s;
    std::vector<double> ys;
    ys.reserve(image.pixel_count());
    double sum = 0;
    double lo = INFINITY, hi = -INFINITY;
    for (int y = 0; y < image.height; ++y) {
        for (int x = 0; x < image.width; ++x) {
            const float* p = &image.pixels[image.index(x, y, 0)];
            const double lum = rec709_luminance(double(p[0]), double(p[1]), double(p[2]));
            if (!std::isfinite(lum)) {
                ++s.nonfinite;
                continue;
            }
            if (lum < 0) ++s.negative;
            if (lum > hi) {
                hi = lum;
                s.max_x = x;
                s.max_y = y;
            }
            lo = std::min(lo, lum);
            sum += lum;
            ys.push_back(lum);
        }
    }
    s.finite = int64_t(ys.size());
    if (ys.empty()) return s;
    s.min = lo;
    s.max = hi;
    s.mean = sum / double(ys.size());
    const size_t mid = ys.size() / 2;
    std::nth_element(ys.begin(), ys.begin() + std::ptrdiff_t(mid), ys.end());
    s.median = ys[mid];
    if (ys.size() % 2 == 0) {
        // The lower middle is the largest element of the lower half.
        const double lower = *std::max_element(ys.begin(), ys.begin() + std::ptrdiff_t(mid));
        s.median = 0.5 * (lower + s.median);
    }
    return s;
}

// ---- equirectangular mapping -------------------------------------------------------------

Vec3d equirect_direction(double u, double v) {
    u -= std::floor(u);
    v = std::clamp(v, 0.0, 1.0);
    const double theta = kPi * v;
    const double phi = kPi - 2 * kPi * u;
    const double s = std::sin(theta);
    return {s * std::cos(phi), s * std::sin(phi), std::cos(theta)};
}

std::pair<double, double> equirect_uv(const Vec3d& dir) {
    const double rho = std::hypot(dir.x, dir.y);
    const double theta = std::atan2(rho, dir.z);  // no acos near the poles
    const double phi = rho > 0 ? std::atan2(dir.y, dir.x) : 0.0;  // (-pi, pi]
    double u = (kPi - phi) / (2 * kPi);                            // [0, 1)
    if (u >= 1) u -= 1;  // guards rounding at phi just above -pi
    return {u, theta / kPi};
}

double equirect_pixel_solid_angle(int row, int width, int height) {
    BRDFKIT_CHECK_MSG(width >= 1 && height >= 1 && row >= 0 && row < height,
                      "row " << row << " of " << width << "x" << height);
    // Rows mirror about the horizon; use the upper one so both are computed from small angles
    // (sin near pi loses relative precision) and are exactly equal.
    const int r = std::min(row, height - 1 - row);
    const double theta0 = kPi * r / height;
    const double theta1 = kPi * (r + 1) / height;
    // cos a - cos b = 2 sin((a+b)/2) sin((b-a)/2): no cancellation for thin rows near the poles.
    const double band = 2 * std::sin(0.5 * (theta0 + theta1)) * std::sin(0.5 * (theta1 - theta0));
    return 2 * kPi / width * band;
}

}  // namespace brdfkit
