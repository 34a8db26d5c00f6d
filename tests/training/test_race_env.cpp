// The PPO trainer's environment (tools/train_ppo/race_env.hpp): where a random track's episode
// starts. Before the first gate on its axis (the default), or, with random_track_start_probability,
// from the track's own start pose at rest, as a real course starts (the gate may face up to
// max_gate_yaw_rad off the first leg, which the on-axis start never shows the policy).
#include <cmath>

#include "support/catch.hpp"
#include "train_ppo/race_env.hpp"

using namespace racetick;
using namespace racetick::train_ppo;

namespace {

EnvConfig random_tracks_only(double track_start_probability) {
  EnvConfig e;
  e.shipped_track_probability = 0.0;
  e.start_at_gate_probability = 0.0;  // every episode starts at the first gate
  e.random.max_gate_yaw_rad = 0.7;
  e.random_track_start_probability = track_start_probability;
  return e;
}

}  // namespace

TEST_CASE("race_env: a random track starts before its first gate, on the gate's axis, by default") {
  RaceEnv env(nullptr, random_tracks_only(0.0), 5);
  const EnvConfig defaults;
  for (int episode = 0; episode < 20; ++episode) {
    env.reset();
    const sim::Track& t = env.simulator().track();
    const sim::GateSpec& g = t.gates.front();
    const Eigen::Vector3d to_drone = env.simulator().state().p_world_ned_m - g.p_world_ned_m;
    const Eigen::Vector3d axis = g.R_world_gate().col(2);
    const double along = -to_drone.dot(axis);  // how far before the gate's plane
    INFO("episode " << episode);
    CHECK(along >= defaults.start_distance_min_m - 1e-9 - defaults.start_offset_m);
    CHECK(along <= defaults.start_distance_max_m + 1e-9 + defaults.start_offset_m);
    CHECK((to_drone + along * axis).norm() <= std::sqrt(2.0) * defaults.start_offset_m + 1e-9);
    CHECK((env.simulator().state().p_world_ned_m - t.start_p_world_ned_m).norm() > 0.5);
  }
}

TEST_CASE("race_env: random_track_start_probability 1 starts every random track at its start pose, at rest") {
  RaceEnv env(nullptr, random_tracks_only(1.0), 5);
  int off_axis = 0;
  for (int episode = 0; episode < 20; ++episode) {
    env.reset();
    const sim::Track& t = env.simulator().track();
    const sim::QuadState& s = env.simulator().state();
    INFO("episode " << episode);
    CHECK((s.p_world_ned_m - t.start_p_world_ned_m).norm() < 1e-9);
    CHECK(s.v_world_ned_mps.norm() < 1e-9);
    // The first gate faces off the leg from the start by up to 0.7 rad: count the clearly oblique ones.
    const Eigen::Vector3d leg = (t.gates.front().p_world_ned_m - t.start_p_world_ned_m).normalized();
    if (leg.dot(t.gates.front().R_world_gate().col(2)) < std::cos(0.3)) ++off_axis;
  }
  CHECK(off_axis >= 3);
}

TEST_CASE("race_env: random_track_start_probability 0.5 mixes the two starts") {
  RaceEnv env(nullptr, random_tracks_only(0.5), 7);
  int at_start = 0;
  const int episodes = 40;
  for (int episode = 0; episode < episodes; ++episode) {
    env.reset();
    if ((env.simulator().state().p_world_ned_m - env.simulator().track().start_p_world_ned_m).norm() < 1e-9)
      ++at_start;
  }
  CHECK(at_start >= 10);
  CHECK(at_start <= 30);
}
