// Fuzz target: the trajectory pilot's config loader (TrajectoryPilotConfig::from_json). Any input loads
// or throws std::runtime_error; a loaded config reads back from its own JSON, and a pilot built from it
// plans and tracks a three-gate straight track from rest and in flight with finite commands (a
// planner the config can make diverge or loop is a loader bug: its ranges must exclude it).
#include <cmath>
#include <nlohmann/json.hpp>

#include "fuzz_support.hpp"
#include "racetick/control/trajectory_pilot.hpp"
#include "racetick/io/config_json.hpp"

namespace {

racetick::TrackMap straight_track() {
  racetick::TrackMap t;
  t.name = "fuzz_straight";
  t.start_p_world_ned_m = {0.0, 0.0, -2.0};
  for (int i = 0; i < 3; ++i) {
    racetick::TrackGate g;
    g.id = i;
    g.p_world_ned_m = {10.0 * (i + 1), 2.0 * i, -2.0 - 0.5 * i};
    g.yaw_rad = 0.2 * i;
    t.gates.push_back(g);
  }
  return t;
}

bool finite(const racetick::Command& c) {
  return std::isfinite(c.throttle) && std::isfinite(c.roll) && std::isfinite(c.pitch) && std::isfinite(c.yaw);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  racetick::TrajectoryPilotConfig c;
  try {
    c = racetick::TrajectoryPilotConfig::from_json(j, "fuzz_trajectory_pilot.json");
  } catch (const std::runtime_error&) {
    return 0;
  }
  const nlohmann::json written = racetick::config_to_json(c);
  try {
    const racetick::TrajectoryPilotConfig again =
        racetick::TrajectoryPilotConfig::from_json(written, "fuzz_trajectory_roundtrip.json");
    RACETICK_FUZZ_CHECK(racetick::config_to_json(again) == written);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    ::racetick::fuzz::fail("a loaded TrajectoryPilotConfig does not read back from config_to_json", __FILE__,
                           __LINE__);
  }
  racetick::TrajectoryPilot pilot(c, straight_track(), racetick::CommandLimits{});
  racetick::Telemetry tel;
  tel.q_wb = Eigen::Quaterniond::Identity();
  tel.p_world_ned_m = Eigen::Vector3d(0.0, 0.0, -2.0);
  tel.v_world_ned_mps = Eigen::Vector3d::Zero();
  racetick::FusedGate gate;
  gate.valid = true;
  gate.p_body_gate_m = Eigen::Vector3d(10.0, 0.0, 0.0);
  gate.n_body_gate = Eigen::Vector3d(1.0, 0.0, 0.0);
  const std::optional<racetick::GateCorners> corners;
  const racetick::Camera camera;
  racetick::Command last{0.3, 0.0, 0.0, 0.0, racetick::CommandMode::rate};
  // From rest, then moving fast and tilted towards the second gate.
  for (int i = 0; i < 6; ++i) {
    if (i == 3) {
      tel.p_world_ned_m = Eigen::Vector3d(14.0, 1.0, -2.5);
      tel.v_world_ned_mps = Eigen::Vector3d(12.0, 1.5, 0.5);
      tel.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(-0.6, Eigen::Vector3d::UnitY()));
    }
    const racetick::DroneState drone = racetick::DroneState::from_telemetry(tel);
    const racetick::ControlInput in{
        tel,  drone,         gate,      corners, camera, last, racetick::RaceState::approach,
        true, i < 3 ? 0 : 1, 1.0 / 30.0};
    last = pilot.compute(in);
    RACETICK_FUZZ_CHECK(finite(last));
  }
  return 0;
}
