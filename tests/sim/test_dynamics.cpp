#include <cmath>
#include <fstream>
#include <numbers>
#include <string>

#include "racetick/sim/flight_controller.hpp"
#include "racetick/sim/quadrotor.hpp"
#include "racetick/sim/simulator.hpp"
#include "support/catch.hpp"
#include "support/test_files.hpp"

using racetick::Command;
using racetick::CommandLimits;
using racetick::CommandMode;
using namespace racetick::sim;

namespace {
constexpr double g = racetick::gravity_mps2;

double roll_of(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d R = q.toRotationMatrix();
  return std::atan2(R(2, 1), R(2, 2));
}
double pitch_of(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d R = q.toRotationMatrix();
  return std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
}

// Flight controller + rigid body at 1 kHz, hovering at the start.
struct Loop {
  QuadConfig params;
  CommandLimits limits;
  Quadrotor quad{params};
  FlightController fc{params, limits};
  double dt = 1e-3;
  Loop() {
    QuadState s;
    s.p_world_ned_m = Eigen::Vector3d(0, 0, -10);
    const double w = params.hover_omega_radps();
    s.motor_omega_radps = {w, w, w, w};
    quad.set_state(s);
  }
  void run(const Command& c) {
    const auto m = fc.update(c, quad.state().q_wb, quad.state().omega_frd_radps, dt);
    quad.step(dt, m);
  }
};

}  // namespace

TEST_CASE("default parameters are a 5-inch racer: TWR about 4.5, hover throttle = 1 / TWR") {
  const QuadConfig p;
  CHECK(p.thrust_to_weight() == Approx(4.5).margin(0.1));
  CHECK(p.hover_throttle() == Approx(1.0 / p.thrust_to_weight()));
  const Eigen::Matrix4d A = p.allocation();
  CHECK(std::abs(A.determinant()) > 0.0);
  // Hover motor speed produces exactly the weight.
  const Quadrotor q(p);
  const double w = p.hover_omega_radps();
  CHECK(q.wrench({w, w, w, w})[0] == Approx(p.mass_kg * g));
  CHECK(q.wrench({w, w, w, w}).tail<3>().norm() < 1e-12);
  // Right motors faster: body rolls left (negative roll torque); front faster: nose up (+pitch).
  CHECK(q.wrench({w * 1.1, w, w, w * 1.1})[1] < 0.0);
  CHECK(q.wrench({w * 1.1, w, w * 1.1, w})[2] > 0.0);
}

TEST_CASE("free fall matches g") {
  QuadConfig p;
  p.motor_omega_min_radps = 0.0;
  p.drag_linear.setZero();
  p.drag_cubic.setZero();
  Quadrotor q(p);
  QuadState s;
  s.p_world_ned_m = Eigen::Vector3d(0, 0, -100);
  q.set_state(s);
  for (int k = 0; k < 100; ++k) q.step(0.01, {0, 0, 0, 0});
  CHECK(q.state().v_world_ned_mps.z() == Approx(g * 1.0).epsilon(1e-9));
  CHECK(q.state().p_world_ned_m.z() == Approx(-100.0 + 0.5 * g).epsilon(1e-9));
  CHECK(q.state().specific_force_frd_mps2.norm() < 1e-9);  // an accelerometer in free fall reads zero
  CHECK(q.state().v_world_ned_mps.head<2>().norm() < 1e-12);
}

TEST_CASE("drag limits the speed of a falling quad") {
  QuadConfig p;
  p.motor_omega_min_radps = 0.0;
  Quadrotor q(p);
  for (int k = 0; k < 2000; ++k) q.step(0.01, {0, 0, 0, 0});
  const double vz = q.state().v_world_ned_mps.z();
  // Terminal speed: m g = D1 v + D3 v^3.
  const double residual = p.drag_linear.z() * vz + p.drag_cubic.z() * vz * vz * vz - p.mass_kg * g;
  CHECK(std::abs(residual) < 1e-3);
}

TEST_CASE("motor lag is first order with the configured time constant") {
  QuadConfig p;
  Quadrotor q(p);
  QuadState s;
  s.motor_omega_radps = {1000, 1000, 1000, 1000};
  q.set_state(s);
  q.step(p.motor_time_constant_s, {2000, 2000, 2000, 2000});
  // After one time constant: 63.2 % of the step, exactly (not a numerical approximation).
  CHECK(q.state().motor_omega_radps[0] == Approx(2000.0 - 1000.0 * std::exp(-1.0)).epsilon(1e-12));
  q.step(1.0, {99999, 99999, 99999, 99999});  // clamped to the limit
  CHECK(q.state().motor_omega_radps[2] == Approx(p.motor_omega_max_radps).epsilon(1e-6));
}

TEST_CASE("hover at hover throttle holds altitude within 0.1 m over 5 s") {
  SimConfig cfg;
  cfg.render_frames = false;
  Track t = racetick::load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/circuit.json");
  Simulator sim(cfg, t);
  const double z0 = sim.state().p_world_ned_m.z();
  const Command hover{sim.hover_throttle(), 0.0, 0.0, 0.0, CommandMode::angle};
  double worst = 0.0;
  for (int k = 0; k < 150; ++k) {
    const SimStep& s = sim.step(hover);
    worst = std::max(worst, std::abs(s.state.p_world_ned_m.z() - z0));
    REQUIRE(s.telemetry.altitude_m.has_value());
  }
  CHECK(worst < 0.1);
  CHECK(sim.last().t_s == Approx(5.0));
  CHECK(sim.last().collisions == 0);
  // Slightly more throttle climbs (the hover throttle is the balance point, not just "safe").
  Simulator sim2(cfg, t);
  for (int k = 0; k < 60; ++k) sim2.step(Command{sim.hover_throttle() * 1.1, 0, 0, 0, CommandMode::angle});
  CHECK(sim2.state().p_world_ned_m.z() < z0 - 0.5);
}

TEST_CASE("angle-mode step reaches the tilt setpoint within 0.3 s with under 20 % overshoot") {
  for (int axis = 0; axis < 2; ++axis) {
    INFO((axis == 0 ? "roll" : "pitch"));
    Loop loop;
    Command c{loop.params.hover_throttle(), 0.0, 0.0, 0.0, CommandMode::angle};
    (axis == 0 ? c.roll : c.pitch) = 0.5;
    const double target = 0.5 * loop.limits.max_tilt_rad;
    double at_300ms = 0.0, peak = 0.0;
    for (int k = 1; k <= 1000; ++k) {
      loop.run(c);
      const double a = axis == 0 ? roll_of(loop.quad.state().q_wb) : pitch_of(loop.quad.state().q_wb);
      peak = std::max(peak, a);
      if (k == 300) at_300ms = a;
      REQUIRE(std::isfinite(a));
    }
    const double final_a = axis == 0 ? roll_of(loop.quad.state().q_wb) : pitch_of(loop.quad.state().q_wb);
    CHECK(at_300ms > 0.9 * target);  // + roll = right side down, + pitch = nose up (FRD)
    CHECK(peak < 1.2 * target);
    CHECK(final_a == Approx(target).margin(0.02));
  }
}

TEST_CASE("angle-mode yaw stick commands a yaw rate, nose right for positive yaw") {
  Loop loop;
  const Command c{loop.params.hover_throttle(), 0.0, 0.0, 0.5, CommandMode::angle};
  for (int k = 0; k < 1500; ++k) loop.run(c);
  CHECK(loop.quad.state().omega_frd_radps.z() == Approx(0.5 * loop.limits.max_yaw_rate_radps).epsilon(0.05));
}

TEST_CASE("rate mode: full stick saturates at the max rate, no NaN, thrust kept") {
  Loop loop;
  const double hover = loop.params.hover_throttle();
  const Command full{hover, 1.0, 0.0, 0.0, CommandMode::rate};
  double peak = 0.0, min_thrust = 1e9, max_thrust = 0.0;
  for (int k = 1; k <= 600; ++k) {
    loop.run(full);
    const auto& s = loop.quad.state();
    REQUIRE(s.omega_frd_radps.allFinite());
    REQUIRE(s.q_wb.coeffs().allFinite());
    peak = std::max(peak, s.omega_frd_radps.x());
    if (k > 100) {
      min_thrust = std::min(min_thrust, loop.fc.debug().thrust_out_n);
      max_thrust = std::max(max_thrust, loop.fc.debug().thrust_out_n);
    }
  }
  CHECK(loop.quad.state().omega_frd_radps.x() == Approx(loop.limits.max_roll_rate_radps).epsilon(0.03));
  CHECK(peak < 1.2 * loop.limits.max_roll_rate_radps);
  const double demand = hover * loop.params.max_thrust_n();
  CHECK(min_thrust > 0.8 * demand);
  CHECK(max_thrust < 1.2 * demand);

  // All sticks at the corners and full throttle: torque priority (still rolls), motors in limits.
  Loop l2;
  const Command corner{1.0, -1.0, 1.0, 1.0, CommandMode::rate};
  for (int k = 0; k < 600; ++k) {
    l2.run(corner);
    for (double w : l2.quad.state().motor_omega_radps) {
      REQUIRE(std::isfinite(w));
      REQUIRE(w <= l2.params.motor_omega_max_radps + 1e-9);
      REQUIRE(w >= l2.params.motor_omega_min_radps - 1e-9);
    }
  }
  CHECK(l2.quad.state().omega_frd_radps.x() < -0.8 * l2.limits.max_roll_rate_radps);
  CHECK(l2.quad.state().omega_frd_radps.y() > 0.8 * l2.limits.max_pitch_rate_radps);
  CHECK(l2.fc.debug().saturated);

  // Garbage in (NaN) is treated as neutral.
  Loop l3;
  const Command nan{std::nan(""), std::nan(""), 0.0, 0.0, CommandMode::rate};
  for (int k = 0; k < 100; ++k) l3.run(nan);
  CHECK(l3.quad.state().omega_frd_radps.allFinite());
  CHECK(l3.quad.state().p_world_ned_m.allFinite());
}

TEST_CASE("mixer: zero-throttle airmode keeps torque, by raising the collective") {
  const QuadConfig p;
  FlightController fc(p, CommandLimits{});
  std::array<double, 4> w{};
  const Eigen::Vector3d tau(0.05, 0.0, 0.0);
  fc.mix(0.0, tau, w);
  const Quadrotor q(p);
  const Eigen::Vector4d wrench = q.wrench(w);
  CHECK(wrench[1] == Approx(0.05).epsilon(1e-6));
  CHECK(wrench[0] > 0.0);
}

TEST_CASE("quad params load from the shipped JSON, then bad files name the file and the field") {
  const QuadConfig p = QuadConfig::from_json(std::string(RACETICK_DATA_DIR) + "/quad/racer_5inch.json");
  const QuadConfig d;
  CHECK(p.mass_kg == d.mass_kg);
  CHECK(p.inertia_diag_kgm2 == d.inertia_diag_kgm2);
  CHECK(p.motor_time_constant_s == d.motor_time_constant_s);
  CHECK(p.thrust_coefficient == d.thrust_coefficient);

  auto error_of = [](const std::string& path) -> std::string {
    try {
      (void)QuadConfig::from_json(path);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  };
  const std::string typo = racetick::test::write_test_file("quad_typo.json", R"({"mass_kgs": 0.8})");
  std::string msg = error_of(typo);
  CHECK(msg.find("quad_typo.json") != std::string::npos);
  CHECK(msg.find("mass_kgs") != std::string::npos);
  const std::string neg = racetick::test::write_test_file("quad_neg.json", R"({"mass_kg": -1})");
  msg = error_of(neg);
  CHECK(msg.find("'mass_kg'") != std::string::npos);
  const std::string inertia =
      racetick::test::write_test_file("quad_inertia.json", R"({"inertia_diag_kgm2": [1, 2]})");
  CHECK(error_of(inertia).find("inertia_diag_kgm2") != std::string::npos);
  const std::string weak =
      racetick::test::write_test_file("quad_weak.json", R"({"thrust_coefficient": 1e-7})");
  CHECK(error_of(weak).find("thrust-to-weight") != std::string::npos);
  CHECK(error_of("/nonexistent/quad.json").find("/nonexistent/quad.json") != std::string::npos);
}

TEST_CASE("IMU at rest reads -g specific force and the gyro bias, at its rate") {
  SimConfig cfg;
  cfg.render_frames = false;
  Track t = racetick::load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/circuit.json");
  Simulator sim(cfg, t);
  const Command hover{sim.hover_throttle(), 0.0, 0.0, 0.0, CommandMode::angle};
  Eigen::Vector3d acc = Eigen::Vector3d::Zero(), gyro = Eigen::Vector3d::Zero();
  int n = 0;
  double last_t = 0.0;
  for (int k = 0; k < 90; ++k) {
    const SimStep& s = sim.step(hover);
    CHECK(s.imu_since_last_frame.size() == 4);  // 120 Hz IMU, 30 Hz camera
    for (const auto& im : s.imu_since_last_frame) {
      CHECK(im.t_s > last_t);
      CHECK(im.t_s <= s.t_s + 1e-9);
      last_t = im.t_s;
      acc += im.accel_frd_mps2;
      gyro += im.omega_frd_radps;
      ++n;
    }
  }
  acc /= n;
  gyro /= n;
  CHECK((acc - Eigen::Vector3d(0, 0, -g)).norm() < 0.15);
  CHECK(gyro.norm() < 0.02);
  // Noise is there (not a copy of the truth).
  CHECK(sim.last().telemetry.omega_frd_radps.norm() > 0.0);
}
