// SO(3) helpers: the skew matrix, the exponential and logarithm maps of rotation vectors (rad), exact
// near zero. Right perturbations: R = R_hat * exp(dtheta). Used by the error-state filter, the
// rolling-shutter correction and the renderer's sub-frames.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace racetick::detail {

/// [w]x: skew(w) * v == w.cross(v).
inline Eigen::Matrix3d skew(const Eigen::Vector3d& w) noexcept {
  Eigen::Matrix3d m;
  m << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return m;
}

/// Unit quaternion of the rotation vector w (axis * angle, rad).
inline Eigen::Quaterniond exp_quat(const Eigen::Vector3d& w) noexcept {
  const double angle = w.norm();
  if (angle < 1e-9) return Eigen::Quaterniond(1.0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle));
}

inline Eigen::Matrix3d exp_so3(const Eigen::Vector3d& w) noexcept {
  return exp_quat(w).toRotationMatrix();
}

/// Rotation vector of R (angle in [0, pi]).
inline Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) noexcept {
  const Eigen::AngleAxisd aa(Eigen::Quaterniond(R).normalized());
  double angle = aa.angle();
  Eigen::Vector3d axis = aa.axis();
  if (angle > std::numbers::pi) {  // AngleAxis may return (2 pi - a) about -axis
    angle = 2.0 * std::numbers::pi - angle;
    axis = -axis;
  }
  if (!std::isfinite(angle) || !axis.allFinite()) return Eigen::Vector3d::Zero();
  return axis * angle;
}

}  // namespace racetick::detail
