// Holes of a binary mask by run-length labelling: per row the runs of non-gate pixels, joined to the
// overlapping runs of the row above with union-find, in one pass. The mask's outermost rows and
// columns count as gate (a hole cut by the mask's border stays a hole). Allocation-free after reserve.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace racetick::detail {

/// Non-gate pixels x0..x1 of mask row y. At a hole's root (its first run) bx0..by1 is the hole's
/// bounding box, inclusive, once HoleLabelling::finish() has run.
struct HoleRun {
  int y, x0, x1;
  std::int32_t parent;
  int bx0, by0, bx1, by1;
};

class HoleLabelling {
 public:
  /// Capacity for masks up to w x h: the calls below then do not allocate.
  void reserve(int w, int h) {
    runs_.reserve(static_cast<std::size_t>(w / 2 + 1) * static_cast<std::size_t>(h));
    row_lo_.resize(static_cast<std::size_t>(h) + 2);
    row_hi_.resize(static_cast<std::size_t>(h) + 2);
  }

  void clear() noexcept {
    runs_.clear();
    prev_begin_ = prev_end_ = 0;
  }

  /// Adds mask row y of a mask mw wide; rows come in order, 1 .. mh - 2. is_gate(x) tells whether
  /// pixel x of this row is gate colour (asked for x in 1 .. mw - 2, in increasing order).
  template <class IsGate>
  void add_row(int y, int mw, IsGate&& is_gate) {
    const std::size_t begin = runs_.size();
    int x = 1;
    while (x < mw - 1) {
      while (x < mw - 1 && is_gate(x)) ++x;
      if (x >= mw - 1) break;
      const int x0 = x;
      while (x < mw - 1 && !is_gate(x)) ++x;
      const auto id = static_cast<std::int32_t>(runs_.size());
      runs_.push_back(HoleRun{y, x0, x - 1, id, x0, y, x - 1, y});  // within the reserved capacity
    }
    const std::size_t end = runs_.size();
    for (std::size_t i = prev_begin_, j = begin; i < prev_end_ && j < end;) {
      if (runs_[i].x1 < runs_[j].x0) {
        ++i;
      } else if (runs_[j].x1 < runs_[i].x0) {
        ++j;
      } else {
        unite(i, j);
        if (runs_[i].x1 < runs_[j].x1) {
          ++i;
        } else {
          ++j;
        }
      }
    }
    prev_begin_ = begin;
    prev_end_ = end;
  }

  /// After the last row: each hole's box, kept at its root.
  void finish() noexcept {
    for (std::size_t i = 0; i < runs_.size(); ++i) {
      const std::size_t r = find(i);
      if (r == i) continue;
      HoleRun& root = runs_[r];
      root.bx0 = std::min(root.bx0, runs_[i].x0);
      root.bx1 = std::max(root.bx1, runs_[i].x1);
      root.by1 = std::max(root.by1, runs_[i].y);
    }
  }

  [[nodiscard]] const std::vector<HoleRun>& runs() const noexcept { return runs_; }
  [[nodiscard]] bool is_root(std::size_t i) const noexcept {
    return runs_[i].parent == static_cast<std::int32_t>(i);
  }

  /// The root of run i's hole (union-find, path halving).
  std::size_t find(std::size_t i) noexcept {
    while (static_cast<std::size_t>(runs_[i].parent) != i) {
      const auto gp = runs_[static_cast<std::size_t>(runs_[i].parent)].parent;
      runs_[i].parent = gp;
      i = static_cast<std::size_t>(gp);
    }
    return i;
  }

  /// The outline of hole `root` grown by one pixel (its 4-neighbours, the gate pixels bordering
  /// it): per row from by0 - 1 to by1 + 1 its leftmost and rightmost pixel (one when they are the
  /// same), sorted by row then column, into pts_yx (cleared first; reserve 2 x h + 8 once).
  void grown_outline(std::size_t root, int mw, std::vector<cv::Point>& pts_yx) {
    const int ylo = runs_[root].by0 - 1, yhi = runs_[root].by1 + 1;
    for (int y = ylo; y <= yhi; ++y) {
      row_lo_[static_cast<std::size_t>(y)] = mw;
      row_hi_[static_cast<std::size_t>(y)] = -1;
    }
    const auto widen = [&](int y, int lo, int hi) {
      int& l = row_lo_[static_cast<std::size_t>(y)];
      int& h = row_hi_[static_cast<std::size_t>(y)];
      l = std::min(l, lo);
      h = std::max(h, hi);
    };
    for (std::size_t i = root; i < runs_.size() && runs_[i].y <= runs_[root].by1; ++i) {
      if (find(i) != root) continue;
      const HoleRun& r = runs_[i];
      widen(r.y, r.x0 - 1, r.x1 + 1);
      widen(r.y - 1, r.x0, r.x1);
      widen(r.y + 1, r.x0, r.x1);
    }
    pts_yx.clear();
    for (int y = ylo; y <= yhi; ++y) {
      const int l = row_lo_[static_cast<std::size_t>(y)], h = row_hi_[static_cast<std::size_t>(y)];
      if (h < l) continue;
      pts_yx.emplace_back(l, y);
      if (h > l) pts_yx.emplace_back(h, y);
    }
  }

 private:
  void unite(std::size_t a, std::size_t b) noexcept {  // the root is the set's first run
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) {
      runs_[b].parent = static_cast<std::int32_t>(a);
    } else {
      runs_[a].parent = static_cast<std::int32_t>(b);
    }
  }

  std::vector<HoleRun> runs_;
  std::vector<int> row_lo_, row_hi_;  // grown_outline's row extents
  std::size_t prev_begin_ = 0, prev_end_ = 0;
};

}  // namespace racetick::detail
