// PolicyController: the VQ2 controller. Builds the racetick.obs.v1 observation, runs the MLP policy
// (deterministic mean action) and returns a rate-mode command (collective thrust + body rates).
// When the fused estimate is invalid, or the network's output is not finite, it flies a safe
// level-off instead (rate mode, hover throttle), and counts it.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>

#include "racetick/concepts/controller.hpp"
#include "racetick/control/policy/mlp_policy.hpp"
#include "racetick/control/policy/observation.hpp"
#include "racetick/core/command.hpp"

namespace racetick {

struct PolicyControllerConfig {
  double hover_throttle = 0.45;  ///< vehicle's hover collective (the fallback's throttle)
  double level_rate_gain = 4.0;  ///< fallback: body rate (rad/s) per radian of tilt
  double max_compensated_tilt_rad = 1.0;
  CommandLimits limits{};  ///< body-rate scales, to normalise the fallback's rates
};

/// Rate-mode command that levels the drone: body rates proportional to the roll/pitch angles, no
/// yaw rate, hover throttle / cos(tilt). Used by the policy controller's fallback and by the
/// trainer's expert when it has no estimate.
inline Command level_rate_command(const Eigen::Quaterniond& q_wb, const PolicyControllerConfig& c) noexcept {
  Eigen::Quaterniond q = q_wb;
  if (!q.coeffs().allFinite() || q.norm() < 1e-6) q = Eigen::Quaterniond::Identity();
  q.normalize();
  const Eigen::Vector3d g_body = q.inverse() * Eigen::Vector3d::UnitZ();
  const double roll = std::atan2(g_body.y(), g_body.z());
  const double pitch = std::asin(std::clamp(-g_body.x(), -1.0, 1.0));
  const double tilt = std::acos(std::clamp(g_body.z(), -1.0, 1.0));
  const double thr = c.hover_throttle / std::cos(std::clamp(tilt, 0.0, c.max_compensated_tilt_rad));
  const double p = -c.level_rate_gain * roll / c.limits.max_roll_rate_radps;
  const double qr = -c.level_rate_gain * pitch / c.limits.max_pitch_rate_radps;
  return Command{thr, std::clamp(p, -1.0, 1.0), std::clamp(qr, -1.0, 1.0), 0.0, CommandMode::rate};
}

class PolicyController {
 public:
  explicit PolicyController(MlpPolicy policy, PolicyControllerConfig config = {})
      : policy_(std::move(policy)), config_(config) {
    if (policy_.observation_size() != static_cast<int>(obs::size)) {
      throw std::runtime_error("PolicyController: the policy's observation.size is " +
                               std::to_string(policy_.observation_size()) + ", expected " +
                               std::to_string(obs::size) + " (" + obs::layout_name + ")");
    }
    if (policy_.weights().observation_layout != obs::layout_name) {
      throw std::runtime_error("PolicyController: the policy's observation.layout is \"" +
                               policy_.weights().observation_layout + "\", expected \"" + obs::layout_name +
                               "\"");
    }
  }

  static PolicyController from_json(const std::string& path, PolicyControllerConfig config = {}) {
    try {
      return PolicyController(MlpPolicy::from_json(path), config);
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      if (what.rfind(path, 0) == 0) throw;  // already names the file
      throw std::runtime_error(path + ": " + what);
    }
  }

  void reset() noexcept {}

  Command compute(const ControlInput& in) noexcept {
    const obs::Vector& o = builder_.build(in);
    if (!in.gate.valid) {
      ++fallbacks_;
      return level_rate_command(in.drone.q_wb, config_);
    }
    std::array<double, MlpWeights::action_size> a{};
    if (!policy_.forward(o, a)) {
      ++non_finite_outputs_;
      return level_rate_command(in.drone.q_wb, config_);
    }
    return Command{a[0], a[1], a[2], a[3], CommandMode::rate};
  }

  [[nodiscard]] const ObservationBuilder& observation_builder() const noexcept { return builder_; }
  [[nodiscard]] const MlpPolicy& policy() const noexcept { return policy_; }
  [[nodiscard]] std::uint64_t fallbacks() const noexcept { return fallbacks_; }
  [[nodiscard]] std::uint64_t non_finite_outputs() const noexcept { return non_finite_outputs_; }

 private:
  MlpPolicy policy_;
  PolicyControllerConfig config_;
  ObservationBuilder builder_;
  std::uint64_t fallbacks_ = 0;
  std::uint64_t non_finite_outputs_ = 0;
};

static_assert(Controller<PolicyController>, "PolicyController must model racetick::Controller");

}  // namespace racetick
