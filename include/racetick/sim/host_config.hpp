// The simulated host as a qualifier gives it, from one JSON file (`race_sim --sim-config FILE`): the
// camera (its true calibration and the one the library is told), the IMU, the telemetry the host
// reports and its noise, the transport (command latency, repeated, dropped and late frames), the error of
// the map the library is given against the built course, and the vehicle. Every default is today's
// VQ1 race, so a file that sets nothing changes nothing. Schema: docs/simulator.md; data/sim/*.json.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>

#include "racetick/core/camera.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/io/json_fields.hpp"
#include "racetick/sim/imu.hpp"
#include "racetick/sim/random.hpp"
#include "racetick/sim/simulator.hpp"
#include "racetick/sim/track.hpp"

namespace racetick::sim {

/// A camera as a calibration file states it: intrinsics, the mount's up-tilt, the frame rate.
struct HostCamera {
  CameraIntrinsics intrinsics{};
  double up_tilt_deg = 20.0;  ///< forward camera pitched up by this much (Camera::default_mount)
  double rate_hz = 30.0;
  /// The exposure at speed (RenderConfig): each row's exposure, the rolling shutter's readout (0:
  /// global), and the sub-frames rendered over them (0: one pose per frame, no motion in the frame).
  double exposure_time_s = 0.006;
  double rolling_readout_s = 0.0;
  int exposure_samples = 0;

  [[nodiscard]] Camera camera() const {
    Camera c;
    c.intrinsics = intrinsics;
    c.T_body_cam = Camera::default_mount(up_tilt_deg);
    c.rate_hz = rate_hz;
    c.rolling_readout_s = rolling_readout_s;
    return c;
  }
};

template <class V>
void fields(V& v, HostCamera& c) {
  v.group("intrinsics", c.intrinsics);
  v.field("up_tilt_deg", c.up_tilt_deg, -60.0, 60.0);
  v.field("rate_hz", c.rate_hz, 1.0, 1000.0);
  v.field("exposure_time_s", c.exposure_time_s, 0.0, 0.1);
  v.field("rolling_readout_s", c.rolling_readout_s, 0.0, 0.1);
  v.field("exposure_samples", c.exposure_samples, 0, 64);
}

/// What the host reports besides the camera. vq1: attitude, position and velocity (with the noise
/// below); vq2: the IMU's accelerometer and gyro only.
struct HostTelemetry {
  std::string profile = "vq1";
  double attitude_noise_std_rad = 0.0;  ///< vq1: reported attitude rotated by a random angle
  double position_noise_std_m = 0.0;
  double velocity_noise_std_mps = 0.0;
};

template <class V>
void fields(V& v, HostTelemetry& t) {
  v.field("profile", t.profile);  // "vq1" or "vq2", checked by SimHostConfig::from_json
  v.field("attitude_noise_std_rad", t.attitude_noise_std_rad, 0.0, 1.0);
  v.field("position_noise_std_m", t.position_noise_std_m, 0.0, 100.0);
  v.field("velocity_noise_std_mps", t.velocity_noise_std_mps, 0.0, 100.0);
}

/// Between the host and the library: commands act late; frames come twice, not at all, or late.
struct HostTransport {
  double command_latency_s = 0.0;
  double repeated_frame_probability = 0.0;  ///< the previous frame again (the host loop drops it)
  double dropped_frame_probability = 0.0;   ///< no frame this period (its IMU samples come with the next)
  /// A late frame: the scene (and capture time) of up to late_frame_max_delay_s before the step's
  /// time, with the IMU samples up to the step's time (SimConfig::late_frame_probability).
  double late_frame_probability = 0.0;
  double late_frame_max_delay_s = 0.0;
};

template <class V>
void fields(V& v, HostTransport& t) {
  v.field("command_latency_s", t.command_latency_s, 0.0, 1.0);
  v.field("repeated_frame_probability", t.repeated_frame_probability, 0.0, 0.95);
  v.field("dropped_frame_probability", t.dropped_frame_probability, 0.0, 0.95);
  v.field("late_frame_probability", t.late_frame_probability, 0.0, 1.0);
  v.field("late_frame_max_delay_s", t.late_frame_max_delay_s, 0.0, 0.25);
}

/// How far the map the library is given is from the course that was built: each gate moved by a
/// normal offset (per axis) and turned about the vertical, drawn from `seed`.
struct MapError {
  double position_std_m = 0.0;
  double yaw_std_deg = 0.0;
  int seed = 1;
};

template <class V>
void fields(V& v, MapError& m) {
  v.field("position_std_m", m.position_std_m, 0.0, 10.0);
  v.field("yaw_std_deg", m.yaw_std_deg, 0.0, 45.0);
  v.field("seed", m.seed, 0);
}

struct SimHostConfig {
  HostCamera camera{};  ///< the true camera (the renderer's)
  /// The calibration the library is told: "camera" overridden by what "camera_told" states (absent:
  /// the truth).
  HostCamera camera_told{};
  ImuConfig imu{};  ///< rate and noise; the VQ1 race's 120 Hz by default
  HostTelemetry telemetry{};
  HostTransport transport{};
  MapError map_error{};
  std::string vehicle;  ///< a data/quad name or a file; empty: the simulator's default airframe

  static SimHostConfig from_json(const std::string& path) {
    return from_json(json_fields::load_file(path), path);
  }
  static SimHostConfig from_json(const json_fields::Json& j, const std::string& file) {
    SimHostConfig c;
    const json_fields::Source src(file);
    config_from_json(j, src, "", c, /*strict=*/true);
    if (c.telemetry.profile != "vq1" && c.telemetry.profile != "vq2")
      src.fail("telemetry.profile", "\"vq1\" or \"vq2\"", "\"" + c.telemetry.profile + "\"");
    // "camera_told" states only where the told calibration differs from the true one.
    c.camera_told = c.camera;
    if (j.contains("camera_told"))
      config_from_json(j.at("camera_told"), src, "camera_told", c.camera_told, true);
    return c;
  }
};

template <class V>
void fields(V& v, SimHostConfig& c) {
  v.format("racetick.sim_host", 1);
  v.allow("description");
  v.group("camera", c.camera);
  v.group("camera_told", c.camera_told);
  v.group("imu", c.imu);
  v.group("telemetry", c.telemetry);
  v.group("transport", c.transport);
  v.group("map_error", c.map_error);
  v.field("vehicle", c.vehicle);
}

/// The simulator's side of `host`: camera, IMU, telemetry profile and noise, latency, repeated and
/// late frames.
/// (The vehicle, the told camera, the map error and dropped frames are the caller's: they act on
/// what the library is given and on the race loop, not on the simulator.)
inline void apply_host_config(const SimHostConfig& host, SimConfig& sim) {
  sim.camera = host.camera.camera();
  sim.render.exposure_time_s = host.camera.exposure_time_s;
  sim.render.rolling_readout_s = host.camera.rolling_readout_s;
  sim.render.exposure_samples = host.camera.exposure_samples;
  sim.imu = host.imu;
  sim.imu.attitude_noise_std_rad = host.telemetry.attitude_noise_std_rad;
  sim.imu_rate_hz = host.imu.rate_hz;
  sim.telemetry = host.telemetry.profile == "vq2" ? TelemetryProfile::vq2 : TelemetryProfile::vq1;
  sim.telemetry_position_noise_std_m = host.telemetry.position_noise_std_m;
  sim.telemetry_velocity_noise_std_mps = host.telemetry.velocity_noise_std_mps;
  sim.command_latency_s = host.transport.command_latency_s;
  sim.repeated_frame_probability = host.transport.repeated_frame_probability;
  sim.late_frame_probability = host.transport.late_frame_probability;
  sim.late_frame_max_delay_s = host.transport.late_frame_max_delay_s;
}

/// The map the library is given: `course` with each gate displaced and yawed by `error` (the start
/// pose stays: the team knows where it stands). Deterministic per error.seed.
[[nodiscard]] inline Track map_with_error(const Track& course, const MapError& error) {
  Track map = course;
  if (error.position_std_m <= 0.0 && error.yaw_std_deg <= 0.0) return map;
  Rng rng(hash_words(static_cast<std::uint64_t>(error.seed), 0x6d61706eull));
  const double yaw_std_rad = error.yaw_std_deg * std::numbers::pi / 180.0;
  for (TrackGate& g : map.gates) {
    const Eigen::Vector3d d{rng.normal(), rng.normal(), rng.normal()};
    g.p_world_ned_m += error.position_std_m * d;
    g.yaw_rad += yaw_std_rad * rng.normal();
  }
  return map;
}

/// Whether the host drops frame `frame_id` (no frame that period), with probability p, from `seed`:
/// a pure function of its arguments, so that a race is the same whatever else draws numbers.
[[nodiscard]] inline bool frame_dropped(std::uint64_t seed, std::int64_t frame_id, double p) noexcept {
  if (!(p > 0.0)) return false;
  return unit_of(hash_words(seed, 0x64726f70ull, static_cast<std::uint64_t>(frame_id))) < p;
}

}  // namespace racetick::sim
