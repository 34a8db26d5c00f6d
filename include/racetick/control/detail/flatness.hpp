// Differential flatness of a quadrotor, the pieces the trajectory pilot needs: a desired world
// acceleration (NED) and heading give the thrust axis, the collective and the desired attitude; two
// attitudes a time apart give the body rates between them; the SO(3) attitude error is the one the
// simulated flight controller's angle mode uses (rate = -gain x error).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "racetick/core/telemetry.hpp"

namespace racetick::detail {

struct ThrustAttitude {
  Eigen::Matrix3d R_world_body = Eigen::Matrix3d::Identity();  ///< desired attitude (FRD in NED)
  Eigen::Vector3d thrust_dir_world{0.0, 0.0, -1.0};            ///< along -z body (up when level)
  double collective_mps2 = gravity_mps2;                       ///< thrust / mass
};

/// The attitude whose thrust gives `a_world_ned_mps2` (thrust acceleration a - g), tilted at most
/// `max_tilt_rad` from the vertical, with its nose at heading `yaw_rad`; collective capped at
/// `collective_max_mps2`.
[[nodiscard]] inline ThrustAttitude thrust_attitude(const Eigen::Vector3d& a_world_ned_mps2, double yaw_rad,
                                                    double max_tilt_rad,
                                                    double collective_max_mps2) noexcept {
  ThrustAttitude out;
  const Eigen::Vector3d f = a_world_ned_mps2 - Eigen::Vector3d(0.0, 0.0, gravity_mps2);
  const double fn = f.norm();
  Eigen::Vector3d t = fn > 1e-6 && f.allFinite() ? Eigen::Vector3d(f / fn) : Eigen::Vector3d(0.0, 0.0, -1.0);
  const double h = std::hypot(t.x(), t.y());
  if (std::acos(std::clamp(-t.z(), -1.0, 1.0)) > max_tilt_rad && h > 1e-9) {
    t = Eigen::Vector3d(t.x() / h * std::sin(max_tilt_rad), t.y() / h * std::sin(max_tilt_rad),
                        -std::cos(max_tilt_rad));
  }
  out.thrust_dir_world = t;
  out.collective_mps2 = std::clamp(std::isfinite(fn) ? fn : gravity_mps2, 0.0, collective_max_mps2);
  const Eigen::Vector3d z_b = -t;
  const Eigen::Vector3d x_c(std::cos(yaw_rad), std::sin(yaw_rad), 0.0);
  Eigen::Vector3d y_b = z_b.cross(x_c);
  if (y_b.norm() < 1e-6)
    y_b = z_b.cross(Eigen::Vector3d(-std::sin(yaw_rad), std::cos(yaw_rad), 0.0).cross(z_b));
  y_b.normalize();
  const Eigen::Vector3d x_b = y_b.cross(z_b);
  out.R_world_body.col(0) = x_b;
  out.R_world_body.col(1) = y_b;
  out.R_world_body.col(2) = z_b;
  return out;
}

/// The rotation vector of R_des^T R (body frame, rad): body rates -k e turn R towards R_des. Unlike
/// the small-angle form 1/2 vee(R_des^T R - R^T R_des) it keeps growing up to 180 deg (a hard
/// brake after a full-thrust dash is a rotation of more than 90 deg).
[[nodiscard]] inline Eigen::Vector3d attitude_error(const Eigen::Matrix3d& R_des,
                                                    const Eigen::Matrix3d& R) noexcept {
  const Eigen::AngleAxisd aa(R.transpose() * R_des);
  const Eigen::Vector3d e = -aa.axis() * aa.angle();
  return e.allFinite() ? e : Eigen::Vector3d::Zero();
}

/// Tilt first (after PX4's reduced attitude): the attitude_error to the attitude that turns the
/// body's thrust axis onto R_des's by the shortest rotation and then only `yaw_weight` (0..1) of the
/// heading left about that axis. A large heading error (the target gate changes at a pass) then no
/// longer swings the thrust axis, and the tilt, on its way round. 1: attitude_error itself.
[[nodiscard]] inline Eigen::Vector3d tilt_first_error(const Eigen::Matrix3d& R_des, const Eigen::Matrix3d& R,
                                                      double yaw_weight) noexcept {
  const Eigen::Vector3d z = R.col(2);
  const Eigen::Vector3d z_des = R_des.col(2);
  if (!(yaw_weight < 1.0) || !(z.dot(z_des) > -1.0 + 1e-6)) return attitude_error(R_des, R);
  const Eigen::Quaterniond q(R);
  const Eigen::Quaterniond q_tilted = (Eigen::Quaterniond::FromTwoVectors(z, z_des) * q).normalized();
  // What is left is a turn about the shared body z axis: (cos a/2, 0, 0, sin a/2).
  Eigen::Quaterniond q_heading = q_tilted.conjugate() * Eigen::Quaterniond(R_des);
  if (q_heading.w() < 0.0) q_heading.coeffs() = -q_heading.coeffs();
  const double half = std::max(0.0, yaw_weight) * std::atan2(q_heading.z(), q_heading.w());
  const Eigen::Quaterniond q_target = q_tilted * Eigen::Quaterniond(std::cos(half), 0.0, 0.0, std::sin(half));
  return attitude_error(q_target.toRotationMatrix(), R);
}

/// Body rates (FRD, of `R_from`) that turn `R_from` into `R_to` in `dt_s`.
[[nodiscard]] inline Eigen::Vector3d tilt_rate(const Eigen::Matrix3d& R_from, const Eigen::Matrix3d& R_to,
                                               double dt_s) noexcept {
  if (!(dt_s > 0.0)) return Eigen::Vector3d::Zero();
  const Eigen::AngleAxisd aa(R_from.transpose() * R_to);
  const Eigen::Vector3d w = aa.axis() * aa.angle() / dt_s;
  return w.allFinite() ? w : Eigen::Vector3d::Zero();
}

}  // namespace racetick::detail
