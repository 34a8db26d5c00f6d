// The gate's opening inside a search region to pixel accuracy, allocation-free: the colour test on a
// strided grid, its holes (run-length labelling), the hole matching the target box, the convex hull
// of that hole grown by one pixel and its Douglas-Peucker polygon.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "racetick/core/image_view.hpp"
#include "racetick/perception/detail/convex_hull.hpp"
#include "racetick/perception/detail/douglas_peucker.hpp"
#include "racetick/perception/detail/hole_labelling.hpp"
#include "racetick/perception/gate_color.hpp"

namespace racetick::detail {

/// An axis-aligned box in continuous full-resolution pixel coordinates.
struct BoxPx {
  double x0, y0, x1, y1;
};

class CoarseOpening {
 public:
  /// Finds the opening in region `roi` of frame f, sampled every `stride`-th pixel of every
  /// stride-th row: an mw x mh mask whose outermost rows and columns count as gate colour (an
  /// opening cut by the region's border stays a hole). The hole whose box best matches `target`
  /// (IoU >= min_box_iou) gives polygon(): the convex hull of its pixels grown by one pixel (the gate
  /// pixels bordering it; a gate behind this one, seen through the opening and touching its edge,
  /// notches the hole, the hull removes the notch), simplified at approx_epsilon of the hull's
  /// perimeter. Vertices in mask px. False when no hole matches or the polygon is degenerate.
  /// Buffers are sized for the whole frame on the first call with a frame size (bad_alloc there).
  bool find(const ImageView& f, const cv::Rect& roi, int stride, int mw, int mh, const BoxPx& target,
            const GateColor& color, double min_box_iou, double approx_epsilon) {
    poly_.n = 0;
    if (buffers_w_ != f.width_px || buffers_h_ != f.height_px) {  // once per frame size
      buffers_w_ = f.width_px;
      buffers_h_ = f.height_px;
      holes_.reserve(f.width_px, f.height_px);
      pts_yx_.reserve(2 * static_cast<std::size_t>(f.height_px) + 8);
      hull_.reserve(4 * static_cast<std::size_t>(f.height_px) + 16);
    }
    scan(f, roi, stride, mw, mh, color);
    const std::size_t best = best_hole(roi, stride, target, min_box_iou);
    if (best == holes_.runs().size()) return false;
    holes_.grown_outline(best, mw, pts_yx_);
    if (pts_yx_.size() < 3) return false;
    const std::size_t n = convex_hull_sorted_yx(pts_yx_, hull_);
    if (n < 3) return false;
    double perimeter = 0.0;
    for (std::size_t i = 0; i < n; ++i) perimeter += cv::norm(hull_[(i + 1) % n] - hull_[i]);
    const double eps = std::max(1.0, approx_epsilon * perimeter);
    return douglas_peucker_closed(hull_.data(), n, eps, poly_);
  }

  [[nodiscard]] const SmallPolygon& polygon() const noexcept { return poly_; }

 private:
  // The colour test at every stride-th pixel, row by row, into the labelling. Its cost is the
  // frame's memory (each tested row is read from end to end): the next row is prefetched.
  void scan(const ImageView& f, const cv::Rect& roi, int stride, int mw, int mh, const GateColor& color) {
    const ColorTest test(color);
    holes_.clear();
    const std::size_t step = 3 * static_cast<std::size_t>(stride);
    for (int y = 1; y < mh - 1; ++y) {
      const std::uint8_t* row = f.row(roi.y + y * stride) + 3 * static_cast<std::size_t>(roi.x);
      if (y + 1 < mh - 1) {  // the next sampled row is far from this one: ask for it early
        const std::uint8_t* next = row + f.stride_bytes * static_cast<std::size_t>(stride);
        for (std::size_t b = 0; b < 3 * static_cast<std::size_t>(roi.width); b += 64)
          __builtin_prefetch(next + b);
      }
      holes_.add_row(y, mw, [&](int x) {
        const std::uint8_t* q = row + step * static_cast<std::size_t>(x);
        return test(q[0], q[1], q[2]);
      });
    }
    holes_.finish();
  }

  // The hole (its root run) whose box best overlaps the target box, at least min_iou; else the
  // number of runs. A hole's box is that of the gate pixels bordering it, from its first hole
  // pixel on.
  [[nodiscard]] std::size_t best_hole(const cv::Rect& roi, int stride, const BoxPx& t, double min_iou) const {
    const double st = stride;
    const std::vector<HoleRun>& runs = holes_.runs();
    std::size_t best = runs.size();
    double best_iou = min_iou;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      if (!holes_.is_root(i)) continue;
      const HoleRun& r = runs[i];
      const double x0 = roi.x + st * r.bx0, y0 = roi.y + st * r.by0;
      const double x1 = roi.x + st * (r.bx1 + 1.0), y1 = roi.y + st * (r.by1 + 1.0);
      const double ix = std::min(x1, t.x1) - std::max(x0, t.x0);
      const double iy = std::min(y1, t.y1) - std::max(y0, t.y0);
      if (ix <= 0.0 || iy <= 0.0) continue;
      const double inter = ix * iy;
      const double iou = inter / ((x1 - x0) * (y1 - y0) + (t.x1 - t.x0) * (t.y1 - t.y0) - inter);
      if (iou > best_iou) {
        best_iou = iou;
        best = i;
      }
    }
    return best;
  }

  HoleLabelling holes_;
  std::vector<cv::Point> pts_yx_;  // the chosen hole's grown outline, sorted by row then column
  std::vector<cv::Point> hull_;
  SmallPolygon poly_;
  int buffers_w_ = 0, buffers_h_ = 0;
};

}  // namespace racetick::detail
