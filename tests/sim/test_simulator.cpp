#include <cmath>
#include <numbers>
#include <string>

#include "racetick/sim/simulator.hpp"
#include "support/catch.hpp"

using racetick::Command;
using racetick::CommandMode;
using namespace racetick::sim;

namespace {
// One gate 10 m north of the origin at 3 m height, facing north.
Track one_gate() {
  Track t;
  t.name = "one_gate";
  t.gates.push_back(GateSpec{5, Eigen::Vector3d(10.0, 0.0, -3.0), 0.0, 0.0, 0.0});
  t.gates.push_back(GateSpec{6, Eigen::Vector3d(25.0, 0.0, -3.0), 0.0, 0.0, 0.0});
  t.start_p_world_ned_m = Eigen::Vector3d(0.0, 0.0, -3.0);
  return t;
}

SimConfig dynamics_only() {
  SimConfig c;
  c.render_frames = false;
  return c;
}

// Puts the quad at p moving with v (level, hovering motors) and coasts for `frames` frames.
void coast(Simulator& sim, const Eigen::Vector3d& p, const Eigen::Vector3d& v, int frames, int& passes,
           int& collided_steps) {
  QuadState s = sim.state();
  s.p_world_ned_m = p;
  s.v_world_ned_mps = v;
  s.q_wb = Eigen::Quaterniond::Identity();
  s.omega_frd_radps.setZero();
  sim.set_state(s);
  const Command hover{sim.hover_throttle(), 0.0, 0.0, 0.0, CommandMode::angle};
  for (int k = 0; k < frames; ++k) {
    const SimStep& st = sim.step(hover);
    passes += st.gate_passed_this_step ? 1 : 0;
    collided_steps += st.collided_this_step ? 1 : 0;
    if (st.collided_this_step) CHECK(st.telemetry.collision);
  }
}
}  // namespace

TEST_CASE("sphere-box contact: normal, depth, and the inside case") {
  const Eigen::Vector3d half(1.0, 0.5, 0.2);
  auto c = sphere_box_contact(Eigen::Vector3d(0, 0, 0.3), 0.12, Eigen::Vector3d::Zero(), half);
  CHECK(c.touching);
  CHECK((c.normal - Eigen::Vector3d(0, 0, 1)).norm() < 1e-12);
  CHECK(c.penetration_m == Approx(0.02));
  c = sphere_box_contact(Eigen::Vector3d(0, 0, 0.33), 0.12, Eigen::Vector3d::Zero(), half);
  CHECK_FALSE(c.touching);
  c = sphere_box_contact(Eigen::Vector3d(0.9, 0.0, 0.0), 0.12, Eigen::Vector3d::Zero(), half);  // inside
  CHECK(c.touching);
  CHECK(c.normal.x() == Approx(1.0));  // least room to a face is along x (0.1 m)
  CHECK(c.penetration_m == Approx(0.22));
}

TEST_CASE("a clean pass through the opening counts the gate once, in order") {
  Simulator sim(dynamics_only(), one_gate());
  int passes = 0, collided = 0;
  coast(sim, Eigen::Vector3d(8.0, 0.2, -3.1), Eigen::Vector3d(6.0, 0.0, 0.0), 30, passes, collided);
  CHECK(passes == 1);
  CHECK(collided == 0);
  CHECK(sim.last().gates_passed == 1);
  CHECK(sim.last().next_gate_index == 1);
  CHECK_FALSE(sim.last().finished);
  CHECK(sim.last().collisions == 0);
}

TEST_CASE("passing the second gate first does not count, then then gate 0 then gate 1 finishes") {
  Simulator sim(dynamics_only(), one_gate());
  int passes = 0, collided = 0;
  coast(sim, Eigen::Vector3d(23.0, 0.0, -3.0), Eigen::Vector3d(6.0, 0.0, 0.0), 20, passes, collided);
  CHECK(passes == 0);  // out of order
  coast(sim, Eigen::Vector3d(9.0, 0.0, -3.0), Eigen::Vector3d(6.0, 0.0, 0.0), 20, passes, collided);
  CHECK(passes == 1);
  CHECK(sim.last().gates_passed == 1);
  coast(sim, Eigen::Vector3d(24.0, 0.0, -3.0), Eigen::Vector3d(6.0, 0.0, 0.0), 20, passes, collided);
  CHECK(sim.last().gates_passed == 2);
  CHECK(sim.last().finished);
  CHECK(sim.last().finish_time_s > 0.0);
}

TEST_CASE("a pass outside the opening or backwards does not count") {
  Simulator sim(dynamics_only(), one_gate());
  int passes = 0, collided = 0;
  // 2 m to the side: outside the opening and clear of the frame (outer half-size 1.35 m + radius).
  coast(sim, Eigen::Vector3d(8.0, 2.0, -3.0), Eigen::Vector3d(6.0, 0.0, 0.0), 20, passes, collided);
  CHECK(passes == 0);
  CHECK(collided == 0);
  // Backwards through the opening.
  coast(sim, Eigen::Vector3d(12.0, 0.0, -3.0), Eigen::Vector3d(-6.0, 0.0, 0.0), 20, passes, collided);
  CHECK(passes == 0);
  CHECK(sim.last().gates_passed == 0);
}

TEST_CASE("flying into a gate bar is a collision: detected, counted once, bounced back") {
  Simulator sim(dynamics_only(), one_gate());
  int passes = 0, collided = 0;
  // Aim at the top bar (1.05 m above the centre).
  coast(sim, Eigen::Vector3d(8.5, 0.0, -4.05), Eigen::Vector3d(5.0, 0.0, 0.0), 10, passes, collided);
  CHECK(collided == 1);
  CHECK(sim.last().collisions == 1);
  CHECK(passes == 0);
  CHECK(sim.state().v_world_ned_mps.x() < 0.0);        // bounced
  CHECK(sim.state().p_world_ned_m.x() < 10.0 - 0.13);  // did not go through the bar
}

TEST_CASE("hitting the ground is a collision and the drone comes to rest on it") {
  SimConfig cfg = dynamics_only();
  cfg.start_hovering = false;  // motors idle: it drops from 3 m
  Simulator sim(cfg, one_gate());
  int ground_hits = 0;
  for (int k = 0; k < 90; ++k) {
    const SimStep& s = sim.step(Command{0.0, 0.0, 0.0, 0.0, CommandMode::angle});
    ground_hits += s.collided_this_step ? 1 : 0;
  }
  CHECK(ground_hits == 1);
  CHECK(sim.last().collisions == 1);
  CHECK(sim.state().p_world_ned_m.z() == Approx(-cfg.quad.collision_radius_m).margin(0.01));
  CHECK(sim.state().v_world_ned_mps.norm() < 0.05);
  // Resting: the accelerometer reads about -g again (the contact force holds it up).
  CHECK(sim.state().specific_force_frd_mps2.z() == Approx(-racetick::gravity_mps2).margin(0.3));
}

TEST_CASE("lockstep: one camera period per step, frame ids and times advance") {
  SimConfig cfg;
  Simulator sim(cfg, one_gate());
  const SimStep& s0 = sim.reset();
  CHECK(s0.frame_id == 0);
  CHECK(s0.t_s == 0.0);
  CHECK(s0.frame_bgr.cols == 640);
  const Command hover{sim.hover_throttle(), 0.0, 0.0, 0.0, CommandMode::angle};
  for (int k = 1; k <= 10; ++k) {
    const SimStep& s = sim.step(hover);
    CHECK(s.frame_id == k);
    CHECK(s.t_s == Approx(k / 30.0));
    const racetick::ImageView v = s.view();
    CHECK_FALSE(v.empty());
    CHECK(v.frame_id == k);
    CHECK(v.t_capture_s == s.t_s);
    CHECK(s.telemetry.p_world_ned_m.has_value());
    CHECK(s.telemetry.v_world_ned_mps.has_value());
  }
  // The gate ahead is in the frame truth.
  REQUIRE_FALSE(sim.last().truth.gates.empty());
  CHECK(sim.last().truth.gates[0].gate_id == 5);
}

TEST_CASE("command latency delays the response") {
  auto roll_after = [](double latency, int frames) {
    SimConfig cfg = dynamics_only();
    cfg.command_latency_s = latency;
    Simulator sim(cfg, one_gate());
    for (int k = 0; k < frames; ++k)
      sim.step(Command{sim.hover_throttle(), 0.6, 0.0, 0.0, CommandMode::angle});
    const Eigen::Matrix3d R = sim.state().q_wb.toRotationMatrix();
    return std::atan2(R(2, 1), R(2, 2));
  };
  CHECK(roll_after(0.0, 3) > 0.2);
  CHECK(std::abs(roll_after(0.1, 3)) < 1e-6);  // 100 ms > 3 frames: not applied yet
  CHECK(roll_after(0.1, 12) > 0.2);
}

TEST_CASE("the simulator is deterministic for a seed") {
  SimConfig cfg;
  cfg.render.look = Look::vq2;
  Simulator a(cfg, one_gate()), b(cfg, one_gate());
  for (int k = 0; k < 20; ++k) {
    const Command c{0.3, 0.1 * std::sin(k * 0.3), 0.05, 0.0, CommandMode::angle};
    a.step(c);
    b.step(c);
  }
  CHECK(cv::norm(a.last().frame_bgr, b.last().frame_bgr, cv::NORM_INF) == 0.0);
  CHECK(a.state().p_world_ned_m == b.state().p_world_ned_m);
  CHECK(a.last().telemetry.accel_frd_mps2 == b.last().telemetry.accel_frd_mps2);
}
