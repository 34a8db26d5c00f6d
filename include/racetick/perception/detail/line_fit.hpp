// Image lines n . p = d (|n| = 1): the line through two points, the intersection of two lines, the
// foot of a point on a line, and a total least squares fit with one pass of outlier rejection.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#include <Eigen/Core>

namespace racetick::detail {

struct Line2 {  // n . p = d, |n| = 1
  Eigen::Vector2d n = Eigen::Vector2d::UnitX();
  double d = 0.0;
};

/// The line through a and b (a != b); its normal is the direction a -> b turned by +90 deg.
inline Line2 line_through(const Eigen::Vector2d& a, const Eigen::Vector2d& b) noexcept {
  const Eigen::Vector2d t = (b - a).normalized();
  Line2 l;
  l.n = Eigen::Vector2d(-t.y(), t.x());
  l.d = l.n.dot(a);
  return l;
}

/// The intersection p of two lines; false when they are (nearly) parallel.
inline bool intersect(const Line2& l1, const Line2& l2, Eigen::Vector2d& p) noexcept {
  const double det = l1.n.x() * l2.n.y() - l1.n.y() * l2.n.x();
  if (std::abs(det) < 1e-6) return false;
  p = Eigen::Vector2d((l1.d * l2.n.y() - l2.d * l1.n.y()) / det, (l1.n.x() * l2.d - l2.n.x() * l1.d) / det);
  return true;
}

/// The point of l nearest to p.
inline Eigen::Vector2d foot_on(const Line2& l, const Eigen::Vector2d& p) noexcept {
  return p - l.n * (l.n.dot(p) - l.d);
}

/// Total least squares line through pts[0, n) (those with keep[i], all when keep is null): the
/// principal axis of their scatter. rms: the points' RMS distance to it. False below 3 points.
inline bool fit_line(const Eigen::Vector2d* pts, std::size_t n, const bool* keep, Line2& l,
                     double& rms) noexcept {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  double cnt = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (keep && !keep[i]) continue;
    mean += pts[i];
    cnt += 1.0;
  }
  if (cnt < 3.0) return false;
  mean /= cnt;
  double sxx = 0.0, sxy = 0.0, syy = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (keep && !keep[i]) continue;
    const Eigen::Vector2d d = pts[i] - mean;
    sxx += d.x() * d.x();
    sxy += d.x() * d.y();
    syy += d.y() * d.y();
  }
  // Direction = principal axis of the scatter; normal is perpendicular.
  const double theta = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
  l.n = Eigen::Vector2d(-std::sin(theta), std::cos(theta));
  l.d = l.n.dot(mean);
  double ss = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (keep && !keep[i]) continue;
    const double r = l.n.dot(pts[i]) - l.d;
    ss += r * r;
  }
  rms = std::sqrt(ss / cnt);
  return true;
}

/// fit_line on all points, then again without those further than max(min_cut_px, cut_rms x rms)
/// from the first line (noise spikes, something touching the edge) when at least 3 remain.
/// keep: scratch of n flags (on return, the points the line was fitted to when some were dropped).
inline bool fit_line_rejecting_outliers(const Eigen::Vector2d* pts, std::size_t n, bool* keep, Line2& l,
                                        double& rms, double min_cut_px = 0.75,
                                        double cut_rms = 2.5) noexcept {
  if (!fit_line(pts, n, nullptr, l, rms)) return false;
  std::size_t kept = 0;
  const double cut = std::max(min_cut_px, cut_rms * rms);
  for (std::size_t i = 0; i < n; ++i) {
    keep[i] = std::abs(l.n.dot(pts[i]) - l.d) <= cut;
    if (keep[i]) ++kept;
  }
  if (kept >= 3 && kept < n) fit_line(pts, n, keep, l, rms);
  return true;
}

}  // namespace racetick::detail
