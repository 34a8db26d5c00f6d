// A point-mass trajectory in the world NED frame: a chain of segments, each three synchronised
// per-axis bang-bang profiles of one common duration (planning/detail/axis_profile.hpp), and the
// vehicle limits they respect: the collective thrust against gravity (one ball of thrust
// acceleration), a tilt cap, and a per-axis speed cap. Fixed capacity, allocation-free, noexcept.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>

#include "racetick/core/telemetry.hpp"
#include "racetick/planning/detail/axis_profile.hpp"

namespace racetick::planning {

/// What the point mass may do. The thrust acceleration a - g (NED, g = +z) stays inside the ball
/// |a - g| <= thrust_accel_max_mps2 and within max_tilt_rad of the vertical; each velocity
/// component within +-speed_max_mps; |a_z| <= vertical_accel_max_mps2 (a_z > g would need thrust
/// pointing down).
struct PointMassLimits {
  double thrust_accel_max_mps2 = 4.5 * gravity_mps2;  ///< max collective thrust / mass
  double max_tilt_rad = 0.5 * std::numbers::pi;       ///< tilt cap of the thrust axis (pi/2: none)
  double speed_max_mps = 27.4;                        ///< per axis
  double vertical_accel_max_mps2 = gravity_mps2;      ///< |a_z| cap (up and down alike)
};

/// Per-axis acceleration bounds (a box) inside the limits' thrust ball and tilt cap.
struct AxisBox {
  Eigen::Vector3d a_max_mps2 = Eigen::Vector3d::Zero();
};

/// The largest box with the given proportions (weights >= 0 per axis) whose every corner is inside
/// the thrust ball and the tilt cone: the worst corner has the horizontal parts at their bound and
/// the vertical at its bound in the direction that needs the most thrust (upwards) — and, for the
/// tilt, the direction that leaves the least (downwards).
[[nodiscard]] inline AxisBox box_for(const PointMassLimits& lim, const Eigen::Vector3d& weights) noexcept {
  AxisBox b;
  const double g = gravity_mps2;
  const Eigen::Vector3d w = weights.cwiseMax(1e-6);
  // Largest s with |(s wx, s wy, s wz + g)| <= T: (wx^2 + wy^2 + wz^2) s^2 + 2 g wz s + g^2 - T^2 = 0.
  const double T = lim.thrust_accel_max_mps2;
  const double A = w.squaredNorm(), B = 2.0 * g * w.z(), C = g * g - T * T;
  const double disc = B * B - 4.0 * A * C;
  double s = disc > 0.0 ? (-B + std::sqrt(disc)) / (2.0 * A) : 0.0;
  // Tilt cap: |a_h| <= tan(tilt) (g - a_z) at the worst corner (descending at the vertical bound).
  if (lim.max_tilt_rad < 0.5 * std::numbers::pi - 1e-9) {
    const double tan_t = std::tan(std::max(0.0, lim.max_tilt_rad));
    s = std::min(s, tan_t * g / (std::hypot(w.x(), w.y()) + tan_t * w.z()));
  }
  s = std::max(0.0, s);
  b.a_max_mps2 = s * w;
  b.a_max_mps2.z() = std::min(b.a_max_mps2.z(), lim.vertical_accel_max_mps2);
  return b;
}

/// One segment: three per-axis profiles of the same duration.
struct Segment {
  std::array<detail::AxisProfile, 3> axis{};
  double duration_s = 0.0;
  bool feasible = false;
};

/// The segment from (p0, v0) to (p1, v1) of least duration under `lim`, with synchronised axes.
/// The thrust ball is shared out between the axes by `redistribution` rounds: each round gives each
/// axis a share proportional to the acceleration it used in the previous one (the axis that sets
/// the time gets what the others leave), keeping the fastest feasible result.
[[nodiscard]] inline Segment plan_segment(const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                                          const Eigen::Vector3d& p1, const Eigen::Vector3d& v1,
                                          const PointMassLimits& lim, int redistribution = 3) noexcept {
  Segment best;
  best.duration_s = std::numeric_limits<double>::infinity();
  Eigen::Vector3d weights(1.0, 1.0, 0.5);
  for (int round = 0; round <= std::max(0, redistribution); ++round) {
    const AxisBox box = box_for(lim, weights);
    Segment s;
    double T = 0.0;
    int slowest = 0;
    for (int k = 0; k < 3; ++k) {
      const auto m =
          detail::min_time_profile(p0[k], v0[k], p1[k], v1[k], box.a_max_mps2[k], lim.speed_max_mps);
      if (m.duration() > T) {
        T = m.duration();
        slowest = k;
      }
    }
    // Synchronise: every axis arrives at T; a gap in an axis' reachable times pushes T on.
    bool ok = false;
    for (int attempt = 0; attempt < 60 && !ok; ++attempt) {
      ok = true;
      for (int k = 0; k < 3 && ok; ++k) {
        const std::size_t kk = static_cast<std::size_t>(k);
        s.axis[kk] =
            detail::profile_for_time(p0[k], v0[k], p1[k], v1[k], T, box.a_max_mps2[k], lim.speed_max_mps);
        if (!s.axis[kk].feasible && k == slowest) {
          s.axis[kk] =
              detail::min_time_profile(p0[k], v0[k], p1[k], v1[k], box.a_max_mps2[k], lim.speed_max_mps);
          s.axis[kk].feasible = std::abs(s.axis[kk].duration() - T) < 1e-9 * (1.0 + T);
        }
        ok = s.axis[kk].feasible;
      }
      if (!ok) T = T * (attempt < 30 ? 1.03 : 1.25) + 1e-3;
    }
    if (ok && T < best.duration_s) {
      s.duration_s = T;
      s.feasible = true;
      best = s;
    }
    if (!ok) break;
    // Next shares: what each axis used (the slowest axis used its whole bound).
    for (int k = 0; k < 3; ++k)
      weights[k] = std::max(1e-3, s.axis[static_cast<std::size_t>(k)].max_abs_accel());
  }
  return best;
}

/// Position, velocity and acceleration of the trajectory at a time.
struct TrajectorySample {
  Eigen::Vector3d p_world_ned_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_world_ned_mps = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_world_ned_mps2 = Eigen::Vector3d::Zero();
  int segment = -1;  ///< index of the segment the time falls in (-1: empty trajectory)
};

/// A chain of at most `Capacity` segments; segment i ends at waypoint i.
template <std::size_t Capacity>
class PointMassTrajectory {
 public:
  void clear() noexcept { count_ = 0; }
  [[nodiscard]] std::size_t size() const noexcept { return count_; }
  [[nodiscard]] static constexpr std::size_t capacity() noexcept { return Capacity; }
  [[nodiscard]] const Segment& segment(std::size_t i) const noexcept { return segments_[i]; }
  bool push(const Segment& s) noexcept {
    if (count_ >= Capacity) return false;
    segments_[count_++] = s;
    return true;
  }
  [[nodiscard]] double duration_s() const noexcept {
    double t = 0.0;
    for (std::size_t i = 0; i < count_; ++i) t += segments_[i].duration_s;
    return t;
  }
  /// Time from the start at which segment i ends (waypoint i is reached).
  [[nodiscard]] double end_time_s(std::size_t i) const noexcept {
    double t = 0.0;
    for (std::size_t k = 0; k <= i && k < count_; ++k) t += segments_[k].duration_s;
    return t;
  }
  /// The state at time t (clamped into the trajectory's span; past the end the last segment's end).
  [[nodiscard]] TrajectorySample sample(double t) const noexcept {
    TrajectorySample out;
    if (count_ == 0) return out;
    t = std::max(0.0, t);
    std::size_t i = 0;
    while (i + 1 < count_ && t > segments_[i].duration_s) {
      t -= segments_[i].duration_s;
      ++i;
    }
    for (std::size_t k = 0; k < 3; ++k) {
      const auto kk = static_cast<Eigen::Index>(k);
      segments_[i].axis[k].sample(t, out.p_world_ned_m[kk], out.v_world_ned_mps[kk],
                                  out.a_world_ned_mps2[kk]);
    }
    out.segment = static_cast<int>(i);
    return out;
  }

 private:
  std::array<Segment, Capacity> segments_{};
  std::size_t count_ = 0;
};

}  // namespace racetick::planning
