// The state machine's map-confirmed pass (StateInput::p_gate_target_m): a crossing of the target
// gate's plane inside its opening counts when the seed rule has not counted it within the grace
// frames, or before a crash trigger, also on a SEEK frame; never twice, never outside the opening,
// never without the input.
#include <optional>

#include "racetick/state/race_state_machine.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

Telemetry map_pass_level() {
  Telemetry t;
  t.q_wb = Eigen::Quaterniond::Identity();
  return t;
}

// One frame: the fused range (optional), the drone's position in the target gate's frame.
struct MapPassRig {
  explicit MapPassRig(RaceStateConfig c = {}) : sm(c) {}
  RaceStateMachine sm;
  int passes = 0;
  int pass_frame = -1;
  int frame_no = 0;

  StateStep frame(bool detected, std::optional<double> dist, std::optional<Eigen::Vector3d> p,
                  Telemetry tel = map_pass_level()) {
    const StateStep s = sm.step(StateInput{detected, dist, &tel, nullptr, p});
    if (s.gate_passed) {
      ++passes;
      pass_frame = frame_no;
    }
    ++frame_no;
    return s;
  }
};

}  // namespace

TEST_CASE("map pass: a crossing the seed rule misses counts after the grace frames") {
  // 0.5 m per frame along the axis, 0.3 m right of the centre; the fused range stays stuck at 4 m
  // (a lagging estimate), so the seed rule never commits.
  MapPassRig rig;
  rig.frame(true, 10.0, Eigen::Vector3d(0.3, 0.0, -10.0));
  REQUIRE(rig.sm.state() == RaceState::approach);
  int crossing_frame = -1;
  for (double z = -4.0; z < 3.0; z += 0.5) {
    if (crossing_frame < 0 && z >= 0.0) crossing_frame = rig.frame_no;
    rig.frame(true, 4.0, Eigen::Vector3d(0.3, 0.0, z));
  }
  CHECK(rig.passes == 1);
  CHECK(rig.pass_frame == crossing_frame + 3);  // map_pass_grace_frames
  CHECK(rig.sm.gates_passed() == 1);
  CHECK(rig.sm.state() == RaceState::approach);
}

TEST_CASE("map pass: the seed rule counts first in slow flight, and the pass is not counted twice") {
  MapPassRig rig;
  rig.frame(true, 10.0, Eigen::Vector3d(0.0, 0.0, -10.0));
  // 0.3 m per frame: range = |z| (on the axis), the seed rule commits inside 2.5 m and counts once
  // the range has risen 0.15 m above its minimum, one frame after the plane.
  int crossing_frame = -1;
  for (double z = -6.0; z < 4.0; z += 0.3) {
    if (crossing_frame < 0 && z >= 0.0) crossing_frame = rig.frame_no;
    rig.frame(z < -0.5, std::abs(z), Eigen::Vector3d(0.0, 0.0, z));
  }
  CHECK(rig.passes == 1);
  CHECK(rig.pass_frame < crossing_frame + 3);
}

TEST_CASE("map pass: outside the opening, backwards, or without the input nothing is counted") {
  RaceStateConfig c;
  SECTION("outside the opening") {
    MapPassRig rig(c);
    rig.frame(true, 10.0, Eigen::Vector3d(1.5, 0.0, -10.0));
    for (double z = -4.0; z < 3.0; z += 0.5) rig.frame(true, 4.0, Eigen::Vector3d(1.5, 0.0, z));
    CHECK(rig.passes == 0);
  }
  SECTION("backwards") {
    MapPassRig rig(c);
    rig.frame(true, 10.0, Eigen::Vector3d(0.0, 0.0, 10.0));
    for (double z = 4.0; z > -3.0; z -= 0.5) rig.frame(true, 4.0, Eigen::Vector3d(0.0, 0.0, z));
    CHECK(rig.passes == 0);
  }
  SECTION("no position") {
    MapPassRig rig(c);
    rig.frame(true, 10.0, std::nullopt);
    for (int i = 0; i < 20; ++i) rig.frame(true, 4.0, std::nullopt);
    CHECK(rig.passes == 0);
  }
  SECTION("switched off") {
    c.map_pass_grace_frames = -1;
    MapPassRig rig(c);
    rig.frame(true, 10.0, Eigen::Vector3d(0.0, 0.0, -10.0));
    for (double z = -4.0; z < 3.0; z += 0.5) rig.frame(true, 4.0, Eigen::Vector3d(0.0, 0.0, z));
    CHECK(rig.passes == 0);
  }
}

TEST_CASE("map pass: a crash trigger right after the plane keeps the pass, then RECOVER") {
  MapPassRig rig;
  rig.frame(true, 10.0, Eigen::Vector3d(0.0, 0.0, -10.0));
  for (double z = -2.0; z < 0.6; z += 0.5) rig.frame(true, 2.0, Eigen::Vector3d(0.0, 0.0, z));
  REQUIRE(rig.passes == 0);  // crossed one frame ago, inside the grace
  Telemetry flipped = map_pass_level();
  flipped.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(1.5, Eigen::Vector3d::UnitY()));  // 86 deg
  const StateStep s = rig.frame(false, 2.0, Eigen::Vector3d(0.0, 0.0, 1.0), flipped);
  CHECK(s.gate_passed);
  CHECK(s.to == RaceState::recover);
  CHECK(rig.sm.gates_passed() == 1);
}

TEST_CASE("map pass: the last gate's crossing ends the race in DONE") {
  RaceStateConfig c;
  c.gate_count = 1;
  MapPassRig rig(c);
  rig.frame(true, 10.0, Eigen::Vector3d(0.0, 0.0, -10.0));
  for (double z = -4.0; z < 3.0; z += 0.5) rig.frame(true, 4.0, Eigen::Vector3d(0.0, 0.0, z));
  CHECK(rig.passes == 1);
  CHECK(rig.sm.state() == RaceState::done);
}

TEST_CASE("map pass: a crossing on a SEEK frame counts (the drone flies on through it)") {
  // The target lost for two frames right before the plane: SEEK on the frame before the crossing,
  // reacquired after it. At speed the drone is through the gate either way; the count must follow.
  RaceStateConfig c;
  c.seek_after_missed_frames = 2;
  MapPassRig rig(c);
  rig.frame(true, 10.0, Eigen::Vector3d(0.2, 0.0, -10.0));
  CHECK_FALSE(rig.sm.seeks_on_next_miss());
  rig.frame(false, 4.0, Eigen::Vector3d(0.2, 0.0, -1.0));
  CHECK(rig.sm.seeks_on_next_miss());  // what RaceTick reseeds on instead
  rig.frame(false, 4.0, Eigen::Vector3d(0.2, 0.0, -0.5));
  REQUIRE(rig.sm.state() == RaceState::seek);
  rig.frame(false, 4.0, Eigen::Vector3d(0.2, 0.0, 0.2));  // the crossing, in SEEK
  for (double z = 0.7; z < 3.0; z += 0.5) rig.frame(true, 4.0, Eigen::Vector3d(0.2, 0.0, z));
  CHECK(rig.passes == 1);
  CHECK(rig.sm.gates_passed() == 1);
}
