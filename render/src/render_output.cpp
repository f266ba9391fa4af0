// render_output.cpp — EXR with render metadata (OpenEXR directly: hdr_image.h's writer has no
// attributes) and the tone-mapped PNG (OpenCV's encoder).
#include <brdfkit/render/render_output.h>

#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/file_io.h>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <unistd.h>

namespace brdfkit {

namespace {
const char* const kPrefix = "brdfkit:";
}

Result<void> write_render_exr(const HdrImage& image, const RenderMetadata& m, const std::filesystem::path& file) {
    BRDFKIT_TRY(image.validate());
    // OpenEXR writes to a path; a temporary beside the target, renamed over it, keeps the write
    // atomic as write_file_atomic does for the other formats.
    const std::filesystem::path tmp = file.string() + str(".tmp", ::getpid());
    try {
        Imf::Header header(image.width, image.height);
        header.compression() = Imf::ZIP_COMPRESSION;
        header.insert("software", Imf::StringAttribute("brdfkit"));
        auto put = [&](const char* key, const std::string& value) {
            header.insert(std::string(kPrefix) + key, Imf::StringAttribute(value));
        };
        put("spp", std::to_string(m.spp));
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.3f", m.seconds);
        put("time_s", buf);
        put("seed", std::to_string(m.seed));
        put("scene_hash", m.scene_hash);
        put("scene", m.scene_file);
        put("threads", std::to_string(m.threads));
        put("ranks", std::to_string(m.ranks));
        put("max_depth", std::to_string(m.max_depth));
        put("strategy", m.strategy);
        const char* const names[3] = {"R", "G", "B"};
        for (const char* n : names) header.channels().insert(n, Imf::Channel(Imf::FLOAT));
        Imf::FrameBuffer fb;
        char* base = reinterpret_cast<char*>(const_cast<float*>(image.pixels.data()));
        const size_t stride = sizeof(float) * size_t(image.channels);
        for (int c = 0; c < 3; ++c)
            fb.insert(names[c], Imf::Slice(Imf::FLOAT, base + sizeof(float) * size_t(c), stride, stride * size_t(image.width)));
        {
            Imf::OutputFile out(tmp.string().c_str(), header);
            out.setFrameBuffer(fb);
            out.writePixels(image.height);
        }
    } catch (const std::exception& e) {
        std::error_code ec;
        std::filesystem::remove(tmp, ec);
        return unexpected(ErrorCode::Io, "cannot write " + file.string() + ": OpenEXR: " + e.what());
    }
    std::error_code ec;
    std::filesystem::rename(tmp, file, ec);
    if (ec) {
        std::filesystem::remove(tmp, ec);
        return unexpected(ErrorCode::Io, "cannot write " + file.string() + ": " + ec.message());
    }
    return {};
}

Result<std::vector<std::pair<std::string, std::string>>> read_render_exr_metadata(const std::filesystem::path& file) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(file, ec)) return unexpected(ErrorCode::NotFound, file.string() + ": no such file");
    try {
        Imf::InputFile in(file.string().c_str());
        std::vector<std::pair<std::string, std::string>> out;
        const std::string prefix = kPrefix;
        for (auto it = in.header().begin(); it != in.header().end(); ++it) {
            const std::string name = it.name();
            if (name.rfind(prefix, 0) != 0) continue;
            if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute()))
                out.emplace_back(name.substr(prefix.size()), s->value());
        }
        return out;
    } catch (const std::exception& e) {
        return unexpected(ErrorCode::Malformed, file.string() + ": OpenEXR: " + e.what());
    }
}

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

Result<void> write_tonemapped_png(const HdrImage& image, const ToneMapOptions& o, const std::filesystem::path& file) {
    BRDFKIT_TRY(image.validate());
    std::vector<uint8_t> rgb = tone_map_srgb8(image, o);
    cv::Mat mat(image.height, image.width, CV_8UC3);
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            const uint8_t* p = &rgb[(size_t(y) * size_t(image.width) + size_t(x)) * 3];
            mat.at<cv::Vec3b>(y, x) = cv::Vec3b(p[2], p[1], p[0]);  // OpenCV stores BGR
        }
    std::vector<uchar> bytes;
    try {
        if (!cv::imencode(".png", mat, bytes)) return unexpected(ErrorCode::Io, "cannot encode " + file.string() + " as PNG");
    } catch (const cv::Exception& e) {
        return unexpected(ErrorCode::Io, "cannot encode " + file.string() + ": OpenCV: " + e.what());
    }
    return write_file_atomic(file, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace brdfkit
