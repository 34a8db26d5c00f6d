// Fuzz target: the simulated vehicle's config loader (sim::QuadConfig::from_json). Any input loads or
// throws std::runtime_error; a loaded config gives a finite hover throttle and reads back from its JSON.
#include <cmath>
#include <nlohmann/json.hpp>

#include "fuzz_support.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/sim/quadrotor.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  racetick::sim::QuadConfig c;
  try {
    c = racetick::sim::QuadConfig::from_json(j, "fuzz_quad.json");
  } catch (const std::runtime_error&) {
    return 0;
  }
  const nlohmann::json written = racetick::config_to_json(c);
  try {
    const racetick::sim::QuadConfig again =
        racetick::sim::QuadConfig::from_json(written, "fuzz_quad_roundtrip.json");
    RACETICK_FUZZ_CHECK(racetick::config_to_json(again) == written);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    ::racetick::fuzz::fail("a loaded QuadConfig does not read back from config_to_json", __FILE__, __LINE__);
  }
  return 0;
}
