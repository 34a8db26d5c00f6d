// Exact ground truth of one rendered frame: per gate its id, inner corners in pixels, per-corner and
// whole visibility (in front, in the image, not occluded), the box of its opening and its pose in the
// camera frame; the boxes of the visible distractors.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "racetick/core/detection.hpp"
#include "racetick/core/gate.hpp"

namespace racetick::sim {

/// Ground truth of one gate in one frame.
struct GateTruth {
  int gate_id = -1;
  /// Inner opening corners, TL TR BR BL, distorted pixels, also when outside the image
  /// (meaningless for corners behind the camera: see in_front).
  std::array<Eigen::Vector2d, corner_count> inner_corners_px{
      Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  std::array<bool, corner_count> corner_in_image{false, false, false,
                                                 false};  ///< in front and inside the image
  /// In front, inside the image and not occluded by a nearer object (the keypoint visibility).
  std::array<bool, corner_count> corner_visible{false, false, false, false};
  bool in_front = false;        ///< all four inner corners in front of the near plane
  bool fully_visible = false;   ///< all 4 inner corners in image, in front, not occluded by a nearer object
  BBoxNorm bbox;                ///< YOLO box of the (near-clipped) inner opening, clipped to the image
  double inner_width_px = 0.0;  ///< mean length of the top and bottom inner edges
  Eigen::Vector3d p_cam_gate_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_cam_gate = Eigen::Matrix3d::Identity();
};

struct FrameTruth {
  std::vector<GateTruth> gates;       ///< gates whose frame overlaps the image, in track order
  std::vector<BBoxNorm> distractors;  ///< boxes of visible distractors (never a gate id)
};

}  // namespace racetick::sim
