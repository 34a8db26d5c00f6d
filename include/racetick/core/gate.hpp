// Gate model and per-frame gate observations.
// Gate frame: x right, y down, z through the gate (the direction of flight), origin at the centre
// of the opening. GATE_3D are the inner opening's corners, order TL, TR, BR, BL; keypoints always
// use this order.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>

namespace racetick {

enum class Corner : std::uint8_t { top_left = 0, top_right = 1, bottom_right = 2, bottom_left = 3 };
inline constexpr int corner_count = 4;

struct GateModel {
  double inner_size_m = 1.5;  ///< side of the square opening
  double outer_size_m = 2.7;  ///< side of the frame's outer edge
  double depth_m = 0.26;      ///< thickness of the frame along the gate's z axis

  /// Inner opening corners in the gate frame, TL TR BR BL (z = 0).
  [[nodiscard]] std::array<Eigen::Vector3d, corner_count> inner_corners_gate() const {
    const double h = 0.5 * inner_size_m;
    return {Eigen::Vector3d(-h, -h, 0.0), Eigen::Vector3d(h, -h, 0.0), Eigen::Vector3d(h, h, 0.0),
            Eigen::Vector3d(-h, h, 0.0)};
  }
  /// Outer edge corners in the gate frame, TL TR BR BL (z = 0).
  [[nodiscard]] std::array<Eigen::Vector3d, corner_count> outer_corners_gate() const {
    const double h = 0.5 * outer_size_m;
    return {Eigen::Vector3d(-h, -h, 0.0), Eigen::Vector3d(h, -h, 0.0), Eigen::Vector3d(h, h, 0.0),
            Eigen::Vector3d(-h, h, 0.0)};
  }
};

/// The field table (io/config_json.hpp): one line per member, its JSON key as in meta.json.
template <class V>
void fields(V& v, GateModel& g) {
  v.field("inner_size_m", g.inner_size_m);
  v.field("outer_size_m", g.outer_size_m);
  v.field("depth_m", g.depth_m);
}

/// GATE_3D of the design: the default gate's inner corners, TL TR BR BL, metres.
inline const std::array<Eigen::Vector3d, corner_count> GATE_3D = GateModel{}.inner_corners_gate();

/// The four inner corners of one gate in pixel coordinates (distorted image), TL TR BR BL.
/// A corner the model could not see is flagged; `complete()` says whether all four are usable.
struct GateCorners {
  std::array<Eigen::Vector2d, corner_count> px{Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(),
                                               Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  std::array<bool, corner_count> visible{false, false, false, false};
  double confidence = 0.0;  ///< [0, 1]

  [[nodiscard]] bool complete() const noexcept {
    return visible[0] && visible[1] && visible[2] && visible[3];
  }
};

/// Pose of a gate in the camera (optical) frame: p_cam = R_cam_gate * p_gate + p_cam_gate.
struct GatePose {
  Eigen::Vector3d p_cam_gate_m = Eigen::Vector3d::Zero();  ///< gate centre, camera frame
  Eigen::Matrix3d R_cam_gate = Eigen::Matrix3d::Identity();
  double reprojection_error_px = 0.0;  ///< RMS over the four corners
  double t_s = 0.0;                    ///< time of the frame it was solved from

  [[nodiscard]] double range_m() const noexcept { return p_cam_gate_m.norm(); }
};

}  // namespace racetick
