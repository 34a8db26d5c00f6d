// Telemetry and IMU samples in the library's conventions (PX4/MAVLink): world NED, body FRD, SI units.
// q_wb rotates body vectors into the world frame (Hamilton). accel is specific force: about
// (0, 0, -9.81) m/s^2 at rest, level.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

namespace racetick {

inline constexpr double gravity_mps2 = 9.80665;

/// One IMU sample. IMU usually runs faster than the camera; the host passes the samples taken since
/// the previous frame so the fuser can propagate between frames.
struct ImuSample {
  double t_s = 0.0;                                           ///< monotonic, same clock as frames
  Eigen::Vector3d omega_frd_radps = Eigen::Vector3d::Zero();  ///< gyro, body FRD
  Eigen::Vector3d accel_frd_mps2 = Eigen::Vector3d::Zero();   ///< specific force, body FRD
  /// Attitude estimate at this sample (the flight controller's). Hosts without one pass the
  /// latest frame's attitude.
  Eigen::Quaterniond q_wb = Eigen::Quaterniond::Identity();
};

/// Telemetry at frame time. The optional fields are what some hosts have: the AI Grand Prix VQ1
/// gives position and velocity, VQ2 does not.
struct Telemetry {
  double t_s = 0.0;  ///< monotonic
  Eigen::Quaterniond q_wb = Eigen::Quaterniond::Identity();
  Eigen::Vector3d omega_frd_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_frd_mps2{0.0, 0.0, -gravity_mps2};

  std::optional<double> altitude_m;              ///< height above ground, positive up
  std::optional<Eigen::Vector3d> p_world_ned_m;  ///< position in the world NED frame
  std::optional<Eigen::Vector3d> v_world_ned_mps;
  bool collision = false;  ///< the host's (or simulator's) contact flag for this tick
};

}  // namespace racetick
