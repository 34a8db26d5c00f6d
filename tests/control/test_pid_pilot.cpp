// PidPilot: sign conventions (FRD), saturation, guards, TRANSIT behaviour, invalid estimate, config.
#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <string>

#include "racetick/control/pid_pilot.hpp"
#include "support/catch.hpp"
#include "support/test_files.hpp"

using namespace racetick;

namespace {

struct PilotRig {
  Telemetry telemetry;
  FusedGate gate;
  std::optional<GateCorners> corners;
  Camera camera = Camera::ai_grand_prix();
  Command last{0.45, 0.0, -0.2, 0.0, CommandMode::angle};
  RaceState state = RaceState::approach;
  double dt = 1.0 / 30.0;

  PilotRig() {
    gate.valid = true;
    gate.p_body_gate_m = {10.0, 0.0, 0.0};
    gate.n_body_gate = {1.0, 0.0, 0.0};
    telemetry.v_world_ned_mps = Eigen::Vector3d(3.0, 0.0, 0.0);
  }
  Command run(PidPilot& pilot) {
    const DroneState drone = DroneState::from_telemetry(telemetry);
    return pilot.compute(ControlInput{telemetry, drone, gate, corners, camera, last, state, true, 0, dt});
  }
};

std::string error_of(const std::string& path) {
  try {
    (void)PidPilotConfig::from_json(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "<no error>";
}

}  // namespace

TEST_CASE("pid_pilot: gate to the right gives +yaw (nose right) and +roll (right side down)") {
  PilotRig rig;
  rig.gate.p_body_gate_m = {8.0, 3.0, 0.0};
  PidPilot pilot;
  const Command c = rig.run(pilot);
  CHECK(c.mode == CommandMode::angle);
  CHECK(c.yaw > 0.1);
  CHECK(c.roll > 0.05);
  rig.gate.p_body_gate_m = {8.0, -3.0, 0.0};
  PidPilot left;
  const Command l = rig.run(left);
  CHECK(l.yaw < -0.1);
  CHECK(l.roll < -0.05);
}

TEST_CASE("pid_pilot: gate above gives more than hover throttle, gate below less") {
  PilotRig rig;
  PidPilot pilot;
  rig.gate.p_body_gate_m = {8.0, 0.0, -2.0};  // FRD: z up is negative
  const double up = rig.run(pilot).throttle;
  CHECK(up > pilot.config().hover_throttle + 0.05);
  PidPilot other;
  rig.gate.p_body_gate_m = {8.0, 0.0, 2.0};
  const double down = rig.run(other).throttle;
  CHECK(down < other.config().hover_throttle - 0.05);
}

TEST_CASE("pid_pilot: a far gate pitches nose down, harder than a near one, then too fast brakes") {
  PilotRig rig;
  rig.telemetry.v_world_ned_mps = Eigen::Vector3d::Zero();
  PidPilot far_pilot;
  rig.gate.p_body_gate_m = {20.0, 0.0, 0.0};
  const double far_pitch = rig.run(far_pilot).pitch;
  CHECK(far_pitch < -0.1);
  PidPilot near_pilot;
  rig.gate.p_body_gate_m = {4.0, 0.0, 0.0};
  const double near_pitch = rig.run(near_pilot).pitch;
  CHECK(near_pitch < 0.0);
  CHECK(far_pitch < near_pitch);
  PidPilot brake;
  rig.telemetry.v_world_ned_mps = Eigen::Vector3d(15.0, 0.0, 0.0);
  CHECK(rig.run(brake).pitch > 0.0);
}

TEST_CASE("pid_pilot: errors are measured in the level heading frame, not the tilted body frame") {
  // Nose down 30 deg, gate level ahead at 10 m: in the body frame the gate looks above the nose,
  // but it is at the drone's height: throttle must be about hover / cos(tilt), not a climb.
  PilotRig rig;
  const double pitch = -30.0 * 3.14159265358979 / 180.0;
  rig.telemetry.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()));
  const Eigen::Vector3d p_world(10.0, 0.0, 0.0);
  rig.gate.p_body_gate_m = rig.telemetry.q_wb->inverse() * p_world;
  rig.gate.n_body_gate = rig.telemetry.q_wb->inverse() * Eigen::Vector3d::UnitX();
  rig.telemetry.v_world_ned_mps = Eigen::Vector3d(4.0, 0.0, 0.0);
  PidPilotConfig cfg;
  cfg.low_offset_m = 0.0;  // aim exactly at the centre for this check
  PidPilot pilot(cfg);
  const Command c = rig.run(pilot);
  CHECK(pilot.debug().vertical_error_m == Approx(0.0).margin(1e-9));
  CHECK(c.throttle == Approx(pilot.config().hover_throttle / std::cos(pitch)).epsilon(1e-6));
  CHECK(std::abs(c.yaw) < 1e-9);
}

TEST_CASE("pid_pilot: the aim point pursues the gate's through-axis at range, the centre close in") {
  PilotRig rig;
  // Gate 10 m ahead, 0 lateral, but its axis is rotated 45 deg: the approach should line up.
  rig.gate.p_body_gate_m = {10.0, 0.0, 0.0};
  rig.gate.n_body_gate = Eigen::Vector3d(1.0, 1.0, 0.0).normalized();
  PidPilot pilot;
  const Command c = rig.run(pilot);
  CHECK(pilot.debug().aim_heading_m.y() < -1.0);  // aim before the gate on its axis: to the left
  CHECK(pilot.debug().aim_heading_m.z() > 0.3);   // and a little low, to keep the gate in view
  CHECK(c.roll < 0.0);                            // the velocity heads for the aim: roll left
  CHECK(std::abs(c.yaw) < 1e-9);                  // the nose (camera) stays on the gate centre
  // A flipped through-axis (pointing at the drone) gives the same aim point.
  rig.gate.n_body_gate = -rig.gate.n_body_gate;
  PidPilot flipped;
  rig.run(flipped);
  CHECK(flipped.debug().aim_heading_m.isApprox(pilot.debug().aim_heading_m));
  // Close in, the aim is the gate centre.
  rig.gate.p_body_gate_m = {2.0, 0.0, 0.0};
  PidPilot close;
  rig.run(close);
  const double low = close.config().low_offset_m * 2.0 / close.config().low_fade_m;
  CHECK(close.debug().aim_heading_m.isApprox(Eigen::Vector3d(2.0, 0.0, low)));
}

// A wrong fix can tilt the estimated normal by 10-15 deg; the aim sits up to max_carrot_m back along
// it, so the tilt alone would move the aim metres up or down (circuit, vq2 look, VQ1 telemetry, seed 5:
// after one wrong fix the throttle fell to 0.02 and the drone sank 1.4 m into the ground; with the
// axis's elevation limited it flies). The default limit is 0.1 rad; 0 takes the axis level.
TEST_CASE("pid_pilot: a tilted normal estimate moves the aim's height only within the elevation limit") {
  PilotRig rig;
  rig.gate.p_body_gate_m = {12.0, 0.0, -0.5};
  const double tilt = 15.0 * std::numbers::pi / 180.0;
  PidPilotConfig level_axis, free_axis;
  level_axis.max_axis_elevation_rad = 0.0;
  free_axis.max_axis_elevation_rad = std::numbers::pi / 2.0;
  PidPilot level, limited, levelled(level_axis), tilted(free_axis);
  rig.run(level);
  rig.gate.n_body_gate = Eigen::Vector3d(std::cos(tilt), 0.0, std::sin(tilt));  // the axis dips 15 deg
  const Command c_limited = rig.run(limited);
  rig.run(levelled);
  const Command c_tilted = rig.run(tilted);
  const auto raised_m = [&](const PidPilot& p) {
    return level.debug().aim_heading_m.z() - p.debug().aim_heading_m.z();
  };
  CHECK(levelled.debug().aim_heading_m.isApprox(level.debug().aim_heading_m, 1e-9));
  // The carrot is 5.73 m back along the axis as estimated (tau = -11.46 m, lookahead half of it): the
  // aim 1.48 m higher, a climb the gate does not need; limited to 0.1 rad, 5.95 m back, 0.59 m.
  CHECK(raised_m(tilted) == Approx(5.73 * std::sin(tilt)).margin(0.02));
  CHECK(raised_m(limited) == Approx(5.945 * std::sin(0.1)).margin(0.02));
  CHECK(c_tilted.throttle > c_limited.throttle + 0.01);
}

TEST_CASE("pid_pilot: extreme errors saturate inside the configured loop limits") {
  PilotRig rig;
  PidPilot pilot;
  const auto& cfg = pilot.config();
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(1e4, 1e4, -1e4), Eigen::Vector3d(0.1, -1e4, 1e4), Eigen::Vector3d(-50.0, 0.0, 0.0)}) {
    rig.gate.p_body_gate_m = p;
    for (int i = 0; i < 50; ++i) {
      const Command c = rig.run(pilot);
      REQUIRE(std::isfinite(c.throttle));
      CHECK(std::abs(c.yaw) <= 1.0);
      CHECK(c.roll <= cfg.lateral.out_max);
      CHECK(c.roll >= cfg.lateral.out_min);
      CHECK(c.pitch >= -(cfg.speed.out_max + cfg.speed_ff_pitch_per_mps * cfg.far_speed_mps) - 1e-9);
      CHECK(c.throttle <=
            (cfg.hover_throttle + cfg.vertical.out_max) / std::cos(cfg.max_compensated_tilt_rad) + 1e-9);
    }
  }
}

TEST_CASE("pid_pilot: non-finite estimate coasts level, then non-finite velocity or dt stays finite") {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  PilotRig rig;
  PidPilot pilot;
  rig.gate.p_body_gate_m = {nan, 1.0, 0.0};
  Command c = rig.run(pilot);
  CHECK(pilot.debug().coasting);
  CHECK(pilot.non_finite_estimates() == 1);
  CHECK(c.roll == 0.0);
  CHECK(c.pitch == 0.0);
  CHECK(c.yaw == 0.0);
  rig.gate.p_body_gate_m = {8.0, 1.0, 0.5};
  rig.telemetry.v_world_ned_mps = Eigen::Vector3d(nan, 0.0, 0.0);
  rig.dt = nan;
  c = rig.run(pilot);
  CHECK(std::isfinite(c.throttle + c.roll + c.pitch + c.yaw));
  rig.dt = 0.0;
  c = rig.run(pilot);
  CHECK(std::isfinite(c.throttle + c.roll + c.pitch + c.yaw));
  rig.telemetry.q_wb = Eigen::Quaterniond(nan, nan, nan, nan);
  c = rig.run(pilot);
  CHECK(std::isfinite(c.throttle + c.roll + c.pitch + c.yaw));
}

TEST_CASE("pid_pilot: invalid estimate coasts level at hover throttle, tilt-compensated") {
  PilotRig rig;
  rig.gate.valid = false;
  rig.telemetry.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  PidPilot pilot;
  const Command c = rig.run(pilot);
  CHECK(c.throttle == Approx(pilot.config().hover_throttle / std::cos(0.3)));
  CHECK(c.roll == 0.0);
  CHECK(c.pitch == 0.0);
  CHECK(c.yaw == 0.0);
  CHECK(pilot.debug().coasting);
}

TEST_CASE("pid_pilot: TRANSIT holds the entry pitch and turns the yaw gain down") {
  PilotRig rig;
  rig.gate.p_body_gate_m = {2.0, 0.5, 0.0};
  PidPilot approach;
  const Command a = rig.run(approach);
  rig.state = RaceState::transit;
  rig.last = Command{0.5, 0.0, -0.3, 0.0, CommandMode::angle};
  PidPilot transit;
  const Command t1 = rig.run(transit);
  CHECK(t1.pitch == Approx(-0.3));
  CHECK(std::abs(t1.yaw) < std::abs(a.yaw) * 0.5);
  CHECK(t1.yaw > 0.0);
  // Pitch stays held whatever the next last_command or the speed says.
  rig.last.pitch = 0.4;
  rig.telemetry.v_world_ned_mps = Eigen::Vector3d(20.0, 0.0, 0.0);
  CHECK(rig.run(transit).pitch == Approx(-0.3));
  // reset() (state change) releases the hold; an out-of-range entry pitch is clamped.
  transit.reset();
  rig.last.pitch = -0.9;
  CHECK(rig.run(transit).pitch == Approx(transit.config().transit_pitch_min));
}

TEST_CASE("pid_pilot: the struct defaults are the shipped config, field for field") {
  // The unit tests here build the pilot from the defaults; race_sim and the race tests load the file.
  const PidPilotConfig shipped =
      PidPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json");
  const nlohmann::json from_file = shipped.to_json();
  const nlohmann::json from_defaults = PidPilotConfig{}.to_json();
  INFO("file: " << from_file.dump() << "\ndefaults: " << from_defaults.dump());
  CHECK(from_file == from_defaults);
}

TEST_CASE("pid_pilot: shipped config loads, then a bad field is named in the error") {
  const std::string shipped = std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json";
  const PidPilotConfig cfg = PidPilotConfig::from_json(shipped);
  CHECK(cfg.far_speed_mps > cfg.near_speed_mps);
  // Round trip through to_json.
  const PidPilotConfig back = PidPilotConfig::from_json(cfg.to_json(), "mem");
  CHECK(back.yaw.kp == cfg.yaw.kp);
  CHECK(back.vertical.kd == cfg.vertical.kd);

  CHECK(error_of(test::write_test_file("p1.json", R"({"pid": {"yaw": {"kp": "fast"}}})")) ==
        std::string(RACETICK_TEST_OUTPUT_DIR) + "/p1.json: field 'pid.yaw.kp': expected a number, got " +
            "string \"fast\"");
  RACETICK_CHECK_CONTAINS(error_of(test::write_test_file("p2.json", R"({"pid": {"yaw": {"kpp": 1.0}}})")),
                          "field 'pid.yaw.kpp': expected no such field");
  RACETICK_CHECK_CONTAINS(error_of(test::write_test_file("p3.json", R"({"hover_throttle": 1.5})")),
                          "field 'hover_throttle': expected a number in [0.05, 0.95]");
  RACETICK_CHECK_CONTAINS(error_of(test::write_test_file("p4.json", R"({"version": 2})")),
                          "field 'version': expected 1");
  RACETICK_CHECK_CONTAINS(
      error_of(test::write_test_file("p5.json", R"({"speed_schedule": {"far_distance_m": 1.0}})")),
      "speed_schedule.far_distance_m");
  RACETICK_CHECK_CONTAINS(error_of(test::write_test_file("p6.json", "{ not json")),
                          "p6.json: not valid JSON");
  RACETICK_CHECK_CONTAINS(error_of(std::string(RACETICK_TEST_OUTPUT_DIR) + "/missing.json"),
                          "missing.json: cannot open file");
}
