#include "racetick/io/config_json.hpp"

#include <cstddef>
#include <string>

#include "racetick/control/pid_pilot.hpp"
#include "racetick/control/trajectory_pilot.hpp"
#include "racetick/log/run_files.hpp"
#include "racetick/runtime/race_tick.hpp"
#include "racetick/sim/host_config.hpp"
#include "racetick/sim/quadrotor.hpp"
#include "support/catch.hpp"

using namespace racetick;
using nlohmann::json;

namespace {

// Aggregate member count: the most initialisers T{...} accepts. The field tables must name as many.
struct AnyMember {
  template <class T>
  operator T() const;  // NOLINT(google-explicit-constructor): only used unevaluated
};
template <class T, class... A>
constexpr std::size_t member_count() {
  if constexpr (requires { T{A{}..., AnyMember{}}; }) {
    return member_count<T, A..., AnyMember>();
  } else {
    return sizeof...(A);
  }
}

/// Counts what a table names: a field or a group is one member; a section's fields are counted.
struct FieldCounter {
  static constexpr bool reads = false;
  std::size_t n = 0;
  template <class T, class... R>
  void field(const char*, T&, R&&...) {
    ++n;
  }
  template <class F>
  void section(const char*, F&& body) {
    body();
  }
  template <class S>
  void group(const char*, S&) {
    ++n;
  }
  void allow(const char*) {}
  void check(bool, const char*, const std::string&, double) {}
  void format(const char*, int) {}
};
template <class T>
std::size_t table_count() {
  FieldCounter c;
  T t{};
  fields(c, t);
  return c.n;
}

/// Every leaf of `changed` differs from `defaults` (a leaf absent from defaults counts as changed;
/// a matrix, whose last row of a rigid transform cannot change, counts as one leaf).
void check_all_changed(const json& changed, const json& defaults, const std::string& path = "") {
  if (changed.is_object()) {
    for (auto it = changed.begin(); it != changed.end(); ++it) {
      if (it.key() == "format" || it.key() == "version") continue;
      if (!defaults.is_object() || !defaults.contains(it.key())) continue;
      check_all_changed(it.value(), defaults[it.key()], path + "." + it.key());
    }
  } else if (changed.is_array() && defaults.is_array() && changed.size() == defaults.size() &&
             !(changed.size() > 0 && changed[0].is_array())) {
    for (std::size_t i = 0; i < changed.size(); ++i)
      check_all_changed(changed[i], defaults[i], path + "[" + std::to_string(i) + "]");
  } else {
    INFO("field " << path << " = " << changed.dump());
    CHECK(changed != defaults);
  }
}

RaceTickConfig changed_race_config() {
  RaceTickConfig c;
  c.camera.intrinsics = {800, 600, 401.0, 402.0, 399.5, 301.5, {0.01, -0.02, 0.001, 0.002, 0.003}};
  c.camera.T_body_cam = Camera::default_mount(35.0);
  c.camera.T_body_cam.translation() = Eigen::Vector3d(0.05, -0.01, 0.02);
  c.camera.rate_hz = 60.0;
  c.camera.rolling_readout_s = 0.012;
  c.gate = {1.2, 2.2, 0.3};
  RaceStateConfig& s = c.state;
  s = {7, 3.0, 0.2, 4, 0.25, 120, 1.3, 5, 15, 2, 50.0, 1.2, 0.3, 50.0, 0.7, 0.3, 1.7, 8};
  c.behaviours = {0.5, -0.07, 0.2, 0.07, 0.25, 5.0, 0.09};
  c.limits = {0.8, 3.5, 7.0, 7.5, 3.8, 0.01, 0.95, 0.5, 5.0, 11.0, 0.02, 0.3};
  TrackMap t;
  t.name = "test";
  t.laps = 2;
  t.start_p_world_ned_m = {1.0, 2.0, -1.0};
  t.start_yaw_rad = 0.25;
  TrackGate g;
  g.id = 3;
  g.p_world_ned_m = {10.0, 0.5, -2.0};
  g.yaw_rad = 0.5;
  g.pitch_rad = 0.125;
  g.roll_rad = -0.0625;
  t.gates.push_back(g);
  c.track_map = t;
  c.map_prior = {0.7, 0.08, false, false, 3.5};
  c.telemetry_velocity_sigma_mps = 0.4;
  return c;
}

}  // namespace

TEST_CASE("config tables name every member of their struct") {
  CHECK(table_count<RaceStateConfig>() == member_count<RaceStateConfig>());
  CHECK(table_count<StateBehaviourConfig>() == member_count<StateBehaviourConfig>());
  CHECK(table_count<CommandLimits>() == member_count<CommandLimits>());
  CHECK(table_count<MapPriorConfig>() == member_count<MapPriorConfig>());
  CHECK(table_count<GateModel>() == member_count<GateModel>());
  CHECK(table_count<CameraIntrinsics>() == member_count<CameraIntrinsics>());
  // Camera's table flattens its intrinsics into the same object.
  CHECK(table_count<Camera>() == member_count<Camera>() - 1 + member_count<CameraIntrinsics>());
  // RaceTickConfig: camera and gate live in meta.json's own "camera" and "gate".
  CHECK(table_count<RaceTickConfig>() == member_count<RaceTickConfig>() - 2);
  CHECK(table_count<PidGains>() == member_count<PidGains>());
  CHECK(table_count<PidPilotConfig>() == member_count<PidPilotConfig>());
  CHECK(table_count<TrajectoryPilotConfig>() == member_count<TrajectoryPilotConfig>());
  CHECK(table_count<TrajectoryVehicle>() == member_count<TrajectoryVehicle>());
  CHECK(table_count<sim::QuadConfig>() == member_count<sim::QuadConfig>());
  CHECK(table_count<sim::HostCamera>() == member_count<sim::HostCamera>());
  CHECK(table_count<sim::HostTelemetry>() == member_count<sim::HostTelemetry>());
  CHECK(table_count<sim::HostTransport>() == member_count<sim::HostTransport>());
  CHECK(table_count<sim::MapError>() == member_count<sim::MapError>());
  CHECK(table_count<sim::SimHostConfig>() == member_count<sim::SimHostConfig>());
  // ImuConfig's attitude noise is read from a sim config's "telemetry" section.
  CHECK(table_count<sim::ImuConfig>() == member_count<sim::ImuConfig>() - 1);
  CHECK(member_count<MapPriorConfig>() == 5);  // the counter itself counts
}

TEST_CASE("RaceTickConfig round-trips every field through meta.json") {
  const RaceTickConfig c = changed_race_config();
  RunMeta m;
  m.camera = c.camera;
  m.gate = c.gate;
  m.configuration = race_config_to_json(c);
  const json meta = json::parse(meta_to_json(m, json::object()).dump());
  check_all_changed(meta["configuration"], race_config_to_json(RaceTickConfig{}));
  check_all_changed(meta["camera"], camera_to_json(Camera{}));
  check_all_changed(meta["gate"], gate_to_json(GateModel{}));
  CHECK(meta["configuration"]["map_prior"]["reseed_on_seek"] == false);

  const RaceTickConfig back = race_config_from_meta(meta);
  CHECK(race_config_to_json(back) == race_config_to_json(c));
  CHECK(camera_to_json(back.camera) == camera_to_json(c.camera));
  CHECK(gate_to_json(back.gate) == gate_to_json(c.gate));
  // Memberwise, for the ones that drifted once and the composite ones.
  CHECK_FALSE(back.map_prior.reseed_on_seek);
  CHECK_FALSE(back.map_prior.seed_first_gate);
  CHECK(back.map_prior.vision_gate_sigmas == 3.5);
  CHECK(back.state.recover_min_frames == 8);
  CHECK(back.limits.max_dt_s == 0.3);
  CHECK(back.camera.intrinsics.distortion[4] == 0.003);
  CHECK(back.camera.T_body_cam.matrix() == c.camera.T_body_cam.matrix());
  REQUIRE(back.track_map);
  REQUIRE(back.track_map->gates.size() == 1);
  CHECK(back.track_map->gates[0].roll_rad == Approx(-0.0625).margin(1e-15));
  CHECK(back.track_map->laps == 2);

  // A host's own keys in "configuration" are skipped; a mistyped field is named.
  json extended = meta;
  extended["configuration"]["controller"] = "pid";
  CHECK(race_config_to_json(race_config_from_meta(extended)) == race_config_to_json(c));
  extended["configuration"]["state"]["commit_frames"] = "three";
  try {
    (void)race_config_from_meta(extended);
    FAIL("expected a throw");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()) ==
          "meta.json: field 'configuration.state.commit_frames': expected an integer, got string \"three\"");
  }
  extended = meta;
  extended["configuration"]["track_map"]["gates"][0]["position_ned_m"][1] = nullptr;
  try {
    (void)race_config_from_meta(extended);
    FAIL("expected a throw");
  } catch (const std::runtime_error& e) {
    CHECK(
        std::string(e.what()) ==
        "meta.json: field 'configuration.track_map.gates[0].position_ned_m[1]': expected a number, got null");
  }
}

TEST_CASE("PidPilotConfig round-trips every field through its file layout") {
  PidPilotConfig c;
  c.hover_throttle = 0.5;
  c.max_compensated_tilt_rad = 0.9;
  c.far_distance_m = 15.0;
  c.near_distance_m = 3.5;
  c.far_speed_mps = 10.0;
  c.near_speed_mps = 4.5;
  c.min_turn_speed_scale = 0.35;
  c.speed_ff_pitch_per_mps = 0.025;
  c.lookahead_min_m = 2.5;
  c.lookahead_gain = 0.6;
  c.max_carrot_m = 9.0;
  c.max_axis_elevation_rad = 0.3;
  c.low_offset_m = 0.3;
  c.low_fade_m = 6.0;
  c.lateral_velocity_gain = 0.35;
  c.max_lateral_velocity_mps = 4.5;
  c.vertical_position_gain = 1.6;
  c.max_climb_mps = 3.5;
  c.max_descent_mps = 2.0;
  c.transit_yaw_scale = 0.25;
  c.transit_pitch_min = -0.4;
  c.transit_pitch_max = 0.06;
  int k = 0;
  for (PidGains* g : {&c.speed, &c.yaw, &c.lateral, &c.vertical}) {
    const double d = 0.01 * ++k;
    *g = {g->kp + d,      g->ki + d,      g->kd + d,      g->kff + d,     g->d_cutoff_hz + d,
          g->i_limit + d, g->out_min - d, g->out_max + d, g->max_dt_s + d};
  }
  const json j = c.to_json();
  check_all_changed(j, PidPilotConfig{}.to_json());
  CHECK(j["format"] == "racetick.pid_pilot");
  const PidPilotConfig back = PidPilotConfig::from_json(json::parse(j.dump()), "mem.json");
  CHECK(back.to_json() == j);
  CHECK(back.speed_ff_pitch_per_mps == 0.025);
  CHECK(back.vertical.max_dt_s == c.vertical.max_dt_s);
}

TEST_CASE("QuadConfig round-trips every field; a rule between fields names the field") {
  sim::QuadConfig p;
  p.mass_kg = 0.8;
  p.inertia_diag_kgm2 = {2.6e-3, 2.2e-3, 4.4e-3};
  p.arm_length_m = 0.12;
  p.thrust_coefficient = 1.0e-6;
  p.torque_to_thrust_m = 0.017;
  p.motor_omega_min_radps = 160.0;
  p.motor_omega_max_radps = 3100.0;
  p.motor_time_constant_s = 0.03;
  p.drag_linear = {0.09, 0.09, 0.13};
  p.drag_cubic = {1.6e-3, 1.6e-3, 2.1e-3};
  p.collision_radius_m = 0.13;
  p.max_substep_s = 0.002;
  const json j = config_to_json(p);
  check_all_changed(j, config_to_json(sim::QuadConfig{}));
  const sim::QuadConfig back = sim::QuadConfig::from_json(json::parse(j.dump()), "quad.json");
  CHECK(config_to_json(back) == j);
  CHECK(back.drag_cubic == p.drag_cubic);

  json slow = j;
  slow["motor_omega_min_radps"] = 5000.0;
  slow["motor_omega_max_radps"] = 4000.0;
  try {
    (void)sim::QuadConfig::from_json(slow, "quad.json");
    FAIL("expected a throw");
  } catch (const std::runtime_error& e) {
    CHECK(
        std::string(e.what()) ==
        "quad.json: field 'motor_omega_min_radps': expected a value below motor_omega_max_radps, got 5000.0");
  }
  json bad = j;
  bad["drag_linear"][2] = -1.0;
  try {
    (void)sim::QuadConfig::from_json(bad, "quad.json");
    FAIL("expected a throw");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()) ==
          "quad.json: field 'drag_linear[2]': expected a number in [0.0, 100.0], got number -1.0");
  }
}
