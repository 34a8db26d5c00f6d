// IMU model: gyro and accelerometer samples (body FRD, specific force) with white noise and a bias
// random walk, plus the flight controller's attitude (truth, or truth with a small noise), in the
// library's ImuSample convention. Deterministic for a seed.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "racetick/core/telemetry.hpp"
#include "racetick/sim/quadrotor.hpp"
#include "racetick/sim/random.hpp"

namespace racetick::sim {

struct ImuConfig {
  double rate_hz = 120.0;
  double gyro_noise_std_radps = 0.01;         ///< white noise per sample
  double accel_noise_std_mps2 = 0.08;         ///< white noise per sample
  double gyro_bias_walk_radps_sqrt_s = 2e-4;  ///< bias random walk, (rad/s)/sqrt(s)
  double accel_bias_walk_mps2_sqrt_s = 2e-3;  ///< bias random walk, (m/s^2)/sqrt(s)
  double gyro_bias_init_std_radps = 0.003;    ///< initial bias, drawn at reset
  double accel_bias_init_std_mps2 = 0.03;
  /// Attitude reported in the sample: 0 = truth; > 0: truth rotated by a random small angle (rad, std).
  double attitude_noise_std_rad = 0.0;
  /// Full-scale range per axis, as a racing flight controller's MEMS IMU (+-16 g, +-2000 deg/s):
  /// flight stays well inside; a collision's contact spike saturates instead of reading 1000 g.
  double accel_range_mps2 = 16.0 * gravity_mps2;
  double gyro_range_radps = 2000.0 * std::numbers::pi / 180.0;
};

/// The table a sim-config file's "imu" reads; the attitude noise is its "telemetry"'s (host_config.hpp).
template <class V>
void fields(V& v, ImuConfig& c) {
  v.field("rate_hz", c.rate_hz, 1.0, 2000.0);
  v.field("gyro_noise_std_radps", c.gyro_noise_std_radps, 0.0, 10.0);
  v.field("accel_noise_std_mps2", c.accel_noise_std_mps2, 0.0, 100.0);
  v.field("gyro_bias_walk_radps_sqrt_s", c.gyro_bias_walk_radps_sqrt_s, 0.0, 1.0);
  v.field("accel_bias_walk_mps2_sqrt_s", c.accel_bias_walk_mps2_sqrt_s, 0.0, 10.0);
  v.field("gyro_bias_init_std_radps", c.gyro_bias_init_std_radps, 0.0, 1.0);
  v.field("accel_bias_init_std_mps2", c.accel_bias_init_std_mps2, 0.0, 10.0);
  v.field("accel_range_mps2", c.accel_range_mps2, 1.0, 1e4);
  v.field("gyro_range_radps", c.gyro_range_radps, 1.0, 1e3);
}

class Imu {
 public:
  Imu(ImuConfig params, std::uint64_t seed)
      : params_(params), seed_(seed), rng_(hash_words(seed, 0x696d75ull)) {
    reset();
  }

  void reset() noexcept {
    rng_ = Rng(hash_words(seed_, 0x696d75ull));
    gyro_bias_ =
        Eigen::Vector3d(rng_.normal(), rng_.normal(), rng_.normal()) * params_.gyro_bias_init_std_radps;
    accel_bias_ =
        Eigen::Vector3d(rng_.normal(), rng_.normal(), rng_.normal()) * params_.accel_bias_init_std_mps2;
    last_t_s_ = -1.0;
  }

  [[nodiscard]] const ImuConfig& params() const noexcept { return params_; }
  [[nodiscard]] double period_s() const noexcept { return 1.0 / params_.rate_hz; }
  [[nodiscard]] const Eigen::Vector3d& gyro_bias() const noexcept { return gyro_bias_; }
  [[nodiscard]] const Eigen::Vector3d& accel_bias() const noexcept { return accel_bias_; }

  /// One sample of the true state at time t_s.
  ImuSample sample(double t_s, const QuadState& truth) noexcept {
    const double dt = last_t_s_ < 0.0 ? period_s() : std::max(0.0, t_s - last_t_s_);
    last_t_s_ = t_s;
    const double sq = std::sqrt(dt);
    gyro_bias_ += params_.gyro_bias_walk_radps_sqrt_s * sq * normal3();
    accel_bias_ += params_.accel_bias_walk_mps2_sqrt_s * sq * normal3();
    ImuSample s;
    s.t_s = t_s;
    s.omega_frd_radps = truth.omega_frd_radps + gyro_bias_ + params_.gyro_noise_std_radps * normal3();
    s.accel_frd_mps2 = truth.specific_force_frd_mps2 + accel_bias_ + params_.accel_noise_std_mps2 * normal3();
    s.omega_frd_radps =
        s.omega_frd_radps.cwiseMax(-params_.gyro_range_radps).cwiseMin(params_.gyro_range_radps);
    s.accel_frd_mps2 =
        s.accel_frd_mps2.cwiseMax(-params_.accel_range_mps2).cwiseMin(params_.accel_range_mps2);
    s.q_wb = truth.q_wb;
    if (params_.attitude_noise_std_rad > 0.0) {
      const Eigen::Vector3d e = params_.attitude_noise_std_rad * normal3();
      const double a = e.norm();
      if (a > 0.0) s.q_wb = (truth.q_wb * Eigen::Quaterniond(Eigen::AngleAxisd(a, e / a))).normalized();
    }
    return s;
  }

 private:
  Eigen::Vector3d normal3() noexcept { return {rng_.normal(), rng_.normal(), rng_.normal()}; }

  ImuConfig params_;
  std::uint64_t seed_;
  Rng rng_;
  Eigen::Vector3d gyro_bias_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias_ = Eigen::Vector3d::Zero();
  double last_t_s_ = -1.0;
};

}  // namespace racetick::sim
