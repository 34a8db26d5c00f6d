// FusedGate: the fuser's (IGPP's) estimate of the target gate relative to the drone. The state
// machine and the controller read this, not the raw PnP.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace racetick {

struct FusedGate {
  bool valid = false;  ///< false before the first vision update of this target
  Eigen::Vector3d p_body_gate_m = Eigen::Vector3d::Zero();  ///< gate centre in body FRD
  Eigen::Vector3d v_body_mps = Eigen::Vector3d::Zero();     ///< drone velocity w.r.t. world, body FRD
  /// Gate's through-axis (its z) in body FRD; points the way the drone should fly through.
  Eigen::Vector3d n_body_gate = Eigen::Vector3d::UnitX();
  Eigen::Matrix3d P_position_m2 = Eigen::Matrix3d::Identity();  ///< position covariance
  double closing_rate_mps = 0.0;                                ///< -d|p|/dt: positive while approaching
  double t_s = 0.0;                                             ///< time the estimate refers to
  double age_s = 0.0;                                           ///< time since the last vision update

  [[nodiscard]] double range_m() const noexcept { return p_body_gate_m.norm(); }
  [[nodiscard]] double position_sigma_m() const noexcept {
    return std::sqrt(std::max(0.0, P_position_m2.trace()));
  }
};

}  // namespace racetick
