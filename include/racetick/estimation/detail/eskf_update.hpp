// The error-state filter's measurement update for any measurement size M over the 15-dimensional
// error state [dtheta, dv, dp, db_gyro, db_accel]: Mahalanobis test, Kalman gain, Joseph-form
// covariance update. The caller injects the returned correction into its nominal state.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>
#include <limits>

namespace racetick::detail {

inline constexpr int eskf_dim = 15;
using EskfVector = Eigen::Matrix<double, eskf_dim, 1>;
using EskfMatrix = Eigen::Matrix<double, eskf_dim, eskf_dim>;

/// r^T S^-1 r for an innovation covariance S (infinity: S not positive definite, or a non-finite
/// result).
template <int M>
double mahalanobis2_of(const Eigen::Matrix<double, M, M>& S, const Eigen::Matrix<double, M, 1>& r) noexcept {
  const Eigen::LLT<Eigen::Matrix<double, M, M>> llt(S);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  const double d2 = r.dot(llt.solve(r));
  return std::isfinite(d2) ? d2 : std::numeric_limits<double>::infinity();
}

/// Squared Mahalanobis distance of residual r with covariance H P H^T + Rn (infinity when S is not
/// positive definite).
template <int M>
double mahalanobis2(const EskfMatrix& P, const Eigen::Matrix<double, M, 1>& r,
                    const Eigen::Matrix<double, M, eskf_dim>& H,
                    const Eigen::Matrix<double, M, M>& Rn) noexcept {
  return mahalanobis2_of<M>(H * P * H.transpose() + Rn, r);
}

/// Updates P with the measurement and returns the error-state correction dx (false, P unchanged:
/// S not positive definite or a non-finite result).
template <int M>
bool eskf_update(EskfMatrix& P, const Eigen::Matrix<double, M, 1>& r,
                 const Eigen::Matrix<double, M, eskf_dim>& H, const Eigen::Matrix<double, M, M>& Rn,
                 EskfVector& dx) noexcept {
  const Eigen::Matrix<double, eskf_dim, M> PHt = P * H.transpose();
  const Eigen::Matrix<double, M, M> S = H * PHt + Rn;
  const Eigen::LLT<Eigen::Matrix<double, M, M>> llt(S);
  if (llt.info() != Eigen::Success) return false;
  const Eigen::Matrix<double, eskf_dim, M> K = llt.solve(PHt.transpose()).transpose();
  dx = K * r;
  const EskfMatrix IKH = EskfMatrix::Identity() - K * H;
  const EskfMatrix P_new = IKH * P * IKH.transpose() + K * Rn * K.transpose();
  if (!dx.allFinite() || !P_new.allFinite()) return false;
  P = 0.5 * (P_new + P_new.transpose());
  return true;
}

}  // namespace racetick::detail
