// PoseSolver: the gate's pose in the camera frame from its four corners (square PnP).
//   std::optional<GatePose> solve(const PoseQuery& query) noexcept;
// The previous pose of the same gate (if any) lets a solver resolve the planar two-fold ambiguity.
#pragma once

#include <concepts>
#include <optional>

#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"

namespace racetick {

struct PoseQuery {
  const GateCorners& corners;
  const Camera& camera;
  const GateModel& gate;
  const std::optional<GatePose>& previous;  ///< last pose of this target, for disambiguation
  double t_s = 0.0;
};

template <class T>
concept PoseSolver = requires(T& solver, const PoseQuery& query) {
  { solver.solve(query) }
  noexcept->std::same_as<std::optional<GatePose>>;
};

}  // namespace racetick
