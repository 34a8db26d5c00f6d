// Fuser (IGPP): filters the target gate's pose relative to the drone.
//   void propagate(const ImuSample&) noexcept;                 // every IMU sample, between frames
//   void vision_update(const VisionMeasurement&) noexcept;     // once per frame with a pose
//   FusedGate estimate(double t_s) const noexcept;             // prediction at time t
//   void reset() noexcept;                                     // new target (gate passed)
// Optional refinements: MapSeededFuser and VelocityAidedFuser (below).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <concepts>

#include "racetick/core/fused_gate.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick {

struct VisionMeasurement {
  GatePose pose_cam;  ///< p_cam_gate (after SAMD when it refined) and R_cam_gate
  Eigen::Isometry3d T_body_cam = Eigen::Isometry3d::Identity();
  double confidence = 1.0;     ///< detection confidence [0, 1]; lowers the weight
  bool depth_refined = false;  ///< range came from SAMD rather than raw PnP
  double t_s = 0.0;
};

template <class T>
concept Fuser = requires(T& fuser, const T& const_fuser, const ImuSample& imu,
                         const VisionMeasurement& vision, double t_s) {
  { fuser.propagate(imu) }
  noexcept;
  { fuser.vision_update(vision) }
  noexcept;
  { const_fuser.estimate(t_s) }
  noexcept->std::same_as<FusedGate>;
  { fuser.reset() }
  noexcept;
};

/// A Fuser that also takes a map prior for a new target; RaceTick uses it when the host gives a
/// TrackMap (RaceTickConfig::track_map). seed_target(p_world_gate_rel_m, P_world_m2, n_world, t_s);
/// prior_only(): the target is the map's alone, not yet seen.
template <class T>
concept MapSeededFuser = Fuser<T> &&
    requires(T& fuser, const T& const_fuser, const Eigen::Vector3d& p, const Eigen::Matrix3d& P, double t_s) {
  { fuser.seed_target(p, P, p, t_s) }
  noexcept;
  { const_fuser.prior_only() }
  noexcept->std::same_as<bool>;
};

/// A Fuser that takes the host's velocity (VQ1 telemetry) every tick:
/// velocity_update_world(v_world_ned_mps, sigma_mps).
template <class T>
concept VelocityAidedFuser = Fuser<T> && requires(T& fuser, const Eigen::Vector3d& v, double sigma_mps) {
  { fuser.velocity_update_world(v, sigma_mps) }
  noexcept;
};

}  // namespace racetick
