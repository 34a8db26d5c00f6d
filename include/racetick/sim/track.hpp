// Race tracks for the simulator: the library's TrackMap (core/track_map.hpp) under the simulator's
// names. The simulator flies exactly the map a host hands to RaceTick, so there is one type and one
// JSON parser, load_track_map (io/track_map_json.hpp, schema in docs/simulator.md).
#pragma once

#include "racetick/core/track_map.hpp"
#include "racetick/io/track_map_json.hpp"

namespace racetick::sim {

using GateSpec = racetick::TrackGate;
using Track = racetick::TrackMap;

}  // namespace racetick::sim
