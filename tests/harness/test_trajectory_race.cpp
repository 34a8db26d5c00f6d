// The trajectory pilot in closed loop (truth-fed pipeline, no rendering, the shipped config): split_s
// seed 1 succeeds, and its lap time is held against the committed figure with a 10 % regression
// margin (a flight is deterministic per seed; a change that makes it slower by more fails here).
#include <string>

#include "harness/race_checks.hpp"
#include "racetick/control/trajectory_pilot.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

/// The lap time measured when the pilot's config was committed (docs/racing.md, "The trajectory
/// pilot"); race_sim --track split_s --pipeline truth --controller trajectory --seed 1.
constexpr double split_s_committed_lap_s = 10.46;

harness::RaceResult fly_trajectory_truth_race(const std::string& track, std::uint64_t seed) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render_frames = false;
  sim::Simulator simulator(sc, racetick::load_track_map(racetick::test::track_file(track)));
  harness::TruthSource truth{&simulator};
  const RaceTickConfig cfg = harness::race_tick_config_for(simulator);
  TrajectoryPilotConfig tc =
      TrajectoryPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/trajectory_pilot.json");
  tc.vehicle.thrust_accel_max_mps2 = sc.quad.max_thrust_n() / sc.quad.mass_kg;
  tc.vehicle.mass_kg = sc.quad.mass_kg;
  tc.vehicle.drag_linear = sc.quad.drag_linear;
  tc.vehicle.drag_cubic = sc.quad.drag_cubic;
  PidPilotConfig pc = PidPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json");
  pc.hover_throttle = simulator.hover_throttle();
  harness::TruthRaceTick<TrajectoryPilot, SquarePnpSolver> tick(
      cfg, harness::TruthDetector(&truth), harness::TruthKeypoints(&truth), SquarePnpSolver(),
      harness::TruthFuser(&truth), TrajectoryPilot(tc, cfg.track_map, cfg.limits, PidPilot(pc)));
  return harness::run_race(simulator, tick);
}

}  // namespace

TEST_CASE("trajectory race: split_s (truth-fed) succeeds within 10 % of the committed lap time") {
  const harness::RaceResult r = fly_trajectory_truth_race("split_s", 1);
  INFO(racetick::test::describe(r));
  CHECK(r.success);
  CHECK(r.collisions == 0);
  CHECK(r.guard_non_finite == 0);
  CHECK(r.lap_time_s <= 1.1 * split_s_committed_lap_s);
  // Faster than the PID pilot's 19.88 s by a margin no tuning accident explains away.
  CHECK(r.lap_time_s < 0.75 * 19.88);
}
