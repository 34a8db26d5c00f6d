// The four gate edges of the opening's polygon: its sides that are not the search region's border,
// with the corners between them seen or cut, and their end points moved onto refined lines.
#pragma once

#include <array>
#include <cstddef>

#include <Eigen/Core>

#include "racetick/core/gate.hpp"
#include "racetick/perception/detail/douglas_peucker.hpp"
#include "racetick/perception/detail/line_fit.hpp"
#include "racetick/perception/detail/polygon_border.hpp"

namespace racetick::detail {

struct OpeningSide {
  Eigen::Vector2d a, b;  // end points, full-resolution px
  Line2 line;
};

struct OpeningSides {
  std::array<OpeningSide, corner_count> side{};  // in the polygon's order
  /// A border side precedes side k: corner k (joining sides k - 1 and k) is cut off.
  std::array<bool, corner_count> gap_before{};
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();  // of the polygon's vertices, full px
};

/// From the opening's polygon (mask px of an mw x mh mask; full px = origin + stride x mask px):
/// its four real sides, each on the line through its end points. False unless the polygon has 4 to
/// max_polygon_vertices vertices and exactly 4 sides off the border (a whole side out of view, or
/// more than four gate edges: no square opening). One pixel of tolerance at the border: the trace
/// cuts the region's corners diagonally.
inline bool opening_sides(const SmallPolygon& poly, int mw, int mh, int origin_x, int origin_y, double stride,
                          OpeningSides& out) noexcept {
  const auto full = [&](const cv::Point& p) {
    return Eigen::Vector2d(origin_x + stride * p.x, origin_y + stride * p.y);
  };
  const std::size_t m = poly.n;
  if (m < 4 || m > max_polygon_vertices) return false;
  const auto border = [&](std::size_t k) { return side_on_border(poly[k], poly[(k + 1) % m], mw, mh, 1); };
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (std::size_t k = 0; k < m; ++k) centroid += full(poly[k]);
  centroid /= static_cast<double>(m);
  out.centroid = centroid;
  std::size_t first_real = m;
  for (std::size_t k = 0; k < m; ++k) {
    if (border(k)) continue;
    first_real = k;
    break;
  }
  if (first_real == m) return false;
  std::size_t real = 0;
  bool pending_gap = false;
  out.gap_before = {};
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t k = (first_real + j) % m;
    if (border(k)) {
      pending_gap = true;
      continue;
    }
    if (real == out.side.size()) return false;  // more than four gate edges: not a square opening
    out.side[real].a = full(poly[k]);
    out.side[real].b = full(poly[(k + 1) % m]);
    out.gap_before[real] = pending_gap;
    pending_gap = false;
    ++real;
  }
  out.gap_before[0] = out.gap_before[0] || pending_gap;  // wrap-around gap before the first real side
  if (real != out.side.size()) return false;             // a whole side out of view: < 3 corners
  for (OpeningSide& s : out.side) s.line = line_through(s.a, s.b);
  return true;
}

/// Moves each side's end points onto its (refined) line: to the intersection with the neighbouring
/// side where the corner is seen, else the foot of the old end point (a border cut).
inline void resegment(OpeningSides& o) noexcept {
  std::array<Eigen::Vector2d, corner_count> a, b;
  for (std::size_t k = 0; k < 4; ++k) {
    const OpeningSide& s = o.side[k];
    a[k] = foot_on(s.line, s.a);
    b[k] = foot_on(s.line, s.b);
  }
  for (std::size_t k = 0; k < 4; ++k) {
    Eigen::Vector2d p;
    const std::size_t prev = (k + 3) % 4;
    if (!o.gap_before[k] && intersect(o.side[prev].line, o.side[k].line, p)) {
      a[k] = p;
      b[prev] = p;
    }
  }
  for (std::size_t k = 0; k < 4; ++k) {
    o.side[k].a = a[k];
    o.side[k].b = b[k];
  }
}

}  // namespace racetick::detail
