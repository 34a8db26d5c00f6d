// compose_race_tick: how a host plugs its own policies into racetick::RaceTick.
// The "host" here is a kinematic toy world (no rendering, no dynamics): its detector and corner
// model are oracles that project the true gates through the camera, its pose solver returns the
// true pose, its fuser passes vision through, its controller steers at the gate. The point is the
// composition and the state sequence, not the flying; tools/race_sim flies a real simulated race.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "racetick/racetick.hpp"

namespace toy {

struct World {
  std::vector<Eigen::Vector3d> gates_ned{{15.0, 0.0, -1.5}, {35.0, 3.0, -1.5}, {55.0, -2.0, -1.5}};
  Eigen::Vector3d p_ned{0.0, 0.0, -1.5};
  double yaw_rad = 0.0;
  std::size_t target = 0;
  racetick::Camera camera;

  // Gate centre in the camera frame (gates face +x, the drone flies level).
  Eigen::Vector3d p_cam(std::size_t i) const {
    const Eigen::Matrix3d R_wb = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d p_body = R_wb.transpose() * (gates_ned[i] - p_ned);
    return camera.T_body_cam.inverse() * p_body;
  }
  Eigen::Matrix3d R_cam_gate() const {
    const Eigen::Matrix3d R_wb = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Eigen::Matrix3d R_world_gate;  // gate x right (= world y), y down (= world z), z through (= world x)
    R_world_gate << 0, 0, 1, 1, 0, 0, 0, 1, 0;
    return camera.T_body_cam.linear().transpose() * R_wb.transpose() * R_world_gate;
  }
};

struct OracleDetector {
  const World* world;
  racetick::Detections detect(const racetick::ImageView&) noexcept {
    racetick::Detections out;
    for (std::size_t i = world->target; i < world->gates_ned.size(); ++i) {
      const Eigen::Vector3d p = world->p_cam(i);
      if (p.z() < 1.0) continue;
      const Eigen::Vector2d px = world->camera.project(p);
      const double side = world->camera.intrinsics.fx_px * 1.5 / p.z();
      if (px.x() < 0 || px.x() > 640 || px.y() < 0 || px.y() > 360) continue;
      out.push_back(
          {{px.x() / 640.0, px.y() / 360.0, side / 640.0, side / 360.0}, 0.95, 0, static_cast<int>(i)});
    }
    return out;
  }
};

struct OracleCorners {
  std::optional<racetick::GateCorners> locate(const racetick::ImageView&,
                                              const racetick::Detection&) noexcept {
    racetick::GateCorners c;  // the oracle pose solver below does not need pixel corners
    c.visible = {true, true, true, true};
    c.confidence = 1.0;
    return c;
  }
};

struct OracleSolver {
  const World* world;
  std::optional<racetick::GatePose> solve(const racetick::PoseQuery& q) noexcept {
    racetick::GatePose pose;
    pose.p_cam_gate_m = world->p_cam(world->target);
    pose.R_cam_gate = world->R_cam_gate();
    pose.t_s = q.t_s;
    return pose;
  }
};

struct PassThroughFuser {
  racetick::FusedGate gate;
  double last_vision_t = 0.0;
  Eigen::Vector3d v_body{5.0, 0.0, 0.0};
  void propagate(const racetick::ImuSample&) noexcept {}
  void vision_update(const racetick::VisionMeasurement& m) noexcept {
    gate.valid = true;
    gate.p_body_gate_m = m.T_body_cam * m.pose_cam.p_cam_gate_m;
    last_vision_t = m.t_s;
  }
  // Dead-reckons at the toy world's constant speed through the blind spot.
  racetick::FusedGate estimate(double t) const noexcept {
    racetick::FusedGate g = gate;
    if (g.valid) g.p_body_gate_m -= v_body * (t - last_vision_t);
    return g;
  }
  void reset() noexcept { gate = {}; }
};

struct SteerAtGate {
  racetick::Command compute(const racetick::ControlInput& in) noexcept {
    if (!in.gate.valid) return {0.45, 0.0, -0.1, 0.0, racetick::CommandMode::angle};
    const double bearing = std::atan2(in.gate.p_body_gate_m.y(), in.gate.p_body_gate_m.x());
    const double yaw = in.state == racetick::RaceState::transit ? 0.1 * bearing : 1.5 * bearing;
    return {0.45, 0.0, -0.1, yaw, racetick::CommandMode::angle};
  }
  void reset() noexcept {}
};

}  // namespace toy

int main() {
  toy::World world;
  racetick::RaceTickConfig config;
  config.state.gate_count = static_cast<int>(world.gates_ned.size());
  racetick::RaceTick<toy::OracleDetector, toy::OracleCorners, toy::OracleSolver, toy::PassThroughFuser,
                     toy::SteerAtGate>
      tick(config, toy::OracleDetector{&world}, toy::OracleCorners{}, toy::OracleSolver{&world});

  std::vector<std::string> sequence;
  const double dt = 1.0 / 30.0;
  const double speed_mps = 5.0;
  for (int frame = 0; frame < 30 * 40 && tick.state() != racetick::RaceState::done; ++frame) {
    racetick::TickInput in;
    static const std::uint8_t pixel[3] = {0, 0, 0};
    in.frame = racetick::ImageView{pixel, 1, 1, 3, frame, frame * dt};
    in.telemetry.t_s = frame * dt;
    in.telemetry.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(world.yaw_rad, Eigen::Vector3d::UnitZ()));
    const racetick::TickRecord r = tick.tick(in);
    if (sequence.empty() || sequence.back() != racetick::to_string(r.state)) {
      sequence.emplace_back(racetick::to_string(r.state));
      std::printf("t=%6.2f s  frame %4d  %-8s gates passed %d\n", in.telemetry.t_s, frame,
                  racetick::to_string(r.state), r.transition.gates_passed);
    }
    if (r.transition.gate_passed) ++world.target;
    // Toy kinematics: yaw follows the yaw-rate command, constant forward speed once flying.
    world.yaw_rad += r.command.yaw * config.limits.max_yaw_rate_radps * dt;
    if (r.state != racetick::RaceState::idle) {
      world.p_ned += speed_mps * dt * Eigen::Vector3d(std::cos(world.yaw_rad), std::sin(world.yaw_rad), 0.0);
    }
  }
  std::printf("state sequence:");
  for (const auto& s : sequence) std::printf(" %s", s.c_str());
  std::printf("\n");
  return tick.state() == racetick::RaceState::done ? 0 : 1;
}
