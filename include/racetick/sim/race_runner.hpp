// Closed-loop race in the simulator: the loop that feeds racetick::sim::Simulator frames and
// telemetry to a RaceTick and its guarded commands back to the simulated flight controller, and
// the result of one race (gates, collisions, lap times, state sequence, per-stage latency).
// Also truth-fed stages (detector, keypoints, fuser from the simulator's state) to tune and test
// the controllers without perception. Owned by the control area; the rest of sim/ is the simulator.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "racetick/concepts/detector.hpp"
#include "racetick/concepts/fuser.hpp"
#include "racetick/concepts/keypoint_model.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/stage.hpp"
#include "racetick/core/tick_record.hpp"
#include "racetick/estimation/igpp.hpp"
#include "racetick/estimation/samd.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/perception/color_gate_detector.hpp"
#include "racetick/perception/gate_corner_model.hpp"
#include "racetick/runtime/race_tick.hpp"
#include "racetick/sim/simulator.hpp"
#include "racetick/core/race_state.hpp"

namespace racetick::sim {

// ----------------------------------------------------------------------------------------------
// Truth-fed stages: what perfect perception and a perfect fuser would deliver. They read the
// simulator's current true state through a shared TruthSource (no rendering needed).

struct TruthSource {
  const Simulator* sim = nullptr;
  double min_depth_m = 0.3;  ///< a corner closer than this to the camera counts as not visible
};

namespace detail {
struct ProjectedGate {
  GateCorners corners;
  BBoxNorm bbox;
  bool visible = false;
};

inline ProjectedGate project_gate(const Simulator& sim, std::size_t gate_index, double min_depth_m) {
  ProjectedGate out;
  const Camera& cam = sim.config().camera;
  const Eigen::Isometry3d T_cam_world = (sim.state().T_world_body() * cam.T_body_cam).inverse();
  const Eigen::Isometry3d T_cam_gate = T_cam_world * sim.track().T_world_gate(gate_index);
  const auto model = sim.config().gate.inner_corners_gate();
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  bool all_in_front = true;
  for (std::size_t i = 0; i < model.size(); ++i) {
    const Eigen::Vector3d p = T_cam_gate * model[i];
    if (p.z() < min_depth_m) {
      all_in_front = false;
      continue;
    }
    const Eigen::Vector2d px = cam.project(p);
    const bool inside = px.x() >= 0.0 && px.y() >= 0.0 && px.x() < cam.intrinsics.width_px &&
                        px.y() < cam.intrinsics.height_px;
    out.corners.px[i] = px;
    out.corners.visible[i] = inside;
    u0 = std::min(u0, px.x());
    v0 = std::min(v0, px.y());
    u1 = std::max(u1, px.x());
    v1 = std::max(v1, px.y());
  }
  // Gates facing away (seen from behind) are not targets. A gate counts as detected with at least
  // two inner corners in the image (as a colour detector finds a gate cut by the image border);
  // the corners then carry per-corner visibility and PnP runs only on complete sets.
  const Eigen::Vector3d z_cam = T_cam_gate.linear().col(2);
  const bool facing = z_cam.dot(T_cam_gate.translation()) > 0.0;
  int in_image = 0;
  for (bool v : out.corners.visible) in_image += v ? 1 : 0;
  out.visible = all_in_front && facing && in_image >= 2;
  out.corners.confidence = out.visible ? 1.0 : 0.0;
  const double w = cam.intrinsics.width_px, h = cam.intrinsics.height_px;
  u0 = std::clamp(u0, 0.0, w);
  u1 = std::clamp(u1, 0.0, w);
  v0 = std::clamp(v0, 0.0, h);
  v1 = std::clamp(v1, 0.0, h);
  out.bbox = BBoxNorm{0.5 * (u0 + u1) / w, 0.5 * (v0 + v1) / h, (u1 - u0) / w, (v1 - v0) / h};
  return out;
}
}  // namespace detail

/// Detections of every gate with at least two inner corners in the image that faces the camera.
/// Like the colour detector they carry no gate id (-1): target selection works as in flight.
class TruthDetector {
 public:
  explicit TruthDetector(const TruthSource* source = nullptr) noexcept : source_(source) {}
  Detections detect(const ImageView&) noexcept {
    Detections d;
    if (source_ == nullptr || source_->sim == nullptr) return d;
    const Simulator& sim = *source_->sim;
    for (std::size_t g = 0; g < sim.track().gates.size(); ++g) {
      const detail::ProjectedGate pg = detail::project_gate(sim, g, source_->min_depth_m);
      if (pg.visible) d.push_back(Detection{pg.bbox, 0.95, 0, -1});
    }
    return d;
  }

 private:
  const TruthSource* source_;
};

/// Exact corners of the detected gate (the visible gate whose box matches the detection's).
class TruthKeypoints {
 public:
  explicit TruthKeypoints(const TruthSource* source = nullptr) noexcept : source_(source) {}
  std::optional<GateCorners> locate(const ImageView&, const Detection& det) noexcept {
    if (source_ == nullptr || source_->sim == nullptr) return std::nullopt;
    const Simulator& sim = *source_->sim;
    std::optional<GateCorners> best;
    double best_d = 1e-6;  // boxes come from the same projection: a match is exact
    for (std::size_t g = 0; g < sim.track().gates.size(); ++g) {
      const detail::ProjectedGate pg = detail::project_gate(sim, g, source_->min_depth_m);
      if (!pg.visible) continue;
      const double d = std::abs(pg.bbox.cx - det.bbox.cx) + std::abs(pg.bbox.cy - det.bbox.cy) +
                       std::abs(pg.bbox.w - det.bbox.w) + std::abs(pg.bbox.h - det.bbox.h);
      if (d < best_d) {
        best_d = d;
        best = pg.corners;
      }
    }
    return best;
  }

 private:
  const TruthSource* source_;
};

/// Exact relative pose of the current target from the simulator's state. The target is the gate
/// after the ones RaceTick has counted (it resets the fuser on each pass); the estimate becomes
/// valid at the first vision update after a reset, like a real fuser.
class TruthFuser {
 public:
  explicit TruthFuser(const TruthSource* source = nullptr) noexcept : source_(source) {}
  void propagate(const ImuSample&) noexcept {}
  void vision_update(const VisionMeasurement& m) noexcept {
    valid_ = true;
    prior_only_ = false;
    last_vision_t_s_ = m.t_s;
  }
  /// Map prior (RaceTick with a TrackMap): the truth is known at once; like IGPP the target counts
  /// as prior-only until vision has seen it.
  void seed_target(const Eigen::Vector3d&, const Eigen::Matrix3d&, const Eigen::Vector3d&,
                   double t_s) noexcept {
    valid_ = true;
    prior_only_ = true;
    last_vision_t_s_ = t_s;
  }
  [[nodiscard]] bool prior_only() const noexcept { return valid_ && prior_only_; }
  [[nodiscard]] FusedGate estimate(double t_s) const noexcept {
    FusedGate f;
    if (!valid_ || source_ == nullptr || source_->sim == nullptr) return f;
    const Simulator& sim = *source_->sim;
    const auto n = sim.track().gates.size();
    const std::size_t gi = static_cast<std::size_t>(passes_) % n;
    const QuadState& s = sim.state();
    const Eigen::Matrix3d R_bw = s.q_wb.toRotationMatrix().transpose();
    const Eigen::Isometry3d T_wg = sim.track().T_world_gate(gi);
    const Eigen::Vector3d d_world = T_wg.translation() - s.p_world_ned_m;
    f.valid = true;
    f.p_body_gate_m = R_bw * d_world;
    f.v_body_mps = R_bw * s.v_world_ned_mps;
    f.n_body_gate = R_bw * T_wg.linear().col(2);
    f.P_position_m2 = Eigen::Matrix3d::Identity() * 1e-4;
    const double r = d_world.norm();
    f.closing_rate_mps = r > 1e-9 ? d_world.dot(s.v_world_ned_mps) / r : 0.0;
    f.t_s = t_s;
    f.age_s = t_s - last_vision_t_s_;
    return f;
  }
  void reset() noexcept {
    ++passes_;
    valid_ = false;
    prior_only_ = false;
  }

 private:
  const TruthSource* source_;
  bool valid_ = false;
  bool prior_only_ = false;
  int passes_ = 0;
  double last_vision_t_s_ = 0.0;
};

static_assert(Detector<TruthDetector>);
static_assert(KeypointModel<TruthKeypoints>);
static_assert(Fuser<TruthFuser>);
static_assert(MapSeededFuser<TruthFuser>);

// ----------------------------------------------------------------------------------------------
// The race loop.

/// p50 / p99 / max of one stage over a race, seconds.
struct LatencySummary {
  std::size_t samples = 0;
  double p50_s = 0.0;
  double p99_s = 0.0;
  double max_s = 0.0;
};

struct RaceResult {
  int gates_total = 0;           ///< gates x laps
  int gates_passed = 0;          ///< by the simulator's geometric pass test (in race order)
  int state_machine_passes = 0;  ///< as counted by RaceTick's state machine
  int collisions = 0;
  double race_time_s = -1.0;              ///< time of the last pass (-1: not finished)
  std::vector<double> lap_times_s;        ///< per completed lap
  double lap_time_s = -1.0;               ///< race_time_s / laps when finished (-1 otherwise)
  std::vector<RaceState> state_sequence;  ///< states in order of entry, consecutive repeats removed
  bool finished = false;                  ///< all gates of all laps passed
  bool success = false;                   ///< finished, no collision, state machine agrees, reached DONE
  bool timed_out = false;
  std::int64_t frames = 0;
  std::uint64_t guard_non_finite = 0;
  std::array<LatencySummary, stage_count> latency{};

  [[nodiscard]] int count(RaceState s) const {
    return static_cast<int>(std::count(state_sequence.begin(), state_sequence.end(), s));
  }
};

struct RaceRunOptions {
  double max_time_s = 120.0;
  /// After the simulator's finish, keep ticking until DONE or this long (the state machine counts a
  /// pass a few frames after the plane is crossed).
  double after_finish_s = 2.0;
  /// VQ1 telemetry (position, velocity, altitude); false strips position and velocity (VQ2).
  bool vq1_telemetry = true;
  /// Frames for which the camera input is withheld (an empty frame: the detector does not run).
  std::function<bool(std::int64_t frame_id, const SimStep&)> blind;
  /// Called before each simulator step: disturbances (teleports, pushes) for tests.
  std::function<void(Simulator&, const SimStep&, const TickRecord&)> before_step;
  /// Called after each tick with the step that fed it and the record it produced (logging).
  std::function<void(const SimStep&, const TickRecord&)> on_tick;
};

inline LatencySummary summarise(std::vector<double>& v) {
  LatencySummary s;
  s.samples = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto pct = [&](double p) {
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
    return v[std::min(v.size() - 1, i)];
  };
  s.p50_s = pct(0.50);
  s.p99_s = pct(0.99);
  s.max_s = v.back();
  return s;
}

/// Flies one race from sim.reset() and returns its result. `tick` is any RaceTick (or a type with
/// the same tick()/gates_passed()/guard() members) whose stages may read `sim` (truth stages).
template <class TickT>
RaceResult run_race(Simulator& sim, TickT& tick, const RaceRunOptions& opt = {}) {
  RaceResult res;
  const Track& track = sim.track();
  res.gates_total = track.gate_count_total();
  const auto n_gates = static_cast<int>(track.gates.size());
  std::array<std::vector<double>, stage_count> times;
  // A 1x1 stand-in frame when the simulator does not render: detectors that read the simulator's
  // state (truth stages) still run; image detectors find nothing in it.
  static const std::array<std::uint8_t, 3> dummy_pixel{0, 0, 0};

  const SimStep* step = &sim.reset();
  double finish_t = -1.0;
  int last_lap_pass = 0;
  double last_lap_t = 0.0;
  while (true) {
    TickInput in;
    in.telemetry = step->telemetry;
    if (!opt.vq1_telemetry) {
      in.telemetry.p_world_ned_m.reset();
      in.telemetry.v_world_ned_mps.reset();
    }
    in.imu_since_last_frame = std::span<const ImuSample>(step->imu_since_last_frame);
    const bool blind = opt.blind && opt.blind(step->frame_id, *step);
    if (!blind) {
      in.frame = step->view();
      if (in.frame.empty()) {
        in.frame.data = dummy_pixel.data();
        in.frame.width_px = 1;
        in.frame.height_px = 1;
        in.frame.stride_bytes = 3;
        in.frame.frame_id = step->frame_id;
        in.frame.t_capture_s = step->t_s;
      }
    }
    const TickRecord rec = tick.tick(in);
    ++res.frames;
    if (res.state_sequence.empty()) res.state_sequence.push_back(rec.transition.from);
    if (res.state_sequence.back() != rec.state) res.state_sequence.push_back(rec.state);
    for (std::size_t s = 0; s < stage_count; ++s) {
      if (rec.times.ran[s]) times[s].push_back(rec.times.seconds[s]);
    }
    if (opt.on_tick) opt.on_tick(*step, rec);

    if (step->finished && finish_t < 0.0) finish_t = step->t_s;
    if (rec.state == RaceState::done && step->finished) break;
    if (finish_t >= 0.0 && step->t_s - finish_t > opt.after_finish_s) break;
    if (step->t_s >= opt.max_time_s) {
      res.timed_out = !step->finished;
      break;
    }
    if (opt.before_step) opt.before_step(sim, *step, rec);
    step = &sim.step(rec.command);
    // Laps from the simulator's pass count.
    if (step->gate_passed_this_step && step->gates_passed % n_gates == 0 &&
        step->gates_passed > last_lap_pass) {
      res.lap_times_s.push_back(step->t_s - last_lap_t);
      last_lap_t = step->t_s;
      last_lap_pass = step->gates_passed;
    }
  }
  res.gates_passed = step->gates_passed;
  res.collisions = step->collisions;
  res.state_machine_passes = tick.gates_passed();
  res.finished = step->finished;
  if (res.finished) {
    res.race_time_s = step->finish_time_s;
    res.lap_time_s = step->finish_time_s / std::max(1, track.laps);
  }
  res.guard_non_finite = tick.guard().stats().non_finite;
  res.success = res.finished && res.collisions == 0 && res.state_machine_passes == res.gates_total &&
                !res.state_sequence.empty() && res.state_sequence.back() == RaceState::done;
  for (std::size_t s = 0; s < stage_count; ++s) res.latency[s] = summarise(times[s]);
  return res;
}

/// A point-mass lower bound on the race time. The path length L runs from the start through every
/// gate centre in race order, lap after lap (a straight line between centres is the shortest path
/// that passes them; flying the gates square on is longer). The vehicle may use all its thrust: with
/// the vertical component holding its weight, the horizontal acceleration is at most
/// a_max = g sqrt(TWR^2 - 1); v_max is where body drag D1 v + D3 v^3 (forward axis) equals m a_max.
/// From rest, t >= L / v_max + v_max / (2 a_max) (accelerate once, never brake), or
/// 2 sqrt(L / a_max) when L is too short to reach v_max.
struct PointMassBound {
  double path_length_m = 0.0;
  double a_max_mps2 = 0.0;
  double v_max_mps = 0.0;
  double t_min_s = 0.0;
};

inline PointMassBound point_mass_bound(const Track& track, const QuadParams& quad) {
  PointMassBound b;
  Eigen::Vector3d p = track.start_p_world_ned_m;
  for (int lap = 0; lap < track.laps; ++lap) {
    for (const GateSpec& g : track.gates) {
      b.path_length_m += (g.p_world_ned_m - p).norm();
      p = g.p_world_ned_m;
    }
  }
  const double twr = quad.thrust_to_weight();
  b.a_max_mps2 = gravity_mps2 * std::sqrt(std::max(0.0, twr * twr - 1.0));
  const double f = quad.mass_kg * b.a_max_mps2;
  const double d1 = quad.drag_linear.x(), d3 = quad.drag_cubic.x();
  double lo = 0.0, hi = 1000.0;  // drag is increasing in v: bisection for D1 v + D3 v^3 = f
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (d1 * mid + d3 * mid * mid * mid < f ? lo : hi) = mid;
  }
  b.v_max_mps = lo;
  const double d_acc = b.v_max_mps * b.v_max_mps / (2.0 * b.a_max_mps2);
  b.t_min_s = b.path_length_m >= d_acc ? b.path_length_m / b.v_max_mps + b.v_max_mps / (2.0 * b.a_max_mps2)
                                       : 2.0 * std::sqrt(b.path_length_m / b.a_max_mps2);
  return b;
}

/// The RaceTick configuration matching a simulator: camera, gate, limits, hover throttle, gate count,
/// and (with_map) the track as the map prior of each next gate.
inline RaceTickConfig race_tick_config_for(const Simulator& sim, bool with_map = true) {
  RaceTickConfig c;
  c.camera = sim.config().camera;
  c.gate = sim.config().gate;
  c.limits = sim.config().limits;
  c.behaviours.hover_throttle = sim.hover_throttle();
  // SEEK: the next gate is often behind after a pass (split-S): brake level and turn briskly rather
  // than drift forward away from it (the behaviour's defaults are for a gate lost ahead).
  c.behaviours.seek_pitch = 0.0;
  c.behaviours.seek_yaw = 0.4;
  c.state.gate_count = sim.track().gate_count_total();
  if (with_map) c.track_map = sim.track();
  return c;
}

/// The whole race loop on rendered frames: colour detector -> corner model -> square PnP -> SAMD ->
/// IGPP -> state machine -> the given controller (-> the simulator's flight controller).
template <class ControllerT, class LoggerT = NullLogger>
using VisionRaceTick = RaceTick<ColorGateDetector, GateCornerModel, SquarePnpSolver, IgppFuser, ControllerT,
                                SamdDepthRefiner, LoggerT>;

/// Truth-fed RaceTick: perfect detections and corners and a fuser that reads the simulator's state
/// (the PnP still runs on the exact corners), with the given controller. For tuning and tests of
/// the controllers and the state machine without perception. LoggerT: see sim/race_log.hpp.
template <class ControllerT, class PoseSolverT = SquarePnpSolver, class LoggerT = NullLogger>
using TruthRaceTick =
    RaceTick<TruthDetector, TruthKeypoints, PoseSolverT, TruthFuser, ControllerT, NullDepthRefiner, LoggerT>;

}  // namespace racetick::sim
