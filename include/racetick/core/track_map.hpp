// TrackMap: a race track as the race loop and the simulator both see it: gate poses in the world NED
// frame, the start pose and the lap count, loaded from JSON (schema in docs/simulator.md). Gate order
// in the file is the race order. A gate's frame is the library's: x right, y down, z through the gate
// (the direction of flight). RaceTick uses it, when a host gives one, as the map prior of the next
// gate (docs/racing.md); racetick::sim renders and flies it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "racetick/core/camera.hpp"

namespace racetick {

struct TrackGate {
  int id = 0;
  Eigen::Vector3d p_world_ned_m = Eigen::Vector3d::Zero();  ///< centre of the inner opening
  /// Heading of the through-direction (gate z axis) in the world, rad, 0 = north, +pi/2 = east.
  double yaw_rad = 0.0;
  /// Tilt of the through-direction: + = the gate faces upwards (flown while climbing). Usually 0.
  double pitch_rad = 0.0;
  /// Rotation about the through-direction: + = right side down. Usually 0.
  double roll_rad = 0.0;

  /// Rotation gate -> world. With zero pitch and roll: z = horizontal heading yaw, x = right, y = down.
  [[nodiscard]] Eigen::Matrix3d R_world_gate() const {
    // Compose like a body frame (yaw, pitch, roll about z, y, x of FRD), then map the gate's
    // (right, down, through) axes onto (y, z, x) of that body-like frame.
    const Eigen::Matrix3d R_world_bodylike = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                                              Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) *
                                              Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
                                                 .toRotationMatrix();
    return R_world_bodylike * R_body_cam_forward(0.0);
  }
  [[nodiscard]] Eigen::Isometry3d T_world_gate() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R_world_gate();
    T.translation() = p_world_ned_m;
    return T;
  }
};

struct TrackMap {
  std::string name;
  std::string description;
  std::vector<TrackGate> gates;  ///< in race order
  Eigen::Vector3d start_p_world_ned_m = Eigen::Vector3d::Zero();
  double start_yaw_rad = 0.0;
  int laps = 1;

  [[nodiscard]] Eigen::Isometry3d T_world_gate(std::size_t i) const { return gates.at(i).T_world_gate(); }
  /// Number of gate passes that finish the race.
  [[nodiscard]] int gate_count_total() const { return static_cast<int>(gates.size()) * laps; }
  /// Start pose of the body (level, heading start_yaw_rad).
  [[nodiscard]] Eigen::Isometry3d T_world_start() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(start_yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T.translation() = start_p_world_ned_m;
    return T;
  }

  /// Loads a track JSON file. Throws std::runtime_error naming the file, the field and what was expected.
  static TrackMap load(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error("track file '" + path + "': cannot open");
    nlohmann::json j;
    try {
      in >> j;
    } catch (const std::exception& e) {
      throw std::runtime_error("track file '" + path + "': not valid JSON (" + e.what() + ")");
    }
    return from_json(j, path);
  }

  /// Parses an already-read JSON document; `source` names it in error messages.
  static TrackMap from_json(const nlohmann::json& j, const std::string& source = "<json>") {
    auto fail = [&](const std::string& field, const std::string& expected) -> void {
      throw std::runtime_error("track file '" + source + "': field '" + field + "': expected " + expected);
    };
    auto number = [&](const nlohmann::json& obj, const std::string& key, const std::string& field,
                      bool required, double fallback) -> double {
      if (!obj.contains(key)) {
        if (required) fail(field, "a number (missing)");
        return fallback;
      }
      const auto& v = obj.at(key);
      if (!v.is_number()) fail(field, "a number");
      const double d = v.get<double>();
      if (!std::isfinite(d)) fail(field, "a finite number");
      return d;
    };
    auto vec3 = [&](const nlohmann::json& obj, const std::string& key, const std::string& field) {
      if (!obj.contains(key)) fail(field, "an array of 3 numbers [north, east, down] in metres (missing)");
      const auto& v = obj.at(key);
      if (!v.is_array() || v.size() != 3) fail(field, "an array of 3 numbers [north, east, down] in metres");
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) {
        const auto& e = v.at(static_cast<std::size_t>(k));
        if (!e.is_number() || !std::isfinite(e.get<double>()))
          fail(field, "an array of 3 finite numbers [north, east, down] in metres");
        p[k] = e.get<double>();
      }
      return p;
    };
    constexpr double deg = std::numbers::pi / 180.0;

    if (!j.is_object()) fail("<root>", "a JSON object");
    TrackMap t;
    if (j.contains("name")) {
      if (!j.at("name").is_string()) fail("name", "a string");
      t.name = j.at("name").get<std::string>();
    }
    if (j.contains("description")) {
      if (!j.at("description").is_string()) fail("description", "a string");
      t.description = j.at("description").get<std::string>();
    }
    if (j.contains("laps")) {
      const auto& l = j.at("laps");
      if (!l.is_number_integer() || l.get<long long>() < 1 || l.get<long long>() > 1000)
        fail("laps", "an integer in [1, 1000]");
      t.laps = l.get<int>();
    }
    if (!j.contains("start") || !j.at("start").is_object())
      fail("start", "an object {position_ned_m, yaw_deg}");
    const auto& s = j.at("start");
    t.start_p_world_ned_m = vec3(s, "position_ned_m", "start.position_ned_m");
    t.start_yaw_rad = number(s, "yaw_deg", "start.yaw_deg", true, 0.0) * deg;

    if (!j.contains("gates") || !j.at("gates").is_array() || j.at("gates").empty())
      fail("gates", "a non-empty array of gate objects");
    const auto& gs = j.at("gates");
    for (std::size_t i = 0; i < gs.size(); ++i) {
      const std::string pre = "gates[" + std::to_string(i) + "]";
      const auto& g = gs.at(i);
      if (!g.is_object()) fail(pre, "an object {id, position_ned_m, yaw_deg}");
      TrackGate spec;
      if (!g.contains("id") || !g.at("id").is_number_integer() || g.at("id").get<long long>() < 0)
        fail(pre + ".id", "a non-negative integer");
      spec.id = g.at("id").get<int>();
      for (const auto& other : t.gates) {
        if (other.id == spec.id) fail(pre + ".id", "an id not used by another gate");
      }
      spec.p_world_ned_m = vec3(g, "position_ned_m", pre + ".position_ned_m");
      spec.yaw_rad = number(g, "yaw_deg", pre + ".yaw_deg", true, 0.0) * deg;
      spec.pitch_rad = number(g, "pitch_deg", pre + ".pitch_deg", false, 0.0) * deg;
      spec.roll_rad = number(g, "roll_deg", pre + ".roll_deg", false, 0.0) * deg;
      if (std::abs(spec.pitch_rad) > 80.0 * deg) fail(pre + ".pitch_deg", "a number in [-80, 80] degrees");
      t.gates.push_back(spec);
    }
    return t;
  }
};

}  // namespace racetick
