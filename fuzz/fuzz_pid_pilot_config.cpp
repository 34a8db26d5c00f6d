// Fuzz target: the PID pilot's config loader (PidPilotConfig::from_json). Any input loads or throws
// std::runtime_error; a loaded config reads back from its own JSON, and a pilot built from it runs.
#include <cmath>
#include <nlohmann/json.hpp>

#include "fuzz_support.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/io/config_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  racetick::PidPilotConfig c;
  try {
    c = racetick::PidPilotConfig::from_json(j, "fuzz_pid_pilot.json");
  } catch (const std::runtime_error&) {
    return 0;
  }
  const nlohmann::json written = racetick::config_to_json(c);
  try {
    const racetick::PidPilotConfig again =
        racetick::PidPilotConfig::from_json(written, "fuzz_pid_roundtrip.json");
    RACETICK_FUZZ_CHECK(racetick::config_to_json(again) == written);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    ::racetick::fuzz::fail("a loaded PidPilotConfig does not read back from config_to_json", __FILE__,
                           __LINE__);
  }
  // A pilot built from it computes (a non-finite command is the guard's to replace, never a crash).
  racetick::PidPilot pilot(c);
  const racetick::Telemetry tel;
  const racetick::DroneState drone = racetick::DroneState::from_telemetry(tel);
  racetick::FusedGate gate;
  gate.valid = true;
  gate.p_body_gate_m = Eigen::Vector3d(6.0, 0.5, -0.3);
  const std::optional<racetick::GateCorners> corners;
  const racetick::Camera camera;
  const racetick::Command last{};
  const racetick::ControlInput in{
      tel, drone, gate, corners, camera, last, racetick::RaceState::approach, true, 0, 1.0 / 30.0};
  for (int i = 0; i < 3; ++i) (void)pilot.compute(in);
  return 0;
}
