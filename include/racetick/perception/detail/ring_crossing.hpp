// Crossing a gate's ring in the detector's mask: from inside an opening, outward across the ring's
// bar, to the first background pixel beyond it.
#pragma once

#include <cmath>
#include <cstdint>

#include <opencv2/core.hpp>

namespace racetick::detail {

/// Walks the mask (non-zero = gate colour; its outermost rows and columns painted) from `from` along
/// the unit direction `dir`, one pixel a step (rounded): up to 3 px of background (a hull runs inside
/// the notches of its hole), then the ring, then the first background pixel beyond it, returned with
/// the ring's width in ring_px. (-1, -1) when no ring starts within 3 px or the walk reaches the
/// painted border first.
inline cv::Point first_background_beyond_ring(const cv::Mat& mask, const cv::Point2d& from,
                                              const cv::Point2d& dir, int& ring_px) {
  const int w = mask.cols, h = mask.rows;
  ring_px = 0;
  bool in_ring = false;
  const int max_steps = w + h;
  for (int t = 0; t < max_steps; ++t) {
    const int x = static_cast<int>(std::lround(from.x + t * dir.x));
    const int y = static_cast<int>(std::lround(from.y + t * dir.y));
    if (x < 1 || y < 1 || x >= w - 1 || y >= h - 1) break;  // reached the painted border
    const bool ring = mask.at<std::uint8_t>(y, x) != 0;
    if (ring) {
      in_ring = true;
      ++ring_px;
    } else if (in_ring) {
      return cv::Point(x, y);
    } else if (t > 3) {
      break;  // no ring behind this side
    }
  }
  return cv::Point(-1, -1);
}

}  // namespace racetick::detail
