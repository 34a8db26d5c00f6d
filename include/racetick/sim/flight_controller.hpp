// Onboard flight controller of the simulated quad, as Betaflight / PX4 run it at 500-1000 Hz:
// angle mode (attitude P -> rate) or rate mode (sticks -> rates), rate PID with the derivative on the
// measurement, and a mixer that keeps torque authority first (airmode-like) and gives up thrust.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "racetick/core/command.hpp"
#include "racetick/sim/quadrotor.hpp"

namespace racetick::sim {

struct FlightControllerConfig {
  double attitude_p = 9.0;  ///< roll/pitch: rate setpoint (rad/s) per rad of attitude error
  /// Rate PID, in angular acceleration per unit error: tau = J (P e + I int e - D d(omega)/dt).
  Eigen::Vector3d rate_p{45.0, 45.0, 20.0};  ///< 1/s
  Eigen::Vector3d rate_i{30.0, 30.0, 10.0};  ///< 1/s^2
  Eigen::Vector3d rate_d{0.7, 0.7, 0.0};     ///< dimensionless (on measured angular acceleration)
  double integrator_limit_radps2 = 60.0;     ///< |I term| clamp, angular acceleration
  double d_filter_hz = 120.0;                ///< low-pass on the measured angular acceleration
};

/// What the controller did on its last update (for tests and plots).
struct FlightControllerDebug {
  Eigen::Vector3d rate_setpoint_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque_demand_nm = Eigen::Vector3d::Zero();
  double thrust_demand_n = 0.0;
  double thrust_out_n = 0.0;
  bool saturated = false;
};

class FlightController {
 public:
  FlightController(QuadConfig quad, CommandLimits limits, FlightControllerConfig params = {})
      : quad_(std::move(quad)), limits_(limits), params_(params) {
    const Eigen::Matrix4d A = quad_.allocation();
    A_inv_ = A.inverse();
  }

  void reset() noexcept {
    integrator_.setZero();
    prev_omega_.setZero();
    omega_dot_f_.setZero();
    have_prev_ = false;
  }

  [[nodiscard]] const FlightControllerDebug& debug() const noexcept { return debug_; }
  [[nodiscard]] const FlightControllerConfig& params() const noexcept { return params_; }

  /// One controller update: measured attitude and rates in, motor speed commands (rad/s) out.
  MotorValues update(const Command& cmd_in, const Eigen::Quaterniond& q_wb,
                     const Eigen::Vector3d& omega_frd_radps, double dt) noexcept {
    const Command cmd = sanitise(cmd_in);
    Eigen::Vector3d rate_sp;
    if (cmd.mode == CommandMode::angle) {
      const double roll_sp = cmd.roll * limits_.max_tilt_rad;
      const double pitch_sp = cmd.pitch * limits_.max_tilt_rad;
      // Desired attitude: the setpoint tilt at the current heading; the yaw axis is rate-commanded.
      const Eigen::Matrix3d R = q_wb.toRotationMatrix();
      const double yaw = std::atan2(R(1, 0), R(0, 0));
      const Eigen::Matrix3d R_sp = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(pitch_sp, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(roll_sp, Eigen::Vector3d::UnitX()))
                                       .toRotationMatrix();
      // SO(3) attitude error e = 1/2 vee(R_sp^T R - R^T R_sp): rotate by -e to reach the setpoint.
      const Eigen::Matrix3d E = 0.5 * (R_sp.transpose() * R - R.transpose() * R_sp);
      const Eigen::Vector3d e(E(2, 1), E(0, 2), E(1, 0));
      rate_sp.x() = -params_.attitude_p * e.x();
      rate_sp.y() = -params_.attitude_p * e.y();
      rate_sp.z() = cmd.yaw * limits_.max_yaw_rate_radps;
      rate_sp.x() = std::clamp(rate_sp.x(), -limits_.max_roll_rate_radps, limits_.max_roll_rate_radps);
      rate_sp.y() = std::clamp(rate_sp.y(), -limits_.max_pitch_rate_radps, limits_.max_pitch_rate_radps);
    } else {
      rate_sp =
          Eigen::Vector3d(cmd.roll * limits_.max_roll_rate_radps, cmd.pitch * limits_.max_pitch_rate_radps,
                          cmd.yaw * limits_.max_body_yaw_rate_radps);
    }

    // Rate PID, derivative on the measurement (no kick on setpoint steps), low-passed.
    if (!(dt > 0.0) || !std::isfinite(dt)) dt = 1e-3;
    if (have_prev_) {
      const Eigen::Vector3d raw = (omega_frd_radps - prev_omega_) / dt;
      const double a = 1.0 - std::exp(-2.0 * std::numbers::pi * params_.d_filter_hz * dt);
      omega_dot_f_ += a * (raw - omega_dot_f_);
    }
    prev_omega_ = omega_frd_radps;
    have_prev_ = true;
    const Eigen::Vector3d err = rate_sp - omega_frd_radps;
    const Eigen::Vector3d alpha_cmd =
        params_.rate_p.cwiseProduct(err) + integrator_ - params_.rate_d.cwiseProduct(omega_dot_f_);
    const Eigen::Vector3d& J = quad_.inertia_diag_kgm2;
    // Gyroscopic feed-forward w x J w so the loop sees a decoupled double integrator.
    const Eigen::Vector3d torque =
        J.cwiseProduct(alpha_cmd) + omega_frd_radps.cross(J.cwiseProduct(omega_frd_radps));
    const double thrust = cmd.throttle * quad_.max_thrust_n();

    const bool saturated = mix(thrust, torque, motor_cmd_);
    // Anti-windup: integrate only while the mixer is not saturated.
    if (!saturated) {
      integrator_ += params_.rate_i.cwiseProduct(err) * dt;
      integrator_ =
          integrator_.cwiseMax(-params_.integrator_limit_radps2).cwiseMin(params_.integrator_limit_radps2);
    }
    debug_.rate_setpoint_radps = rate_sp;
    debug_.torque_demand_nm = torque;
    debug_.thrust_demand_n = thrust;
    debug_.saturated = saturated;
    return motor_cmd_;
  }

  /// Mixer: per-motor thrusts for the wrench, within [T_min, T_max]. Roll/pitch torque first, then yaw,
  /// then collective (airmode-like: full torque authority even at zero or full throttle). Returns
  /// whether anything had to give.
  bool mix(double thrust_n, const Eigen::Vector3d& torque_nm, MotorValues& omega_out) noexcept {
    const double t_min = quad_.motor_thrust_min_n(), t_max = quad_.motor_thrust_max_n();
    const double span = t_max - t_min;
    // Motor thrust contributions of each axis (columns of A^-1).
    Eigen::Vector4d rp = A_inv_.col(1) * torque_nm.x() + A_inv_.col(2) * torque_nm.y();
    Eigen::Vector4d yw = A_inv_.col(3) * torque_nm.z();
    bool saturated = false;
    auto range = [](const Eigen::Vector4d& v) { return v.maxCoeff() - v.minCoeff(); };
    if (range(rp) > span) {
      rp *= span / range(rp);
      yw.setZero();
      saturated = true;
    } else if (range(rp + yw) > span) {
      // Largest yaw scale s in [0, 1] with range(rp + s yw) <= span (bisection: range is convex in s).
      double lo = 0.0, hi = 1.0;
      for (int k = 0; k < 30; ++k) {
        const double mid = 0.5 * (lo + hi);
        (range(rp + mid * yw) <= span ? lo : hi) = mid;
      }
      yw *= lo;
      saturated = true;
    }
    const Eigen::Vector4d diff = rp + yw;
    // Collective: as close to the demand as the torque leaves room for.
    double c = 0.25 * thrust_n;
    const double c_lo = t_min - diff.minCoeff(), c_hi = t_max - diff.maxCoeff();
    if (c < c_lo) {
      c = c_lo;
      saturated = saturated || 0.25 * thrust_n < c_lo - 1e-9;
    }
    if (c > c_hi) {
      c = c_hi;
      saturated = true;
    }
    double total = 0.0;
    for (int i = 0; i < 4; ++i) {
      const double ti = std::clamp(c + diff[i], t_min, t_max);
      total += ti;
      omega_out[static_cast<std::size_t>(i)] = std::sqrt(ti / quad_.thrust_coefficient);
    }
    debug_.thrust_out_n = total;
    return saturated;
  }

 private:
  [[nodiscard]] Command sanitise(Command c) const noexcept {
    auto fin = [](double v, double fallback) { return std::isfinite(v) ? v : fallback; };
    c.throttle = std::clamp(fin(c.throttle, 0.0), 0.0, 1.0);
    c.roll = std::clamp(fin(c.roll, 0.0), -1.0, 1.0);
    c.pitch = std::clamp(fin(c.pitch, 0.0), -1.0, 1.0);
    c.yaw = std::clamp(fin(c.yaw, 0.0), -1.0, 1.0);
    return c;
  }

  QuadConfig quad_;
  CommandLimits limits_;
  FlightControllerConfig params_;
  Eigen::Matrix4d A_inv_;
  Eigen::Vector3d integrator_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d prev_omega_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d omega_dot_f_ = Eigen::Vector3d::Zero();
  bool have_prev_ = false;
  MotorValues motor_cmd_{0.0, 0.0, 0.0, 0.0};
  FlightControllerDebug debug_;
};

}  // namespace racetick::sim
