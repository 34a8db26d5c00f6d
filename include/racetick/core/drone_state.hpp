// DroneState: the drone's own state as the library believes it (the StateEstimator's output), read
// by every consumer after the estimator ran: pilot heading and velocity, policy gravity, map prior,
// state-machine tilt, RECOVER, SAMD. World NED, body FRD, SI units; q_wb rotates body into world.
// A field is meaningful only when its *_valid flag is set; the sigmas are 1-sigma RMS per axis.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <optional>

#include "racetick/core/telemetry.hpp"

namespace racetick {

struct DroneState {
  double t_s = 0.0;  ///< time the state refers to (the last IMU sample or telemetry)
  Eigen::Quaterniond q_wb = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_world_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world_ned_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias_radps = Eigen::Vector3d::Zero();  ///< subtracted from the gyro
  Eigen::Vector3d accel_bias_mps2 = Eigen::Vector3d::Zero();  ///< subtracted from the accelerometer

  bool attitude_valid = false;
  bool position_valid = false;
  bool velocity_valid = false;
  /// True when a filter produced the state (position and velocity integrated, fixed by gates);
  /// false when the host's telemetry was passed through.
  bool estimated = false;

  /// 1-sigma RMS per axis, sqrt(trace(P_block) / 3); 0 when the host gave the value exactly.
  double attitude_sigma_rad = 0.0;
  double position_sigma_m = 0.0;
  double velocity_sigma_mps = 0.0;

  /// Map index of the gate of the last accepted gate fix (-1: none yet), and its time.
  int last_fix_gate = -1;
  double last_fix_t_s = -std::numeric_limits<double>::infinity();
  std::uint64_t fixes_accepted = 0;  ///< gate fixes taken since reset
  std::uint64_t fixes_rejected = 0;  ///< gate fixes no map gate matched (Mahalanobis gate)

  [[nodiscard]] std::optional<Eigen::Quaterniond> attitude() const noexcept {
    return attitude_valid ? std::optional<Eigen::Quaterniond>(q_wb) : std::nullopt;
  }
  [[nodiscard]] std::optional<Eigen::Vector3d> position() const noexcept {
    return position_valid ? std::optional<Eigen::Vector3d>(p_world_ned_m) : std::nullopt;
  }
  [[nodiscard]] std::optional<Eigen::Vector3d> velocity() const noexcept {
    return velocity_valid ? std::optional<Eigen::Vector3d>(v_world_ned_mps) : std::nullopt;
  }

  /// The state a host's telemetry gives directly (what PassThroughEstimator reports): each field
  /// valid when the telemetry has it and it is finite; sigmas 0.
  [[nodiscard]] static DroneState from_telemetry(const Telemetry& tel) noexcept {
    DroneState s;
    s.t_s = tel.t_s;
    if (tel.q_wb && tel.q_wb->coeffs().allFinite()) {
      s.q_wb = *tel.q_wb;
      s.attitude_valid = true;
    }
    if (tel.p_world_ned_m && tel.p_world_ned_m->allFinite()) {
      s.p_world_ned_m = *tel.p_world_ned_m;
      s.position_valid = true;
    }
    if (tel.v_world_ned_mps && tel.v_world_ned_mps->allFinite()) {
      s.v_world_ned_mps = *tel.v_world_ned_mps;
      s.velocity_valid = true;
    }
    return s;
  }
};

}  // namespace racetick
