// Pid: the guards (dt, non-finite), anti-windup, derivative on measurement and its filter.
#include <cmath>
#include <limits>

#include "racetick/control/pid.hpp"
#include "support/catch.hpp"

using racetick::Pid;
using racetick::PidGains;

namespace {
constexpr double k_nan = std::numeric_limits<double>::quiet_NaN();
constexpr double k_inf = std::numeric_limits<double>::infinity();

PidGains p_only(double kp) {
  PidGains g;
  g.kp = kp;
  g.out_min = -10.0;
  g.out_max = 10.0;
  return g;
}
}  // namespace

TEST_CASE("pid: proportional term has the error's sign and output is clamped to the limits") {
  PidGains g = p_only(2.0);
  g.out_min = -1.0;
  g.out_max = 0.5;
  Pid pid(g);
  CHECK(pid.update(0.1, 0.0, 0.01) == Approx(0.2));
  CHECK(pid.update(-0.2, 0.0, 0.01) == Approx(-0.4));
  CHECK(pid.update(10.0, 0.0, 0.01) == Approx(0.5));
  CHECK(pid.update(-10.0, 0.0, 0.01) == Approx(-1.0));
  CHECK(pid.stats().saturated == 2);
}

TEST_CASE("pid: derivative acts on the measurement, so a setpoint step does not kick") {
  PidGains g = p_only(0.0);
  g.kd = 1.0;
  g.d_cutoff_hz = 0.0;  // unfiltered for an exact check
  Pid pid(g);
  CHECK(pid.update(0.0, 1.0, 0.1) == Approx(0.0));   // first sample: no history, no kick
  CHECK(pid.update(5.0, 1.0, 0.1) == Approx(0.0));   // setpoint step: still nothing
  CHECK(pid.update(5.0, 1.2, 0.1) == Approx(-2.0));  // measurement rising 2/s -> -kd * 2
}

TEST_CASE("pid: the derivative low-pass attenuates a one-sample spike") {
  PidGains g = p_only(0.0);
  g.kd = 1.0;
  g.d_cutoff_hz = 2.0;
  Pid filtered(g);
  g.d_cutoff_hz = 0.0;
  Pid raw(g);
  const double dt = 0.01;
  for (int i = 0; i < 10; ++i) {
    filtered.update(0.0, 0.0, dt);
    raw.update(0.0, 0.0, dt);
  }
  const double f = filtered.update(0.0, 0.1, dt);  // 10/s spike
  const double r = raw.update(0.0, 0.1, dt);
  CHECK(r == Approx(-10.0));
  // alpha = dt / (dt + 1/(2 pi fc)) ~ 0.112
  CHECK(f == Approx(-10.0 * 0.01 / (0.01 + 1.0 / (2.0 * 3.14159265358979323846 * 2.0))).epsilon(1e-6));
}

TEST_CASE("pid: a supplied measurement rate is used for the derivative") {
  PidGains g = p_only(1.0);
  g.kd = 0.5;
  g.d_cutoff_hz = 0.0;
  Pid pid(g);
  CHECK(pid.update_with_rate(1.0, 0.0, 2.0, 0.02) == Approx(1.0 - 1.0));
}

TEST_CASE("pid: integrator is clamped to i_limit") {
  PidGains g = p_only(0.0);
  g.ki = 1.0;
  g.i_limit = 0.3;
  Pid pid(g);
  for (int i = 0; i < 100; ++i) pid.update(1.0, 0.0, 0.05);
  CHECK(pid.integral_term() == Approx(0.3));
  CHECK(pid.output() == Approx(0.3));
}

TEST_CASE("pid: conditional integration stops windup while saturated and unwinds at once") {
  PidGains g;
  g.kp = 1.0;
  g.ki = 1.0;
  g.i_limit = 5.0;
  g.out_min = -1.0;
  g.out_max = 1.0;
  Pid pid(g);
  // Saturated high for 10 s: without the rule the integral would reach the 5.0 clamp.
  for (int i = 0; i < 200; ++i) pid.update(2.0, 0.0, 0.05);
  CHECK(pid.output() == Approx(1.0));
  CHECK(pid.integral_term() < 0.05);
  CHECK(pid.stats().integration_held > 150);
  // Error flips: the output leaves saturation immediately (a wound-up integral would hold it high).
  CHECK(pid.update(-0.5, 0.0, 0.05) < 0.0);
}

TEST_CASE("pid: dt <= 0 or non-finite skips the update, then a large dt is clamped") {
  PidGains g = p_only(1.0);
  g.ki = 1.0;
  g.i_limit = 100.0;
  g.max_dt_s = 0.1;
  Pid pid(g);
  const double first = pid.update(1.0, 0.0, 0.05);
  CHECK(pid.update(3.0, 0.0, 0.0) == first);
  CHECK(pid.update(3.0, 0.0, -0.1) == first);
  CHECK(pid.update(3.0, 0.0, k_nan) == first);
  CHECK(pid.update(3.0, 0.0, k_inf) == first);
  CHECK(pid.stats().bad_dt == 4);
  const double before = pid.integral_term();
  pid.update(1.0, 0.0, 5.0);  // a 5 s stall integrates as 0.1 s
  CHECK(pid.integral_term() - before == Approx(0.1));
  CHECK(pid.stats().clamped_dt == 1);
}

TEST_CASE("pid: non-finite input holds the last safe output and leaves the state untouched") {
  PidGains g = p_only(1.0);
  g.ki = 0.5;
  g.kd = 0.1;
  Pid pid(g);
  pid.update(0.4, 0.0, 0.05);
  const double out = pid.output();
  const double integ = pid.integral_term();
  CHECK(pid.update(k_nan, 0.0, 0.05) == out);
  CHECK(pid.update(0.4, k_inf, 0.05) == out);
  CHECK(pid.update_with_rate(0.4, 0.0, k_nan, 0.05) == out);
  CHECK(pid.integral_term() == integ);
  CHECK(pid.stats().non_finite_inputs == 3);
  // The next good sample continues from the pre-NaN history (finite derivative, finite output).
  CHECK(std::isfinite(pid.update(0.4, 0.01, 0.05)));
}

TEST_CASE("pid: non-finite feed-forward contributes zero, finite feed-forward adds kff * ff") {
  PidGains g = p_only(1.0);
  g.kff = 0.5;
  Pid pid(g);
  CHECK(pid.update(0.2, 0.0, 0.05, 1.0) == Approx(0.2 + 0.5));
  CHECK(pid.update(0.2, 0.0, 0.05, k_nan) == Approx(0.2));
  CHECK(pid.stats().non_finite_ff == 1);
}

TEST_CASE("pid: reset forgets the integral and the derivative history") {
  PidGains g = p_only(0.0);
  g.ki = 1.0;
  g.kd = 1.0;
  g.d_cutoff_hz = 0.0;
  g.i_limit = 100.0;
  Pid pid(g);
  for (int i = 0; i < 10; ++i) pid.update(1.0, 0.0, 0.1);
  CHECK(pid.integral_term() > 0.5);
  pid.reset();
  CHECK(pid.integral_term() == 0.0);
  CHECK(pid.output() == 0.0);
  // No derivative from the pre-reset measurement (0 -> 100 would be a huge kick).
  CHECK(pid.update(0.0, 100.0, 0.1) == Approx(-10.0));  // only the integral: ki * (-100) * 0.1
}

TEST_CASE("pid: absurd gains are sanitised and the output stays finite") {
  PidGains g;
  g.kp = k_nan;
  g.ki = k_inf;
  g.out_min = 1.0;
  g.out_max = -1.0;  // swapped
  Pid pid(g);
  CHECK(pid.gains().kp == 0.0);
  CHECK(pid.gains().out_min == -1.0);
  PidGains big = p_only(1e308);
  big.out_min = -1.0;
  big.out_max = 1.0;
  Pid huge(big);
  CHECK(huge.update(1e308, -1e308, 0.01) == 0.0);  // overflow -> held last safe output
}
