// The detector's gate candidates of one frame (an opening's box, confidence, the holes it stands for,
// the ring sides of a cut opening) in fixed-capacity storage that keeps the best.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>

#include <opencv2/core.hpp>

#include "racetick/core/detection.hpp"

namespace racetick::detail {

/// Candidates kept per frame (the most confident).
inline constexpr std::size_t max_candidates = 32;
/// Holes per frame remembered for merging split openings.
inline constexpr std::size_t max_tracked_holes = 64;
/// Vertices of a polygon fitted to an opening cut by the image border, at most.
inline constexpr std::size_t max_cut_polygon_vertices = 8;

struct GateCandidate {
  BBoxNorm bbox;
  double confidence = 0.0;
  int hole = -1;               // index of the hole's contour
  int hole2 = -1;              // the second hole of a merged (split) opening, else -1
  double solidity = 0.0;       // hole area / its hull's area
  double narrow_growth = 1.0;  // extra growth of the box's narrow side (oblique views)
  bool narrow_x = true;        // the narrow side is the box's width
  int hole_extent = 0;         // larger side of the hole's bounding box (detection px)
  // Polygon sides that are not the image border; > 0 only for an opening cut by the border.
  std::uint8_t ring_sides = 0;
  std::array<cv::Point, max_cut_polygon_vertices> side_a{}, side_b{};  // ... their end points
  cv::Point2d centroid;                                                // of the fitted polygon
};

/// A hole of the frame's mask that passed the size filter.
struct HoleRef {
  int contour = -1;
  int parent = -1;
  cv::Rect rect;
  bool merged = false;
};

using GateCandidates = std::array<GateCandidate, max_candidates>;

/// Adds c to candidates[0, n); when they are full, c replaces the weakest if it is better.
inline void keep_best(GateCandidates& candidates, std::size_t& n, const GateCandidate& c) noexcept {
  if (n < candidates.size()) {
    candidates[n++] = c;
    return;
  }
  auto weakest = std::min_element(
      candidates.begin(), candidates.end(),
      [](const GateCandidate& a, const GateCandidate& b) { return a.confidence < b.confidence; });
  if (c.confidence > weakest->confidence) *weakest = c;
}

}  // namespace racetick::detail
