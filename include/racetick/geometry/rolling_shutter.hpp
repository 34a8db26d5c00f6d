// Rolling-shutter correction of a gate's corners. A rolling-shutter camera exposes its rows one after
// the other (Camera::rolling_readout_s from the first row to the last); a frame's time stamp is its
// middle row's, so the four corners of one gate are seen up to the readout apart, by a camera that has
// turned and moved in between. At racing body rates (2 rad/s, a 16 ms readout) the top and bottom of a
// gate 100 px tall shear by 3 px, and at 25 m/s a gate 5 m ahead changes scale by 2 % between them:
// on the raw corners the square PnP's range error p95 doubles, to 5-6 % (docs/perception.md, "At speed").
//
// to_reference_time moves each corner to where the camera would have seen it at the frame's time, from
// the camera's angular rate and velocity (the gyro and the drone state) and the corner's depth (a first
// PnP on the raw corners): first order in the motion over the readout, as in rolling-shutter visual-
// inertial odometry.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstddef>

#include "racetick/core/camera.hpp"
#include "racetick/core/drone_state.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/geometry/detail/so3.hpp"

namespace racetick {

/// The camera's motion over one frame, in the camera frame.
struct CameraMotion {
  Eigen::Vector3d omega_cam_radps = Eigen::Vector3d::Zero();  ///< angular rate of the camera frame
  Eigen::Vector3d v_cam_mps = Eigen::Vector3d::Zero();        ///< velocity of the camera centre
};

/// The camera's motion from the gyro (body FRD rate) and, when the drone state has one, its velocity.
[[nodiscard]] inline CameraMotion camera_motion(const Camera& camera, const Eigen::Vector3d& omega_frd_radps,
                                                const DroneState& drone) noexcept {
  CameraMotion m;
  const Eigen::Matrix3d R_body_cam = camera.T_body_cam.linear();
  if (omega_frd_radps.allFinite()) m.omega_cam_radps = R_body_cam.transpose() * omega_frd_radps;
  if (drone.velocity_valid && drone.attitude_valid && drone.v_world_ned_mps.allFinite())
    m.v_cam_mps = R_body_cam.transpose() * (drone.q_wb.conjugate() * drone.v_world_ned_mps);
  return m;
}

/// Time of image row `row_px` after the frame's reference (middle) row; negative above it.
[[nodiscard]] inline double rolling_row_time_s(const Camera& camera, double row_px) noexcept {
  const double rows = camera.intrinsics.height_px;
  return rows > 1.0 ? camera.rolling_readout_s * (row_px / (rows - 1.0) - 0.5) : 0.0;
}

/// `seen` (a rolling-shutter frame's corners of the gate at `pose_seen`, the PnP on them) moved to the
/// frame's reference time. A corner whose depth is not in front of the camera, or that would leave it,
/// is kept as seen; with no readout the corners are returned unchanged.
[[nodiscard]] inline GateCorners to_reference_time(const GateCorners& seen, const Camera& camera,
                                                   const GateModel& gate, const GatePose& pose_seen,
                                                   const CameraMotion& motion) noexcept {
  if (!(camera.rolling_readout_s > 0.0)) return seen;
  GateCorners out = seen;
  const std::array<Eigen::Vector3d, corner_count> model = gate.inner_corners_gate();
  for (std::size_t k = 0; k < corner_count; ++k) {
    if (!seen.visible[k]) continue;
    // The corner's depth from the first pose, its point on the ray through the pixel at that depth.
    const double depth_m = (pose_seen.p_cam_gate_m + pose_seen.R_cam_gate * model[k]).z();
    const Eigen::Vector2d xy = camera.undistort_normalized(seen.px[k]);
    if (!(depth_m > 0.05) || !xy.allFinite()) continue;
    const Eigen::Vector3d p_at_row = depth_m * Eigen::Vector3d(xy.x(), xy.y(), 1.0);
    // The camera at the row's time tau, seen from the camera at the reference time: turned by
    // omega tau, moved by v tau. A fixed point's coordinates then: R(tau) p + v tau.
    const double tau = rolling_row_time_s(camera, seen.px[k].y());
    const Eigen::Vector3d p_ref =
        detail::exp_so3(motion.omega_cam_radps * tau) * p_at_row + motion.v_cam_mps * tau;
    if (!(p_ref.z() > 0.05) || !p_ref.allFinite()) continue;
    out.px[k] = camera.project(p_ref);
  }
  return out;
}

}  // namespace racetick
