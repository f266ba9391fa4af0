// backplate.h — the double frame's second frame (docs/compositing.md): an ordinary photograph
// taken from where the HDRI was shot, shown as the render's visible background while the HDRI
// lights the scene. Its camera (orientation and field of view) is the render camera's.
//
// Frames. World: the equirect convention of docs/equirect.md (z up, azimuth φ from +x toward
// +y). A camera's orientation is its three world axes: `right` (image +x), `up` (image −y,
// rows grow downward) and `forward` (the optical axis). yaw = azimuth of `forward` (degrees,
// the equirect φ), pitch = its elevation above the horizon, roll = rotation of the image about
// `forward`, positive turning `up` toward `right` (clockwise as the viewer sees the image).
//
// Alignment (`align_backplate`): the rotation between HDRI and backplate from image content.
//   1. Both images become 8-bit log-luminance, stretched between their own 1st and 99.5th
//      percentiles — so an exposure change, a gamma curve or sRGB vs linear do not matter.
//   2. The backplate is resized so its pixels cover about 1/oversample of an HDRI pixel's angle:
//      detail finer than the HDRI has cannot match anything in it.
//   3. Coarse search: perspective views of the HDRI (a wider field than the backplate's, at
//      the HDRI's own resolution, matched against a backplate resized to the same) at
//      yaw steps all around and a few pitches; SIFT features (OpenCV) of each are matched to
//      the backplate's (Lowe's ratio test); each match is a pair of unit directions, camera
//      frame ↔ world; a RANSAC over two-match minimal sets fits the rotation (Kabsch/SVD), the
//      view with most inliers wins.
//   4. Refinement: the HDRI is reprojected through the current estimate with the backplate's
//      own field of view and matched again; the rotation is refitted on all inliers (least
//      squares over directions). Repeated until it moves less than 0.01°.
// Failure is a clear error, not a guess: too few matched features (a featureless sky, an HDRI
// too coarse for the view) or a fit whose inliers are too few or too spread.
#pragma once
#include <brdfkit/core/result.h>
#include <brdfkit/core/vec.h>
#include <brdfkit/data_formats/hdr_image.h>

#include <filesystem>
#include <string>

namespace brdfkit {

struct CameraOrientation {
    Vec3d right{0, -1, 0}, up{0, 0, 1}, forward{1, 0, 0};  // default: looking along +x, level

    // Degrees; aborts (BRDFKIT_CHECK) on |pitch| ≥ 90 (yaw is undefined looking straight up/down).
    static CameraOrientation from_yaw_pitch_roll(double yaw_deg, double pitch_deg, double roll_deg);
    double yaw_deg() const;
    double pitch_deg() const;
    double roll_deg() const;
    // Camera-frame direction (x right, y up, z forward) to world, and back.
    Vec3d to_world(const Vec3d& c) const { return right * c.x + up * c.y + forward * c.z; }
    Vec3d to_camera(const Vec3d& w) const { return {dot(w, right), dot(w, up), dot(w, forward)}; }
    std::string to_string() const;  // "yaw 35.20°, pitch 4.10°, roll -0.30°"
};

// Angle (degrees) of the rotation taking one orientation to the other.
double rotation_angle_deg(const CameraOrientation& a, const CameraOrientation& b);

// A pinhole camera of `width` × `height` pixels and horizontal field of view `hfov_deg`.
struct ViewCamera {
    CameraOrientation orientation;
    double hfov_deg = 60;
    int width = 0, height = 0;

    double focal_px() const;  // (width / 2) / tan(hfov / 2)
    // World direction through pixel position (px, py) (pixel centres at +0.5).
    Vec3d direction(double px, double py) const;
    // Pixel position of world direction `w`; false behind the camera.
    bool project(const Vec3d& w, double& px, double& py) const;
};

// A perspective view of an equirect HDRI (bilinear, wrapping at the 0°/360° seam, clamped at
// the poles). Aborts (BRDFKIT_CHECK) on an invalid camera (sizes < 1, hfov outside (0, 179]).
HdrImage reproject_equirect(const HdrImage& equirect, const ViewCamera& view);

struct AlignOptions {
    double hfov_deg = 60;        // the backplate's horizontal field of view (known from its lens)
    double coarse_yaw_step_deg = 30;
    double coarse_pitches_deg[3] = {-15, 5, 25};
    double coarse_margin_deg = 30;  // coarse views are this much wider than the backplate
    double oversample = 2;          // backplate pixels per HDRI pixel after resizing
    double coarse_oversample = 1;   // the same for the coarse views (only an inlier count is needed)
    int min_inliers = 12;
    int ransac_iterations = 2000;
    uint64_t seed = 1;
};

struct AlignResult {
    CameraOrientation orientation;  // the backplate camera in the HDRI's world frame
    int matches = 0;                // ratio-test matches of the final refinement
    int inliers = 0;
    double rms_residual_deg = 0;    // of the inliers, after the final fit
    int refinements = 0;
    double seconds = 0;
    std::string to_string() const;
};

// Errors: InvalidArgument (empty images, hfov outside (0, 179]); NotFound with a message that
// says why ("only 5 features matched ...: the view is nearly featureless (sky, fog) or the HDRI
// is too coarse; give the orientation by hand") when the content cannot fix the rotation.
[[nodiscard]] Result<AlignResult> align_backplate(const HdrImage& hdri, const HdrImage& backplate,
                                                  const AlignOptions& options);

}  // namespace brdfkit
