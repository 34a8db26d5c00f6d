// ImageView <-> cv::Mat, both without copying: for the OpenCV policies, the simulator, replay and
// hosts that hold their frames in a cv::Mat. Kept out of image_view.hpp so that the core types stay
// free of OpenCV; include this one on purpose.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>

#include "racetick/core/image_view.hpp"

namespace racetick {

/// The library's view of an 8-bit BGR cv::Mat (valid while `bgr` lives and is not reallocated).
inline ImageView view_of(const cv::Mat& bgr, std::int64_t frame_id = -1, double t_capture_s = 0.0) noexcept {
  return ImageView{bgr.data, bgr.cols, bgr.rows, bgr.step[0], frame_id, t_capture_s};
}

/// A cv::Mat header over an ImageView (no copy). OpenCV's Mat takes a non-const pointer; the
/// policies only ever read through it.
inline cv::Mat as_mat(const ImageView& frame) noexcept {
  return cv::Mat(frame.height_px, frame.width_px, CV_8UC3,
                 const_cast<std::uint8_t*>(frame.data),  // NOLINT: read-only use
                 frame.stride_bytes);
}

}  // namespace racetick
