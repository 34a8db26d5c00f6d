// TrajectoryPilot: the VQ1 racing controller. Every tick it replans a minimum-time point-mass
// trajectory (planning/gate_sequence_planner.hpp) from the drone state through the next gates of the
// map, then tracks it: the reference acceleration plus PID feedback on the position and velocity
// errors (and the drag the point mass ignores) gives the thrust vector; differential flatness turns it
// into a desired attitude (nose towards the target gate) and collective; body rates come from the
// attitude error plus the reference's rotation (rate mode, CTBR: no 55 deg tilt cap). Without a map or
// a position and velocity estimate it flies the PidPilot. Allocation-free after construction.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "racetick/concepts/controller.hpp"
#include "racetick/control/detail/flatness.hpp"
#include "racetick/control/map_gate_target.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/core/command.hpp"
#include "racetick/core/track_map.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/planning/gate_sequence_planner.hpp"

namespace racetick {

/// The vehicle as the pilot models it (the host fills it from its airframe; defaults: the
/// simulator's default quad, data/quad/racer_5inch.json).
struct TrajectoryVehicle {
  double thrust_accel_max_mps2 = 44.16;  ///< max collective thrust / mass (4 x 8.28 N / 0.75 kg)
  double mass_kg = 0.75;
  Eigen::Vector3d drag_linear{0.08, 0.08, 0.12};     ///< body FRD, N / (m/s)
  Eigen::Vector3d drag_cubic{1.5e-3, 1.5e-3, 2e-3};  ///< body FRD, N / (m/s)^3
};

template <class V>
void fields(V& v, TrajectoryVehicle& c) {
  v.field("thrust_accel_max_mps2", c.thrust_accel_max_mps2, 10.0, 500.0);
  v.field("mass_kg", c.mass_kg, 0.01, 100.0);
  v.field("drag_linear", c.drag_linear, 0.0, 100.0);
  v.field("drag_cubic", c.drag_cubic, 0.0, 100.0);
}

/// Margins, gains and planner settings. Defaults are data/config/trajectory_pilot.json (a test holds
/// them equal); docs/racing.md explains how to tune them.
struct TrajectoryPilotConfig {
  // The plan: what share of the vehicle it may use.
  double thrust_fraction = 0.7;    ///< of the thrust acceleration, for the plan (the rest: drag, feedback)
  double speed_max_mps = 12.0;     ///< per-axis speed cap of the plan (below the drag-limited top speed)
  double plan_max_tilt_rad = 1.1;  ///< tilt cap of the plan's thrust axis
  int horizon_gates = 3;           ///< gates planned ahead (<= 6)
  double gate_margin_m = 0.7;      ///< passing point inside the opening's edge by this much (+-5 cm)
  double opening_half_m = 0.75;    ///< half the opening (GateModel::inner_size_m / 2)
  double through_speed_min_mps = 2.0;
  double through_cone_rad = 0.6;      ///< velocity through a gate within this angle of its axis
  double approach_distance_m = 0.0;   ///< an approach opening this far before each gate (0: none)
  double tube_half_m = 0.35;          ///< within tube_depth_m of a gate's plane the path stays this
  double tube_depth_m = 1.0;          ///< close to the centre (per axis of the gate)
  double tube_weight_s_per_m = 10.0;  ///< the planner's cost of a metre outside (0: unchecked)
  int cold_iterations = 40;
  int warm_iterations = 3;
  int redistribution_rounds = 1;
  // Tracking.
  double position_gain = 9.0;           ///< 1/s^2 on the position error
  double velocity_gain = 6.0;           ///< 1/s on the velocity error
  double position_integral_gain = 0.5;  ///< 1/s^3 on the integrated position error
  double integral_limit_mps2 = 2.0;     ///< |integral term| cap
  double feedback_limit_mps2 = 15.0;    ///< |feedback acceleration| cap
  double reanchor_position_m = 1.0;     ///< replan from the estimate (not the reference) beyond this error
  double reanchor_velocity_mps = 2.5;
  double lead_s = 0.15;              ///< the reference acceleration is taken this far ahead (attitude lag)
  double yaw_axis_distance_m = 3.0;  ///< nearer the target (horizontally), the nose follows its axis
  double attitude_gain = 10.0;       ///< roll/pitch rate (rad/s) per rad of attitude error
  double yaw_gain = 3.0;             ///< yaw rate (rad/s) per rad of heading error
  double rate_feedforward = 1.0;     ///< scale of the reference's body-rate feed-forward
  double yaw_weight = 0.5;           ///< heading share of the attitude error (< 1: tilt first)
  double max_tilt_rad = 1.2;         ///< commanded thrust axis tilt cap
  double min_collective_fraction = 0.3;  ///< collective at least this share of the demand when misaligned
  /// The tilt past which a race flown by this pilot has lost the drone: the state machine's attitude-
  /// excursion RECOVER (RaceStateConfig::crash_tilt_rad; harness::fit_to_trajectory_pilot sets it).
  /// Its 80 deg default is the angle-mode PID pilot's 55 deg cap plus 25; in rate mode a flip through a
  /// gate's turn overshoots max_tilt_rad, by up to 96 deg measured (split_s and circuit on the ESKF's
  /// estimate), and an 80 deg RECOVER mid-flip levels off at speed into the frame. 110 deg.
  double excursion_tilt_rad = 1.92;
  TrajectoryVehicle vehicle{};

  static TrajectoryPilotConfig from_json(const std::string& path) {
    return from_json(json_fields::load_file(path), path);
  }
  static TrajectoryPilotConfig from_json(const nlohmann::json& j, const std::string& file) {
    TrajectoryPilotConfig c;
    config_from_json(j, file, "", c, /*strict=*/true);
    return c;
  }
  [[nodiscard]] nlohmann::json to_json() const { return config_to_json(*this); }

  [[nodiscard]] planning::PlannerConfig planner() const noexcept {
    planning::PlannerConfig p;
    p.opening_half_m = opening_half_m;
    p.gate_margin_m = gate_margin_m;
    p.through_speed_min_mps = through_speed_min_mps;
    p.through_cone_rad = through_cone_rad;
    p.cold_iterations = cold_iterations;
    p.warm_iterations = warm_iterations;
    p.redistribution_rounds = redistribution_rounds;
    p.tube_half_m = tube_half_m;
    p.tube_depth_m = tube_depth_m;
    p.tube_weight_s_per_m = tube_weight_s_per_m;
    return p;
  }
  [[nodiscard]] planning::PointMassLimits limits() const noexcept {
    planning::PointMassLimits l;
    l.thrust_accel_max_mps2 = thrust_fraction * vehicle.thrust_accel_max_mps2;
    l.speed_max_mps = speed_max_mps;
    l.max_tilt_rad = plan_max_tilt_rad;
    return l;
  }
};

inline constexpr int trajectory_max_horizon = 6;

template <class V>
void fields(V& v, TrajectoryPilotConfig& c) {
  v.format("racetick.trajectory_pilot", 1);
  v.allow("description");
  v.section("plan", [&] {
    v.field("thrust_fraction", c.thrust_fraction, 0.05, 1.0);
    v.field("speed_max_mps", c.speed_max_mps, 0.5, 100.0);
    v.field("max_tilt_rad", c.plan_max_tilt_rad, 0.1, 0.5 * std::numbers::pi);
    v.field("horizon_gates", c.horizon_gates, 1, trajectory_max_horizon);
    v.field("gate_margin_m", c.gate_margin_m, 0.0, 5.0);
    v.field("opening_half_m", c.opening_half_m, 0.05, 5.0);
    v.field("through_speed_min_mps", c.through_speed_min_mps, 0.0, 50.0);
    v.field("through_cone_rad", c.through_cone_rad, 0.05, 0.5 * std::numbers::pi);
    v.field("approach_distance_m", c.approach_distance_m, 0.0, 10.0);
    v.field("tube_half_m", c.tube_half_m, 0.0, 5.0);
    v.field("tube_depth_m", c.tube_depth_m, 0.0, 5.0);
    v.field("tube_weight_s_per_m", c.tube_weight_s_per_m, 0.0, 1000.0);
    v.field("cold_iterations", c.cold_iterations, 0, 1000);
    v.field("warm_iterations", c.warm_iterations, 0, 100);
    v.field("redistribution_rounds", c.redistribution_rounds, 0, 10);
    v.check(c.gate_margin_m < c.opening_half_m, "gate_margin_m", "a value < plan.opening_half_m",
            c.gate_margin_m);
  });
  v.section("tracking", [&] {
    v.field("position_gain", c.position_gain, 0.0, 100.0);
    v.field("velocity_gain", c.velocity_gain, 0.0, 100.0);
    v.field("position_integral_gain", c.position_integral_gain, 0.0, 100.0);
    v.field("integral_limit_mps2", c.integral_limit_mps2, 0.0, 100.0);
    v.field("feedback_limit_mps2", c.feedback_limit_mps2, 0.0, 500.0);
    v.field("reanchor_position_m", c.reanchor_position_m, 0.0, 100.0);
    v.field("reanchor_velocity_mps", c.reanchor_velocity_mps, 0.0, 100.0);
    v.field("lead_s", c.lead_s, 0.0, 1.0);
    v.field("yaw_axis_distance_m", c.yaw_axis_distance_m, 0.0, 100.0);
  });
  v.section("attitude", [&] {
    v.field("attitude_gain", c.attitude_gain, 0.0, 100.0);
    v.field("yaw_gain", c.yaw_gain, 0.0, 100.0);
    v.field("rate_feedforward", c.rate_feedforward, 0.0, 2.0);
    v.field("yaw_weight", c.yaw_weight, 0.0, 1.0);
    v.field("max_tilt_rad", c.max_tilt_rad, 0.1, 0.5 * std::numbers::pi);
    v.field("min_collective_fraction", c.min_collective_fraction, 0.0, 1.0);
    v.field("excursion_tilt_rad", c.excursion_tilt_rad, 0.1, std::numbers::pi);
    v.check(c.excursion_tilt_rad >= c.max_tilt_rad, "excursion_tilt_rad", "a value >= attitude.max_tilt_rad",
            c.excursion_tilt_rad);
  });
  v.group("vehicle", c.vehicle);
}

/// What the pilot did on its last tick.
struct TrajectoryPilotDebug {
  bool fallback = false;        ///< flew the PidPilot (no map, no position or velocity)
  bool reanchored = false;      ///< planned from the estimate, not from the reference
  int target_gate = -1;         ///< race-order index of the gate the plan flies to first
  double plan_time_s = 0.0;     ///< time of the plan through the horizon
  double pass_speed_mps = 0.0;  ///< planned speed through the first waypoint
  Eigen::Vector3d p_ref_world_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_ref_world_ned_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_ref_world_ned_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_cmd_world_ned_mps2 = Eigen::Vector3d::Zero();
};

class TrajectoryPilot {
 public:
  /// `map`: the track (nullopt: always the PidPilot); `limits`: the command's scaling (rate mode).
  TrajectoryPilot(TrajectoryPilotConfig config, std::optional<TrackMap> map, CommandLimits limits,
                  PidPilot fallback = PidPilot())
      : config_(config),
        limits_(limits),
        fallback_(std::move(fallback)),
        planner_(config.planner(), config.limits()) {
    config_.horizon_gates = std::clamp(config_.horizon_gates, 1, trajectory_max_horizon);
    if (map && !map->gates.empty()) target_ = MapGateTarget(*map, config_.opening_half_m);
  }

  [[nodiscard]] const TrajectoryPilotConfig& config() const noexcept { return config_; }
  [[nodiscard]] const TrajectoryPilotDebug& debug() const noexcept { return debug_; }
  [[nodiscard]] std::uint64_t fallback_ticks() const noexcept { return fallback_ticks_; }
  [[nodiscard]] std::uint64_t reanchors() const noexcept { return reanchors_; }

  /// Every state change: the fallback's loops. Unless the pilot flies on from the frame before
  /// (APPROACH <-> TRANSIT, where the plan is still current), also the feedback integral, and the
  /// next plan starts from the estimate, warm-started.
  void reset() noexcept {
    fallback_.reset();
    reset_pending_ = true;
  }

  Command compute(const ControlInput& in) noexcept {
    debug_ = TrajectoryPilotDebug{};
    const DroneState& d = in.drone;
    if (target_.empty() || !map_estimate_usable(d)) {
      debug_.fallback = true;
      ++fallback_ticks_;
      have_plan_ = false;
      return fallback_.compute(in);
    }
    const Eigen::Vector3d& p = d.p_world_ned_m;
    const Eigen::Vector3d& v = d.v_world_ned_mps;
    const Eigen::Matrix3d R = d.q_wb.normalized().toRotationMatrix();
    const double dt = std::isfinite(in.dt_s) && in.dt_s > 0.0 ? std::min(in.dt_s, 0.25) : 1.0 / 30.0;
    // A state change drops the plan unless the pilot flew the frame before (APPROACH <-> TRANSIT):
    // then the plan is as current as ever (before: every TRANSIT replanned from the estimate, and
    // the fresh plan could cost a second).
    const double t_now = in.telemetry.t_s;
    const bool continuous = t_now > last_compute_t_s_ && t_now - last_compute_t_s_ <= 1.5 * dt;  // NaN: false
    last_compute_t_s_ = t_now;
    if (reset_pending_ && !continuous) {
      integral_.setZero();
      have_plan_ = false;
    }
    reset_pending_ = false;

    const int target = target_.update(in.gates_passed, p);
    debug_.target_gate = target;
    if (target >= target_.total_gates()) return hold(R, v);

    // The next gates of the race, in order, each behind an approach opening on its axis (a tunnel:
    // the point mass may not curve into the frame just before the plane).
    const int gates_ahead = std::min(config_.horizon_gates, target_.total_gates() - target);
    const bool tunnel = config_.approach_distance_m > 0.0;
    std::size_t n = 0;
    for (int i = 0; i < gates_ahead; ++i) {
      const planning::GateOpening& g = target_.gate(target + i);
      const Eigen::Vector3d before =
          g.centre_world_ned_m - config_.approach_distance_m * g.R_world_gate.col(2);
      // The approach opening only while the drone is still before it.
      const bool use = tunnel && (i > 0 || g.R_world_gate.col(2).dot(p - before) < 0.0);
      if (use) horizon_[n++] = planning::GateOpening{before, g.R_world_gate};
      horizon_[n++] = g;
    }
    if (target == planned_target_ + 1) {
      planner_.drop_front(planned_front_);
    } else if (target != planned_target_) {
      planner_.invalidate();
      have_plan_ = false;
    } else if (n < planned_n_) {
      planner_.drop_front(planned_n_ - n);  // the approach opening is behind now
    }
    planned_target_ = target;
    planned_n_ = n;
    planned_front_ = n > 0 && tunnel && horizon_[0].centre_world_ned_m != g_first(target) ? 2 : 1;

    // Anchor: the reference where the previous plan says we should be now, unless we are far off.
    Eigen::Vector3d p0 = p, v0 = v;
    double continued_s = 0.0;
    if (have_plan_) {
      const planning::TrajectorySample r = planner_.trajectory().sample(dt);
      if ((r.p_world_ned_m - p).norm() < config_.reanchor_position_m &&
          (r.v_world_ned_mps - v).norm() < config_.reanchor_velocity_mps) {
        p0 = r.p_world_ned_m;
        v0 = r.v_world_ned_mps;
        continued_s = dt;
      }
    }
    debug_.reanchored = p0 == p && v0 == v;
    if (debug_.reanchored) ++reanchors_;
    const auto& traj =
        planner_.plan(p0, v0, std::span<const planning::GateOpening>(horizon_.data(), n), -1, continued_s);
    have_plan_ = traj.size() > 0;
    if (!have_plan_) return hold(R, v);
    debug_.plan_time_s = traj.duration_s();
    debug_.pass_speed_mps = planner_.passing_velocity(0).norm();
    const planning::TrajectorySample ref = traj.sample(config_.lead_s);
    const planning::TrajectorySample next = traj.sample(config_.lead_s + dt);

    // Feedback on the position and velocity errors against the anchor (the plan's start).
    const Eigen::Vector3d e_p = p0 - p, e_v = v0 - v;
    integral_ += e_p * dt;
    Eigen::Vector3d i_term = config_.position_integral_gain * integral_;
    if (i_term.norm() > config_.integral_limit_mps2) {
      i_term *= config_.integral_limit_mps2 / i_term.norm();
      integral_ = config_.position_integral_gain > 0.0
                      ? Eigen::Vector3d(i_term / config_.position_integral_gain)
                      : Eigen::Vector3d::Zero();
    }
    Eigen::Vector3d fb = config_.position_gain * e_p + config_.velocity_gain * e_v + i_term;
    if (fb.norm() > config_.feedback_limit_mps2) fb *= config_.feedback_limit_mps2 / fb.norm();
    const Eigen::Vector3d drag = drag_accel(R, v);
    const Eigen::Vector3d a_cmd = ref.a_world_ned_mps2 + fb + drag;
    const Eigen::Vector3d a_next = next.a_world_ned_mps2 + fb + drag;
    debug_.p_ref_world_ned_m = p0;
    debug_.v_ref_world_ned_mps = v0;
    debug_.a_ref_world_ned_mps2 = ref.a_world_ned_mps2;
    debug_.a_cmd_world_ned_mps2 = a_cmd;

    // Nose (and camera) towards the target gate's centre; within yaw_axis_distance_m of it (where
    // the bearing swings), along the gate's through-axis.
    const planning::GateOpening& tg = target_.gate(target);
    const Eigen::Vector3d to_gate = tg.centre_world_ned_m - p;
    const Eigen::Vector3d axis = tg.R_world_gate.col(2);
    const double yaw_des = std::hypot(to_gate.x(), to_gate.y()) > config_.yaw_axis_distance_m
                               ? std::atan2(to_gate.y(), to_gate.x())
                               : std::atan2(axis.y(), axis.x());
    return rate_command(R, a_cmd, a_next, yaw_des, dt);
  }

 private:
  [[nodiscard]] const Eigen::Vector3d& g_first(int target) const noexcept {
    return target_.gate(target).centre_world_ned_m;
  }

  [[nodiscard]] Eigen::Vector3d drag_accel(const Eigen::Matrix3d& R,
                                           const Eigen::Vector3d& v) const noexcept {
    const Eigen::Vector3d vb = R.transpose() * v;
    const TrajectoryVehicle& m = config_.vehicle;
    const Eigen::Vector3d f =
        m.drag_linear.cwiseProduct(vb) + m.drag_cubic.cwiseProduct(vb.cwiseAbs2().cwiseProduct(vb));
    return R * f / m.mass_kg;
  }

  /// No gate left (the last one crossed, not yet counted): level, holding the velocity against drag.
  Command hold(const Eigen::Matrix3d& R, const Eigen::Vector3d& v) noexcept {
    const Eigen::Vector3d a = drag_accel(R, v);
    return rate_command(R, a, a, std::atan2(R(1, 0), R(0, 0)), 1.0 / 30.0);
  }

  Command rate_command(const Eigen::Matrix3d& R, const Eigen::Vector3d& a_cmd, const Eigen::Vector3d& a_next,
                       double yaw_des, double dt) const noexcept {
    const detail::ThrustAttitude now =
        detail::thrust_attitude(a_cmd, yaw_des, config_.max_tilt_rad, config_.vehicle.thrust_accel_max_mps2);
    const detail::ThrustAttitude later =
        detail::thrust_attitude(a_next, yaw_des, config_.max_tilt_rad, config_.vehicle.thrust_accel_max_mps2);
    const Eigen::Vector3d e = detail::tilt_first_error(now.R_world_body, R, config_.yaw_weight);
    Eigen::Vector3d omega = -Eigen::Vector3d(config_.attitude_gain * e.x(), config_.attitude_gain * e.y(),
                                             config_.yaw_gain * e.z());
    omega += config_.rate_feedforward * detail::tilt_rate(now.R_world_body, later.R_world_body, dt);
    // Collective along the body's present thrust axis (what it can give now), floored.
    const double demand = now.collective_mps2;
    const double along = demand * (-R.col(2)).dot(now.thrust_dir_world);
    const double collective = std::max(along, config_.min_collective_fraction * demand);
    auto norm = [](double w, double max) { return max > 0.0 ? std::clamp(w / max, -1.0, 1.0) : 0.0; };
    Command c;
    c.mode = CommandMode::rate;
    c.throttle = std::clamp(collective / config_.vehicle.thrust_accel_max_mps2, 0.0, 1.0);
    c.roll = norm(omega.x(), limits_.max_roll_rate_radps);
    c.pitch = norm(omega.y(), limits_.max_pitch_rate_radps);
    c.yaw = norm(omega.z(), limits_.max_body_yaw_rate_radps);
    if (!(std::isfinite(c.throttle) && std::isfinite(c.roll) && std::isfinite(c.pitch) &&
          std::isfinite(c.yaw)))
      return Command{limits_.hover_throttle, 0.0, 0.0, 0.0, CommandMode::rate};
    return c;
  }

  TrajectoryPilotConfig config_;
  CommandLimits limits_;
  PidPilot fallback_;
  planning::GateSequencePlanner<2 * trajectory_max_horizon> planner_;
  MapGateTarget target_;  ///< the map's gates and which one to fly to
  std::array<planning::GateOpening, 2 * trajectory_max_horizon> horizon_{};
  int planned_target_ = -10;
  std::size_t planned_n_ = 0;
  std::size_t planned_front_ = 1;  ///< waypoints of the first gate in the last plan (approach + gate)
  bool have_plan_ = false;
  bool reset_pending_ = false;
  double last_compute_t_s_ = std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d integral_ = Eigen::Vector3d::Zero();
  TrajectoryPilotDebug debug_{};
  std::uint64_t fallback_ticks_ = 0;
  std::uint64_t reanchors_ = 0;
};

static_assert(Controller<TrajectoryPilot>, "TrajectoryPilot must model racetick::Controller");

}  // namespace racetick
