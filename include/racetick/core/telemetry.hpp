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
/// the previous frame (TickInput::imu_since_last_frame) so the StateEstimator and the fuser
/// propagate with each of them.
struct ImuSample {
  double t_s = 0.0;                                           ///< monotonic, same clock as frames
  Eigen::Vector3d omega_frd_radps = Eigen::Vector3d::Zero();  ///< gyro, body FRD
  Eigen::Vector3d accel_frd_mps2 = Eigen::Vector3d::Zero();   ///< specific force, body FRD
  /// Attitude at this sample, when the host's flight controller reports one (VQ1); absent on an
  /// IMU-only host (VQ2). RaceTick hands the fuser each sample with the StateEstimator's attitude.
  std::optional<Eigen::Quaterniond> q_wb;
};

/// Telemetry at frame time. The optional fields are what some hosts have: the AI Grand Prix VQ1
/// gives attitude, position and velocity, VQ2 gives none of them (IMU only). Consumers read the
/// StateEstimator's DroneState (core/drone_state.hpp), not these fields.
struct Telemetry {
  double t_s = 0.0;                        ///< monotonic
  std::optional<Eigen::Quaterniond> q_wb;  ///< attitude, body FRD -> world NED
  Eigen::Vector3d omega_frd_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_frd_mps2{0.0, 0.0, -gravity_mps2};

  std::optional<double> altitude_m;              ///< height above ground, positive up
  std::optional<Eigen::Vector3d> p_world_ned_m;  ///< position in the world NED frame
  std::optional<Eigen::Vector3d> v_world_ned_mps;
  bool collision = false;  ///< the host's (or simulator's) contact flag for this tick
};

}  // namespace racetick
