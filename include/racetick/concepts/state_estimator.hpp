// StateEstimator: the drone's own attitude, velocity and position (DroneState), run by RaceTick
// before anything that reads them:
//   void propagate(const ImuSample&) noexcept;          // every IMU sample, in time order
//   void telemetry_update(const Telemetry&) noexcept;   // once per frame, what the host gives
//   void gate_update(const GateFix&) noexcept;          // a square-PnP pose of a gate this frame
//   DroneState state() const noexcept;                  // the current belief
//   void reset() noexcept;
// PassThroughEstimator (estimation/pass_through_estimator.hpp) reports the host's telemetry as is.
#pragma once

#include <Eigen/Geometry>
#include <concepts>

#include "racetick/core/drone_state.hpp"
#include "racetick/core/fused_gate.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick {

/// One frame's gate observation for the estimator: the gate's pose in the camera frame (square
/// PnP, before SAMD) and what the race knows about which gate it should be.
struct GateFix {
  GatePose pose_cam;
  Eigen::Isometry3d T_body_cam = Eigen::Isometry3d::Identity();
  /// Map index of the gate the race flies next (-1: unknown). A hint only: the estimator
  /// associates the fix with the map gate nearest its prediction.
  int expected_gate = -1;
  double confidence = 1.0;  ///< detection confidence [0, 1]
  /// The fuser's target estimate after this frame's vision update (relative position and
  /// velocity of the gate in the body frame); an estimator may use its velocity when no map gate
  /// matches the fix.
  FusedGate fused;
  double t_s = 0.0;
};

template <class T>
concept StateEstimator = requires(T& est, const T& const_est, const ImuSample& imu, const Telemetry& tel,
                                  const GateFix& fix) {
  { est.propagate(imu) }
  noexcept;
  { est.telemetry_update(tel) }
  noexcept;
  { est.gate_update(fix) }
  noexcept;
  { const_est.state() }
  noexcept->std::convertible_to<DroneState>;
  { est.reset() }
  noexcept;
};

}  // namespace racetick
