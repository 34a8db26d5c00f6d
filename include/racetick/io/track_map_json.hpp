// The track file (schema in docs/simulator.md) <-> TrackMap: gate poses in world NED with angles in
// degrees, the start pose and the lap count. Gate order in the file is the race order. Errors name
// the file and the field ("circuit.json: field 'gates[3].yaw_deg': expected a number, got null").
#pragma once

#include <cmath>
#include <numbers>
#include <string>
#include <string_view>

#include "racetick/core/track_map.hpp"
#include "racetick/io/json_fields.hpp"

namespace racetick {

/// Parses a track document; `prefix` is where it sits in the file `src` names (empty: the root).
inline TrackMap track_map_from_json(const nlohmann::json& j, const json_fields::Source& src,
                                    std::string_view prefix = {}) {
  namespace jf = json_fields;
  constexpr double deg = std::numbers::pi / 180.0;
  constexpr double max_pitch_deg = 80.0;
  TrackMap t;
  jf::object(j, src, prefix);
  if (!j.is_object()) return t;
  if (j.contains("name")) t.name = jf::string(j["name"], src, jf::join(prefix, "name"));
  if (j.contains("description"))
    t.description = jf::string(j["description"], src, jf::join(prefix, "description"));
  if (j.contains("laps")) t.laps = jf::integer(j["laps"], src, jf::join(prefix, "laps"), 1, 1000);
  const std::string start = jf::join(prefix, "start");
  const auto& s = jf::object(jf::member(j, src, prefix, "start"), src, start);
  t.start_p_world_ned_m =
      jf::vec3(jf::member(s, src, start, "position_ned_m"), src, start + ".position_ned_m");
  t.start_yaw_rad = jf::number(jf::member(s, src, start, "yaw_deg"), src, start + ".yaw_deg") * deg;

  const std::string gates = jf::join(prefix, "gates");
  const auto& gs = jf::array(jf::member(j, src, prefix, "gates"), src, gates);
  if (gs.is_array() && gs.empty()) src.fail(gates, "a non-empty array of gate objects", "an array of 0");
  if (!gs.is_array()) return t;
  for (std::size_t i = 0; i < gs.size(); ++i) {
    const std::string pre = jf::index(gates, i);
    const auto& g = jf::object(gs[i], src, pre);
    TrackGate spec;
    spec.id = jf::integer(jf::member(g, src, pre, "id"), src, pre + ".id", 0);
    for (const auto& other : t.gates) {
      if (other.id == spec.id)
        src.fail(pre + ".id", "an id not used by another gate", std::to_string(spec.id));
    }
    spec.p_world_ned_m = jf::vec3(jf::member(g, src, pre, "position_ned_m"), src, pre + ".position_ned_m");
    spec.yaw_rad = jf::number(jf::member(g, src, pre, "yaw_deg"), src, pre + ".yaw_deg") * deg;
    if (g.contains("pitch_deg"))
      spec.pitch_rad =
          jf::number(g["pitch_deg"], src, pre + ".pitch_deg", -max_pitch_deg, max_pitch_deg) * deg;
    if (g.contains("roll_deg")) spec.roll_rad = jf::number(g["roll_deg"], src, pre + ".roll_deg") * deg;
    t.gates.push_back(spec);
  }
  return t;
}

/// Loads a track file. Throws std::runtime_error naming the file, the field and what was expected.
inline TrackMap load_track_map(const std::string& path) {
  return track_map_from_json(json_fields::load_file(path), path);
}

/// A TrackMap in the track-file schema, so track_map_from_json reads it back.
inline nlohmann::json track_map_to_json(const TrackMap& t) {
  constexpr double deg = 180.0 / std::numbers::pi;
  using json_fields::to_json;
  nlohmann::json gates = nlohmann::json::array();
  for (const TrackGate& g : t.gates) {
    gates.push_back({{"id", g.id},
                     {"position_ned_m", to_json(g.p_world_ned_m)},
                     {"yaw_deg", g.yaw_rad * deg},
                     {"pitch_deg", g.pitch_rad * deg},
                     {"roll_deg", g.roll_rad * deg}});
  }
  return {{"name", t.name},
          {"laps", t.laps},
          {"start", {{"position_ned_m", to_json(t.start_p_world_ned_m)}, {"yaw_deg", t.start_yaw_rad * deg}}},
          {"gates", gates}};
}

}  // namespace racetick
