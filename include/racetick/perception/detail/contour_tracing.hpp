// Border following (Suzuki & Abe 1985) of a binary mask into contours with a two-level hierarchy
// (outer borders and their holes), allocation-free after reserve(). It gives what
// cv::findContours(mask, contours, hierarchy, RETR_CCOMP, CHAIN_APPROX_SIMPLE) gives, point for
// point and in the same order, so the colour detector's decisions are unchanged; findContours
// allocates its sequences, its padded copy and its output vectors on every call.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/hal/intrin.hpp>

namespace racetick::detail {

/// One traced border.
struct TracedContour {
  std::uint32_t begin = 0;  // first point in the tracer's point pool
  std::uint32_t count = 0;  // points (CHAIN_APPROX_SIMPLE: the border's corners)
  int parent = -1;          // discovery index of the outer border around a hole; -1 for outer borders
  int first_child = -1;     // discovery index of the most recently found hole (children are prepended)
  int next_sibling = -1;    // discovery index of the sibling found before this one
  int prev_sibling = -1;    // ... and of the one found after it
  bool is_hole = false;
};

class ContourTracer {
 public:
  /// Sizes every buffer for masks of up to width x height pixels holding at most max_points corner
  /// points and max_contours borders in all. The only allocating call. Any mask fits 4 x (w+2) x (h+2)
  /// points and (w+2) x (h+2) / 2 borders (every pixel a border, a one-pixel line walked on both
  /// sides); a camera frame's mask has a few dozen borders, so callers reserve far less.
  void reserve(int width, int height, std::size_t max_points, std::size_t max_contours) {
    const auto w = static_cast<std::size_t>(std::max(1, width) + 2);
    const auto h = static_cast<std::size_t>(std::max(1, height) + 2);
    labels_.assign(w * h, 0);
    points_.resize(std::max<std::size_t>(1, max_points));
    contours_.resize(std::max<std::size_t>(1, max_contours));
    order_.resize(contours_.size());
    output_index_.resize(contours_.size());
    capacity_w_ = static_cast<int>(w) - 2;
    capacity_h_ = static_cast<int>(h) - 2;
  }

  /// The capacity any width x height mask fits in (reserve's worst case).
  static std::size_t worst_case_points(int width, int height) noexcept {
    return 4 * static_cast<std::size_t>(width + 2) * static_cast<std::size_t>(height + 2);
  }
  static std::size_t worst_case_contours(int width, int height) noexcept {
    return static_cast<std::size_t>(width + 2) * static_cast<std::size_t>(height + 2) / 2 + 2;
  }
  [[nodiscard]] std::size_t point_capacity() const noexcept { return points_.size(); }

  /// Traces every border of `mask` (CV_8UC1, non-zero = foreground; its outermost pixels are
  /// treated as if a zero border surrounded them). False when the mask is larger than reserved or
  /// the frame has more borders than the pools hold (the result is then empty): a degraded frame.
  bool trace(const cv::Mat& mask) noexcept {
    n_contours_ = 0;
    n_points_ = 0;
    first_root_ = -1;
    if (mask.type() != CV_8UC1 || mask.cols > capacity_w_ || mask.rows > capacity_h_ || mask.empty())
      return false;
    width_ = mask.cols + 2;
    height_ = mask.rows + 2;
    for (int s = 0; s < 16; ++s) delta_[s] = dx_[s & 7] + dy_[s & 7] * width_;
    load(mask);
    if (!scan()) {
      n_contours_ = 0;
      n_points_ = 0;
      first_root_ = -1;
      return false;
    }
    build_output_order();
    return true;
  }

  /// Contours in cv::findContours's order.
  [[nodiscard]] std::size_t size() const noexcept { return n_contours_; }
  [[nodiscard]] std::span<const cv::Point> contour(std::size_t i) const noexcept {
    const TracedContour& c = contours_[static_cast<std::size_t>(order_[i])];
    return {points_.data() + c.begin, c.count};
  }
  /// cv::findContours's hierarchy entry of contour i: next, previous, first child, parent (-1: none).
  [[nodiscard]] cv::Vec4i hierarchy(std::size_t i) const noexcept {
    const TracedContour& c = contours_[static_cast<std::size_t>(order_[i])];
    return {out(c.next_sibling), out(c.prev_sibling), out(c.first_child), out(c.parent)};
  }

 private:
  // Neighbour directions, counter-clockwise from +x (image y points down): E NE N NW W SW S SE.
  static constexpr int dx_[8] = {1, 1, 0, -1, -1, -1, 0, 1};
  static constexpr int dy_[8] = {0, -1, -1, -1, 0, 1, 1, 1};

  [[nodiscard]] int out(int discovery) const noexcept {
    return discovery < 0 ? -1 : output_index_[static_cast<std::size_t>(discovery)];
  }

  // The mask as 0 / 1 in a label image with a one-pixel zero border.
  void load(const cv::Mat& mask) noexcept {
    std::int32_t* img = labels_.data();
    std::fill(img, img + width_, 0);
    std::fill(img + static_cast<std::size_t>(height_ - 1) * width_,
              img + static_cast<std::size_t>(height_) * width_, 0);
    for (int y = 0; y < mask.rows; ++y) {
      const std::uint8_t* src = mask.ptr<std::uint8_t>(y);
      std::int32_t* dst = img + static_cast<std::size_t>(y + 1) * width_;
      dst[0] = 0;
      dst[width_ - 1] = 0;
      ++dst;
      int x = 0;
#if CV_SIMD128
      const cv::v_uint8x16 zero = cv::v_setzero_u8(), one = cv::v_setall_u8(1);
      for (; x + 16 <= mask.cols; x += 16) {
        const cv::v_uint8x16 bits = ~(cv::v_load(src + x) == zero) & one;  // 1 where non-zero
        cv::v_uint16x8 lo16, hi16;
        cv::v_expand(bits, lo16, hi16);
        cv::v_uint32x4 a, b, c, d;
        cv::v_expand(lo16, a, b);
        cv::v_expand(hi16, c, d);
        cv::v_store(dst + x, cv::v_reinterpret_as_s32(a));
        cv::v_store(dst + x + 4, cv::v_reinterpret_as_s32(b));
        cv::v_store(dst + x + 8, cv::v_reinterpret_as_s32(c));
        cv::v_store(dst + x + 12, cv::v_reinterpret_as_s32(d));
      }
#endif
      for (; x < mask.cols; ++x) dst[x] = src[x] != 0 ? 1 : 0;
    }
  }

  // The first x in [x, end) where row[x] != value (end when none): the scan skips runs.
  static int skip_run(const std::int32_t* row, int x, int end, std::int32_t value) noexcept {
#if CV_SIMD128
    const cv::v_int32x4 v = cv::v_setall_s32(value);
    for (; x + 4 <= end; x += 4) {
      if (!cv::v_check_all(cv::v_load(row + x) == v)) break;
    }
#endif
    while (x < end && row[x] == value) ++x;
    return x;
  }

  // The raster scan: starts a border at every outer-border pixel (0 then unlabelled 1) and every
  // hole-border pixel (a 1 or an outer label, then 0). Labels: 2 + discovery index; negative where
  // the border leaves the pixel on its right (Suzuki's "examined right neighbour" mark).
  bool scan() noexcept {
    std::int32_t* img = labels_.data();
    for (int y = 1; y < height_ - 1; ++y) {
      std::int32_t* row = img + static_cast<std::size_t>(y) * width_;
      std::int32_t prev = 0;
      int lnbd_x = 0;  // the last labelled pixel of this row the scan met (its border is the parent's key)
      for (int x = 1; x < width_ - 1; ++x) {
        x = skip_run(row, x, width_ - 1, prev);
        if (x >= width_ - 1) break;
        const std::int32_t p = row[x];
        bool start = false;
        bool is_hole = false;
        if (prev == 0 && p == 1) {
          start = true;
        } else if (p == 0 && prev >= 1) {
          if (prev >= 2) lnbd_x = x - 1;
          start = true;
          is_hole = true;
        }
        if (!start) {
          prev = p;
          if (p != 0 && p != 1) lnbd_x = x;
          continue;
        }
        if (n_contours_ >= contours_.size()) return false;
        const int parent = is_hole ? hole_parent(row[lnbd_x], lnbd_x) : -1;
        const int k = static_cast<int>(n_contours_++);
        TracedContour& c = contours_[static_cast<std::size_t>(k)];
        c = TracedContour{};
        c.is_hole = is_hole;
        c.parent = parent;
        if (!follow(row + x - (is_hole ? 1 : 0), cv::Point(x - (is_hole ? 1 : 0), y), is_hole, 2 + k, c))
          return false;
        // Prepended, as cvInsertNodeIntoTree does.
        int& first = parent >= 0 ? contours_[static_cast<std::size_t>(parent)].first_child : first_root_;
        c.next_sibling = first;
        if (first >= 0) contours_[static_cast<std::size_t>(first)].prev_sibling = k;
        first = k;
        lnbd_x = x - (is_hole ? 1 : 0);
        prev = row[x];  // the start pixel's new label (outer) or the zero right of it (hole)
      }
    }
    return true;
  }

  // The outer border a new hole belongs to: the border that labelled the last pixel met, or, when
  // that is itself a hole, its outer border (two-level hierarchy: holes never nest).
  [[nodiscard]] int hole_parent(std::int32_t lnbd_label, int lnbd_x) const noexcept {
    if (lnbd_x <= 0) return -1;
    const int k = std::abs(lnbd_label) - 2;
    if (k < 0 || static_cast<std::size_t>(k) >= n_contours_) return -1;
    const TracedContour& b = contours_[static_cast<std::size_t>(k)];
    return b.is_hole ? b.parent : k;
  }

  // Follows the border from start pixel i0 (at pt), labelling it, and stores its corner points
  // (a point is written where the direction changes) with the border's one-pixel offset removed.
  bool follow(std::int32_t* i0, cv::Point pt, bool is_hole, std::int32_t label, TracedContour& c) noexcept {
    const auto delta = [this](int s) { return delta_[s]; };
    c.begin = static_cast<std::uint32_t>(n_points_);
    const auto write = [&](cv::Point q) {
      if (n_points_ >= points_.size()) return false;
      points_[n_points_++] = cv::Point(q.x - 1, q.y - 1);
      return true;
    };
    // The first neighbour, clockwise from the side the scan came from (left of an outer border,
    // right of a hole's).
    const int s_end0 = is_hole ? 0 : 4;
    int s = s_end0;
    std::int32_t* i1 = nullptr;
    do {
      s = (s - 1) & 7;
      i1 = i0 + delta(s);
    } while (*i1 == 0 && s != s_end0);
    if (s == s_end0) {  // an isolated pixel
      *i0 = -label;
      if (!write(pt)) return false;
      c.count = 1;
      return true;
    }
    std::int32_t* i3 = i0;
    std::int32_t* i4 = nullptr;
    int prev_s = s ^ 4;
    for (;;) {
      // Counter-clockwise from the direction we came from to the next foreground neighbour.
      const int s_end = s;
      while (s < 15) {
        i4 = i3 + delta(++s);
        if (*i4 != 0) break;
      }
      s &= 7;
      if (static_cast<unsigned>(s - 1) < static_cast<unsigned>(s_end)) {
        *i3 = -label;  // the pixel to the right (direction 0) was background: right-bound
      } else if (*i3 == 1) {
        *i3 = label;
      }
      if (s != prev_s && !write(pt)) return false;
      prev_s = s;
      pt.x += dx_[s];
      pt.y += dy_[s];
      if (i4 == i0 && i3 == i1) break;
      i3 = i4;
      s = (s + 4) & 7;
    }
    c.count = static_cast<std::uint32_t>(n_points_ - c.begin);
    return true;
  }

  // Pre-order over the tree (each border, then its holes), as cvTreeToNodeSeq walks it.
  void build_output_order() noexcept {
    std::size_t n = 0;
    for (int r = first_root_; r >= 0; r = contours_[static_cast<std::size_t>(r)].next_sibling) {
      order_[n++] = r;
      for (int h = contours_[static_cast<std::size_t>(r)].first_child; h >= 0;
           h = contours_[static_cast<std::size_t>(h)].next_sibling)
        order_[n++] = h;
    }
    for (std::size_t i = 0; i < n; ++i)
      output_index_[static_cast<std::size_t>(order_[i])] = static_cast<int>(i);
  }

  std::vector<std::int32_t> labels_;
  std::vector<cv::Point> points_;
  std::vector<TracedContour> contours_;
  std::vector<int> order_;         // output position -> discovery index
  std::vector<int> output_index_;  // discovery index -> output position
  std::size_t n_contours_ = 0;
  std::size_t n_points_ = 0;
  int first_root_ = -1;
  int width_ = 0, height_ = 0;  // of the padded label image
  int delta_[16] = {};          // label offset of direction s & 7, for s in [0, 16)
  int capacity_w_ = 0, capacity_h_ = 0;
};

}  // namespace racetick::detail
