// PidPilot: the VQ1 controller. Angle-mode commands that fly the drone through the target gate from
// the FUSED estimate (ControlInput::gate, body FRD): yaw from the bearing error, roll for the lateral
// velocity (coordinated with yaw), pitch for a forward speed scheduled by distance, throttle from the
// vertical error around hover with tilt compensation. TRANSIT holds pitch and turns the yaw gain down.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

#include "racetick/concepts/controller.hpp"
#include "racetick/control/pid.hpp"
#include "racetick/core/command.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/io/json_fields.hpp"

namespace racetick {

/// Gains and schedules of the pilot. Defaults are the values tuned in the simulator
/// (data/config/pid_pilot.json carries the same numbers); docs/racing.md explains each.
struct PidPilotConfig {
  /// Collective that holds altitude when level (vehicle specific; the race runner takes the
  /// simulator's QuadConfig::hover_throttle()).
  double hover_throttle = 0.45;
  /// Tilt compensation hover / cos(tilt) uses at most this tilt (rad), so it stays bounded.
  double max_compensated_tilt_rad = 1.0;

  // Forward speed schedule (m/s) by horizontal distance to the aim point (m): linear between.
  double far_distance_m = 14.0;
  double near_distance_m = 3.0;
  double far_speed_mps = 9.0;
  double near_speed_mps = 4.0;
  /// Desired speed is scaled by max(min_turn_speed_scale, cos(heading error)): slow for sharp turns.
  double min_turn_speed_scale = 0.3;
  /// Normalised pitch per m/s of desired speed (drag trim), added nose-down.
  double speed_ff_pitch_per_mps = 0.02;

  /// Aim point: pure pursuit of the gate's through-axis line. The drone's position along the axis is
  /// tau (negative before the gate); the aim ("carrot") sits on the axis, lookahead
  /// L = max(lookahead_min_m, lookahead_gain * |tau|) ahead of the drone's projection, never past the
  /// gate and at most max_carrot_m before it. The drone converges onto the axis and crosses the
  /// plane square on; within lookahead_min_m the aim is the gate centre.
  double lookahead_min_m = 2.0;
  double lookahead_gain = 0.5;
  double max_carrot_m = 8.0;
  /// Race gates stand upright (every shipped track's, AI Grand Prix's, A2RL's), so the through-axis'
  /// elevation in the level heading frame is limited to this (rad). The aim sits up to max_carrot_m
  /// back along the axis: a normal tilted by one wrong fix (the learned PnP's normal p95 is ~40 deg)
  /// would move the aim metres up or down and dive the drone. Not 0: a camera mount or attitude error
  /// rotates the gate's position and normal together, and following the rotated axis up to ~6 deg keeps
  /// the aim consistent with the rotated position (a limit of 0 lost races with the camera tilt told 5 deg
  /// wrong, docs/racing.md). pi/2: the axis as estimated (courses with tilted gates).
  double max_axis_elevation_rad = 0.1;
  /// The aim sits this far below the gate centre (m) at range, fading linearly to zero at the gate
  /// over low_fade_m: the camera is tilted up, so a drone level with a close gate loses its bottom
  /// corners (the frame's lower edge is ~9 deg below the horizon) long before TRANSIT; coming in
  /// slightly low keeps all four corners in view down to ~2 m.
  double low_offset_m = 0.4;
  double low_fade_m = 5.0;

  /// Desired lateral velocity (heading frame): speed * sin(heading error), so the velocity vector
  /// points at the aim while the yaw loop brings the nose round, plus this gain (1/s) times the aim
  /// point's lateral offset; capped at max_lateral_velocity_mps.
  double lateral_velocity_gain = 0.3;
  double max_lateral_velocity_mps = 4.0;

  /// Vertical cascade: desired climb rate = position_gain (1/s) x vertical error, capped; the
  /// vertical PID then acts on the climb-rate error (a dive cannot run away into the ground).
  double vertical_position_gain = 1.5;
  double max_climb_mps = 3.0;
  double max_descent_mps = 2.5;

  // TRANSIT: committed.
  double transit_yaw_scale = 0.2;    ///< yaw gain multiplier
  double transit_pitch_min = -0.45;  ///< the held pitch is clamped into [min, max]
  double transit_pitch_max = 0.05;

  // The defaults are the shipped data/config/pid_pilot.json (a test holds them equal), so a pilot
  // built in code flies what race_sim flies.
  // Loops (output units: normalised command). Signs: all four outputs are "positive = towards the
  // target" and are mapped to FRD signs by the pilot (pitch is negated: nose down = faster).
  PidGains speed{0.15, 0.02, 0.0, 0.0, 5.0, 0.1, -0.35, 0.6, 0.1};  ///< forward speed error (m/s)
  PidGains yaw{1.2, 0.0, 0.08, 0.0, 8.0, 0.0, -1.0, 1.0, 0.1};      ///< heading error (rad)
  PidGains lateral{0.3, 0.02, 0.0, 0.0, 5.0, 0.1, -0.5, 0.5, 0.1};  ///< lateral velocity error (m/s)
  PidGains vertical{0.08, 0.05, 0.0,  0.0, 8.0,
                    0.1,  -0.3, 0.35, 0.1};  ///< vertical error (m); kd acts on v_up

  /// Loads a config: every field optional (defaults above), unknown fields rejected; errors name
  /// the file, the field and what was expected.
  static PidPilotConfig from_json(const std::string& path) {
    return from_json(json_fields::load_file(path), path);
  }
  static PidPilotConfig from_json(const nlohmann::json& j, const std::string& file) {
    PidPilotConfig c;
    config_from_json(j, file, "", c, /*strict=*/true);
    return c;
  }
  /// The config as JSON (the same layout from_json reads).
  [[nodiscard]] nlohmann::json to_json() const { return config_to_json(*this); }
};

/// The field table (io/config_json.hpp): the file's layout (docs/racing.md) and valid ranges.
template <class V>
void fields(V& v, PidPilotConfig& c) {
  v.format("racetick.pid_pilot", 1);
  v.allow("description");
  v.field("hover_throttle", c.hover_throttle, 0.05, 0.95);
  v.field("max_compensated_tilt_rad", c.max_compensated_tilt_rad, 0.0, 1.4);
  v.section("speed_schedule", [&] {
    v.field("far_distance_m", c.far_distance_m, 0.0, 1000.0);
    v.field("near_distance_m", c.near_distance_m, 0.0, 1000.0);
    v.field("far_speed_mps", c.far_speed_mps, 0.0, 100.0);
    v.field("near_speed_mps", c.near_speed_mps, 0.0, 100.0);
    v.field("min_turn_speed_scale", c.min_turn_speed_scale, 0.0, 1.0);
    v.field("ff_pitch_per_mps", c.speed_ff_pitch_per_mps, 0.0, 1.0);
    v.check(c.far_distance_m > c.near_distance_m, "far_distance_m",
            "a value > speed_schedule.near_distance_m", c.far_distance_m);
  });
  v.section("aim", [&] {
    v.field("lookahead_min_m", c.lookahead_min_m, 0.0, 100.0);
    v.field("lookahead_gain", c.lookahead_gain, 0.0, 1.0);
    v.field("max_carrot_m", c.max_carrot_m, 0.0, 100.0);
    v.field("max_axis_elevation_rad", c.max_axis_elevation_rad, 0.0, 1.5708);
    v.field("low_offset_m", c.low_offset_m, 0.0, 0.7);
    v.field("low_fade_m", c.low_fade_m, 0.1, 100.0);
  });
  v.section("lateral", [&] {
    v.field("velocity_gain", c.lateral_velocity_gain, 0.0, 20.0);
    v.field("max_velocity_mps", c.max_lateral_velocity_mps, 0.0, 50.0);
  });
  v.section("vertical", [&] {
    v.field("position_gain", c.vertical_position_gain, 0.0, 20.0);
    v.field("max_climb_mps", c.max_climb_mps, 0.0, 30.0);
    v.field("max_descent_mps", c.max_descent_mps, 0.0, 30.0);
  });
  v.section("transit", [&] {
    v.field("yaw_scale", c.transit_yaw_scale, 0.0, 1.0);
    v.field("pitch_min", c.transit_pitch_min, -1.0, 1.0);
    v.field("pitch_max", c.transit_pitch_max, -1.0, 1.0);
    v.check(c.transit_pitch_max >= c.transit_pitch_min, "pitch_max", "a value >= transit.pitch_min",
            c.transit_pitch_max);
  });
  v.section("pid", [&] {
    v.group("speed", c.speed);
    v.group("yaw", c.yaw);
    v.group("lateral", c.lateral);
    v.group("vertical", c.vertical);
  });
}

/// What the pilot computed on its last tick (for logs, tuning and tests).
struct PidPilotDebug {
  Eigen::Vector3d aim_heading_m =
      Eigen::Vector3d::Zero();  ///< aim point, heading frame (x fwd, y right, z down)
  double heading_error_rad = 0.0;
  double desired_speed_mps = 0.0;
  double forward_speed_mps = 0.0;
  double desired_lateral_velocity_mps = 0.0;
  double lateral_velocity_mps = 0.0;
  double vertical_error_m = 0.0;  ///< positive: aim point above
  bool coasting = false;          ///< no valid estimate: level at hover
  bool velocity_known = false;
};

class PidPilot {
 public:
  explicit PidPilot(PidPilotConfig config = {}) noexcept
      : config_(config),
        speed_(config.speed),
        yaw_(config.yaw),
        lateral_(config.lateral),
        vertical_(config.vertical) {}

  [[nodiscard]] const PidPilotConfig& config() const noexcept { return config_; }
  [[nodiscard]] const PidPilotDebug& debug() const noexcept { return debug_; }
  [[nodiscard]] std::uint64_t non_finite_estimates() const noexcept { return non_finite_estimates_; }
  [[nodiscard]] const Pid& speed_pid() const noexcept { return speed_; }
  [[nodiscard]] const Pid& yaw_pid() const noexcept { return yaw_; }
  [[nodiscard]] const Pid& lateral_pid() const noexcept { return lateral_; }
  [[nodiscard]] const Pid& vertical_pid() const noexcept { return vertical_; }

  /// Called by RaceTick on every state change.
  void reset() noexcept {
    speed_.reset();
    yaw_.reset();
    lateral_.reset();
    vertical_.reset();
    held_pitch_.reset();
    computed_since_reset_ = false;
  }

  Command compute(const ControlInput& in) noexcept {
    debug_ = PidPilotDebug{};
    const Eigen::Quaterniond q = finite_quat(in.drone.q_wb);
    const double tilt = tilt_of(q);
    const double tilt_comp = 1.0 / std::cos(std::clamp(tilt, 0.0, config_.max_compensated_tilt_rad));
    const Eigen::Matrix3d R_wb = q.toRotationMatrix();
    const double yaw_angle = std::atan2(R_wb(1, 0), R_wb(0, 0));
    const Eigen::Matrix3d R_world_heading =
        Eigen::AngleAxisd(yaw_angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    // Heading frame: yaw of the body, level (x forward horizontal, y right, z down). Working here
    // keeps pitch and roll out of the errors: nosing down must not make the gate look "higher".
    const Eigen::Matrix3d R_heading_body = R_world_heading.transpose() * R_wb;

    const FusedGate& g = in.gate;
    const bool finite_gate = g.p_body_gate_m.allFinite() && g.n_body_gate.allFinite();
    if (g.valid && !finite_gate) ++non_finite_estimates_;
    if (!g.valid || !finite_gate) {
      debug_.coasting = true;
      return Command{config_.hover_throttle * tilt_comp, 0.0, 0.0, 0.0, CommandMode::angle};
    }
    const double dt = in.dt_s;
    const bool transit = in.state == RaceState::transit;

    const Eigen::Vector3d p_gate_h = R_heading_body * g.p_body_gate_m;
    Eigen::Vector3d n_h = R_heading_body * g.n_body_gate;
    if (config_.max_axis_elevation_rad < 1.5707) {  // the heading frame is level: limit the elevation
      const double max_up = std::hypot(n_h.x(), n_h.y()) * std::tan(config_.max_axis_elevation_rad);
      n_h.z() = std::clamp(n_h.z(), -max_up, max_up);
    }
    if (n_h.norm() > 1e-6) {
      n_h.normalize();
      // The through-axis points away from the drone (flight direction); a flipped estimate would
      // put the aim point behind the gate.
      if (n_h.dot(p_gate_h) < 0.0) n_h = -n_h;
    } else {
      n_h = p_gate_h.normalized();
    }
    // At the tick of a pass the estimate still describes the gate just passed (behind): coast,
    // holding the pitch, until the next target's estimate arrives.
    const bool first_after_reset = !computed_since_reset_;
    computed_since_reset_ = true;
    if (p_gate_h.x() <= 0.0 && !transit && first_after_reset) {
      debug_.coasting = true;
      const double hold =
          in.last_command.mode == CommandMode::angle && std::isfinite(in.last_command.pitch)
              ? std::clamp(in.last_command.pitch, config_.transit_pitch_min, config_.transit_pitch_max)
              : 0.0;
      return Command{config_.hover_throttle * tilt_comp, 0.0, hold, 0.0, CommandMode::angle};
    }

    // Pure pursuit of the through-axis line (see PidPilotConfig): the carrot c metres before the gate.
    const double tau = -p_gate_h.dot(n_h);  // drone's position along the axis, < 0 before the gate
    double carrot = 0.0;
    if (!transit && tau < 0.0) {
      const double lookahead = std::max(config_.lookahead_min_m, config_.lookahead_gain * -tau);
      carrot = std::clamp(-tau - lookahead, 0.0, config_.max_carrot_m);
    }
    Eigen::Vector3d aim = p_gate_h - carrot * n_h;
    const double gate_range = p_gate_h.norm();
    aim.z() += config_.low_offset_m * std::clamp(gate_range / config_.low_fade_m, 0.0, 1.0);  // z down: lower
    debug_.aim_heading_m = aim;

    // Velocity in the heading frame: the drone state's (VQ1 telemetry, or an estimator's) first,
    // else the fuser's, else closing rate.
    Eigen::Vector3d v_h = Eigen::Vector3d::Zero();
    bool have_velocity = false;
    if (in.drone.velocity_valid && in.drone.v_world_ned_mps.allFinite()) {
      v_h = R_world_heading.transpose() * in.drone.v_world_ned_mps;
      have_velocity = true;
    } else if (g.v_body_mps.allFinite() && g.v_body_mps.squaredNorm() > 0.0) {
      v_h = R_heading_body * g.v_body_mps;
      have_velocity = true;
    } else if (std::isfinite(g.closing_rate_mps)) {
      v_h.x() = g.closing_rate_mps;
    }
    debug_.velocity_known = have_velocity;

    // Desired velocity (heading frame, horizontal): towards the aim, at a speed scheduled by the
    // distance and reduced when the aim is far off the nose (turn first; none when it is behind).
    const double aim_horizontal = std::hypot(aim.x(), aim.y());
    const double aim_bearing = aim_horizontal > 1e-3 ? std::atan2(aim.y(), aim.x()) : 0.0;
    const double sched = std::clamp(
        (aim_horizontal - config_.near_distance_m) / (config_.far_distance_m - config_.near_distance_m), 0.0,
        1.0);
    double v_des = config_.near_speed_mps + sched * (config_.far_speed_mps - config_.near_speed_mps);
    const double c_b = std::cos(aim_bearing);
    v_des *= c_b > 0.0 ? std::max(config_.min_turn_speed_scale, c_b) : 0.0;
    if (transit) v_des = std::max(v_h.x(), config_.near_speed_mps);  // committed: keep the speed we have
    debug_.desired_speed_mps = v_des;

    // Yaw: the nose (and the camera) towards the gate centre; in TRANSIT, a low gain.
    const double heading_error =
        std::hypot(p_gate_h.x(), p_gate_h.y()) > 1e-3 ? std::atan2(p_gate_h.y(), p_gate_h.x()) : 0.0;
    debug_.heading_error_rad = heading_error;
    double yaw_cmd = yaw_.update(heading_error, 0.0, dt);
    if (transit) yaw_cmd *= config_.transit_yaw_scale;

    // Roll: the lateral component of the desired velocity (the velocity vector follows the aim
    // directly; yaw only points the camera), plus a pull towards the aim's lateral offset.
    const double v_lat_des =
        std::clamp(v_des * std::sin(aim_bearing) + config_.lateral_velocity_gain * aim.y(),
                   -config_.max_lateral_velocity_mps, config_.max_lateral_velocity_mps);
    debug_.desired_lateral_velocity_mps = v_lat_des;
    debug_.lateral_velocity_mps = v_h.y();
    const double roll_cmd = lateral_.update(v_lat_des, v_h.y(), dt);

    // Throttle: climb rate from the aim's vertical error (capped), PID on the climb-rate error,
    // around hover, tilt-compensated.
    const double up_error = -aim.z();
    debug_.vertical_error_m = up_error;
    const double v_up = -v_h.z();
    const double v_up_des = std::clamp(config_.vertical_position_gain * up_error, -config_.max_descent_mps,
                                       config_.max_climb_mps);
    const double thr_delta = vertical_.update(v_up_des, v_up, dt);
    const double throttle = (config_.hover_throttle + thr_delta) * tilt_comp;

    // Pitch: the forward component of the desired velocity; held in TRANSIT.
    double pitch_cmd = 0.0;
    if (transit) {
      if (!held_pitch_) {
        const double last = in.last_command.mode == CommandMode::angle && std::isfinite(in.last_command.pitch)
                                ? in.last_command.pitch
                                : 0.0;
        held_pitch_ = std::clamp(last, config_.transit_pitch_min, config_.transit_pitch_max);
      }
      pitch_cmd = *held_pitch_;
    } else {
      const double v_fwd_des = v_des * std::max(0.0, c_b);
      const double accel_cmd = speed_.update(v_fwd_des, v_h.x(), dt);
      pitch_cmd = -(accel_cmd + config_.speed_ff_pitch_per_mps * v_fwd_des);
    }
    debug_.forward_speed_mps = v_h.x();
    return Command{throttle, roll_cmd, pitch_cmd, yaw_cmd, CommandMode::angle};
  }

 private:
  static Eigen::Quaterniond finite_quat(const Eigen::Quaterniond& q) noexcept {
    if (!q.coeffs().allFinite() || q.norm() < 1e-6) return Eigen::Quaterniond::Identity();
    return q.normalized();
  }
  static double tilt_of(const Eigen::Quaterniond& q) noexcept {
    const Eigen::Vector3d z = q * Eigen::Vector3d::UnitZ();
    return std::acos(std::clamp(z.z(), -1.0, 1.0));
  }

  PidPilotConfig config_;
  Pid speed_;
  Pid yaw_;
  Pid lateral_;
  Pid vertical_;
  std::optional<double> held_pitch_;
  bool computed_since_reset_ = false;
  PidPilotDebug debug_{};
  std::uint64_t non_finite_estimates_ = 0;
};

static_assert(Controller<PidPilot>, "PidPilot must model racetick::Controller");

}  // namespace racetick
