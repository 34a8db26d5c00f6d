// What race_sim prints: one line per race, the state sequence and per-stage latency of the first,
// the run log's counters (with a loud warning for anything not written) and, over several seeds,
// the success rate and median lap time against the point-mass bound.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "racetick/control/trajectory_pilot.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/log/async_logger.hpp"
#include "racetick/sim/point_mass_bound.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::race_sim {

struct Options;

/// What the run log of the first race did (printed after the race).
struct LogReport {
  bool written = false;
  std::string dir;
  std::string error;                   ///< why the log could not be opened (the race flew without it)
  std::int64_t ticks = 0;              ///< ticks the race ran
  std::uint64_t ticks_rejected = 0;    ///< RaceTick::log_rejections (submit returned false)
  std::uint64_t extras_truncated = 0;  ///< ticks whose truth did not fit (never expected)
  double waited_s = 0.0;               ///< simulated time paused for the logger to catch up
  double shutdown_s = 0.0;
  LogCounters counters;
};

void print_result(const harness::RaceResult& r, std::uint64_t seed);
void print_states(const harness::RaceResult& r);
void print_latency(const harness::RaceResult& r);
/// Returns whether the log is complete (every tick a line, every frame written).
bool print_log_report(const LogReport& r);
/// `lap_times_s`: of the successful races.
/// Also prints, on a line of its own, the time-optimal point-mass reference of the track for `quad`
/// (planning/min_time_reference.hpp) and the median lap's ratio to it; with `pilot` (the trajectory
/// pilot's config, its vehicle that of `quad`), on the same line, the same planner over the whole
/// race under the pilot's own limits and margins: the lap it would fly if it tracked its plan
/// perfectly, so the ratio splits the lap time into what the limits cost and what tracking costs.
void print_seeds_summary(const Options& o, const sim::Track& track, int successes,
                         std::vector<double> lap_times_s, const sim::QuadConfig& quad = {},
                         const TrajectoryPilotConfig* pilot = nullptr);

}  // namespace racetick::race_sim
