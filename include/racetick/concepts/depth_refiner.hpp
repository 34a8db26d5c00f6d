// DepthRefiner (SAMD, optional): refines the gate's range along its bearing over a window of frames.
//   void observe(const DepthObservation&) noexcept;   // one frame of the current target
//   bool has_estimate() const noexcept;               // enough consistent samples in the window
//   Eigen::Vector3d estimate() const noexcept;        // refined p_cam_gate (m) at the latest frame
//   void reset() noexcept;                            // new target
#pragma once

#include <Eigen/Core>
#include <concepts>

#include "racetick/core/camera.hpp"
#include "racetick/core/drone_state.hpp"
#include "racetick/core/fused_gate.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick {

struct DepthObservation {
  const GateCorners& corners;
  const GatePose& pnp;  ///< this frame's square-PnP pose
  const Camera& camera;
  const GateModel& gate;
  const Telemetry& telemetry;
  const DroneState& drone;  ///< the StateEstimator's attitude and velocity
  /// The fuser's estimate propagated to this frame, before this frame's vision update: the ego
  /// motion a refiner needs for motion compensation (invalid until the fuser has a target).
  const FusedGate& prior;
  double t_s = 0.0;
};

template <class T>
concept DepthRefiner = requires(T& refiner, const T& const_refiner, const DepthObservation& obs) {
  { refiner.observe(obs) }
  noexcept;
  { const_refiner.has_estimate() }
  noexcept->std::same_as<bool>;
  { const_refiner.estimate() }
  noexcept->std::convertible_to<Eigen::Vector3d>;
  { refiner.reset() }
  noexcept;
};

/// No depth refinement: PnP positions pass through.
struct NullDepthRefiner {
  void observe(const DepthObservation&) noexcept {}
  [[nodiscard]] bool has_estimate() const noexcept { return false; }
  [[nodiscard]] Eigen::Vector3d estimate() const noexcept { return Eigen::Vector3d::Zero(); }
  void reset() noexcept {}
};

}  // namespace racetick
