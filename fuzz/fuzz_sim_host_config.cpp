// Fuzz target: the simulated host's config loader (sim::SimHostConfig::from_json, race_sim
// --sim-config). Any input loads or throws std::runtime_error; a loaded config reads back from its
// JSON, gives the simulator finite settings, and its map error moves gates by finite amounts.
#include <cmath>
#include <nlohmann/json.hpp>

#include "fuzz_support.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/sim/host_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using racetick::sim::SimHostConfig;
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  SimHostConfig c;
  try {
    c = SimHostConfig::from_json(j, "fuzz_sim_host.json");
  } catch (const std::runtime_error&) {
    return 0;
  }
  const nlohmann::json written = racetick::config_to_json(c);
  try {
    const SimHostConfig again = SimHostConfig::from_json(written, "fuzz_sim_host_roundtrip.json");
    RACETICK_FUZZ_CHECK(racetick::config_to_json(again) == written);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    ::racetick::fuzz::fail("a loaded SimHostConfig does not read back from config_to_json", __FILE__,
                           __LINE__);
  }
  racetick::sim::SimConfig s;
  racetick::sim::apply_host_config(c, s);
  RACETICK_FUZZ_CHECK(std::isfinite(s.imu_rate_hz) && s.imu_rate_hz > 0.0);
  RACETICK_FUZZ_CHECK(std::isfinite(s.camera.rate_hz) && s.camera.rate_hz > 0.0);
  RACETICK_FUZZ_CHECK(s.camera.T_body_cam.matrix().allFinite());
  RACETICK_FUZZ_CHECK(c.camera_told.camera().T_body_cam.matrix().allFinite());
  RACETICK_FUZZ_CHECK(s.command_latency_s >= 0.0 && s.command_latency_s <= 1.0);
  racetick::sim::Track course;
  course.gates.resize(3);
  const racetick::sim::Track map = racetick::sim::map_with_error(course, c.map_error);
  for (const auto& g : map.gates)
    RACETICK_FUZZ_CHECK(g.p_world_ned_m.allFinite() && std::isfinite(g.yaw_rad));
  return 0;
}
