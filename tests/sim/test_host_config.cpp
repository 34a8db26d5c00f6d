#include "racetick/sim/host_config.hpp"

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "support/catch.hpp"
#include "support/test_files.hpp"

using namespace racetick;
using namespace racetick::sim;

namespace {

std::string host_file(const char* name) {
  return std::string(RACETICK_DATA_DIR) + "/sim/" + name;
}

/// The loader's message for a file holding `text`.
std::string host_error(const std::string& name, const std::string& text) {
  const std::string path = test::write_test_file(name, text);
  try {
    (void)SimHostConfig::from_json(path);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

double sample_std(const std::vector<double>& x) {
  double m = 0.0, s = 0.0;
  for (double v : x) m += v;
  m /= static_cast<double>(x.size());
  for (double v : x) s += (v - m) * (v - m);
  return std::sqrt(s / static_cast<double>(x.size() - 1));
}

}  // namespace

TEST_CASE("the shipped vq1 sim config is today's default race") {
  const SimHostConfig host = SimHostConfig::from_json(host_file("vq1_default.json"));
  SimConfig applied;
  applied.imu_rate_hz = 1.0;  // every field apply_host_config sets must come back to the default
  applied.telemetry = TelemetryProfile::vq2;
  applied.command_latency_s = 0.5;
  apply_host_config(host, applied);
  const SimConfig d;
  CHECK(applied.camera.intrinsics.fx_px == d.camera.intrinsics.fx_px);
  CHECK(applied.camera.intrinsics.width_px == d.camera.intrinsics.width_px);
  CHECK(applied.camera.intrinsics.distortion == d.camera.intrinsics.distortion);
  CHECK(applied.camera.T_body_cam.matrix() == d.camera.T_body_cam.matrix());
  CHECK(applied.camera.rate_hz == d.camera.rate_hz);
  CHECK(applied.imu_rate_hz == d.imu_rate_hz);
  CHECK(applied.imu.gyro_noise_std_radps == d.imu.gyro_noise_std_radps);
  CHECK(applied.imu.accel_bias_walk_mps2_sqrt_s == d.imu.accel_bias_walk_mps2_sqrt_s);
  CHECK(applied.imu.attitude_noise_std_rad == d.imu.attitude_noise_std_rad);
  CHECK(applied.telemetry == TelemetryProfile::vq1);
  CHECK(applied.command_latency_s == d.command_latency_s);
  CHECK(applied.repeated_frame_probability == d.repeated_frame_probability);
  CHECK(applied.late_frame_probability == 0.0);
  CHECK(applied.late_frame_max_delay_s == 0.0);
  CHECK(applied.telemetry_position_noise_std_m == 0.0);
  CHECK(host.camera_told.camera().T_body_cam.matrix() == d.camera.T_body_cam.matrix());
  CHECK(host.vehicle.empty());
  // The file states every field: it is the table's own output for the defaults.
  CHECK(config_to_json(host) == config_to_json(SimHostConfig{}));
}

TEST_CASE("a sim config states only what differs, and camera_told only where it lies") {
  const SimHostConfig vq2 = SimHostConfig::from_json(host_file("vq2_qualifier.json"));
  CHECK(vq2.telemetry.profile == "vq2");
  CHECK(vq2.imu.rate_hz == 55.0);
  CHECK(vq2.imu.gyro_noise_std_radps == ImuConfig{}.gyro_noise_std_radps);
  CHECK(vq2.transport.repeated_frame_probability == 0.05);

  const SimHostConfig bad = SimHostConfig::from_json(host_file("vq2_qualifier_degraded.json"));
  CHECK(bad.camera.intrinsics.fx_px == 320.0);
  CHECK(bad.camera_told.intrinsics.fx_px == 323.2);
  CHECK(bad.camera_told.intrinsics.cx_px == 320.0);  // not stated: the true camera's
  CHECK(bad.camera_told.up_tilt_deg == 21.0);
  CHECK(bad.camera_told.rate_hz == 30.0);
  CHECK(bad.map_error.position_std_m == 0.1);
  SimConfig s;
  apply_host_config(bad, s);
  CHECK(s.command_latency_s == 0.02);
  CHECK(s.imu_rate_hz == 55.0);
  CHECK(s.telemetry == TelemetryProfile::vq2);
  CHECK(s.camera.intrinsics.fx_px == 320.0);  // the simulator renders with the true camera
}

TEST_CASE("sim config errors name the file, the field and what was expected") {
  const std::string typo = host_error("host_typo.json", R"({"imu": {"rate": 55}})");
  RACETICK_CHECK_CONTAINS(typo, "host_typo.json");
  RACETICK_CHECK_CONTAINS(typo, "imu.rate");
  RACETICK_CHECK_CONTAINS(typo, "unknown key");

  const std::string profile = host_error("host_profile.json", R"({"telemetry": {"profile": "vq3"}})");
  RACETICK_CHECK_CONTAINS(profile, "telemetry.profile");
  RACETICK_CHECK_CONTAINS(profile, "\"vq1\" or \"vq2\"");
  RACETICK_CHECK_CONTAINS(profile, "\"vq3\"");

  const std::string latency =
      host_error("host_latency.json", R"({"transport": {"command_latency_s": -0.01}})");
  RACETICK_CHECK_CONTAINS(latency, "transport.command_latency_s");

  const std::string late = host_error("host_late.json", R"({"transport": {"late_frame_max_delay_s": 0.3}})");
  RACETICK_CHECK_CONTAINS(late, "transport.late_frame_max_delay_s");

  const std::string told = host_error("host_told.json", R"({"camera_told": {"up_tilt": 21}})");
  RACETICK_CHECK_CONTAINS(told, "camera_told.up_tilt");

  const std::string format = host_error("host_format.json", R"({"format": "racetick.track"})");
  RACETICK_CHECK_CONTAINS(format, "racetick.sim_host");
}

TEST_CASE("map error moves each gate by the stated spread, the same per seed") {
  Track course;
  for (int i = 0; i < 3000; ++i) {
    TrackGate g;
    g.id = i;
    g.p_world_ned_m = {10.0 * i, 0.0, -2.0};
    g.yaw_rad = 0.1;
    course.gates.push_back(g);
  }
  course.start_p_world_ned_m = {1.0, 2.0, 0.0};
  CHECK(map_with_error(course, MapError{}).gates[7].p_world_ned_m == course.gates[7].p_world_ned_m);

  const MapError err{0.1, 2.0, 3};
  const Track a = map_with_error(course, err);
  const Track b = map_with_error(course, err);
  const Track c = map_with_error(course, MapError{0.1, 2.0, 4});
  std::vector<double> dx, dz, dyaw;
  for (std::size_t i = 0; i < course.gates.size(); ++i) {
    CHECK(a.gates[i].p_world_ned_m == b.gates[i].p_world_ned_m);
    dx.push_back(a.gates[i].p_world_ned_m.x() - course.gates[i].p_world_ned_m.x());
    dz.push_back(a.gates[i].p_world_ned_m.z() - course.gates[i].p_world_ned_m.z());
    dyaw.push_back((a.gates[i].yaw_rad - course.gates[i].yaw_rad) * 180.0 / std::numbers::pi);
  }
  CHECK(a.gates[5].p_world_ned_m != c.gates[5].p_world_ned_m);
  CHECK(sample_std(dx) == Approx(0.1).epsilon(0.05));
  CHECK(sample_std(dz) == Approx(0.1).epsilon(0.05));
  CHECK(sample_std(dyaw) == Approx(2.0).epsilon(0.05));
  CHECK(a.start_p_world_ned_m == course.start_p_world_ned_m);  // the team knows where it stands
}

TEST_CASE("dropped frames come at the stated rate and depend only on seed and frame") {
  int dropped = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) dropped += frame_dropped(7, i, 0.03) ? 1 : 0;
  CHECK(static_cast<double>(dropped) / n == Approx(0.03).margin(0.002));
  CHECK(frame_dropped(7, 123, 0.5) == frame_dropped(7, 123, 0.5));
  int differ = 0;
  for (int i = 0; i < 1000; ++i) differ += frame_dropped(7, i, 0.5) != frame_dropped(8, i, 0.5) ? 1 : 0;
  CHECK(differ > 350);
  CHECK_FALSE(frame_dropped(7, 1, 0.0));
}

TEST_CASE("vq1 telemetry noise has the stated spread and leaves exact telemetry exact") {
  const Track course = load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/circuit.json");
  auto errors = [&](double pos_std, double vel_std) {
    SimConfig c;
    c.render_frames = false;
    c.telemetry_position_noise_std_m = pos_std;
    c.telemetry_velocity_noise_std_mps = vel_std;
    Simulator s(c, course);
    const SimStep* st = &s.reset();
    std::vector<double> ep, ev;
    Command hover;
    hover.throttle = s.hover_throttle();
    for (int k = 0; k < 400; ++k) {
      st = &s.step(hover);
      ep.push_back(st->telemetry.p_world_ned_m->y() - st->state.p_world_ned_m.y());
      ev.push_back(st->telemetry.v_world_ned_mps->z() - st->state.v_world_ned_mps.z());
    }
    return std::pair{ep, ev};
  };
  const auto [ep0, ev0] = errors(0.0, 0.0);
  for (double e : ep0) CHECK(e == 0.0);
  for (double e : ev0) CHECK(e == 0.0);
  const auto [ep, ev] = errors(0.5, 0.2);
  CHECK(sample_std(ep) == Approx(0.5).epsilon(0.15));
  CHECK(sample_std(ev) == Approx(0.2).epsilon(0.15));
}

TEST_CASE(
    "a sim config's camera exposure reaches the renderer, and the shipped rolling-shutter host states it") {
  const SimHostConfig host = SimHostConfig::from_json(host_file("vq1_rolling_shutter.json"));
  SimConfig applied;
  apply_host_config(host, applied);
  CHECK(applied.render.exposure_time_s == 0.004);
  CHECK(applied.render.rolling_readout_s == 0.016);
  CHECK(applied.render.exposure_samples == 9);
  CHECK(applied.telemetry == TelemetryProfile::vq1);
  CHECK(applied.camera.rate_hz == 30.0);
  const std::string e =
      host_error("bad_exposure.json",
                 R"({"format": "racetick.sim_host", "version": 1, "camera": {"exposure_samples": 100}})");
  CHECK(e.find("bad_exposure.json") != std::string::npos);
  CHECK(e.find("camera.exposure_samples") != std::string::npos);
}

TEST_CASE("the shipped wide-lens host renders through its lens and tells the library the same lens") {
  const SimHostConfig host = SimHostConfig::from_json(host_file("vq2_wide_lens.json"));
  SimConfig applied;
  apply_host_config(host, applied);
  const std::array<double, 5> lens{-0.25, 0.06, 0.0005, -0.0005, 0.0};
  CHECK(applied.camera.intrinsics.distortion == lens);
  CHECK(host.camera_told.camera().intrinsics.distortion == lens);  // camera_told inherits the true one
  CHECK(applied.camera.intrinsics.fx_px == 320.0);                 // the rest at the defaults
  CHECK(applied.telemetry == TelemetryProfile::vq2);
}
