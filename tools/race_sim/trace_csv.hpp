// race_sim --trace: one CSV row per tick (time, state, true pose and velocity, the fused gate, the
// command, the simulator's pass and collision counts, what perception found), for tuning.
#pragma once

#include <fstream>
#include <string>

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

}  // namespace racetick::race_sim
