// Camera: pinhole intrinsics, Brown-Conrady distortion (OpenCV order k1 k2 p1 p2 k3) and the mount
// T_body_cam. The camera frame is OpenCV's optical frame: x right, y down, z forward.
// The default is the AI Grand Prix virtual-qualifier camera: 640x360, f = 320 px, 20 deg up-tilt.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <numbers>

namespace racetick {

struct CameraIntrinsics {
  int width_px = 640;
  int height_px = 360;
  double fx_px = 320.0;
  double fy_px = 320.0;
  double cx_px = 320.0;
  double cy_px = 180.0;
  std::array<double, 5> distortion{0.0, 0.0, 0.0, 0.0, 0.0};  ///< k1 k2 p1 p2 k3

  [[nodiscard]] bool has_distortion() const noexcept {
    for (double d : distortion) {
      if (d != 0.0) return true;
    }
    return false;
  }
};

/// The field table (io/config_json.hpp); meta.json's "camera" holds these beside Camera's own.
template <class V>
void fields(V& v, CameraIntrinsics& c) {
  v.field("width_px", c.width_px);
  v.field("height_px", c.height_px);
  v.field("fx_px", c.fx_px);
  v.field("fy_px", c.fy_px);
  v.field("cx_px", c.cx_px);
  v.field("cy_px", c.cy_px);
  v.field("distortion", c.distortion);
}

/// Rotation taking camera-optical vectors into body FRD for a forward camera pitched up by
/// `up_tilt_rad` (positive = looking above the nose). With zero tilt: cam z -> body x (forward),
/// cam x -> body y (right), cam y -> body z (down).
inline Eigen::Matrix3d R_body_cam_forward(double up_tilt_rad) {
  Eigen::Matrix3d R_body_cam_level;
  R_body_cam_level << 0.0, 0.0, 1.0,  //
      1.0, 0.0, 0.0,                  //
      0.0, 1.0, 0.0;
  // A positive rotation about body y (FRD) is nose up.
  return Eigen::AngleAxisd(up_tilt_rad, Eigen::Vector3d::UnitY()).toRotationMatrix() * R_body_cam_level;
}

struct Camera {
  CameraIntrinsics intrinsics;
  /// Pose of the camera in the body frame: p_body = T_body_cam * p_cam.
  Eigen::Isometry3d T_body_cam = default_mount();
  double rate_hz = 30.0;
  /// Rolling shutter: the time from the first row's exposure to the last row's, s (0: a global
  /// shutter). A frame's time stamp is its middle row's; RaceTick moves the target's corners to it
  /// before the pose (geometry/rolling_shutter.hpp).
  double rolling_readout_s = 0.0;

  static Eigen::Isometry3d default_mount(double up_tilt_deg = 20.0) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R_body_cam_forward(up_tilt_deg * std::numbers::pi / 180.0);
    return T;
  }

  /// The AI Grand Prix virtual-qualifier camera.
  static Camera ai_grand_prix() { return Camera{}; }

  /// Ideal pinhole projection (no distortion) of a camera-frame point; z must be > 0.
  [[nodiscard]] Eigen::Vector2d project_pinhole(const Eigen::Vector3d& p_cam) const noexcept {
    return {intrinsics.fx_px * p_cam.x() / p_cam.z() + intrinsics.cx_px,
            intrinsics.fy_px * p_cam.y() / p_cam.z() + intrinsics.cy_px};
  }

  /// Projection with the distortion model (same as cv::projectPoints for k1 k2 p1 p2 k3).
  [[nodiscard]] Eigen::Vector2d project(const Eigen::Vector3d& p_cam) const noexcept {
    const double x = p_cam.x() / p_cam.z();
    const double y = p_cam.y() / p_cam.z();
    const auto& d = intrinsics.distortion;
    const double r2 = x * x + y * y;
    const double radial = 1.0 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
    const double xd = x * radial + 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x);
    const double yd = y * radial + d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y;
    return {intrinsics.fx_px * xd + intrinsics.cx_px, intrinsics.fy_px * yd + intrinsics.cy_px};
  }

  /// Normalised, undistorted image coordinates of a distorted pixel (the inverse of project up to
  /// the division by z): fixed-point iteration as cv::undistortPoints does.
  [[nodiscard]] Eigen::Vector2d undistort_normalized(const Eigen::Vector2d& px) const noexcept {
    const CameraIntrinsics& in = intrinsics;
    const double xd = (px.x() - in.cx_px) / in.fx_px;
    const double yd = (px.y() - in.cy_px) / in.fy_px;
    if (!in.has_distortion()) return {xd, yd};
    const auto& d = in.distortion;
    double x = xd;
    double y = yd;
    for (int it = 0; it < 20; ++it) {
      const double r2 = x * x + y * y;
      const double radial = 1.0 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
      const double dx = 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x);
      const double dy = d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y;
      if (!(radial > 1e-6)) break;
      const double xn = (xd - dx) / radial;
      const double yn = (yd - dy) / radial;
      const double step = std::abs(xn - x) + std::abs(yn - y);
      x = xn;
      y = yn;
      if (step < 1e-12) break;
    }
    return {x, y};
  }

  /// This camera without its distortion: the pinhole its undistorted (ideal) pixels belong to.
  [[nodiscard]] Camera pinhole() const {
    Camera c = *this;
    c.intrinsics.distortion = {};
    return c;
  }

  /// The undistorted (ideal pinhole) pixel of an image pixel, and back (straight edges stay straight
  /// in ideal pixels).
  [[nodiscard]] Eigen::Vector2d ideal_px(const Eigen::Vector2d& px) const noexcept {
    const Eigen::Vector2d n = undistort_normalized(px);
    return project_pinhole(Eigen::Vector3d(n.x(), n.y(), 1.0));
  }
  [[nodiscard]] Eigen::Vector2d image_px(const Eigen::Vector2d& ideal) const noexcept {
    return project(bearing_pinhole(ideal));
  }

  /// Unit bearing (camera frame) through an undistorted pixel.
  [[nodiscard]] Eigen::Vector3d bearing_pinhole(const Eigen::Vector2d& px) const noexcept {
    return Eigen::Vector3d((px.x() - intrinsics.cx_px) / intrinsics.fx_px,
                           (px.y() - intrinsics.cy_px) / intrinsics.fy_px, 1.0)
        .normalized();
  }
};

/// The field table (io/config_json.hpp) of meta.json's "camera": the intrinsics' keys, then the
/// mount as a row-major 4x4 (p_body = T_body_cam * p_cam), the frame rate and the rolling shutter's
/// readout.
template <class V>
void fields(V& v, Camera& c) {
  fields(v, c.intrinsics);
  v.field("rate_hz", c.rate_hz);
  v.field("T_body_cam", c.T_body_cam);
  v.field("rolling_readout_s", c.rolling_readout_s, 0.0, 0.1);
}

}  // namespace racetick
