// CommandFailsafe: what the host's control loop flies at time t, given the latest published command.
// Fresh command -> that command. Older than the timeout (the vision loop stalled, as PX4 treats an
// offboard-setpoint loss) -> level attitude at hover throttle; after a further delay -> level with
// throttle below hover, a slow descent. A fresh command releases it. Pure function of its inputs,
// so it is deterministic and testable without threads or clocks.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "racetick/core/command.hpp"
#include "racetick/core/race_state.hpp"

namespace racetick {

/// The latest command the worker published, with its timestamps (seconds, the runtime's clock).
struct PublishedCommand {
  Command command{};
  double t_capture_s = 0.0;  ///< capture time of the frame it was computed from
  double t_publish_s = 0.0;  ///< when the worker published it
  std::int64_t frame_id = -1;
  std::uint64_t sequence = 0;  ///< 1 for the first published command; 0: none yet
  RaceState state = RaceState::idle;
  int gates_passed = 0;
};

struct FailsafeConfig {
  /// A command older than this (publish time to t) engages the failsafe. The camera runs at
  /// 30 Hz, so 0.2 s is about six missed frames (PX4's offboard loss timeout COM_OF_LOSS_T
  /// defaults to 1 s; a racing vision loop should give up sooner).
  double timeout_s = 0.2;
  /// Time at hover (level, hover throttle) before the descent starts.
  double hover_hold_s = 1.0;
  double hover_throttle = 0.45;  ///< level-flight collective (vehicle specific)
  /// Descent: throttle = hover_throttle - descent_throttle_drop (open loop: no altitude feedback
  /// here; a flight stack with an estimator should land with its own controller).
  double descent_throttle_drop = 0.06;
  /// Before any command was published: the command flown (default zero throttle, level: the
  /// vehicle is assumed on the ground until the race loop speaks).
  Command before_first_command{0.0, 0.0, 0.0, 0.0, CommandMode::angle};
};

enum class CommandSource : std::uint8_t {
  none = 0,          ///< nothing published yet: before_first_command
  fresh,             ///< the latest command, within the timeout
  failsafe_hover,    ///< stale: level, hover throttle
  failsafe_descent,  ///< stale for longer: level, below hover
};

inline constexpr const char* to_string(CommandSource s) noexcept {
  switch (s) {
    case CommandSource::none: return "none";
    case CommandSource::fresh: return "fresh";
    case CommandSource::failsafe_hover: return "failsafe_hover";
    case CommandSource::failsafe_descent: return "failsafe_descent";
  }
  return "none";
}

inline constexpr bool is_failsafe(CommandSource s) noexcept {
  return s == CommandSource::failsafe_hover || s == CommandSource::failsafe_descent;
}

/// What command_at(t) returns.
struct HostCommand {
  Command command{};
  CommandSource source = CommandSource::none;
  double age_s = 0.0;  ///< t - publish time of the latest command (0 when none)
  PublishedCommand latest{};
};

class CommandFailsafe {
 public:
  explicit CommandFailsafe(FailsafeConfig config = {}) noexcept : config_(sanitised(config)) {}

  [[nodiscard]] const FailsafeConfig& config() const noexcept { return config_; }

  [[nodiscard]] Command hover_command() const noexcept {
    return Command{config_.hover_throttle, 0.0, 0.0, 0.0, CommandMode::angle};
  }
  [[nodiscard]] Command descent_command() const noexcept {
    return Command{std::max(0.0, config_.hover_throttle - config_.descent_throttle_drop), 0.0, 0.0, 0.0,
                   CommandMode::angle};
  }

  /// The command to fly at t_s given the latest published one. A non-finite t, or a command from
  /// the future beyond a small clock jitter, is treated as stale: the vehicle levels off.
  [[nodiscard]] HostCommand evaluate(const PublishedCommand& latest, double t_s) const noexcept {
    HostCommand out;
    out.latest = latest;
    if (latest.sequence == 0) {
      out.command = config_.before_first_command;
      out.source = CommandSource::none;
      return out;
    }
    const double age = t_s - latest.t_publish_s;
    out.age_s = age;
    const bool sane_age = std::isfinite(age) && age >= -clock_jitter_s;
    if (sane_age && age <= config_.timeout_s) {
      out.command = latest.command;
      out.source = CommandSource::fresh;
    } else if (sane_age && age <= config_.timeout_s + config_.hover_hold_s) {
      out.command = hover_command();
      out.source = CommandSource::failsafe_hover;
    } else if (sane_age) {
      out.command = descent_command();
      out.source = CommandSource::failsafe_descent;
    } else {
      out.command = hover_command();
      out.source = CommandSource::failsafe_hover;
    }
    return out;
  }

 private:
  static constexpr double clock_jitter_s = 1e-3;

  static FailsafeConfig sanitised(FailsafeConfig c) noexcept {
    const FailsafeConfig d{};
    auto finite_or = [](double v, double fallback) { return std::isfinite(v) ? v : fallback; };
    c.timeout_s = std::max(0.0, finite_or(c.timeout_s, d.timeout_s));
    c.hover_hold_s = std::max(0.0, finite_or(c.hover_hold_s, d.hover_hold_s));
    c.hover_throttle = std::clamp(finite_or(c.hover_throttle, d.hover_throttle), 0.0, 1.0);
    c.descent_throttle_drop =
        std::clamp(finite_or(c.descent_throttle_drop, d.descent_throttle_drop), 0.0, c.hover_throttle);
    return c;
  }

  FailsafeConfig config_;
};

}  // namespace racetick
