// Ground truth of a rendered frame from the same faces the painter drew: per gate the projected inner
// corners (sim::project_gate, the near plane as the depth limit), the box of the near-clipped opening,
// occlusion of each corner by a nearer painted face; per distractor the box of its painted faces.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <vector>

#include "racetick/core/camera.hpp"
#include "racetick/core/detection.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/sim/detail/polygon_clip.hpp"
#include "racetick/sim/detail/polygon_painter.hpp"
#include "racetick/sim/detail/scene_faces.hpp"
#include "racetick/sim/frame_truth.hpp"
#include "racetick/sim/gate_projection.hpp"

namespace racetick::sim::detail {

/// True when a painted face of another object lies between the camera and p_cam.
inline bool occluded(const FaceList& faces, const Eigen::Vector3d& p_cam, int owner) {
  const Eigen::Vector2d q(p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z());
  const Eigen::Vector3d ray(q.x(), q.y(), 1.0);
  for (std::size_t k = 0; k < faces.size(); ++k) {
    const Face& f = faces[k];
    if (!f.occludes || f.owner == owner || f.poly_norm.size() < 3) continue;
    const double den = f.normal_cam.dot(ray);
    if (std::abs(den) < 1e-12) continue;
    const double z_hit = f.normal_cam.dot(f.v[0]) / den;  // depth of the face plane along the ray
    if (z_hit <= 0.0 || z_hit >= p_cam.z() - 1e-6) continue;
    if (inside_convex(f.poly_norm, q)) return true;
  }
  return false;
}

/// Clamps a pixel box to a width x height image.
inline void clamp_to_image(PixelBox& b, int width, int height) {
  b.x0 = std::clamp(b.x0, 0.0, static_cast<double>(width));
  b.x1 = std::clamp(b.x1, 0.0, static_cast<double>(width));
  b.y0 = std::clamp(b.y0, 0.0, static_cast<double>(height));
  b.y1 = std::clamp(b.y1, 0.0, static_cast<double>(height));
}

/// A pixel box as a normalised YOLO box (centre, size) of a width x height image.
inline BBoxNorm to_bbox_norm(const PixelBox& b, int width, int height) {
  return BBoxNorm{0.5 * (b.x0 + b.x1) / width, 0.5 * (b.y0 + b.y1) / height, (b.x1 - b.x0) / width,
                  (b.y1 - b.y0) / height};
}

/// Truth of gate i seen from T_cam_world; false when no part of its frame is in the image.
inline bool gate_truth(const Track& track, std::size_t i, const Eigen::Isometry3d& T_cam_world,
                       const Camera& camera, const GateModel& gate, double near_plane_m,
                       const FaceList& faces, PolygonPainter& painter, GateTruth& g) {
  const int width = camera.intrinsics.width_px, height = camera.intrinsics.height_px;
  const Eigen::Isometry3d T_cam_gate = T_cam_world * track.T_world_gate(i);
  g.gate_id = track.gates[i].id;
  g.p_cam_gate_m = T_cam_gate.translation();
  g.R_cam_gate = T_cam_gate.linear();
  // The renderer's visibility rule: a corner is in front when not clipped by the near plane.
  const GateProjection p = project_gate(camera, gate, T_cam_gate, near_plane_m);
  const std::array<Eigen::Vector3d, corner_count>& c_cam = p.corners_cam_m;
  g.inner_corners_px = p.corners_px;
  g.corner_in_image = p.in_image;
  g.in_front = p.all_in_front;
  // Is any of the frame in the image? Clip the outer square at the near plane and test its box.
  const auto outer = gate.outer_corners_gate();
  std::array<Eigen::Vector3d, corner_count> o_cam;
  for (std::size_t k = 0; k < outer.size(); ++k) o_cam[k] = T_cam_gate * outer[k];
  PixelBox ob;
  if (!painter.projected_box(o_cam.data(), ob)) return false;
  if (ob.x1 < 0.0 || ob.y1 < 0.0 || ob.x0 > width || ob.y0 > height) return false;

  PixelBox ib;
  if (painter.projected_box(c_cam.data(), ib)) {
    clamp_to_image(ib, width, height);
    g.bbox = to_bbox_norm(ib, width, height);
  }
  if (g.in_front) {
    g.inner_width_px = 0.5 * ((g.inner_corners_px[1] - g.inner_corners_px[0]).norm() +
                              (g.inner_corners_px[2] - g.inner_corners_px[3]).norm());
  }
  bool all_in = g.in_front;
  for (bool b : g.corner_in_image) all_in = all_in && b;
  bool all_visible = true;
  for (std::size_t k = 0; k < c_cam.size(); ++k) {
    g.corner_visible[k] = g.corner_in_image[k] && !occluded(faces, c_cam[k], static_cast<int>(i));
    all_visible = all_visible && g.corner_visible[k];
  }
  g.fully_visible = all_in && all_visible;
  return true;
}

/// Boxes of the distractors: the union of each one's painted faces, clipped to the image (boxes
/// under a pixel wide or high are left out).
inline void distractor_truth(const FaceList& faces, std::size_t distractor_count,
                             const PolygonPainter& painter, int width, int height,
                             std::vector<BBoxNorm>& out) {
  for (std::size_t d = 0; d < distractor_count; ++d) {
    PixelBox b{1e18, 1e18, -1e18, -1e18};
    bool any = false;
    const int owner = distractor_owner(d);
    for (std::size_t k = 0; k < faces.size(); ++k) {
      const Face& f = faces[k];
      if (f.owner != owner || f.poly_norm.size() < 3) continue;
      for (const auto& q : f.poly_norm) {
        const Eigen::Vector2d px = painter.normalised_to_px(q);
        b.x0 = std::min(b.x0, px.x());
        b.y0 = std::min(b.y0, px.y());
        b.x1 = std::max(b.x1, px.x());
        b.y1 = std::max(b.y1, px.y());
        any = true;
      }
    }
    if (!any) continue;
    clamp_to_image(b, width, height);
    if (b.x1 - b.x0 < 1.0 || b.y1 - b.y0 < 1.0) continue;
    out.push_back(to_bbox_norm(b, width, height));
  }
}

}  // namespace racetick::sim::detail
