// The race log of a simulated race (harness::SimRaceLogger = AsyncLogger as RaceTick's Logger policy):
// a short race on the circuit through the whole vision pipeline, read back with the log reader. One
// line per tick, every frame written losslessly, meta.json complete, truth extras exact, and a
// full-pipeline replay on the logged frames reproduces every command (and notices a changed frame).
#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "harness/race_checks.hpp"
#include "log/log_test_support.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/estimation/eskf_estimator.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/harness/sim_race_logger.hpp"
#include "racetick/log/log_reader.hpp"
#include "racetick/log/replay.hpp"
#include "support/catch.hpp"

using namespace racetick;
using namespace racetick::test;

namespace {

std::uint64_t fnv1a(const cv::Mat& img) {
  std::uint64_t h = 1469598103934665603ull;
  for (int y = 0; y < img.rows; ++y) {
    const std::uint8_t* p = img.ptr<std::uint8_t>(y);
    for (std::size_t i = 0; i < static_cast<std::size_t>(img.cols) * img.elemSize(); ++i) {
      h = (h ^ p[i]) * 1099511628211ull;
    }
  }
  return h;
}

struct Flown {
  harness::RaceResult result;
  LogCounters counters;
  std::uint64_t rejected = 0;
  std::vector<std::uint64_t> frame_hash;  // per tick, of the frame the tick saw
  std::vector<Eigen::Vector3d> p_ned;     // true position per tick
};

const std::string circuit_file = std::string(RACETICK_DATA_DIR) + "/tracks/circuit.json";

PidPilot pilot() {
  PidPilotConfig c = PidPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json");
  c.hover_throttle = sim::QuadConfig{}.hover_throttle();
  return PidPilot(c);
}

// Flies the first `seconds` of the circuit with the vision pipeline and logs it into `dir`.
Flown fly_vision(const std::filesystem::path& dir, double seconds, bool frames) {
  sim::SimConfig sc;
  sc.seed = 3;
  sim::Simulator simulator(sc, racetick::load_track_map(circuit_file));
  const RaceTickConfig cfg = harness::race_tick_config_for(simulator);
  harness::VisionRaceTick<PidPilot, harness::SimRaceLogger> tick(
      cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(), IgppFuser(), pilot(),
      SamdDepthRefiner(),
      harness::SimRaceLogger(harness::sim_logger_config(
                                 dir, harness::sim_run_meta(simulator, cfg, {{"host", "test"}, {"seed", 3}})),
                             &simulator, frames));
  Flown f;
  harness::RaceRunOptions ro;
  ro.max_time_s = seconds;
  ro.on_tick = [&](const sim::SimStep& s, const TickRecord&) {
    f.frame_hash.push_back(fnv1a(s.frame_bgr));
    f.p_ned.push_back(s.state.p_world_ned_m);
    tick.logger().wait_for_backlog_below();
  };
  f.result = harness::run_race(simulator, tick, ro);
  tick.logger().logger().shutdown();
  f.counters = tick.logger().logger().counters();
  f.rejected = tick.log_rejections();
  REQUIRE(tick.logger().extras_truncated() == 0);
  return f;
}

}  // namespace

TEST_CASE("sim_race_logger: a simulated race logs one line per tick and every frame losslessly",
          "[log][sim]") {
  const auto dir = scratch_dir("sim_race_frames");
  const Flown f = fly_vision(dir, 2.0, true);
  REQUIRE(f.result.frames > 50);  // 2 s at 30 Hz
  const auto ticks = static_cast<std::uint64_t>(f.result.frames);
  CHECK(f.rejected == 0);
  CHECK(f.counters.lines_written == ticks);
  CHECK(f.counters.frames_submitted == ticks);
  CHECK(f.counters.frames_png + f.counters.frames_spooled == ticks);
  CHECK(f.counters.frames_dropped == 0);

  const RunLog log = read_run(dir, ReadOptions{true, true});
  INFO(log.report());
  REQUIRE(log.ok());
  REQUIRE(log.ticks.size() == ticks);
  CHECK(log.dropouts.empty());
  CHECK(log.summary.is_object());
  CHECK(!log.truncated_tail);
  for (std::size_t i = 0; i < log.ticks.size(); ++i) {
    const TickLine& t = log.ticks[i];
    REQUIRE(t.seq == std::optional<std::uint64_t>(i));
    REQUIRE(!t.frame.empty());
    // The file exists and decodes to exactly the pixels the tick saw.
    const cv::Mat img = cv::imread(log.frame_path(t).string(), cv::IMREAD_COLOR);
    REQUIRE(img.cols == 640);
    REQUIRE(img.rows == 360);
    REQUIRE(fnv1a(img) == f.frame_hash[i]);
    // Truth extras: the simulator's state at that tick, exactly (%.17g round-trips doubles).
    REQUIRE(t.json.contains("truth"));
    const auto& p = t.json["truth"]["p_ned"];
    REQUIRE(p[0].get<double>() == f.p_ned[i].x());
    REQUIRE(p[1].get<double>() == f.p_ned[i].y());
    REQUIRE(p[2].get<double>() == f.p_ned[i].z());
    REQUIRE(t.json["truth"]["q_wb"].size() == 4);
    REQUIRE(t.json["imu"].is_array());
  }
  // The circuit's first gate is in view at the start: the truth names it.
  CHECK(log.ticks.front().json["truth"]["gate"]["id"].get<int>() == 0);

  // meta.json has what the reader requires and what a replay needs.
  const nlohmann::json& m = log.meta;
  for (const char* k : {"format", "library_version", "start_time_utc", "camera", "gate", "configuration"}) {
    INFO(k);
    CHECK(m.contains(k));
  }
  CHECK(m["camera"]["width_px"].get<int>() == 640);
  CHECK(m["configuration"]["state"]["gate_count"].get<int>() ==
        racetick::load_track_map(circuit_file).gate_count_total());
  CHECK(m["configuration"]["host"].get<std::string>() == "test");
  CHECK(m["extra"]["track"]["gates"].size() == racetick::load_track_map(circuit_file).gates.size());
}

TEST_CASE(
    "sim_race_logger: a full-pipeline replay of a logged simulated race is exact and sees a changed frame",
    "[log][sim]") {
  const auto dir = scratch_dir("sim_race_replay");
  const Flown f = fly_vision(dir, 1.5, true);
  const auto replay_once = [&] {
    const RunLog log = read_run(dir, ReadOptions{true, false});
    REQUIRE(log.ok());
    const RaceTickConfig cfg = race_config_from_meta(log.meta);
    harness::VisionRaceTick<PidPilot> tick(cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(),
                                           IgppFuser(), pilot(), SamdDepthRefiner());
    return replay(log, tick);
  };
  const ReplayResult same = replay_once();
  INFO(same.summary());
  CHECK(same.lines.size() == static_cast<std::size_t>(f.result.frames));
  CHECK(same.frames_missing == 0);
  CHECK(same.identical());

  // A black frame at tick k: the replay agrees before it and diverges exactly there.
  const std::size_t k = 20;
  const RunLog log = read_run(dir);
  const cv::Mat black(360, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  REQUIRE(cv::imwrite(log.frame_path(log.ticks[k]).string(), black));
  const ReplayResult changed = replay_once();
  INFO(changed.summary());
  REQUIRE(changed.first_divergence.has_value());
  CHECK(changed.lines[*changed.first_divergence].seq == k);
}

TEST_CASE("sim_race_logger: a simulated race logged without frames still validates", "[log][sim]") {
  const auto dir = scratch_dir("sim_race_no_frames");
  const Flown f = fly_vision(dir, 1.0, false);
  CHECK(f.counters.lines_written == static_cast<std::uint64_t>(f.result.frames));
  CHECK(f.counters.frames_submitted == 0);
  const RunLog log = read_run(dir, ReadOptions{true, true});
  INFO(log.report());
  REQUIRE(log.ok());
  REQUIRE(log.ticks.size() == static_cast<std::size_t>(f.result.frames));
  for (const TickLine& t : log.ticks) {
    REQUIRE(t.frame.empty());
    REQUIRE(t.frame_error == "no_frame");
  }
  CHECK(std::distance(std::filesystem::directory_iterator(dir / "frames"), {}) == 0);
}

TEST_CASE(
    "sim_race_logger: after a repeated frame the next line's \"imu\" holds the dropped frame's samples "
    "too",
    "[log][sim]") {
  // The VQ2 host repeats 5 % of the frames; the race loop drops them and hands their IMU samples
  // over with the next frame. The log must hold every sample the ticks were given (a full-pipeline
  // replay of a VQ2 run re-runs the ESKF on them): no gap in the logged IMU stream.
  const auto dir = scratch_dir("sim_race_repeated_imu");
  const sim::SimConfig sc = vq2_host_config(3);
  sim::Simulator simulator(sc, racetick::load_track_map(circuit_file));
  const RaceTickConfig cfg = harness::race_tick_config_for(simulator);
  harness::VisionRaceTick<PidPilot, harness::SimRaceLogger, EskfEstimator> tick(
      cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(), IgppFuser(), pilot(),
      SamdDepthRefiner(),
      harness::SimRaceLogger(harness::sim_logger_config(
                                 dir, harness::sim_run_meta(simulator, cfg, {{"host", "test"}, {"seed", 3}})),
                             &simulator, false),
      ContinuitySelector(), EskfEstimator(harness::eskf_config_for(simulator), cfg.track_map));
  harness::RaceRunOptions ro;
  ro.max_time_s = 4.0;
  ro.vq1_telemetry = false;
  ro.on_tick = [&](const sim::SimStep&, const TickRecord&) { tick.logger().wait_for_backlog_below(); };
  const harness::RaceResult r = harness::run_race(simulator, tick, ro);
  tick.logger().logger().shutdown();
  REQUIRE(r.frames_repeated > 0);
  const RunLog log = read_run(dir);
  REQUIRE(log.ok());
  std::vector<double> t_imu;
  for (const TickLine& line : log.ticks)
    for (const auto& sample : line.json.at("imu")) t_imu.push_back(sample.at("t").get<double>());
  REQUIRE(t_imu.size() > 100);
  double worst_gap_s = 0.0;
  for (std::size_t i = 1; i < t_imu.size(); ++i) {
    CHECK(t_imu[i] > t_imu[i - 1]);
    worst_gap_s = std::max(worst_gap_s, t_imu[i] - t_imu[i - 1]);
  }
  INFO("repeated frames " << r.frames_repeated << ", IMU samples logged " << t_imu.size());
  CHECK(worst_gap_s < 1.5 / sc.imu_rate_hz);  // one sample period, not two
}
