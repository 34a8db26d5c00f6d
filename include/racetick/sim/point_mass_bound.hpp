// A point-mass lower bound on the race time of a track for a vehicle: how fast any pilot could fly
// it at best, to judge lap times against.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "racetick/sim/quadrotor.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::sim {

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

inline PointMassBound point_mass_bound(const Track& track, const QuadConfig& quad) {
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

}  // namespace racetick::sim
