// PolicyController: the VQ2 controller. Builds the racetick.obs.v1 or v2 observation, runs the MLP policy
// (deterministic mean action) and returns a rate-mode command (collective thrust + body rates).
// A policy whose weights say `observation.gate_source: "map"` sees the map's target gate from the
// drone state estimate instead of the fused (perception) gate, and no corners: perception then feeds
// the estimator and the state machine's count, not the policy (the map is required). A policy of
// layout racetick.obs.v2 also sees the gate after its target, from the map. When the gate
// is invalid, or the network's output is not finite, it flies a safe level-off instead (rate mode,
// hover throttle), and counts it.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "racetick/concepts/controller.hpp"
#include "racetick/control/map_gate_target.hpp"
#include "racetick/control/policy/mlp_policy.hpp"
#include "racetick/control/policy/observation.hpp"
#include "racetick/core/command.hpp"
#include "racetick/core/gate.hpp"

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
  /// `map`: the track; required when the policy's gate source is "map" (throws otherwise).
  explicit PolicyController(MlpPolicy policy, PolicyControllerConfig config = {},
                            const std::optional<TrackMap>& map = std::nullopt)
      : policy_(std::move(policy)), config_(config) {
    const std::string& layout = policy_.weights().observation_layout;
    const bool v1 = layout == obs::layout_name, v2 = layout == obs::layout_v2_name;
    if (!v1 && !v2) {
      throw std::runtime_error("PolicyController: the policy's observation.layout is \"" + layout +
                               "\", expected \"" + obs::layout_name + "\" or \"" + obs::layout_v2_name +
                               "\"");
    }
    const std::size_t size = v1 ? obs::size : obs::size_v2;
    if (policy_.observation_size() != static_cast<int>(size)) {
      throw std::runtime_error("PolicyController: the policy's observation.size is " +
                               std::to_string(policy_.observation_size()) + ", expected " +
                               std::to_string(size) + " (" + layout + ")");
    }
    size_ = size;
    next_gate_ = v2;
    map_source_ = policy_.weights().observation_gate_source == "map";
    if (map_source_ && (!map || map->gates.empty())) {
      throw std::runtime_error(
          "PolicyController: the policy's observation.gate_source is \"map\": it needs the track map "
          "(race_sim: without --no-map)");
    }
    if (map && !map->gates.empty()) target_ = MapGateTarget(*map, 0.5 * GateModel{}.inner_size_m);
  }

  static PolicyController from_json(const std::string& path, PolicyControllerConfig config = {},
                                    const std::optional<TrackMap>& map = std::nullopt) {
    try {
      return PolicyController(MlpPolicy::from_json(path), config, map);
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      if (what.rfind(path, 0) == 0) throw;  // already names the file
      throw std::runtime_error(path + ": " + what);
    }
  }

  void reset() noexcept {}

  Command compute(const ControlInput& in) noexcept {
    if (!map_source_ && !next_gate_) return run(in, nullptr);
    const DroneState& d = in.drone;
    const bool estimate = !target_.empty() && map_estimate_usable(d);
    next_gate_obs_ = FusedGate{};
    if (!estimate) {
      // No position estimate (or no map): the fused gate, and no gate after it. A map-source
      // policy gets no corners either (it never saw them), counted.
      if (!map_source_) return run(in, nullptr);
      ++map_fallbacks_;
      const ControlInput fused{in.telemetry,    in.drone, in.gate, no_corners_,     in.camera,
                               in.last_command, in.state, false,   in.gates_passed, in.dt_s};
      return run(fused, nullptr);
    }
    const int target = target_.update(in.gates_passed, d.p_world_ned_m);
    map_target_ = target;
    const Eigen::Matrix3d R_bw = d.q_wb.normalized().toRotationMatrix().transpose();
    auto seen_from_estimate = [&](int gate, FusedGate& out) {
      out = FusedGate{};
      if (gate < 0 || gate >= target_.total_gates()) return;
      const planning::GateOpening& g = target_.gate(gate);
      out.valid = true;
      out.p_body_gate_m = R_bw * (g.centre_world_ned_m - d.p_world_ned_m);
      out.n_body_gate = R_bw * g.R_world_gate.col(2);
      out.v_body_mps = R_bw * d.v_world_ned_mps;
      out.t_s = d.t_s;
    };
    if (next_gate_) seen_from_estimate(target + 1, next_gate_obs_);
    if (!map_source_) return run(in, &next_gate_obs_);
    seen_from_estimate(target, map_gate_);
    const ControlInput mapped{in.telemetry,    in.drone, map_gate_, no_corners_,     in.camera,
                              in.last_command, in.state, false,     in.gates_passed, in.dt_s};
    return run(mapped, &next_gate_obs_);
  }

  [[nodiscard]] const ObservationBuilder& observation_builder() const noexcept { return builder_; }
  [[nodiscard]] const MlpPolicy& policy() const noexcept { return policy_; }
  [[nodiscard]] bool map_gate_source() const noexcept { return map_source_; }
  /// With a map and an estimate: the race-order target gate of the last tick (-1 before the first).
  [[nodiscard]] int map_target() const noexcept { return map_target_; }
  /// Map gate source: ticks without a position estimate, flown on the fused gate.
  [[nodiscard]] std::uint64_t map_fallbacks() const noexcept { return map_fallbacks_; }
  [[nodiscard]] std::uint64_t fallbacks() const noexcept { return fallbacks_; }
  [[nodiscard]] std::uint64_t non_finite_outputs() const noexcept { return non_finite_outputs_; }

 private:
  Command run(const ControlInput& in, const FusedGate* next_gate) noexcept {
    const obs::Vector& o = builder_.build(in, next_gate);
    if (!in.gate.valid) {
      ++fallbacks_;
      return level_rate_command(in.drone.q_wb, config_);
    }
    std::array<double, MlpWeights::action_size> a{};
    if (!policy_.forward(std::span<const double>(o.data(), size_), a)) {
      ++non_finite_outputs_;
      return level_rate_command(in.drone.q_wb, config_);
    }
    return Command{a[0], a[1], a[2], a[3], CommandMode::rate};
  }

  MlpPolicy policy_;
  PolicyControllerConfig config_;
  ObservationBuilder builder_;
  std::size_t size_ = obs::size;  ///< the policy's layout: v1 or v2
  bool next_gate_ = false;        ///< v2: the gate after the target, from the map
  bool map_source_ = false;
  MapGateTarget target_;  ///< the map's gates (empty without a map)
  FusedGate map_gate_{}, next_gate_obs_{};
  std::optional<GateCorners> no_corners_{};
  int map_target_ = -1;
  std::uint64_t map_fallbacks_ = 0;
  std::uint64_t fallbacks_ = 0;
  std::uint64_t non_finite_outputs_ = 0;
};

static_assert(Controller<PolicyController>, "PolicyController must model racetick::Controller");

}  // namespace racetick
