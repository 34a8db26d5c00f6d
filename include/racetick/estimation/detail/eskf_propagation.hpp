// The error-state filter's propagation and its rotor-drag measurement, as free functions over the
// nominal state (attitude q_wb, velocity, position, biases) and the error covariance P:
//   nominal: trapezoidal over [t, t + dt] with the mean of two IMU samples;
//   covariance: P <- F P F^T + Q (docs/estimation.md, "Propagation");
//   drag: the horizontal body specific force is -k(v_b) v_b + b_a (docs/estimation.md, "Drag update").
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "racetick/core/telemetry.hpp"
#include "racetick/estimation/detail/eskf_update.hpp"
#include "racetick/geometry/detail/so3.hpp"

namespace racetick::detail {

/// Per-sample IMU noise and the bias random walks (EskfConfig's).
struct EskfProcessNoise {
  double gyro_noise_radps = 0.0;
  double accel_noise_mps2 = 0.0;
  double gyro_bias_walk_radps_sqrt_s = 0.0;
  double accel_bias_walk_mps2_sqrt_s = 0.0;
};

inline void eskf_predict(double dt, const ImuSample& a, const ImuSample& b, const Eigen::Vector3d& bg,
                         const Eigen::Vector3d& ba, const EskfProcessNoise& n, Eigen::Quaterniond& q_wb,
                         Eigen::Vector3d& v, Eigen::Vector3d& p, EskfMatrix& P) noexcept {
  using Vec3 = Eigen::Vector3d;
  using Mat3 = Eigen::Matrix3d;
  const Vec3 w = 0.5 * (a.omega_frd_radps + b.omega_frd_radps) - bg;
  const Vec3 f = 0.5 * (a.accel_frd_mps2 + b.accel_frd_mps2) - ba;
  const Mat3 R0 = q_wb.toRotationMatrix();
  const Eigen::Quaterniond q1 = (q_wb * exp_quat(w * dt)).normalized();
  const Mat3 R1 = q1.toRotationMatrix();
  const Vec3 a_world = 0.5 * (R0 + R1) * f + Vec3(0.0, 0.0, gravity_mps2);
  p += v * dt + 0.5 * a_world * dt * dt;
  v += a_world * dt;
  q_wb = q1;

  EskfMatrix F = EskfMatrix::Identity();
  F.block<3, 3>(0, 0) = exp_so3(-w * dt);
  F.block<3, 3>(0, 9) = -Mat3::Identity() * dt;
  F.block<3, 3>(3, 0) = -R0 * skew(f) * dt;
  F.block<3, 3>(3, 12) = -R0 * dt;
  F.block<3, 3>(6, 3) = Mat3::Identity() * dt;
  F.block<3, 3>(6, 0) = -0.5 * R0 * skew(f) * dt * dt;
  P = F * P * F.transpose();
  const double gw = n.gyro_noise_radps * dt;
  const double aw = n.accel_noise_mps2 * dt;
  P.block<3, 3>(0, 0).diagonal().array() += gw * gw;
  P.block<3, 3>(3, 3).diagonal().array() += aw * aw;
  P.block<3, 3>(6, 6).diagonal().array() += 0.25 * aw * aw * dt * dt;
  P.block<3, 3>(9, 9).diagonal().array() +=
      n.gyro_bias_walk_radps_sqrt_s * n.gyro_bias_walk_radps_sqrt_s * dt;
  P.block<3, 3>(12, 12).diagonal().array() +=
      n.accel_bias_walk_mps2_sqrt_s * n.accel_bias_walk_mps2_sqrt_s * dt;
  P = 0.5 * (P + P.transpose());
}

/// Residual and Jacobian of the rotor-drag model against the accelerometer's horizontal axes.
inline void drag_measurement(const Eigen::Quaterniond& q_wb, const Eigen::Vector3d& v_world_ned_mps,
                             const Eigen::Vector3d& ba, const Eigen::Vector3d& accel_frd_mps2,
                             double linear_per_s, double cubic_s_per_m2, Eigen::Matrix<double, 2, 1>& r,
                             Eigen::Matrix<double, 2, eskf_dim>& H) noexcept {
  const Eigen::Matrix3d R = q_wb.toRotationMatrix();
  const Eigen::Vector3d v_b = R.transpose() * v_world_ned_mps;
  H.setZero();
  const Eigen::Matrix3d dvb_dtheta = skew(v_b);
  const Eigen::Matrix3d dvb_dv = R.transpose();
  for (int i = 0; i < 2; ++i) {
    const double v = v_b[i];
    const double h = -(linear_per_s * v + cubic_s_per_m2 * v * v * v) + ba[i];
    const double k = linear_per_s + 3.0 * cubic_s_per_m2 * v * v;
    r[i] = accel_frd_mps2[i] - h;
    H.block<1, 3>(i, 0) = -k * dvb_dtheta.row(i);
    H.block<1, 3>(i, 3) = -k * dvb_dv.row(i);
    H(i, 12 + i) = 1.0;
  }
}

}  // namespace racetick::detail
