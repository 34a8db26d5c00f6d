// Moves a pixel polygon inward by half a pixel. cv::fillConvexPoly / fillPoly fill every pixel the
// boundary touches, so a polygon comes out about half a pixel larger on every side; a camera integrates
// area and the ground truth (projected corners) has no such bias, so the renderer insets each object
// face first.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace racetick::sim::detail {

/// Twice the signed area of a polygon (positive when its vertices run counter-clockwise in x-right,
/// y-up axes; clockwise in image axes).
inline double twice_signed_area(const std::vector<Eigen::Vector2d>& q) {
  const std::size_t n = q.size();
  double a2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) a2 += q[i].x() * q[(i + 1) % n].y() - q[i].y() * q[(i + 1) % n].x();
  return a2;
}

/// Each vertex goes to where its two neighbouring edges, offset inward by 0.5 px, meet (the shift is
/// capped at 2 px on sharp corners). False, and poly unchanged, when the polygon vanishes (degenerate,
/// or thinner than a pixel: it would cover no pixel centre). `scratch` is reused storage.
inline bool inset_half_pixel(std::vector<Eigen::Vector2d>& poly, std::vector<Eigen::Vector2d>& scratch) {
  const std::size_t n = poly.size();
  if (n < 3) return false;
  const double area2 = twice_signed_area(poly);
  if (std::abs(area2) < 1e-9) return false;
  const double orient = area2 > 0.0 ? 1.0 : -1.0;  // inward normal of edge d: orient * (-d.y, d.x)
  std::vector<Eigen::Vector2d>& out = scratch;
  out.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& p = poly[i];
    Eigen::Vector2d d1 = p - poly[(i + n - 1) % n];
    Eigen::Vector2d d2 = poly[(i + 1) % n] - p;
    const double l1 = d1.norm(), l2 = d2.norm();
    if (l1 < 1e-9 || l2 < 1e-9) {
      out[i] = p;
      continue;
    }
    d1 /= l1;
    d2 /= l2;
    const Eigen::Vector2d n1 = orient * Eigen::Vector2d(-d1.y(), d1.x());
    const Eigen::Vector2d n2 = orient * Eigen::Vector2d(-d2.y(), d2.x());
    Eigen::Vector2d shift = 0.5 * (n1 + n2) / std::max(1e-3, 1.0 + n1.dot(n2));
    if (shift.norm() > 2.0) shift *= 2.0 / shift.norm();
    out[i] = p + shift;
  }
  if (twice_signed_area(out) * orient <= 0.0) return false;
  poly.swap(out);
  return true;
}

}  // namespace racetick::sim::detail
