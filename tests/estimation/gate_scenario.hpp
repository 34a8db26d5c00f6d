// Ground truth for the geometry and estimation tests: gate poses in the camera frame, their
// corners projected through racetick::Camera (with seeded pixel noise), and an analytic drone
// trajectory whose exact IMU readings (specific force, body rates, attitude) are derived in closed
// form, so a filter can be checked against the truth it should recover.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick::test {

inline double deg(double d) {
  return d * 3.14159265358979323846 / 180.0;
}

/// A gate at `range_m` along the bearing (azimuth right, elevation down, radians) of the camera,
/// turned by `yaw` about its vertical (camera y) axis and `pitch` about its horizontal axis.
inline GatePose gate_pose(double range_m, double azimuth, double elevation, double yaw, double pitch) {
  GatePose p;
  const Eigen::Vector3d dir(std::tan(azimuth), std::tan(elevation), 1.0);
  p.p_cam_gate_m = range_m * dir.normalized();
  p.R_cam_gate =
      (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  return p;
}

/// The gate's inner corners through the camera (distortion included), TL TR BR BL, with
/// isotropic Gaussian pixel noise. A corner outside the image or behind the camera is not visible.
inline GateCorners project_corners(const Camera& cam, const GateModel& gate, const GatePose& pose,
                                   double noise_px, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  GateCorners c;
  c.confidence = 0.9;
  const auto model = gate.inner_corners_gate();
  for (std::size_t i = 0; i < model.size(); ++i) {
    const Eigen::Vector3d p = pose.R_cam_gate * model[i] + pose.p_cam_gate_m;
    if (p.z() <= 0.05) continue;
    c.px[i] = cam.project(p) + noise_px * Eigen::Vector2d(n(rng), n(rng));
    c.visible[i] = c.px[i].x() >= 0.0 && c.px[i].y() >= 0.0 && c.px[i].x() <= cam.intrinsics.width_px - 1.0 &&
                   c.px[i].y() <= cam.intrinsics.height_px - 1.0;
  }
  return c;
}

/// Angle (rad) between two unit vectors.
inline double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  return v[i];
}

inline double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / static_cast<double>(v.size()));
}

/// An analytic flight in world NED: a constant-speed run along north with a gentle lateral and
/// vertical weave, and a body attitude that yaws, rolls and pitches smoothly. Position, velocity,
/// acceleration and attitude are closed-form, so the IMU it yields is exact before noise.
struct Flight {
  double speed_mps = 10.0;
  Eigen::Vector3d start_ned_m{0.0, 0.0, -2.0};
  double weave_amp_m = 1.0;  ///< east weave amplitude
  double weave_hz = 0.35;
  double heave_amp_m = 0.3;  ///< down weave amplitude
  double heave_hz = 0.5;
  double yaw_amp_rad = 0.15;
  double roll_amp_rad = 0.2;
  double pitch_bias_rad = -0.15;  ///< nose down while flying forward
  double att_hz = 0.6;

  [[nodiscard]] Eigen::Vector3d position(double t) const {
    const double w = 2.0 * 3.14159265358979323846 * weave_hz;
    const double hz = 2.0 * 3.14159265358979323846 * heave_hz;
    return start_ned_m +
           Eigen::Vector3d(speed_mps * t, weave_amp_m * std::sin(w * t), heave_amp_m * std::sin(hz * t));
  }
  [[nodiscard]] Eigen::Vector3d velocity(double t) const {
    const double w = 2.0 * 3.14159265358979323846 * weave_hz;
    const double hz = 2.0 * 3.14159265358979323846 * heave_hz;
    return {speed_mps, weave_amp_m * w * std::cos(w * t), heave_amp_m * hz * std::cos(hz * t)};
  }
  [[nodiscard]] Eigen::Vector3d acceleration(double t) const {
    const double w = 2.0 * 3.14159265358979323846 * weave_hz;
    const double hz = 2.0 * 3.14159265358979323846 * heave_hz;
    return {0.0, -weave_amp_m * w * w * std::sin(w * t), -heave_amp_m * hz * hz * std::sin(hz * t)};
  }
  [[nodiscard]] Eigen::Quaterniond attitude(double t) const {
    const double a = 2.0 * 3.14159265358979323846 * att_hz;
    const double yaw = yaw_amp_rad * std::sin(a * t);
    const double pitch = pitch_bias_rad + 0.05 * std::sin(0.7 * a * t);
    const double roll = roll_amp_rad * std::sin(1.3 * a * t);
    return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                              Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
  }
  /// Body rates (FRD) from the attitude's derivative: omega^ = R^T dR/dt (central difference).
  [[nodiscard]] Eigen::Vector3d omega_body(double t) const {
    const double h = 1e-5;
    const Eigen::Matrix3d R = attitude(t).toRotationMatrix();
    const Eigen::Matrix3d dR =
        (attitude(t + h).toRotationMatrix() - attitude(t - h).toRotationMatrix()) / (2.0 * h);
    const Eigen::Matrix3d W = R.transpose() * dR;
    return {0.5 * (W(2, 1) - W(1, 2)), 0.5 * (W(0, 2) - W(2, 0)), 0.5 * (W(1, 0) - W(0, 1))};
  }
  /// Specific force in body FRD: R^T (a - g), with g = (0, 0, +9.81) in NED.
  [[nodiscard]] Eigen::Vector3d specific_force_body(double t) const {
    const Eigen::Vector3d g(0.0, 0.0, gravity_mps2);
    return attitude(t).toRotationMatrix().transpose() * (acceleration(t) - g);
  }
};

/// A simulated IMU: exact readings plus white noise and a constant bias.
struct ImuModel {
  double accel_noise_mps2 = 0.15;  ///< per-sample standard deviation
  double gyro_noise_radps = 0.01;
  Eigen::Vector3d accel_bias_mps2{0.15, -0.1, 0.2};
  Eigen::Vector3d gyro_bias_radps{0.004, -0.003, 0.002};

  ImuSample sample(const Flight& f, double t, std::mt19937& rng) const {
    std::normal_distribution<double> n(0.0, 1.0);
    ImuSample s;
    s.t_s = t;
    s.accel_frd_mps2 = f.specific_force_body(t) + accel_bias_mps2 +
                       accel_noise_mps2 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    s.omega_frd_radps =
        f.omega_body(t) + gyro_bias_radps + gyro_noise_radps * Eigen::Vector3d(n(rng), n(rng), n(rng));
    s.q_wb = f.attitude(t);
    return s;
  }
};

/// Pose of a world-fixed gate in the camera frame of a drone at (p_world, q_wb).
/// The gate frame in the world: its z (through-axis) along `n_world`, its y down.
inline GatePose gate_in_camera(const Camera& cam, const Eigen::Vector3d& gate_world_ned_m,
                               double gate_yaw_rad, const Eigen::Vector3d& p_world_ned_m,
                               const Eigen::Quaterniond& q_wb) {
  // Gate frame -> world: z through the gate = north rotated by yaw; x right = east rotated; y = down.
  Eigen::Matrix3d R_world_gate;
  const double c = std::cos(gate_yaw_rad);
  const double s = std::sin(gate_yaw_rad);
  R_world_gate.col(2) = Eigen::Vector3d(c, s, 0.0);   // through
  R_world_gate.col(0) = Eigen::Vector3d(-s, c, 0.0);  // right
  R_world_gate.col(1) = Eigen::Vector3d(0.0, 0.0, 1.0);
  const Eigen::Matrix3d R_wb = q_wb.toRotationMatrix();
  const Eigen::Matrix3d R_cam_world = cam.T_body_cam.linear().transpose() * R_wb.transpose();
  GatePose p;
  p.R_cam_gate = R_cam_world * R_world_gate;
  p.p_cam_gate_m = cam.T_body_cam.inverse() * (R_wb.transpose() * (gate_world_ned_m - p_world_ned_m));
  return p;
}

}  // namespace racetick::test
