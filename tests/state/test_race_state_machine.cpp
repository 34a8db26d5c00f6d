#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "racetick/state/race_state_machine.hpp"
#include "support/catch.hpp"

using racetick::RaceState;
using racetick::RaceStateConfig;
using racetick::RaceStateMachine;
using racetick::RecoverCause;
using racetick::StateInput;
using racetick::StateStep;
using racetick::Telemetry;

namespace {

Telemetry level_telemetry() {
  Telemetry t;
  t.q_wb = Eigen::Quaterniond::Identity();
  return t;
}

Telemetry tilted(double deg) {
  Telemetry t;
  t.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, Eigen::Vector3d::UnitX()));
  return t;
}

// Feeds the machine one frame at a time with level telemetry unless told otherwise.
struct Driver {
  explicit Driver(RaceStateConfig c = {}) : sm(c) {}
  RaceStateMachine sm;
  std::vector<RaceState> visited;
  int passes = 0;

  StateStep frame(bool detected, std::optional<double> dist, Telemetry tel = level_telemetry()) {
    const StateStep s = sm.step(StateInput{detected, dist, &tel});
    if (visited.empty() || visited.back() != s.to) visited.push_back(s.to);
    if (s.gate_passed) ++passes;
    return s;
  }
  // Approach from `from` to `to` metres at `step` metres per frame, gate in view.
  void fly(double from, double to, double step) {
    if (from > to) {
      for (double d = from; d > to; d -= step) frame(true, d);
    } else {
      for (double d = from; d < to; d += step) frame(true, d);
    }
  }
  void enter_approach() {
    frame(true, 10.0);
    REQUIRE(sm.state() == RaceState::approach);
  }
  // Closes in at 0.3 m/frame from 6 m until committed; returns the distance at commit.
  double commit() {
    double d = 6.0;
    while (sm.state() != RaceState::transit && d > 0.0) frame(true, d -= 0.3);
    REQUIRE(sm.state() == RaceState::transit);
    return d;
  }
  // A full pass: commit, keep closing through the blind spot, then the gate falls behind.
  void pass_gate() {
    double d = commit();
    while (d > 0.5) frame(false, d -= 0.3);
    const int before = passes;
    while (passes == before && d < 5.0) frame(false, d += 0.3);
    REQUIRE(passes == before + 1);
  }
};

RaceStateConfig gates(int n) {
  RaceStateConfig c;
  c.gate_count = n;
  return c;
}

}  // namespace

TEST_CASE("starts in IDLE and stays there until a gate is detected") {
  Driver d;
  CHECK(d.sm.state() == RaceState::idle);
  for (int i = 0; i < 100; ++i) d.frame(false, std::nullopt);
  CHECK(d.sm.state() == RaceState::idle);
  const StateStep s = d.frame(true, 12.0);
  CHECK(s.from == RaceState::idle);
  CHECK(s.to == RaceState::approach);
}

TEST_CASE("IDLE ignores crash triggers: the drone is not flying") {
  Driver d;
  Telemetry t;
  t.collision = true;
  d.frame(false, std::nullopt, t);
  CHECK(d.sm.state() == RaceState::idle);
}

TEST_CASE("APPROACH holds while the gate is far, even when closing fast") {
  Driver d;
  d.enter_approach();
  d.fly(30.0, 2.6, 0.5);
  CHECK(d.sm.state() == RaceState::approach);
}

TEST_CASE("APPROACH goes to SEEK after exactly N missed frames") {
  RaceStateConfig c;
  c.seek_after_missed_frames = 5;
  Driver d(c);
  d.enter_approach();
  for (int i = 0; i < 4; ++i) d.frame(false, 9.0);
  CHECK(d.sm.state() == RaceState::approach);
  d.frame(false, 9.0);
  CHECK(d.sm.state() == RaceState::seek);
}

TEST_CASE("a detection resets the missed-frame count") {
  RaceStateConfig c;
  c.seek_after_missed_frames = 5;
  Driver d(c);
  d.enter_approach();
  for (int k = 0; k < 10; ++k) {
    for (int i = 0; i < 4; ++i) d.frame(false, 9.0);
    d.frame(true, 9.0);
  }
  CHECK(d.sm.state() == RaceState::approach);
}

TEST_CASE("SEEK is left for APPROACH when the gate is reacquired") {
  Driver d;
  d.enter_approach();
  for (int i = 0; i < 20; ++i) d.frame(false, std::nullopt);
  REQUIRE(d.sm.state() == RaceState::seek);
  for (int i = 0; i < 20; ++i) d.frame(false, std::nullopt);
  CHECK(d.sm.state() == RaceState::seek);
  d.frame(true, 8.0);
  CHECK(d.sm.state() == RaceState::approach);
}

TEST_CASE("SEEK can require several detections to reacquire") {
  RaceStateConfig c;
  c.reacquire_frames = 3;
  Driver d(c);
  d.enter_approach();
  for (int i = 0; i < 20; ++i) d.frame(false, std::nullopt);
  d.frame(true, 8.0);
  d.frame(true, 8.0);
  CHECK(d.sm.state() == RaceState::seek);
  d.frame(true, 8.0);
  CHECK(d.sm.state() == RaceState::approach);
}

TEST_CASE("distance alternating +-0.3 m between 1 and 2.5 m never commits") {
  Driver d;
  d.enter_approach();
  for (int i = 0; i < 600; ++i) d.frame(true, (i % 2 == 0) ? 2.05 : 1.45);
  CHECK(d.sm.state() == RaceState::approach);
  CHECK(d.sm.commit_streak() <= 1);
}

TEST_CASE("distance with random +-0.3 m jitter between 1 and 2.5 m, not closing, never commits") {
  for (unsigned seed = 1; seed <= 10; ++seed) {
    Driver d;
    d.enter_approach();
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> jitter(-0.3, 0.3);
    for (int i = 0; i < 3000; ++i) {
      const double base = 1.75 + 0.3 * std::sin(0.02 * i);  // a hovering drone drifting slowly
      d.frame(true, std::clamp(base + jitter(rng), 1.0, 2.5));
    }
    INFO("seed " << seed);
    CHECK(d.sm.state() == RaceState::approach);
    CHECK(d.passes == 0);
  }
}

TEST_CASE("one or two frames of closing do not commit, three do") {
  Driver d;
  d.enter_approach();
  d.frame(true, 2.6);  // hovering just outside
  d.frame(true, 2.6);
  d.frame(true, 2.4);  // closing frame 1
  d.frame(true, 2.2);  // closing frame 2
  CHECK(d.sm.state() == RaceState::approach);
  CHECK(d.sm.commit_streak() == 2);
  d.frame(true, 2.25);  // not closing: streak broken
  d.frame(true, 2.1);   // 1
  d.frame(true, 1.95);  // 2
  CHECK(d.sm.state() == RaceState::approach);
  d.frame(true, 1.8);  // 3
  CHECK(d.sm.state() == RaceState::transit);
}

TEST_CASE("closing by less than 0.1 m per frame does not commit") {
  Driver d;
  d.enter_approach();
  d.fly(2.4, 0.5, 0.08);
  CHECK(d.sm.state() == RaceState::approach);
}

TEST_CASE("commitment needs close_enough: closing frames outside 2.5 m do not count") {
  Driver d;
  d.enter_approach();
  d.frame(true, 3.1);
  d.frame(true, 2.8);
  d.frame(true, 2.55);
  d.frame(true, 2.3);  // first close_enough closing frame
  CHECK(d.sm.state() == RaceState::approach);
  d.frame(true, 2.1);
  d.frame(true, 1.9);
  CHECK(d.sm.state() == RaceState::transit);
}

TEST_CASE("TRANSIT is not left while the gate is out of view and the distance keeps falling") {
  Driver d;
  d.enter_approach();
  d.fly(6.0, 1.5, 0.3);
  REQUIRE(d.sm.state() == RaceState::transit);
  for (int i = 0; i < 30; ++i) d.frame(false, 1.5 - 0.04 * i);  // blind spot, still closing
  CHECK(d.sm.state() == RaceState::transit);
}

TEST_CASE("after commit, the distance increasing ends TRANSIT and counts the gate once") {
  Driver d(gates(3));
  d.enter_approach();
  d.pass_gate();
  CHECK(d.sm.state() == RaceState::approach);
  CHECK(d.sm.gates_passed() == 1);
  CHECK(d.passes == 1);
  // The passed gate keeps receding: no second count.
  for (double dist = 3.0; dist < 10.0; dist += 0.3) d.frame(false, dist);
  CHECK(d.passes == 1);
}

TEST_CASE("one noisy frame at the closest point does not end TRANSIT") {
  Driver d;
  d.enter_approach();
  d.fly(6.0, 1.0, 0.3);
  REQUIRE(d.sm.state() == RaceState::transit);
  d.frame(false, 0.9);
  d.frame(false, 0.98);  // +0.08: below the pass margin
  CHECK(d.sm.state() == RaceState::transit);
  d.frame(false, 0.7);
  d.frame(false, 0.9);  // +0.2 above the minimum
  CHECK(d.sm.state() == RaceState::approach);
  CHECK(d.passes == 1);
}

TEST_CASE("passing the last gate gives DONE, and DONE is terminal") {
  Driver d(gates(2));
  d.enter_approach();
  d.pass_gate();
  d.frame(true, 12.0);
  d.pass_gate();
  CHECK(d.sm.state() == RaceState::done);
  CHECK(d.sm.gates_passed() == 2);
  Telemetry crash;
  crash.collision = true;
  d.frame(true, 5.0, crash);
  d.fly(6.0, 0.5, 0.3);
  for (int i = 0; i < 50; ++i) d.frame(false, std::nullopt);
  CHECK(d.sm.state() == RaceState::done);
  CHECK(d.sm.gates_passed() == 2);
}

TEST_CASE("a clean race visits IDLE, (APPROACH, TRANSIT) per gate, then DONE") {
  Driver d(gates(3));
  d.frame(false, std::nullopt);
  d.enter_approach();
  for (int g = 0; g < 3; ++g) {
    d.frame(true, 12.0);
    d.pass_gate();
  }
  const std::vector<RaceState> expected{RaceState::idle,     RaceState::approach, RaceState::transit,
                                        RaceState::approach, RaceState::transit,  RaceState::approach,
                                        RaceState::transit,  RaceState::done};
  CHECK(d.visited == expected);
}

TEST_CASE("gate_count 0 never ends the run") {
  Driver d(gates(0));
  d.enter_approach();
  for (int g = 0; g < 5; ++g) {
    d.frame(true, 12.0);
    d.pass_gate();
  }
  CHECK(d.sm.state() == RaceState::approach);
  CHECK(d.sm.gates_passed() == 5);
}

TEST_CASE("TRANSIT without a pass times out into SEEK") {
  RaceStateConfig c;
  c.transit_timeout_frames = 20;
  Driver d(c);
  d.enter_approach();
  const double at_commit = d.commit();
  for (int i = 0; i < 19; ++i) d.frame(false, at_commit);
  CHECK(d.sm.state() == RaceState::transit);
  d.frame(false, 1.0);
  CHECK(d.sm.state() == RaceState::seek);
  CHECK(d.passes == 0);
}

TEST_CASE("a collision flag sends SEEK, APPROACH and TRANSIT to RECOVER") {
  Telemetry crash;
  crash.collision = true;
  {
    Driver d;
    d.enter_approach();
    const StateStep s = d.frame(true, 8.0, crash);
    CHECK(s.to == RaceState::recover);
    CHECK(s.recover_cause == RecoverCause::collision);
  }
  {
    Driver d;
    d.enter_approach();
    for (int i = 0; i < 20; ++i) d.frame(false, std::nullopt);
    REQUIRE(d.sm.state() == RaceState::seek);
    CHECK(d.frame(false, std::nullopt, crash).to == RaceState::recover);
  }
  {
    Driver d;
    d.enter_approach();
    d.fly(6.0, 1.0, 0.3);
    REQUIRE(d.sm.state() == RaceState::transit);
    CHECK(d.frame(false, 0.8, crash).to == RaceState::recover);
    CHECK(d.passes == 0);
  }
}

TEST_CASE("an acceleration spike triggers RECOVER, full thrust does not") {
  Driver d;
  d.enter_approach();
  Telemetry full_thrust;
  full_thrust.accel_frd_mps2 = {0.0, 0.0, -4.5 * racetick::gravity_mps2};
  d.frame(true, 9.0, full_thrust);
  CHECK(d.sm.state() == RaceState::approach);
  Telemetry spike;
  spike.accel_frd_mps2 = {-80.0, 10.0, -9.0};
  const StateStep s = d.frame(true, 9.0, spike);
  CHECK(s.to == RaceState::recover);
  CHECK(s.recover_cause == RecoverCause::accel_spike);
}

TEST_CASE("an attitude excursion triggers RECOVER, a hard banked turn does not") {
  Driver d;
  d.enter_approach();
  d.frame(true, 9.0, tilted(70.0));
  CHECK(d.sm.state() == RaceState::approach);
  const StateStep s = d.frame(true, 9.0, tilted(100.0));
  CHECK(s.to == RaceState::recover);
  CHECK(s.recover_cause == RecoverCause::attitude);
}

TEST_CASE("low altitude triggers RECOVER only once the drone has been airborne") {
  Driver d;
  Telemetry on_ground;
  on_ground.altitude_m = 0.05;
  d.frame(true, 10.0, on_ground);  // take-off from the ground into APPROACH
  d.frame(true, 9.8, on_ground);
  CHECK(d.sm.state() == RaceState::approach);
  Telemetry flying;
  flying.altitude_m = 1.5;
  d.frame(true, 9.5, flying);
  Telemetry low;
  low.altitude_m = 0.1;
  const StateStep s = d.frame(true, 9.2, low);
  CHECK(s.to == RaceState::recover);
  CHECK(s.recover_cause == RecoverCause::altitude);
}

TEST_CASE("altitude above the ceiling triggers RECOVER") {
  Driver d;
  d.enter_approach();
  Telemetry high;
  high.altitude_m = 80.0;
  CHECK(d.frame(true, 9.0, high).recover_cause == RecoverCause::altitude);
}

TEST_CASE("RECOVER holds for its minimum time, then leaves for APPROACH when level with a gate") {
  RaceStateConfig c;
  c.recover_min_frames = 6;
  Driver d(c);
  d.enter_approach();
  Telemetry crash;
  crash.collision = true;
  d.frame(true, 8.0, crash);
  REQUIRE(d.sm.state() == RaceState::recover);
  for (int i = 0; i < 5; ++i) d.frame(true, 8.0);
  CHECK(d.sm.state() == RaceState::recover);
  d.frame(true, 8.0);
  CHECK(d.sm.state() == RaceState::approach);
}

TEST_CASE("RECOVER is not left while tilted or spinning, even with a gate in view") {
  Driver d;
  d.enter_approach();
  Telemetry crash;
  crash.collision = true;
  d.frame(true, 8.0, crash);
  for (int i = 0; i < 30; ++i) d.frame(true, 8.0, tilted(40.0));
  CHECK(d.sm.state() == RaceState::recover);
  Telemetry spinning;
  spinning.omega_frd_radps = {0.0, 0.0, 4.0};
  for (int i = 0; i < 30; ++i) d.frame(true, 8.0, spinning);
  CHECK(d.sm.state() == RaceState::recover);
  d.frame(true, 8.0);
  CHECK(d.sm.state() == RaceState::approach);
}

TEST_CASE(
    "a zero or non-finite quaternion is no attitude: RECOVER is not left on it; a scaled one is normalised") {
  // A zero quaternion rotated nothing (q * v = v for q = 0), so it read as exactly level and let
  // RECOVER end with no attitude known; one scaled by 1000 gave a tilt from the unnormalised formula.
  Driver d;
  d.enter_approach();
  Telemetry crash;
  crash.collision = true;
  d.frame(true, 8.0, crash);
  Telemetry zero;
  zero.q_wb = Eigen::Quaterniond(0.0, 0.0, 0.0, 0.0);
  Telemetry nan;
  nan.q_wb = Eigen::Quaterniond(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0, 0.0);
  for (int i = 0; i < 30; ++i) d.frame(true, 8.0, i % 2 == 0 ? zero : nan);
  CHECK(d.sm.state() == RaceState::recover);
  CHECK(std::isnan(racetick::tilt_rad(*zero.q_wb)));
  Telemetry scaled_tilt = tilted(40.0);
  scaled_tilt.q_wb->coeffs() *= 1000.0;
  CHECK(racetick::tilt_rad(*scaled_tilt.q_wb) == Approx(40.0 * std::numbers::pi / 180.0));
  for (int i = 0; i < 30; ++i) d.frame(true, 8.0, scaled_tilt);
  CHECK(d.sm.state() == RaceState::recover);
  Telemetry scaled_level;
  scaled_level.q_wb = Eigen::Quaterniond(1000.0, 0.0, 0.0, 0.0);
  d.frame(true, 8.0, scaled_level);
  CHECK(d.sm.state() == RaceState::approach);
}

TEST_CASE("RECOVER, level but with no gate for N frames, goes to SEEK") {
  RaceStateConfig c;
  c.seek_after_missed_frames = 10;
  Driver d(c);
  d.enter_approach();
  Telemetry crash;
  crash.collision = true;
  d.frame(false, std::nullopt, crash);
  for (int i = 0; i < 8; ++i) d.frame(false, std::nullopt);
  CHECK(d.sm.state() == RaceState::recover);
  for (int i = 0; i < 5; ++i) d.frame(false, std::nullopt);
  CHECK(d.sm.state() == RaceState::seek);
}

TEST_CASE("a new collision during RECOVER restarts the level-off") {
  RaceStateConfig c;
  c.recover_min_frames = 6;
  Driver d(c);
  d.enter_approach();
  Telemetry crash;
  crash.collision = true;
  d.frame(true, 8.0, crash);
  for (int i = 0; i < 4; ++i) d.frame(true, 8.0);
  d.frame(true, 8.0, crash);
  for (int i = 0; i < 5; ++i) d.frame(true, 8.0);
  CHECK(d.sm.state() == RaceState::recover);
  d.frame(true, 8.0);
  CHECK(d.sm.state() == RaceState::approach);
}

TEST_CASE("thresholds are configuration: five commit frames") {
  RaceStateConfig c;
  c.commit_frames = 5;
  Driver d(c);
  d.enter_approach();
  d.frame(true, 2.6);
  d.fly(2.4, 1.7, 0.2);  // 2.4 2.2 2.0 1.8: four closing frames
  CHECK(d.sm.state() == RaceState::approach);
  d.frame(true, 1.6);
  CHECK(d.sm.state() == RaceState::transit);
}

namespace {
// The transitions of the state table (plus the documented RECOVER -> SEEK and TRANSIT -> SEEK).
const std::set<std::pair<RaceState, RaceState>> allowed{
    {RaceState::idle, RaceState::approach},    {RaceState::seek, RaceState::approach},
    {RaceState::seek, RaceState::recover},     {RaceState::approach, RaceState::transit},
    {RaceState::approach, RaceState::seek},    {RaceState::approach, RaceState::recover},
    {RaceState::transit, RaceState::approach}, {RaceState::transit, RaceState::done},
    {RaceState::transit, RaceState::seek},     {RaceState::transit, RaceState::recover},
    {RaceState::recover, RaceState::approach}, {RaceState::recover, RaceState::seek},
    {RaceState::recover, RaceState::recover}};

std::vector<StateStep> random_run(unsigned seed) {
  RaceStateMachine sm(gates(4));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<StateStep> steps;
  double dist = 10.0;
  for (int i = 0; i < 3000; ++i) {
    Telemetry t = level_telemetry();
    t.collision = u(rng) < 0.01;
    if (u(rng) < 0.01) t.q_wb = tilted(95.0).q_wb;
    dist = std::clamp(dist + (u(rng) - 0.6), 0.2, 15.0);
    if (u(rng) < 0.02) dist = 12.0;
    const bool detected = u(rng) < 0.7;
    steps.push_back(sm.step(StateInput{detected, dist, &t}));
  }
  return steps;
}
}  // namespace

TEST_CASE("random inputs never produce a transition outside the table") {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    for (const StateStep& s : random_run(seed)) {
      if (s.changed() || s.recover_cause != RecoverCause::none) {
        INFO("from " << racetick::to_string(s.from) << " to " << racetick::to_string(s.to));
        REQUIRE(allowed.count({s.from, s.to}) == 1);
      }
    }
  }
}

TEST_CASE("the machine is deterministic: the same inputs give the same transitions") {
  const auto a = random_run(42);
  const auto b = random_run(42);
  REQUIRE(a.size() == b.size());
  int changes = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    REQUIRE(a[i].from == b[i].from);
    REQUIRE(a[i].to == b[i].to);
    REQUIRE(a[i].gates_passed == b[i].gates_passed);
    changes += a[i].changed() ? 1 : 0;
  }
  CHECK(changes > 10);  // the run exercised the machine
}

TEST_CASE("state names round-trip") {
  for (std::size_t i = 0; i < racetick::race_state_count; ++i) {
    const auto s = static_cast<RaceState>(i);
    CHECK(racetick::race_state_from_string(racetick::to_string(s)) == s);
  }
  CHECK_FALSE(racetick::race_state_from_string("HOVER").has_value());
}
