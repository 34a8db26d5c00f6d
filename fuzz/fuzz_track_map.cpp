// Fuzz target: the track file loader (io/track_map_json.hpp). Any input either loads or throws
// std::runtime_error naming the file; a loaded map has finite poses and reads back from its own JSON.
#include <cmath>
#include <nlohmann/json.hpp>

#include "fuzz_support.hpp"
#include "racetick/io/track_map_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  racetick::TrackMap map;
  try {
    map = racetick::track_map_from_json(j, "fuzz_track.json");
  } catch (const std::runtime_error&) {
    return 0;
  }
  RACETICK_FUZZ_CHECK(!map.gates.empty());
  RACETICK_FUZZ_CHECK(map.start_p_world_ned_m.allFinite() && std::isfinite(map.start_yaw_rad));
  for (const racetick::TrackGate& g : map.gates) {
    RACETICK_FUZZ_CHECK(g.p_world_ned_m.allFinite());
    RACETICK_FUZZ_CHECK(g.R_world_gate().allFinite());
  }
  // What the library writes, it reads back.
  racetick::TrackMap again;
  try {
    again = racetick::track_map_from_json(racetick::track_map_to_json(map), "fuzz_track_roundtrip.json");
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    ::racetick::fuzz::fail("a loaded track map does not read back from track_map_to_json", __FILE__,
                           __LINE__);
  }
  RACETICK_FUZZ_CHECK(again.gates.size() == map.gates.size());
  return 0;
}
