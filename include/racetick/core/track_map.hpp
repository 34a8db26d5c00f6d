// TrackMap: a race track as the race loop and the simulator both see it: gate poses in the world NED
// frame, the start pose and the lap count (io/track_map_json.hpp reads and writes the track file,
// schema in docs/simulator.md). Gate order is the race order. A gate's frame is the library's: x right, y
// down, z through the gate (the direction of flight). RaceTick uses it, when a host gives one, as the map
// prior of the next gate (docs/racing.md); racetick::sim renders and flies it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstddef>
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
};

}  // namespace racetick
