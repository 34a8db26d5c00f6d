// The fixed behaviours of the states the controller does not fly (IDLE, SEEK, RECOVER, DONE),
// as angle-mode commands. APPROACH and TRANSIT belong to the Controller policy.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "racetick/core/command.hpp"
#include "racetick/core/drone_state.hpp"
#include "racetick/core/race_state.hpp"
#include "racetick/core/telemetry.hpp"
#include "racetick/state/race_state_machine.hpp"

namespace racetick {

struct StateBehaviourConfig {
  double hover_throttle = 0.45;              ///< collective that holds altitude, level (vehicle specific)
  double seek_pitch = -0.06;                 ///< slow forward: slightly nose down (normalised, -1..1)
  double seek_yaw = 0.18;                    ///< gentle yaw rate (normalised) towards the last seen bearing
  double done_descent_throttle_drop = 0.06;  ///< DONE: below hover, a slow descent
  double done_landed_altitude_m = 0.2;       ///< DONE: zero throttle once this low (if known)
  double done_descent_max_s = 4.0;           ///< DONE without altitude: zero throttle after this
  double altitude_hold_gain = 0.08;          ///< throttle per metre, where altitude is known
};

/// The field table (io/config_json.hpp): one line per member, its JSON key as in meta.json.
template <class V>
void fields(V& v, StateBehaviourConfig& c) {
  v.field("hover_throttle", c.hover_throttle);
  v.field("seek_pitch", c.seek_pitch);
  v.field("seek_yaw", c.seek_yaw);
  v.field("done_descent_throttle_drop", c.done_descent_throttle_drop);
  v.field("done_landed_altitude_m", c.done_landed_altitude_m);
  v.field("done_descent_max_s", c.done_descent_max_s);
  v.field("altitude_hold_gain", c.altitude_hold_gain);
}

/// Stateless apart from the SEEK sweep direction and the DONE timer and landing. Once DONE has cut
/// the throttle it stays cut: a later altitude or clock reading cannot spin the motors up again.
class StateBehaviours {
 public:
  explicit StateBehaviours(StateBehaviourConfig config = {}) noexcept : config_(config) {}

  [[nodiscard]] const StateBehaviourConfig& config() const noexcept { return config_; }

  /// The sweep turns towards where the target was last seen (+1 right, -1 left).
  void set_last_bearing_sign(double sign) noexcept { sweep_sign_ = sign < 0.0 ? -1.0 : 1.0; }

  void on_enter(RaceState s, const Telemetry& tel) noexcept {
    entered_t_s_ = tel.t_s;
    hold_altitude_m_ = tel.altitude_m;
    landed_ = false;
    (void)s;
  }

  /// The fixed behaviour's command; the tilt correction reads the drone state's attitude.
  [[nodiscard]] Command command(RaceState s, const Telemetry& tel) noexcept {
    return command(s, tel, DroneState::from_telemetry(tel));
  }
  [[nodiscard]] Command command(RaceState s, const Telemetry& tel, const DroneState& drone) noexcept {
    switch (s) {
      case RaceState::idle: return Command{0.0, 0.0, 0.0, 0.0, CommandMode::angle};
      case RaceState::seek:
        return Command{level_throttle(tel, drone), 0.0, config_.seek_pitch, sweep_sign_ * config_.seek_yaw,
                       CommandMode::angle};
      case RaceState::recover: return Command{level_throttle(tel, drone), 0.0, 0.0, 0.0, CommandMode::angle};
      case RaceState::done: {
        // DONE entered on a non-finite clock reading: the descent time counts from the first finite one.
        if (!std::isfinite(entered_t_s_)) entered_t_s_ = tel.t_s;
        landed_ = landed_ || (tel.altitude_m ? *tel.altitude_m < config_.done_landed_altitude_m
                                             : tel.t_s - entered_t_s_ > config_.done_descent_max_s);
        const double thr = landed_ ? 0.0 : config_.hover_throttle - config_.done_descent_throttle_drop;
        return Command{thr, 0.0, 0.0, 0.0, CommandMode::angle};
      }
      case RaceState::approach:
      case RaceState::transit: break;  // the Controller's
    }
    return Command{config_.hover_throttle, 0.0, 0.0, 0.0, CommandMode::angle};
  }

 private:
  // Hover throttle corrected for the current tilt, holding the altitude the state was entered at.
  // An attitude or altitude that is not finite (or a zero quaternion) gives no correction.
  [[nodiscard]] double level_throttle(const Telemetry& tel, const DroneState& drone) const noexcept {
    const double raw_tilt = drone.attitude_valid
                                ? tilt_rad(drone.q_wb)
                                : std::numeric_limits<double>::quiet_NaN();              // NaN: no attitude
    const double tilt = std::isfinite(raw_tilt) ? std::clamp(raw_tilt, 0.0, 1.0) : 0.0;  // cap (~57 deg)
    double thr = config_.hover_throttle / std::cos(tilt);
    if (tel.altitude_m && hold_altitude_m_ && std::isfinite(*tel.altitude_m) &&
        std::isfinite(*hold_altitude_m_)) {
      thr += std::clamp(config_.altitude_hold_gain * (*hold_altitude_m_ - *tel.altitude_m), -0.15, 0.15);
    }
    return thr;
  }

  StateBehaviourConfig config_;
  double sweep_sign_ = 1.0;
  double entered_t_s_ = 0.0;
  std::optional<double> hold_altitude_m_;
  bool landed_ = false;
};

}  // namespace racetick
