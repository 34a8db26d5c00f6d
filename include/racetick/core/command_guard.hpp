// CommandGuard: the last stage before a command leaves the library. Whatever comes in, what goes
// out is finite, inside its limits and slew-limited. A non-finite input is a broken controller: the
// whole command is replaced by the safe command (level, zero rates, hover throttle), not patched
// axis by axis, and the event is counted.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "racetick/core/command.hpp"

namespace racetick {

struct CommandGuardStats {
  std::uint64_t commands = 0;
  std::uint64_t non_finite = 0;  ///< inputs replaced by the safe command
  std::uint64_t clamped = 0;     ///< inputs with at least one axis out of range
  std::uint64_t slewed = 0;      ///< outputs changed by the slew limit
};

class CommandGuard {
 public:
  explicit CommandGuard(CommandLimits limits = {}) noexcept : limits_(sanitised(limits)) {}

  [[nodiscard]] const CommandLimits& limits() const noexcept { return limits_; }
  [[nodiscard]] const CommandGuardStats& stats() const noexcept { return stats_; }

  /// Level attitude (or zero rates), no yaw, hover throttle.
  [[nodiscard]] Command safe_command(CommandMode mode = CommandMode::angle) const noexcept {
    return Command{limits_.hover_throttle, 0.0, 0.0, 0.0, mode};
  }

  /// Forget the previous output: the next command is not slew-limited against it.
  void reset() noexcept { has_previous_ = false; }

  /// Guards `in` given the time since the previous guarded command (seconds).
  [[nodiscard]] Command apply(const Command& in, double dt_s) noexcept {
    ++stats_.commands;
    const CommandMode mode =
        (in.mode == CommandMode::angle || in.mode == CommandMode::rate) ? in.mode : CommandMode::angle;
    Command out{in.throttle, in.roll, in.pitch, in.yaw, mode};
    if (!(std::isfinite(in.throttle) && std::isfinite(in.roll) && std::isfinite(in.pitch) &&
          std::isfinite(in.yaw))) {
      ++stats_.non_finite;
      out = safe_command(mode);
    }
    const Command unclamped = out;
    out.throttle = std::clamp(out.throttle, limits_.throttle_min, limits_.throttle_max);
    out.roll = std::clamp(out.roll, -1.0, 1.0);
    out.pitch = std::clamp(out.pitch, -1.0, 1.0);
    out.yaw = std::clamp(out.yaw, -1.0, 1.0);
    if (out.throttle != unclamped.throttle || out.roll != unclamped.roll || out.pitch != unclamped.pitch ||
        out.yaw != unclamped.yaw) {
      ++stats_.clamped;
    }

    // A mode switch changes what the axes mean: slewing across it would be meaningless.
    if (has_previous_ && previous_.mode == out.mode) {
      const double dt = guarded_dt(dt_s);
      const Command before = out;
      out.throttle = slew(previous_.throttle, out.throttle, limits_.throttle_slew_per_s * dt);
      out.roll = slew(previous_.roll, out.roll, limits_.attitude_slew_per_s * dt);
      out.pitch = slew(previous_.pitch, out.pitch, limits_.attitude_slew_per_s * dt);
      out.yaw = slew(previous_.yaw, out.yaw, limits_.attitude_slew_per_s * dt);
      if (out.throttle != before.throttle || out.roll != before.roll || out.pitch != before.pitch ||
          out.yaw != before.yaw) {
        ++stats_.slewed;
      }
    }
    previous_ = out;
    has_previous_ = true;
    return out;
  }

 private:
  static double finite_or(double v, double fallback) noexcept { return std::isfinite(v) ? v : fallback; }
  // Limits come from configuration; keep the guard itself well defined even when they are odd.
  static CommandLimits sanitised(CommandLimits l) noexcept {
    const CommandLimits d{};
    l.throttle_min = std::clamp(finite_or(l.throttle_min, d.throttle_min), 0.0, 1.0);
    l.throttle_max = std::clamp(finite_or(l.throttle_max, d.throttle_max), l.throttle_min, 1.0);
    l.hover_throttle =
        std::clamp(finite_or(l.hover_throttle, d.hover_throttle), l.throttle_min, l.throttle_max);
    l.throttle_slew_per_s = finite_or(l.throttle_slew_per_s, d.throttle_slew_per_s);
    l.attitude_slew_per_s = finite_or(l.attitude_slew_per_s, d.attitude_slew_per_s);
    l.nominal_dt_s = finite_or(l.nominal_dt_s, d.nominal_dt_s) > 0.0 ? l.nominal_dt_s : d.nominal_dt_s;
    l.max_dt_s = finite_or(l.max_dt_s, d.max_dt_s) > 0.0 ? l.max_dt_s : d.max_dt_s;
    return l;
  }
  [[nodiscard]] double guarded_dt(double dt_s) const noexcept {
    if (!std::isfinite(dt_s) || dt_s <= 0.0) return limits_.nominal_dt_s;
    return std::min(dt_s, limits_.max_dt_s);
  }
  static double slew(double from, double to, double max_step) noexcept {
    if (!(max_step > 0.0)) return to;  // disabled
    return std::clamp(to, from - max_step, from + max_step);
  }

  CommandLimits limits_;
  CommandGuardStats stats_{};
  Command previous_{};
  bool has_previous_ = false;
};

}  // namespace racetick
