#include <algorithm>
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

TEST_CASE("late frames show the scene of their capture time; flight and IMU are those of on-time frames") {
  // Coasting level at 3 m/s towards the gate: a frame d late sees the gate from d * 3 m/s further
  // back than the on-time frame of the same step, and carries t_s - d as its capture time.
  SimConfig late_cfg;
  late_cfg.late_frame_probability = 0.5;
  late_cfg.late_frame_max_delay_s = 0.06;
  Simulator late(late_cfg, one_gate());
  Simulator on_time(SimConfig{}, one_gate());
  int dummy_passes = 0, dummy_collisions = 0;
  for (Simulator* sim : {&late, &on_time})
    coast(*sim, Eigen::Vector3d(0.0, 0.0, -3.0), Eigen::Vector3d(3.0, 0.0, 0.0), 0, dummy_passes,
          dummy_collisions);
  const Command hover{late.hover_throttle(), 0.0, 0.0, 0.0, CommandMode::angle};
  int late_frames = 0;
  for (int k = 1; k <= 40; ++k) {
    const SimStep& a = late.step(hover);
    const SimStep& b = on_time.step(hover);
    INFO("frame " << k);
    REQUIRE(a.imu_since_last_frame.size() == b.imu_since_last_frame.size());
    for (std::size_t i = 0; i < a.imu_since_last_frame.size(); ++i)
      CHECK(a.imu_since_last_frame[i].accel_frd_mps2 == b.imu_since_last_frame[i].accel_frd_mps2);
    CHECK(a.state.p_world_ned_m == b.state.p_world_ned_m);
    CHECK(a.t_s == b.t_s);
    CHECK(b.image_t_s == b.t_s);
    const double d = frame_late_delay_s(late_cfg.seed, k, 0.5, 0.06);
    const double delay = a.t_s - a.image_t_s;
    CHECK(a.view().t_capture_s == a.image_t_s);
    CHECK(delay >= 0.0);
    // Quantised to the inner loop's tick (a 30th of a second in 33), no earlier than the start.
    const double expected = std::min(d, a.t_s), fc_tick_s = 1.0 / 30.0 / 33.0;
    CHECK(delay <= expected + 1e-9);
    CHECK(delay > expected - fc_tick_s - 1e-9);
    REQUIRE_FALSE(a.truth.gates.empty());
    REQUIRE_FALSE(b.truth.gates.empty());
    const double moved_m = (a.truth.gates[0].p_cam_gate_m - b.truth.gates[0].p_cam_gate_m).norm();
    CHECK(moved_m == Approx(b.state.v_world_ned_mps.norm() * delay).margin(0.005));
    if (delay > 0.0) ++late_frames;
  }
  CHECK(late_frames >= 12);  // about half of 40
  CHECK(late_frames <= 28);
  CHECK(frame_late_delay_s(1, 7, 0.0, 0.06) == 0.0);
  CHECK(frame_late_delay_s(1, 7, 1.0, 0.06) > 0.0);
  CHECK(frame_late_delay_s(1, 7, 1.0, 0.06) <= 0.06);
  CHECK(frame_late_delay_s(1, 7, 1.0, 0.06) == frame_late_delay_s(1, 7, 1.0, 0.06));
}
