// The result of one simulated race: gates passed (by the simulator and by RaceTick's state
// machine), collisions, race and lap times, the state sequence, and p50 / p99 / max latency per stage.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "racetick/core/race_state.hpp"
#include "racetick/core/stage.hpp"
#include "racetick/harness/estimate_errors.hpp"
#include "racetick/runtime/budget_monitor.hpp"

namespace racetick::harness {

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
  std::int64_t frames = 0;           ///< ticks run
  std::int64_t frames_repeated = 0;  ///< repeated camera frames the host loop dropped (not ticked)
  std::uint64_t guard_non_finite = 0;
  /// The StateEstimator's error against the truth over the race's ticks (when it estimated).
  std::optional<EstimateErrorSummary> estimate;
  /// Per stage over the race: the tick's BudgetMonitor at the end (histogram quantiles, bins 12 %
  /// wide; count 0 for a stage that never ran).
  std::array<StageStats, stage_count> latency{};

  [[nodiscard]] int count(RaceState s) const {
    return static_cast<int>(std::count(state_sequence.begin(), state_sequence.end(), s));
  }
};

}  // namespace racetick::harness
