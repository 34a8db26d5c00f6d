// One axis of the point-mass model: a double integrator with |a| <= a_max and |v| <= v_max, moved
// from (p0, v0) to (p1, v1). min_time_profile is the minimum-time bang(-coast)-bang profile;
// profile_for_time stretches it to a given duration T by lowering the acceleration (two phases
// +-alpha, or accelerate / coast at v_max / decelerate), the synchronisation of the per-axis
// point-mass planners. Closed form, allocation-free, noexcept.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

namespace racetick::planning::detail {

/// Accelerate a1 for t1, coast (a = 0) for tc, accelerate a2 for t2.
struct AxisProfile {
  double p0 = 0.0;
  double v0 = 0.0;
  double a1 = 0.0;
  double t1 = 0.0;
  double tc = 0.0;
  double a2 = 0.0;
  double t2 = 0.0;
  bool feasible = false;

  [[nodiscard]] double duration() const noexcept { return t1 + tc + t2; }
  [[nodiscard]] double max_abs_accel() const noexcept { return std::max(std::abs(a1), std::abs(a2)); }

  /// Position, velocity, acceleration at time t (clamped into [0, duration]).
  void sample(double t, double& p, double& v, double& a) const noexcept {
    t = std::clamp(t, 0.0, duration());
    const double tt1 = std::min(t, t1);
    p = p0 + v0 * tt1 + 0.5 * a1 * tt1 * tt1;
    v = v0 + a1 * tt1;
    a = a1;
    if (t <= t1) return;
    const double ttc = std::min(t - t1, tc);
    p += v * ttc;
    a = 0.0;
    if (t <= t1 + tc) return;
    const double tt2 = t - t1 - tc;
    p += v * tt2 + 0.5 * a2 * tt2 * tt2;
    v += a2 * tt2;
    a = a2;
  }
};

/// The same motion from `dt` on (0 <= dt <= duration): the phases already flown are cut off.
[[nodiscard]] inline AxisProfile shifted(const AxisProfile& a, double dt) noexcept {
  AxisProfile out = a;
  double p = 0.0, v = 0.0, acc = 0.0;
  a.sample(dt, p, v, acc);
  out.p0 = p;
  out.v0 = v;
  double left = std::max(0.0, dt);
  const double c1 = std::min(left, out.t1);
  out.t1 -= c1;
  left -= c1;
  const double cc = std::min(left, out.tc);
  out.tc -= cc;
  left -= cc;
  out.t2 = std::max(0.0, out.t2 - left);
  return out;
}

/// Minimum-time profile from (p0, v0) to (p1, v1) with |a| <= a_max, |v| <= v_max (|v0|, |v1|
/// are clamped into v_max first). Always feasible for a_max > 0.
[[nodiscard]] inline AxisProfile min_time_profile(double p0, double v0, double p1, double v1, double a_max,
                                                  double v_max) noexcept {
  AxisProfile best;
  best.p0 = p0;
  best.v0 = v0 = std::clamp(v0, -v_max, v_max);
  v1 = std::clamp(v1, -v_max, v_max);
  const double dp = p1 - p0;
  if (!(a_max > 0.0)) return best;
  double best_t = std::numeric_limits<double>::infinity();
  for (const double s : {1.0, -1.0}) {  // s: sign of the first phase's acceleration
    const double a = s * a_max;
    const double vp2 = s * a_max * dp + 0.5 * (v0 * v0 + v1 * v1);
    if (vp2 < 0.0) continue;
    double vp = s * std::sqrt(vp2);
    double t1 = (vp - v0) / a, t2 = (vp - v1) / a, tc = 0.0;
    if (t1 < -1e-12 || t2 < -1e-12) continue;
    if (std::abs(vp) > v_max) {  // cap: accelerate to v_max, coast, decelerate
      vp = s * v_max;
      t1 = (vp - v0) / a;
      t2 = (vp - v1) / a;
      const double d_ramps = (vp * vp - v0 * v0) / (2.0 * a) + (vp * vp - v1 * v1) / (2.0 * a);
      tc = (dp - d_ramps) / vp;
      if (tc < -1e-9) continue;
    }
    const double t = std::max(0.0, t1) + std::max(0.0, tc) + std::max(0.0, t2);
    if (t < best_t) {
      best_t = t;
      best.a1 = a;
      best.t1 = std::max(0.0, t1);
      best.tc = std::max(0.0, tc);
      best.a2 = -a;
      best.t2 = std::max(0.0, t2);
      best.feasible = true;
    }
  }
  return best;
}

/// A profile of exactly duration T from (p0, v0) to (p1, v1) with |a| <= a_max, |v| <= v_max and
/// the lowest acceleration a two-phase (or capped three-phase) profile needs; feasible == false
/// when none exists for this T (T below the minimum time, or in a gap of the reachable times).
[[nodiscard]] inline AxisProfile profile_for_time(double p0, double v0, double p1, double v1, double T,
                                                  double a_max, double v_max) noexcept {
  AxisProfile out;
  out.p0 = p0;
  out.v0 = v0 = std::clamp(v0, -v_max, v_max);
  v1 = std::clamp(v1, -v_max, v_max);
  if (!(T > 0.0) || !std::isfinite(T)) return out;
  const double dv = v1 - v0;
  const double dp = p1 - p0 - v0 * T;
  const double tol = 1e-9 * (1.0 + a_max);
  // Two phases alpha, -alpha: T^2 alpha^2 + (2 dv T - 4 dp) alpha - dv^2 = 0; the root of larger
  // magnitude puts the switch inside [0, T].
  const double b = 2.0 * dv * T - 4.0 * dp;
  const double disc = std::sqrt(b * b + 4.0 * T * T * dv * dv);
  const double r1 = (-b + disc) / (2.0 * T * T), r2 = (-b - disc) / (2.0 * T * T);
  const double alpha = std::abs(r1) >= std::abs(r2) ? r1 : r2;
  if (std::abs(alpha) < 1e-12) {  // already moving at v1 and arriving on time: coast
    if (std::abs(dv) > 1e-9 || std::abs(dp) > 1e-9 || std::abs(v0) > v_max + 1e-9) return out;
    out.tc = T;
    out.feasible = true;
    return out;
  }
  const double t1 = std::clamp(0.5 * (dv / alpha + T), 0.0, T);
  const double v_peak = v0 + alpha * t1;
  if (std::abs(v_peak) <= v_max + 1e-9) {
    if (std::abs(alpha) > a_max + tol) return out;
    out.a1 = alpha;
    out.t1 = t1;
    out.a2 = -alpha;
    out.t2 = T - t1;
    out.feasible = true;
    return out;
  }
  // Capped: ramp to vp = +-v_max at a', coast, ramp to v1 at a'. Distance is linear in 1/a'.
  const double vp = std::copysign(v_max, v_peak);
  const double A = std::abs(vp - v0), D = std::abs(v1 - vp);
  const double K = 0.5 * ((v0 - vp) * A + (v1 - vp) * D);
  const double rest = (p1 - p0) - vp * T;
  if (std::abs(K) < 1e-12 || rest / K <= 0.0) return out;
  const double a = K / rest;  // 1 / a' = rest / K
  if (a > a_max + tol) return out;
  const double ta = A / a, td = D / a, tc = T - ta - td;
  if (tc < -1e-9) return out;
  out.a1 = std::copysign(a, vp - v0);
  out.t1 = ta;
  out.tc = std::max(0.0, tc);
  out.a2 = std::copysign(a, v1 - vp);
  out.t2 = td;
  out.feasible = true;
  return out;
}

}  // namespace racetick::planning::detail
