// The renderer's sensor effects on a finished frame: motion blur along the image motion the body
// rates cause during the exposure, and Gaussian sensor noise from a precomputed texture (a different
// offset per frame, deterministic for seed and frame index).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "racetick/core/camera.hpp"
#include "racetick/sim/random.hpp"

namespace racetick::sim::detail {

/// Largest motion-blur kernel, pixels (odd).
inline constexpr int max_blur_kernel_px = 31;

/// Blurs img along the image motion of a camera rotating at omega_frd_radps (body FRD) during
/// exposure_time_s; no blur under 1.5 px of motion.
inline void apply_motion_blur(cv::Mat& img, const Camera& camera, const Eigen::Vector3d& omega_frd_radps,
                              double exposure_time_s) {
  // A camera rotating at w sees the image centre move at f * (-w_y, w_x) (camera frame).
  const Eigen::Vector3d w_cam = camera.T_body_cam.linear().transpose() * omega_frd_radps;
  const double vx = -camera.intrinsics.fx_px * w_cam.y(), vy = camera.intrinsics.fy_px * w_cam.x();
  const double lx = vx * exposure_time_s, ly = vy * exposure_time_s;
  const double len = std::hypot(lx, ly);
  if (len < 1.5) return;
  const int ksize = std::min(max_blur_kernel_px, 2 * static_cast<int>(std::ceil(0.5 * len)) + 1);
  cv::Mat k = cv::Mat::zeros(ksize, ksize, CV_32F);
  const double c = 0.5 * (ksize - 1);
  const double sx = lx / len * 0.5 * std::min(len, ksize - 1.0),
               sy = ly / len * 0.5 * std::min(len, ksize - 1.0);
  cv::line(k, cv::Point(static_cast<int>(std::lround(c - sx)), static_cast<int>(std::lround(c - sy))),
           cv::Point(static_cast<int>(std::lround(c + sx)), static_cast<int>(std::lround(c + sy))),
           cv::Scalar(1.0));
  k /= cv::sum(k)[0];
  cv::filter2D(img, img, -1, k);
}

/// Gaussian sensor noise (std dev sigma grey levels per channel) from a texture larger than the frame,
/// split into a positive and a negative part so it applies with two saturating 8-bit passes.
class SensorNoise {
 public:
  /// Margin of the texture beyond the frame: the range of the per-frame offset, pixels.
  static constexpr int pad_px = 96;

  SensorNoise() = default;
  /// No noise when sigma <= 0.
  SensorNoise(int width, int height, double sigma, std::uint64_t seed)
      : seed_(seed), width_(width), height_(height) {
    if (sigma <= 0.0) return;
    pos_.create(height + pad_px, width + pad_px, CV_8UC3);
    neg_.create(height + pad_px, width + pad_px, CV_8UC3);
    Rng rng(hash_words(seed, 0x6e6f697365ull));
    for (int y = 0; y < pos_.rows; ++y) {
      auto* pp = pos_.ptr<std::uint8_t>(y);
      auto* pn = neg_.ptr<std::uint8_t>(y);
      for (int x = 0; x < pos_.cols * 3; ++x) {
        const double v = std::clamp(std::round(rng.normal() * sigma), -255.0, 255.0);
        pp[x] = static_cast<std::uint8_t>(v > 0 ? v : 0);
        pn[x] = static_cast<std::uint8_t>(v < 0 ? -v : 0);
      }
    }
  }

  void apply(cv::Mat& img, std::uint64_t frame_index) const {
    if (pos_.empty()) return;
    const std::uint64_t h = hash_words(seed_, frame_index, 0x6f6666ull);
    const int ox = static_cast<int>(h % static_cast<std::uint64_t>(pad_px));
    const int oy = static_cast<int>((h >> 20) % static_cast<std::uint64_t>(pad_px));
    const cv::Rect roi(ox, oy, width_, height_);
    cv::add(img, pos_(roi), img);
    cv::subtract(img, neg_(roi), img);
  }

 private:
  std::uint64_t seed_ = 0;
  int width_ = 0, height_ = 0;
  cv::Mat pos_, neg_;
};

}  // namespace racetick::sim::detail
