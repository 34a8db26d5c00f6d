// Douglas-Peucker simplification of a closed convex polygon (a hull) into a fixed-capacity polygon,
// allocation-free, with the second stage of cv::approxPolyDP (drop vertices nearly on the line
// through their neighbours).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include <opencv2/core.hpp>

namespace racetick::detail {

/// Vertices the simplified polygon may have: room for a quadrilateral cut by the borders of the
/// search region (up to 8) and two more; a polygon that needs more is no opening.
inline constexpr std::size_t max_polygon_vertices = 10;

/// A polygon of at most max_polygon_vertices integer vertices.
struct SmallPolygon {
  std::array<cv::Point, max_polygon_vertices> v{};
  std::size_t n = 0;

  bool push(const cv::Point& p) noexcept {
    if (n == v.size()) return false;
    v[n++] = p;
    return true;
  }
  [[nodiscard]] const cv::Point& operator[](std::size_t k) const noexcept { return v[k]; }
};

namespace dp {

// Douglas-Peucker between hull vertices i and j (indices modulo n, walking forward), appending the
// kept interior vertices in order. False when the polygon runs out of vertices.
inline bool simplify(const cv::Point* hull, std::size_t i, std::size_t j, std::size_t n, double eps,
                     SmallPolygon& poly) noexcept {
  const std::size_t span = (j + n - i) % n;
  if (span < 2) return true;
  const cv::Point2d p0(hull[i]), d = cv::Point2d(hull[j]) - p0;
  const double len = std::max(1e-9, std::hypot(d.x, d.y));
  std::size_t arg = i;
  double d_best = -1.0;
  for (std::size_t s = 1; s < span; ++s) {
    const std::size_t idx = (i + s) % n;
    const cv::Point2d v = cv::Point2d(hull[idx]) - p0;
    const double dist = std::abs(d.x * v.y - d.y * v.x) / len;
    if (dist > d_best) {
      d_best = dist;
      arg = idx;
    }
  }
  if (d_best <= eps) return true;
  return simplify(hull, i, arg, n, eps, poly) && poly.push(hull[arg]) && simplify(hull, arg, j, n, eps, poly);
}

// The vertex of hull[0, n) furthest from hull[a] (the first of equals).
inline std::size_t furthest_from(const cv::Point* hull, std::size_t n, std::size_t a) noexcept {
  std::size_t arg = a;
  long d_best = -1;
  for (std::size_t i = 0; i < n; ++i) {
    const cv::Point d = hull[i] - hull[a];
    const long d2 = static_cast<long>(d.x) * d.x + static_cast<long>(d.y) * d.y;
    if (d2 > d_best) {
      d_best = d2;
      arg = i;
    }
  }
  return arg;
}

}  // namespace dp

/// Simplifies the closed polygon hull[0, n) (n >= 3) at tolerance eps (px) into poly: split at two
/// nearly opposite vertices a and b (b furthest from vertex 0, a furthest from b), Douglas-Peucker on
/// both chains, then, as cv::approxPolyDP's second stage does, drop any vertex (a and b included)
/// within eps / sqrt(2) of the line through its neighbours while more than 3 remain. False when the
/// result would need more than max_polygon_vertices vertices or the hull has no extent.
inline bool douglas_peucker_closed(const cv::Point* hull, std::size_t n, double eps,
                                   SmallPolygon& poly) noexcept {
  poly.n = 0;
  const std::size_t b = dp::furthest_from(hull, n, 0);
  const std::size_t a = dp::furthest_from(hull, n, b);
  if (a == b) return false;
  bool ok = poly.push(hull[a]);
  ok = ok && dp::simplify(hull, a, b, n, eps, poly);
  ok = ok && poly.push(hull[b]);
  ok = ok && dp::simplify(hull, b, a, n, eps, poly);
  if (!ok) return false;
  for (bool removed = true; removed && poly.n > 3;) {
    removed = false;
    for (std::size_t i = 0; i < poly.n && poly.n > 3; ++i) {
      const cv::Point2d p0(poly[(i + poly.n - 1) % poly.n]), p1(poly[i]), p2(poly[(i + 1) % poly.n]);
      const cv::Point2d d = p2 - p0, v = p1 - p0;
      const double cross = d.x * v.y - d.y * v.x;
      if (cross * cross <= 0.5 * eps * eps * d.dot(d) && (p1 - p0).dot(p2 - p1) >= 0.0) {
        for (std::size_t j = i; j + 1 < poly.n; ++j) poly.v[j] = poly.v[j + 1];
        --poly.n;
        removed = true;
      }
    }
  }
  return true;
}

}  // namespace racetick::detail
