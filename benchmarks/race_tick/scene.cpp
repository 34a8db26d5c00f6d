#include "scene.hpp"

#include <algorithm>
#include <cmath>

#include "racetick/geometry/square_pnp.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/sim/point_mass_bound.hpp"

namespace racetick::bench {

/// The target gate 40 m north at 2 m height, facing north; a second one further on (background).
sim::Track bench_track() {
  sim::Track t;
  t.name = "bench";
  t.description = "bench_race_tick: a target gate and one behind it";
  sim::GateSpec g0;
  g0.id = 0;
  g0.p_world_ned_m = Eigen::Vector3d(40.0, 0.0, -2.0);
  sim::GateSpec g1;
  g1.id = 1;
  g1.p_world_ned_m = Eigen::Vector3d(70.0, 6.0, -2.0);
  g1.yaw_rad = 0.3;
  t.gates = {g0, g1};
  t.start_p_world_ned_m = Eigen::Vector3d(0.0, 0.0, -2.0);
  return t;
}

/// A straight approach from 1.25 r to 0.75 r with a lateral and vertical weave, the nose-down pitch
/// of forward flight and attitude wobble: the pose changes every frame, as in flight.
Scene make_scene(const std::string& range_name, double range_m, sim::Look look, int n_frames,
                 const sim::SimConfig& sc, const sim::Track& track) {
  Scene s;
  s.name = range_name + "/" + (look == sim::Look::vq1 ? "vq1" : "vq2");
  s.look = look;
  s.range_m = range_m;
  sim::RenderConfig ro = sc.render;
  ro.look = look;
  sim::Renderer renderer(sc.camera, sc.gate, ro, 11);
  const double dt = 1.0 / sc.camera.rate_hz;
  const double r0 = 1.25 * range_m, r1 = 0.75 * range_m;
  const double duration_s = dt * (n_frames - 1);
  const double speed = (r0 - r1) / duration_s;
  const Eigen::Vector3d gate_p = track.gates[0].p_world_ned_m;
  const int imu_per_frame = std::max(1, static_cast<int>(std::lround(sc.imu_rate_hz / sc.camera.rate_hz)));
  const bool vq1 = look == sim::Look::vq1;
  for (int k = 0; k < n_frames; ++k) {
    const double t = k * dt;
    const double range = r0 - speed * t;
    const double lateral = 0.03 * range_m * std::sin(1.7 * t);
    const double vertical = 0.1 * std::sin(2.3 * t);
    const double yaw = 0.05 * std::sin(1.1 * t), pitch = -0.12 + 0.03 * std::sin(1.9 * t),
                 roll = 0.05 * std::sin(1.3 * t);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.toRotationMatrix();
    T.translation() = gate_p + Eigen::Vector3d(-range, lateral, vertical);
    const Eigen::Vector3d omega(0.05 * 1.3 * std::cos(1.3 * t), 0.03 * 1.9 * std::cos(1.9 * t),
                                0.05 * 1.1 * std::cos(1.1 * t));
    cv::Mat bgr;
    s.truth.push_back(renderer.render(track, T, static_cast<std::uint64_t>(k), bgr, omega));
    s.target_gate_id.push_back(track.gates[0].id);
    s.frames.push_back(bgr);

    Telemetry tel;
    tel.t_s = t;
    tel.q_wb = q;
    tel.omega_frd_radps = omega;
    // Specific force of (nearly) unaccelerated flight: minus gravity, in the body frame.
    tel.accel_frd_mps2 = q.conjugate() * Eigen::Vector3d(0.0, 0.0, -gravity_mps2);
    tel.altitude_m = -T.translation().z();
    if (vq1) {  // VQ2 telemetry has no position or velocity (as run_race strips them)
      tel.p_world_ned_m = T.translation();
      tel.v_world_ned_mps = Eigen::Vector3d(speed, 0.0, 0.0);
    }
    s.telemetry.push_back(tel);
    std::vector<ImuSample> imu;
    for (int i = imu_per_frame - 1; i >= 0; --i) {
      imu.push_back(ImuSample{t - i * dt / imu_per_frame, omega, tel.accel_frd_mps2, q});
    }
    s.imu.push_back(imu);
  }
  return s;
}

/// The frames of a race flown by the PID pilot on truth-fed perception (harness::TruthRaceTick: it
/// passes the gates), rendered in the given look: the views a race really produces (gates through
/// gates, passes at arm's length, turns). The vision pipeline is then timed on them open loop.
Scene race_scene(const std::string& track_name, sim::Look look, int n_frames, const PidPilotConfig& pilot) {
  Scene s;
  s.name = "race/" + std::string(look == sim::Look::vq1 ? "vq1" : "vq2");
  s.look = look;
  sim::SimConfig sc;
  sc.render.look = look;
  const sim::Track track =
      racetick::load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/" + track_name + ".json");
  sim::Simulator simulator(sc, track);
  harness::TruthSource truth{&simulator};
  PidPilotConfig pc = pilot;
  pc.hover_throttle = simulator.hover_throttle();
  harness::TruthRaceTick<PidPilot> tick(harness::race_tick_config_for(simulator),
                                        harness::TruthDetector(&truth), harness::TruthKeypoints(&truth),
                                        SquarePnpSolver(), harness::TruthFuser(&truth), PidPilot(pc));
  harness::RaceRunOptions ro;
  ro.max_time_s = (n_frames - 1) / sc.camera.rate_hz;
  double range_sum = 0.0;
  ro.on_tick = [&](const sim::SimStep& step, const TickRecord&) {
    if (static_cast<int>(s.frames.size()) >= n_frames) return;
    s.frames.push_back(step.frame_bgr.clone());
    Telemetry tel = step.telemetry;
    if (look != sim::Look::vq1) {
      tel.p_world_ned_m.reset();
      tel.v_world_ned_mps.reset();
    }
    s.telemetry.push_back(tel);
    s.imu.push_back(step.imu_since_last_frame);
    s.truth.push_back(step.truth);
    const auto next = static_cast<std::size_t>(step.next_gate_index) % track.gates.size();
    s.target_gate_id.push_back(track.gates[next].id);
    range_sum += (track.gates[next].p_world_ned_m - step.state.p_world_ned_m).norm();
  };
  harness::run_race(simulator, tick, ro);
  s.range_m = s.frames.empty() ? 0.0 : range_sum / static_cast<double>(s.frames.size());
  return s;
}

/// The truth of the target gate in frame k if all its corners are in front of the camera.
const sim::GateTruth* target_truth(const Scene& s, std::size_t k) {
  for (const auto& g : s.truth[k].gates) {
    if (g.gate_id == s.target_gate_id[k] && g.in_front) return &g;
  }
  return nullptr;
}

}  // namespace racetick::bench
