// Pid: a single-axis PID for the pilot's loops, with the guards a production flight controller has
// (PX4 rate_control, Betaflight pid.c): derivative on measurement through a first-order low-pass,
// integrator clamp plus conditional integration while the output saturates, dt and non-finite guards,
// output limits and feed-forward. noexcept and allocation-free: it runs inside RaceTick::tick.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

namespace racetick {

struct PidGains {
  double kp = 0.0;
  double ki = 0.0;
  double kd = 0.0;   ///< on the measurement's rate (no derivative kick on a setpoint step)
  double kff = 0.0;  ///< multiplies the feed-forward input
  /// Cut-off of the first-order low-pass on the derivative, Hz; <= 0 or non-finite: no filter.
  double d_cutoff_hz = 8.0;
  double i_limit = 1.0;  ///< |ki * integral| never exceeds this (output units)
  double out_min = -1.0;
  double out_max = 1.0;
  /// A longer step (a stalled tick) integrates and differentiates as if it were this long.
  double max_dt_s = 0.1;
};

/// The field table (io/config_json.hpp): JSON key and valid range of each gain.
template <class V>
void fields(V& v, PidGains& g) {
  v.field("kp", g.kp, 0.0, 100.0);
  v.field("ki", g.ki, 0.0, 100.0);
  v.field("kd", g.kd, 0.0, 100.0);
  v.field("kff", g.kff, -100.0, 100.0);
  v.field("d_cutoff_hz", g.d_cutoff_hz, 0.0, 1000.0);
  v.field("i_limit", g.i_limit, 0.0, 10.0);
  v.field("out_min", g.out_min, -10.0, 10.0);
  v.field("out_max", g.out_max, -10.0, 10.0);
  v.field("max_dt_s", g.max_dt_s, 1e-4, 10.0);
  v.check(g.out_max >= g.out_min, "out_max", "a value >= out_min", g.out_max);
}

/// What the guards did, for the log and the tests.
struct PidStats {
  std::uint64_t updates = 0;
  std::uint64_t non_finite_inputs = 0;  ///< setpoint/measurement/rate not finite: update skipped
  std::uint64_t non_finite_ff = 0;      ///< feed-forward not finite: contributed zero
  std::uint64_t bad_dt = 0;             ///< dt <= 0 or not finite: update skipped
  std::uint64_t clamped_dt = 0;         ///< dt > max_dt_s
  std::uint64_t saturated = 0;          ///< output hit a limit
  std::uint64_t integration_held = 0;   ///< integration suppressed by the anti-windup rule
};

/// Single-axis PID. Error = setpoint - measurement. The derivative acts on the measurement (or on
/// a measured rate the caller supplies, e.g. a velocity), so a setpoint step does not kick.
/// Invariants: the output is always finite and inside [out_min, out_max]; the integral term is
/// always finite and inside [-i_limit, i_limit].
class Pid {
 public:
  explicit Pid(PidGains gains = {}) noexcept : gains_(sanitised(gains)) {}

  [[nodiscard]] const PidGains& gains() const noexcept { return gains_; }
  void set_gains(const PidGains& gains) noexcept { gains_ = sanitised(gains); }
  [[nodiscard]] const PidStats& stats() const noexcept { return stats_; }

  /// Forget the integral, the derivative history and the last output (call on a state change:
  /// an integral built up for one target means nothing for the next).
  void reset() noexcept {
    integral_ = 0.0;
    d_filtered_ = 0.0;
    has_filter_state_ = false;
    has_previous_ = false;
    last_output_ = 0.0;
    last_p_ = last_d_ = last_ff_ = 0.0;
  }

  /// Derivative from successive measurements (finite differences, low-passed).
  double update(double setpoint, double measurement, double dt_s, double feedforward = 0.0) noexcept {
    return step(setpoint, measurement, std::numeric_limits<double>::quiet_NaN(), false, dt_s, feedforward);
  }

  /// Derivative from a measured rate of the measurement (e.g. velocity for a position loop), low-passed.
  double update_with_rate(double setpoint, double measurement, double measurement_rate, double dt_s,
                          double feedforward = 0.0) noexcept {
    return step(setpoint, measurement, measurement_rate, true, dt_s, feedforward);
  }

  [[nodiscard]] double output() const noexcept { return last_output_; }
  [[nodiscard]] double integral_term() const noexcept { return integral_; }
  [[nodiscard]] double p_term() const noexcept { return last_p_; }
  [[nodiscard]] double d_term() const noexcept { return last_d_; }
  [[nodiscard]] double ff_term() const noexcept { return last_ff_; }

 private:
  static double finite_or(double v, double fallback) noexcept { return std::isfinite(v) ? v : fallback; }
  static PidGains sanitised(PidGains g) noexcept {
    g.kp = finite_or(g.kp, 0.0);
    g.ki = finite_or(g.ki, 0.0);
    g.kd = finite_or(g.kd, 0.0);
    g.kff = finite_or(g.kff, 0.0);
    g.d_cutoff_hz = finite_or(g.d_cutoff_hz, 0.0);
    g.i_limit = std::max(0.0, finite_or(g.i_limit, 0.0));
    g.out_min = finite_or(g.out_min, -1.0);
    g.out_max = finite_or(g.out_max, 1.0);
    if (g.out_max < g.out_min) std::swap(g.out_min, g.out_max);
    g.max_dt_s = finite_or(g.max_dt_s, 0.1) > 0.0 ? g.max_dt_s : 0.1;
    return g;
  }

  double step(double setpoint, double measurement, double rate, bool has_rate, double dt_s,
              double feedforward) noexcept {
    ++stats_.updates;
    if (!std::isfinite(setpoint) || !std::isfinite(measurement) || (has_rate && !std::isfinite(rate))) {
      // A broken sensor sample must not poison the integral or the derivative history: hold the
      // last safe output and carry on from the state before it.
      ++stats_.non_finite_inputs;
      return last_output_;
    }
    if (!std::isfinite(dt_s) || dt_s <= 0.0) {
      ++stats_.bad_dt;  // a repeated or reordered sample: nothing to integrate
      return last_output_;
    }
    if (dt_s > gains_.max_dt_s) {
      ++stats_.clamped_dt;
      dt_s = gains_.max_dt_s;
    }
    double ff = gains_.kff * feedforward;
    if (!std::isfinite(ff)) {
      ++stats_.non_finite_ff;
      ff = 0.0;
    }

    const double error = setpoint - measurement;
    const double p = gains_.kp * error;

    // Derivative on measurement; the first sample after a reset has no history (no kick).
    double d_raw = 0.0;
    bool have_d = false;
    if (has_rate) {
      d_raw = rate;
      have_d = true;
    } else if (has_previous_) {
      d_raw = (measurement - previous_measurement_) / dt_s;
      have_d = true;
    }
    if (have_d) {
      if (gains_.d_cutoff_hz > 0.0 && has_filter_state_) {
        const double tau = 1.0 / (2.0 * std::numbers::pi * gains_.d_cutoff_hz);
        const double alpha = dt_s / (dt_s + tau);
        d_filtered_ += alpha * (d_raw - d_filtered_);
      } else {
        d_filtered_ = d_raw;
      }
      has_filter_state_ = true;
    }
    const double d = -gains_.kd * d_filtered_;
    previous_measurement_ = measurement;
    has_previous_ = true;

    // Conditional integration (anti-windup): integrate only when the output is not saturated,
    // or when this error drives it back from the limit. The clamp bounds the term regardless.
    const double unsat_before = p + integral_ + d + ff;
    const bool high = unsat_before >= gains_.out_max;
    const bool low = unsat_before <= gains_.out_min;
    const double di = gains_.ki * error * dt_s;
    if ((high && di > 0.0) || (low && di < 0.0)) {
      ++stats_.integration_held;
    } else {
      const double next = std::clamp(integral_ + di, -gains_.i_limit, gains_.i_limit);
      if (std::isfinite(next)) integral_ = next;
    }

    double out = p + integral_ + d + ff;
    if (!std::isfinite(out)) {
      // Only reachable with absurd gains x inputs overflowing: keep the last safe output.
      ++stats_.non_finite_inputs;
      return last_output_;
    }
    if (out > gains_.out_max || out < gains_.out_min) ++stats_.saturated;
    out = std::clamp(out, gains_.out_min, gains_.out_max);
    last_p_ = p;
    last_d_ = d;
    last_ff_ = ff;
    last_output_ = out;
    return out;
  }

  PidGains gains_;
  PidStats stats_{};
  double integral_ = 0.0;
  double d_filtered_ = 0.0;
  bool has_filter_state_ = false;
  double previous_measurement_ = 0.0;
  bool has_previous_ = false;
  double last_output_ = 0.0;
  double last_p_ = 0.0;
  double last_d_ = 0.0;
  double last_ff_ = 0.0;
};

}  // namespace racetick
