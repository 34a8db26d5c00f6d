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
  explicit TraceCsv(const std::string& path);
  void write(const sim::SimStep& step, const TickRecord& record);

 private:
  std::ofstream out_;
};

}  // namespace racetick::race_sim
