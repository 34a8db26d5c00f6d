// The StateEstimator's error against the simulator's truth: per tick (attitude angle, position and
// velocity distance) and over a race (median, p95, max), as the race loop records them when the
// drone state was estimated (DroneState::estimated) and docs/estimation.md reports them.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "racetick/core/drone_state.hpp"
#include "racetick/sim/quadrotor.hpp"

namespace racetick::harness {

struct EstimateError {
  double attitude_rad = 0.0;  ///< angle of q_truth^-1 q_estimate
  double position_m = 0.0;
  double velocity_mps = 0.0;
};

inline EstimateError estimate_error(const DroneState& est, const sim::QuadState& truth) noexcept {
  EstimateError e;
  e.attitude_rad = est.q_wb.normalized().angularDistance(truth.q_wb.normalized());
  e.position_m = (est.p_world_ned_m - truth.p_world_ned_m).norm();
  e.velocity_mps = (est.v_world_ned_mps - truth.v_world_ned_mps).norm();
  return e;
}

/// Quantiles of one error over a race.
struct ErrorQuantiles {
  double median = 0.0;
  double p95 = 0.0;
  double max = 0.0;
};

struct EstimateErrorSummary {
  std::size_t ticks = 0;
  ErrorQuantiles attitude_rad;
  ErrorQuantiles position_m;
  ErrorQuantiles velocity_mps;
};

/// Collects the per-tick errors of a race.
class EstimateErrorLog {
 public:
  void add(const EstimateError& e) {
    attitude_.push_back(e.attitude_rad);
    position_.push_back(e.position_m);
    velocity_.push_back(e.velocity_mps);
  }
  [[nodiscard]] bool empty() const noexcept { return attitude_.empty(); }
  [[nodiscard]] EstimateErrorSummary summary() const {
    EstimateErrorSummary s;
    s.ticks = attitude_.size();
    s.attitude_rad = quantiles(attitude_);
    s.position_m = quantiles(position_);
    s.velocity_mps = quantiles(velocity_);
    return s;
  }

  /// Nearest-rank quantile q in [0, 1] (0 for no values).
  static double quantile(std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const auto n = static_cast<double>(v.size());
    const auto k = static_cast<std::size_t>(std::clamp(std::ceil(q * n) - 1.0, 0.0, n - 1.0));
    return v[k];
  }

 private:
  static ErrorQuantiles quantiles(const std::vector<double>& v) {
    return ErrorQuantiles{quantile(v, 0.5), quantile(v, 0.95), quantile(v, 1.0)};
  }
  std::vector<double> attitude_;
  std::vector<double> position_;
  std::vector<double> velocity_;
};

}  // namespace racetick::harness
