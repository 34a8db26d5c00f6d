// TrajectoryPilot: falls back to the PidPilot without a map or a position, flies rate mode towards
// the next gate with a plan through the map, moves its target on when the estimate crosses the
// gate's plane (and not back), keeps its plan across APPROACH <-> TRANSIT, and its config: the
// shipped file equals the defaults, bad fields are named.
#include <Eigen/Geometry>
#include <cmath>
#include <optional>
#include <string>

#include "racetick/control/trajectory_pilot.hpp"
#include "support/catch.hpp"
#include "support/test_files.hpp"

using namespace racetick;

namespace {

TrackMap straight_track() {
  TrackMap t;
  t.name = "straight";
  t.start_p_world_ned_m = {0.0, 0.0, -2.0};
  for (int i = 0; i < 3; ++i) {
    TrackGate g;
    g.id = i;
    g.p_world_ned_m = {10.0 * (i + 1), 0.0, -2.0};
    t.gates.push_back(g);
  }
  return t;
}

struct TrajectoryRig {
  Telemetry telemetry;
  FusedGate gate;
  std::optional<GateCorners> corners;
  Camera camera = Camera::ai_grand_prix();
  Command last{0.22, 0.0, 0.0, 0.0, CommandMode::rate};
  int gates_passed = 0;

  TrajectoryRig() {
    telemetry.q_wb = Eigen::Quaterniond::Identity();
    telemetry.p_world_ned_m = Eigen::Vector3d(0.0, 0.0, -2.0);
    telemetry.v_world_ned_mps = Eigen::Vector3d::Zero();
    gate.valid = true;
    gate.p_body_gate_m = {10.0, 0.0, 0.0};
    gate.n_body_gate = {1.0, 0.0, 0.0};
  }
  Command run(TrajectoryPilot& pilot) {
    const DroneState drone = DroneState::from_telemetry(telemetry);
    return pilot.compute(ControlInput{telemetry, drone, gate, corners, camera, last, RaceState::approach,
                                      true, gates_passed, 1.0 / 30.0});
  }
};

std::string trajectory_error_of(const std::string& path) {
  try {
    (void)TrajectoryPilotConfig::from_json(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "<no error>";
}

}  // namespace

TEST_CASE("trajectory_pilot: without a map or a position it flies the PID pilot (angle mode)") {
  TrajectoryRig rig;
  TrajectoryPilot no_map(TrajectoryPilotConfig{}, std::nullopt, CommandLimits{});
  CHECK(rig.run(no_map).mode == CommandMode::angle);
  CHECK(no_map.debug().fallback);
  TrajectoryPilot pilot(TrajectoryPilotConfig{}, straight_track(), CommandLimits{});
  rig.telemetry.p_world_ned_m.reset();
  CHECK(rig.run(pilot).mode == CommandMode::angle);
  CHECK(pilot.fallback_ticks() == 1);
}

TEST_CASE("trajectory_pilot: at rest before a gate straight ahead it pitches nose down hard, in rate mode") {
  TrajectoryRig rig;
  TrajectoryPilot pilot(TrajectoryPilotConfig{}, straight_track(), CommandLimits{});
  const Command c = rig.run(pilot);
  CHECK(c.mode == CommandMode::rate);
  CHECK_FALSE(pilot.debug().fallback);
  CHECK(pilot.debug().target_gate == 0);
  // The plan accelerates north at (about) the plan's share of the thrust: nose down (negative pitch
  // rate), more than hover collective, no roll or yaw to speak of.
  CHECK(pilot.debug().a_ref_world_ned_mps2.x() > 10.0);
  CHECK(c.pitch < -0.5);
  CHECK(std::abs(c.roll) < 0.1);
  CHECK(std::abs(c.yaw) < 0.1);
  CHECK(c.throttle > 0.22);
  CHECK(pilot.debug().plan_time_s > 0.5);
  CHECK(pilot.debug().plan_time_s < 5.0);
}

TEST_CASE(
    "trajectory_pilot: crossing the target's plane moves the target on before the state machine counts") {
  TrajectoryRig rig;
  TrajectoryPilot pilot(TrajectoryPilotConfig{}, straight_track(), CommandLimits{});
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(9.8, 0.1, -2.0);
  rig.telemetry.v_world_ned_mps = Eigen::Vector3d(10.0, 0.0, 0.0);
  (void)rig.run(pilot);
  CHECK(pilot.debug().target_gate == 0);
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(10.2, 0.1, -2.0);
  (void)rig.run(pilot);
  CHECK(pilot.debug().target_gate == 1);
  rig.gates_passed = 1;  // the state machine catches up: still gate 1, not 2
  (void)rig.run(pilot);
  CHECK(pilot.debug().target_gate == 1);
  // Past the last gate (counted): no gate left, a finite level command.
  rig.gates_passed = 3;
  const Command c = rig.run(pilot);
  CHECK(std::isfinite(c.throttle));
  CHECK(pilot.debug().target_gate == 3);
}

TEST_CASE(
    "trajectory_pilot: a gate the state machine counts before its plane stays the target until it is "
    "crossed") {
  TrajectoryRig rig;
  TrajectoryPilot pilot(TrajectoryPilotConfig{}, straight_track(), CommandLimits{});
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(7.5, 0.3, -2.0);  // 2.5 m before gate 0 (x = 10)
  rig.telemetry.v_world_ned_mps = Eigen::Vector3d(9.0, 0.0, 0.0);
  (void)rig.run(pilot);
  CHECK(pilot.debug().target_gate == 0);
  rig.gates_passed = 1;  // the pass rule counts it (3 closing frames inside 2.5 m)
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(8.5, 0.3, -2.0);
  (void)rig.run(pilot);
  CHECK(pilot.debug().target_gate == 0);  // still before its plane: planning to gate 1 would cut its frame
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(10.3, 0.3, -2.0);
  (void)rig.run(pilot);
  CHECK(pilot.debug().target_gate == 1);  // crossed
  // A drone that turns back behind the crossed gate (a split-S reverses just after it) keeps flying
  // to the next one: the hold is over once the plane is crossed (before, it re-targeted gate 0 and
  // flew back through it from behind, the split_s RECOVER loop).
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(9.4, 0.3, -2.0);
  rig.telemetry.v_world_ned_mps = Eigen::Vector3d(-2.0, 0.0, 0.0);
  (void)rig.run(pilot);
  CHECK(pilot.debug().target_gate == 1);
  // Counted while passing beside the gate (outside its opening grown by 1 m): no hold.
  TrajectoryPilot beside(TrajectoryPilotConfig{}, straight_track(), CommandLimits{});
  rig.gates_passed = 1;
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(8.5, 2.5, -2.0);
  (void)rig.run(beside);
  CHECK(beside.debug().target_gate == 1);
}

TEST_CASE("trajectory_pilot: a state change keeps the plan when the pilot flew the frame before") {
  // APPROACH -> TRANSIT calls reset() between two consecutive frames: the plan is still current and
  // the next tick continues it (before, it replanned from the estimate, and that fresh plan could be
  // a second slower). After a gap (SEEK or RECOVER flew in between) it starts from the estimate.
  TrajectoryRig rig;
  TrajectoryPilot pilot(TrajectoryPilotConfig{}, straight_track(), CommandLimits{});
  rig.telemetry.t_s = 1.0;
  (void)rig.run(pilot);
  CHECK(pilot.debug().reanchored);  // the first plan starts from the estimate
  rig.telemetry.t_s += 1.0 / 30.0;
  (void)rig.run(pilot);
  CHECK_FALSE(pilot.debug().reanchored);
  pilot.reset();
  rig.telemetry.t_s += 1.0 / 30.0;
  (void)rig.run(pilot);
  CHECK_FALSE(pilot.debug().reanchored);
  CHECK(pilot.reanchors() == 1);
  pilot.reset();
  rig.telemetry.t_s += 0.5;  // 15 frames without the pilot
  (void)rig.run(pilot);
  CHECK(pilot.debug().reanchored);
  CHECK(pilot.reanchors() == 2);
}

TEST_CASE("trajectory_pilot: the struct defaults are the shipped config; bad fields are named") {
  const std::string shipped = std::string(RACETICK_DATA_DIR) + "/config/trajectory_pilot.json";
  const TrajectoryPilotConfig cfg = TrajectoryPilotConfig::from_json(shipped);
  INFO("file: " << cfg.to_json().dump() << "\ndefaults: " << TrajectoryPilotConfig{}.to_json().dump());
  CHECK(cfg.to_json() == TrajectoryPilotConfig{}.to_json());
  CHECK(TrajectoryPilotConfig::from_json(cfg.to_json(), "mem").to_json() == cfg.to_json());
  CHECK(trajectory_error_of(test::write_test_file("t1.json", R"({"plan": {"thrust_fraction": "max"}})")) ==
        std::string(RACETICK_TEST_OUTPUT_DIR) +
            "/t1.json: field 'plan.thrust_fraction': expected a number, got " + "string \"max\"");
  RACETICK_CHECK_CONTAINS(
      trajectory_error_of(test::write_test_file("t2.json", R"({"plan": {"thrust_fractio": 0.5}})")),
      "field 'plan.thrust_fractio': expected no such field");
  RACETICK_CHECK_CONTAINS(
      trajectory_error_of(test::write_test_file("t3.json", R"({"plan": {"thrust_fraction": 1.5}})")),
      "field 'plan.thrust_fraction': expected a number in [0.05, 1.0]");
  RACETICK_CHECK_CONTAINS(trajectory_error_of(test::write_test_file("t4.json", R"({"version": 2})")),
                          "field 'version': expected 1");
  RACETICK_CHECK_CONTAINS(
      trajectory_error_of(test::write_test_file("t5.json", R"({"plan": {"gate_margin_m": 0.8}})")),
      "plan.gate_margin_m");
  RACETICK_CHECK_CONTAINS(
      trajectory_error_of(test::write_test_file("t6.json", R"({"vehicle": {"drag_linear": [1, 2]}})")),
      "vehicle.drag_linear");
  // The excursion limit below the commanded tilt cap would RECOVER on every flip the pilot commands.
  RACETICK_CHECK_CONTAINS(
      trajectory_error_of(test::write_test_file(
          "t7.json", R"({"attitude": {"max_tilt_rad": 1.2, "excursion_tilt_rad": 1.0}})")),
      "field 'attitude.excursion_tilt_rad': expected a value >= attitude.max_tilt_rad, got 1.0");
}

TEST_CASE(
    "trajectory_pilot: the tilt-first attitude error turns the thrust axis first, the heading at its "
    "weight") {
  using detail::attitude_error;
  using detail::tilt_first_error;
  // Tilted 60 deg (pitch), the desired attitude the same thrust axis but 90 deg of heading away.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(1.05, Eigen::Vector3d::UnitY()).matrix();
  const Eigen::Matrix3d R_heading = Eigen::AngleAxisd(1.5708, R.col(2)) * R;  // same z axis
  const Eigen::Vector3d full = attitude_error(R_heading, R);
  const Eigen::Vector3d tilt_first = tilt_first_error(R_heading, R, 0.5);
  // A heading change about the body's own thrust axis is a body-z rotation either way, at the weight.
  CHECK(std::abs(full.z()) == Approx(1.5708).margin(1e-6));
  CHECK(tilt_first.head<2>().norm() == Approx(0.0).margin(1e-9));
  CHECK(std::abs(tilt_first.z()) == Approx(0.5 * 1.5708).margin(1e-6));
  // Weight 1 is the full SO(3) error.
  const Eigen::Matrix3d R_des = Eigen::AngleAxisd(-0.9, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()).matrix();
  CHECK((tilt_first_error(R_des, R, 1.0) - attitude_error(R_des, R)).norm() < 1e-12);
  // A tilt and a heading error together: the full error's axis leans off body z and swings the
  // thrust axis through other tilts on its way; the tilt-first error's tilt part is exactly the
  // shortest turn of the thrust axis (its xy in body axes, perpendicular to z).
  const Eigen::Vector3d e = tilt_first_error(R_des, R, 0.0);
  const Eigen::Vector3d z_des_body = R.transpose() * R_des.col(2);
  const double tilt_angle = std::acos(std::clamp(z_des_body.z(), -1.0, 1.0));
  CHECK(e.norm() == Approx(tilt_angle).margin(1e-9));
  CHECK(std::abs(e.z()) < 1e-9);
  // Rates -k e turn body z towards the desired z: d/dt z_body = (omega x z) in body axes.
  const Eigen::Vector3d z_rate = (-e).cross(Eigen::Vector3d::UnitZ());
  CHECK(z_rate.dot(z_des_body) > 0.0);
}
