// Closed-loop races with the whole vision pipeline on rendered frames (vq1 look, sensor noise on):
// renderer -> colour detector -> corner model -> square PnP -> SAMD -> IGPP (+ the track as map
// prior, VQ1 telemetry) -> state machine -> PID pilot -> simulated flight controller.
// Every shipped track, 10 seeds each: every gate in order, no collision. Plus the clean state
// sequence, and SEEK / RECOVER only when provoked, on the same pipeline.
// Heavy (rendering, ~2 s per race): scripts/test.sh runs it in the default pass and skips it under
// the sanitizers (ctest -E 'vision_race:').
#include <algorithm>
#include <string>
#include <vector>

#include "harness/race_checks.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::describe;
using racetick::test::is_clean_sequence;
using racetick::test::track_file;

namespace {

struct VisionRace {
  bool map_prior = true;
  bool vq1_telemetry = true;
};

harness::RaceResult fly_vision_race(const std::string& track, std::uint64_t seed,
                                    const harness::RaceRunOptions& base = {}, VisionRace how = {}) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render_frames = true;
  sc.render.look = sim::Look::vq1;
  sim::Simulator simulator(sc, racetick::load_track_map(track_file(track)));
  harness::VisionRaceTick<PidPilot> tick(
      harness::race_tick_config_for(simulator, how.map_prior), ColorGateDetector(), GateCornerModel(),
      SquarePnpSolver(), IgppFuser(), PidPilot(test::shipped_pid_config(simulator)), SamdDepthRefiner());
  harness::RaceRunOptions opt = base;
  opt.vq1_telemetry = how.vq1_telemetry;
  return harness::run_race(simulator, tick, opt);
}

void check_vision_track(const std::string& track) {
  int successes = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const harness::RaceResult r = fly_vision_race(track, seed);
    INFO(track << " seed " << seed << ": " << describe(r));
    CHECK(r.finished);
    CHECK(r.gates_passed == r.gates_total);
    CHECK(r.state_machine_passes == r.gates_total);
    CHECK(r.collisions == 0);
    CHECK(r.guard_non_finite == 0);
    CHECK(r.success);
    successes += r.success ? 1 : 0;
  }
  CHECK(successes == 10);
}

}  // namespace

TEST_CASE("vision_race: PID pilot flies circuit on rendered frames, every gate, no collision, 10 seeds") {
  check_vision_track("circuit");
}
TEST_CASE(
    "vision_race: PID pilot flies height_turns on rendered frames, every gate, no collision, 10 seeds") {
  check_vision_track("height_turns");
}
TEST_CASE("vision_race: PID pilot flies split_s on rendered frames, every gate, no collision, 10 seeds") {
  check_vision_track("split_s");
}

TEST_CASE("vision_race: a clean vision race is IDLE, (APPROACH TRANSIT) per gate, DONE") {
  const harness::RaceResult r = fly_vision_race("height_turns", 3);
  INFO(describe(r));
  REQUIRE(r.success);
  CHECK(is_clean_sequence(r.state_sequence, r.gates_total));
}

TEST_CASE(
    "vision_race: the camera blinded after a pass: the map reseeds the lost gate, no SEEK, every gate in "
    "order") {
  // 4.5 s without frames from 0.3 s after the first pass: longer than the map prior lives (IGPP
  // max_prior_prediction_s 4 s counts from the pass). With VQ1 telemetry's position the frame that
  // would enter SEEK seeds the gate to fly from the map again (MapPriorConfig::reseed_on_seek), so
  // the pilot flies on towards it; before the reseed existed, SEEK took whichever gate came into
  // view first and the count desynchronised on seeds 1, 3, 4 and 5.
  harness::RaceRunOptions opt;
  test::blind_after_first_pass(opt, 0.3, 4.8);
  for (std::uint64_t seed : {1, 2, 3}) {
    const harness::RaceResult r = fly_vision_race("circuit", seed, opt);
    INFO("seed " << seed << ": " << describe(r));
    CHECK(r.count(RaceState::seek) == 0);
    CHECK(r.gates_passed == r.gates_total);
    CHECK(r.state_machine_passes == r.gates_total);
    CHECK(r.state_sequence.back() == RaceState::done);
  }
}

TEST_CASE("vision_race: a forced crash gives RECOVER and the race continues to the finish") {
  bool pushed = false;
  harness::RaceRunOptions opt;
  test::crash_after_second_gate(opt, pushed);
  const harness::RaceResult r = fly_vision_race("circuit", 5, opt);
  test::check_recovered_to_finish(r, pushed);
}
