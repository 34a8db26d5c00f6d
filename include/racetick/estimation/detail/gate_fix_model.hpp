// The gate-fix measurement of the error-state filter and its data association. A square-PnP pose
// of a gate in the camera frame, (p_cam_gate, R_cam_gate), is predicted from the body pose
// (R_wb, p_wb), the camera mount T_body_cam and a map gate's world pose (R_wg, p_wg):
//   p_cam = R_bc^T (R_wb^T (p_wg - p_wb) - t_bc),   R_cam = R_bc^T R_wb^T R_wg.
// The residual is [p_meas - p_cam; log(R_cam^T R_meas)]. A square gate seen from behind is the same
// gate turned half about its vertical (y) axis, and its corners labelled from the image may be a
// quarter turn off, so all eight labellings are tried. Association: the map gate and labelling of
// least Mahalanobis distance; a pose whose rotation fails can still give its centre (position only).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <span>

#include "racetick/core/gate.hpp"
#include "racetick/core/track_map.hpp"
#include "racetick/estimation/detail/eskf_update.hpp"
#include "racetick/geometry/detail/so3.hpp"

namespace racetick {

/// Noise of a square-PnP gate fix, 1-sigma, growing linearly with the range (EskfConfig::fix).
struct GateFixNoise {
  double lateral_sigma_m = 0.03;       ///< camera x, y at zero range
  double lateral_sigma_per_m = 0.004;  ///< growth with range
  double depth_sigma_m = 0.05;         ///< camera z at zero range
  double depth_sigma_per_m = 0.015;
  double rotation_sigma_rad = 0.05;
  double rotation_sigma_per_m = 0.006;

  /// The 1-sigmas at `range_m`: camera x and y (lateral), camera z (depth), rotation.
  struct Sigmas {
    double lateral_m;
    double depth_m;
    double rotation_rad;
  };
  [[nodiscard]] Sigmas at_range(double range_m) const noexcept {
    return {lateral_sigma_m + lateral_sigma_per_m * range_m, depth_sigma_m + depth_sigma_per_m * range_m,
            rotation_sigma_rad + rotation_sigma_per_m * range_m};
  }
};

template <class V>
void fields(V& v, GateFixNoise& c) {
  v.field("lateral_sigma_m", c.lateral_sigma_m);
  v.field("lateral_sigma_per_m", c.lateral_sigma_per_m);
  v.field("depth_sigma_m", c.depth_sigma_m);
  v.field("depth_sigma_per_m", c.depth_sigma_per_m);
  v.field("rotation_sigma_rad", c.rotation_sigma_rad);
  v.field("rotation_sigma_per_m", c.rotation_sigma_per_m);
}

/// What the last gate fix did (for tests and logs). late_dropped: captured too long before the
/// filter's time (EskfConfig::max_fix_delay_s) or before the filter's history.
struct GateFixInfo {
  /// accepted_position: the pose failed the gate but its position alone passed and was taken
  /// (EskfConfig::fix_position_chi2). outer_frame: the map explains the corners better as a gate's
  /// outer frame than as an opening (EskfConfig::outer_frame_ratio); dropped.
  enum class Result { none, accepted, accepted_position, rejected, outer_frame, invalid, late_dropped };
  Result result = Result::none;
  int gate = -1;  ///< the associated map gate (also when rejected: the nearest)
  double mahalanobis2 = 0.0;
};

}  // namespace racetick

namespace racetick::detail {

using GateResidual = Eigen::Matrix<double, 6, 1>;
using GateJacobian = Eigen::Matrix<double, 6, eskf_dim>;
using GateNoise = Eigen::Matrix<double, 6, 6>;

struct GateFixCandidate {
  int gate = -1;  ///< map index (-1: none)
  double mahalanobis2 = std::numeric_limits<double>::infinity();
  GateResidual r = GateResidual::Zero();
  GateJacobian H = GateJacobian::Zero();
  GateNoise Rn = GateNoise::Identity();
};

/// Residual, Jacobian (error state dtheta, dv, dp, ...) and noise of `meas` against one map gate pose.
inline void gate_residual(const Eigen::Matrix3d& R_wb, const Eigen::Vector3d& p_wb,
                          const Eigen::Isometry3d& T_bc, const Eigen::Matrix3d& R_wg,
                          const Eigen::Vector3d& p_wg, const GatePose& meas, const GateFixNoise& noise,
                          GateFixCandidate& out) noexcept {
  const Eigen::Matrix3d R_bc = T_bc.linear();
  const Eigen::Vector3d p_body = R_wb.transpose() * (p_wg - p_wb);
  const Eigen::Vector3d p_cam = R_bc.transpose() * (p_body - T_bc.translation());
  const Eigen::Matrix3d R_cam = R_bc.transpose() * R_wb.transpose() * R_wg;
  out.r.head<3>() = meas.p_cam_gate_m - p_cam;
  out.r.tail<3>() = log_so3(R_cam.transpose() * meas.R_cam_gate);
  out.H.setZero();
  out.H.block<3, 3>(0, 0) = R_bc.transpose() * skew(p_body);
  out.H.block<3, 3>(0, 6) = -R_bc.transpose() * R_wb.transpose();
  out.H.block<3, 3>(3, 0) = -R_wg.transpose() * R_wb;
  const GateFixNoise::Sigmas sig = noise.at_range(std::max(meas.p_cam_gate_m.norm(), 0.0));
  const double s_lat = sig.lateral_m, s_dep = sig.depth_m, s_rot = sig.rotation_rad;
  out.Rn.setZero();
  out.Rn.diagonal() << s_lat * s_lat, s_lat * s_lat, s_dep * s_dep, s_rot * s_rot, s_rot * s_rot,
      s_rot * s_rot;
}

/// Mahalanobis distance^2 of a gate residual: the Jacobian is zero outside the attitude (columns
/// 0-2) and position (6-8) blocks, so S = H P H^T + Rn needs only that 6x6 part of P (a 6x6x6
/// product instead of 6x15x15; the same value as mahalanobis2<6> up to rounding).
[[nodiscard]] inline double gate_mahalanobis2(const EskfMatrix& P, const GateFixCandidate& c) noexcept {
  Eigen::Matrix<double, 6, 6> Hs, Ps;
  Hs << c.H.block<6, 3>(0, 0), c.H.block<6, 3>(0, 6);
  Ps << P.block<3, 3>(0, 0), P.block<3, 3>(0, 6), P.block<3, 3>(6, 0), P.block<3, 3>(6, 6);
  return mahalanobis2_of<6>(Hs * Ps * Hs.transpose() + c.Rn, c.r);
}

/// The pruning of associate_gate. A lower bound of a candidate's Mahalanobis distance^2 from its
/// rotation residual alone: a sub-vector's Mahalanobis distance is at most the whole one's, and
/// that of the rotation part is at least |r_rot|^2 / denom, denom = trace(S_rot) = trace(P_att) +
/// 3 sigma_rot^2 (S_rot = A P_att A^T + sigma^2 I with A a rotation). |r_rot| is the angle of
/// R_cam^T R_meas, acos((tr - 1) / 2) with tr its trace; 0.9 leaves room for rounding and a measured
/// rotation a little off orthonormal. The bound is below `m2` exactly when tr is above the value
/// returned (-infinity: every candidate), so candidates are compared by trace, without an arc
/// cosine each.
[[nodiscard]] inline double gate_trace_threshold(double m2, double denom) noexcept {
  if (!(denom > 0.0 && std::isfinite(denom)) || !std::isfinite(m2))
    return -std::numeric_limits<double>::infinity();
  const double angle = std::sqrt(std::max(m2, 0.0) * denom / 0.9);
  return angle < std::numbers::pi ? 1.0 + 2.0 * std::cos(angle) : -std::numeric_limits<double>::infinity();
}

/// The eight ways one square opening can be labelled: its corners carry no "up" (the keypoint
/// models label them by their place in the image, so a roll past 45 deg turns TL into TR), and a
/// gate seen from behind is the gate turned half about its y axis. The rotations of the square's
/// symmetry group, Rz(k 90 deg) and Ry(180 deg) Rz(k 90 deg), in the gate frame; the first is the
/// identity.
inline const std::array<Eigen::Matrix3d, 8>& square_gate_symmetries() {
  static const std::array<Eigen::Matrix3d, 8> s = [] {
    std::array<Eigen::Matrix3d, 8> out;
    const Eigen::Matrix3d flip =
        Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitY()).toRotationMatrix();
    for (int k = 0; k < 4; ++k) {
      const Eigen::Matrix3d quarter =
          Eigen::AngleAxisd(0.5 * std::numbers::pi * k, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      out[static_cast<std::size_t>(k)] = quarter;
      out[static_cast<std::size_t>(k + 4)] = flip * quarter;
    }
    return out;
  }();
  return s;
}

/// A lower bound of a gate centre's Mahalanobis distance^2 that needs no Jacobian, to skip gates
/// that cannot be within `m2_max` of a measured centre: m2 >= |r|^2 / trace(S), and trace(S) <=
/// (|p_body| sqrt(tr P_att) + sqrt(tr P_pos))^2 + trace(Rn) (H's attitude block R_bc^T [p_body]x has
/// spectral norm |p_body|, its position block is a rotation; Minkowski). The 6-dof distance is at
/// least its position part's. m2_max infinite: every gate may be.
struct CentreBound {
  double s_att = 0.0, s_pos = 0.0, trace_noise = 0.0;
  double m2_max = std::numeric_limits<double>::infinity();

  CentreBound(const EskfMatrix& P, const GatePose& meas, const GateFixNoise& noise, double m2) noexcept
      : m2_max(m2) {
    if (!std::isfinite(m2_max)) return;  // unbounded (every association but the outer frame's)
    const GateFixNoise::Sigmas sig = noise.at_range(meas.p_cam_gate_m.norm());
    trace_noise = 2.0 * sig.lateral_m * sig.lateral_m + sig.depth_m * sig.depth_m;
    s_att = std::sqrt(std::max(0.0, P.block<3, 3>(0, 0).trace()));
    s_pos = std::sqrt(std::max(0.0, P.block<3, 3>(6, 6).trace()));
  }
  [[nodiscard]] bool may_be_within(const Eigen::Vector3d& p_body, const Eigen::Vector3d& p_cam_pred,
                                   const Eigen::Vector3d& p_cam_meas) const noexcept {
    if (!std::isfinite(m2_max)) return true;
    const double s = p_body.norm() * s_att + s_pos;
    return (p_cam_meas - p_cam_pred).squaredNorm() < m2_max * (s * s + trace_noise);
  }
};

/// The map gate (and labelling, square_gate_symmetries) nearest the prediction in Mahalanobis
/// distance; gate -1 when no gate is in front of the camera. Exact, but cheap on a many-gate map:
/// the candidate of least rotation bound (gate_trace_threshold) is evaluated first, and every other
/// only where its bound is below the best distance so far (a labelling a quarter turn or more from
/// the prediction almost never is), compared as traces (gate_trace_threshold). With a finite
/// `centre_m2_max`, gates whose centre cannot be within it (CentreBound) are not tried: an
/// association by position, which the rotation bound does not prune (EskfConfig::outer_frame_ratio).
inline GateFixCandidate associate_gate(
    const EskfMatrix& P, const Eigen::Matrix3d& R_wb, const Eigen::Vector3d& p_wb,
    const Eigen::Isometry3d& T_bc, std::span<const TrackGate> gates, const GatePose& meas,
    const GateFixNoise& noise, double centre_m2_max = std::numeric_limits<double>::infinity()) noexcept {
  constexpr std::size_t labellings = 8;
  GateFixCandidate best;
  GateFixCandidate c;
  const std::array<Eigen::Matrix3d, labellings>& sym = square_gate_symmetries();
  const Eigen::Isometry3d T_cb = T_bc.inverse();
  const Eigen::Matrix3d R_cw = T_bc.linear().transpose() * R_wb.transpose();
  const double sigma_rot = noise.at_range(std::max(meas.p_cam_gate_m.norm(), 0.0)).rotation_rad;
  const double denom = P.block<3, 3>(0, 0).trace() + 3.0 * sigma_rot * sigma_rot;
  const CentreBound bound(P, meas, noise, centre_m2_max);
  // trace((R_cam S)^T R_meas) = sum(S .* (R_cam^T R_meas)) for each labelling S of gate i, or
  // false when the gate is behind the camera (not what it saw) or its centre out of the bound.
  auto traces = [&](std::size_t i, std::array<double, labellings>& tr) {
    const Eigen::Vector3d p_body = R_wb.transpose() * (gates[i].p_world_ned_m - p_wb);
    const Eigen::Vector3d p_cam = T_cb * p_body;
    if (!(p_cam.z() > 0.0) || !bound.may_be_within(p_body, p_cam, meas.p_cam_gate_m)) return false;
    const Eigen::Matrix3d A = (R_cw * gates[i].R_world_gate()).transpose() * meas.R_cam_gate;
    for (std::size_t k = 0; k < labellings; ++k) tr[k] = sym[k].cwiseProduct(A).sum();
    return true;
  };
  double threshold = -std::numeric_limits<double>::infinity();  // of the best so far
  auto evaluate = [&](std::size_t i, std::size_t k) {
    gate_residual(R_wb, p_wb, T_bc, Eigen::Matrix3d(gates[i].R_world_gate() * sym[k]), gates[i].p_world_ned_m,
                  meas, noise, c);
    c.mahalanobis2 = gate_mahalanobis2(P, c);
    c.gate = static_cast<int>(i);
    if (c.mahalanobis2 < best.mahalanobis2) {
      best = c;
      threshold = gate_trace_threshold(best.mahalanobis2, denom);
    }
  };
  // First the candidate of least bound (largest trace), then every other whose bound is below the
  // best distance so far.
  std::size_t first = gates.size();
  std::size_t first_k = 0;
  double first_trace = -std::numeric_limits<double>::infinity();
  std::array<double, labellings> tr{};
  for (std::size_t i = 0; i < gates.size(); ++i) {
    if (!traces(i, tr)) continue;
    for (std::size_t k = 0; k < labellings; ++k)
      if (first == gates.size() || tr[k] > first_trace) {
        first_trace = tr[k];
        first = i;
        first_k = k;
      }
  }
  if (first == gates.size()) return best;
  evaluate(first, first_k);
  for (std::size_t i = 0; i < gates.size(); ++i) {
    if (!traces(i, tr)) continue;
    for (std::size_t k = 0; k < labellings; ++k)
      if ((i != first || k != first_k) && tr[k] > threshold) evaluate(i, k);
  }
  return best;
}

/// A position-only gate fix: the gate centre in the camera frame, without the pose's rotation.
struct GatePositionCandidate {
  int gate = -1;  ///< map index (-1: no gate in front of the camera)
  double mahalanobis2 = std::numeric_limits<double>::infinity();
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, eskf_dim> H = Eigen::Matrix<double, 3, eskf_dim>::Zero();
  Eigen::Matrix3d Rn = Eigen::Matrix3d::Identity();
};

/// The map gate whose centre is nearest (Mahalanobis, 3 dof) the measured centre: the position
/// rows of gate_residual. Why a second association: a square PnP's rotation from a few-pixel-noisy
/// set of corners is the weak part of the pose (the planar two-fold ambiguity flips it by tens of
/// degrees at range), while its centre stays good; a fix whose rotation fails the 6-dof gate can
/// still give position. The centre does not depend on which side of the gate was seen, so one
/// evaluation per gate. Only for fixes the 6-dof gate rejected: not pruned, unless `centre_m2_max`
/// is finite (CentreBound, as in associate_gate).
inline GatePositionCandidate associate_gate_position(
    const EskfMatrix& P, const Eigen::Matrix3d& R_wb, const Eigen::Vector3d& p_wb,
    const Eigen::Isometry3d& T_bc, std::span<const TrackGate> gates, const GatePose& meas,
    const GateFixNoise& noise, double centre_m2_max = std::numeric_limits<double>::infinity()) noexcept {
  GatePositionCandidate best;
  GateFixCandidate c;
  const CentreBound bound(P, meas, noise, centre_m2_max);
  const Eigen::Isometry3d T_cb = T_bc.inverse();
  for (std::size_t i = 0; i < gates.size(); ++i) {
    if (std::isfinite(centre_m2_max)) {
      const Eigen::Vector3d p_body = R_wb.transpose() * (gates[i].p_world_ned_m - p_wb);
      if (!bound.may_be_within(p_body, T_cb * p_body, meas.p_cam_gate_m)) continue;
    }
    gate_residual(R_wb, p_wb, T_bc, gates[i].R_world_gate(), gates[i].p_world_ned_m, meas, noise, c);
    if (!(meas.p_cam_gate_m.z() - c.r.z() > 0.0)) continue;  // the predicted centre is behind the camera
    const Eigen::Vector3d r = c.r.head<3>();
    const Eigen::Matrix<double, 3, eskf_dim> H = c.H.topRows<3>();
    const Eigen::Matrix3d Rn = c.Rn.topLeftCorner<3, 3>();
    const double m2 = mahalanobis2<3>(P, r, H, Rn);
    if (m2 < best.mahalanobis2) best = GatePositionCandidate{static_cast<int>(i), m2, r, H, Rn};
  }
  return best;
}

/// A sighting of an object no map gate explains (the relative update): where it was, relative to
/// the drone, in world axes.
struct Sighting {
  bool valid = false;
  double t_s = 0.0;
  Eigen::Vector3d w_world_m = Eigen::Vector3d::Zero();  ///< drone -> object centre, world axes (R_wb p_body)
  Eigen::Vector3d g_world_m = Eigen::Vector3d::Zero();  ///< the object in the world at the estimate then
  Eigen::Matrix3d C_m2 = Eigen::Matrix3d::Zero();       ///< covariance of w_world_m (PnP noise and attitude)
  Eigen::Vector3d v_world_mps = Eigen::Vector3d::Zero();  ///< the filter's velocity then
};

/// The sighting of `pose_cam` from the body pose (q_wb, p) with velocity v and covariance P.
[[nodiscard]] inline Sighting sighting_of(const GatePose& pose_cam, const Eigen::Isometry3d& T_body_cam,
                                          double t_s, const Eigen::Quaterniond& q_wb,
                                          const Eigen::Vector3d& p, const Eigen::Vector3d& v,
                                          const EskfMatrix& P, const GateFixNoise& noise) noexcept {
  Sighting s;
  const Eigen::Matrix3d R_wb = q_wb.toRotationMatrix();
  const Eigen::Matrix3d R_wc = R_wb * T_body_cam.linear();
  const Eigen::Vector3d p_body = T_body_cam * pose_cam.p_cam_gate_m;
  const GateFixNoise::Sigmas sig = noise.at_range(pose_cam.p_cam_gate_m.norm());
  const Eigen::Vector3d var_cam(sig.lateral_m * sig.lateral_m, sig.lateral_m * sig.lateral_m,
                                sig.depth_m * sig.depth_m);
  // w = R_wb p_body; an attitude error dtheta (body) moves it by -R_wb [p_body]x dtheta.
  const Eigen::Matrix3d J = -R_wb * skew(p_body);
  s.valid = true;
  s.t_s = t_s;
  s.w_world_m = R_wb * p_body;
  s.g_world_m = p + s.w_world_m;
  s.C_m2 = R_wc * var_cam.asDiagonal() * R_wc.transpose() + J * P.block<3, 3>(0, 0) * J.transpose();
  s.v_world_mps = v;
  return s;
}

}  // namespace racetick::detail
