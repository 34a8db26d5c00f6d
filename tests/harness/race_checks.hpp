// Test support for closed-loop races (tests/harness): the shipped PID pilot config for a simulator, a
// one-line description of a result, the clean state sequence, and the disturbances the race tests provoke.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "racetick/control/pid_pilot.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/sim/simulator.hpp"
#include "support/catch.hpp"

namespace racetick::test {

/// data/config/pid_pilot.json with the simulated airframe's hover throttle.
inline PidPilotConfig shipped_pid_config(const sim::Simulator& simulator) {
  PidPilotConfig c = PidPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json");
  c.hover_throttle = simulator.hover_throttle();
  return c;
}

inline std::string track_file(const std::string& name) {
  return std::string(RACETICK_DATA_DIR) + "/tracks/" + name + ".json";
}

/// The VQ2 host: rendered frames (vq1 look), accelerometer and gyro only at 55 Hz (no attitude,
/// position, velocity or altitude), 5 % of frames delivered twice.
inline sim::SimConfig vq2_host_config(std::uint64_t seed) {
  sim::SimConfig sc;
  sc.seed = seed;
  sc.render_frames = true;
  sc.render.look = sim::Look::vq1;
  sc.telemetry = sim::TelemetryProfile::vq2;
  sc.imu_rate_hz = 55.0;
  sc.repeated_frame_probability = 0.05;
  return sc;
}

inline std::string describe(const harness::RaceResult& r) {
  std::string s = "gates " + std::to_string(r.gates_passed) + "/" + std::to_string(r.gates_total) +
                  " (state machine " + std::to_string(r.state_machine_passes) + "), collisions " +
                  std::to_string(r.collisions) + ", race " + std::to_string(r.race_time_s) + " s, states:";
  for (RaceState st : r.state_sequence) s += std::string(" ") + to_string(st);
  return s;
}

/// IDLE, then (APPROACH TRANSIT) once per gate, then DONE.
inline bool is_clean_sequence(const std::vector<RaceState>& seq, int gates) {
  std::vector<RaceState> expected{RaceState::idle};
  for (int g = 0; g < gates; ++g) {
    expected.push_back(RaceState::approach);
    expected.push_back(RaceState::transit);
  }
  expected.push_back(RaceState::done);
  return seq == expected;
}

/// 0.3 s after the second gate, throws the drone at the ground (8 m/s down): a real contact.
/// `pushed` tells the test it happened.
inline void crash_after_second_gate(harness::RaceRunOptions& opt, bool& pushed) {
  auto second_pass_t = std::make_shared<double>(-1.0);
  opt.before_step = [second_pass_t, &pushed](sim::Simulator& s, const sim::SimStep& step, const TickRecord&) {
    if (*second_pass_t < 0.0 && step.gates_passed >= 2) *second_pass_t = step.t_s;
    if (!pushed && *second_pass_t >= 0.0 && step.t_s > *second_pass_t + 0.3) {
      sim::QuadState q = s.state();
      q.v_world_ned_mps.z() = 8.0;
      s.set_state(q);
      pushed = true;
    }
  };
}

/// Blinds the camera from `from_s` to `to_s` after the first gate pass (no frame to the tick).
inline void blind_after_first_pass(harness::RaceRunOptions& opt, double from_s, double to_s) {
  auto first_pass_t = std::make_shared<double>(-1.0);
  opt.blind = [first_pass_t, from_s, to_s](std::int64_t, const sim::SimStep& s) {
    if (*first_pass_t < 0.0 && s.gates_passed >= 1) *first_pass_t = s.t_s;
    return *first_pass_t >= 0.0 && s.t_s > *first_pass_t + from_s && s.t_s < *first_pass_t + to_s;
  };
}

/// SEEK was entered and left for APPROACH (reacquisition).
inline void check_seek_then_approach(const harness::RaceResult& r) {
  CHECK(r.count(RaceState::seek) >= 1);
  const auto it = std::find(r.state_sequence.begin(), r.state_sequence.end(), RaceState::seek);
  REQUIRE(it != r.state_sequence.end());
  REQUIRE(it + 1 != r.state_sequence.end());
  CHECK(*(it + 1) == RaceState::approach);
}

/// What crash_after_second_gate must lead to: a collision, RECOVER, then more gates (TRANSIT after the
/// first RECOVER) to the finish, every gate counted by the state machine, DONE at the end.
inline void check_recovered_to_finish(const harness::RaceResult& r, bool pushed) {
  INFO(describe(r));
  REQUIRE(pushed);
  CHECK(r.collisions >= 1);
  CHECK(r.count(RaceState::recover) >= 1);
  const auto it = std::find(r.state_sequence.begin(), r.state_sequence.end(), RaceState::recover);
  CHECK(std::find(it, r.state_sequence.end(), RaceState::transit) != r.state_sequence.end());
  CHECK(r.finished);
  CHECK(r.state_machine_passes == r.gates_total);
  CHECK(r.state_sequence.back() == RaceState::done);
}

}  // namespace racetick::test
