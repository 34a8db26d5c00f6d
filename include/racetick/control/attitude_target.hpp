// Flight-stack hand-off: maps a racetick Command (angle or rate mode) onto the fields of MAVLink's
// SET_ATTITUDE_TARGET (#82) without depending on a MAVLink library. A host copies AttitudeTarget
// into its own mavlink_set_attitude_target_t (plus target_system/component) and sends it.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include <Eigen/Geometry>

#include "racetick/core/command.hpp"

namespace racetick {

/// SET_ATTITUDE_TARGET type_mask bits: a set bit tells the autopilot to ignore that field.
namespace attitude_target_mask {
inline constexpr std::uint8_t ignore_body_roll_rate = 0x01;
inline constexpr std::uint8_t ignore_body_pitch_rate = 0x02;
inline constexpr std::uint8_t ignore_body_yaw_rate = 0x04;
inline constexpr std::uint8_t ignore_thrust = 0x40;
inline constexpr std::uint8_t ignore_attitude = 0x80;
}  // namespace attitude_target_mask

/// The SET_ATTITUDE_TARGET fields racetick fills. Field names and units are MAVLink's: q is
/// [w, x, y, z], body FRD to world NED (Hamilton, = racetick's q_wb); rates rad/s in body FRD;
/// thrust collective, normalised 0..1.
struct AttitudeTarget {
  std::uint32_t time_boot_ms = 0;
  std::uint8_t type_mask = 0;
  std::array<float, 4> q{1.0F, 0.0F, 0.0F, 0.0F};
  float body_roll_rate = 0.0F;
  float body_pitch_rate = 0.0F;
  float body_yaw_rate = 0.0F;
  float thrust = 0.0F;
};

/// type_mask of each mode. Angle: attitude + thrust, roll/pitch rates ignored, body yaw rate used
/// (PX4 takes it as the yaw feed-forward, yaw_sp_move_rate). Rate (CTBR): the three body rates +
/// thrust, attitude ignored.
inline constexpr std::uint8_t angle_mode_type_mask =
    attitude_target_mask::ignore_body_roll_rate | attitude_target_mask::ignore_body_pitch_rate;
inline constexpr std::uint8_t rate_mode_type_mask = attitude_target_mask::ignore_attitude;

/// Hamilton [w, x, y, z] of the ZYX (yaw, then pitch, then roll) Euler angles, body FRD to NED.
inline std::array<double, 4> quaternion_from_euler_frd_ned(double roll_rad, double pitch_rad,
                                                           double yaw_rad) noexcept {
  const double cr = std::cos(0.5 * roll_rad), sr = std::sin(0.5 * roll_rad);
  const double cp = std::cos(0.5 * pitch_rad), sp = std::sin(0.5 * pitch_rad);
  const double cy = std::cos(0.5 * yaw_rad), sy = std::sin(0.5 * yaw_rad);
  return {cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
          cr * cp * sy - sr * sp * cy};
}

/// Heading (yaw of the ZYX Euler angles, rad, NED: 0 north, +pi/2 east) of q_wb.
inline double heading_rad(const Eigen::Quaterniond& q_wb) noexcept {
  const Eigen::Quaterniond q = q_wb.normalized();
  return std::atan2(2.0 * (q.w() * q.z() + q.x() * q.y()), 1.0 - 2.0 * (q.y() * q.y() + q.z() * q.z()));
}

/// MAVLink time_boot_ms from seconds since the flight controller booted (wraps like the field).
inline std::uint32_t time_boot_ms_from_s(double t_boot_s) noexcept {
  if (!std::isfinite(t_boot_s) || t_boot_s < 0.0) return 0;
  return static_cast<std::uint32_t>(static_cast<std::uint64_t>(t_boot_s * 1000.0) & 0xFFFFFFFFULL);
}

/// Maps `cmd` onto SET_ATTITUDE_TARGET.
///  angle: q = ZYX(roll * max_tilt, pitch * max_tilt, heading) with heading the vehicle's current
///         yaw, because racetick's yaw axis is a rate: body_yaw_rate = yaw * max_yaw_rate.
///  rate:  body rates = roll/pitch/yaw * max roll/pitch/body-yaw rates; q = identity (ignored).
///  both:  thrust = throttle (collective / max thrust, 0..1).
/// Whatever comes in, what goes out is finite and inside the limits: non-finite axes become 0,
/// a non-finite throttle becomes the hover throttle, a non-finite heading becomes 0 (north).
inline AttitudeTarget to_attitude_target(const Command& cmd, const CommandLimits& limits,
                                         double current_heading_rad,
                                         std::uint32_t time_boot_ms = 0) noexcept {
  auto axis = [](double v) { return std::isfinite(v) ? std::clamp(v, -1.0, 1.0) : 0.0; };
  auto finite = [](double v, double fallback) { return std::isfinite(v) ? v : fallback; };
  const double thr_min = std::clamp(finite(limits.throttle_min, 0.0), 0.0, 1.0);
  const double thr_max = std::clamp(finite(limits.throttle_max, 1.0), thr_min, 1.0);
  const double hover = std::clamp(finite(limits.hover_throttle, 0.5 * (thr_min + thr_max)), thr_min, thr_max);

  AttitudeTarget out;
  out.time_boot_ms = time_boot_ms;
  out.thrust = static_cast<float>(std::clamp(finite(cmd.throttle, hover), thr_min, thr_max));
  if (cmd.mode == CommandMode::rate) {
    out.type_mask = rate_mode_type_mask;
    out.body_roll_rate = static_cast<float>(axis(cmd.roll) * finite(limits.max_roll_rate_radps, 0.0));
    out.body_pitch_rate = static_cast<float>(axis(cmd.pitch) * finite(limits.max_pitch_rate_radps, 0.0));
    out.body_yaw_rate = static_cast<float>(axis(cmd.yaw) * finite(limits.max_body_yaw_rate_radps, 0.0));
    return out;
  }
  const double max_tilt = finite(limits.max_tilt_rad, 0.0);
  const auto q = quaternion_from_euler_frd_ned(axis(cmd.roll) * max_tilt, axis(cmd.pitch) * max_tilt,
                                               finite(current_heading_rad, 0.0));
  out.type_mask = angle_mode_type_mask;
  out.q = {static_cast<float>(q[0]), static_cast<float>(q[1]), static_cast<float>(q[2]),
           static_cast<float>(q[3])};
  out.body_yaw_rate = static_cast<float>(axis(cmd.yaw) * finite(limits.max_yaw_rate_radps, 0.0));
  return out;
}

/// Same, with the heading taken from the vehicle's attitude q_wb (telemetry).
inline AttitudeTarget to_attitude_target(const Command& cmd, const CommandLimits& limits,
                                         const Eigen::Quaterniond& q_wb,
                                         std::uint32_t time_boot_ms = 0) noexcept {
  return to_attitude_target(cmd, limits, heading_rad(q_wb), time_boot_ms);
}

}  // namespace racetick
