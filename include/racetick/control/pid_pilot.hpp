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
#include "racetick/control/json_fields.hpp"
#include "racetick/control/pid.hpp"
#include "racetick/core/command.hpp"

namespace racetick {

/// Gains and schedules of the pilot. Defaults are the values tuned in the simulator
/// (data/config/pid_pilot.json carries the same numbers); docs/racing.md explains each.
struct PidPilotConfig {
  /// Collective that holds altitude when level (vehicle specific; the race runner takes the
  /// simulator's QuadParams::hover_throttle()).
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

  /// Aim point = gate centre - lead * through-axis, so the drone crosses the plane square on.
  /// The lead grows from 0 at lead_start_m to lead_max_m at lead_full_m (horizontal range).
  double lead_max_m = 2.0;
  double lead_start_m = 2.5;
  double lead_full_m = 7.0;

  /// Desired lateral velocity per metre of lateral offset of the aim point (1/s), and its cap.
  double lateral_velocity_gain = 1.2;
  double max_lateral_velocity_mps = 4.0;

  // TRANSIT: committed.
  double transit_yaw_scale = 0.2;    ///< yaw gain multiplier
  double transit_pitch_min = -0.45;  ///< the held pitch is clamped into [min, max]
  double transit_pitch_max = 0.05;

  // Loops (output units: normalised command). Signs: all four outputs are "positive = towards the
  // target" and are mapped to FRD signs by the pilot (pitch is negated: nose down = faster).
  PidGains speed{0.08, 0.02, 0.0, 0.0, 5.0, 0.1, -0.35, 0.6, 0.1};      ///< forward speed error (m/s)
  PidGains yaw{1.2, 0.0, 0.08, 0.0, 8.0, 0.0, -1.0, 1.0, 0.1};          ///< heading error (rad)
  PidGains lateral{0.09, 0.02, 0.0, 0.0, 5.0, 0.1, -0.5, 0.5, 0.1};     ///< lateral velocity error (m/s)
  PidGains vertical{0.10, 0.03, 0.09, 0.0, 8.0, 0.1, -0.3, 0.35, 0.1};  ///< vertical error (m), D on v_up

  /// Loads a config: every field optional (defaults above), unknown fields rejected; errors name
  /// the file, the field and what was expected.
  static PidPilotConfig from_json(const std::string& path) {
    return from_json(json_fields::load_file(path), path);
  }

  static PidPilotConfig from_json(const nlohmann::json& j, const std::string& file) {
    namespace jf = json_fields;
    PidPilotConfig c;
    jf::object(j, file, "");
    jf::only_keys(j, file, "",
                  {"format", "version", "description", "hover_throttle", "max_compensated_tilt_rad",
                   "speed_schedule", "aim", "lateral", "transit", "pid"});
    if (j.contains("format") && jf::string(j["format"], file, "format") != "racetick.pid_pilot") {
      jf::fail(file, "format", "\"racetick.pid_pilot\"", jf::describe(j["format"]));
    }
    if (j.contains("version") && jf::integer(j["version"], file, "version", 0, 1000) != 1) {
      jf::fail(file, "version", "1", jf::describe(j["version"]));
    }
    jf::optional_number(j, file, "", "hover_throttle", c.hover_throttle, 0.05, 0.95);
    jf::optional_number(j, file, "", "max_compensated_tilt_rad", c.max_compensated_tilt_rad, 0.0, 1.4);
    if (j.contains("speed_schedule")) {
      const auto& s = jf::object(j["speed_schedule"], file, "speed_schedule");
      jf::only_keys(s, file, "speed_schedule",
                    {"far_distance_m", "near_distance_m", "far_speed_mps", "near_speed_mps",
                     "min_turn_speed_scale", "ff_pitch_per_mps"});
      jf::optional_number(s, file, "speed_schedule", "far_distance_m", c.far_distance_m, 0.0, 1000.0);
      jf::optional_number(s, file, "speed_schedule", "near_distance_m", c.near_distance_m, 0.0, 1000.0);
      jf::optional_number(s, file, "speed_schedule", "far_speed_mps", c.far_speed_mps, 0.0, 100.0);
      jf::optional_number(s, file, "speed_schedule", "near_speed_mps", c.near_speed_mps, 0.0, 100.0);
      jf::optional_number(s, file, "speed_schedule", "min_turn_speed_scale", c.min_turn_speed_scale, 0.0,
                          1.0);
      jf::optional_number(s, file, "speed_schedule", "ff_pitch_per_mps", c.speed_ff_pitch_per_mps, 0.0, 1.0);
      if (c.far_distance_m <= c.near_distance_m) {
        jf::fail(file, "speed_schedule.far_distance_m", "a value > speed_schedule.near_distance_m",
                 std::to_string(c.far_distance_m));
      }
    }
    if (j.contains("aim")) {
      const auto& a = jf::object(j["aim"], file, "aim");
      jf::only_keys(a, file, "aim", {"lead_max_m", "lead_start_m", "lead_full_m"});
      jf::optional_number(a, file, "aim", "lead_max_m", c.lead_max_m, 0.0, 20.0);
      jf::optional_number(a, file, "aim", "lead_start_m", c.lead_start_m, 0.0, 100.0);
      jf::optional_number(a, file, "aim", "lead_full_m", c.lead_full_m, 0.0, 100.0);
      if (c.lead_full_m <= c.lead_start_m) {
        jf::fail(file, "aim.lead_full_m", "a value > aim.lead_start_m", std::to_string(c.lead_full_m));
      }
    }
    if (j.contains("lateral")) {
      const auto& l = jf::object(j["lateral"], file, "lateral");
      jf::only_keys(l, file, "lateral", {"velocity_gain", "max_velocity_mps"});
      jf::optional_number(l, file, "lateral", "velocity_gain", c.lateral_velocity_gain, 0.0, 20.0);
      jf::optional_number(l, file, "lateral", "max_velocity_mps", c.max_lateral_velocity_mps, 0.0, 50.0);
    }
    if (j.contains("transit")) {
      const auto& t = jf::object(j["transit"], file, "transit");
      jf::only_keys(t, file, "transit", {"yaw_scale", "pitch_min", "pitch_max"});
      jf::optional_number(t, file, "transit", "yaw_scale", c.transit_yaw_scale, 0.0, 1.0);
      jf::optional_number(t, file, "transit", "pitch_min", c.transit_pitch_min, -1.0, 1.0);
      jf::optional_number(t, file, "transit", "pitch_max", c.transit_pitch_max, -1.0, 1.0);
      if (c.transit_pitch_max < c.transit_pitch_min) {
        jf::fail(file, "transit.pitch_max", "a value >= transit.pitch_min",
                 std::to_string(c.transit_pitch_max));
      }
    }
    if (j.contains("pid")) {
      const auto& p = jf::object(j["pid"], file, "pid");
      jf::only_keys(p, file, "pid", {"speed", "yaw", "lateral", "vertical"});
      read_gains(p, file, "speed", c.speed);
      read_gains(p, file, "yaw", c.yaw);
      read_gains(p, file, "lateral", c.lateral);
      read_gains(p, file, "vertical", c.vertical);
    }
    return c;
  }

  /// The config as JSON (the same layout from_json reads).
  [[nodiscard]] nlohmann::json to_json() const {
    auto gains = [](const PidGains& g) {
      return nlohmann::json{{"kp", g.kp},
                            {"ki", g.ki},
                            {"kd", g.kd},
                            {"kff", g.kff},
                            {"d_cutoff_hz", g.d_cutoff_hz},
                            {"i_limit", g.i_limit},
                            {"out_min", g.out_min},
                            {"out_max", g.out_max},
                            {"max_dt_s", g.max_dt_s}};
    };
    return nlohmann::json{
        {"format", "racetick.pid_pilot"},
        {"version", 1},
        {"hover_throttle", hover_throttle},
        {"max_compensated_tilt_rad", max_compensated_tilt_rad},
        {"speed_schedule",
         {{"far_distance_m", far_distance_m},
          {"near_distance_m", near_distance_m},
          {"far_speed_mps", far_speed_mps},
          {"near_speed_mps", near_speed_mps},
          {"min_turn_speed_scale", min_turn_speed_scale},
          {"ff_pitch_per_mps", speed_ff_pitch_per_mps}}},
        {"aim", {{"lead_max_m", lead_max_m}, {"lead_start_m", lead_start_m}, {"lead_full_m", lead_full_m}}},
        {"lateral",
         {{"velocity_gain", lateral_velocity_gain}, {"max_velocity_mps", max_lateral_velocity_mps}}},
        {"transit",
         {{"yaw_scale", transit_yaw_scale},
          {"pitch_min", transit_pitch_min},
          {"pitch_max", transit_pitch_max}}},
        {"pid",
         {{"speed", gains(speed)},
          {"yaw", gains(yaw)},
          {"lateral", gains(lateral)},
          {"vertical", gains(vertical)}}}};
  }

 private:
  static void read_gains(const nlohmann::json& parent, const std::string& file, const char* key,
                         PidGains& g) {
    namespace jf = json_fields;
    if (!parent.contains(key)) return;
    const std::string prefix = std::string("pid.") + key;
    const auto& o = jf::object(parent[key], file, prefix);
    jf::only_keys(o, file, prefix,
                  {"kp", "ki", "kd", "kff", "d_cutoff_hz", "i_limit", "out_min", "out_max", "max_dt_s"});
    jf::optional_number(o, file, prefix, "kp", g.kp, 0.0, 100.0);
    jf::optional_number(o, file, prefix, "ki", g.ki, 0.0, 100.0);
    jf::optional_number(o, file, prefix, "kd", g.kd, 0.0, 100.0);
    jf::optional_number(o, file, prefix, "kff", g.kff, -100.0, 100.0);
    jf::optional_number(o, file, prefix, "d_cutoff_hz", g.d_cutoff_hz, 0.0, 1000.0);
    jf::optional_number(o, file, prefix, "i_limit", g.i_limit, 0.0, 10.0);
    jf::optional_number(o, file, prefix, "out_min", g.out_min, -10.0, 10.0);
    jf::optional_number(o, file, prefix, "out_max", g.out_max, -10.0, 10.0);
    jf::optional_number(o, file, prefix, "max_dt_s", g.max_dt_s, 1e-4, 10.0);
    if (g.out_max < g.out_min)
      jf::fail(file, prefix + ".out_max", "a value >= out_min", std::to_string(g.out_max));
  }
};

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
  }

  Command compute(const ControlInput& in) noexcept {
    debug_ = PidPilotDebug{};
    const Eigen::Quaterniond q = finite_quat(in.telemetry.q_wb);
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
    if (n_h.norm() > 1e-6) {
      n_h.normalize();
      // The through-axis points away from the drone (flight direction); a flipped estimate would
      // put the aim point behind the gate.
      if (n_h.dot(p_gate_h) < 0.0) n_h = -n_h;
    } else {
      n_h = p_gate_h.normalized();
    }
    const double horizontal_range = std::hypot(p_gate_h.x(), p_gate_h.y());

    // Aim on the through-axis, before the gate at range; at the gate itself when close.
    double lead = 0.0;
    if (!transit) {
      const double s =
          (horizontal_range - config_.lead_start_m) / (config_.lead_full_m - config_.lead_start_m);
      lead = config_.lead_max_m * std::clamp(s, 0.0, 1.0);
    }
    Eigen::Vector3d aim = p_gate_h - lead * n_h;
    if (aim.x() < 0.5 * p_gate_h.x() || aim.x() <= 0.0) aim = p_gate_h;  // never aim behind the drone
    debug_.aim_heading_m = aim;

    // Velocity in the heading frame: telemetry (VQ1) first, else the fuser's, else closing rate.
    Eigen::Vector3d v_h = Eigen::Vector3d::Zero();
    bool have_velocity = false;
    if (in.telemetry.v_world_ned_mps && in.telemetry.v_world_ned_mps->allFinite()) {
      v_h = R_world_heading.transpose() * *in.telemetry.v_world_ned_mps;
      have_velocity = true;
    } else if (g.v_body_mps.allFinite() && g.v_body_mps.squaredNorm() > 0.0) {
      v_h = R_heading_body * g.v_body_mps;
      have_velocity = true;
    } else if (std::isfinite(g.closing_rate_mps)) {
      v_h.x() = g.closing_rate_mps;
    }
    debug_.velocity_known = have_velocity;

    // Yaw: bearing of the aim point.
    const double aim_horizontal = std::hypot(aim.x(), aim.y());
    const double heading_error = aim_horizontal > 1e-3 ? std::atan2(aim.y(), aim.x()) : 0.0;
    debug_.heading_error_rad = heading_error;
    double yaw_cmd = yaw_.update(heading_error, 0.0, dt);
    if (transit) yaw_cmd *= config_.transit_yaw_scale;

    // Roll: lateral velocity towards the aim point's lateral offset (the yaw loop turns the nose;
    // roll keeps the velocity vector with it, so the turn is coordinated instead of skidding).
    const double v_lat_des = std::clamp(config_.lateral_velocity_gain * aim.y(),
                                        -config_.max_lateral_velocity_mps, config_.max_lateral_velocity_mps);
    debug_.desired_lateral_velocity_mps = v_lat_des;
    debug_.lateral_velocity_mps = v_h.y();
    const double roll_cmd = lateral_.update(v_lat_des, v_h.y(), dt);

    // Throttle: vertical error of the aim point, D on the vertical speed, around hover, tilt-compensated.
    const double up_error = -aim.z();
    debug_.vertical_error_m = up_error;
    const double v_up = -v_h.z();
    const double thr_delta = vertical_.update_with_rate(0.0, -up_error, v_up, dt);
    const double throttle = (config_.hover_throttle + thr_delta) * tilt_comp;

    // Pitch: forward speed scheduled by distance, slower for sharp turns; held in TRANSIT.
    double pitch_cmd = 0.0;
    if (transit) {
      if (!held_pitch_) {
        const double last = in.last_command.mode == CommandMode::angle && std::isfinite(in.last_command.pitch)
                                ? in.last_command.pitch
                                : 0.0;
        held_pitch_ = std::clamp(last, config_.transit_pitch_min, config_.transit_pitch_max);
      }
      pitch_cmd = *held_pitch_;
      debug_.desired_speed_mps = v_h.x();
    } else {
      const double s = std::clamp(
          (aim_horizontal - config_.near_distance_m) / (config_.far_distance_m - config_.near_distance_m),
          0.0, 1.0);
      double v_des = config_.near_speed_mps + s * (config_.far_speed_mps - config_.near_speed_mps);
      v_des *= std::max(config_.min_turn_speed_scale, std::cos(heading_error));
      debug_.desired_speed_mps = v_des;
      const double accel_cmd = speed_.update(v_des, v_h.x(), dt);
      pitch_cmd = -(accel_cmd + config_.speed_ff_pitch_per_mps * v_des);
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
  PidPilotDebug debug_{};
  std::uint64_t non_finite_estimates_ = 0;
};

static_assert(Controller<PidPilot>, "PidPilot must model racetick::Controller");

}  // namespace racetick
