// race_sim --trace: one CSV row per tick (time, state, true pose and velocity, the fused gate, the
// command, the simulator's pass and collision counts, what perception found), for tuning.
#pragma once

#include <fstream>
#include <string>

#include "racetick/control/trajectory_pilot.hpp"
#include "racetick/core/tick_record.hpp"
#include "racetick/sim/simulator.hpp"

namespace racetick::race_sim {

class TraceCsv {
 public:
  /// An empty path writes nothing.
  /// with_estimate: the estimator's position, velocity and errors against the truth as extra columns.
  explicit TraceCsv(const std::string& path, bool with_estimate = false);
  void write(const sim::SimStep& step, const TickRecord& record);

 private:
  std::ofstream out_;
  bool with_estimate_ = false;
};

/// race_sim --trace with the trajectory pilot: PATH.pilot.csv, one row per tick of what the pilot
/// planned and tracked (TrajectoryPilotDebug): fallback, reanchored, the target gate, the plan's
/// time through its horizon and speed through the first gate, the reference (anchor) position and
/// velocity, the reference and commanded accelerations (world NED). Where a lap's time goes: a plan
/// time that jumps between two frames of one target, or reanchors, is a cost the plan did not show.
class PilotTraceCsv {
 public:
  explicit PilotTraceCsv(const std::string& trace_path);
  void write(double t_s, const TrajectoryPilotDebug& debug);

 private:
  std::ofstream out_;
};

}  // namespace racetick::race_sim
