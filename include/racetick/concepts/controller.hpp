// Controller: the command in APPROACH and TRANSIT (PID pilot for VQ1, policy for VQ2).
//   Command compute(const ControlInput&) noexcept;
//   void reset() noexcept;      // called on every state change
// It must cope with an invalid fused estimate (no target yet after a pass): hold and coast.
// Its output still goes through the CommandGuard; the controller need not clamp.
#pragma once

#include <concepts>
#include <optional>

#include "racetick/core/camera.hpp"
#include "racetick/core/command.hpp"
#include "racetick/core/drone_state.hpp"
#include "racetick/core/fused_gate.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/race_state.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick {

struct ControlInput {
  const Telemetry& telemetry;  ///< the host's raw telemetry (rates, accelerometer, altitude)
  const DroneState& drone;     ///< the StateEstimator's attitude, position, velocity: read these
  const FusedGate& gate;       ///< fused target estimate (check .valid)
  const std::optional<GateCorners>& corners;  ///< this frame's target corners, if seen
  const Camera& camera;
  const Command& last_command;  ///< previous guarded command
  RaceState state = RaceState::approach;
  bool target_detected = false;
  int gates_passed = 0;
  double dt_s = 0.0;  ///< since the previous tick (guarded: finite, > 0)
};

template <class T>
concept Controller = requires(T& controller, const ControlInput& input) {
  { controller.compute(input) }
  noexcept->std::same_as<Command>;
  { controller.reset() }
  noexcept;
};

}  // namespace racetick
