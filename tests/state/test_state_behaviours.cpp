#include <cmath>
#include <limits>
#include <numbers>

#include "racetick/state/state_behaviours.hpp"
#include "support/catch.hpp"

using namespace racetick;

TEST_CASE("IDLE commands zero throttle and a neutral attitude") {
  StateBehaviours b;
  const Command c = b.command(RaceState::idle, Telemetry{});
  CHECK(c.throttle == 0.0);
  CHECK(c.roll == 0.0);
  CHECK(c.pitch == 0.0);
  CHECK(c.yaw == 0.0);
}

TEST_CASE("SEEK flies slowly forward and sweeps yaw towards the last seen bearing") {
  StateBehaviours b;
  Command c = b.command(RaceState::seek, Telemetry{});
  CHECK(c.pitch < 0.0);   // nose down = forward
  CHECK(c.pitch > -0.2);  // slowly
  CHECK(c.yaw > 0.0);     // default: right
  b.set_last_bearing_sign(-0.4);
  c = b.command(RaceState::seek, Telemetry{});
  CHECK(c.yaw < 0.0);
  CHECK(std::abs(c.yaw) < 0.4);  // gently
  CHECK(c.throttle >= b.config().hover_throttle);
}

TEST_CASE("RECOVER levels off at hover throttle, compensating tilt and holding altitude") {
  StateBehaviours b;
  Telemetry t;
  t.altitude_m = 2.0;
  b.on_enter(RaceState::recover, t);
  Command c = b.command(RaceState::recover, t);
  CHECK(c.roll == 0.0);
  CHECK(c.pitch == 0.0);
  CHECK(c.throttle == Approx(b.config().hover_throttle));
  t.altitude_m = 1.0;  // sank: more throttle
  CHECK(b.command(RaceState::recover, t).throttle > b.config().hover_throttle);
  Telemetry banked;
  banked.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()));
  CHECK(b.command(RaceState::recover, banked).throttle == Approx(b.config().hover_throttle / std::cos(0.5)));
}

TEST_CASE("DONE descends below hover, then cuts throttle once landed") {
  StateBehaviours b;
  Telemetry t;
  t.altitude_m = 2.0;
  b.on_enter(RaceState::done, t);
  const Command descending = b.command(RaceState::done, t);
  CHECK(descending.throttle < b.config().hover_throttle);
  CHECK(descending.throttle > 0.0);
  t.altitude_m = 0.1;
  CHECK(b.command(RaceState::done, t).throttle == 0.0);
}

TEST_CASE("DONE without altitude cuts throttle after the descent time") {
  StateBehaviours b;
  Telemetry t;
  t.t_s = 10.0;
  b.on_enter(RaceState::done, t);
  t.t_s = 11.0;
  CHECK(b.command(RaceState::done, t).throttle > 0.0);
  t.t_s = 10.0 + b.config().done_descent_max_s + 0.1;
  CHECK(b.command(RaceState::done, t).throttle == 0.0);
}

TEST_CASE("DONE stays landed: a later altitude or clock reading does not spin the motors up again") {
  // Found by tests/runtime/test_hostile_inputs.cpp: after the throttle was cut, an altitude reading
  // above the landed height (or the clock going back) brought the descent throttle back.
  StateBehaviours b;
  Telemetry t;
  t.t_s = 10.0;
  t.altitude_m = 2.0;
  b.on_enter(RaceState::done, t);
  CHECK(b.command(RaceState::done, t).throttle > 0.0);
  t.altitude_m = 0.1;
  CHECK(b.command(RaceState::done, t).throttle == 0.0);
  t.altitude_m = 3.0;
  CHECK(b.command(RaceState::done, t).throttle == 0.0);
  t.altitude_m.reset();
  t.t_s = 0.0;  // backwards
  CHECK(b.command(RaceState::done, t).throttle == 0.0);
}

TEST_CASE("DONE entered on a NaN clock still cuts the throttle after the descent time") {
  StateBehaviours b;
  Telemetry t;
  t.t_s = std::numeric_limits<double>::quiet_NaN();
  b.on_enter(RaceState::done, t);
  CHECK(b.command(RaceState::done, t).throttle > 0.0);
  t.t_s = 20.0;
  CHECK(b.command(RaceState::done, t).throttle > 0.0);
  t.t_s = 20.0 + b.config().done_descent_max_s + 0.1;
  CHECK(b.command(RaceState::done, t).throttle == 0.0);
}

TEST_CASE("RECOVER with no attitude or a NaN altitude still commands a finite level-off") {
  // A NaN quaternion (or a NaN altitude at entry) made the tilt-compensated throttle NaN, which the
  // guard then replaced and counted as a broken controller.
  StateBehaviours b;
  Telemetry entry;
  entry.altitude_m = std::numeric_limits<double>::quiet_NaN();
  b.on_enter(RaceState::recover, entry);
  Telemetry t;
  t.altitude_m = 2.0;
  t.q_wb = Eigen::Quaterniond(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0, 0.0);
  Command c = b.command(RaceState::recover, t);
  CHECK(c.throttle == Approx(b.config().hover_throttle));
  CHECK(c.roll == 0.0);
  CHECK(c.pitch == 0.0);
  CHECK(c.yaw == 0.0);
  t.q_wb = Eigen::Quaterniond(0.0, 0.0, 0.0, 0.0);
  c = b.command(RaceState::recover, t);
  CHECK(c.throttle == Approx(b.config().hover_throttle));
}
