// Test support: the library's ImageView over an 8-bit BGR cv::Mat (no copy), for every perception test.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>

#include "racetick/core/image_view.hpp"

namespace racetick::test {

/// The library's view of an 8-bit BGR image (valid while `bgr` lives and is not reallocated).
inline ImageView bgr_view(const cv::Mat& bgr, std::int64_t frame_id = -1, double t_capture_s = 0.0) {
  ImageView v;
  v.data = bgr.data;
  v.width_px = bgr.cols;
  v.height_px = bgr.rows;
  v.stride_bytes = bgr.step[0];
  v.frame_id = frame_id;
  v.t_capture_s = t_capture_s;
  return v;
}

}  // namespace racetick::test
