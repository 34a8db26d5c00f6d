// PassThroughEstimator: the StateEstimator of a host that reports attitude, position and velocity
// itself (VQ1): the state is the latest telemetry (attitude from the latest IMU sample that has
// one until the frame's telemetry arrives). Gate fixes are ignored; nothing is integrated.
#pragma once

#include "racetick/concepts/state_estimator.hpp"
#include "racetick/core/drone_state.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick {

class PassThroughEstimator {
 public:
  void propagate(const ImuSample& s) noexcept {
    state_.t_s = s.t_s;
    if (s.q_wb && s.q_wb->coeffs().allFinite()) {
      state_.q_wb = *s.q_wb;
      state_.attitude_valid = true;
    }
  }

  void telemetry_update(const Telemetry& tel) noexcept {
    const DroneState imu = state_;
    state_ = DroneState::from_telemetry(tel);
    if (!state_.attitude_valid && imu.attitude_valid) {
      state_.q_wb = imu.q_wb;
      state_.attitude_valid = true;
    }
  }

  void gate_update(const GateFix&) noexcept {}
  [[nodiscard]] DroneState state() const noexcept { return state_; }
  void reset() noexcept { state_ = DroneState{}; }

 private:
  DroneState state_;
};

static_assert(StateEstimator<PassThroughEstimator>);

}  // namespace racetick
