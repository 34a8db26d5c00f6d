// The RaceTick pipelines a simulated race flies, and the RaceTick configuration that matches a
// simulator. VisionRaceTick is the whole vision loop on rendered frames; TruthRaceTick replaces
// perception and fusion by the truth-fed stages (harness/truth_stages.hpp).
#pragma once

#include "racetick/control/trajectory_pilot.hpp"
#include "racetick/core/stage.hpp"
#include "racetick/estimation/eskf_estimator.hpp"
#include "racetick/estimation/igpp.hpp"
#include "racetick/estimation/samd.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/harness/truth_stages.hpp"
#include "racetick/perception/color_gate_detector.hpp"
#include "racetick/perception/dnn/gate_net.hpp"
#include "racetick/perception/gate_corner_model.hpp"
#include "racetick/runtime/race_tick.hpp"
#include "racetick/sim/simulator.hpp"

namespace racetick::harness {

/// The RaceTick configuration matching a simulator: camera, gate, limits, hover throttle, gate count,
/// and (with_map) the track as the map prior of each next gate.
inline RaceTickConfig race_tick_config_for(const sim::Simulator& sim, bool with_map = true) {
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

/// The colour corner model for a RaceTick's camera and gate (the camera the library is told: its
/// distortion is undone before the side lines are fitted, and the parallax model projects with it).
inline GateCornerModelConfig corner_model_config_for(const RaceTickConfig& c) {
  GateCornerModelConfig m;
  m.camera = c.camera;
  m.gate = c.gate;
  return m;
}

/// A race flown by the trajectory pilot (rate mode): the state machine's attitude-excursion RECOVER
/// moves from angle mode's 80 deg to the pilot's own limit (TrajectoryPilotConfig::excursion_tilt_rad).
inline void fit_to_trajectory_pilot(RaceTickConfig& c, const TrajectoryPilotConfig& pilot) noexcept {
  c.state.crash_tilt_rad = pilot.excursion_tilt_rad;
}

/// The state estimator of an IMU-only (vq2) race in `sim`: the vehicle's drag over its mass, the
/// IMU's noise, and the track as the map (a race without a map has no position fixes).
inline EskfConfig eskf_config_for(const sim::Simulator& sim) {
  EskfConfig c;
  const sim::QuadConfig& q = sim.config().quad;
  // The body drag is per axis; the filter's model is one horizontal coefficient (x and y alike).
  c.drag_linear_per_s = 0.5 * (q.drag_linear.x() + q.drag_linear.y()) / q.mass_kg;
  c.drag_cubic_s_per_m2 = 0.5 * (q.drag_cubic.x() + q.drag_cubic.y()) / q.mass_kg;
  const GateModel& g = sim.config().gate;
  c.outer_frame_ratio = g.outer_size_m / g.inner_size_m;
  return c;
}

/// The whole race loop on rendered frames: colour detector -> corner model -> square PnP -> SAMD ->
/// IGPP -> state machine -> the given controller (-> the simulator's flight controller).
template <class ControllerT, class LoggerT = NullLogger, class EstimatorT = PassThroughEstimator>
using VisionRaceTick = RaceTick<ColorGateDetector, GateCornerModel, SquarePnpSolver, IgppFuser, ControllerT,
                                SamdDepthRefiner, LoggerT, ContinuitySelector, EstimatorT>;

/// The same loop with the learned perception: GateNet boxes and corners (one forward pass per frame,
/// perception/dnn/gate_net.hpp) instead of the colour detector and corner model.
template <class ControllerT, class LoggerT = NullLogger, class EstimatorT = PassThroughEstimator>
using LearnedRaceTick = RaceTick<dnn::GateNetDetector, dnn::GateNetKeypoints, SquarePnpSolver, IgppFuser,
                                 ControllerT, SamdDepthRefiner, LoggerT, ContinuitySelector, EstimatorT>;

/// Truth-fed RaceTick: perfect detections and corners and a fuser that reads the simulator's state
/// (the PnP still runs on the exact corners), with the given controller. For tuning and tests of
/// the controllers and the state machine without perception. LoggerT: see harness/sim_race_logger.hpp.
template <class ControllerT, class PoseSolverT = SquarePnpSolver, class LoggerT = NullLogger,
          class EstimatorT = PassThroughEstimator>
using TruthRaceTick = RaceTick<TruthDetector, TruthKeypoints, PoseSolverT, TruthFuser, ControllerT,
                               NullDepthRefiner, LoggerT, ContinuitySelector, EstimatorT>;

}  // namespace racetick::harness
