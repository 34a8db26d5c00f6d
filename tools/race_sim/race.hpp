// One simulated race of race_sim: the simulator for a seed, the race loop (race_tick.hpp) with the
// PID pilot or the policy, the run log when asked (AsyncLogger as RaceTick's Logger policy, plus the
// BudgetMonitor's budget.json), the trace CSV; returns the race's result.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/policy/mlp_policy.hpp"
#include "racetick/control/trajectory_pilot.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/sim/point_mass_bound.hpp"
#include "racetick/sim/track.hpp"
#include "racetick/sim/vehicle_preset.hpp"

namespace racetick::race_sim {

struct Options;
struct LogReport;

/// The controller the race flies: `pilot` for --controller pid (and the trajectory pilot's
/// fallback), `policy` for --controller policy|ppo (the weights, loaded already), `trajectory` for
/// --controller trajectory (its `vehicle` set from `vehicle.quad`, the airframe the pilot models);
/// `vehicle`: the simulated airframe and its command limits.
struct Controllers {
  PidPilotConfig pilot;
  std::optional<MlpPolicy> policy;
  TrajectoryPilotConfig trajectory{};
  sim::VehiclePreset vehicle{};
};

/// The trajectory pilot's vehicle model of a simulated airframe.
TrajectoryVehicle trajectory_vehicle(const sim::QuadConfig& quad);

/// `write_log`: log into `out_dir` (a previous run's log there is replaced) and fill `report`.
harness::RaceResult fly_race(const Options& o, const sim::Track& track, const std::string& track_file,
                             std::uint64_t seed, const Controllers& controllers, bool write_log,
                             const std::string& out_dir, LogReport& report);

}  // namespace racetick::race_sim
