// The time-optimal point-mass reference of a track: GateSequencePlanner over the whole race (every
// gate of every lap) from the start at rest, with many descent iterations. It is the minimum time
// the descent finds for a point mass within the limits (thrust ball shared out as a per-axis box,
// tilt cap, per-axis speed cap) passing each gate's opening inside a margin: much tighter than
// sim::point_mass_bound (which ignores turns and gate orientation), but a local optimum of a
// non-convex problem, so a reference to judge lap times against, not a proof of a bound.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "racetick/core/track_map.hpp"
#include "racetick/planning/gate_sequence_planner.hpp"

namespace racetick::planning {

/// At most this many gate passes (gates x laps) are planned; the rest of a longer race is ignored.
inline constexpr std::size_t reference_max_gates = 64;

struct MinTimeReference {
  double race_time_s = 0.0;
  double lap_time_s = 0.0;     ///< race_time_s / laps
  int gates = 0;               ///< gate passes planned
  double max_speed_mps = 0.0;  ///< fastest |v| at a passing point
  bool complete = false;       ///< every gate of every lap was planned (not truncated)
};

/// The reference of `track` under `limits` (cold start, `iterations` descent iterations).
inline MinTimeReference min_time_reference(const TrackMap& track, const PointMassLimits& limits,
                                           PlannerConfig config = {}, int iterations = 400) {
  std::vector<GateOpening> gates;
  openings_of(track, track.laps, [&](const GateOpening& g) { gates.push_back(g); });
  auto planner = std::make_unique<GateSequencePlanner<reference_max_gates>>(config, limits);
  const Eigen::Vector3d v0 = Eigen::Vector3d::Zero();
  planner->plan(track.start_p_world_ned_m, v0, gates, iterations);
  MinTimeReference r;
  r.race_time_s = planner->total_time_s();
  r.lap_time_s = r.race_time_s / std::max(1, track.laps);
  r.gates = static_cast<int>(planner->gate_count());
  r.complete = planner->gate_count() == gates.size();
  for (std::size_t i = 0; i < planner->gate_count(); ++i)
    r.max_speed_mps = std::max(r.max_speed_mps, planner->passing_velocity(i).norm());
  return r;
}

}  // namespace racetick::planning
