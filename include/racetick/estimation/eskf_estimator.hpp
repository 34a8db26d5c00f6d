// EskfEstimator: the StateEstimator of an IMU-only host (VQ2). An error-state Kalman filter over
// attitude, velocity, position, gyro and accelerometer biases, propagated with every IMU sample
// (trapezoidal), corrected per sample by a rotor-drag model of the horizontal specific force (so
// tilt and velocity stay observable between gate fixes) and per frame by each gate fix: the
// square-PnP gate pose against the map gate nearest the prediction (Mahalanobis-gated, any of the
// square's eight labellings; a pose whose rotation fails can still give its centre alone). A gate seen
// but matched to no map gate (or flown without a map) still gives velocity: two sightings of the same
// static object 0.4-1 s apart measure how far the drone moved (a relative update).
// A late fix (captured before the filter's time) is taken at its capture time: back to the state
// then, the fix, the IMU and the fixes since re-run. Starts at the map's start pose, tilt from the first
// accelerometer sample. docs/estimation.md.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <optional>
#include <utility>
#include <vector>

#include "racetick/concepts/state_estimator.hpp"
#include "racetick/core/drone_state.hpp"
#include "racetick/core/telemetry.hpp"
#include "racetick/core/track_map.hpp"
#include "racetick/estimation/detail/eskf_history.hpp"
#include "racetick/estimation/detail/eskf_propagation.hpp"
#include "racetick/estimation/detail/eskf_update.hpp"
#include "racetick/estimation/detail/gate_fix_model.hpp"
#include "racetick/estimation/eskf_config.hpp"
#include "racetick/geometry/detail/so3.hpp"

namespace racetick {

class EskfEstimator {
 public:
  using Vec3 = Eigen::Vector3d;
  using Mat3 = Eigen::Matrix3d;

  /// `map`: the track (gate poses and start pose); without one the filter starts at the origin,
  /// heading north, and takes no gate fixes (position then is not reported valid).
  explicit EskfEstimator(EskfConfig config = {}, std::optional<TrackMap> map = std::nullopt)
      : config_(config),
        map_(std::move(map)),
        history_(static_cast<std::size_t>(std::max(1, config.history_steps))) {
    reset();
  }

  [[nodiscard]] const EskfConfig& config() const noexcept { return config_; }
  [[nodiscard]] const GateFixInfo& last_fix() const noexcept { return last_fix_; }
  [[nodiscard]] const detail::EskfMatrix& covariance() const noexcept { return P_; }
  [[nodiscard]] bool initialised() const noexcept { return initialised_; }
  /// Relative (velocity) updates taken from fixes no map gate took.
  [[nodiscard]] std::uint64_t relative_updates() const noexcept { return memory_.relative_accepted; }
  /// Fixes taken for the gate centre alone (their rotation failed the gate; EskfConfig::fix_position_chi2).
  [[nodiscard]] std::uint64_t position_fixes() const noexcept { return memory_.position_accepted; }
  /// Fixes dropped as a gate's outer frame seen as an opening (EskfConfig::outer_frame_ratio).
  [[nodiscard]] std::uint64_t outer_frame_fixes() const noexcept { return memory_.outer_frame; }
  /// Relocalisations: fixes accepted after the uncertainty was widened (see EskfConfig).
  [[nodiscard]] std::uint64_t relocalisations() const noexcept { return memory_.relocalisations; }
  /// Late fixes taken at their capture time, and late fixes dropped (older than the history or than
  /// max_fix_delay_s).
  [[nodiscard]] std::uint64_t late_fixes() const noexcept { return late_taken_; }
  [[nodiscard]] std::uint64_t late_fixes_dropped() const noexcept { return late_dropped_; }
  /// Propagation steps with an impact sample (EskfConfig::impact_accel_mps2), replays included.
  [[nodiscard]] std::uint64_t impact_steps() const noexcept { return impact_steps_; }

  void reset() noexcept {
    initialised_ = false;
    q_wb_.setIdentity();
    v_.setZero();
    p_.setZero();
    bg_.setZero();
    ba_.setZero();
    P_.setZero();
    t_s_ = 0.0;
    last_ = ImuSample{};
    have_last_ = false;
    last_fix_ = GateFixInfo{};
    memory_ = detail::EskfUpdateMemory{};
    history_.clear();
    late_taken_ = 0;
    late_dropped_ = 0;
    impact_steps_ = 0;
  }

  /// Starts the filter at rest at `T_world_body` (tilt from `accel_frd_mps2`, the specific force at
  /// rest: the heading of T_world_body is kept, its tilt replaced).
  void initialise(double t_s, const Eigen::Isometry3d& T_world_body, const Vec3& accel_frd_mps2) noexcept {
    const Mat3 R0 = T_world_body.linear();
    const double yaw = std::atan2(R0(1, 0), R0(0, 0));
    double roll = 0.0;
    double pitch = 0.0;
    if (accel_frd_mps2.allFinite() && accel_frd_mps2.norm() > 0.5 * gravity_mps2) {
      const Vec3 down = -accel_frd_mps2.normalized();  // world down in the body frame
      roll = std::atan2(down.y(), down.z());
      pitch = std::atan2(-down.x(), std::hypot(down.y(), down.z()));
    }
    q_wb_ = Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
            Eigen::AngleAxisd(roll, Vec3::UnitX());
    p_ = T_world_body.translation();
    v_.setZero();
    bg_.setZero();
    ba_.setZero();
    P_.setZero();
    const auto sq = [](double s) { return s * s; };
    // Tilt about body x, y; yaw about world z (mapped into the body-frame error).
    const Mat3 R = q_wb_.toRotationMatrix();
    const Mat3 P_att_world = Eigen::Vector3d(sq(config_.init_tilt_sigma_rad), sq(config_.init_tilt_sigma_rad),
                                             sq(config_.init_yaw_sigma_rad))
                                 .asDiagonal();
    P_.block<3, 3>(0, 0) = R.transpose() * P_att_world * R;
    P_.block<3, 3>(3, 3) = Mat3::Identity() * sq(config_.init_velocity_sigma_mps);
    P_.block<3, 3>(6, 6) = Mat3::Identity() * sq(config_.init_position_sigma_m);
    P_.block<3, 3>(9, 9) = Mat3::Identity() * sq(config_.init_gyro_bias_sigma_radps);
    P_.block<3, 3>(12, 12) = Mat3::Identity() * sq(config_.init_accel_bias_sigma_mps2);
    t_s_ = t_s;
    initialised_ = true;
  }

  /// Starts the filter at a known state (a host or a test that knows it), initial covariance as
  /// initialise().
  void initialise_at(double t_s, const Eigen::Quaterniond& q_wb, const Vec3& p_world_ned_m,
                     const Vec3& v_world_ned_mps) noexcept {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q_wb.normalized().toRotationMatrix();
    T.translation() = p_world_ned_m;
    initialise(t_s, T, Vec3::Constant(std::numeric_limits<double>::quiet_NaN()));
    q_wb_ = q_wb.normalized();  // the full attitude, not only its heading
    v_ = v_world_ned_mps;
    have_last_ = false;
    restart_history();
  }

  void propagate(const ImuSample& s) noexcept {
    if (!std::isfinite(s.t_s) || !s.omega_frd_radps.allFinite() || !s.accel_frd_mps2.allFinite()) return;
    if (!initialised_) {
      initialise(s.t_s, map_ ? map_->T_world_start() : Eigen::Isometry3d::Identity(), s.accel_frd_mps2);
      last_ = s;
      have_last_ = true;
      restart_history();
      return;
    }
    imu_step(s);
  }

  /// The host's telemetry: brings the state to its time (the last IMU sample held).
  void telemetry_update(const Telemetry& tel) noexcept {
    if (!initialised_ || !std::isfinite(tel.t_s)) return;
    advance_to(tel.t_s);
  }

  /// A gate fix at its capture time fix.t_s: later than the filter, the state is brought to it; earlier
  /// (a late frame), the filter goes back to it (see EskfConfig::max_fix_delay_s).
  void gate_update(const GateFix& fix) noexcept {
    last_fix_ = GateFixInfo{};
    if (!initialised_) return;
    if (!fix.pose_cam.p_cam_gate_m.allFinite() || !(fix.pose_cam.p_cam_gate_m.z() > 0.0) ||
        !fix.pose_cam.R_cam_gate.allFinite() || !fix.T_body_cam.matrix().allFinite() ||
        !std::isfinite(fix.t_s) || !(fix.confidence >= config_.min_fix_confidence)) {
      last_fix_.result = GateFixInfo::Result::invalid;
      return;
    }
    if (fix.t_s < t_s_ && config_.max_fix_delay_s > 0.0) {
      late_gate_update(fix);
      return;
    }
    advance_to(fix.t_s);
    after_fix(fix);
  }

  [[nodiscard]] DroneState state() const noexcept {
    DroneState s;
    s.t_s = t_s_;
    s.q_wb = q_wb_;
    s.p_world_ned_m = p_;
    s.v_world_ned_mps = v_;
    s.gyro_bias_radps = bg_;
    s.accel_bias_mps2 = ba_;
    s.attitude_valid = initialised_;
    s.velocity_valid = initialised_;
    s.position_valid = initialised_ && map_.has_value();
    s.estimated = true;
    s.attitude_sigma_rad = std::sqrt(std::max(0.0, P_.block<3, 3>(0, 0).trace() / 3.0));
    s.velocity_sigma_mps = std::sqrt(std::max(0.0, P_.block<3, 3>(3, 3).trace() / 3.0));
    s.position_sigma_m = std::sqrt(std::max(0.0, P_.block<3, 3>(6, 6).trace() / 3.0));
    s.last_fix_gate = memory_.last_fix_gate;
    s.last_fix_t_s = memory_.last_fix_t_s;
    s.fixes_accepted = memory_.accepted;
    s.fixes_rejected = memory_.rejected;
    return s;
  }

 private:
  // One IMU sample: trapezoidal propagation from the held sample, then the drag update.
  void imu_step(const ImuSample& s) noexcept {
    if (!have_last_) {  // started by initialise_at: this sample is the first of the interval
      last_ = s;
      have_last_ = true;
    }
    const double dt = s.t_s - t_s_;
    if (dt > 0.0) {
      predict(std::min(dt, config_.max_imu_dt_s), last_, s);
      t_s_ = s.t_s;
    }
    last_ = s;
    if (dt > 0.0) drag_update(s);
    history_.push(detail::EskfStep{detail::EskfStepKind::imu, s}, snapshot());
  }

  // The fix at the filter's time: association, relocalisation, the update (or a relative update).
  void fix_update(const GateFix& fix) noexcept {
    if (!map_ || map_->gates.empty()) {
      relative_update(fix);
      return;
    }
    const Mat3 R_wb = q_wb_.toRotationMatrix();
    detail::GateFixCandidate c =
        detail::associate_gate(P_, R_wb, p_, fix.T_body_cam, map_->gates, fix.pose_cam, config_.fix);
    if (explained_as_outer_frame(R_wb, fix, c)) return;
    if ((c.gate < 0 || !(c.mahalanobis2 < config_.fix_gate_chi2)) && fix.expected_gate >= 0 &&
        config_.relocalise_after_rejections > 0 &&
        memory_.consecutive_rejected + 1 >= config_.relocalise_after_rejections) {
      // Lost: widen what a wrong map, calibration or divergence would have made wrong and retry, but
      // only the gate the race flies next may take the fix (a wide filter would match any gate).
      const detail::EskfMatrix P_kept = P_;
      widen_for_relocalisation(R_wb);
      const detail::GateFixCandidate w =
          detail::associate_gate(P_, R_wb, p_, fix.T_body_cam, map_->gates, fix.pose_cam, config_.fix);
      if (w.gate == fix.expected_gate && w.mahalanobis2 < config_.fix_gate_chi2) {
        c = w;
        ++memory_.relocalisations;
      } else {
        P_ = P_kept;
      }
      memory_.consecutive_rejected = 0;  // widen again only after as many rejections more
    }
    last_fix_.gate = c.gate;
    last_fix_.mahalanobis2 = c.mahalanobis2;
    if (c.gate < 0 || !(c.mahalanobis2 < config_.fix_gate_chi2)) {
      if (position_update(R_wb, fix)) return;
      last_fix_.result = GateFixInfo::Result::rejected;
      ++memory_.rejected;
      ++memory_.consecutive_rejected;
      relative_update(fix);
      return;
    }
    memory_.consecutive_rejected = 0;
    detail::EskfVector dx;
    if (!detail::eskf_update<6>(P_, c.r, c.H, c.Rn, dx)) {
      last_fix_.result = GateFixInfo::Result::invalid;
      return;
    }
    inject(dx);
    last_fix_.result = GateFixInfo::Result::accepted;
    memory_.last_fix_gate = c.gate;
    memory_.last_fix_t_s = fix.t_s;
    ++memory_.accepted;
  }

  // True (and the fix recorded as dropped) when the map explains the fix better as a gate's outer
  // frame seen as an opening: the pose with its position scaled by EskfConfig::outer_frame_ratio
  // passes the 6-dof gate closer than `inner` does by outer_frame_penalty, or, `inner` failing that
  // gate, its centre passes the position gate closer than the unscaled centre by as much. The
  // rotation is the same either way.
  bool explained_as_outer_frame(const Mat3& R_wb, const GateFix& fix,
                                const detail::GateFixCandidate& inner) noexcept {
    const double k = config_.outer_frame_ratio;
    if (!(k > 1.0) || !std::isfinite(k)) return false;
    GatePose outer = fix.pose_cam;
    outer.p_cam_gate_m *= k;
    // Most fixes are openings, and no gate stands where their outer-frame reading puts one: gates
    // whose centre cannot pass the gates are not tried (detail::CentreBound).
    const double m2_max = std::max(config_.fix_gate_chi2, config_.fix_position_chi2);
    int gate = -1;
    double m2 = 0.0;
    const detail::GateFixCandidate o =
        detail::associate_gate(P_, R_wb, p_, fix.T_body_cam, map_->gates, outer, config_.fix, m2_max);
    const bool inner_passes = inner.gate >= 0 && inner.mahalanobis2 < config_.fix_gate_chi2;
    if (o.gate >= 0 && o.mahalanobis2 < config_.fix_gate_chi2 &&
        o.mahalanobis2 + config_.outer_frame_penalty < inner.mahalanobis2) {
      gate = o.gate;
      m2 = o.mahalanobis2;
    } else if (!inner_passes && config_.fix_position_chi2 > 0.0) {
      const detail::GatePositionCandidate po = detail::associate_gate_position(
          P_, R_wb, p_, fix.T_body_cam, map_->gates, outer, config_.fix, m2_max);
      if (po.gate < 0 || !(po.mahalanobis2 < config_.fix_position_chi2)) return false;
      const detail::GatePositionCandidate pi = detail::associate_gate_position(
          P_, R_wb, p_, fix.T_body_cam, map_->gates, fix.pose_cam, config_.fix);
      if (!(po.mahalanobis2 + config_.outer_frame_penalty < pi.mahalanobis2)) return false;
      gate = po.gate;
      m2 = po.mahalanobis2;
    } else {
      return false;
    }
    last_fix_.result = GateFixInfo::Result::outer_frame;
    last_fix_.gate = gate;
    last_fix_.mahalanobis2 = m2;
    ++memory_.outer_frame;
    return true;
  }

  // The fix's gate centre alone (its rotation dropped), against the map gate nearest in position:
  // taken when it passes fix_position_chi2. False when off, no gate is near or the update failed.
  bool position_update(const Mat3& R_wb, const GateFix& fix) noexcept {
    if (!(config_.fix_position_chi2 > 0.0)) return false;
    const detail::GatePositionCandidate c =
        detail::associate_gate_position(P_, R_wb, p_, fix.T_body_cam, map_->gates, fix.pose_cam, config_.fix);
    if (c.gate < 0 || !(c.mahalanobis2 < config_.fix_position_chi2)) return false;
    detail::EskfVector dx;
    if (!detail::eskf_update<3>(P_, c.r, c.H, c.Rn, dx)) return false;
    inject(dx);
    last_fix_.result = GateFixInfo::Result::accepted_position;
    last_fix_.gate = c.gate;
    last_fix_.mahalanobis2 = c.mahalanobis2;
    memory_.consecutive_rejected = 0;
    memory_.last_fix_gate = c.gate;
    memory_.last_fix_t_s = fix.t_s;
    ++memory_.accepted;
    ++memory_.position_accepted;
    return true;
  }

  // A fix captured before the filter's time: back to the snapshot at or before the capture time,
  // the last partial step held up to it, the fix taken there, the steps since re-run (their IMU
  // samples, the frame times held to, the fixes taken since: each sees the state the late fix left,
  // and is counted once). docs/estimation.md, "Late gate fixes".
  void late_gate_update(const GateFix& fix) noexcept {
    const long i = history_.empty() ? -1 : history_.find(fix.t_s);
    if (i < 0 || fix.t_s < t_s_ - config_.max_fix_delay_s) {
      last_fix_.result = GateFixInfo::Result::late_dropped;
      ++late_dropped_;
      return;
    }
    std::size_t n = 0;
    const detail::EskfStep* steps = nullptr;
    restore(history_.rewind(static_cast<std::size_t>(i), n, steps));
    advance_to(fix.t_s);
    after_fix(fix);
    const GateFixInfo late = last_fix_;  // what this fix did (the re-run ones overwrite it)
    for (std::size_t k = 0; k < n; ++k) {
      switch (steps[k].kind) {
        case detail::EskfStepKind::imu: imu_step(steps[k].sample); break;
        case detail::EskfStepKind::hold: advance_to(steps[k].sample.t_s); break;
        case detail::EskfStepKind::fix: after_fix(steps[k].fix); break;
        case detail::EskfStepKind::start: break;
      }
    }
    last_fix_ = late;
    ++late_taken_;
  }

  // The fix at the filter's time, kept in the history as a step (a late fix older than it re-runs it).
  void after_fix(const GateFix& fix) noexcept {
    fix_update(fix);
    history_.push(detail::EskfStep{detail::EskfStepKind::fix, last_, fix}, snapshot());
  }

  [[nodiscard]] detail::EskfSnapshot snapshot() const noexcept {
    return detail::EskfSnapshot{t_s_, q_wb_, v_, p_, bg_, ba_, P_, last_, have_last_, memory_};
  }
  void restore(const detail::EskfSnapshot& x) noexcept {
    t_s_ = x.t_s;
    q_wb_ = x.q_wb;
    v_ = x.v_world_ned_mps;
    p_ = x.p_world_ned_m;
    bg_ = x.gyro_bias_radps;
    ba_ = x.accel_bias_mps2;
    P_ = x.P;
    last_ = x.last;
    have_last_ = x.have_last;
    memory_ = x.memory;
  }
  void restart_history() noexcept {
    history_.clear();
    history_.push(detail::EskfStep{}, snapshot());
  }

  // Nominal-state integration over [t, t + dt] with the mean of the two samples, and the error
  // covariance: P <- F P F^T + Q (docs/estimation.md, "Propagation").
  // An impact sample (EskfConfig::impact_accel_mps2) is integrated clamped, and widens P.
  void predict(double dt, const ImuSample& a, const ImuSample& b) noexcept {
    const detail::EskfProcessNoise n{config_.gyro_noise_radps, config_.accel_noise_mps2,
                                     config_.gyro_bias_walk_radps_sqrt_s,
                                     config_.accel_bias_walk_mps2_sqrt_s};
    if (!is_impact(a) && !is_impact(b)) {
      detail::eskf_predict(dt, a, b, bg_, ba_, n, q_wb_, v_, p_, P_);
      return;
    }
    detail::eskf_predict(dt, clamped(a), clamped(b), bg_, ba_, n, q_wb_, v_, p_, P_);
    const double sv = config_.impact_velocity_sigma_mps, sa = config_.impact_attitude_sigma_rad;
    P_.block<3, 3>(0, 0).diagonal().array() += sa * sa;
    P_.block<3, 3>(3, 3).diagonal().array() += sv * sv;
    ++impact_steps_;
  }

  [[nodiscard]] bool is_impact(const ImuSample& s) const noexcept {
    return config_.impact_accel_mps2 > 0.0 && s.accel_frd_mps2.norm() > config_.impact_accel_mps2;
  }
  [[nodiscard]] ImuSample clamped(ImuSample s) const noexcept {
    if (is_impact(s)) s.accel_frd_mps2 *= config_.impact_accel_mps2 / s.accel_frd_mps2.norm();
    return s;
  }

  // Holds the last sample up to t (the frame's time lies between IMU samples).
  void advance_to(double t_s) noexcept {
    const double dt = t_s - t_s_;
    if (!(dt > 0.0) || !have_last_) return;
    predict(std::min(dt, config_.max_imu_dt_s), last_, last_);
    t_s_ = t_s;
    ImuSample held = last_;
    held.t_s = t_s;
    history_.push(detail::EskfStep{detail::EskfStepKind::hold, held}, snapshot());
  }

  // Rotor drag: the horizontal specific force is -k(v_b) v_b (docs/estimation.md, "Drag update").
  void drag_update(const ImuSample& s) noexcept {
    if (!(config_.drag_sigma_mps2 > 0.0) || is_impact(s)) return;
    Eigen::Matrix<double, 2, 1> r;
    Eigen::Matrix<double, 2, detail::eskf_dim> H;
    detail::drag_measurement(q_wb_, v_, ba_, s.accel_frd_mps2, config_.drag_linear_per_s,
                             config_.drag_cubic_s_per_m2, r, H);
    const Eigen::Matrix2d Rn =
        Eigen::Matrix2d::Identity() * (config_.drag_sigma_mps2 * config_.drag_sigma_mps2);
    detail::EskfVector dx;
    if (detail::eskf_update<2>(P_, r, H, Rn, dx)) inject(dx);
  }

  // Two sightings of one static object: the drone moved by w1 - w2 in between, so the mean velocity
  // over the baseline is (w1 - w2) / dt; the filter's is (v1 + v) / 2. Over a baseline under a second
  // the velocity error is nearly constant (v - v1 is the IMU's, well known), so the residual is the
  // current velocity's error: H = I on dv (docs/estimation.md, "Relative update"). Only velocity is
  // corrected: the object's place in the world is unknown.
  void relative_update(const GateFix& fix) noexcept {
    if (!(config_.relative_chi2 > 0.0)) return;
    const detail::Sighting now =
        detail::sighting_of(fix.pose_cam, fix.T_body_cam, fix.t_s, q_wb_, p_, v_, P_, config_.fix);
    const double dt = now.t_s - memory_.sighting.t_s;
    const bool same = memory_.sighting.valid && dt >= 0.0 && dt <= config_.relative_max_baseline_s &&
                      (now.g_world_m - memory_.sighting.g_world_m).norm() <= config_.relative_match_m;
    if (!same) {
      memory_.sighting = now;
      return;
    }
    if (dt < config_.relative_min_baseline_s) return;  // wait for a baseline the noise allows
    const Vec3 r =
        (memory_.sighting.w_world_m - now.w_world_m) / dt - 0.5 * (memory_.sighting.v_world_mps + v_);
    Eigen::Matrix<double, 3, detail::eskf_dim> H = Eigen::Matrix<double, 3, detail::eskf_dim>::Zero();
    H.block<3, 3>(0, 3) = Mat3::Identity();
    const Mat3 Rn = (memory_.sighting.C_m2 + now.C_m2) / (dt * dt);
    memory_.sighting = now;
    if (!(detail::mahalanobis2<3>(P_, r, H, Rn) < config_.relative_chi2)) return;
    detail::EskfVector dx;
    if (!detail::eskf_update<3>(P_, r, H, Rn, dx)) return;
    inject(dx);
    memory_.sighting.v_world_mps = v_;
    ++memory_.relative_accepted;
  }

  void widen_for_relocalisation(const Mat3& R_wb) noexcept {
    const auto sq = [](double x) { return x * x; };
    P_.block<3, 3>(6, 6).diagonal().array() += sq(config_.relocalise_position_sigma_m);
    P_.block<3, 3>(3, 3).diagonal().array() += sq(config_.relocalise_velocity_sigma_mps);
    // Heading about world down, in the body-frame attitude error.
    const Vec3 z_body = R_wb.transpose() * Vec3::UnitZ();
    P_.block<3, 3>(0, 0) += sq(config_.relocalise_yaw_sigma_rad) * z_body * z_body.transpose();
  }

  void inject(const detail::EskfVector& dx) noexcept {
    q_wb_ = (q_wb_ * detail::exp_quat(dx.segment<3>(0))).normalized();
    v_ += dx.segment<3>(3);
    p_ += dx.segment<3>(6);
    bg_ += dx.segment<3>(9);
    ba_ += dx.segment<3>(12);
  }

  EskfConfig config_;
  std::optional<TrackMap> map_;
  bool initialised_ = false;
  Eigen::Quaterniond q_wb_ = Eigen::Quaterniond::Identity();
  Vec3 v_ = Vec3::Zero();
  Vec3 p_ = Vec3::Zero();
  Vec3 bg_ = Vec3::Zero();
  Vec3 ba_ = Vec3::Zero();
  detail::EskfMatrix P_ = detail::EskfMatrix::Zero();
  double t_s_ = 0.0;
  ImuSample last_{};
  bool have_last_ = false;
  GateFixInfo last_fix_{};
  /// The updates' memory: last sighting, rejection streak, last fix, counters (kept in snapshots).
  detail::EskfUpdateMemory memory_{};
  detail::EskfHistory history_;
  std::uint64_t late_taken_ = 0;
  std::uint64_t late_dropped_ = 0;
  std::uint64_t impact_steps_ = 0;
};

static_assert(StateEstimator<EskfEstimator>);

}  // namespace racetick
