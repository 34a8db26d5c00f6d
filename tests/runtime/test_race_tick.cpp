#include <cmath>
#include <limits>
#include <vector>

#include "racetick/estimation/igpp.hpp"
#include "support/catch.hpp"
#include "support/fake_policies.hpp"

using namespace racetick;
using namespace racetick::test;

namespace {

using FakeTick = RaceTick<FakeDetector, FakeKeypoints, FakeSolver, FakeFuser, FakeController, FakeRefiner,
                          RecordingLogger>;

struct Rig {
  CallLog log;
  Script script;
  std::vector<TickRecord> records;
  std::vector<std::uint8_t> pixels = std::vector<std::uint8_t>(64 * 48 * 3, 0);
  FakeTick tick;
  double t = 0.0;
  std::int64_t frame = 0;

  explicit Rig(int gate_count = 2)
      : tick(config(gate_count), FakeDetector{&log, &script}, FakeKeypoints{&log}, FakeSolver{&log, &script},
             FakeFuser{&log}, FakeController{&log, &script}, FakeRefiner{&log},
             RecordingLogger{&log, &records}) {}

  static RaceTickConfig config(int gate_count) {
    RaceTickConfig c;
    c.state.gate_count = gate_count;
    c.limits.attitude_slew_per_s = 0.0;  // no slew: tests see the raw commands
    c.limits.throttle_slew_per_s = 0.0;
    return c;
  }

  TickRecord step(std::span<const ImuSample> imu = {}) {
    TickInput in;
    in.frame = ImageView{pixels.data(), 64, 48, 64 * 3, frame++, t};
    in.telemetry.t_s = t;
    in.imu_since_last_frame = imu;
    t += 1.0 / 30.0;
    return tick.tick(in);
  }
};

}  // namespace

TEST_CASE("a tick runs the seed's stages in order") {
  Rig rig;
  rig.script.gate_visible = true;
  rig.tick.depth_refiner().refined = Eigen::Vector3d(0.0, 0.0, 9.0);
  rig.step();
  const std::vector<std::string> expected{"detect",        "locate",  "solve", "observe",
                                          "vision_update", "compute", "submit"};
  CHECK(rig.log.calls == expected);
}

TEST_CASE("with no detection, corners, PnP and SAMD do not run and their times are absent") {
  Rig rig;
  const TickRecord r = rig.step();
  CHECK(rig.log.calls == std::vector<std::string>{"detect", "submit"});
  CHECK_FALSE(r.times.ran[static_cast<std::size_t>(Stage::keypoints)]);
  CHECK_FALSE(r.times.ran[static_cast<std::size_t>(Stage::pnp)]);
  CHECK(r.times.ran[static_cast<std::size_t>(Stage::detector)]);
  CHECK(r.times.ran[static_cast<std::size_t>(Stage::state)]);
  CHECK(r.state == RaceState::idle);
  CHECK(r.command.throttle == 0.0);  // IDLE: zero throttle
}

TEST_CASE("every stage that ran is timed, and the total covers them") {
  Rig rig;
  rig.script.gate_visible = true;
  const TickRecord r = rig.step();
  double sum = 0.0;
  for (std::size_t i = 0; i + 1 < stage_count; ++i) {
    CHECK(r.times.seconds[i] >= 0.0);
    sum += r.times.seconds[i];
  }
  CHECK(r.times[Stage::total] >= sum * 0.999);
  CHECK(r.times[Stage::total] < 1.0);
}

TEST_CASE("SAMD's estimate replaces the PnP position in gate_cam_m and the fuser") {
  Rig rig;
  rig.script.gate_visible = true;
  rig.script.p_cam_gate_m = {0.0, 0.0, 20.0};
  rig.tick.depth_refiner().refined = Eigen::Vector3d(0.0, 0.0, 18.0);
  const TickRecord r = rig.step();
  REQUIRE(r.gate_cam_m);
  CHECK(r.gate_cam_m->z() == Approx(18.0));
  CHECK(r.pnp_pose->p_cam_gate_m.z() == Approx(20.0));
  CHECK(r.depth_refined);
  CHECK(r.fused.range_m() == Approx(18.0));
}

TEST_CASE("IMU samples between frames all reach the fuser, then without them the telemetry does") {
  Rig rig;
  std::vector<ImuSample> imu(4);
  rig.step(imu);
  CHECK(rig.tick.fuser().imu_samples == 4);
  rig.step();
  CHECK(rig.tick.fuser().imu_samples == 5);
}

TEST_CASE("the controller flies APPROACH, then a NaN from it leaves as the safe command") {
  Rig rig;
  rig.script.gate_visible = true;
  TickRecord r = rig.step();
  REQUIRE(r.state == RaceState::approach);
  CHECK(r.command.roll == Approx(0.1));
  CHECK(r.command.pitch == Approx(-0.2));
  rig.script.controller_command.roll = std::numeric_limits<double>::quiet_NaN();
  r = rig.step();
  CHECK(r.command.roll == 0.0);
  CHECK(r.command.throttle == Approx(rig.tick.config().behaviours.hover_throttle));
  CHECK(std::isnan(r.command_raw.roll));
  CHECK(rig.tick.guard().stats().non_finite == 1);
}

TEST_CASE("a gate pass resets the fuser and is logged with the new count") {
  Rig rig(3);
  rig.script.gate_visible = true;
  for (double z = 8.0; z > 1.0; z -= 0.3) {
    rig.script.p_cam_gate_m = {0.0, 0.0, z};
    rig.step();
  }
  REQUIRE(rig.tick.state() == RaceState::transit);
  // The gate recedes (seen through vision by the pass-through fake fuser).
  int passes = 0;
  for (double z = 1.0; z < 3.0; z += 0.3) {
    rig.script.p_cam_gate_m = {0.0, 0.0, z};
    if (rig.step().transition.gate_passed) ++passes;
  }
  CHECK(passes == 1);
  CHECK(rig.tick.gates_passed() == 1);
  CHECK(rig.tick.fuser().resets == 1);
  CHECK(rig.records.back().transition.gates_passed == 1);
}

TEST_CASE("the logger receives every tick's record with its sequence and frame id") {
  Rig rig;
  for (int i = 0; i < 5; ++i) rig.step();
  REQUIRE(rig.records.size() == 5);
  for (std::size_t i = 0; i < 5; ++i) {
    CHECK(rig.records[i].sequence == i);
    CHECK(rig.records[i].frame_id == static_cast<std::int64_t>(i));
  }
}

TEST_CASE("an empty frame degrades to no detection, not a crash") {
  Rig rig;
  rig.script.gate_visible = true;
  TickInput in;
  in.telemetry.t_s = 0.0;
  const TickRecord r = rig.tick.tick(in);
  CHECK(r.detections.empty());
  CHECK(r.state == RaceState::idle);
}

TEST_CASE("the controller is reset on every state change") {
  Rig rig;
  rig.script.gate_visible = true;
  rig.step();  // IDLE -> APPROACH
  CHECK(rig.tick.controller().resets == 1);
  rig.script.gate_visible = false;
  for (int i = 0; i < 30; ++i) rig.step();  // -> SEEK
  CHECK(rig.tick.state() == RaceState::seek);
  CHECK(rig.tick.controller().resets == 2);
}

TEST_CASE("the budget monitor records every stage that ran in each tick, and only those") {
  Rig rig;
  for (int i = 0; i < 3; ++i) rig.step();  // no gate: no keypoints, no PnP
  rig.script.gate_visible = true;
  TickRecord last;
  for (int i = 0; i < 2; ++i) last = rig.step();
  const BudgetMonitor& m = rig.tick.budget_monitor();
  CHECK(m.ticks() == 5);
  CHECK(m.histogram(Stage::detector).count() == 5);
  CHECK(m.histogram(Stage::total).count() == 5);
  CHECK(m.histogram(Stage::keypoints).count() == 2);
  CHECK(m.histogram(Stage::pnp).count() == 2);
  CHECK(m.histogram(Stage::total).max() >= last.times[Stage::total]);
  // With a 0-second-ish budget every total overruns; the host can set budgets.
  rig.tick.budget_monitor().set_budget(Stage::total, 1e-12);
  rig.step();
  CHECK(m.overruns(Stage::total) >= 1);
}

namespace {

// A drone flying north at 5 m/s through gate 0 (10 m north) towards gate 1 (20 m north, 6 m east),
// with a camera that never sees anything: only the track map says where the gates are.
using MapTick = RaceTick<FakeDetector, FakeKeypoints, FakeSolver, IgppFuser, FakeController>;

struct MapRig {
  CallLog log;
  Script script;  // gate_visible stays false
  std::vector<std::uint8_t> pixels = std::vector<std::uint8_t>(64 * 48 * 3, 0);
  MapTick tick;
  double t = 0.0;
  std::int64_t frame = 0;
  Eigen::Vector3d p_ned{0.0, 0.0, -2.0};
  Eigen::Vector3d v_ned{0.0, 0.0, 0.0};
  bool with_position = true;
  std::optional<Eigen::Quaterniond> q_wb;  ///< the telemetry's attitude (none: the drone state has none)

  explicit MapRig(bool with_map, double vision_gate_sigmas = MapPriorConfig{}.vision_gate_sigmas)
      : tick(config(with_map, vision_gate_sigmas), FakeDetector{&log, &script}, FakeKeypoints{&log},
             FakeSolver{&log, &script}, IgppFuser(), FakeController{&log, &script}) {}

  static RaceTickConfig config(bool with_map, double vision_gate_sigmas) {
    RaceTickConfig c;
    c.state.gate_count = 2;
    c.map_prior.vision_gate_sigmas = vision_gate_sigmas;
    if (with_map) {
      TrackMap map;
      map.start_p_world_ned_m = Eigen::Vector3d(0.0, 0.0, -2.0);
      map.gates.push_back(TrackGate{0, Eigen::Vector3d(10.0, 0.0, -2.0), 0.0, 0.0, 0.0});
      map.gates.push_back(TrackGate{1, Eigen::Vector3d(20.0, 6.0, -2.0), 0.5, 0.0, 0.0});
      c.track_map = map;
    }
    return c;
  }

  TickRecord step() {
    TickInput in;
    in.frame = ImageView{pixels.data(), 64, 48, 64 * 3, frame++, t};
    in.telemetry.t_s = t;
    if (with_position) in.telemetry.p_world_ned_m = p_ned;
    in.telemetry.q_wb = q_wb;
    in.telemetry.v_world_ned_mps = v_ned;
    const TickRecord r = tick.tick(in);
    t += 1.0 / 30.0;
    p_ned += v_ned / 30.0;
    return r;
  }
};

}  // namespace

TEST_CASE("with a track map, gate 0 is known from the start pose before any detection") {
  MapRig rig(true);
  const TickRecord r = rig.step();
  REQUIRE(r.fused.valid);
  CHECK(r.map_prior);
  CHECK_FALSE(r.target_index.has_value());
  CHECK((r.fused.p_body_gate_m - Eigen::Vector3d(10.0, 0.0, 0.0)).norm() < 1e-6);
  CHECK(r.state == RaceState::approach);  // the map's gate counts as tracked: no waiting in IDLE

  MapRig vision_only(false);
  const TickRecord v = vision_only.step();
  CHECK_FALSE(v.fused.valid);
  CHECK_FALSE(v.map_prior);
  CHECK(v.state == RaceState::idle);
}

TEST_CASE("with a track map, after a pass the next gate is seeded where the map puts it") {
  for (const bool with_position : {true, false}) {
    INFO((with_position ? "telemetry with position" : "telemetry without position: from the passed gate"));
    MapRig rig(true);
    rig.with_position = with_position;
    rig.v_ned = Eigen::Vector3d(5.0, 0.0, 0.0);
    std::optional<TickRecord> after_pass;
    bool seeked = false;
    for (int i = 0; i < 150 && !after_pass; ++i) {
      const TickRecord r = rig.step();
      seeked = seeked || r.state == RaceState::seek;
      if (r.transition.gate_passed) after_pass = rig.step();
    }
    REQUIRE(after_pass.has_value());
    CHECK_FALSE(seeked);
    CHECK(rig.tick.gates_passed() == 1);
    CHECK(after_pass->state == RaceState::approach);
    CHECK(after_pass->map_prior);
    // Truth: gate 1 minus the drone, body axes = world axes (level, heading north).
    const Eigen::Vector3d truth = Eigen::Vector3d(20.0, 6.0, -2.0) - (rig.p_ned - rig.v_ned / 30.0);
    INFO("fused " << after_pass->fused.p_body_gate_m.transpose() << ", truth " << truth.transpose());
    CHECK((after_pass->fused.p_body_gate_m - truth).norm() < (with_position ? 0.05 : 0.6));
    // The through-axis comes from the map's yaw (0.5 rad).
    CHECK(after_pass->fused.n_body_gate.y() == Approx(std::sin(0.5)).margin(1e-6));
  }
}

TEST_CASE(
    "with a track map, a gate vision puts far from the map's gate to fly does not move the fused track") {
  // The drone hovers 10 m before gate 0 (level, heading north); vision reports a gate 2 m below the
  // map's gate 0 (a distractor, or a wrong box of the learned detector). With the check at 2 sigma
  // (1.41 m at 10 m: sigma^2 = 0.5^2 + (0.05 * 10)^2) the fused track stays on the map's gate;
  // with it off (0) the same fix is taken and pulls the track down.
  const Camera cam = Camera::ai_grand_prix();
  auto fused_after = [&](double sigmas, const Eigen::Vector3d& seen_body) {
    MapRig rig(true, sigmas);
    rig.q_wb = Eigen::Quaterniond::Identity();  // VQ1 telemetry: the check needs the drone's pose
    rig.script.gate_visible = true;
    rig.script.p_cam_gate_m = cam.T_body_cam.inverse() * seen_body;
    TickRecord r;
    for (int i = 0; i < 5; ++i) r = rig.step();
    return r;
  };
  const Eigen::Vector3d map_gate_body(10.0, 0.0, 0.0);
  const Eigen::Vector3d low(10.0, 0.0, 2.0);
  const TickRecord kept = fused_after(2.0, low);
  REQUIRE(kept.fused.valid);
  REQUIRE(kept.target_index.has_value());  // seen and selected, but not fused
  CHECK(kept.map_prior);
  CHECK((kept.fused.p_body_gate_m - map_gate_body).norm() < 0.05);
  const TickRecord taken = fused_after(0.0, low);
  REQUIRE(taken.fused.valid);
  CHECK_FALSE(taken.map_prior);
  CHECK(taken.fused.p_body_gate_m.z() > 1.0);
  // A fix where the map puts the gate is fused with the check on.
  const TickRecord on_map = fused_after(2.0, Eigen::Vector3d(10.0, 0.0, 0.3));
  CHECK_FALSE(on_map.map_prior);
  CHECK(on_map.fused.p_body_gate_m.z() > 0.1);
}
