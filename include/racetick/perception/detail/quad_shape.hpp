// Shape measures of the opening's fitted polygon: corner angles, the elongation of a quadrilateral,
// and whether a polygon cut by the image border still shows one of the opening's corners.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <vector>

#include <opencv2/core.hpp>

#include "racetick/core/gate.hpp"
#include "racetick/perception/detail/polygon_border.hpp"

namespace racetick::detail {

/// cos of an angle in degrees: an interior angle outside [a, 180 - a] has |cos| above cos(a).
inline double cos_deg(double angle_deg) noexcept {
  return std::cos(angle_deg * std::numbers::pi / 180.0);
}

/// Every interior angle of quadrilateral q[0, 4) within [a, 180 - a], cos_max = cos_deg(a).
inline bool quad_angles_within(const std::vector<cv::Point>& q, double cos_max) noexcept {
  for (std::size_t k = 0; k < 4; ++k) {
    const cv::Point2d p(q[k]);
    const cv::Point2d a = cv::Point2d(q[(k + 3) % 4]) - p;
    const cv::Point2d b = cv::Point2d(q[(k + 1) % 4]) - p;
    const double na = std::hypot(a.x, a.y);
    const double nb = std::hypot(b.x, b.y);
    if (na <= 0.0 || nb <= 0.0) return false;
    if (std::abs(a.dot(b) / (na * nb)) > cos_max) return false;
  }
  return true;
}

/// Long over short extent of quadrilateral q[0, 4): the mean of opposite sides.
inline double quad_elongation(const std::vector<cv::Point>& q) noexcept {
  std::array<double, corner_count> len{};
  for (std::size_t k = 0; k < 4; ++k) {
    const cv::Point d = q[(k + 1) % 4] - q[k];
    len[k] = std::hypot(d.x, d.y);
  }
  const double a = len[0] + len[2], b = len[1] + len[3];
  return std::max(a, b) / std::max(1e-9, std::min(a, b));
}

/// Polygon poly in a w x h image has two consecutive sides off the border (side_on_border at
/// border_tolerance_px) meeting at an angle within [a, 180 - a], cos_max = cos_deg(a): a corner of the
/// opening is seen (two nearly collinear pieces of one outer edge are not a corner).
inline bool seen_corner(const std::vector<cv::Point>& poly, int w, int h, int border_tolerance_px,
                        double cos_max) noexcept {
  const std::size_t m = poly.size();
  for (std::size_t k = 0; k < m; ++k) {
    const cv::Point& p0 = poly[(k + m - 1) % m];
    const cv::Point& p1 = poly[k];
    const cv::Point& p2 = poly[(k + 1) % m];
    if (side_on_border(p0, p1, w, h, border_tolerance_px) ||
        side_on_border(p1, p2, w, h, border_tolerance_px))
      continue;
    const cv::Point2d u = cv::Point2d(p0 - p1), v = cv::Point2d(p2 - p1);
    const double cos_angle = u.dot(v) / (std::hypot(u.x, u.y) * std::hypot(v.x, v.y) + 1e-12);
    if (std::abs(cos_angle) <= cos_max) return true;
  }
  return false;
}

}  // namespace racetick::detail
