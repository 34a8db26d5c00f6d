// The labels of a quadrilateral's corners as the image shows them: TL TR BR BL, clockwise on screen
// from the corner nearest the image's top-left diagonal (a gate seen from its back gets the mirror
// of its frame's labels), and which of the quadrilateral's sides each labelled side is.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <optional>

#include <Eigen/Core>

#include "racetick/core/gate.hpp"

namespace racetick::detail {

/// TL TR BR BL: clockwise on screen (increasing atan2 with y down, about the corners' mean) starting
/// from the corner whose direction from the centre is closest to the image's top-left diagonal. For
/// an upright gate this is the gate frame's (-0.75, -0.75) corner of GATE_3D; a rolled view keeps
/// the same rule. `src[j]` = the index in `px` of label j.
inline GateCorners order_corners(const std::array<Eigen::Vector2d, corner_count>& px,
                                 const std::array<bool, corner_count>& vis,
                                 std::array<std::size_t, corner_count>& src) noexcept {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const auto& p : px) c += p;
  c /= 4.0;
  std::array<double, corner_count> ang{};
  std::array<std::size_t, corner_count> idx{0, 1, 2, 3};
  for (std::size_t k = 0; k < 4; ++k) ang[k] = std::atan2(px[k].y() - c.y(), px[k].x() - c.x());
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return ang[a] < ang[b]; });
  constexpr double tl = -0.75 * std::numbers::pi;
  std::size_t start = 0;
  double best = 1e9;
  for (std::size_t k = 0; k < 4; ++k) {
    const double d = std::abs(std::remainder(ang[idx[k]] - tl, 2.0 * std::numbers::pi));
    if (d < best) {
      best = d;
      start = k;
    }
  }
  GateCorners out;
  for (std::size_t k = 0; k < 4; ++k) {
    src[k] = idx[(start + k) % 4];
    out.px[k] = px[src[k]];
    out.visible[k] = vis[src[k]];
  }
  return out;
}

/// Corner k of the quadrilateral joins its sides k - 1 and k; labelled side j joins labelled corners
/// j and j + 1. For each labelled side, the quadrilateral's side it is (from order_corners' src);
/// nullopt when two neighbouring labels are not neighbouring corners.
inline std::optional<std::array<std::size_t, corner_count>> labelled_sides(
    const std::array<std::size_t, corner_count>& src) noexcept {
  std::array<std::size_t, corner_count> side{};
  for (std::size_t j = 0; j < 4; ++j) {
    const std::size_t a = src[j], b = src[(j + 1) % 4];
    if (b == (a + 1) % 4) {
      side[j] = a;
    } else if (a == (b + 1) % 4) {
      side[j] = b;
    } else {
      return std::nullopt;
    }
  }
  return side;
}

}  // namespace racetick::detail
