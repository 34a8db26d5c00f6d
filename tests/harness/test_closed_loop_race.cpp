// Closed-loop races in the simulator: every shipped track flown by the PID pilot over 10 seeds,
// the state sequence of a clean race, and SEEK / RECOVER only when provoked (hidden gate, forced
// crash). Frames are not written (truth-fed pipeline, no rendering).
#include <algorithm>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "harness/race_checks.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/policy/policy_controller.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/sim/point_mass_bound.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::describe;
using racetick::test::is_clean_sequence;
using racetick::test::track_file;

namespace {

/// One race with the truth-fed pipeline (no rendering) and the shipped pilot config.
harness::RaceResult fly_truth_race(const std::string& track, std::uint64_t seed,
                                   const harness::RaceRunOptions& opt = {}, bool with_map = true) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render_frames = false;
  sim::Simulator simulator(sc, racetick::load_track_map(track_file(track)));
  harness::TruthSource truth{&simulator};
  harness::TruthRaceTick<PidPilot, SquarePnpSolver> tick(
      harness::race_tick_config_for(simulator, with_map), harness::TruthDetector(&truth),
      harness::TruthKeypoints(&truth), SquarePnpSolver(), harness::TruthFuser(&truth),
      PidPilot(test::shipped_pid_config(simulator)));
  return harness::run_race(simulator, tick, opt);
}

void check_truth_track(const std::string& track) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const harness::RaceResult r = fly_truth_race(track, seed);
    INFO(track << " seed " << seed << ": " << describe(r));
    CHECK(r.finished);
    CHECK(r.gates_passed == r.gates_total);
    CHECK(r.state_machine_passes == r.gates_total);
    CHECK(r.collisions == 0);
    CHECK(r.guard_non_finite == 0);
    CHECK(r.success);
  }
}

}  // namespace

TEST_CASE("closed_loop: PID pilot flies circuit, every gate in order, no collision, 10 seeds") {
  check_truth_track("circuit");
}
TEST_CASE("closed_loop: PID pilot flies height_turns, every gate in order, no collision, 10 seeds") {
  check_truth_track("height_turns");
}
TEST_CASE("closed_loop: PID pilot flies split_s, every gate in order, no collision, 10 seeds") {
  check_truth_track("split_s");
}

TEST_CASE("closed_loop: a clean race is IDLE, (APPROACH TRANSIT) per gate, DONE") {
  const harness::RaceResult r = fly_truth_race("circuit", 3);
  INFO(describe(r));
  REQUIRE(r.success);
  CHECK(is_clean_sequence(r.state_sequence, r.gates_total));
  CHECK(r.count(RaceState::seek) == 0);
  CHECK(r.count(RaceState::recover) == 0);
  // The point-mass bound is a lower bound, and not a trivial one (circuit: 211.5 m over 2 laps).
  const sim::PointMassBound b =
      sim::point_mass_bound(racetick::load_track_map(track_file("circuit")), sim::QuadConfig{});
  CHECK(b.path_length_m == Approx(211.5).margin(0.1));
  CHECK(b.v_max_mps == Approx(27.18).margin(0.05));
  CHECK(b.t_min_s > 5.0);
  CHECK(r.race_time_s > b.t_min_s);
}

TEST_CASE(
    "closed_loop: a gate hidden from view gives SEEK without a map, then reacquisition, and the race goes "
    "on") {
  // Blind the camera for 1 s, starting 0.5 s after the first gate is passed.
  harness::RaceRunOptions opt;
  test::blind_after_first_pass(opt, 0.5, 1.5);
  const harness::RaceResult r = fly_truth_race("circuit", 4, opt, /*with_map=*/false);
  INFO(describe(r));
  test::check_seek_then_approach(r);
  CHECK(r.finished);
  CHECK(r.state_machine_passes == r.gates_total);
  CHECK(r.count(RaceState::recover) == 0);
}

TEST_CASE("closed_loop: with the map and a position, the hidden gate is seeded from the map: no SEEK") {
  // The same blinding: the frame that would enter SEEK seeds the gate to fly from the map instead
  // (MapPriorConfig::reseed_on_seek), APPROACH goes on towards it, and every gate is flown in order.
  harness::RaceRunOptions opt;
  test::blind_after_first_pass(opt, 0.5, 1.5);
  const harness::RaceResult r = fly_truth_race("circuit", 4, opt);
  INFO(describe(r));
  CHECK(r.count(RaceState::seek) == 0);
  CHECK(r.finished);
  CHECK(r.gates_passed == r.gates_total);
  CHECK(r.state_machine_passes == r.gates_total);
  CHECK(r.collisions == 0);
  CHECK(r.count(RaceState::recover) == 0);
}

TEST_CASE("closed_loop: a forced crash gives RECOVER and the race continues to the finish") {
  bool pushed = false;
  harness::RaceRunOptions opt;
  test::crash_after_second_gate(opt, pushed);
  const harness::RaceResult r = fly_truth_race("circuit", 5, opt);
  test::check_recovered_to_finish(r, pushed);
}

TEST_CASE("closed_loop: every shipped policy weights file says how it was made and flies circuit") {
  // Truth-fed pipeline, map prior. A fused-gate policy (the distilled one) with VQ2 telemetry (no
  // position, no velocity): what it was evaluated under when it was made (its
  // meta.evaluation_truth_pipeline). A map-gate policy needs a position estimate: VQ1 telemetry
  // (tests/harness/test_policy_race.cpp flies it with the vision pipeline and the ESKF).
  std::set<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(std::string(RACETICK_DATA_DIR) + "/weights"))
    if (e.path().extension() == ".json") files.insert(e.path().string());
  REQUIRE(!files.empty());
  for (const std::string& file : files) {
    const MlpPolicy policy = MlpPolicy::from_json(file);
    INFO(file << " (training: " << policy.weights().training() << ")");
    CHECK((policy.weights().training() == "distilled" || policy.weights().training() == "ppo"));
    sim::SimConfig sc;
    sc.seed = 1;
    sc.render_frames = false;
    sim::Simulator simulator(sc, racetick::load_track_map(track_file("circuit")));
    harness::TruthSource truth{&simulator};
    PolicyControllerConfig pc;
    pc.hover_throttle = simulator.hover_throttle();
    const RaceTickConfig cfg = harness::race_tick_config_for(simulator);
    harness::TruthRaceTick<PolicyController, SquarePnpSolver> tick(
        cfg, harness::TruthDetector(&truth), harness::TruthKeypoints(&truth), SquarePnpSolver(),
        harness::TruthFuser(&truth), PolicyController(policy, pc, cfg.track_map));
    harness::RaceRunOptions opt;
    opt.vq1_telemetry = policy.weights().observation_gate_source == "map";
    const harness::RaceResult r = harness::run_race(simulator, tick, opt);
    INFO(describe(r));
    CHECK(r.gates_passed == r.gates_total);
    CHECK(r.collisions == 0);
    CHECK(r.success);
  }
}
