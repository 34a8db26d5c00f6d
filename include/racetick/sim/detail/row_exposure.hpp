// The renderer's exposure at speed: a frame integrated over time from sub-frames rendered along the
// body's motion. Each row integrates the sub-frames inside its own exposure window, which a rolling
// shutter shifts row by row (top row first); a global shutter gives every row the same window.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>

#include "racetick/geometry/detail/so3.hpp"

namespace racetick::sim::detail {

/// When the sub-frames are taken and what each row takes of them. Times are relative to the middle
/// row's mid-exposure (the frame's reference time, where the ground truth is).
struct ExposureTimes {
  int samples = 1;          ///< sub-frames
  double exposure_s = 0.0;  ///< each row's exposure
  double readout_s = 0.0;   ///< first row's to last row's exposure start (0: global shutter)

  /// The sub-frames span every row's window: readout plus one exposure.
  [[nodiscard]] double span_s() const noexcept { return exposure_s + readout_s; }
  [[nodiscard]] double sample_time_s(int i) const noexcept {
    return samples <= 1 ? 0.0 : (static_cast<double>(i) / (samples - 1.0) - 0.5) * span_s();
  }
  [[nodiscard]] double row_centre_s(int row, int rows) const noexcept {
    return rows <= 1 ? 0.0 : (static_cast<double>(row) / (rows - 1.0) - 0.5) * readout_s;
  }
  /// The share of sub-frame i in a row's exposure centred at row_centre_s: the overlap of the
  /// sub-frame's bin (half-way to its neighbours) with the window [c - E/2, c + E/2], over E; with no
  /// exposure, 1 for the sub-frame nearest the row's time. Over i the shares of a row sum to 1.
  [[nodiscard]] double share(int i, double row_centre_s) const noexcept {
    if (samples <= 1) return 1.0;
    const double step = span_s() / (samples - 1.0);
    const double t = sample_time_s(i);
    if (!(exposure_s > 1e-9) || !(step > 0.0)) {
      const int nearest =
          step > 0.0 ? static_cast<int>(std::lround((row_centre_s + 0.5 * span_s()) / step)) : 0;
      return std::clamp(nearest, 0, samples - 1) == i ? 1.0 : 0.0;
    }
    const double lo = std::max(t - 0.5 * step, row_centre_s - 0.5 * exposure_s);
    const double hi = std::min(t + 0.5 * step, row_centre_s + 0.5 * exposure_s);
    return hi > lo ? (hi - lo) / exposure_s : 0.0;
  }
};

/// The body pose tau seconds from T_world_body at constant world velocity and body rate (FRD).
[[nodiscard]] inline Eigen::Isometry3d constant_motion_pose(const Eigen::Isometry3d& T_world_body,
                                                            const Eigen::Vector3d& v_world_ned_mps,
                                                            const Eigen::Vector3d& omega_frd_radps,
                                                            double tau_s) {
  Eigen::Isometry3d T = T_world_body;
  T.translation() += v_world_ned_mps * tau_s;
  T.linear() = T_world_body.linear() * racetick::detail::exp_so3(omega_frd_radps * tau_s);
  return T;
}

/// Per-row weighted sum of 8-bit BGR sub-frames (float accumulator; storage reused across frames).
class RowExposure {
 public:
  void begin(int rows, int cols) {
    acc_.create(rows, cols, CV_32FC3);
    acc_.setTo(cv::Scalar::all(0.0));
  }
  void add(const cv::Mat& sub_bgr, const ExposureTimes& times, int sample) {
    const int n = acc_.cols * 3;
    for (int y = 0; y < acc_.rows; ++y) {
      const auto w = static_cast<float>(times.share(sample, times.row_centre_s(y, acc_.rows)));
      if (w <= 0.0F) continue;
      float* a = acc_.ptr<float>(y);
      const std::uint8_t* s = sub_bgr.ptr<std::uint8_t>(y);
      for (int x = 0; x < n; ++x) a[x] += w * static_cast<float>(s[x]);
    }
  }
  /// Rounded and saturated into out_bgr (CV_8UC3).
  void finish(cv::Mat& out_bgr) const { acc_.convertTo(out_bgr, CV_8UC3); }

 private:
  cv::Mat acc_;
};

}  // namespace racetick::sim::detail
