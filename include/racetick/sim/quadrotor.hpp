// Rigid-body quadrotor model: 6-DoF dynamics in world NED / body FRD, four motors with first-order lag
// (exactly discretised), thrust k_f * Omega^2 with limits, X-frame allocation, linear + cubic body drag,
// integrated with RK4 in sub-steps of at most QuadConfig::max_substep_s. Default: a 5-inch racer.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "racetick/core/telemetry.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/io/json_fields.hpp"

namespace racetick::sim {

/// Rotors of the quadrotor, and one value per rotor (speeds in rad/s, commands, spin directions).
inline constexpr std::size_t motor_count = 4;
using MotorValues = std::array<double, motor_count>;

/// Physical parameters. Defaults: a 5-inch racing quad (0.75 kg, thrust-to-weight ~4.5).
/// Motor layout (X frame, FRD, seen from above): 0 front-right, 1 rear-left (both spin counter-clockwise
/// seen from above, yaw torque +z = nose right), 2 front-left, 3 rear-right (clockwise, yaw torque -z).
struct QuadConfig {
  double mass_kg = 0.75;
  Eigen::Vector3d inertia_diag_kgm2{2.5e-3, 2.1e-3, 4.3e-3};  ///< J = diag(Jxx, Jyy, Jzz), body FRD
  double arm_length_m = 0.11;                                 ///< centre to motor (220 mm diagonal)
  /// Thrust per motor = k_f * Omega^2. With omega_max 3000 rad/s: 8.28 N per motor, TWR 4.5.
  double thrust_coefficient = 9.2e-7;    ///< k_f, N / (rad/s)^2
  double torque_to_thrust_m = 0.016;     ///< yaw (drag) torque per newton of thrust
  double motor_omega_min_radps = 150.0;  ///< idle (airmode keeps props spinning)
  double motor_omega_max_radps = 3000.0;
  double motor_time_constant_s = 0.033;
  /// Body-frame drag: f_drag = D1 v_b + D3 v_b^3 (component-wise, odd), N.
  Eigen::Vector3d drag_linear{0.08, 0.08, 0.12};     ///< N / (m/s)
  Eigen::Vector3d drag_cubic{1.5e-3, 1.5e-3, 2e-3};  ///< N / (m/s)^3
  double collision_radius_m = 0.12;  ///< sphere used for contact with gate bars and the ground
  double max_substep_s = 0.0025;     ///< RK4 step limit

  [[nodiscard]] double motor_thrust_max_n() const noexcept {
    return thrust_coefficient * motor_omega_max_radps * motor_omega_max_radps;
  }
  [[nodiscard]] double motor_thrust_min_n() const noexcept {
    return thrust_coefficient * motor_omega_min_radps * motor_omega_min_radps;
  }
  [[nodiscard]] double max_thrust_n() const noexcept { return 4.0 * motor_thrust_max_n(); }
  [[nodiscard]] double thrust_to_weight() const noexcept { return max_thrust_n() / (mass_kg * gravity_mps2); }
  /// Normalised collective for hover (throttle = collective thrust / max thrust): m g / T_max.
  [[nodiscard]] double hover_throttle() const noexcept { return mass_kg * gravity_mps2 / max_thrust_n(); }
  /// Motor speed that gives hover thrust.
  [[nodiscard]] double hover_omega_radps() const noexcept {
    return std::sqrt(mass_kg * gravity_mps2 / (4.0 * thrust_coefficient));
  }
  /// Motor positions in the body frame (FRD), m.
  [[nodiscard]] std::array<Eigen::Vector3d, 4> motor_positions_frd_m() const {
    const double a = arm_length_m / std::sqrt(2.0);
    return {Eigen::Vector3d(a, a, 0), Eigen::Vector3d(-a, -a, 0), Eigen::Vector3d(a, -a, 0),
            Eigen::Vector3d(-a, a, 0)};
  }
  /// Yaw torque sign of each motor (+1: counter-clockwise seen from above).
  static constexpr MotorValues motor_spin{1.0, 1.0, -1.0, -1.0};

  /// Allocation: [T, tau_x, tau_y, tau_z] = A * [T_0 .. T_3] (thrust along -z body at each motor).
  [[nodiscard]] Eigen::Matrix4d allocation() const {
    Eigen::Matrix4d A;
    const auto r = motor_positions_frd_m();
    for (int i = 0; i < 4; ++i) {
      const auto k = static_cast<std::size_t>(i);
      A(0, i) = 1.0;
      A(1, i) = -r[k].y();  // r x (0, 0, -T): roll torque, right motors lift the right side (-roll)
      A(2, i) = r[k].x();   // front motors lift the nose (+pitch)
      A(3, i) = motor_spin[k] * torque_to_thrust_m;
    }
    return A;
  }

  /// Loads parameters from JSON (all fields optional, defaults above; unknown fields are rejected so a
  /// typo does not silently keep a default). Throws std::runtime_error naming file, field, expectation.
  static QuadConfig from_json(const std::string& path) {
    return from_json(json_fields::load_file(path), path);
  }
  static QuadConfig from_json(const nlohmann::json& j, const std::string& source) {
    QuadConfig p;
    config_from_json(j, source, "", p, /*strict=*/true);
    return p;
  }
};

/// The field table (io/config_json.hpp): JSON key (data/quad/*.json) and valid range of each member.
template <class V>
void fields(V& v, QuadConfig& p) {
  v.allow("description");
  v.field("mass_kg", p.mass_kg, 0.01, 100.0);
  v.field("inertia_diag_kgm2", p.inertia_diag_kgm2, 1e-6, 10.0);
  v.field("arm_length_m", p.arm_length_m, 0.01, 2.0);
  v.field("thrust_coefficient", p.thrust_coefficient, 1e-10, 1e-2);
  v.field("torque_to_thrust_m", p.torque_to_thrust_m, 0.0, 0.5);
  v.field("motor_omega_min_radps", p.motor_omega_min_radps, 0.0, 1e5);
  v.field("motor_omega_max_radps", p.motor_omega_max_radps, 1.0, 1e5);
  v.field("motor_time_constant_s", p.motor_time_constant_s, 1e-4, 1.0);
  v.field("drag_linear", p.drag_linear, 0.0, 100.0);
  v.field("drag_cubic", p.drag_cubic, 0.0, 100.0);
  v.field("collision_radius_m", p.collision_radius_m, 0.01, 2.0);
  v.field("max_substep_s", p.max_substep_s, 1e-5, 0.0025);
  v.check(p.motor_omega_min_radps < p.motor_omega_max_radps, "motor_omega_min_radps",
          "a value below motor_omega_max_radps", p.motor_omega_min_radps);
  v.check(p.thrust_to_weight() > 1.05, "thrust_coefficient", "a thrust-to-weight ratio above 1.05",
          p.thrust_to_weight());
}

/// Full state of the vehicle.
struct QuadState {
  Eigen::Vector3d p_world_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world_ned_mps = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_wb = Eigen::Quaterniond::Identity();
  Eigen::Vector3d omega_frd_radps = Eigen::Vector3d::Zero();
  MotorValues motor_omega_radps{0.0, 0.0, 0.0, 0.0};
  /// Specific force (what an accelerometer reads), body FRD, over the last step; includes contact.
  Eigen::Vector3d specific_force_frd_mps2{0.0, 0.0, -gravity_mps2};

  [[nodiscard]] Eigen::Isometry3d T_world_body() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q_wb.toRotationMatrix();
    T.translation() = p_world_ned_m;
    return T;
  }
};

class Quadrotor {
 public:
  explicit Quadrotor(QuadConfig params = {}) : params_(std::move(params)) {}

  [[nodiscard]] const QuadConfig& params() const noexcept { return params_; }
  [[nodiscard]] const QuadState& state() const noexcept { return state_; }
  QuadState& mutable_state() noexcept { return state_; }
  void set_state(const QuadState& s) noexcept { state_ = s; }

  /// Advances by dt with the motor speed commands held (zero-order hold), in RK4 sub-steps of at most
  /// max_substep_s. Commands are clamped to [omega_min, omega_max].
  void step(double dt, const MotorValues& motor_cmd_radps) noexcept {
    if (!(dt > 0.0)) return;
    const int n = std::max(1, static_cast<int>(std::ceil(dt / params_.max_substep_s - 1e-9)));
    const double h = dt / n;
    MotorValues cmd{};
    for (std::size_t i = 0; i < motor_count; ++i) {
      const double c = std::isfinite(motor_cmd_radps[i]) ? motor_cmd_radps[i] : params_.motor_omega_min_radps;
      cmd[i] = std::clamp(c, params_.motor_omega_min_radps, params_.motor_omega_max_radps);
    }
    const Eigen::Vector3d v0 = state_.v_world_ned_mps;
    for (int k = 0; k < n; ++k) substep(h, cmd);
    const Eigen::Vector3d a_world = (state_.v_world_ned_mps - v0) / dt;
    state_.specific_force_frd_mps2 =
        state_.q_wb.conjugate() * (a_world - Eigen::Vector3d(0.0, 0.0, gravity_mps2));
  }

  /// Body wrench [T (N, along -z body), tau (N m)] for the given motor speeds.
  [[nodiscard]] Eigen::Vector4d wrench(const MotorValues& omega) const noexcept {
    Eigen::Vector4d thrusts;
    for (int i = 0; i < 4; ++i) {
      const double w = omega[static_cast<std::size_t>(i)];
      thrusts[i] = params_.thrust_coefficient * w * w;
    }
    return params_.allocation() * thrusts;
  }

  /// Body-frame drag force (opposes the body velocity).
  [[nodiscard]] Eigen::Vector3d drag_frd(const Eigen::Vector3d& v_body) const noexcept {
    return params_.drag_linear.cwiseProduct(v_body) +
           params_.drag_cubic.cwiseProduct(v_body.cwiseAbs2().cwiseProduct(v_body));
  }

 private:
  struct Deriv {
    Eigen::Vector3d dp, dv;
    Eigen::Vector4d dq;  // w x y z
    Eigen::Vector3d dw;
  };

  [[nodiscard]] Deriv deriv(const Eigen::Vector3d& v, const Eigen::Vector4d& qv, const Eigen::Vector3d& w,
                            const Eigen::Vector4d& wrench_b) const noexcept {
    const Eigen::Quaterniond q(qv[0], qv[1], qv[2], qv[3]);
    const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
    const Eigen::Vector3d v_b = R.transpose() * v;
    const Eigen::Vector3d f_body = Eigen::Vector3d(0.0, 0.0, -wrench_b[0]) - drag_frd(v_b);
    Deriv d;
    d.dp = v;
    d.dv = R * f_body / params_.mass_kg + Eigen::Vector3d(0.0, 0.0, gravity_mps2);
    // q' = 1/2 q (x) [0, w]
    const Eigen::Quaterniond wq(0.0, w.x(), w.y(), w.z());
    const Eigen::Quaterniond qd = q * wq;
    d.dq = 0.5 * Eigen::Vector4d(qd.w(), qd.x(), qd.y(), qd.z());
    const Eigen::Vector3d& J = params_.inertia_diag_kgm2;
    const Eigen::Vector3d Jw = J.cwiseProduct(w);
    d.dw = (wrench_b.tail<3>() - w.cross(Jw)).cwiseQuotient(J);
    return d;
  }

  void substep(double h, const MotorValues& cmd) noexcept {
    // Motors: exact solution of the first-order lag over the step; forces use the mid-step speed.
    const double a_half = std::exp(-0.5 * h / params_.motor_time_constant_s);
    MotorValues mid{};
    for (std::size_t i = 0; i < motor_count; ++i) {
      mid[i] = cmd[i] + (state_.motor_omega_radps[i] - cmd[i]) * a_half;
      state_.motor_omega_radps[i] = cmd[i] + (mid[i] - cmd[i]) * a_half;
    }
    const Eigen::Vector4d wr = wrench(mid);

    const Eigen::Vector3d p0 = state_.p_world_ned_m, v0 = state_.v_world_ned_mps, w0 = state_.omega_frd_radps;
    const Eigen::Vector4d q0(state_.q_wb.w(), state_.q_wb.x(), state_.q_wb.y(), state_.q_wb.z());
    const Deriv k1 = deriv(v0, q0, w0, wr);
    const Deriv k2 = deriv(v0 + 0.5 * h * k1.dv, q0 + 0.5 * h * k1.dq, w0 + 0.5 * h * k1.dw, wr);
    const Deriv k3 = deriv(v0 + 0.5 * h * k2.dv, q0 + 0.5 * h * k2.dq, w0 + 0.5 * h * k2.dw, wr);
    const Deriv k4 = deriv(v0 + h * k3.dv, q0 + h * k3.dq, w0 + h * k3.dw, wr);
    state_.p_world_ned_m = p0 + h / 6.0 * (k1.dp + 2.0 * k2.dp + 2.0 * k3.dp + k4.dp);
    state_.v_world_ned_mps = v0 + h / 6.0 * (k1.dv + 2.0 * k2.dv + 2.0 * k3.dv + k4.dv);
    state_.omega_frd_radps = w0 + h / 6.0 * (k1.dw + 2.0 * k2.dw + 2.0 * k3.dw + k4.dw);
    const Eigen::Vector4d q1 = q0 + h / 6.0 * (k1.dq + 2.0 * k2.dq + 2.0 * k3.dq + k4.dq);
    state_.q_wb = Eigen::Quaterniond(q1[0], q1[1], q1[2], q1[3]).normalized();
  }

  QuadConfig params_;
  QuadState state_;
};

}  // namespace racetick::sim
