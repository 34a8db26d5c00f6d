// RaceEnv: one PPO training environment on the library's simulator (sim::Simulator, dynamics only, no
// rendering). Each episode draws a track (a shipped one or a random one), a randomised vehicle (mass,
// thrust, drag, motor lag, command latency) and a start (the track's start or before a random gate).
// Perception is synthesised from truth: the next gate's inner corners projected into the camera (pixel
// noise, corner and frame dropouts) and the fused gate (range-scaled bias + jitter), or the map's gate
// from an estimate with the estimator's errors; the gate after it from the map (racetick.obs.v2); the
// observation is ObservationBuilder's, unchanged. Reward: progress to the next gate, pass bonus, crash
// penalty (ends the episode), body-rate and action-smoothness penalties, a term keeping the gate in the
// camera's view.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include "racetick/control/policy/observation.hpp"
#include "racetick/core/drone_state.hpp"
#include "racetick/sim/gate_projection.hpp"
#include "racetick/sim/random.hpp"
#include "racetick/sim/simulator.hpp"
#include "racetick/state/race_state_machine.hpp"
#include "random_track.hpp"

namespace racetick::train_ppo {

struct EnvConfig {
  double shipped_track_probability = 0.5;  ///< else a random track (RandomTrackConfig)
  RandomTrackConfig random{};
  double start_at_gate_probability = 0.7;  ///< start before a random gate instead of the track's start
  double start_distance_min_m = 2.0, start_distance_max_m = 7.0;  ///< before that gate, along its axis
  double start_offset_m = 0.6;       ///< lateral / vertical start offset, uniform +-
  double start_speed_max_mps = 3.0;  ///< along the gate axis, uniform [0, this]
  double start_yaw_noise_rad = 0.3, start_tilt_noise_rad = 0.1;
  /// A random track whose episode starts at its first gate starts, with this probability, from the
  /// track's start pose at rest (the first leg's heading, the gate facing up to max_gate_yaw_rad off
  /// it), as a real course does, instead of before the gate on its axis. 0 (the default) draws nothing.
  double random_track_start_probability = 0.0;
  double seconds_per_gate = 3.0, max_episode_s = 40.0;  ///< time limit: gates to fly * this, capped
  // Vehicle randomisation, relative, uniform +-.
  double mass_spread = 0.1, thrust_spread = 0.1, drag_spread = 0.3, motor_lag_spread = 0.3;
  double max_command_latency_s = 0.02;
  /// The observation's gate source (MlpWeights::observation_gate_source): false, "fused": the fused
  /// gate and this frame's corners, synthesised from truth with the perception errors below; true,
  /// "map": the map's next gate seen from the drone state estimate (truth plus gate_bias_m and
  /// gate_jitter_m as the estimate's position error, velocity and attitude noise) and no corners,
  /// as PolicyController builds it for such a policy.
  bool gate_from_map = false;
  // Perception synthesised from truth.
  /// Each episode misses frames (no detection, no corners) with a probability drawn uniformly in
  /// [0, frame_miss_probability]; a missed frame is followed by another with frame_miss_burst_probability
  /// at least. The vision pipeline loses the corners for several frames at a time at speed and near a
  /// gate, where the truth projection still has them: a policy that leans on the corners crashes there.
  double frame_miss_probability = 0.1, frame_miss_burst_probability = 0.0;
  double corner_drop_probability = 0.05, corner_noise_px = 1.0;
  double gate_bias_m = 0.05, gate_bias_per_m = 0.03;  ///< fused-gate bias (per target), 1 sigma
  double gate_jitter_m = 0.02, velocity_noise_mps = 0.1, attitude_noise_rad = 0.01;
  // Reward.
  double progress_weight = 1.0, pass_bonus = 5.0, crash_penalty = 5.0;
  double body_rate_weight = 2e-3;   ///< per (rad/s)^2 of |omega|^2
  double smoothness_weight = 0.05;  ///< per |a_t - a_{t-1}|^2 (normalised action units)
  double perception_weight = 0.02;  ///< * exp(-angle^4), angle between optical axis and the gate
  double lost_distance_m = 30.0;    ///< farther than this from the next gate: a crash
  double min_altitude_m = 0.2;
  /// The runtime's state machine takes a tilt or a specific-force spike beyond its RECOVER triggers
  /// (RaceStateConfig) as a crash and levels off, whatever the policy commands: in training they end
  /// the episode as a crash, so the policy learns to race inside the envelope it is deployed in.
  double max_tilt_rad = RaceStateConfig{}.crash_tilt_rad;
  double max_specific_force_mps2 = RaceStateConfig{}.crash_accel_mps2;
};

template <class V>
void fields(V& v, EnvConfig& c) {
  v.field("shipped_track_probability", c.shipped_track_probability, 0.0, 1.0);
  v.group("random_track", c.random);
  v.field("start_at_gate_probability", c.start_at_gate_probability, 0.0, 1.0);
  v.field("start_distance_min_m", c.start_distance_min_m, 0.5, 50.0);
  v.field("start_distance_max_m", c.start_distance_max_m, 0.5, 50.0);
  v.field("start_offset_m", c.start_offset_m, 0.0, 10.0);
  v.field("start_speed_max_mps", c.start_speed_max_mps, 0.0, 30.0);
  v.field("start_yaw_noise_rad", c.start_yaw_noise_rad, 0.0, 3.2);
  v.field("start_tilt_noise_rad", c.start_tilt_noise_rad, 0.0, 1.0);
  v.field("random_track_start_probability", c.random_track_start_probability, 0.0, 1.0);
  v.field("seconds_per_gate", c.seconds_per_gate, 0.1, 60.0);
  v.field("max_episode_s", c.max_episode_s, 0.1, 600.0);
  v.field("mass_spread", c.mass_spread, 0.0, 0.5);
  v.field("thrust_spread", c.thrust_spread, 0.0, 0.5);
  v.field("drag_spread", c.drag_spread, 0.0, 0.9);
  v.field("motor_lag_spread", c.motor_lag_spread, 0.0, 0.9);
  v.field("max_command_latency_s", c.max_command_latency_s, 0.0, 0.2);
  v.field("gate_from_map", c.gate_from_map);
  v.field("frame_miss_probability", c.frame_miss_probability, 0.0, 1.0);
  v.field("frame_miss_burst_probability", c.frame_miss_burst_probability, 0.0, 1.0);
  v.field("corner_drop_probability", c.corner_drop_probability, 0.0, 1.0);
  v.field("corner_noise_px", c.corner_noise_px, 0.0, 50.0);
  v.field("gate_bias_m", c.gate_bias_m, 0.0, 5.0);
  v.field("gate_bias_per_m", c.gate_bias_per_m, 0.0, 1.0);
  v.field("gate_jitter_m", c.gate_jitter_m, 0.0, 5.0);
  v.field("velocity_noise_mps", c.velocity_noise_mps, 0.0, 5.0);
  v.field("attitude_noise_rad", c.attitude_noise_rad, 0.0, 0.5);
  v.field("progress_weight", c.progress_weight, 0.0, 100.0);
  v.field("pass_bonus", c.pass_bonus, 0.0, 1000.0);
  v.field("crash_penalty", c.crash_penalty, 0.0, 1000.0);
  v.field("body_rate_weight", c.body_rate_weight, 0.0, 10.0);
  v.field("smoothness_weight", c.smoothness_weight, 0.0, 10.0);
  v.field("perception_weight", c.perception_weight, 0.0, 10.0);
  v.field("lost_distance_m", c.lost_distance_m, 1.0, 1000.0);
  v.field("min_altitude_m", c.min_altitude_m, 0.0, 10.0);
  v.field("max_tilt_rad", c.max_tilt_rad, 0.0, 3.2);
  v.field("max_specific_force_mps2", c.max_specific_force_mps2, 0.0, 1000.0);
}

/// The quick task (tests, `train_ppo --task gate`): one gate 3-6 m ahead on a random straight track,
/// the nominal vehicle, no command latency.
inline EnvConfig one_gate_task() {
  EnvConfig e;
  e.shipped_track_probability = 0.0;
  e.random.gates = 1;
  e.random.max_turn_rad = 0.0;
  e.random.min_height_m = 1.5;
  e.random.max_height_m = 3.5;
  e.random.max_climb_m = 1.0;
  e.start_at_gate_probability = 1.0;
  e.start_distance_min_m = 3.0;
  e.start_distance_max_m = 6.0;
  e.start_speed_max_mps = 1.0;
  e.seconds_per_gate = 4.0;
  e.mass_spread = e.thrust_spread = e.drag_spread = e.motor_lag_spread = 0.0;
  e.max_command_latency_s = 0.0;
  return e;
}

/// What one step did.
struct EnvStep {
  double reward = 0.0;
  bool done = false;       ///< terminal (crash or finished): no bootstrap
  bool truncated = false;  ///< time limit: bootstrap from the value of the last observation
  bool crashed = false;
  bool finished = false;  ///< every gate of the episode flown
  bool passed = false;
  double t_s = 0.0;
};

class RaceEnv {
 public:
  static constexpr int privileged_size = 18;
  using Action = std::array<double, 4>;

  RaceEnv(const std::vector<sim::Track>* shipped, EnvConfig config, std::uint64_t seed)
      : shipped_(shipped), config_(config), rng_(sim::hash_words(seed, 0x656e76ull)) {
    reset();
  }

  [[nodiscard]] const obs::Vector& observation() const noexcept { return builder_.observation(); }
  [[nodiscard]] const std::array<double, privileged_size>& privileged() const noexcept { return priv_; }
  [[nodiscard]] const sim::Simulator& simulator() const noexcept { return *sim_; }
  [[nodiscard]] EnvConfig& config() noexcept { return config_; }
  [[nodiscard]] double hover_throttle() const noexcept { return sim_->hover_throttle(); }

  void reset() {
    const bool shipped =
        shipped_ != nullptr && !shipped_->empty() && rng_.uniform() < config_.shipped_track_probability;
    sim::Track track =
        shipped
            ? (*shipped_)[static_cast<std::size_t>(rng_.uniform() * static_cast<double>(shipped_->size()))]
            : random_track(config_.random, rng_);
    sim::SimConfig sc;
    sc.seed = rng_.next_u64();
    sc.render_frames = false;
    sc.render.noise_sigma = 0.0;  // no noise texture to build: no frames are rendered
    auto spread = [&](double s) { return 1.0 + rng_.uniform(-s, s); };
    sc.quad.mass_kg *= spread(config_.mass_spread);
    sc.quad.thrust_coefficient *= spread(config_.thrust_spread);
    const double drag = spread(config_.drag_spread);
    sc.quad.drag_linear *= drag;
    sc.quad.drag_cubic *= drag;
    sc.quad.motor_time_constant_s *= spread(config_.motor_lag_spread);
    sc.command_latency_s = rng_.uniform(0.0, config_.max_command_latency_s);
    sim_.emplace(sc, std::move(track));
    const sim::Track& t = sim_->track();
    const int total = t.gate_count_total();
    const int first = rng_.uniform() < config_.start_at_gate_probability
                          ? std::min(total - 1, static_cast<int>(rng_.uniform() * total))
                          : 0;
    sim::QuadState s = sim_->state();
    // Draws only when enabled, so that runs made without it keep their random stream.
    const bool from_track_start = t.name == "random" && first == 0 &&
                                  config_.random_track_start_probability > 0.0 &&
                                  rng_.uniform() < config_.random_track_start_probability;
    if (first > 0 || (t.name == "random" && !from_track_start)) {
      const sim::GateSpec& g = t.gates[static_cast<std::size_t>(first % static_cast<int>(t.gates.size()))];
      const Eigen::Matrix3d R = g.R_world_gate();
      const double d = rng_.uniform(config_.start_distance_min_m, config_.start_distance_max_m);
      const double o = config_.start_offset_m;
      s.p_world_ned_m =
          g.p_world_ned_m - d * R.col(2) + rng_.uniform(-o, o) * R.col(0) + rng_.uniform(-o, o) * R.col(1);
      s.p_world_ned_m.z() = std::min(s.p_world_ned_m.z(), -0.8);
      s.v_world_ned_mps = rng_.uniform(0.0, config_.start_speed_max_mps) * R.col(2);
      const Eigen::Vector3d to_gate = g.p_world_ned_m - s.p_world_ned_m;
      const double yaw = std::atan2(to_gate.y(), to_gate.x());
      s.q_wb = Eigen::AngleAxisd(yaw + noise(config_.start_yaw_noise_rad), Eigen::Vector3d::UnitZ()) *
               Eigen::AngleAxisd(noise(config_.start_tilt_noise_rad), Eigen::Vector3d::UnitY()) *
               Eigen::AngleAxisd(noise(config_.start_tilt_noise_rad), Eigen::Vector3d::UnitX());
    }
    sim_->set_gates_passed(first);
    sim_->set_state(s);
    gates_to_fly_ = total - first;
    frame_miss_p_ = rng_.uniform(0.0, config_.frame_miss_probability);
    missed_last_frame_ = false;
    time_limit_s_ = std::min(config_.max_episode_s, config_.seconds_per_gate * gates_to_fly_ + 1.0);
    telemetry_ = sim_->last().telemetry;
    last_command_ = Command{sim_->hover_throttle(), 0.0, 0.0, 0.0, CommandMode::rate};
    new_target();
    distance_ = target_distance(sim_->last().next_gate_index);
    closest_ = distance_;
    transit_ = false;
    observe();
  }

  EnvStep step(const Action& a) {
    const int target = sim_->last().next_gate_index;
    const Command cmd{a[0], a[1], a[2], a[3], CommandMode::rate};
    const sim::SimStep& s = sim_->step(cmd);
    EnvStep out;
    out.t_s = s.t_s;
    double r = config_.progress_weight * (distance_ - target_distance(target));
    if (s.gate_passed_this_step) {
      out.passed = true;
      r += config_.pass_bonus;
      new_target();
      transit_ = false;
      closest_ = 1e9;
    }
    distance_ = target_distance(s.next_gate_index);
    const double da0 = a[0] - last_command_.throttle, da1 = a[1] - last_command_.roll,
                 da2 = a[2] - last_command_.pitch, da3 = a[3] - last_command_.yaw;
    r -= config_.smoothness_weight * (da0 * da0 + da1 * da1 + da2 * da2 + da3 * da3);
    r -= config_.body_rate_weight * s.state.omega_frd_radps.squaredNorm();
    r += config_.perception_weight * std::exp(-std::pow(view_angle(s.next_gate_index), 4));
    out.finished = s.finished;
    out.crashed =
        !s.finished && (s.collided_this_step || -s.state.p_world_ned_m.z() < config_.min_altitude_m ||
                        distance_ > config_.lost_distance_m || !s.state.p_world_ned_m.allFinite() ||
                        tilt_rad(s.state.q_wb) > config_.max_tilt_rad ||
                        s.telemetry.accel_frd_mps2.norm() > config_.max_specific_force_mps2);
    if (out.crashed) r -= config_.crash_penalty;
    out.done = out.crashed || out.finished;
    out.truncated = !out.done && s.t_s >= time_limit_s_;
    out.reward = r;
    telemetry_ = s.telemetry;
    last_command_ = cmd;
    observe();
    return out;
  }

 private:
  double noise(double half_width) noexcept { return rng_.uniform(-half_width, half_width); }
  Eigen::Vector3d normal3() noexcept { return {rng_.normal(), rng_.normal(), rng_.normal()}; }

  double target_distance(int gate) const {
    return (sim_->track().gates[static_cast<std::size_t>(gate)].p_world_ned_m - sim_->state().p_world_ned_m)
        .norm();
  }
  /// Angle between the camera's optical axis and the direction to the gate centre, rad.
  double view_angle(int gate) const {
    const sim::QuadState& s = sim_->state();
    const Eigen::Vector3d axis =
        s.q_wb * (sim_->config().camera.T_body_cam.linear() * Eigen::Vector3d::UnitZ());
    const Eigen::Vector3d d =
        sim_->track().gates[static_cast<std::size_t>(gate)].p_world_ned_m - s.p_world_ned_m;
    const double n = d.norm();
    return n > 1e-6 ? std::acos(std::clamp(axis.dot(d) / n, -1.0, 1.0)) : 0.0;
  }
  void new_target() { gate_bias_unit_ = normal3(); }

  void observe() {
    const sim::Simulator& sm = *sim_;
    const sim::QuadState& s = sm.state();
    const sim::Track& t = sm.track();
    const int gi = sm.last().next_gate_index;
    const Eigen::Isometry3d T_wg = t.T_world_gate(static_cast<std::size_t>(gi));
    const Eigen::Matrix3d R_bw = s.q_wb.toRotationMatrix().transpose();
    const Eigen::Vector3d d_world = T_wg.translation() - s.p_world_ned_m;
    const double range = d_world.norm();
    // The estimator's attitude, the fuser's gate: truth plus the modelled errors.
    const Eigen::Vector3d e = config_.attitude_noise_rad * normal3();
    drone_ = DroneState{};
    drone_.q_wb = (s.q_wb * Eigen::Quaterniond(Eigen::AngleAxisd(e.norm(), e.normalized()))).normalized();
    if (!(e.norm() > 0.0)) drone_.q_wb = s.q_wb;
    drone_.attitude_valid = true;
    drone_.t_s = sm.last().t_s;
    gate_ = FusedGate{};
    gate_.valid = true;
    gate_.p_body_gate_m = R_bw * d_world +
                          (config_.gate_bias_m + config_.gate_bias_per_m * range) * gate_bias_unit_ +
                          config_.gate_jitter_m * normal3();
    gate_.n_body_gate = R_bw * T_wg.linear().col(2);
    gate_.v_body_mps = R_bw * s.v_world_ned_mps + config_.velocity_noise_mps * normal3();
    gate_.t_s = drone_.t_s;
    // This frame's corners: the truth stages' projection and visibility rule, plus noise and dropouts.
    const Camera& cam = sm.config().camera;
    const Eigen::Isometry3d T_cam_world = (s.T_world_body() * cam.T_body_cam).inverse();
    const sim::GateProjection p = sim::project_gate(cam, sm.config().gate, T_cam_world * T_wg, 0.3);
    corners_.reset();
    detected_ = false;
    // The map's gates from the estimate: the position error does not grow with the range, the
    // attitude error turns the whole vector (drone_.q_wb's noise, applied here as in flight).
    const Eigen::Vector3d p_est =
        s.p_world_ned_m + config_.gate_bias_m * gate_bias_unit_ + config_.gate_jitter_m * normal3();
    const Eigen::Matrix3d R_bw_est = drone_.q_wb.toRotationMatrix().transpose();
    // racetick.obs.v2: the gate after the target, as PolicyController takes it from the map.
    next_gate_ = FusedGate{};
    if (sm.last().gates_passed + 1 < t.gate_count_total()) {
      const Eigen::Isometry3d T_wn = t.T_world_gate(static_cast<std::size_t>(gi + 1) % t.gates.size());
      next_gate_.valid = true;
      next_gate_.p_body_gate_m = R_bw_est * (T_wn.translation() - p_est);
      next_gate_.n_body_gate = R_bw_est * T_wn.linear().col(2);
    }
    if (config_.gate_from_map) {
      gate_.p_body_gate_m = R_bw_est * (T_wg.translation() - p_est);
      gate_.n_body_gate = R_bw_est * T_wg.linear().col(2);
      gate_.v_body_mps = R_bw_est * s.v_world_ned_mps + config_.velocity_noise_mps * normal3();
    }
    const double miss_p =
        missed_last_frame_ ? std::max(frame_miss_p_, config_.frame_miss_burst_probability) : frame_miss_p_;
    const bool missed = rng_.uniform() < miss_p;
    missed_last_frame_ = missed;
    if (p.all_in_front && p.facing && !missed && !config_.gate_from_map) {
      GateCorners c;
      int seen = 0;
      for (std::size_t k = 0; k < corner_count; ++k) {
        c.px[k] = p.corners_px[k] + config_.corner_noise_px * Eigen::Vector2d(rng_.normal(), rng_.normal());
        c.visible[k] = p.in_image[k] && rng_.uniform() >= config_.corner_drop_probability;
        seen += c.visible[k] ? 1 : 0;
      }
      if (seen >= 2) {
        c.confidence = 1.0;
        corners_ = c;
        detected_ = true;
      }
    }
    // The state machine's view: TRANSIT once close and closing, APPROACH otherwise.
    const double closing = range > 1e-6 ? d_world.dot(s.v_world_ned_mps) / range : 0.0;
    if (range < 2.5 && closing > 0.3 && range < closest_) transit_ = true;
    closest_ = std::min(closest_, range);
    const ControlInput in{telemetry_,
                          drone_,
                          gate_,
                          corners_,
                          cam,
                          last_command_,
                          transit_ ? RaceState::transit : RaceState::approach,
                          detected_,
                          sm.last().gates_passed,
                          sm.camera_period_s()};
    builder_.build(in, &next_gate_);
    // The critic's privileged state: truth in the target gate's frame, the gate after it, progress.
    const Eigen::Isometry3d T_gw = T_wg.inverse();
    const Eigen::Vector3d p_g = T_gw * s.p_world_ned_m, v_g = T_gw.linear() * s.v_world_ned_mps;
    const std::size_t next = static_cast<std::size_t>(gi + 1) % t.gates.size();
    const bool has_next = sm.last().gates_passed + 1 < t.gate_count_total();
    const Eigen::Vector3d n_g =
        has_next ? Eigen::Vector3d(T_gw * t.gates[next].p_world_ned_m) : Eigen::Vector3d::Zero();
    const Eigen::Vector3d g_b = R_bw * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d w = s.omega_frd_radps / 10.0;
    const double left = static_cast<double>(t.gate_count_total() - sm.last().gates_passed);
    priv_ = {p_g.x() / 10.0, p_g.y() / 10.0,
             p_g.z() / 10.0, v_g.x() / 10.0,
             v_g.y() / 10.0, v_g.z() / 10.0,
             n_g.x() / 10.0, n_g.y() / 10.0,
             n_g.z() / 10.0, w.x(),
             w.y(),          w.z(),
             g_b.x(),        g_b.y(),
             g_b.z(),        (time_limit_s_ - sm.last().t_s) / 10.0,
             left / 10.0,    has_next ? 1.0 : 0.0};
  }

  const std::vector<sim::Track>* shipped_;
  EnvConfig config_;
  sim::Rng rng_;
  std::optional<sim::Simulator> sim_;
  ObservationBuilder builder_;
  Telemetry telemetry_;
  DroneState drone_;
  FusedGate gate_, next_gate_;
  std::optional<GateCorners> corners_;
  Command last_command_{};
  bool detected_ = false, transit_ = false;
  Eigen::Vector3d gate_bias_unit_ = Eigen::Vector3d::Zero();
  double distance_ = 0.0, closest_ = 1e9, time_limit_s_ = 10.0;
  double frame_miss_p_ = 0.0;  ///< this episode's
  bool missed_last_frame_ = false;
  int gates_to_fly_ = 1;
  std::array<double, privileged_size> priv_{};
};

}  // namespace racetick::train_ppo
