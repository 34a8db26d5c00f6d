// A vehicle preset: the airframe (QuadConfig) and the command limits its flight controller applies
// (body-rate and tilt scaling), in one file (data/quad/*.json). A file without a "quad" section is a
// plain QuadConfig (data/quad/racer_5inch.json) flown with the default limits.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "racetick/core/command.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/io/json_fields.hpp"
#include "racetick/sim/quadrotor.hpp"

namespace racetick::sim {

struct VehiclePreset {
  QuadConfig quad{};
  CommandLimits limits{};

  static VehiclePreset from_json(const std::string& path) {
    return from_json(json_fields::load_file(path), path);
  }
  static VehiclePreset from_json(const nlohmann::json& j, const std::string& file) {
    VehiclePreset p;
    if (j.is_object() && !j.contains("quad")) {
      p.quad = QuadConfig::from_json(j, file);
      return p;
    }
    config_from_json(j, file, "", p, /*strict=*/true);
    return p;
  }
};

template <class V>
void fields(V& v, VehiclePreset& p) {
  v.allow("description");
  v.group("quad", p.quad);
  v.group("limits", p.limits);
}

}  // namespace racetick::sim
