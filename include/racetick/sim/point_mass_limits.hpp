// The point-mass limits (planning/point_mass_trajectory.hpp) of a simulated vehicle: its collective
// thrust over its mass, scaled by a thrust fraction, and its drag-limited top speed (as
// sim::point_mass_bound computes it), for the time-optimal reference and the trajectory planner.
#pragma once

#include <algorithm>

#include "racetick/planning/point_mass_trajectory.hpp"
#include "racetick/sim/point_mass_bound.hpp"
#include "racetick/sim/quadrotor.hpp"

namespace racetick::sim {

/// `thrust_fraction` of the vehicle's thrust acceleration; the speed cap is the drag-limited top
/// speed at full thrust, or `speed_cap_mps` if lower; `max_tilt_rad` caps the thrust axis' tilt.
inline planning::PointMassLimits point_mass_limits(const QuadConfig& quad, double thrust_fraction = 1.0,
                                                   double speed_cap_mps = 1e9,
                                                   double max_tilt_rad = 0.5 * std::numbers::pi) {
  planning::PointMassLimits l;
  l.thrust_accel_max_mps2 = thrust_fraction * quad.max_thrust_n() / quad.mass_kg;
  Track one_gate;  // point_mass_bound's v_max does not depend on the track
  one_gate.gates.push_back(GateSpec{});
  l.speed_max_mps = std::min(speed_cap_mps, point_mass_bound(one_gate, quad).v_max_mps);
  l.max_tilt_rad = max_tilt_rad;
  return l;
}

}  // namespace racetick::sim
