// The DAgger controller of the policy distillation: the expert (PID pilot, its angle commands turned
// into body rates as the flight controller's angle mode would) labels every tick; the executed action
// is the expert's or, once a policy exists, the policy's.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <span>

#include "mlp_trainer.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/policy/policy_controller.hpp"

namespace racetick::train_policy {

/// Angle-mode command -> rate-mode command, as the simulated flight controller's angle mode does it
/// (attitude error on SO(3) times attitude_p), normalised by the rate limits.
Command angle_to_rate(const Command& a, const Eigen::Quaterniond& q_wb, const CommandLimits& lim,
                      double attitude_p) {
  const Eigen::Matrix3d R = q_wb.normalized().toRotationMatrix();
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  const Eigen::Matrix3d R_sp = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(a.pitch * lim.max_tilt_rad, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(a.roll * lim.max_tilt_rad, Eigen::Vector3d::UnitX()))
                                   .toRotationMatrix();
  const Eigen::Matrix3d E = 0.5 * (R_sp.transpose() * R - R.transpose() * R_sp);
  const double p = -attitude_p * E(2, 1);
  const double q = -attitude_p * E(0, 2);
  const double r = a.yaw * lim.max_yaw_rate_radps;
  return Command{a.throttle, std::clamp(p / lim.max_roll_rate_radps, -1.0, 1.0),
                 std::clamp(q / lim.max_pitch_rate_radps, -1.0, 1.0),
                 std::clamp(r / lim.max_body_yaw_rate_radps, -1.0, 1.0), CommandMode::rate};
}

/// The expert (PID pilot + rate conversion) labels every tick; the executed action is the expert's
/// or, once a policy exists, the policy's (DAgger). Samples are recorded when the estimate is valid.
class DaggerController {
 public:
  DaggerController(PidPilotConfig pilot, CommandLimits limits, double attitude_p, PolicyControllerConfig pcfg,
                   const MlpWeights* policy, Dataset* data)
      : expert_(pilot), limits_(limits), attitude_p_(attitude_p), pcfg_(pcfg), data_(data) {
    if (policy != nullptr) policy_.emplace(*policy);
  }
  void reset() noexcept { expert_.reset(); }
  Command compute(const ControlInput& in) noexcept {
    const obs::Vector& o = builder_.build(in);
    // The pilot holds its TRANSIT pitch from its own previous angle command.
    const ControlInput expert_in{
        in.telemetry, in.drone,           in.gate,         in.corners, in.camera, last_expert_angle_,
        in.state,     in.target_detected, in.gates_passed, in.dt_s};
    const Command angle = expert_.compute(expert_in);
    last_expert_angle_ = angle;
    if (!in.gate.valid) return level_rate_command(in.drone.q_wb, pcfg_);
    const Command expert = angle_to_rate(angle, in.drone.q_wb, limits_, attitude_p_);
    if (data_ != nullptr) {
      data_->x.push_back(o);
      data_->y.push_back({std::clamp(expert.throttle, 0.0, 1.0), expert.roll, expert.pitch, expert.yaw});
    }
    if (policy_) {
      std::array<double, 4> a{};
      // The distilled policy is racetick.obs.v1: the first obs::size numbers.
      if (policy_->forward(std::span<const double>(o.data(), obs::size), a))
        return Command{a[0], a[1], a[2], a[3], CommandMode::rate};
    }
    return expert;
  }

 private:
  PidPilot expert_;
  CommandLimits limits_;
  double attitude_p_;
  PolicyControllerConfig pcfg_;
  std::optional<MlpPolicy> policy_;
  ObservationBuilder builder_;
  Dataset* data_;
  Command last_expert_angle_{};
};

}  // namespace racetick::train_policy
