// The detector's box of a gate opening from the hole its mask leaves: the hole's pixel box in full
// resolution, grown to the mid-plane opening (the glow inside the opening, the frame's depth off-axis).
#pragma once

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

#include "racetick/core/detection.hpp"

namespace racetick::detail {

/// Mid-plane width over hole width across the view, for a hole of this elongation (long / short)
/// seen at angle t off-axis: hole short / long = cos t - depth_over_hole sin t, the mid-plane
/// opening's = cos t (perspective neglected). In [1, 2].
inline double oblique_growth(double elongation, double depth_over_hole) noexcept {
  const double d = std::max(0.0, depth_over_hole);
  const double short_over_long = 1.0 / std::max(1.0, elongation);
  const double amplitude = std::hypot(1.0, d);
  const double t = std::acos(std::min(1.0, short_over_long / amplitude)) - std::atan(d);
  if (t <= 0.0) return 1.0;
  return std::clamp(std::cos(t) / short_over_long, 1.0, 2.0);
}

/// The normalised box of the opening whose hole has bounding box r in a w x h detection image of a
/// frame_w x frame_h frame, grown about its centre by grow_x, grow_y. The hole contour runs on the
/// ring pixels bordering the opening, so the opening starts one pixel inside it, except where the
/// image border closes it; a side closed by the image border stays there.
inline BBoxNorm opening_box(const cv::Rect& r, int w, int h, int frame_w, int frame_h, double grow_x,
                            double grow_y) noexcept {
  const double sx = static_cast<double>(frame_w) / w;  // full px per detection px
  const double sy = static_cast<double>(frame_h) / h;
  const double x0 = (r.x <= 0 ? 0.0 : r.x + 1.0) * sx;
  const double y0 = (r.y <= 0 ? 0.0 : r.y + 1.0) * sy;
  const double x1 = (r.x + r.width >= w ? w : r.x + r.width - 1.0) * sx;
  const double y1 = (r.y + r.height >= h ? h : r.y + r.height - 1.0) * sy;
  const double gx = 0.5 * (grow_x - 1.0) * (x1 - x0);
  const double gy = 0.5 * (grow_y - 1.0) * (y1 - y0);
  const double ox0 = r.x <= 0 ? x0 : std::max(0.0, x0 - gx);
  const double oy0 = r.y <= 0 ? y0 : std::max(0.0, y0 - gy);
  const double ox1 = r.x + r.width >= w ? x1 : std::min(static_cast<double>(frame_w), x1 + gx);
  const double oy1 = r.y + r.height >= h ? y1 : std::min(static_cast<double>(frame_h), y1 + gy);
  return BBoxNorm{0.5 * (ox0 + ox1) / frame_w, 0.5 * (oy0 + oy1) / frame_h, (ox1 - ox0) / frame_w,
                  (oy1 - oy0) / frame_h};
}

}  // namespace racetick::detail
