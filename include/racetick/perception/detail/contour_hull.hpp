// The convex hull of a contour's points, allocation-free: the same vertices in the same order as
// cv::convexHull(points, hull) (counter-clockwise in image coordinates as OpenCV names it, points
// returned). Same order matters: the detector fits its polygon to the hull with approxPolyDP, whose
// result depends on the starting vertex. cv::convexHull allocates its index buffers for more than
// ~130 points, and a near gate's hole has thousands.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core.hpp>

namespace racetick::detail {

class ContourHull {
 public:
  /// Room for contours of up to max_points points (the only allocating call).
  void reserve(std::size_t max_points) {
    sorted_.resize(max_points);
    stack_.resize(max_points + 2);
    hull_idx_.resize(max_points);
    hull_.resize(max_points);
  }

  /// The hull of pts; empty when pts is empty or larger than reserved.
  std::span<const cv::Point> compute(std::span<const cv::Point> pts) noexcept {
    const std::size_t total = pts.size();
    if (total == 0 || total > sorted_.size()) return {};
    pts_ = pts.data();
    for (std::size_t i = 0; i < total; ++i) sorted_[i] = static_cast<int>(i);
    // By x, then y, then position in the contour (OpenCV compares the points' addresses last).
    std::sort(sorted_.begin(), sorted_.begin() + static_cast<std::ptrdiff_t>(total), [this](int a, int b) {
      const cv::Point& p = pts_[a];
      const cv::Point& q = pts_[b];
      if (p.x != q.x) return p.x < q.x;
      if (p.y != q.y) return p.y < q.y;
      return a < b;
    });
    const int n = static_cast<int>(total);
    int miny = 0, maxy = 0;
    for (int i = 1; i < n; ++i) {
      const int y = at(i).y;
      if (at(miny).y > y) miny = i;
      if (at(maxy).y < y) maxy = i;
    }
    int nout = 0;
    int* stack = stack_.data();
    int* out = hull_idx_.data();
    if (at(0) == at(n - 1)) {
      out[nout++] = 0;
    } else {
      // Upper half: from the leftmost and the rightmost point to the lowest-y one.
      int* tl = stack;
      int tl_n = sklansky(0, maxy, tl, -1, 1);
      int* tr = stack + tl_n;
      int tr_n = sklansky(n - 1, maxy, tr, -1, -1);
      std::swap(tl, tr);  // counter-clockwise output
      std::swap(tl_n, tr_n);
      for (int i = 0; i < tl_n - 1; ++i) out[nout++] = sorted_[static_cast<std::size_t>(tl[i])];
      for (int i = tr_n - 1; i > 0; --i) out[nout++] = sorted_[static_cast<std::size_t>(tr[i])];
      const int stop = tr_n > 2 ? tr[1] : tl_n > 2 ? tl[tl_n - 2] : -1;
      // Lower half.
      int* bl = stack;
      int bl_n = sklansky(0, miny, bl, 1, -1);
      int* br = stack + bl_n;
      int br_n = sklansky(n - 1, miny, br, 1, 1);
      if (stop >= 0) {
        const int check = bl_n > 2 ? bl[1] : bl_n + br_n > 2 ? br[2 - bl_n] : -1;
        if (check == stop || (check >= 0 && at(check) == at(stop))) {
          // Collinear points: the lower half mirrors the upper one but for the end points.
          bl_n = std::min(bl_n, 2);
          br_n = std::min(br_n, 2);
        }
      }
      for (int i = 0; i < bl_n - 1; ++i) out[nout++] = sorted_[static_cast<std::size_t>(bl[i])];
      for (int i = br_n - 1; i > 0; --i) out[nout++] = sorted_[static_cast<std::size_t>(br[i])];
      rotate_to_monotone(out, nout);
    }
    for (int i = 0; i < nout; ++i) hull_[static_cast<std::size_t>(i)] = pts_[out[i]];
    return {hull_.data(), static_cast<std::size_t>(nout)};
  }

 private:
  [[nodiscard]] const cv::Point& at(int sorted_pos) const noexcept {
    return pts_[sorted_[static_cast<std::size_t>(sorted_pos)]];
  }

  static int sign(std::int64_t v) noexcept { return (v > 0) - (v < 0); }

  // Sklansky's scan over sorted positions start..end (either direction): the chain's positions go
  // to stack, their count is returned. nsign: the sign of dy that ends a chain; sign2: the turn
  // direction that keeps a vertex.
  int sklansky(int start, int end, int* stack, int nsign, int sign2) const noexcept {
    const int incr = end > start ? 1 : -1;
    int pprev = start, pcur = pprev + incr, pnext = pcur + incr;
    int size = 3;
    if (start == end || at(start) == at(end)) {
      stack[0] = start;
      return 1;
    }
    stack[0] = pprev;
    stack[1] = pcur;
    stack[2] = pnext;
    end += incr;  // one past the end
    while (pnext != end) {
      const int cury = at(pcur).y;
      const int by = at(pnext).y - cury;
      if (sign(by) != nsign) {
        const std::int64_t ax = at(pcur).x - at(pprev).x, ay = cury - at(pprev).y;
        const std::int64_t bx = at(pnext).x - at(pcur).x;
        const std::int64_t convexity = ay * bx - ax * by;
        if (sign(convexity) == sign2 && (ax != 0 || ay != 0)) {
          pprev = pcur;
          pcur = pnext;
          pnext += incr;
          stack[size++] = pnext;
        } else if (pprev == start) {
          pcur = pnext;
          stack[1] = pcur;
          pnext += incr;
          stack[2] = pnext;
        } else {
          stack[size - 2] = pnext;
          pcur = pprev;
          pprev = stack[size - 4];
          --size;
        }
      } else {
        pnext += incr;
        stack[size - 1] = pnext;
      }
    }
    return size - 1;
  }

  // Cyclic shift that makes the hull's contour indices ascending or descending where they can be,
  // as cv::convexHull does (the hull then starts at the contour's earliest or latest vertex).
  void rotate_to_monotone(int* out, int nout) noexcept {
    if (nout < 3) return;
    int min_i = 0, max_i = 0, lt = 0;
    for (int i = 1; i < nout; ++i) {
      const int idx = out[i];
      lt += out[i - 1] < idx;
      if (lt > 1 && lt <= i - 2) break;
      if (idx < out[min_i]) min_i = i;
      if (idx > out[max_i]) max_i = i;
    }
    const int mmdist = std::abs(max_i - min_i);
    if (!((mmdist == 1 || mmdist == nout - 1) && (lt <= 1 || lt >= nout - 2))) return;
    const bool ascending = (max_i + 1) % nout == min_i;
    const int i0 = ascending ? min_i : max_i;
    if (i0 <= 0) return;
    int* tmp = stack_.data();
    int j = i0, i = 0;
    for (; i < nout; ++i) {
      const int cur = tmp[i] = out[j];
      const int next_j = j + 1 < nout ? j + 1 : 0;
      if (i < nout - 1 && (ascending != (cur < out[next_j]))) break;
      j = next_j;
    }
    if (i == nout) std::copy(tmp, tmp + nout, out);
  }

  const cv::Point* pts_ = nullptr;
  std::vector<int> sorted_;    // sorted position -> contour index
  std::vector<int> stack_;     // Sklansky's chains, then the rotation's scratch
  std::vector<int> hull_idx_;  // hull vertices as contour indices
  std::vector<cv::Point> hull_;
};

}  // namespace racetick::detail
