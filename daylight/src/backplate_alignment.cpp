// backplate_alignment.cpp — the backplate camera, equirect reprojection and the feature-based
// alignment of a backplate against its HDRI (backplate_alignment.h).
#include <brdfkit/core/angles.h>
#include <brdfkit/core/check.h>
#include <brdfkit/core/color.h>
#include <brdfkit/core/log.h>
#include <brdfkit/daylight/backplate_alignment.h>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

namespace brdfkit {
namespace {

const Logger kLog("daylight");

// The orientation's axes as the columns of a proper rotation: (−right, up, forward) is
// right-handed (right × up = −forward, since image y grows downward but `up` points up).
struct Rotation {
    double m[3][3];  // world = m · camera', camera' = (−x, y, z)
};

Rotation rotation_of(const CameraOrientation& o) {
    Rotation r;
    const Vec3d cols[3] = {-o.right, o.up, o.forward};
    for (int c = 0; c < 3; ++c)
        for (int i = 0; i < 3; ++i) r.m[i][c] = cols[c][i];
    return r;
}

CameraOrientation orientation_of(const Rotation& r) {
    CameraOrientation o;
    o.right = -Vec3d(r.m[0][0], r.m[1][0], r.m[2][0]);
    o.up = {r.m[0][1], r.m[1][1], r.m[2][1]};
    o.forward = {r.m[0][2], r.m[1][2], r.m[2][2]};
    return o;
}

Vec3d to_proper(const Vec3d& c) { return {-c.x, c.y, c.z}; }

Vec3d apply(const Rotation& r, const Vec3d& v) {
    return {r.m[0][0] * v.x + r.m[0][1] * v.y + r.m[0][2] * v.z, r.m[1][0] * v.x + r.m[1][1] * v.y + r.m[1][2] * v.z,
            r.m[2][0] * v.x + r.m[2][1] * v.y + r.m[2][2] * v.z};
}

// Kabsch: the proper rotation R minimising Σ |w_i − R c_i|² (c in the proper camera frame).
// Exact for two non-parallel pairs already; the SVD's sign correction keeps det R = +1.
Rotation kabsch(const std::vector<Vec3d>& c, const std::vector<Vec3d>& w, const std::vector<int>& use) {
    cv::Matx33d h = cv::Matx33d::zeros();
    for (int i : use)
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) h(a, b) += c[size_t(i)][a] * w[size_t(i)][b];
    cv::Matx33d u, vt;
    cv::Matx31d s;
    cv::SVD::compute(h, s, u, vt);
    const cv::Matx33d v = vt.t(), ut = u.t();
    const double d = cv::determinant(v * ut) < 0 ? -1.0 : 1.0;
    const cv::Matx33d r = v * cv::Matx33d(1, 0, 0, 0, 1, 0, 0, 0, d) * ut;
    Rotation out;
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) out.m[a][b] = r(a, b);
    return out;
}

double angle_deg(const Vec3d& a, const Vec3d& b) { return angle_between(a, b) / kRadPerDeg; }

// Log luminance stretched between its own percentiles to 8 bits: the matcher sees structure,
// not exposure. Non-finite and non-positive pixels become the darkest level.
cv::Mat to_feature_gray(const cv::Mat& rgb32) {
    cv::Mat log_y(rgb32.rows, rgb32.cols, CV_32F);
    std::vector<float> values;
    values.reserve(size_t(rgb32.total()));
    for (int y = 0; y < rgb32.rows; ++y)
        for (int x = 0; x < rgb32.cols; ++x) {
            const cv::Vec3f p = rgb32.at<cv::Vec3f>(y, x);
            const double lum = rec709_luminance(p[0], p[1], p[2]);
            const float l = std::isfinite(lum) && lum > 0 ? float(std::log(lum)) : -std::numeric_limits<float>::infinity();
            log_y.at<float>(y, x) = l;
            if (std::isfinite(l)) values.push_back(l);
        }
    cv::Mat gray(rgb32.rows, rgb32.cols, CV_8U, cv::Scalar(0));
    if (values.size() < 16) return gray;
    auto percentile = [&](double p) {
        const size_t k = std::min(values.size() - 1, size_t(p * double(values.size() - 1)));
        std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(k), values.end());
        return values[k];
    };
    const float lo = percentile(0.01), hi = percentile(0.995);
    const float scale = hi > lo ? 255.0f / (hi - lo) : 0.0f;
    for (int y = 0; y < gray.rows; ++y)
        for (int x = 0; x < gray.cols; ++x) {
            const float l = log_y.at<float>(y, x);
            gray.at<uint8_t>(y, x) = std::isfinite(l) ? cv::saturate_cast<uint8_t>((l - lo) * scale) : 0;
        }
    return gray;
}

cv::Mat to_mat(const HdrImage& image) {
    cv::Mat m(image.height, image.width, CV_32FC3);
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x)
            m.at<cv::Vec3f>(y, x) = {image.at(x, y, 0), image.at(x, y, 1), image.at(x, y, 2)};
    return m;
}

struct Features {
    std::vector<cv::KeyPoint> points;
    cv::Mat descriptors;
};

Features detect(const cv::Mat& gray) {
    // A low contrast threshold: a reprojected HDRI is smooth, and only its features can match.
    static thread_local cv::Ptr<cv::SIFT> sift = cv::SIFT::create(0, 3, 0.02, 10, 1.6);
    Features f;
    sift->detectAndCompute(gray, cv::noArray(), f.points, f.descriptors);
    return f;
}

// Lowe's ratio test, both ways agreeing (a match must be each other's best).
std::vector<cv::DMatch> match(const Features& query, const Features& train) {
    std::vector<cv::DMatch> out;
    if (query.descriptors.rows < 2 || train.descriptors.rows < 2) return out;
    cv::BFMatcher matcher(cv::NORM_L2);
    std::vector<std::vector<cv::DMatch>> forward, backward;
    matcher.knnMatch(query.descriptors, train.descriptors, forward, 2);
    matcher.knnMatch(train.descriptors, query.descriptors, backward, 1);
    for (const auto& m : forward) {
        if (m.size() < 2 || m[0].distance > 0.8f * m[1].distance) continue;
        const auto& back = backward[size_t(m[0].trainIdx)];
        if (!back.empty() && back[0].trainIdx == m[0].queryIdx) out.push_back(m[0]);
    }
    return out;
}

struct RotationFit {
    Rotation rotation{};
    std::vector<int> inliers;
    double rms_deg = 0;
};

// RANSAC over two-pair minimal sets, then least squares on the inliers (twice, re-selecting).
RotationFit fit_rotation(const std::vector<Vec3d>& cam, const std::vector<Vec3d>& world, double threshold_deg,
                         int iterations, uint64_t seed) {
    RotationFit best;
    const int n = int(cam.size());
    if (n < 2) return best;
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<int> pick(0, n - 1);
    auto inliers_of = [&](const Rotation& r) {
        std::vector<int> in;
        for (int i = 0; i < n; ++i)
            if (angle_deg(apply(r, cam[size_t(i)]), world[size_t(i)]) < threshold_deg) in.push_back(i);
        return in;
    };
    for (int it = 0; it < iterations; ++it) {
        const int a = pick(rng), b = pick(rng);
        if (a == b || angle_deg(cam[size_t(a)], cam[size_t(b)]) < 1.0) continue;
        const Rotation r = kabsch(cam, world, {a, b});
        auto in = inliers_of(r);
        if (in.size() > best.inliers.size()) best = {r, std::move(in), 0};
    }
    for (int pass = 0; pass < 2 && best.inliers.size() >= 3; ++pass) {
        best.rotation = kabsch(cam, world, best.inliers);
        best.inliers = inliers_of(best.rotation);
    }
    double sum = 0;
    for (int i : best.inliers) {
        const double e = angle_deg(apply(best.rotation, cam[size_t(i)]), world[size_t(i)]);
        sum += e * e;
    }
    best.rms_deg = best.inliers.empty() ? 0 : std::sqrt(sum / double(best.inliers.size()));
    return best;
}

double rotation_angle_deg(const Rotation& a, const Rotation& b) {
    // R = B Aᵀ; sin θ from its antisymmetric part and cos θ from its trace: atan2 stays exact
    // for small angles, where acos of the trace alone would lose half the digits.
    double r[3][3] = {};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k) r[i][j] += b.m[i][k] * a.m[j][k];
    const double sx = r[2][1] - r[1][2], sy = r[0][2] - r[2][0], sz = r[1][0] - r[0][1];
    const double sin_t = 0.5 * std::sqrt(sx * sx + sy * sy + sz * sz);
    const double cos_t = 0.5 * (r[0][0] + r[1][1] + r[2][2] - 1.0);
    return std::atan2(sin_t, cos_t) / kRadPerDeg;
}

}  // namespace

// ---- orientation and camera -------------------------------------------------------------------

CameraOrientation CameraOrientation::from_yaw_pitch_roll(double yaw_deg_, double pitch_deg_, double roll_deg_) {
    BRDFKIT_CHECK(std::abs(pitch_deg_) < 90);  // yaw is undefined looking straight up or down
    const double y = yaw_deg_ * kRadPerDeg, p = pitch_deg_ * kRadPerDeg, r = roll_deg_ * kRadPerDeg;
    CameraOrientation o;
    o.forward = {std::cos(p) * std::cos(y), std::cos(p) * std::sin(y), std::sin(p)};
    const Vec3d right0 = normalize(cross(o.forward, Vec3d(0, 0, 1)));
    const Vec3d up0 = cross(right0, o.forward);
    o.up = up0 * std::cos(r) + right0 * std::sin(r);
    o.right = right0 * std::cos(r) - up0 * std::sin(r);
    return o;
}

double CameraOrientation::yaw_deg() const { return std::atan2(forward.y, forward.x) / kRadPerDeg; }
double CameraOrientation::pitch_deg() const { return std::atan2(forward.z, std::hypot(forward.x, forward.y)) / kRadPerDeg; }
double CameraOrientation::roll_deg() const {
    // The level frame for this forward direction, and the angle of `up` within it.
    const Vec3d right0 = normalize(cross(forward, Vec3d(0, 0, 1)));
    const Vec3d up0 = cross(right0, forward);
    return std::atan2(dot(up, right0), dot(up, up0)) / kRadPerDeg;
}

std::string CameraOrientation::to_string() const {
    char buf[96];
    std::snprintf(buf, sizeof buf, "yaw %.2f°, pitch %.2f°, roll %.2f°", yaw_deg(), pitch_deg(), roll_deg());
    return buf;
}

double rotation_angle_deg(const CameraOrientation& a, const CameraOrientation& b) {
    return rotation_angle_deg(rotation_of(a), rotation_of(b));
}

double ViewCamera::focal_px() const { return 0.5 * double(width) / std::tan(0.5 * hfov_deg * kRadPerDeg); }

Vec3d ViewCamera::direction(double px, double py) const {
    const double f = focal_px();
    return normalize(orientation.to_world({(px - 0.5 * width) / f, -(py - 0.5 * height) / f, 1.0}));
}

bool ViewCamera::project(const Vec3d& w, double& px, double& py) const {
    const Vec3d c = orientation.to_camera(w);
    if (c.z <= 1e-9) return false;
    const double f = focal_px();
    px = 0.5 * width + f * c.x / c.z;
    py = 0.5 * height - f * c.y / c.z;
    return true;
}

HdrImage reproject_equirect(const HdrImage& env, const ViewCamera& view) {
    BRDFKIT_CHECK(view.width >= 1 && view.height >= 1 && view.hfov_deg > 0 && view.hfov_deg <= 179);
    HdrImage out(view.width, view.height, 3);
    for (int y = 0; y < view.height; ++y)
        for (int x = 0; x < view.width; ++x) {
            const auto [u, v] = equirect_uv(view.direction(x + 0.5, y + 0.5));
            const double fx = u * env.width - 0.5, fy = std::clamp(v * env.height - 0.5, 0.0, env.height - 1.0);
            const int x0 = int(std::floor(fx)), y0 = int(std::floor(fy));
            const double tx = fx - x0, ty = fy - y0;
            const int xa = ((x0 % env.width) + env.width) % env.width, xb = (xa + 1) % env.width;
            const int ya = y0, yb = std::min(y0 + 1, env.height - 1);
            for (int c = 0; c < 3; ++c) {
                const double top = (1 - tx) * env.at(xa, ya, c) + tx * env.at(xb, ya, c);
                const double bottom = (1 - tx) * env.at(xa, yb, c) + tx * env.at(xb, yb, c);
                out.at(x, y, c) = float((1 - ty) * top + ty * bottom);
            }
        }
    return out;
}

// ---- alignment ------------------------------------------------------------------------------

std::string AlignResult::to_string() const {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s (%d inliers of %d matches, rms %.3f°, %d refinements, %.2f s)",
                  orientation.to_string().c_str(), inliers, matches, rms_residual_deg, refinements, seconds);
    return buf;
}

namespace {

// The backplate resized to the HDRI's angular resolution (× oversample) and its features;
// keypoints map back to the full-size image through cv::resize's pixel-centre convention.
struct PlateAtHdriScale {
    cv::Mat image;
    Features features;
    int full_w = 0, full_h = 0, small_w = 0, small_h = 0;
    double focal_px = 0;  // of the full-size plate's camera

    // The direction of keypoint `k` in the proper camera frame.
    Vec3d direction(const cv::KeyPoint& k) const {
        const double px = (k.pt.x + 0.5) * double(full_w) / small_w, py = (k.pt.y + 0.5) * double(full_h) / small_h;
        const double f = focal_px;
        return to_proper(normalize(Vec3d((px - 0.5 * full_w) / f, -(py - 0.5 * full_h) / f, 1.0)));
    }
};

PlateAtHdriScale plate_at_hdri_scale(const HdrImage& backplate, double hdri_px_deg, const AlignOptions& o) {
    PlateAtHdriScale p;
    p.full_w = backplate.width;
    p.full_h = backplate.height;
    const double want_w = o.hfov_deg / hdri_px_deg * o.oversample;
    const double scale = std::min(1.0, want_w / p.full_w);
    p.small_w = std::max(16, int(std::lround(p.full_w * scale)));
    p.small_h = std::max(16, int(std::lround(p.full_h * scale)));
    p.image = to_mat(backplate);
    if (p.small_w != p.full_w) cv::resize(p.image, p.image, {p.small_w, p.small_h}, 0, 0, cv::INTER_AREA);
    p.features = detect(to_feature_gray(p.image));
    p.focal_px = ViewCamera{CameraOrientation{}, o.hfov_deg, p.full_w, p.full_h}.focal_px();
    return p;
}

// The coarse search matches against a backplate at the coarse views' scale: its features in
// small-image coordinates (the plate's own when the coarse views are as fine).
Features coarse_plate_features(const PlateAtHdriScale& plate, const AlignOptions& o) {
    if (!(o.coarse_oversample < o.oversample)) return plate.features;
    double coarse_scale = o.oversample / o.coarse_oversample;  // small-image pixels per coarse-plate pixel
    cv::Mat shrunk;
    cv::resize(plate.image, shrunk, {std::max(16, int(std::lround(plate.small_w / coarse_scale))),
                                     std::max(16, int(std::lround(plate.small_h / coarse_scale)))}, 0, 0, cv::INTER_AREA);
    coarse_scale = double(plate.small_w) / shrunk.cols;
    Features coarse = detect(to_feature_gray(shrunk));
    for (auto& k : coarse.points) {  // into small-image coordinates, centre convention
        k.pt.x = float((k.pt.x + 0.5) * coarse_scale - 0.5);
        k.pt.y = float((k.pt.y + 0.5) * coarse_scale - 0.5);
    }
    return coarse;
}

// Matches of one HDRI view against the backplate as direction pairs, then the rotation.
struct ViewMatcher {
    const HdrImage& hdri;
    const PlateAtHdriScale& plate;
    double threshold_deg;
    const AlignOptions& o;

    // `plate_f`: the plate's features at the view's scale. Matches whose keypoints lie more than
    // `max_shift_px` apart are dropped (0: none is); `matches`, if given, gets the count kept.
    RotationFit fit(const Features& plate_f, const ViewCamera& view, double max_shift_px, int* matches = nullptr) const {
        const HdrImage img = reproject_equirect(hdri, view);
        const Features f = detect(to_feature_gray(to_mat(img)));
        std::vector<Vec3d> cam, world;
        for (const auto& m : match(plate_f, f)) {
            const cv::KeyPoint& kp = plate_f.points[size_t(m.queryIdx)];
            const cv::KeyPoint& kh = f.points[size_t(m.trainIdx)];
            if (max_shift_px > 0 && std::hypot(kp.pt.x - kh.pt.x, kp.pt.y - kh.pt.y) > max_shift_px) continue;
            cam.push_back(plate.direction(kp));
            world.push_back(view.direction(kh.pt.x + 0.5, kh.pt.y + 0.5));
        }
        if (matches) *matches = int(cam.size());
        return fit_rotation(cam, world, threshold_deg, o.ransac_iterations, o.seed);
    }
};

// The coarse search over yaw and pitch: the best rotation, and the best of those more than 3°
// away from it (an ambiguity if it is nearly as well supported).
struct CoarseSearch {
    RotationFit best;
    int second_inliers = 0;
    Rotation second_rotation{};
};

CoarseSearch coarse_search(const ViewMatcher& matcher, const Features& coarse_plate, double hdri_px_deg) {
    const AlignOptions& o = matcher.o;
    const PlateAtHdriScale& plate = matcher.plate;
    CoarseSearch s;
    const double coarse_fov = std::min(150.0, o.hfov_deg + o.coarse_margin_deg);
    const int coarse_w = std::max(64, int(std::lround(coarse_fov / hdri_px_deg * o.coarse_oversample)));
    const int coarse_h = std::max(48, int(std::lround(coarse_w * double(plate.small_h) / plate.small_w)));
    for (double pitch : o.coarse_pitches_deg)
        for (double yaw = 0; yaw < 360 - 1e-9; yaw += o.coarse_yaw_step_deg) {
            ViewCamera view{CameraOrientation::from_yaw_pitch_roll(yaw, pitch, 0), coarse_fov, coarse_w, coarse_h};
            RotationFit fit = matcher.fit(coarse_plate, view, 0);
            if (fit.inliers.size() > s.best.inliers.size()) {
                if (!s.best.inliers.empty() && rotation_angle_deg(s.best.rotation, fit.rotation) > 3) {
                    s.second_inliers = int(s.best.inliers.size());
                    s.second_rotation = s.best.rotation;
                }
                s.best = std::move(fit);
            } else if (int(fit.inliers.size()) > s.second_inliers && !fit.inliers.empty() &&
                       rotation_angle_deg(s.best.rotation, fit.rotation) > 3) {
                s.second_inliers = int(fit.inliers.size());
                s.second_rotation = fit.rotation;
            }
        }
    return s;
}

// NotFound when the coarse search found too few inliers or two orientations almost equally.
Result<void> check_coarse_search(const CoarseSearch& s, const HdrImage& hdri, const AlignOptions& o) {
    if (int(s.best.inliers.size()) < o.min_inliers)
        return unexpected(ErrorCode::NotFound,
                          "backplate alignment: only " + std::to_string(s.best.inliers.size()) +
                              " feature matches agree on one rotation (at least " + std::to_string(o.min_inliers) +
                              " needed): the backplate and the HDRI share too little visible structure (a featureless "
                              "sky, fog, or an HDRI too coarse for the view, " +
                              std::to_string(hdri.width) + "x" + std::to_string(hdri.height) +
                              "); give the orientation by hand");
    if (s.second_inliers > 0 && double(s.second_inliers) > 0.8 * double(s.best.inliers.size()))
        return unexpected(ErrorCode::NotFound,
                          "backplate alignment: ambiguous — two orientations " +
                              std::to_string(int(rotation_angle_deg(s.best.rotation, s.second_rotation))) +
                              "° apart are supported by " + std::to_string(s.best.inliers.size()) + " and " +
                              std::to_string(s.second_inliers) +
                              " matches (repetitive structure?); give the orientation by hand");
    return {};
}

// Refinement through the backplate's own camera from the coarse rotation `start`: matched
// features now nearly coincide, so matches that moved more than a few pixels are wrong and
// are dropped before the fit. Up to 6 rounds, until the rotation moves less than 0.01°.
void refine(AlignResult& result, const ViewMatcher& matcher, const RotationFit& start) {
    const AlignOptions& o = matcher.o;
    Rotation current = start.rotation;
    RotationFit fit = start;
    int matches = 0;
    for (int it = 0; it < 6; ++it) {
        ViewCamera view{orientation_of(current), o.hfov_deg, matcher.plate.small_w, matcher.plate.small_h};
        RotationFit next = matcher.fit(matcher.plate.features, view, std::max(4.0, 3 * o.oversample), &matches);
        ++result.refinements;
        if (int(next.inliers.size()) < o.min_inliers) break;
        const double moved = rotation_angle_deg(current, next.rotation);
        current = next.rotation;
        fit = std::move(next);
        if (moved < 0.01) break;
    }
    result.orientation = orientation_of(current);
    result.matches = matches;
    result.inliers = int(fit.inliers.size());
    result.rms_residual_deg = fit.rms_deg;
}

}  // namespace

Result<AlignResult> align_backplate(const HdrImage& hdri, const HdrImage& backplate, const AlignOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    if (hdri.width < 8 || hdri.height < 4 || backplate.width < 8 || backplate.height < 8)
        return unexpected(ErrorCode::InvalidArgument, "align_backplate: empty or tiny image");
    if (!(o.hfov_deg > 0 && o.hfov_deg <= 179))
        return unexpected(ErrorCode::InvalidArgument, "align_backplate: the backplate's field of view must be in (0, 179] degrees");

    const double hdri_px_deg = 360.0 / hdri.width;
    const PlateAtHdriScale plate = plate_at_hdri_scale(backplate, hdri_px_deg, o);
    if (int(plate.features.points.size()) < o.min_inliers)
        return unexpected(ErrorCode::NotFound,
                          "backplate alignment: only " + std::to_string(plate.features.points.size()) +
                              " features in the backplate at the HDRI's resolution (" + std::to_string(plate.small_w) +
                              "x" + std::to_string(plate.small_h) + " px for a " + std::to_string(int(o.hfov_deg)) +
                              "° view): it is nearly featureless (sky, fog) or the HDRI is too coarse; give the "
                              "orientation by hand");
    const ViewMatcher matcher{hdri, plate, 2.5 * hdri_px_deg, o};
    const CoarseSearch coarse = coarse_search(matcher, coarse_plate_features(plate, o), hdri_px_deg);
    BRDFKIT_TRY(check_coarse_search(coarse, hdri, o));
    AlignResult result;
    refine(result, matcher, coarse.best);
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    kLog.info("backplate aligned: " + result.to_string());
    return result;
}

}  // namespace brdfkit
