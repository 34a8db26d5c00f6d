// Depth parallax: the gate's frame is depth_m deep and GATE_3D lies on its mid-plane. Moves each
// side's measured edge line onto the mid-plane with the gate's 3D model at the pose the corners give.
#pragma once

#include <array>
#include <cstddef>
#include <optional>

#include <Eigen/Core>

#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/perception/detail/line_fit.hpp"

namespace racetick::detail {

/// What the correction needs to know of the view and the frame.
struct ParallaxModel {
  const Camera& camera;
  const GateModel& gate;
  /// Shaded inner side face's score relative to the front face: the measured edge lands this far
  /// from the face's far edge towards its near edge.
  double side_face_score;
};

/// `measured[j]`: the edge line measured along labelled side j (joining corners j and j + 1 of out).
/// Per side, the measured edge is the near (camera-side) face's inner edge when the frame's inner side
/// face is hidden, and part-way across that face (side_face_score) between its far and near edges
/// when it is seen. At the pose the corners give, project the near, far and mid-plane edges at two
/// points of each side, predict what was measured, and move the measured line by the difference to
/// the mid-plane. Twice (the pose from the corrected corners is better); always from the measured
/// lines, so nothing accumulates. A side-view error in the pose (IPPE's other branch) only changes
/// this second-order term. out.px is left as it is when a pose or an intersection fails.
inline void correct_depth_parallax(GateCorners& out, const std::array<Line2, corner_count>& measured,
                                   const ParallaxModel& model3d, SquarePnpSolver& pnp) noexcept {
  const std::array<Eigen::Vector3d, corner_count> model = model3d.gate.inner_corners_gate();
  const double half_depth = 0.5 * model3d.gate.depth_m;
  const std::optional<GatePose> no_previous;
  GateCorners cur = out;
  for (bool& v : cur.visible) v = true;  // extrapolated corners are as good for the pose
  for (int iteration = 0; iteration < 2; ++iteration) {
    const PoseQuery query{cur, model3d.camera, model3d.gate, no_previous, 0.0};
    const std::optional<GatePose> pose = pnp.solve(query);
    if (!pose) return;
    const Eigen::Matrix3d& R = pose->R_cam_gate;
    const Eigen::Vector3d& p = pose->p_cam_gate_m;
    const Eigen::Vector3d cam_gate = -R.transpose() * p;  // camera centre, gate frame
    const Eigen::Vector3d near_offset(0.0, 0.0, cam_gate.z() >= 0.0 ? half_depth : -half_depth);
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (const auto& c : cur.px) centre += 0.25 * c;
    std::array<Line2, corner_count> corrected;
    for (std::size_t j = 0; j < 4; ++j) {
      const Eigen::Vector3d& A = model[j];
      const Eigen::Vector3d& B = model[(j + 1) % 4];
      const Eigen::Vector3d inward = -(A + B).normalized();  // the inner face's normal
      const bool face_seen = inward.dot(cam_gate - A) > 0.0;
      const Line2& l = measured[j];
      constexpr std::array<double, 2> along{0.25, 0.75};  // the side's points moved, as fractions of it
      std::array<Eigen::Vector2d, along.size()> q;
      for (std::size_t k = 0; k < along.size(); ++k) {
        const double s = along[k];
        const Eigen::Vector3d mid = (1.0 - s) * A + s * B;
        const Eigen::Vector3d m_cam = R * mid + p;
        const Eigen::Vector3d n_cam = R * (mid + near_offset) + p;
        const Eigen::Vector3d f_cam = R * (mid - near_offset) + p;
        if (m_cam.z() < 0.05 || n_cam.z() < 0.05 || f_cam.z() < 0.05) return;
        const Eigen::Vector2d um = model3d.camera.project(m_cam);
        const Eigen::Vector2d un = model3d.camera.project(n_cam);
        const Eigen::Vector2d uf = model3d.camera.project(f_cam);
        const Eigen::Vector2d foot = foot_on(l, um);  // on the measured line
        const Eigen::Vector2d out_n = l.n.dot(foot - centre) >= 0.0 ? l.n : Eigen::Vector2d(-l.n);
        const double pos_near = out_n.dot(un), pos_far = out_n.dot(uf);
        const double predicted =
            face_seen ? pos_far + (1.0 - model3d.side_face_score) * (pos_near - pos_far) : pos_near;
        q[k] = foot + out_n * (out_n.dot(um) - predicted);
      }
      corrected[j] = line_through(q[0], q[1]);
    }
    for (std::size_t j = 0; j < 4; ++j) {
      Eigen::Vector2d c;
      if (!intersect(corrected[(j + 3) % 4], corrected[j], c)) return;
      cur.px[j] = c;
    }
  }
  out.px = cur.px;
}

}  // namespace racetick::detail
