// Where a gate's inner opening lands in the image: its four inner corners (TL TR BR BL) in the camera
// frame and in distorted pixels, which of them are in front of a depth limit and inside the image,
// and whether the gate faces the camera. The one projection behind the renderer's ground truth and
// the harness's truth-fed stages; each caller passes its own depth limit (its visibility rule).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstddef>

#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"

namespace racetick::sim {

struct GateProjection {
  /// Inner corners in the camera (optical) frame, metres.
  std::array<Eigen::Vector3d, corner_count> corners_cam_m{};
  /// The same corners in distorted pixels, also when outside the image (meaningless for a corner
  /// behind the camera: see in_front).
  std::array<Eigen::Vector2d, corner_count> corners_px{};
  std::array<bool, corner_count> in_front{};  ///< camera-frame z >= the caller's min_depth_m
  std::array<bool, corner_count> in_image{};  ///< in front and inside [0, width) x [0, height)
  bool all_in_front = false;
  bool facing = false;  ///< seen from the front: the gate's +z axis points away from the camera

  [[nodiscard]] int corners_in_image() const noexcept {
    int n = 0;
    for (bool b : in_image) n += b ? 1 : 0;
    return n;
  }
};

/// Projects the inner corners of `gate` at pose T_cam_gate through `camera`. A corner counts as in
/// front when its depth is at least `min_depth_m` (the caller's visibility rule: the renderer's near
/// plane, or the truth stages' minimum corner depth).
inline GateProjection project_gate(const Camera& camera, const GateModel& gate,
                                   const Eigen::Isometry3d& T_cam_gate, double min_depth_m) {
  GateProjection g;
  const auto inner = gate.inner_corners_gate();
  const double w = camera.intrinsics.width_px, h = camera.intrinsics.height_px;
  g.all_in_front = true;
  for (std::size_t k = 0; k < inner.size(); ++k) {
    const Eigen::Vector3d p = T_cam_gate * inner[k];
    const Eigen::Vector2d px = camera.project(p);
    g.corners_cam_m[k] = p;
    g.corners_px[k] = px;
    g.in_front[k] = p.z() >= min_depth_m;
    g.all_in_front = g.all_in_front && g.in_front[k];
    g.in_image[k] = g.in_front[k] && px.x() >= 0.0 && px.y() >= 0.0 && px.x() < w && px.y() < h;
  }
  g.facing = T_cam_gate.linear().col(2).dot(T_cam_gate.translation()) > 0.0;
  return g;
}

}  // namespace racetick::sim
