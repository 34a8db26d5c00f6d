// The VQ2 race with late frames: the host of data/sim/vq2_qualifier.json (IMU only at 55 Hz, 5 %
// repeated frames) whose frames arrive late 30 % of the time, by up to 60 ms (the scene and capture
// time of then, the IMU up to now), through sim::apply_host_config. The ESKF takes each late fix at
// its capture time (ImageView::t_capture_s via RaceTick). Circuit, seeds 1-2: every gate in order,
// no collision, and the estimator's position error p95 of the order of the on-time race's
// (0.16-0.19 m on circuit, docs/estimation.md). Heavy (rendering): named vision_race: like the others.
#include <algorithm>
#include <numbers>
#include <string>

#include "harness/race_checks.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/estimation/eskf_estimator.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/sim/host_config.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::describe;
using racetick::test::track_file;

namespace {

sim::SimConfig late_frames_sim_config(std::uint64_t seed) {
  sim::SimHostConfig host =
      sim::SimHostConfig::from_json(std::string(RACETICK_DATA_DIR) + "/sim/vq2_qualifier.json");
  host.transport.late_frame_probability = 0.3;
  host.transport.late_frame_max_delay_s = 0.06;
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render_frames = true;
  sc.render.look = sim::Look::vq1;
  sim::apply_host_config(host, sc);
  return sc;
}

struct LateFramesRig {
  explicit LateFramesRig(std::uint64_t seed)
      : simulator(late_frames_sim_config(seed), racetick::load_track_map(track_file("circuit"))),
        cfg(harness::race_tick_config_for(simulator)),
        tick(cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(), IgppFuser(),
             PidPilot(test::shipped_pid_config(simulator)), SamdDepthRefiner(), NullLogger(),
             ContinuitySelector(), EskfEstimator(harness::eskf_config_for(simulator), cfg.track_map)) {}
  sim::Simulator simulator;
  RaceTickConfig cfg;
  harness::VisionRaceTick<PidPilot, NullLogger, EskfEstimator> tick;
};

}  // namespace

TEST_CASE(
    "vision_race: VQ2 with 30 % of frames up to 60 ms late - the ESKF takes each fix at its capture time") {
  for (const std::uint64_t seed : {1u, 2u}) {
    LateFramesRig rig(seed);
    harness::RaceRunOptions opt;
    opt.vq1_telemetry = false;
    int late_frames = 0;
    double worst_delay_s = 0.0;
    opt.on_tick = [&](const sim::SimStep& step, const TickRecord&) {
      const double d = step.t_s - step.image_t_s;
      if (d > 0.0) ++late_frames;
      worst_delay_s = std::max(worst_delay_s, d);
    };
    const harness::RaceResult r = harness::run_race(rig.simulator, rig.tick, opt);
    const EskfEstimator& est = rig.tick.estimator();
    INFO("seed " << seed << ": " << describe(r));
    REQUIRE(r.estimate);
    const harness::EstimateErrorSummary& e = *r.estimate;
    INFO("attitude p95 " << e.attitude_rad.p95 * 180.0 / std::numbers::pi << " deg, position p95 "
                         << e.position_m.p95 << " m, velocity p95 " << e.velocity_mps.p95
                         << " m/s; late frames " << late_frames << " of " << r.frames << " (worst "
                         << worst_delay_s << " s), late fixes taken " << est.late_fixes() << ", dropped "
                         << est.late_fixes_dropped());
    CHECK(r.success);
    CHECK(r.collisions == 0);
    CHECK(late_frames > r.frames / 5);  // ~30 % of the ticked frames
    CHECK(worst_delay_s <= 0.06 + 1e-9);
    CHECK(est.late_fixes() > 50);  // taken at their capture time, not the tick's
    CHECK(e.position_m.p95 <= 0.3);
    CHECK(e.attitude_rad.p95 <= 2.0 * std::numbers::pi / 180.0);
    CHECK(e.velocity_mps.p95 <= 0.5);
  }
}
