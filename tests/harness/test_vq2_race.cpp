// The VQ2 race: the whole vision pipeline on rendered frames (vq1 look), the track as map prior, and
// a host that gives accelerometer and gyro only (55 Hz, no attitude, position, velocity or altitude;
// 5 % of frames delivered twice) -> EskfEstimator -> state machine -> PID pilot. One track, one seed:
// every gate in order, no collision, and the estimator's error against the simulator's truth
// within the targets (attitude p95 <= 2 deg, position p95 <= 0.5 m, velocity p95 <= 0.5 m/s);
// and through a 1.5 s camera outage (no frames, IMU only) the position error grows by less than 1 m.
// The same host on the vq2 look (plain gates among distractors, the learned GateNet perception and
// its gate-fix noise): split_s, whose start shows gate 1 through gate 0 (its outer frame boxed as an
// opening), flown by the PID pilot with the estimator's outer-frame reading.
// Heavy (rendering): named vision_race: like the other rendered races (skipped under the sanitizers).
#include <algorithm>
#include <numbers>
#include <string>

#include "harness/learned_rig.hpp"
#include "harness/race_checks.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/estimation/eskf_estimator.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/perception/dnn/gate_net.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::describe;
using racetick::test::track_file;

namespace {

// The VQ2 race on circuit: the simulated host, and the vision pipeline with the ESKF and the PID pilot.
struct Vq2Rig {
  explicit Vq2Rig(std::uint64_t seed)
      : simulator(test::vq2_host_config(seed), racetick::load_track_map(track_file("circuit"))),
        cfg(harness::race_tick_config_for(simulator)),
        tick(cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(), IgppFuser(),
             PidPilot(test::shipped_pid_config(simulator)), SamdDepthRefiner(), NullLogger(),
             ContinuitySelector(), EskfEstimator(harness::eskf_config_for(simulator), cfg.track_map)) {}
  sim::Simulator simulator;
  RaceTickConfig cfg;
  harness::VisionRaceTick<PidPilot, NullLogger, EskfEstimator> tick;
};

}  // namespace

TEST_CASE("vision_race: VQ2 telemetry (IMU only) - PID pilot flies circuit on the estimated state, seed 1") {
  Vq2Rig rig(1);
  harness::RaceRunOptions opt;
  opt.vq1_telemetry = false;
  const harness::RaceResult r = harness::run_race(rig.simulator, rig.tick, opt);
  INFO(describe(r));
  CHECK(r.success);
  CHECK(r.gates_passed == r.gates_total);
  CHECK(r.state_machine_passes == r.gates_total);
  CHECK(r.collisions == 0);
  CHECK(r.frames_repeated > 0);  // the host loop saw repeated frames and dropped them
  REQUIRE(r.estimate);
  const harness::EstimateErrorSummary& e = *r.estimate;
  CHECK(e.ticks == static_cast<std::size_t>(r.frames));
  INFO("attitude p95 " << e.attitude_rad.p95 * 180.0 / std::numbers::pi << " deg, position p95 "
                       << e.position_m.p95 << " m, velocity p95 " << e.velocity_mps.p95 << " m/s");
  CHECK(e.attitude_rad.p95 <= 2.0 * std::numbers::pi / 180.0);
  CHECK(e.position_m.p95 <= 0.5);
  CHECK(e.velocity_mps.p95 <= 0.5);
  // The estimator took gate fixes through the race (not dead reckoning on a lucky start).
  CHECK(rig.tick.drone_state().fixes_accepted > 100);
}

TEST_CASE("vision_race: VQ2 telemetry - through a 1.5 s camera outage the position error grows by < 1 m") {
  // Circuit, seed 2: the camera gives nothing from 12.0 s to 13.5 s (mid-leg, the drone flying at
  // speed); the estimator propagates on the IMU alone until the next gate fix.
  Vq2Rig rig(2);
  constexpr double outage_start_s = 12.0, outage_end_s = 13.5;
  double error_at_start_m = -1.0, worst_in_outage_m = 0.0, speed_at_start_mps = 0.0;
  int blind_ticks = 0;
  harness::RaceRunOptions opt;
  opt.vq1_telemetry = false;
  opt.blind = [&](std::int64_t, const sim::SimStep& step) {
    return step.t_s >= outage_start_s && step.t_s < outage_end_s;
  };
  opt.on_tick = [&](const sim::SimStep& step, const TickRecord& rec) {
    const double e = harness::estimate_error(rec.drone, step.state).position_m;
    if (step.t_s < outage_start_s) {
      error_at_start_m = e;  // the last tick before the outage
      speed_at_start_mps = step.state.v_world_ned_mps.norm();
    } else if (step.t_s < outage_end_s) {
      worst_in_outage_m = std::max(worst_in_outage_m, e);
      ++blind_ticks;
    }
  };
  const harness::RaceResult r = harness::run_race(rig.simulator, rig.tick, opt);
  INFO(describe(r));
  INFO("position error " << error_at_start_m << " m at the outage's start (speed " << speed_at_start_mps
                         << " m/s), worst " << worst_in_outage_m << " m over " << blind_ticks
                         << " blind ticks");
  REQUIRE(error_at_start_m >= 0.0);
  CHECK(blind_ticks >= 40);         // 1.5 s at 30 Hz, repeated frames dropped
  CHECK(speed_at_start_mps > 2.0);  // it was flying, not hovering
  CHECK(worst_in_outage_m - error_at_start_m < 1.0);
  CHECK(r.collisions == 0);
}

TEST_CASE("vision_race: vq2 look, learned perception, VQ2 telemetry - PID pilot flies split_s, seed 7") {
  // Without the outer-frame reading (EskfConfig::outer_frame_ratio 0) this race hits gate 0: from
  // the start gate 1's outer frame, seen through gate 0, was taken for gate 0 and the estimate pulled
  // 2.4 m back in 1.4 s (docs/estimation.md, "Outer frames").
  sim::SimConfig sc = test::vq2_host_config(7);
  sc.render.look = sim::Look::vq2;
  sim::Simulator simulator(sc, racetick::load_track_map(track_file("split_s")));
  const RaceTickConfig cfg = harness::race_tick_config_for(simulator);
  const EskfConfig eskf = test::learned_eskf_config_for(simulator);
  auto [detector, keypoints] = test::shipped_gate_net(cfg);
  harness::LearnedRaceTick<PidPilot, NullLogger, EskfEstimator> tick(
      cfg, std::move(detector), std::move(keypoints), SquarePnpSolver(), IgppFuser(),
      PidPilot(test::shipped_pid_config(simulator)), SamdDepthRefiner(), NullLogger(), ContinuitySelector(),
      EskfEstimator(eskf, cfg.track_map));
  harness::RaceRunOptions opt;
  opt.vq1_telemetry = false;
  const harness::RaceResult r = harness::run_race(simulator, tick, opt);
  INFO(describe(r));
  CHECK(r.success);
  CHECK(r.collisions == 0);
  REQUIRE(r.estimate);
  INFO("position p95 " << r.estimate->position_m.p95 << " m, outer frames dropped "
                       << tick.estimator().outer_frame_fixes());
  CHECK(r.estimate->position_m.p95 <= 0.5);
  CHECK(tick.estimator().outer_frame_fixes() >= 5);  // the start's outer frames, dropped
}
