// The gate count at racing speed (issue 16, item 4): the whole vision RaceTick (colour detector ->
// corners -> PnP -> SAMD -> IGPP -> selector -> state machine) on frames rendered with the camera at
// speed (sim::RenderConfig::exposure_samples: 4 ms exposure, 9 sub-frames; with a rolling shutter
// the rows read out over 16 ms, and the library told so), flown along scripted straight legs through
// six gates 25 m apart at 15 and 25 m/s. At 25 m/s and 30 Hz the drone moves 0.83 m per frame: three
// frames fall inside the seed rule's 2.5 m. Every gate must be counted once, at its own crossing,
// with the map prior (the map-confirmed pass) and without it (the seed rule on the fused range
// alone), and the selector must hold the next gate as the target while it is in view.
//
// The flight is kinematic (constant speed along the legs, the camera level: a camera mounted for the
// cruise attitude), so the controller's commands are not flown: this tests perception and counting,
// not the pilot. VQ1 telemetry (attitude, position, velocity, a 120 Hz IMU consistent with the motion
// on each leg). RACETICK_DEBUG_PASS=1 prints the frames where the target is not held.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "harness/race_checks.hpp"
#include "perception/sim_frames.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/sim/renderer.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

// Six gates facing north, 25 m apart, 2 m up, alternately 3 m right and left of the line north
// (gates exactly in line nest in the image: gate k + 2 inside gate k + 1's opening).
sim::Track slalom_gates() {
  sim::Track t;
  t.name = "slalom";
  for (int k = 0; k < 6; ++k)
    t.gates.push_back(
        sim::GateSpec{k, Eigen::Vector3d(20.0 + 25.0 * k, k % 2 == 0 ? 3.0 : -3.0, -2.0), 0.0, 0.0, 0.0});
  t.start_p_world_ned_m = Eigen::Vector3d(0.0, 0.0, -1.9);
  return t;
}

// The line flown: straight legs from the start through points 0.2 m right of and 0.1 m below each
// gate's centre, then 10 m on.
struct Legs {
  std::vector<Eigen::Vector3d> points;
  explicit Legs(const sim::Track& t) {
    points.push_back(t.start_p_world_ned_m);
    for (const sim::GateSpec& g : t.gates) points.push_back(g.p_world_ned_m + Eigen::Vector3d(0.0, 0.2, 0.1));
    const Eigen::Vector3d last = (points.back() - points[points.size() - 2]).normalized();
    points.push_back(points.back() + 10.0 * last);
  }
  [[nodiscard]] double length() const {
    double l = 0.0;
    for (std::size_t i = 1; i < points.size(); ++i) l += (points[i] - points[i - 1]).norm();
    return l;
  }
  // Position and direction at arc length s.
  void at(double s, Eigen::Vector3d& p, Eigen::Vector3d& dir) const {
    for (std::size_t i = 1; i < points.size(); ++i) {
      const Eigen::Vector3d d = points[i] - points[i - 1];
      if (s <= d.norm() || i + 1 == points.size()) {
        dir = d.normalized();
        p = points[i - 1] + std::min(s, d.norm()) * dir;
        return;
      }
      s -= d.norm();
    }
  }
};

struct FastPassResult {
  int counted = 0;
  std::vector<int> count_frame;     ///< frame of each counted pass
  std::vector<int> crossing_frame;  ///< first frame past each gate's plane
  int in_view = 0, held = 0;  ///< frames with the next gate fully in view (>= 20 px), and with it the target
  std::vector<RaceState> states;
};

FastPassResult fly_legs(double speed_mps, double readout_s, bool map_prior) {
  const sim::Track track = slalom_gates();
  const Legs legs(track);
  sim::SimConfig sc;
  sc.render_frames = false;  // the simulator only configures the loop; this test renders itself
  const sim::Simulator simulator(sc, track);
  RaceTickConfig cfg = harness::race_tick_config_for(simulator, map_prior);
  cfg.camera.rolling_readout_s = readout_s;  // the library is told the shutter: it corrects the corners
  harness::VisionRaceTick<PidPilot> tick(cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(),
                                         IgppFuser(), PidPilot(test::shipped_pid_config(simulator)),
                                         SamdDepthRefiner());
  sim::RenderConfig rc;
  rc.noise_sigma = 2.0;
  rc.exposure_samples = 9;
  rc.exposure_time_s = 0.004;
  rc.rolling_readout_s = readout_s;
  sim::Renderer renderer(sc.camera, sc.gate, rc, 7);

  const double period = 1.0 / sc.camera.rate_hz;
  FastPassResult r;
  r.crossing_frame.assign(track.gates.size(), -1);
  cv::Mat img;
  std::vector<ImuSample> imu;
  for (int frame = 0; speed_mps * frame * period <= legs.length(); ++frame) {
    const double t = frame * period;
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), dir = Eigen::Vector3d::UnitX();
    legs.at(speed_mps * t, p, dir);
    // Nose along the leg, pitched down by the mount's 20 deg: the camera looks level along it.
    const Eigen::Quaterniond q_wb(
        Eigen::AngleAxisd(std::atan2(dir.y(), dir.x()), Eigen::Vector3d::UnitZ()) *
        Eigen::AngleAxisd(-20.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitY()));
    const Eigen::Vector3d v_world = speed_mps * dir;
    const Eigen::Vector3d f_body = q_wb.conjugate() * Eigen::Vector3d(0.0, 0.0, -gravity_mps2);  // a = 0
    Eigen::Isometry3d T_wb = Eigen::Isometry3d::Identity();
    T_wb.linear() = q_wb.toRotationMatrix();
    T_wb.translation() = p;
    const sim::FrameTruth truth = renderer.render(track, T_wb, static_cast<std::uint64_t>(frame), img,
                                                  Eigen::Vector3d::Zero(), v_world);
    for (std::size_t g = 0; g < track.gates.size(); ++g)  // the planes face north
      if (r.crossing_frame[g] < 0 && p.x() >= track.gates[g].p_world_ned_m.x()) r.crossing_frame[g] = frame;

    TickInput in;
    in.frame = view_of(img, frame, t);
    in.telemetry.t_s = t;
    in.telemetry.q_wb = q_wb;
    in.telemetry.accel_frd_mps2 = f_body;
    in.telemetry.altitude_m = -p.z();
    in.telemetry.p_world_ned_m = p;
    in.telemetry.v_world_ned_mps = v_world;
    imu.clear();
    for (int k = 3; k >= 0; --k) {  // 120 Hz: the samples since the previous frame
      ImuSample m;
      m.t_s = t - k * period / 4.0;
      m.accel_frd_mps2 = f_body;
      m.q_wb = q_wb;
      imu.push_back(m);
    }
    in.imu_since_last_frame = imu;
    const TickRecord rec = tick.tick(in);
    if (r.states.empty() || r.states.back() != rec.state) r.states.push_back(rec.state);
    if (rec.transition.gate_passed) {
      ++r.counted;
      r.count_frame.push_back(frame);
    }
    // The next gate by geometry, fully in view with an opening of 20 px or more: is it the target?
    std::size_t next = 0;
    while (next < track.gates.size() && r.crossing_frame[next] >= 0) ++next;
    if (next == track.gates.size() || rec.state == RaceState::done) continue;
    for (const sim::GateTruth& g : truth.gates) {
      if (g.gate_id != track.gates[next].id || !g.fully_visible || g.inner_width_px < 20.0) continue;
      ++r.in_view;
      if (rec.target_index && box_iou(rec.detections[*rec.target_index].bbox, g.bbox) > 0.5) {
        ++r.held;
      } else if (std::getenv("RACETICK_DEBUG_PASS") != nullptr) {
        std::fprintf(stderr, "frame %d next %zu state %d dets %zu target %d width %.1f passes %d\n", frame,
                     next, static_cast<int>(rec.state), rec.detections.size(),
                     rec.target_index ? static_cast<int>(*rec.target_index) : -1, g.inner_width_px,
                     tick.gates_passed());
      }
    }
  }
  return r;
}

void check_counted_once_each(const FastPassResult& r, int late_frames) {
  REQUIRE(r.counted == 6);
  REQUIRE(r.count_frame.size() == 6);
  for (std::size_t g = 0; g < 6; ++g) {
    INFO("gate " << g << ": crossed at frame " << r.crossing_frame[g] << ", counted at frame "
                 << r.count_frame[g]);
    // Counted at its own crossing: not before the frame before the plane (the seed rule's range
    // rises as the drone reaches it), not later than `late_frames` after it.
    CHECK(r.count_frame[g] >= r.crossing_frame[g] - 1);
    CHECK(r.count_frame[g] <= r.crossing_frame[g] + late_frames);
  }
  CHECK(r.states.back() == RaceState::done);
  // IDLE, then APPROACH and TRANSIT only, then DONE: never SEEK (the target lost) or RECOVER.
  for (RaceState s : r.states) CHECK((s != RaceState::seek && s != RaceState::recover));
}

}  // namespace

TEST_CASE(
    "vision_race: at 15 and 25 m/s every gate is counted once at its crossing, with and without the map") {
  for (const double speed : {15.0, 25.0}) {
    for (const double readout : {0.0, 0.016}) {
      for (const bool map_prior : {true, false}) {
        const std::string what = std::to_string(static_cast<int>(speed)) + " m/s, " +
                                 (readout > 0.0 ? "rolling" : "global") + " shutter, " +
                                 (map_prior ? "map prior" : "no map");
        INFO(what);
        const FastPassResult r = fly_legs(speed, readout, map_prior);
        std::string lags;
        for (std::size_t g = 0; g < r.count_frame.size() && g < r.crossing_frame.size(); ++g)
          lags += " " + std::to_string(r.count_frame[g] - r.crossing_frame[g]);
        WARN(what << ": counted " << r.counted << " (frames after each crossing:" << lags
                  << "), target held on " << r.held << " of " << r.in_view << " frames in view");
        check_counted_once_each(r, 4);
        CHECK(r.in_view >= 40);
        CHECK(r.held >= 0.95 * r.in_view);
      }
    }
  }
}
