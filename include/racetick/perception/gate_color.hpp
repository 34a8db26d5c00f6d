// GateColor: the colour model shared by the colour gate detector and the corner keypoint model.
// A fast integer BGR test equivalent to an HSV box (hue range, minimum saturation and value) for the
// binary mask, and a continuous linear "gate-ness" score for sub-pixel edge location.
#pragma once

#include <algorithm>
#include <cstdint>

#include <opencv2/core.hpp>
#include <opencv2/core/hal/intrin.hpp>

#include "racetick/core/image_view.hpp"
#include "racetick/core/image_view_mat.hpp"  // as_mat: the policies read frames through a cv::Mat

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

namespace detail {

/// The rounded 2x2 mean of output pixel x from source rows a and b (BGR), channel c.
inline int mean_2x2(const std::uint8_t* a, const std::uint8_t* b, int x, int c) noexcept {
  const int i = 6 * x + c;
  return (a[i] + a[i + 3] + b[i] + b[i + 3] + 2) >> 2;
}

#if CV_SIMD128
/// ColorTest on 8 lanes (values 0..255): 0xFFFF where the pixel passes. Valid when the test's
/// constants keep every product inside 16 bits (simd_safe()).
inline cv::v_uint16x8 color_test_8(const cv::v_uint16x8& b, const cv::v_uint16x8& g, const cv::v_uint16x8& r,
                                   const ColorTest& t) noexcept {
  using namespace cv;
  const v_uint16x8 mn = v_min(g, b);
  const v_uint16x8 chroma = r - mn;  // wraps where r < mn: those lanes fail r >= g, b below
  v_uint16x8 ok = (r >= v_setall_u16(static_cast<ushort>(t.value_min))) & (r >= g) & (r >= b) &
                  (chroma > v_setzero_u16());
  ok &= (chroma << 8) >= v_mul_wrap(v_setall_u16(static_cast<ushort>(t.sat_q8)), r);
  const v_int16x8 c16 = v_reinterpret_as_s16(chroma);
  const v_int16x8 h60 = v_mul_wrap(v_reinterpret_as_s16(g) - v_reinterpret_as_s16(b), v_setall_s16(60));
  const v_int16x8 in_hue = (h60 >= v_mul_wrap(v_setall_s16(static_cast<short>(t.hue_lo_x60)), c16)) &
                           (h60 <= v_mul_wrap(v_setall_s16(static_cast<short>(t.hue_hi_x60)), c16));
  return ok & v_reinterpret_as_u16(in_hue);
}

/// 8 rounded 2x2 means from 16 source pixels of one channel in rows a and b: each u16 lane holds
/// a horizontal pair (low byte the even pixel).
inline cv::v_uint16x8 mean_2x2_8(const cv::v_uint8x16& a, const cv::v_uint8x16& b) noexcept {
  using namespace cv;
  const v_uint16x8 aw = v_reinterpret_as_u16(a), bw = v_reinterpret_as_u16(b);
  const v_uint16x8 low = v_setall_u16(0xff);
  return ((aw & low) + (aw >> 8) + (bw & low) + (bw >> 8) + v_setall_u16(2)) >> 2;
}
#endif

/// The smallest r - b of a pixel that can pass the test when its hue is not below red (hue_min_deg
/// >= 0: then g >= b, chroma = r - b >= saturation_min x value_min); 0 when no such bound exists.
inline int min_red_over_blue(const ColorTest& t) noexcept {
  if (t.hue_lo_x60 < 0 || t.sat_q8 <= 0 || t.value_min <= 0) return 0;
  return std::max(1, (t.sat_q8 * t.value_min + 255) / 256);
}

#if CV_SIMD128
/// False when no 2x2 mean of the 16 output pixels starting at source byte `a` (row a) and `b` (row
/// b) can pass a test whose min_red_over_blue() is `chroma_min` >= 2: every source column's largest
/// r minus its smallest b stays below it (a mean's r - b is at most the largest of those, as each
/// mean takes two columns). A block of sky or ground then costs a sixth of the full test.
inline bool block_may_pass(const std::uint8_t* a, const std::uint8_t* b, int chroma_min) noexcept {
  using namespace cv;
  // Blue bytes of the 96 source bytes: offsets 0 mod 3 within each of the six vectors.
  const v_uint8x16 phase0(255, 0, 0, 255, 0, 0, 255, 0, 0, 255, 0, 0, 255, 0, 0, 255);
  const v_uint8x16 phase1(0, 0, 255, 0, 0, 255, 0, 0, 255, 0, 0, 255, 0, 0, 255, 0);
  const v_uint8x16 phase2(0, 255, 0, 0, 255, 0, 0, 255, 0, 0, 255, 0, 0, 255, 0, 0);
  const v_uint8x16 phase[3] = {phase0, phase1, phase2};
  v_uint8x16 hi[7], lo[6];
  for (int k = 0; k < 6; ++k) {
    const v_uint8x16 va = v_load(a + 16 * k), vb = v_load(b + 16 * k);
    hi[k] = v_max(va, vb);
    lo[k] = v_min(va, vb);
  }
  hi[6] = v_setzero_u8();  // the red of the last blue byte (offset 93) is offset 95: inside the block
  v_uint8x16 worst = v_setzero_u8();
  for (int k = 0; k < 6; ++k) {
    const v_uint8x16 red = v_extract<2>(hi[k], hi[k + 1]);  // byte j + 2: the red beside blue byte j
    worst = v_max(worst, (red - lo[k]) & phase[k % 3]);     // saturating: 0 where b > r
  }
  return v_check_any(worst > v_setall_u8(static_cast<uchar>(chroma_min - 1)));
}
#endif

/// Asks the cache for the 96 bytes from p (two cache lines cover them when aligned, a third is
/// the next block's). A hint only: without the GCC / Clang builtin it does nothing.
inline void prefetch_96(const std::uint8_t* p) noexcept {
#if defined(__GNUC__) || defined(__clang__)
  __builtin_prefetch(p);
  __builtin_prefetch(p + 64);
#else
  (void)p;
#endif
}

/// True when ColorTest's products fit the 16-bit lanes of color_test_8.
inline bool simd_safe(const ColorTest& t) noexcept {
  return t.sat_q8 >= 0 && t.sat_q8 <= 256 && t.value_min >= 0 && t.value_min <= 255 && t.hue_lo_x60 >= -128 &&
         t.hue_lo_x60 <= 128 && t.hue_hi_x60 >= -128 && t.hue_hi_x60 <= 128;
}

}  // namespace detail

/// gate_color_mask of the frame halved by 2x2 means (cv::resize INTER_AREA to half size: each mean
/// rounded, (a + b + c + d + 2) / 4) in one pass without the halved frame, 16 output pixels at a
/// time with OpenCV's universal intrinsics (SSE2, NEON) where they exist. A block of 16 whose source
/// pixels cannot reach the test's red-over-blue (sky, ground) is written 0 without the means (same
/// result, a sixth of the work), and the rows two on are prefetched. `mask` is exactly half of `bgr`
/// (CV_8UC3) in both directions.
inline void gate_color_mask_halved(const cv::Mat& bgr, cv::Mat& mask, const GateColor& color) noexcept {
  const detail::ColorTest test(color);
  // Blocks that cannot pass are skipped when the bound exists and fits a byte.
  const int chroma_min = detail::min_red_over_blue(test);
  const bool pretest = chroma_min >= 2 && chroma_min <= 255;
  for (int y = 0; y < mask.rows; ++y) {
    const std::uint8_t* a = bgr.ptr<std::uint8_t>(2 * y);
    const std::uint8_t* b = bgr.ptr<std::uint8_t>(2 * y + 1);
    std::uint8_t* dst = mask.ptr<std::uint8_t>(y);
    int x = 0;
#if CV_SIMD128
    if (detail::simd_safe(test)) {
      // The row pair two output rows on is fetched while this one is tested: a camera frame is
      // usually not in the cache, and the test alone does not hide the memory's latency.
      const int y_ahead = std::min(mask.rows - 1, y + 2);
      const std::uint8_t* a_ahead = bgr.ptr<std::uint8_t>(2 * y_ahead);
      const std::uint8_t* b_ahead = bgr.ptr<std::uint8_t>(2 * y_ahead + 1);
      bool last_passed = false;  // inside a gate the next block passes too: no pre-test then
      for (; x + 16 <= mask.cols; x += 16) {
        detail::prefetch_96(a_ahead + 6 * x);  // the block's 96 bytes, two rows down
        detail::prefetch_96(b_ahead + 6 * x);
        if (pretest && !last_passed && !detail::block_may_pass(a + 6 * x, b + 6 * x, chroma_min)) {
          cv::v_store(dst + x, cv::v_setzero_u8());
          continue;
        }
        cv::v_uint8x16 b0, g0, r0, b1, g1, r1, b2, g2, r2, b3, g3, r3;
        cv::v_load_deinterleave(a + 6 * x, b0, g0, r0);  // row a, source pixels 2x .. 2x + 15
        cv::v_load_deinterleave(a + 6 * x + 48, b1, g1, r1);
        cv::v_load_deinterleave(b + 6 * x, b2, g2, r2);  // row b
        cv::v_load_deinterleave(b + 6 * x + 48, b3, g3, r3);
        const cv::v_uint16x8 lo = detail::color_test_8(detail::mean_2x2_8(b0, b2), detail::mean_2x2_8(g0, g2),
                                                       detail::mean_2x2_8(r0, r2), test);
        const cv::v_uint16x8 hi = detail::color_test_8(detail::mean_2x2_8(b1, b3), detail::mean_2x2_8(g1, g3),
                                                       detail::mean_2x2_8(r1, r3), test);
        const cv::v_uint8x16 pass = cv::v_pack(lo, hi);
        last_passed = cv::v_check_any(pass);
        cv::v_store(dst + x, pass);
      }
    }
#endif
    for (; x < mask.cols; ++x) {
      const bool pass =
          test(detail::mean_2x2(a, b, x, 0), detail::mean_2x2(a, b, x, 1), detail::mean_2x2(a, b, x, 2));
      dst[x] = pass ? std::uint8_t{255} : std::uint8_t{0};
    }
  }
}

/// The normalised continuous score of one pixel, [0, 1] (see GateColor).
inline double gate_score(int b, int g, int r, const GateColor& c) noexcept {
  const double v = c.score_wb * b + c.score_wg * g + c.score_wr * r - c.score_lo;
  return std::clamp(v / (c.score_hi - c.score_lo), 0.0, 1.0);
}

}  // namespace racetick
