// Which sides of a polygon traced inside a region lie along the region's border (a hole closed by
// the border, not by the gate).
#pragma once

#include <opencv2/core.hpp>

namespace racetick::detail {

/// Side a -> b of a polygon in a w x h region (px) lies along one of the region's borders: both
/// ends within tolerance_px of the same border row or column.
inline bool side_on_border(const cv::Point& a, const cv::Point& b, int w, int h, int tolerance_px) noexcept {
  const int lo = tolerance_px, hi_x = w - 1 - tolerance_px, hi_y = h - 1 - tolerance_px;
  return (a.x <= lo && b.x <= lo) || (a.y <= lo && b.y <= lo) || (a.x >= hi_x && b.x >= hi_x) ||
         (a.y >= hi_y && b.y >= hi_y);
}

}  // namespace racetick::detail
