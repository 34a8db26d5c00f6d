// Faults in the closed loop (simulator, circuit, PID pilot): detector outages, a detector and a
// controller that throw (caught at the policy edge by runtime/catching_stages.hpp), a detector that
// overruns its deadline, IMU dropouts, frames the host drops, frozen frames, and a log directory
// that cannot be written or fills up (the fault-injecting file layer of log/detail/posix_files.hpp).
// Each race either completes (every gate, no collision, DONE) or ends in the safe state; each test
// says which. Perception is truth-fed (no rendering) where the frame is not the point; the fuser is
// the real IGPP wherever the fault reaches it (IMU, outages, dropped frames).
#include <chrono>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "harness/race_checks.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/harness/sim_race_logger.hpp"
#include "racetick/log/log_reader.hpp"
#include "racetick/runtime/catching_stages.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::describe;
using racetick::test::track_file;

namespace {

/// Which frames get which fault (by frame id), and what the faulty stages did.
struct FaultPlan {
  std::function<bool(std::int64_t)> outage;  ///< the detector sees nothing
  std::function<bool(std::int64_t)> detector_throws;
  std::function<bool(std::int64_t)> controller_throws;
  std::function<bool(std::int64_t)> detector_overruns;
  double overrun_s = 0.008;
  std::int64_t frame_id = -1;  ///< the frame being ticked (set by the detector)
  int outages = 0;
  int overruns = 0;
};

bool faults_between(std::int64_t id, std::int64_t first, std::int64_t last) {
  return id >= first && id <= last;
}

/// The truth detector with faults: may see nothing, throw, or take too long.
class FaultyTruthDetector {
 public:
  FaultyTruthDetector(const harness::TruthSource* truth, FaultPlan* plan) : inner_(truth), plan_(plan) {}
  Detections detect(const ImageView& frame) {  // may throw: wrapped in CatchingDetector
    plan_->frame_id = frame.frame_id;
    if (plan_->detector_throws && plan_->detector_throws(frame.frame_id))
      throw std::runtime_error("detector fault");
    if (plan_->detector_overruns && plan_->detector_overruns(frame.frame_id)) {
      ++plan_->overruns;
      std::this_thread::sleep_for(std::chrono::duration<double>(plan_->overrun_s));
    }
    if (plan_->outage && plan_->outage(frame.frame_id)) {
      ++plan_->outages;
      return {};
    }
    return inner_.detect(frame);
  }

 private:
  harness::TruthDetector inner_;
  FaultPlan* plan_;
};

/// The PID pilot with faults: may throw.
class FaultyPilot {
 public:
  FaultyPilot(PidPilot pilot, FaultPlan* plan) : inner_(std::move(pilot)), plan_(plan) {}
  Command compute(const ControlInput& in) {
    if (plan_->controller_throws && plan_->controller_throws(plan_->frame_id))
      throw std::runtime_error("controller fault");
    return inner_.compute(in);
  }
  void reset() { inner_.reset(); }

 private:
  PidPilot inner_;
  FaultPlan* plan_;
};

sim::SimConfig faults_sim_config(std::uint64_t seed, bool render = false) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render_frames = render;
  if (render) sc.render.look = sim::Look::vq1;
  return sc;
}

/// Truth-fed detections and corners, the real PnP and IGPP fuser, the PID pilot; faults by `plan`.
using FaultTick = RaceTick<CatchingDetector<FaultyTruthDetector>, harness::TruthKeypoints, SquarePnpSolver,
                           IgppFuser, CatchingController<FaultyPilot>>;

struct FaultRun {
  harness::RaceResult result;
  std::uint64_t detector_exceptions = 0;
  std::uint64_t controller_exceptions = 0;
  std::uint64_t detector_overruns = 0;
  FaultPlan plan;
  std::set<RaceState> states;
};

FaultRun faults_fly(std::uint64_t seed, FaultPlan plan, harness::RaceRunOptions opt = {}) {
  FaultRun run;
  run.plan = std::move(plan);
  sim::Simulator simulator(faults_sim_config(seed), load_track_map(track_file("circuit")));
  harness::TruthSource truth{&simulator};
  FaultTick tick(
      harness::race_tick_config_for(simulator),
      CatchingDetector<FaultyTruthDetector>(FaultyTruthDetector(&truth, &run.plan)),
      harness::TruthKeypoints(&truth), SquarePnpSolver(), IgppFuser(),
      CatchingController<FaultyPilot>(FaultyPilot(PidPilot(test::shipped_pid_config(simulator)), &run.plan)));
  auto on_tick = opt.on_tick;
  opt.on_tick = [&](const sim::SimStep& s, const TickRecord& r) {
    run.states.insert(r.state);
    if (on_tick) on_tick(s, r);
  };
  run.result = harness::run_race(simulator, tick, opt);
  run.detector_exceptions = tick.detector().exceptions();
  run.controller_exceptions = tick.controller().exceptions();
  run.detector_overruns = tick.budget_monitor().overruns(Stage::detector);
  return run;
}

void check_completed(const harness::RaceResult& r) {
  INFO(describe(r));
  CHECK(r.finished);
  CHECK(r.gates_passed == r.gates_total);
  CHECK(r.state_machine_passes == r.gates_total);
  CHECK(r.collisions == 0);
  CHECK(r.success);
}

}  // namespace

TEST_CASE("faults: the fault rig without faults completes the circuit, seeds 1-3") {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const FaultRun run = faults_fly(seed, FaultPlan{});
    INFO("seed " << seed);
    check_completed(run.result);
    CHECK(run.result.guard_non_finite == 0);
    CHECK(run.detector_exceptions == 0);
  }
}

TEST_CASE("faults: detector outages of 8, 45 and 150 frames are flown through on the fuser and the map") {
  // Each outage starts at the first tick after frame 150 that tracks its gate by vision (APPROACH,
  // not on the map prior alone). IGPP predicts the gate through 1.5 s without vision (the pass is
  // counted on the predicted range) and the map prior then seeds the next gate from the VQ1
  // position, pass after pass: even 5 s without a detection never reach SEEK.
  const auto outage_of = [](int frames, std::uint64_t seed) {
    auto start = std::make_shared<std::int64_t>(-1);
    FaultPlan plan;
    plan.outage = [start, frames](std::int64_t id) {
      return *start >= 0 && id >= *start && id < *start + frames;
    };
    harness::RaceRunOptions opt;
    opt.on_tick = [start](const sim::SimStep& s, const TickRecord& r) {
      if (*start < 0 && s.frame_id >= 150 && r.state == RaceState::approach && !r.map_prior)
        *start = s.frame_id + 1;
    };
    return faults_fly(seed, plan, opt);
  };
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    INFO("seed " << seed);
    const FaultRun bridged = outage_of(8, seed);
    CHECK(bridged.plan.outages == 8);
    check_completed(bridged.result);
    CHECK(bridged.states.count(RaceState::seek) == 0);

    const FaultRun predicted = outage_of(45, seed);
    CHECK(predicted.plan.outages == 45);
    check_completed(predicted.result);
    CHECK(predicted.states.count(RaceState::seek) == 0);

    const FaultRun blind = outage_of(150, seed);
    CHECK(blind.plan.outages == 150);
    check_completed(blind.result);
    CHECK(blind.states.count(RaceState::seek) == 0);
  }
}

TEST_CASE("faults: a detector that throws for 30 frames is caught at the policy edge; the race completes") {
  FaultPlan plan;
  plan.detector_throws = [](std::int64_t id) { return faults_between(id, 120, 149); };
  const FaultRun run = faults_fly(1, plan);
  CHECK(run.detector_exceptions == 30);
  check_completed(run.result);
}

TEST_CASE(
    "faults: a controller that throws gets the guard's safe command for those frames; the race completes") {
  FaultPlan plan;
  plan.controller_throws = [](std::int64_t id) { return faults_between(id, 100, 104); };
  const FaultRun run = faults_fly(1, plan);
  CHECK(run.controller_exceptions == 5);
  CHECK(run.result.guard_non_finite == 5);  // each one replaced by the safe command, counted
  check_completed(run.result);
}

TEST_CASE("faults: a controller that throws on every frame never flies: the drone hovers level and safe") {
  FaultPlan plan;
  plan.controller_throws = [](std::int64_t) { return true; };
  harness::RaceRunOptions opt;
  opt.max_time_s = 5.0;
  bool all_safe = true;
  opt.on_tick = [&](const sim::SimStep&, const TickRecord& r) {
    if (r.state == RaceState::approach || r.state == RaceState::transit) {
      all_safe = all_safe && r.command.roll == 0.0 && r.command.pitch == 0.0 && r.command.yaw == 0.0;
    }
  };
  const FaultRun run = faults_fly(1, plan, opt);
  INFO(describe(run.result));
  CHECK(all_safe);
  CHECK(run.result.timed_out);
  CHECK(run.result.gates_passed == 0);
  CHECK(run.result.collisions == 0);
  CHECK(run.controller_exceptions > 100);
}

TEST_CASE("faults: a detector that overruns its deadline is counted; the simulated race is unchanged") {
  const FaultRun clean = faults_fly(1, FaultPlan{});
  FaultPlan plan;
  plan.detector_overruns = [](std::int64_t id) { return id % 50 == 7; };
  plan.overrun_s = 2.0 * budget_s(Stage::detector);
  const FaultRun slow = faults_fly(1, plan);
  CHECK(slow.plan.overruns > 5);
  CHECK(slow.detector_overruns >= static_cast<std::uint64_t>(slow.plan.overruns));
  check_completed(slow.result);
  CHECK(slow.result.race_time_s == clean.result.race_time_s);  // the loop does not act on wall time
  CHECK(slow.result.frames == clean.result.frames);
}

TEST_CASE(
    "faults: IMU dropouts (no samples, telemetry only) of 15 frames, every 60 frames; the race completes") {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    INFO("seed " << seed);
    harness::RaceRunOptions opt;
    int dropped = 0;
    opt.alter_input = [&](const sim::SimStep& s, TickInput& in) {
      if (s.frame_id % 60 < 15) {
        in.imu_since_last_frame = {};
        ++dropped;
      }
    };
    const FaultRun run = faults_fly(seed, FaultPlan{}, opt);
    CHECK(dropped > 50);
    check_completed(run.result);
  }
}

TEST_CASE(
    "faults: the IMU and the telemetry's rates and accelerations dead (NaN) for 20 frames; the race "
    "completes") {
  harness::RaceRunOptions opt;
  opt.alter_input = [](const sim::SimStep& s, TickInput& in) {
    if (faults_between(s.frame_id, 130, 149)) {
      in.imu_since_last_frame = {};
      in.telemetry.omega_frd_radps.setConstant(std::numeric_limits<double>::quiet_NaN());
      in.telemetry.accel_frd_mps2.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  };
  const FaultRun run = faults_fly(1, FaultPlan{}, opt);
  check_completed(run.result);
}

TEST_CASE(
    "faults: the host drops every third frame, then a burst of 10 (IMU carried over); the race completes") {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    INFO("seed " << seed);
    harness::RaceRunOptions opt;
    int drops = 0;
    opt.drop = [&](std::int64_t id, const sim::SimStep&) {
      const bool d = (id % 3 == 1 && id < 300) || faults_between(id, 320, 329);
      drops += d ? 1 : 0;
      return d;
    };
    const FaultRun run = faults_fly(seed, FaultPlan{}, opt);
    CHECK(drops > 100);
    check_completed(run.result);
  }
}

TEST_CASE(
    "vision_race: frozen frames (the camera repeats a frame for 4 ticks, every 30) on the whole pipeline") {
  sim::Simulator simulator(faults_sim_config(1, true), load_track_map(track_file("circuit")));
  harness::VisionRaceTick<PidPilot> tick(harness::race_tick_config_for(simulator), ColorGateDetector(),
                                         GateCornerModel(), SquarePnpSolver(), IgppFuser(),
                                         PidPilot(test::shipped_pid_config(simulator)), SamdDepthRefiner());
  harness::RaceRunOptions opt;
  cv::Mat frozen;
  int frozen_ticks = 0;
  opt.alter_input = [&](const sim::SimStep& s, TickInput& in) {
    const std::int64_t phase = s.frame_id % 30;
    if (phase == 10) frozen = s.frame_bgr.clone();
    if (phase > 10 && phase <= 14 && !frozen.empty()) {
      ImageView v = in.frame;
      v.data = frozen.ptr<std::uint8_t>(0);
      in.frame = v;  // same size and stride, an old picture
      ++frozen_ticks;
    }
  };
  const harness::RaceResult r = harness::run_race(simulator, tick, opt);
  CHECK(frozen_ticks > 40);
  check_completed(r);
}

// --- the log on a failing file system: the loop flies on ---

namespace {

struct LoggedFaultRun {
  harness::RaceResult result;
  bool logging = false;
  std::string error;
  std::uint64_t rejections = 0;
  LogCounters counters;
};

/// Truth-fed race with SimRaceLogger (lines only) into `dir`. `deny_open`: the run directory cannot
/// be written from the start; `while_flying(frame_id, logger)` sets faults between ticks (it flushes
/// the logger first, so that each line meets the disk the test meant for it).
LoggedFaultRun faults_fly_logged(const std::filesystem::path& dir, bool deny_open,
                                 const std::function<void(std::int64_t, AsyncLogger&)>& while_flying = {}) {
  LoggedFaultRun out;
  sim::Simulator simulator(faults_sim_config(1), load_track_map(track_file("circuit")));
  harness::TruthSource truth{&simulator};
  const RaceTickConfig cfg = harness::race_tick_config_for(simulator);
  detail::file_faults().disarm();
  if (deny_open) {
    detail::file_faults().armed.store(true);
    detail::file_faults().deny_open.store(true);
  }
  harness::TruthRaceTick<PidPilot, SquarePnpSolver, harness::SimRaceLogger> tick(
      cfg, harness::TruthDetector(&truth), harness::TruthKeypoints(&truth), SquarePnpSolver(),
      harness::TruthFuser(&truth), PidPilot(test::shipped_pid_config(simulator)), NullDepthRefiner(),
      harness::SimRaceLogger(harness::sim_logger_config(dir, harness::sim_run_meta(simulator, cfg)),
                             &simulator, false));
  out.logging = tick.logger().logging();
  out.error = tick.logger().error();
  harness::RaceRunOptions opt;
  opt.on_tick = [&](const sim::SimStep& s, const TickRecord&) {
    if (!out.logging) return;
    if (while_flying) while_flying(s.frame_id, tick.logger().logger());
    tick.logger().wait_for_backlog_below();
  };
  out.result = harness::run_race(simulator, tick, opt);
  if (out.logging) {
    tick.logger().logger().shutdown();
    out.counters = tick.logger().logger().counters();
  }
  out.rejections = tick.log_rejections();
  detail::file_faults().disarm();
  return out;
}

std::filesystem::path faults_run_dir(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(RACETICK_TEST_OUTPUT_DIR) / "harness" / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace

TEST_CASE("faults: an unwritable log directory: the race flies without a log, says why, counts every tick") {
  const LoggedFaultRun run = faults_fly_logged(faults_run_dir("faults_log_unwritable"), true);
  CHECK_FALSE(run.logging);
  CHECK(run.error.find("meta.json") != std::string::npos);
  CHECK(run.rejections == static_cast<std::uint64_t>(run.result.frames));
  check_completed(run.result);
}

TEST_CASE(
    "faults: the log's disk fills up mid-race and frees again: the race completes, no line silently lost") {
  const std::filesystem::path dir = faults_run_dir("faults_log_disk_full");
  const LoggedFaultRun run = faults_fly_logged(dir, false, [](std::int64_t id, AsyncLogger& logger) {
    if (id == 100 || id == 200) logger.flush();
    if (id == 100) {
      detail::file_faults().armed.store(true);
      detail::file_faults().space_bytes.store(0);
    }
    if (id == 200) detail::file_faults().space_bytes.store(-1);
  });
  REQUIRE(run.logging);
  check_completed(run.result);
  const LogCounters& k = run.counters;
  CHECK(run.rejections == 0);
  CHECK(k.ticks_accepted == static_cast<std::uint64_t>(run.result.frames));
  CHECK(k.line_write_errors == 100);  // the ticks of frames 101..200
  CHECK(k.ticks_accepted == k.lines_written + k.line_write_errors);
  const RunLog log = read_run(dir);
  INFO(log.report());
  CHECK(log.ok());
  std::uint64_t covered = 0;
  for (const DropoutLine& d : log.dropouts)
    if (d.dropout.what == "tick" && d.dropout.reason == "write_failed") covered += d.dropout.count;
  CHECK(log.ticks.size() == k.lines_written);
  CHECK(covered == k.line_write_errors);  // the log itself says which lines it lost
}

TEST_CASE(
    "faults: the log's disk full to the end of the race: the race completes, the counters say what was "
    "lost") {
  const LoggedFaultRun run = faults_fly_logged(faults_run_dir("faults_log_stays_full"), false,
                                               [](std::int64_t id, AsyncLogger& logger) {
                                                 if (id != 100) return;
                                                 logger.flush();
                                                 detail::file_faults().armed.store(true);
                                                 detail::file_faults().space_bytes.store(0);
                                               });
  REQUIRE(run.logging);
  check_completed(run.result);
  CHECK(run.counters.lines_written == 101);  // frames 0..100
  CHECK(run.counters.ticks_accepted == run.counters.lines_written + run.counters.line_write_errors);
}
