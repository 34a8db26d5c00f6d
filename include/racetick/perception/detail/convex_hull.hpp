// Convex hull of integer points by Andrew's monotone chain, allocation-free: the points come sorted
// by row then column (as a raster scan gives them) and the hull goes into a caller's buffer.
#pragma once

#include <cstddef>
#include <vector>

#include <opencv2/core.hpp>

namespace racetick::detail {

/// The convex hull of pts_yx (sorted by (y, x), no duplicates): its vertices, without collinear
/// points, go to hull[0, returned count), one closed walk (lower chain in (y, x) then upper). hull is
/// resized to 2 x pts_yx.size() (reserve that once to keep the call allocation-free). Fewer than 3
/// points or all collinear: fewer than 3 vertices.
inline std::size_t convex_hull_sorted_yx(const std::vector<cv::Point>& pts_yx, std::vector<cv::Point>& hull) {
  if (pts_yx.empty()) return 0;
  // In swapped coordinates (y, x) the usual algorithm: turn > 0 is a left turn there.
  const auto turn = [](const cv::Point& o, const cv::Point& a, const cv::Point& b) {
    return static_cast<long>(a.y - o.y) * (b.x - o.x) - static_cast<long>(a.x - o.x) * (b.y - o.y);
  };
  hull.resize(2 * pts_yx.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts_yx.size(); ++i) {
    while (k >= 2 && turn(hull[k - 2], hull[k - 1], pts_yx[i]) <= 0) --k;
    hull[k++] = pts_yx[i];
  }
  for (std::size_t i = pts_yx.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && turn(hull[k - 2], hull[k - 1], pts_yx[i]) <= 0) --k;
    hull[k++] = pts_yx[i];
  }
  return k - 1;  // the last point repeats the first
}

}  // namespace racetick::detail
