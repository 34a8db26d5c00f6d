// The trajectory pilot in closed loop with the shipped config: truth-fed (no rendering) on every shipped
// track with both vehicle presets (racer_5inch, racer_5inch_twr8) and on held-out heldout_2, and the whole
// vision pipeline (rendered vq1 frames, VQ1 telemetry, map prior) on split_s seeds 1-2, circuit and
// height_turns seed 1: each succeeds, and its lap time is held against the committed figure with a 10 %
// regression margin (a flight is deterministic per seed; a change that makes it slower by more fails here).
// Cheap: ~0.2 s per truth-fed race, ~2 s per split_s vision race, ~4 s for circuit in the default build.
#include <optional>
#include <string>

#include "harness/learned_rig.hpp"
#include "harness/race_checks.hpp"
#include "racetick/control/trajectory_pilot.hpp"
#include "racetick/estimation/eskf_estimator.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/perception/color_gate_detector.hpp"
#include "racetick/sim/vehicle_preset.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

/// The lap times measured when the pilot's config was committed (docs/racing.md, "The trajectory
/// pilot"): race_sim --track T --pipeline truth --controller trajectory --seed 1 [--vehicle
/// racer_5inch_twr8], and the same without --pipeline truth (the vision pipeline, racer_5inch).
struct CommittedLap {
  const char* track;
  const char* vehicle;  ///< data/quad/<vehicle>.json
  double truth_lap_s;
};
constexpr CommittedLap truth_committed[] = {
    {"circuit", "racer_5inch", 8.97},
    {"height_turns", "racer_5inch", 9.50},
    {"split_s", "racer_5inch", 7.49},
    {"circuit", "racer_5inch_twr8", 8.99},
    {"height_turns", "racer_5inch_twr8", 9.70},
    {"split_s", "racer_5inch_twr8", 7.37},
    // A held-out track (data/tracks_heldout/): an 84 deg turn within 4.3 m after gate 1, which no
    // pilot or policy flew before the 2026-12-24 config. The held-out tracks were part of the sweeps
    // that chose plan.gate_margin_m, attitude.yaw_weight and the tracking gains, so for this pilot they are a
    // regression guard, not a test of tracks it never saw (docs/racing.md).
    {"heldout_2", "racer_5inch", 8.91},
};
constexpr double split_s_vision_committed_lap_s = 7.49;
constexpr double circuit_vision_committed_lap_s = 8.97;
constexpr double height_turns_vision_committed_lap_s = 9.50;

TrajectoryPilotConfig shipped_trajectory_config(const sim::SimConfig& sc) {
  TrajectoryPilotConfig tc =
      TrajectoryPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/trajectory_pilot.json");
  tc.vehicle.thrust_accel_max_mps2 = sc.quad.max_thrust_n() / sc.quad.mass_kg;
  tc.vehicle.mass_kg = sc.quad.mass_kg;
  tc.vehicle.drag_linear = sc.quad.drag_linear;
  tc.vehicle.drag_cubic = sc.quad.drag_cubic;
  return tc;
}

harness::RaceResult fly_trajectory_vision_race(const std::string& track, std::uint64_t seed) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render_frames = true;
  sc.render.look = sim::Look::vq1;
  sim::Simulator simulator(sc, racetick::load_track_map(racetick::test::track_file(track)));
  const TrajectoryPilotConfig tc = shipped_trajectory_config(sc);
  RaceTickConfig cfg = harness::race_tick_config_for(simulator, true);
  harness::fit_to_trajectory_pilot(cfg, tc);
  harness::VisionRaceTick<TrajectoryPilot> tick(
      cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(), IgppFuser(),
      TrajectoryPilot(tc, cfg.track_map, cfg.limits, PidPilot(racetick::test::shipped_pid_config(simulator))),
      SamdDepthRefiner());
  harness::RaceRunOptions opt;
  opt.vq1_telemetry = true;
  return harness::run_race(simulator, tick, opt);
}

harness::RaceResult fly_trajectory_truth_race(const std::string& track, std::uint64_t seed,
                                              const std::string& vehicle) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render_frames = false;
  const sim::VehiclePreset preset =
      sim::VehiclePreset::from_json(std::string(RACETICK_DATA_DIR) + "/quad/" + vehicle + ".json");
  sc.quad = preset.quad;
  sc.limits = preset.limits;
  const std::string file = track.rfind("heldout_", 0) == 0
                               ? std::string(RACETICK_DATA_DIR) + "/tracks_heldout/" + track + ".json"
                               : racetick::test::track_file(track);
  sim::Simulator simulator(sc, racetick::load_track_map(file));
  harness::TruthSource truth{&simulator};
  const TrajectoryPilotConfig tc = shipped_trajectory_config(sc);
  RaceTickConfig cfg = harness::race_tick_config_for(simulator);
  harness::fit_to_trajectory_pilot(cfg, tc);
  harness::TruthRaceTick<TrajectoryPilot, SquarePnpSolver> tick(
      cfg, harness::TruthDetector(&truth), harness::TruthKeypoints(&truth), SquarePnpSolver(),
      harness::TruthFuser(&truth),
      TrajectoryPilot(tc, cfg.track_map, cfg.limits,
                      PidPilot(racetick::test::shipped_pid_config(simulator))));
  return harness::run_race(simulator, tick);
}

/// The VQ2 host (IMU only at 55 Hz, repeated frames; test::vq2_host_config) on the vision pipeline with
/// the ESKF: the real VQ2 conditions but the vq1 look. crash_tilt_rad: the state machine's attitude-
/// excursion limit; none: the pilot's own (harness::fit_to_trajectory_pilot).
harness::RaceResult fly_trajectory_vq2_race(const std::string& track, std::uint64_t seed,
                                            std::optional<double> crash_tilt_rad = std::nullopt) {
  const sim::SimConfig sc = racetick::test::vq2_host_config(seed);
  sim::Simulator simulator(sc, racetick::load_track_map(racetick::test::track_file(track)));
  const TrajectoryPilotConfig tc = shipped_trajectory_config(sc);
  RaceTickConfig cfg = harness::race_tick_config_for(simulator, true);
  harness::fit_to_trajectory_pilot(cfg, tc);
  if (crash_tilt_rad) cfg.state.crash_tilt_rad = *crash_tilt_rad;
  harness::VisionRaceTick<TrajectoryPilot, NullLogger, EskfEstimator> tick(
      cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(), IgppFuser(),
      TrajectoryPilot(tc, cfg.track_map, cfg.limits, PidPilot(racetick::test::shipped_pid_config(simulator))),
      SamdDepthRefiner(), NullLogger(), ContinuitySelector(),
      EskfEstimator(harness::eskf_config_for(simulator), cfg.track_map));
  harness::RaceRunOptions opt;
  opt.vq1_telemetry = false;
  return harness::run_race(simulator, tick, opt);
}

/// The real VQ2 host's conditions: the vq2 look, the learned gate network and its estimator noise
/// (data/models/gate_net.eskf.json), IMU only; `selector` configures the target selector. As
/// `race_sim --track FILE --look vq2 --controller trajectory --seed N`.
harness::RaceResult fly_trajectory_learned_vq2_race(const std::string& track_path, std::uint64_t seed,
                                                    ContinuitySelectorConfig selector) {
  sim::SimConfig sc = racetick::test::vq2_host_config(seed);
  sc.render.look = sim::Look::vq2;
  sim::Simulator simulator(sc, racetick::load_track_map(track_path));
  const TrajectoryPilotConfig tc = shipped_trajectory_config(sc);
  RaceTickConfig cfg = harness::race_tick_config_for(simulator, true);
  harness::fit_to_trajectory_pilot(cfg, tc);
  const EskfConfig eskf = racetick::test::learned_eskf_config_for(simulator);
  auto [detector, keypoints] = racetick::test::shipped_gate_net(cfg);
  harness::LearnedRaceTick<TrajectoryPilot, NullLogger, EskfEstimator> tick(
      cfg, std::move(detector), std::move(keypoints), SquarePnpSolver(), IgppFuser(),
      TrajectoryPilot(tc, cfg.track_map, cfg.limits, PidPilot(racetick::test::shipped_pid_config(simulator))),
      SamdDepthRefiner(), NullLogger(), ContinuitySelector(selector), EskfEstimator(eskf, cfg.track_map));
  harness::RaceRunOptions opt;
  opt.vq1_telemetry = false;
  return harness::run_race(simulator, tick, opt);
}

}  // namespace

TEST_CASE(
    "trajectory race: vq2 look, learned perception, VQ2 telemetry, heldout_1 seed 1 - the next gate, 3.3 m "
    "on, "
    "is the target right after the pass") {
  // Gate 1 stands 3.3 m past gate 0: from the pass on it is large or cut by the image border. The
  // seed's selector rule refuses such boxes for 8 frames, the drone crosses gate 1 without a fix and
  // the estimate, 0.46 m off, hits gate 2's frame; the track's exception (ContinuitySelectorConfig::
  // track_vouches_after_pass) takes gate 1 where the fused track expects it (docs/estimation.md,
  // "Target selection").
  const std::string heldout_1 = std::string(RACETICK_DATA_DIR) + "/tracks_heldout/heldout_1.json";
  const harness::RaceResult with_track = fly_trajectory_learned_vq2_race(heldout_1, 1, {});
  INFO("track's exception: " << racetick::test::describe(with_track));
  CHECK(with_track.success);
  CHECK(with_track.collisions == 0);
  const harness::RaceResult seed_rule =
      fly_trajectory_learned_vq2_race(heldout_1, 1, {.track_vouches_after_pass = false});
  INFO("seed's rule: " << racetick::test::describe(seed_rule));
  CHECK_FALSE(seed_rule.success);
}

TEST_CASE(
    "trajectory race: VQ2 telemetry, split_s seed 4 - the flips need the pilot's 110 deg excursion limit, "
    "not angle mode's 80") {
  // On the ESKF's estimate the tilt through split_s' flips overshoots the 69 deg command cap to ~90 deg;
  // at the state machine's 80 deg default that is a RECOVER mid-flip and a level-off at speed (here
  // twice, 0.44 s lost; with the session-16 tracking gains it ended in the frame: 2 of 6 gates).
  const harness::RaceResult pilot_limit = fly_trajectory_vq2_race("split_s", 4);
  INFO("pilot's limit: " << racetick::test::describe(pilot_limit));
  CHECK(pilot_limit.success);
  CHECK(pilot_limit.collisions == 0);
  CHECK(pilot_limit.state_machine_passes == pilot_limit.gates_total);
  CHECK(pilot_limit.count(RaceState::recover) == 0);
  CHECK(pilot_limit.lap_time_s <= 1.1 * split_s_vision_committed_lap_s);
  const harness::RaceResult angle_mode_limit =
      fly_trajectory_vq2_race("split_s", 4, RaceStateConfig{}.crash_tilt_rad);
  INFO("80 deg: " << racetick::test::describe(angle_mode_limit));
  CHECK(angle_mode_limit.count(RaceState::recover) > 0);
  CHECK(angle_mode_limit.lap_time_s > pilot_limit.lap_time_s + 0.2);
}

TEST_CASE(
    "trajectory race: truth-fed, every shipped track on both vehicles and a held-out track, succeeds within "
    "10 % of the committed lap") {
  for (const CommittedLap& c : truth_committed) {
    const harness::RaceResult r = fly_trajectory_truth_race(c.track, 1, c.vehicle);
    INFO(c.track << " on " << c.vehicle << ": " << racetick::test::describe(r));
    CHECK(r.success);
    CHECK(r.collisions == 0);
    CHECK(r.state_machine_passes == r.gates_total);
    CHECK(r.guard_non_finite == 0);
    CHECK(r.lap_time_s <= 1.1 * c.truth_lap_s);
    // Faster than the PID pilot (truth-fed, racer_5inch: split_s 19.88 s) by a margin no tuning
    // accident explains away.
    if (std::string(c.track) == "split_s" && std::string(c.vehicle) == "racer_5inch")
      CHECK(r.lap_time_s < 0.5 * 19.88);
  }
}

TEST_CASE(
    "trajectory race: vision pipeline, split_s seeds 1-2, circuit and height_turns seed 1, each within 10 % "
    "of its committed lap") {
  struct Case {
    const char* track;
    std::uint64_t seed;
    double committed_lap_s;
  };
  for (const Case c : {Case{"split_s", 1, split_s_vision_committed_lap_s},
                       Case{"split_s", 2, split_s_vision_committed_lap_s},
                       Case{"circuit", 1, circuit_vision_committed_lap_s},
                       Case{"height_turns", 1, height_turns_vision_committed_lap_s}}) {
    const harness::RaceResult r = fly_trajectory_vision_race(c.track, c.seed);
    INFO(c.track << " seed " << c.seed << ": " << racetick::test::describe(r));
    CHECK(r.success);
    CHECK(r.gates_passed == r.gates_total);
    CHECK(r.state_machine_passes == r.gates_total);
    CHECK(r.collisions == 0);
    CHECK(r.guard_non_finite == 0);
    CHECK(r.lap_time_s <= 1.1 * c.committed_lap_s);
  }
}
