// GateColor: the colour model shared by the colour gate detector and the corner keypoint model.
// A fast integer BGR test equivalent to an HSV box (hue range, minimum saturation and value) for the
// binary mask, and a continuous linear "gate-ness" score for sub-pixel edge location.
#pragma once

#include <algorithm>
#include <cstdint>

#include <opencv2/core.hpp>

#include "racetick/core/image_view.hpp"

namespace racetick {

/// HSV box on hue in degrees (0 = red, 60 = yellow, negative = towards magenta), saturation
/// (max - min) / max and value max, all evaluated with integers. The defaults accept the saturated
/// orange of highlighted (VQ1) gates and reject red, yellow, white, grey and the sky.
struct GateColor {
  double hue_min_deg = 8.0;
  double hue_max_deg = 48.0;
  /// (max - min) / max. 0.82 keeps the gate's faces (saturation ~1) and leaves out the paler glow
  /// (halo, 0.73) the VQ1 look paints around the frame and 5 cm into the opening.
  double saturation_min = 0.82;
  int value_min = 90;  ///< max(b, g, r) in [0, 255]
  /// Continuous score for sub-pixel edges: clamp(wb*b + wg*g + wr*r - score_lo, 0, score_hi - score_lo),
  /// normalised to [0, 1]. The defaults put the VQ1 gate's front face at 1, its shaded side faces
  /// (0.78 brightness) at 0.5, and the glow, the sky and the ground at 0: the area under a profile
  /// across an edge then lands on the gate's mid-plane, where GATE_3D's corners are.
  double score_wb = -3.6;
  double score_wg = 0.0;
  double score_wr = 1.0;
  double score_lo = 143.0;
  double score_hi = 255.0;
};

namespace detail {

/// Precomputed integer form of a GateColor (hue test as cross-multiplication, no division).
struct ColorTest {
  int hue_lo_x60 = 0;  // hue_min_deg (degrees); compared against 60 * (g - b) / chroma
  int hue_hi_x60 = 0;
  int sat_q8 = 0;  // saturation * 256
  int value_min = 0;

  explicit ColorTest(const GateColor& c) noexcept
      : hue_lo_x60(static_cast<int>(c.hue_min_deg)),
        hue_hi_x60(static_cast<int>(c.hue_max_deg)),
        sat_q8(static_cast<int>(c.saturation_min * 256.0)),
        value_min(c.value_min) {}

  // The orange test: red is the maximum channel, hue = 60 * (g - b) / (r - min) degrees within
  // [lo, hi], saturation and value above their minimums.
  [[nodiscard]] bool operator()(int b, int g, int r) const noexcept {
    if (r < value_min || r < g || r < b) return false;
    const int mn = std::min(g, b);
    const int chroma = r - mn;
    if (chroma * 256 < sat_q8 * r || chroma <= 0) return false;
    const int h60 = 60 * (g - b);  // hue * chroma, degrees
    return h60 >= hue_lo_x60 * chroma && h60 <= hue_hi_x60 * chroma;
  }
};

}  // namespace detail

/// Writes 255 where `bgr` (CV_8UC3) passes the colour test, 0 elsewhere, into `mask` (CV_8UC1; the
/// caller allocates it once). With `stride` > 1 only every stride-th pixel of every stride-th row is
/// tested: mask(y, x) is bgr(stride * y, stride * x), and the mask is ceil(size / stride).
inline void gate_color_mask(const cv::Mat& bgr, cv::Mat& mask, const GateColor& color,
                            int stride = 1) noexcept {
  const detail::ColorTest test(color);
  const int step = 3 * stride;
  for (int y = 0; y < mask.rows; ++y) {
    const std::uint8_t* src = bgr.ptr<std::uint8_t>(y * stride);
    std::uint8_t* dst = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      const std::uint8_t* q = src + step * x;
      dst[x] = test(q[0], q[1], q[2]) ? std::uint8_t{255} : std::uint8_t{0};
    }
  }
}

/// The normalised continuous score of one pixel, [0, 1] (see GateColor).
inline double gate_score(int b, int g, int r, const GateColor& c) noexcept {
  const double v = c.score_wb * b + c.score_wg * g + c.score_wr * r - c.score_lo;
  return std::clamp(v / (c.score_hi - c.score_lo), 0.0, 1.0);
}

/// A cv::Mat header over an ImageView (no copy). OpenCV's Mat takes a non-const pointer; the
/// policies only ever read through it.
inline cv::Mat as_mat(const ImageView& frame) noexcept {
  return cv::Mat(frame.height_px, frame.width_px, CV_8UC3,
                 const_cast<std::uint8_t*>(frame.data),  // NOLINT: read-only use
                 frame.stride_bytes);
}

}  // namespace racetick
