#include <cmath>
#include <limits>

#include "racetick/core/command_guard.hpp"
#include "support/catch.hpp"

using racetick::Command;
using racetick::CommandGuard;
using racetick::CommandLimits;
using racetick::CommandMode;

namespace {
constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();
constexpr double inf_v = std::numeric_limits<double>::infinity();

bool finite_and_inside(const Command& c, const CommandLimits& l) {
  return std::isfinite(c.throttle) && std::isfinite(c.roll) && std::isfinite(c.pitch) &&
         std::isfinite(c.yaw) && c.throttle >= l.throttle_min && c.throttle <= l.throttle_max &&
         std::abs(c.roll) <= 1.0 && std::abs(c.pitch) <= 1.0 && std::abs(c.yaw) <= 1.0;
}
}  // namespace

TEST_CASE("guard passes an in-range command through unchanged") {
  CommandGuard guard;
  const Command in{0.5, 0.2, -0.3, 0.1, CommandMode::angle};
  const Command out = guard.apply(in, 1.0 / 30.0);
  CHECK(out.throttle == 0.5);
  CHECK(out.roll == 0.2);
  CHECK(out.pitch == -0.3);
  CHECK(out.yaw == 0.1);
  CHECK(guard.stats().clamped == 0);
}

TEST_CASE("guard replaces a command with a NaN axis by the safe command") {
  CommandLimits limits;
  limits.hover_throttle = 0.42;
  CommandGuard guard(limits);
  const Command out = guard.apply(Command{0.5, nan_v, 0.1, 0.1, CommandMode::angle}, 0.03);
  CHECK(out.throttle == Approx(0.42));
  CHECK(out.roll == 0.0);
  CHECK(out.pitch == 0.0);
  CHECK(out.yaw == 0.0);
  CHECK(guard.stats().non_finite == 1);
}

TEST_CASE("guard replaces infinite throttle by hover throttle, in rate mode too") {
  CommandGuard guard;
  const Command out = guard.apply(Command{inf_v, 0.3, 0.3, 0.3, CommandMode::rate}, 0.03);
  CHECK(out.mode == CommandMode::rate);
  CHECK(out.throttle == Approx(guard.limits().hover_throttle));
  CHECK(out.roll == 0.0);
  CHECK(out.yaw == 0.0);
}

TEST_CASE("guard clamps huge values into the normalised ranges in both modes") {
  for (CommandMode mode : {CommandMode::angle, CommandMode::rate}) {
    CommandGuard guard;
    const Command out = guard.apply(Command{1e9, -1e12, 7.0, -3.0, mode}, 0.03);
    CHECK(out.throttle == 1.0);
    CHECK(out.roll == -1.0);
    CHECK(out.pitch == 1.0);
    CHECK(out.yaw == -1.0);
    CHECK(out.mode == mode);
    CHECK(guard.stats().clamped == 1);
  }
}

TEST_CASE("guard honours a configured throttle window") {
  CommandLimits limits;
  limits.throttle_min = 0.1;
  limits.throttle_max = 0.8;
  CommandGuard guard(limits);
  CHECK(guard.apply(Command{0.0, 0, 0, 0, CommandMode::angle}, 0.03).throttle == Approx(0.1));
  guard.reset();
  CHECK(guard.apply(Command{0.95, 0, 0, 0, CommandMode::angle}, 0.03).throttle == Approx(0.8));
}

TEST_CASE("guard slew-limits steps between consecutive commands") {
  CommandLimits limits;
  limits.attitude_slew_per_s = 3.0;  // 0.1 per 1/30 s
  limits.throttle_slew_per_s = 1.5;  // 0.05 per 1/30 s
  CommandGuard guard(limits);
  (void)guard.apply(Command{0.5, 0.0, 0.0, 0.0, CommandMode::angle}, 1.0 / 30.0);
  const Command out = guard.apply(Command{1.0, 1.0, -1.0, 0.5, CommandMode::angle}, 1.0 / 30.0);
  CHECK(out.throttle == Approx(0.55));
  CHECK(out.roll == Approx(0.1));
  CHECK(out.pitch == Approx(-0.1));
  CHECK(out.yaw == Approx(0.1));
  CHECK(guard.stats().slewed == 1);
}

TEST_CASE("guard uses the nominal dt when dt is NaN, negative or zero, and caps long gaps") {
  CommandLimits limits;
  limits.attitude_slew_per_s = 3.0;
  limits.nominal_dt_s = 1.0 / 30.0;
  limits.max_dt_s = 0.1;
  for (double dt : {nan_v, -1.0, 0.0}) {
    CommandGuard guard(limits);
    (void)guard.apply(Command{0.5, 0.0, 0, 0, CommandMode::angle}, 0.03);
    CHECK(guard.apply(Command{0.5, 1.0, 0, 0, CommandMode::angle}, dt).roll == Approx(0.1));
  }
  CommandGuard guard(limits);
  (void)guard.apply(Command{0.5, 0.0, 0, 0, CommandMode::angle}, 0.03);
  CHECK(guard.apply(Command{0.5, 1.0, 0, 0, CommandMode::angle}, 100.0).roll == Approx(0.3));
}

TEST_CASE("guard does not slew across a mode switch") {
  CommandLimits limits;
  limits.attitude_slew_per_s = 3.0;
  CommandGuard guard(limits);
  (void)guard.apply(Command{0.5, 0.0, 0.0, 0.0, CommandMode::angle}, 0.03);
  const Command out = guard.apply(Command{0.5, 0.9, 0.0, 0.0, CommandMode::rate}, 0.03);
  CHECK(out.roll == Approx(0.9));
}

TEST_CASE("guard output is finite and inside limits for any input, with odd limits too") {
  CommandLimits odd;
  odd.hover_throttle = nan_v;
  odd.throttle_max = -5.0;
  odd.attitude_slew_per_s = inf_v;
  odd.nominal_dt_s = nan_v;
  const double values[] = {nan_v, inf_v, -inf_v, 0.0, 0.5, -0.5, 2.0, -2.0, 1e300};
  for (const CommandLimits& limits : {CommandLimits{}, odd}) {
    CommandGuard guard(limits);
    for (double a : values) {
      for (double b : values) {
        const Command out = guard.apply(Command{a, b, a, b, CommandMode::angle}, b);
        REQUIRE(finite_and_inside(out, guard.limits()));
      }
    }
  }
}
