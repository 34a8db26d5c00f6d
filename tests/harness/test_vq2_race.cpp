// The VQ2 race: the whole vision pipeline on rendered frames (vq1 look), the track as map prior, and
// a host that gives accelerometer and gyro only (55 Hz, no attitude, position, velocity or altitude;
// 5 % of frames delivered twice) -> EskfEstimator -> state machine -> PID pilot. One track, one seed:
// every gate in order, no collision, and the estimator's error against the simulator's truth
// within the targets (attitude p95 <= 2 deg, position p95 <= 0.5 m, velocity p95 <= 0.5 m/s).
// Heavy (rendering): named vision_race: like the other rendered races (skipped under the sanitizers).
#include <numbers>
#include <string>

#include "harness/race_checks.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/estimation/eskf_estimator.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::describe;
using racetick::test::track_file;

TEST_CASE("vision_race: VQ2 telemetry (IMU only) - PID pilot flies circuit on the estimated state, seed 1") {
  sim::SimConfig sc;
  sc.seed = 1;
  sc.render_frames = true;
  sc.render.look = sim::Look::vq1;
  sc.telemetry = sim::TelemetryProfile::vq2;
  sc.imu_rate_hz = 55.0;
  sc.repeated_frame_probability = 0.05;
  sim::Simulator simulator(sc, racetick::load_track_map(track_file("circuit")));
  PidPilotConfig pilot = PidPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json");
  pilot.hover_throttle = simulator.hover_throttle();
  const RaceTickConfig cfg = harness::race_tick_config_for(simulator);
  harness::VisionRaceTick<PidPilot, NullLogger, EskfEstimator> tick(
      cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(), IgppFuser(), PidPilot(pilot),
      SamdDepthRefiner(), NullLogger(), ContinuitySelector(),
      EskfEstimator(harness::eskf_config_for(simulator), cfg.track_map));
  harness::RaceRunOptions opt;
  opt.vq1_telemetry = false;
  const harness::RaceResult r = harness::run_race(simulator, tick, opt);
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
  CHECK(tick.drone_state().fixes_accepted > 100);
}
