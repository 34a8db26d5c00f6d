// The command that leaves the library: normalised {throttle, roll, pitch, yaw} plus its mode.
// throttle in [0, 1] = collective thrust / max thrust; roll, pitch, yaw in [-1, 1].
// angle mode: roll/pitch scale to +-max_tilt, yaw to +-max_yaw_rate. rate mode (CTBR): all three
// scale to +-max body rates. Signs follow FRD: +roll right side down, +pitch nose up, +yaw nose right.
#pragma once

#include <cstdint>
#include <numbers>

namespace racetick {

enum class CommandMode : std::uint8_t { angle = 0, rate = 1 };

inline constexpr const char* to_string(CommandMode m) noexcept {
  return m == CommandMode::angle ? "angle" : "rate";
}

struct Command {
  double throttle = 0.0;
  double roll = 0.0;
  double pitch = 0.0;
  double yaw = 0.0;
  CommandMode mode = CommandMode::angle;
};

/// What the normalised axes mean physically, and how fast the guard lets them change.
struct CommandLimits {
  double max_tilt_rad = 55.0 * std::numbers::pi / 180.0;  ///< angle mode: roll/pitch = +-1
  double max_yaw_rate_radps = 3.0;                        ///< angle mode: yaw = +-1
  double max_roll_rate_radps = 8.0;                       ///< rate mode
  double max_pitch_rate_radps = 8.0;                      ///< rate mode
  double max_body_yaw_rate_radps = 4.0;                   ///< rate mode
  double throttle_min = 0.0;
  double throttle_max = 1.0;
  /// Throttle used by the guard's safe command (level, hold altitude): the vehicle's hover throttle.
  double hover_throttle = 0.45;
  /// Slew limits in normalised units per second; <= 0 disables the limit for that group.
  double throttle_slew_per_s = 6.0;
  double attitude_slew_per_s = 12.0;
  double nominal_dt_s = 1.0 / 30.0;  ///< used when the tick's dt is missing or not finite
  double max_dt_s = 0.25;            ///< a longer gap (stall) is treated as this long
};

/// The field table (io/config_json.hpp): one line per member, its JSON key as in meta.json.
template <class V>
void fields(V& v, CommandLimits& c) {
  v.field("max_tilt_rad", c.max_tilt_rad);
  v.field("max_yaw_rate_radps", c.max_yaw_rate_radps);
  v.field("max_roll_rate_radps", c.max_roll_rate_radps);
  v.field("max_pitch_rate_radps", c.max_pitch_rate_radps);
  v.field("max_body_yaw_rate_radps", c.max_body_yaw_rate_radps);
  v.field("throttle_min", c.throttle_min);
  v.field("throttle_max", c.throttle_max);
  v.field("hover_throttle", c.hover_throttle);
  v.field("throttle_slew_per_s", c.throttle_slew_per_s);
  v.field("attitude_slew_per_s", c.attitude_slew_per_s);
  v.field("nominal_dt_s", c.nominal_dt_s);
  v.field("max_dt_s", c.max_dt_s);
}

}  // namespace racetick
