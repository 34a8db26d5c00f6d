// Replay: a recorded run re-run through RaceTick reproduces its commands exactly; a change in the
// decision layer shows up as a diff at the first tick it affects.
#include "log/log_test_support.hpp"
#include "racetick/log/replay.hpp"
#include "racetick/log/sync_writer.hpp"
#include "support/catch.hpp"

using namespace racetick;
using namespace racetick::test;

namespace {

// A deterministic toy pipeline driven only by what the log keeps (frame pixels and telemetry):
// the gate is at a fixed world position, seen when the frame's first pixel is bright.
const Eigen::Vector3d gate_ned{12.0, 0.5, -1.5};

Eigen::Vector3d gate_in_cam(const Telemetry& t, const Camera& cam) {
  const Eigen::Vector3d p_body = t.q_wb.value_or(Eigen::Quaterniond::Identity()).conjugate() *
                                 (gate_ned - t.p_world_ned_m.value_or(Eigen::Vector3d::Zero()));
  return cam.T_body_cam.inverse() * p_body;
}

struct PixelDetector {
  const Telemetry* tel = nullptr;
  Detections detect(const ImageView& f) noexcept {
    Detections d;
    const Eigen::Vector3d p = gate_in_cam(*tel, Camera{});
    if (f.data[0] > 128 && p.z() > 0.5) {
      const Camera cam;
      const Eigen::Vector2d px = cam.project(p);
      const double side_px = cam.intrinsics.fx_px * 1.5 / p.z();
      d.push_back(Detection{{px.x() / 640.0, px.y() / 360.0, side_px / 640.0, side_px / 360.0}, 0.9, 0, -1});
    }
    return d;
  }
};
struct AllCorners {
  std::optional<GateCorners> locate(const ImageView&, const Detection&) noexcept {
    GateCorners c;
    c.px = {Eigen::Vector2d(300, 160), Eigen::Vector2d(340, 160), Eigen::Vector2d(340, 200),
            Eigen::Vector2d(300, 200)};
    c.visible = {true, true, true, true};
    return c;
  }
};
struct TelemetrySolver {
  const Telemetry* tel = nullptr;
  std::optional<GatePose> solve(const PoseQuery& q) noexcept {
    GatePose p;
    p.p_cam_gate_m = gate_in_cam(*tel, q.camera);
    p.t_s = q.t_s;
    return p;
  }
};
struct PassFuser {
  FusedGate last{};
  void propagate(const ImuSample&) noexcept {}
  void vision_update(const VisionMeasurement& m) noexcept {
    const Eigen::Vector3d p = m.T_body_cam * m.pose_cam.p_cam_gate_m;
    if (last.valid && m.t_s > last.t_s)
      last.closing_rate_mps = (last.range_m() - p.norm()) / (m.t_s - last.t_s);
    last.valid = true;
    last.p_body_gate_m = p;
    last.t_s = m.t_s;
  }
  FusedGate estimate(double) const noexcept { return last; }
  void reset() noexcept { last = FusedGate{}; }
};
struct PdController {
  double gain = 0.3;
  Command compute(const ControlInput& in) noexcept {
    if (!in.gate.valid) return Command{0.5, 0.0, 0.0, 0.0, CommandMode::angle};
    const Eigen::Vector3d& p = in.gate.p_body_gate_m;
    return Command{0.5 - 0.1 * p.z(), gain * p.y(), -0.2, 0.5 * std::atan2(p.y(), p.x()), CommandMode::angle};
  }
  void reset() noexcept {}
};

template <class LoggerT>
using ToyTick =
    RaceTick<PixelDetector, AllCorners, TelemetrySolver, PassFuser, PdController, NullDepthRefiner, LoggerT>;

RaceTickConfig toy_config() {
  RaceTickConfig c;
  c.state.gate_count = 1;
  return c;
}

struct ToyInputs {
  Telemetry tel;
  std::vector<std::uint8_t> bright = std::vector<std::uint8_t>(64 * 48 * 3, 200);
  std::vector<std::uint8_t> dark = std::vector<std::uint8_t>(64 * 48 * 3, 10);
  TickInput at(int i) {
    tel = Telemetry{};
    tel.t_s = 0.05 * i;
    tel.p_world_ned_m = Eigen::Vector3d(0.45 * i, 0.02 * i, -1.5);
    tel.altitude_m = 1.5;
    const bool visible = (i % 17) != 5;  // an occasional missed frame
    TickInput in;
    in.frame = ImageView{visible ? bright.data() : dark.data(), 64, 48, 64 * 3, i, tel.t_s};
    in.telemetry = tel;
    return in;
  }
};

// Records a toy run of n ticks with the sync writer; returns the run directory.
std::filesystem::path record_toy_run(const std::string& name, int n) {
  const auto dir = scratch_dir(name);
  RunMeta meta;
  meta.host = "test_replay";
  meta.configuration = race_config_to_json(toy_config());
  ToyInputs inputs;
  ToyTick<SyncLogWriter> tick(toy_config(), PixelDetector{&inputs.tel}, AllCorners{},
                              TelemetrySolver{&inputs.tel}, PassFuser{}, PdController{}, NullDepthRefiner{},
                              SyncLogWriter(dir, meta));
  for (int i = 0; i < n; ++i) tick.tick(inputs.at(i));
  return dir;
}

}  // namespace

TEST_CASE("replaying a run through the same pipeline reproduces every command and state exactly") {
  const auto dir = record_toy_run("replay_same", 60);
  const RunLog log = read_run(dir);
  REQUIRE(log.ok());
  // The run is worth replaying: it went through the gate.
  bool transit = false;
  for (const TickLine& t : log.ticks) transit = transit || t.json["state"] == "TRANSIT";
  REQUIRE(transit);

  Telemetry tel;
  ToyTick<NullLogger> tick(race_config_from_meta(log.meta), PixelDetector{&tel}, AllCorners{},
                           TelemetrySolver{&tel}, PassFuser{}, PdController{}, NullDepthRefiner{},
                           NullLogger{});
  ReplayOptions opt;
  opt.before_tick = [&](const TickLine& line, const TickRecord&) { tel = telemetry_from_json(line.json); };
  const ReplayResult r = replay(log, tick, opt);
  INFO(r.summary());
  CHECK(r.lines.size() == 60);
  CHECK(r.identical());
  CHECK(r.max_abs_diff == 0.0);
  CHECK(r.frames_missing == 0);
}

TEST_CASE("a changed controller shows up as a diff at the first tick it flies") {
  const auto dir = record_toy_run("replay_changed", 40);
  Telemetry tel;
  ToyTick<NullLogger> tick(toy_config(), PixelDetector{&tel}, AllCorners{}, TelemetrySolver{&tel},
                           PassFuser{}, PdController{0.9}, NullDepthRefiner{}, NullLogger{});
  ReplayOptions opt;
  opt.before_tick = [&](const TickLine& line, const TickRecord&) { tel = telemetry_from_json(line.json); };
  const ReplayResult r = replay(dir, tick, opt);
  INFO(r.summary());
  CHECK_FALSE(r.identical());
  REQUIRE(r.first_divergence);
  const ReplayLine& first = r.lines[*r.first_divergence];
  CHECK(first.logged_state == RaceState::approach);
  CHECK(first.logged.roll != first.replayed.roll);
  CHECK(first.logged.throttle == first.replayed.throttle);  // only the roll gain changed
}

TEST_CASE("the decision layer replays from logged perception alone") {
  const auto dir = record_toy_run("replay_decisions", 60);
  const RunLog log = read_run(dir);
  REQUIRE(log.ok());
  const ReplayResult same = replay_decisions(log);
  INFO(same.summary());
  CHECK(same.lines.size() == 60);
  CHECK(same.identical());

  RaceTickConfig changed = race_config_from_meta(log.meta);
  changed.limits.throttle_max = 0.45;  // a tighter guard: every logged throttle of 0.5 is now clamped
  const ReplayResult clamped = replay_decisions(log, {}, &changed);
  INFO(clamped.summary());
  CHECK(clamped.commands_differing == 60);
  CHECK(clamped.state_mismatches == 0);
  CHECK(clamped.max_abs_diff == Approx(0.05));
  CHECK(clamped.summary().find("first divergence at ticks.jsonl:1 (seq 0)") != std::string::npos);

  changed = race_config_from_meta(log.meta);
  changed.state.transit_distance_m = 4.0;  // commits earlier than the logged run did
  const ReplayResult early = replay_decisions(log, {}, &changed);
  INFO(early.summary());
  CHECK(early.state_mismatches > 0);
  REQUIRE(early.first_divergence);
  CHECK(early.lines[*early.first_divergence].logged_state == RaceState::approach);
  CHECK(early.lines[*early.first_divergence].replayed_state == RaceState::transit);
}
