// Random race tracks for PPO training: a chain of gates, each a random distance on from the previous
// one along a heading that turns by a random angle (up to max_turn_rad, the curriculum's knob), at a
// random height in [min_height_m, max_height_m], facing along the chain with a random yaw error.
// Deterministic for an Rng state. One gate and zero turn is the trainer's "gate" task.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "racetick/sim/random.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::train_ppo {

struct RandomTrackConfig {
  int gates = 4;
  double min_spacing_m = 6.0, max_spacing_m = 12.0;
  double max_turn_rad = 0.8;      ///< heading change between consecutive legs, uniform in +-this
  double max_gate_yaw_rad = 0.2;  ///< gate facing error against its leg, uniform in +-this
  double min_height_m = 1.2, max_height_m = 6.5;
  double max_climb_m = 2.5;  ///< height change per leg, uniform in +-this (then clamped)
};

template <class V>
void fields(V& v, RandomTrackConfig& c) {
  v.field("gates", c.gates, 1, 64);
  v.field("min_spacing_m", c.min_spacing_m, 1.0, 100.0);
  v.field("max_spacing_m", c.max_spacing_m, 1.0, 100.0);
  v.field("max_turn_rad", c.max_turn_rad, 0.0, 3.2);
  v.field("max_gate_yaw_rad", c.max_gate_yaw_rad, 0.0, 1.6);
  v.field("min_height_m", c.min_height_m, 0.5, 50.0);
  v.field("max_height_m", c.max_height_m, 0.5, 50.0);
  v.field("max_climb_m", c.max_climb_m, 0.0, 10.0);
}

inline sim::Track random_track(const RandomTrackConfig& c, sim::Rng& rng) {
  sim::Track t;
  t.name = "random";
  t.laps = 1;
  double heading = rng.uniform(-std::numbers::pi, std::numbers::pi);
  double height = rng.uniform(c.min_height_m, c.max_height_m);
  Eigen::Vector3d p(0.0, 0.0, -height);
  t.start_p_world_ned_m = p;
  t.start_yaw_rad = heading;
  for (int i = 0; i < c.gates; ++i) {
    if (i > 0) heading += rng.uniform(-c.max_turn_rad, c.max_turn_rad);
    const double d = rng.uniform(c.min_spacing_m, c.max_spacing_m);
    height = std::clamp(height + rng.uniform(-c.max_climb_m, c.max_climb_m), c.min_height_m, c.max_height_m);
    p = Eigen::Vector3d(p.x() + d * std::cos(heading), p.y() + d * std::sin(heading), -height);
    sim::GateSpec g;
    g.id = i;
    g.p_world_ned_m = p;
    g.yaw_rad = heading + rng.uniform(-c.max_gate_yaw_rad, c.max_gate_yaw_rad);
    t.gates.push_back(g);
  }
  return t;
}

}  // namespace racetick::train_ppo
