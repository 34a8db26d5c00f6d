// TickRecord: everything one tick saw and decided. RaceTick returns it and hands it to the Logger;
// the log writes the seed's fields from it (t, frame_id, detections, gate_cam_m, telemetry, cmd,
// state) plus the extensions (sequence, per-stage latency, fused estimate, ...).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>

#include "racetick/core/command.hpp"
#include "racetick/core/detection.hpp"
#include "racetick/core/drone_state.hpp"
#include "racetick/core/fused_gate.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/race_state.hpp"
#include "racetick/core/stage.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick {

struct TickRecord {
  std::uint64_t sequence = 0;  ///< ticks since construction, from 0
  std::int64_t frame_id = -1;  ///< the frame's id (names its PNG)
  double t_s = 0.0;            ///< telemetry time of the tick
  Telemetry telemetry;
  /// The StateEstimator's state every consumer of this tick read (after this frame's gate fix).
  DroneState drone;

  Detections detections;
  std::optional<std::size_t> target_index;  ///< index into detections of the target gate
  std::optional<GateCorners> corners;       ///< the target's inner corners (px)
  std::optional<GatePose> pnp_pose;         ///< raw square-PnP pose of the target
  bool depth_refined = false;               ///< SAMD replaced the PnP position this tick
  bool map_prior = false;  ///< the target is known from the track map alone (seeded, not yet seen)
  /// gate_cam_m of the seed: target centre in the camera frame after SAMD (if any); absent when
  /// no pose was solved this tick.
  std::optional<Eigen::Vector3d> gate_cam_m;
  FusedGate fused;

  RaceState state = RaceState::idle;  ///< state after this tick's transition
  StateStep transition;
  Command command;      ///< guarded command that left the library
  Command command_raw;  ///< what the controller or fixed behaviour asked for, before the guard
  StageTimes times;
};

}  // namespace racetick
