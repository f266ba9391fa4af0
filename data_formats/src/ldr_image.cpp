// ldr_image.cpp — PNG/JPEG through OpenCV's imgcodecs, and the tone curve of ldr_image.h.
#include <brdfkit/data_formats/ldr_image.h>

#include <brdfkit/data_formats/file_io.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace brdfkit {

double tone_map_channel(double x, const ToneMapOptions& o) {
    if (!std::isfinite(x) || x <= 0) return 0;
    x *= std::exp2(o.exposure_ev);
    double y = o.curve == ToneCurve::Aces ? x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14) : x;
    if (!std::isfinite(y)) y = 1;  // x beyond double range after exposure
    y = std::clamp(y, 0.0, 1.0);
    // 1.055 · 1 − 0.055 is not exactly 1 in double: white is set explicitly.
    if (y >= 1) return 1;
    return y <= 0.0031308 ? 12.92 * y : 1.055 * std::pow(y, 1 / 2.4) - 0.055;
}

std::vector<uint8_t> tone_map_srgb8(const HdrImage& image, const ToneMapOptions& o) {
    std::vector<uint8_t> out(image.pixel_count() * 3);
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x)
            for (int c = 0; c < 3; ++c) {
                const double v = tone_map_channel(image.at(x, y, c), o);
                out[(size_t(y) * size_t(image.width) + size_t(x)) * 3 + size_t(c)] = uint8_t(std::lround(v * 255));
            }
    return out;
}

Result<void> write_png(std::span<const uint8_t> rgb, int width, int height, const std::filesystem::path& file) {
    if (width < 1 || height < 1 || rgb.size() != size_t(width) * size_t(height) * 3)
        return unexpected(ErrorCode::InvalidArgument, "cannot write " + file.string() + ": " + std::to_string(rgb.size()) +
                                                          " bytes are not a " + std::to_string(width) + "x" +
                                                          std::to_string(height) + " RGB image");
    std::vector<uchar> bytes;
    try {
        cv::Mat mat(height, width, CV_8UC3);
        for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x) {
                const uint8_t* p = &rgb[(size_t(y) * size_t(width) + size_t(x)) * 3];
                mat.at<cv::Vec3b>(y, x) = cv::Vec3b(p[2], p[1], p[0]);  // OpenCV stores BGR
            }
        if (!cv::imencode(".png", mat, bytes)) return unexpected(ErrorCode::Io, "cannot encode " + file.string() + " as PNG");
    } catch (const cv::Exception& e) {
        return unexpected(ErrorCode::Io, "cannot encode " + file.string() + ": OpenCV: " + e.what());
    }
    return write_file_atomic(file, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

Result<void> write_tonemapped_png(const HdrImage& image, const ToneMapOptions& o, const std::filesystem::path& file) {
    BRDFKIT_TRY(image.validate());
    return write_png(tone_map_srgb8(image, o), image.width, image.height, file);
}

Result<HdrImage> read_ldr_image(const std::filesystem::path& file) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) return unexpected(ErrorCode::NotFound, file.string() + ": no such file");
    // OpenCV refuses headers above its own cap (CV_IO_MAX_IMAGE_PIXELS, 2^30 pixels by default)
    // before allocating; ours (kMaxHdrPixels) is checked on what it decoded.
    cv::Mat img;
    try {
        img = cv::imread(file.string(), cv::IMREAD_COLOR | cv::IMREAD_ANYDEPTH);
    } catch (const cv::Exception& e) {
        return unexpected(ErrorCode::Malformed, file.string() + ": " + e.what());
    }
    if (img.empty()) return unexpected(ErrorCode::Malformed, file.string() + ": not a readable PNG or JPEG image");
    if (double(img.total()) > double(kMaxHdrPixels))
        return unexpected(ErrorCode::LimitExceeded, file.string() + ": " + std::to_string(img.cols) + "x" +
                                                        std::to_string(img.rows) + " is above the image size cap");
    const double full = img.depth() == CV_16U ? 65535.0 : 255.0;
    HdrImage out(img.cols, img.rows, 3);
    float lut[256];
    for (int i = 0; i < 256; ++i) {
        const double s = i / 255.0;
        lut[i] = float(s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4));
    }
    for (int y = 0; y < img.rows; ++y)
        for (int x = 0; x < img.cols; ++x)
            for (int c = 0; c < 3; ++c) {
                // OpenCV's channel order is BGR; the sRGB transfer curve is undone (IEC 61966-2-1).
                const int ch = 2 - c;
                if (img.depth() == CV_16U) {
                    const double s = img.at<cv::Vec3w>(y, x)[ch] / full;
                    out.at(x, y, c) = float(s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4));
                } else {
                    out.at(x, y, c) = lut[img.at<cv::Vec3b>(y, x)[ch]];
                }
            }
    return out;
}

Result<HdrImage> read_backplate(const std::filesystem::path& file) {
    const std::string ext = lower_extension(file);
    if (ext == "exr" || ext == "hdr" || ext == "pic") return read_hdr_image(file);
    if (ext == "png" || ext == "jpg" || ext == "jpeg") return read_ldr_image(file);
    return unexpected(ErrorCode::Unsupported,
                      file.string() + ": a backplate must be PNG, JPEG, EXR or Radiance HDR (got '" + file.extension().string() + "')");
}

}  // namespace brdfkit
