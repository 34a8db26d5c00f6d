// Test support: the leftmost and rightmost set pixel of each row of a binary mask, the form in which
// the corner model's hole labelling hands a hole's outline to the convex hull.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace racetick::test {

/// Per row of mask (CV_8UC1, non-zero = set) from top to bottom: (leftmost, y), then (rightmost, y)
/// when it differs; rows without a set pixel are skipped.
inline std::vector<cv::Point> row_extents(const cv::Mat& mask) {
  std::vector<cv::Point> out;
  for (int y = 0; y < mask.rows; ++y) {
    int lo = -1, hi = -1;
    for (int x = 0; x < mask.cols; ++x) {
      if (mask.at<std::uint8_t>(y, x) == 0) continue;
      if (lo < 0) lo = x;
      hi = x;
    }
    if (lo < 0) continue;
    out.emplace_back(lo, y);
    if (hi > lo) out.emplace_back(hi, y);
  }
  return out;
}

}  // namespace racetick::test
