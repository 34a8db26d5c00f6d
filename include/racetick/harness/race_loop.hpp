// The closed-loop race: feeds a racetick::sim::Simulator's frames, telemetry and IMU samples to a
// RaceTick and its guarded commands back to the simulated flight controller, until the race is
// finished (and the state machine reached DONE), timed out or given up, and returns its RaceResult.
// A repeated camera frame (the image of the last ticked one) is dropped and counted, as a host does:
// the previous command holds and its IMU samples go with the next new frame. With an estimating
// StateEstimator the estimate's error against the truth is recorded per tick (RaceResult::estimate).
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "racetick/core/image_view.hpp"
#include "racetick/core/race_state.hpp"
#include "racetick/core/stage.hpp"
#include "racetick/core/tick_record.hpp"
#include "racetick/harness/estimate_errors.hpp"
#include "racetick/harness/race_result.hpp"
#include "racetick/runtime/race_tick.hpp"
#include "racetick/sim/simulator.hpp"

namespace racetick::harness {

struct RaceRunOptions {
  double max_time_s = 120.0;
  /// After the simulator's finish, keep ticking until DONE or this long (the state machine counts a
  /// pass a few frames after the plane is crossed).
  double after_finish_s = 2.0;
  /// Keep the telemetry's position and velocity; false strips them (the simulator's own
  /// TelemetryProfile::vq2 strips them too, with attitude and altitude).
  bool vq1_telemetry = true;
  /// Frames for which the camera input is withheld (an empty frame: the detector does not run).
  std::function<bool(std::int64_t frame_id, const sim::SimStep&)> blind;
  /// Called before each simulator step: disturbances (teleports, pushes) for tests.
  std::function<void(sim::Simulator&, const sim::SimStep&, const TickRecord&)> before_step;
  /// Called after each tick with the step that fed it and the record it produced (logging).
  std::function<void(const sim::SimStep&, const TickRecord&)> on_tick;
  /// Faults for tests. Frames the host loses before the library sees them (never the first): no
  /// tick, the previous command is held for that step, and the lost frame's IMU samples go with
  /// the next tick.
  std::function<bool(std::int64_t frame_id, const sim::SimStep&)> drop;
  /// Called with each tick's input just before the tick (IMU dropouts, frozen frames, telemetry).
  std::function<void(const sim::SimStep&, TickInput&)> alter_input;
};

/// Flies one race from sim.reset() and returns its result. `tick` is any RaceTick (or a type with
/// the same tick()/gates_passed()/guard() members) whose stages may read `sim` (truth stages).
template <class TickT>
RaceResult run_race(sim::Simulator& sim, TickT& tick, const RaceRunOptions& opt = {}) {
  RaceResult res;
  const sim::Track& track = sim.track();
  res.gates_total = track.gate_count_total();
  const auto n_gates = static_cast<int>(track.gates.size());
  tick.budget_monitor().reset();  // the race's latency figures are this race's ticks alone
  // A 1x1 stand-in frame when the simulator does not render: detectors that read the simulator's
  // state (truth stages) still run; image detectors find nothing in it.
  static const std::array<std::uint8_t, 3> dummy_pixel{0, 0, 0};

  const sim::SimStep* step = &sim.reset();
  double finish_t = -1.0;
  int last_lap_pass = 0;
  double last_lap_t = 0.0;
  std::vector<ImuSample> carried_imu;  // the IMU samples of dropped frames, for the next tick
  TickRecord rec;                      // the last tick's (a dropped frame holds its command)
  std::int64_t last_image_id = -1;
  EstimateErrorLog estimate_errors;
  while (true) {
    const bool repeated = res.frames > 0 && step->image_frame_id == last_image_id;
    if (repeated) ++res.frames_repeated;
    if (repeated || (res.frames > 0 && opt.drop && opt.drop(step->frame_id, *step))) {
      carried_imu.insert(carried_imu.end(), step->imu_since_last_frame.begin(),
                         step->imu_since_last_frame.end());
    } else {
      TickInput in;
      in.telemetry = step->telemetry;
      if (!opt.vq1_telemetry) {
        in.telemetry.p_world_ned_m.reset();
        in.telemetry.v_world_ned_mps.reset();
      }
      in.imu_since_last_frame = std::span<const ImuSample>(step->imu_since_last_frame);
      if (!carried_imu.empty()) {
        carried_imu.insert(carried_imu.end(), step->imu_since_last_frame.begin(),
                           step->imu_since_last_frame.end());
        in.imu_since_last_frame = std::span<const ImuSample>(carried_imu);
      }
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
      if (opt.alter_input) opt.alter_input(*step, in);
      // A logger that records the tick's IMU samples gets the ones the tick is given (with a dropped
      // frame's, or as alter_input left them), not only the simulator step's.
      if constexpr (requires { tick.logger().set_tick_imu(in.imu_since_last_frame); })
        tick.logger().set_tick_imu(in.imu_since_last_frame);
      rec = tick.tick(in);
      carried_imu.clear();
      last_image_id = step->image_frame_id;
      if (rec.drone.estimated) estimate_errors.add(estimate_error(rec.drone, step->state));
      ++res.frames;
      if (res.state_sequence.empty()) res.state_sequence.push_back(rec.transition.from);
      if (res.state_sequence.back() != rec.state) res.state_sequence.push_back(rec.state);
      if (opt.on_tick) opt.on_tick(*step, rec);
    }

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
  if (!estimate_errors.empty()) res.estimate = estimate_errors.summary();
  res.success = res.finished && res.collisions == 0 && res.state_machine_passes == res.gates_total &&
                !res.state_sequence.empty() && res.state_sequence.back() == RaceState::done;
  for (std::size_t s = 0; s < stage_count; ++s)
    res.latency[s] = tick.budget_monitor().stats(static_cast<Stage>(s));
  return res;
}

}  // namespace racetick::harness
