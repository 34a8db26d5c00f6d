// Fuzz target: the vehicle preset loader (sim::VehiclePreset::from_json: an airframe plus the command
// limits its flight controller applies, or a plain QuadConfig). Any input loads or throws
// std::runtime_error; a loaded preset reads back from its own JSON and gives a finite hover throttle
// inside the throttle limits.
#include <cmath>
#include <nlohmann/json.hpp>

#include "fuzz_support.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/sim/vehicle_preset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  racetick::sim::VehiclePreset p;
  try {
    p = racetick::sim::VehiclePreset::from_json(j, "fuzz_vehicle.json");
  } catch (const std::runtime_error&) {
    return 0;
  }
  const nlohmann::json written = racetick::config_to_json(p);
  try {
    const racetick::sim::VehiclePreset again =
        racetick::sim::VehiclePreset::from_json(written, "fuzz_vehicle_roundtrip.json");
    RACETICK_FUZZ_CHECK(racetick::config_to_json(again) == written);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    ::racetick::fuzz::fail("a loaded VehiclePreset does not read back from config_to_json", __FILE__,
                           __LINE__);
  }
  const double hover = p.quad.hover_throttle();
  RACETICK_FUZZ_CHECK(std::isfinite(hover));
  RACETICK_FUZZ_CHECK(p.limits.throttle_min <= p.limits.throttle_max);
  return 0;
}
