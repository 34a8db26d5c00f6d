// IgppFuser: inertial gate-pose propagation (IGPP), a Kalman filter over the target gate's position
// relative to the drone, the drone's velocity and the accelerometer bias. Propagated with every
// IMU sample, updated by vision with noise that grows with range and falls with confidence, gated
// by Mahalanobis distance; predicts through dropouts and the close-range blind spot and gives the
// closing rate. Models racetick::Fuser.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "racetick/concepts/fuser.hpp"
#include "racetick/core/fused_gate.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick {

struct IgppConfig {
  // Vision noise model: the gate's range comes from its apparent size s = f*S/r, so a corner
  // error sigma_px moves the range by sigma_px*r^2/(f*S) (grows with r^2); the bearing by
  // sigma_px*r/f (grows with r).
  double focal_px = 320.0;       ///< camera focal length (the fuser does not see the camera)
  double gate_size_m = 1.5;      ///< inner opening side
  double corner_noise_px = 0.5;  ///< assumed corner noise
  double range_noise_gain = 1.0;
  double lateral_noise_gain = 1.0;
  double refined_range_factor = 0.5;  ///< SAMD-refined ranges are this much tighter
  double min_sigma_m = 0.03;
  double min_confidence = 0.1;  ///< sigma /= max(confidence, this)

  // Process noise (continuous-time spectral densities).
  double accel_noise_m2ps3 = 0.001;     ///< white acceleration error (IMU noise, vibration, model)
  double accel_bias_walk_m2ps5 = 1e-4;  ///< accelerometer bias random walk
  double position_noise_m2ps = 1e-3;    ///< attitude error, gate not quite fixed

  // Initial uncertainty.
  double initial_velocity_sigma_mps = 6.0;
  double initial_bias_sigma_mps2 = 0.3;

  double gate_chi2 = 16.27;       ///< Mahalanobis gate, 3 dof, 99.9 %
  int max_rejections = 4;         ///< that many consecutive rejected frames: re-initialise on vision
  double max_prediction_s = 2.0;  ///< estimate() is invalid after this long without vision
  /// A target seeded from a map prior (seed_target) and not yet seen stays valid this long: the
  /// drone may have to turn for a second or two before the next gate comes into view.
  double max_prior_prediction_s = 4.0;
  double max_imu_dt_s = 0.1;  ///< a larger IMU gap is bridged at constant velocity
  /// IMU samples and host velocities beyond these are broken sensor data and ignored (as a
  /// non-finite sample is): a racing quad stays far below them, even in a crash.
  double max_accel_mps2 = 1000.0;
  double max_rate_radps = 100.0;
  double max_speed_mps = 300.0;

  // Gate orientation: exponential smoothing of the through-axis, weighted by confidence and range.
  double normal_gain = 0.5;
  double normal_gain_range_m = 8.0;  ///< beyond this the gain falls with (r0/r)^2
  double normal_max_jump_rad = 1.0;  ///< a PnP normal further than this from the track is ignored
};

/// Diagnostics of the last vision update.
struct IgppUpdateInfo {
  enum class Result : std::uint8_t { none, initialised, accepted, rejected, reinitialised, invalid, seeded };
  Result result = Result::none;
  double mahalanobis2 = 0.0;
  int consecutive_rejections = 0;
};

class IgppFuser {
 public:
  using Vec3 = Eigen::Vector3d;
  using Mat3 = Eigen::Matrix3d;
  using Vec9 = Eigen::Matrix<double, 9, 1>;
  using Mat9 = Eigen::Matrix<double, 9, 9>;

  explicit IgppFuser(IgppConfig config = {}) noexcept : config_(config) { clear_all(); }

  [[nodiscard]] const IgppConfig& config() const noexcept { return config_; }
  [[nodiscard]] const IgppUpdateInfo& last_update() const noexcept { return info_; }
  [[nodiscard]] bool has_target() const noexcept { return has_target_; }
  [[nodiscard]] Vec3 accel_bias_mps2() const noexcept { return x_.tail<3>(); }

  /// One IMU sample. The attitude comes from the sample's q_wb (RaceTick gives the StateEstimator's);
  /// a sample without one, or a host that repeats the same q_wb for every sample between frames,
  /// gets its gyro integrated instead.
  void propagate(const ImuSample& s) noexcept {
    if (!s.accel_frd_mps2.allFinite() || !s.omega_frd_radps.allFinite() || !std::isfinite(s.t_s)) return;
    if (!(s.accel_frd_mps2.norm() <= config_.max_accel_mps2) ||
        !(s.omega_frd_radps.norm() <= config_.max_rate_radps)) {
      return;
    }
    // Without an attitude the last one counts as repeated: the gyro is integrated.
    const Eigen::Quaterniond q_in =
        s.q_wb && finite_unit(*s.q_wb) ? s.q_wb->normalized() : (started_ ? last_q_in_ : q_wb_);
    if (!started_) {
      started_ = true;
      t_s_ = s.t_s;
      q_wb_ = q_in;
      last_q_in_ = q_in;
      return;
    }
    double dt = s.t_s - t_s_;
    if (!(dt > 0.0)) {
      if (q_in.coeffs() != last_q_in_.coeffs()) q_wb_ = q_in;
      last_q_in_ = q_in;
      return;
    }
    if (q_in.coeffs() != last_q_in_.coeffs()) {
      q_wb_ = q_in;
    } else {
      const Vec3 dtheta = s.omega_frd_radps * dt;
      const double angle = dtheta.norm();
      if (angle > 1e-12)
        q_wb_ = (q_wb_ * Eigen::Quaterniond(Eigen::AngleAxisd(angle, dtheta / angle))).normalized();
    }
    last_q_in_ = q_in;
    Vec3 a_world = Vec3::Zero();
    bool use_accel = true;
    if (dt > config_.max_imu_dt_s) use_accel = false;  // a gap: do not trust one sample for it
    if (use_accel) {
      a_world = q_wb_.toRotationMatrix() * (s.accel_frd_mps2 - x_.tail<3>()) + Vec3(0.0, 0.0, gravity_mps2);
    }
    predict(dt, a_world, use_accel);
    t_s_ = s.t_s;
    restart_if_non_finite();
  }

  /// One vision measurement of the target: p_cam_gate (after SAMD when it refined) and R_cam_gate.
  void vision_update(const VisionMeasurement& m) noexcept {
    info_.result = IgppUpdateInfo::Result::invalid;
    const Vec3 p_cam = m.pose_cam.p_cam_gate_m;
    if (!p_cam.allFinite() || !(p_cam.z() > 0.0) || !m.pose_cam.R_cam_gate.allFinite() ||
        !m.T_body_cam.matrix().allFinite()) {
      return;
    }
    if (started_ && m.t_s > t_s_ && m.t_s - t_s_ < config_.max_prediction_s) {
      predict(m.t_s - t_s_, Vec3::Zero(), false);  // catch up at constant velocity
      t_s_ = m.t_s;
    }
    if (!started_) {
      started_ = true;
      t_s_ = m.t_s;
    }
    const Mat3 R_wb = q_wb_.toRotationMatrix();
    const Mat3 R_wc = R_wb * m.T_body_cam.linear();
    const Vec3 z_world = R_wb * (m.T_body_cam * p_cam);
    const Mat3 R_meas = R_wc * camera_noise(p_cam, m.confidence, m.depth_refined) * R_wc.transpose();
    const Vec3 n_meas = R_wc * m.pose_cam.R_cam_gate.col(2);

    if (!has_target_) {
      initialise_target(z_world, R_meas, n_meas, m.t_s);
      info_ = {IgppUpdateInfo::Result::initialised, 0.0, 0};
      return;
    }
    const Vec3 y = z_world - x_.head<3>();
    const Mat3 S = P_.topLeftCorner<3, 3>() + R_meas;
    const Mat3 S_inv = S.inverse();
    const double d2 = y.dot(S_inv * y);
    if (!(d2 <= config_.gate_chi2)) {
      ++rejections_;
      // A fresh map prior is not thrown away for what may be another gate seen through this one;
      // once it has aged out, vision may start the track again.
      const bool prior_fresh = prior_only_ && m.t_s - t_vision_s_ <= config_.max_prior_prediction_s;
      if (rejections_ >= config_.max_rejections && !prior_fresh) {
        // The track has lost the gate it sees (or follows the wrong one): start again from vision.
        initialise_target(z_world, R_meas, n_meas, m.t_s);
        info_ = {IgppUpdateInfo::Result::reinitialised, d2, rejections_};
        rejections_ = 0;
        return;
      }
      info_ = {IgppUpdateInfo::Result::rejected, d2, rejections_};
      return;
    }
    rejections_ = 0;
    // K = P H^T S^-1 with H = [I 0 0]; Joseph form keeps P symmetric positive definite.
    const Eigen::Matrix<double, 9, 3> K = P_.leftCols<3>() * S_inv;
    x_ += K * y;
    Mat9 IKH = Mat9::Identity();
    IKH.leftCols<3>() -= K;
    P_ = IKH * P_ * IKH.transpose() + K * R_meas * K.transpose();
    symmetrise();
    update_normal(n_meas, z_world.norm(), m.confidence);
    t_vision_s_ = m.t_s;
    prior_only_ = false;
    info_ = {IgppUpdateInfo::Result::accepted, d2, 0};
    restart_if_non_finite();
  }

  /// A new target from a map prior (RaceTick calls this after a pass, or at the start, when the host
  /// gave it a TrackMap): the gate at p_world_gate_rel_m (gate minus drone, world-aligned NED axes)
  /// with covariance P_world_m2, through-axis n_world. The drone velocity and IMU bias are kept; the
  /// first vision fix of the gate is then a gated Kalman update, not a re-initialisation.
  void seed_target(const Vec3& p_world_gate_rel_m, const Mat3& P_world_m2, const Vec3& n_world,
                   double t_s) noexcept {
    if (!p_world_gate_rel_m.allFinite() || !P_world_m2.allFinite() || !(P_world_m2.trace() > 0.0) ||
        !std::isfinite(t_s)) {
      return;
    }
    x_.head<3>() = p_world_gate_rel_m;
    P_.topRows<3>().setZero();
    P_.leftCols<3>().setZero();
    P_.topLeftCorner<3, 3>() = 0.5 * (P_world_m2 + P_world_m2.transpose());
    n_world_ = n_world.allFinite() && n_world.norm() > 1e-9 ? oriented(n_world, p_world_gate_rel_m)
                                                            : Vec3(p_world_gate_rel_m.normalized());
    has_target_ = true;
    prior_only_ = true;
    rejections_ = 0;
    t_vision_s_ = t_s;
    if (!started_) {
      started_ = true;
      t_s_ = t_s;
    }
    info_ = {IgppUpdateInfo::Result::seeded, 0.0, 0};
  }

  /// True while the target comes from a map prior alone (seeded, not yet seen).
  [[nodiscard]] bool prior_only() const noexcept { return has_target_ && prior_only_; }

  /// Drone velocity from the host (VQ1 telemetry), body FRD; optional.
  void velocity_update(const Vec3& v_body_mps, double sigma_mps = 0.2) noexcept {
    velocity_update_world(q_wb_.toRotationMatrix() * v_body_mps, sigma_mps);
  }
  /// Drone velocity from the host, world NED; optional.
  void velocity_update_world(const Vec3& v_world_ned_mps, double sigma_mps = 0.2) noexcept {
    if (!v_world_ned_mps.allFinite() || !(v_world_ned_mps.norm() <= config_.max_speed_mps) ||
        !(sigma_mps > 0.0))
      return;
    const Vec3 y = v_world_ned_mps - x_.segment<3>(3);
    const Mat3 R = Mat3::Identity() * sigma_mps * sigma_mps;
    const Mat3 S_inv = (P_.block<3, 3>(3, 3) + R).inverse();
    const Eigen::Matrix<double, 9, 3> K = P_.middleCols<3>(3) * S_inv;
    x_ += K * y;
    Mat9 IKH = Mat9::Identity();
    IKH.middleCols<3>(3) -= K;
    P_ = IKH * P_ * IKH.transpose() + K * R * K.transpose();
    symmetrise();
    restart_if_non_finite();
  }

  /// Times the filter overflowed (finite but absurd inputs such as a 1e300 s gap between samples)
  /// and started again from nothing, rather than carry a non-finite state for the rest of the run.
  [[nodiscard]] std::uint64_t non_finite_restarts() const noexcept { return non_finite_restarts_; }

  [[nodiscard]] FusedGate estimate(double t_s) const noexcept {
    FusedGate g;
    g.t_s = t_s;
    if (!has_target_) return g;
    Vec3 p = x_.head<3>();
    const Vec3 v = x_.segment<3>(3);
    Mat3 P_pp = P_.topLeftCorner<3, 3>();
    const double dt = std::isfinite(t_s) ? t_s - t_s_ : 0.0;
    if (dt > 0.0 && dt < config_.max_prediction_s) {
      // Constant-velocity extrapolation from the last IMU sample.
      p -= v * dt;
      P_pp += -dt * (P_.block<3, 3>(0, 3) + P_.block<3, 3>(3, 0)) + dt * dt * P_.block<3, 3>(3, 3) +
              Mat3::Identity() * (config_.accel_noise_m2ps3 * dt * dt * dt / 3.0);
    }
    const Mat3 R_bw = q_wb_.toRotationMatrix().transpose();
    g.age_s = std::max(0.0, t_s - t_vision_s_);
    const double max_age_s = prior_only_ ? config_.max_prior_prediction_s : config_.max_prediction_s;
    g.p_body_gate_m = R_bw * p;
    g.v_body_mps = R_bw * v;
    g.n_body_gate = R_bw * n_world_;
    g.P_position_m2 = R_bw * P_pp * R_bw.transpose();
    const double r = p.norm();
    // d|p|/dt = p.p'/|p| with p' = -v (the gate is fixed in the world); rotation does not change |p|.
    g.closing_rate_mps = r > 1e-6 ? p.dot(v) / r : 0.0;
    // Valid only when every output is finite (a huge but finite state can overflow on the way).
    g.valid = g.age_s <= max_age_s && g.p_body_gate_m.allFinite() && std::isfinite(g.range_m()) &&
              g.v_body_mps.allFinite() && g.n_body_gate.allFinite() && g.P_position_m2.allFinite() &&
              std::isfinite(g.closing_rate_mps);
    return g;
  }

  /// New target (gate passed): forget the gate, keep the drone's velocity and the IMU bias.
  void reset() noexcept {
    has_target_ = false;
    prior_only_ = false;
    rejections_ = 0;
    info_ = IgppUpdateInfo{};
    x_.head<3>().setZero();
    P_.topRows<3>().setZero();
    P_.leftCols<3>().setZero();
    P_.topLeftCorner<3, 3>() = Mat3::Identity();
    n_world_ = q_wb_.toRotationMatrix().col(0);
  }

  /// Forget everything, velocity and bias included (a new run).
  void clear_all() noexcept {
    x_.setZero();
    P_.setZero();
    P_.topLeftCorner<3, 3>() = Mat3::Identity();
    const double sv = config_.initial_velocity_sigma_mps;
    const double sb = config_.initial_bias_sigma_mps2;
    P_.block<3, 3>(3, 3) = Mat3::Identity() * sv * sv;
    P_.block<3, 3>(6, 6) = Mat3::Identity() * sb * sb;
    q_wb_.setIdentity();
    last_q_in_.setIdentity();
    n_world_ = Vec3::UnitX();
    started_ = false;
    has_target_ = false;
    prior_only_ = false;
    rejections_ = 0;
    t_s_ = 0.0;
    t_vision_s_ = 0.0;
    info_ = IgppUpdateInfo{};
  }

  /// The filter's internal state (world-aligned axes): relative position, drone velocity.
  [[nodiscard]] Vec3 p_world_gate_rel_m() const noexcept { return x_.head<3>(); }
  [[nodiscard]] Vec3 v_world_mps() const noexcept { return x_.segment<3>(3); }
  [[nodiscard]] const Mat9& covariance() const noexcept { return P_; }

 private:
  // State x = [p (3): gate minus drone, world-aligned NED axes; v (3): drone velocity, NED;
  // b (3): accelerometer bias, body FRD]. In world-aligned axes the gate is fixed, so
  // p' = -v and v' = R_wb (a_m - b) + g: the body rotation enters through q_wb only (the same
  // thing as p' = -v_b - omega x p_b in body axes, without linearising the rotation).
  void predict(double dt, const Vec3& a_world, bool use_accel) noexcept {
    if (!has_target_) x_.head<3>().setZero();
    x_.head<3>() += -x_.segment<3>(3) * dt - 0.5 * a_world * dt * dt;
    x_.segment<3>(3) += a_world * dt;
    const Mat3 R_wb = q_wb_.toRotationMatrix();
    Mat9 F = Mat9::Identity();
    F.block<3, 3>(0, 3) = -Mat3::Identity() * dt;
    if (use_accel) {
      F.block<3, 3>(0, 6) = 0.5 * R_wb * dt * dt;
      F.block<3, 3>(3, 6) = -R_wb * dt;
    }
    P_ = F * P_ * F.transpose();
    const double qa = use_accel ? config_.accel_noise_m2ps3 : 10.0 * config_.accel_noise_m2ps3;
    const double dt2 = dt * dt;
    P_.block<3, 3>(0, 0) += Mat3::Identity() * (qa * dt2 * dt / 3.0 + config_.position_noise_m2ps * dt);
    P_.block<3, 3>(0, 3) += Mat3::Identity() * (-qa * dt2 / 2.0);
    P_.block<3, 3>(3, 0) += Mat3::Identity() * (-qa * dt2 / 2.0);
    P_.block<3, 3>(3, 3) += Mat3::Identity() * (qa * dt);
    P_.block<3, 3>(6, 6) += Mat3::Identity() * (config_.accel_bias_walk_m2ps5 * dt);
    symmetrise();
  }

  // Camera-frame measurement covariance: along the ray the size-derived range error, across it
  // the bearing error.
  [[nodiscard]] Mat3 camera_noise(const Vec3& p_cam, double confidence, bool refined) const noexcept {
    const double r = p_cam.norm();
    const Vec3 b = p_cam / r;
    const double conf = std::clamp(std::isfinite(confidence) ? confidence : 0.0, config_.min_confidence, 1.0);
    double s_range =
        config_.range_noise_gain * config_.corner_noise_px * r * r / (config_.focal_px * config_.gate_size_m);
    if (refined) s_range *= config_.refined_range_factor;
    double s_lat = config_.lateral_noise_gain * config_.corner_noise_px * r / config_.focal_px;
    s_range = std::max(s_range, config_.min_sigma_m) / conf;
    s_lat = std::max(s_lat, config_.min_sigma_m) / conf;
    return Mat3::Identity() * (s_lat * s_lat) + (s_range * s_range - s_lat * s_lat) * (b * b.transpose());
  }

  void initialise_target(const Vec3& z_world, const Mat3& R_meas, const Vec3& n_meas, double t_s) noexcept {
    x_.head<3>() = z_world;
    P_.topRows<3>().setZero();
    P_.leftCols<3>().setZero();
    P_.topLeftCorner<3, 3>() = R_meas;
    n_world_ = oriented(n_meas, z_world);
    has_target_ = true;
    prior_only_ = false;
    rejections_ = 0;
    t_vision_s_ = t_s;
  }

  // The through-axis points away from the drone: the way to fly through.
  static Vec3 oriented(const Vec3& n, const Vec3& p) noexcept {
    const Vec3 u = n.normalized();
    return u.dot(p) < 0.0 ? Vec3(-u) : u;
  }

  void update_normal(const Vec3& n_meas, double range_m, double confidence) noexcept {
    if (!n_meas.allFinite() || n_meas.norm() < 1e-9) return;
    const Vec3 n = oriented(n_meas, x_.head<3>());
    const double angle = std::atan2(n.cross(n_world_).norm(), n.dot(n_world_));
    if (angle > config_.normal_max_jump_rad) return;  // likely the wrong IPPE branch
    const double r0 = config_.normal_gain_range_m;
    const double range_w = range_m > r0 ? (r0 * r0) / (range_m * range_m) : 1.0;
    const double conf = std::clamp(std::isfinite(confidence) ? confidence : 0.0, 0.0, 1.0);
    const double gain = std::clamp(config_.normal_gain * conf * range_w, 0.02, 1.0);
    n_world_ = (n_world_ + gain * (n - n_world_)).normalized();
  }

  void symmetrise() noexcept { P_ = 0.5 * (P_ + P_.transpose()); }

  // A state or covariance that overflowed stays non-finite for good (every later product carries
  // the NaN): start again from nothing, counted.
  void restart_if_non_finite() noexcept {
    if (x_.allFinite() && P_.allFinite() && n_world_.allFinite() && q_wb_.coeffs().allFinite() &&
        std::isfinite(t_s_)) {
      return;
    }
    ++non_finite_restarts_;
    clear_all();
  }

  static bool finite_unit(const Eigen::Quaterniond& q) noexcept {
    return q.coeffs().allFinite() && q.norm() > 0.5;
  }

  IgppConfig config_;
  Vec9 x_ = Vec9::Zero();
  Mat9 P_ = Mat9::Identity();
  Eigen::Quaterniond q_wb_ = Eigen::Quaterniond::Identity();
  Eigen::Quaterniond last_q_in_ = Eigen::Quaterniond::Identity();
  Vec3 n_world_ = Vec3::UnitX();
  bool started_ = false;
  bool has_target_ = false;
  bool prior_only_ = false;  ///< target seeded from a map prior, no vision fix yet
  int rejections_ = 0;
  double t_s_ = 0.0;
  double t_vision_s_ = 0.0;
  IgppUpdateInfo info_;
  std::uint64_t non_finite_restarts_ = 0;
};

static_assert(Fuser<IgppFuser>);
static_assert(MapSeededFuser<IgppFuser>);
static_assert(VelocityAidedFuser<IgppFuser>);

}  // namespace racetick
