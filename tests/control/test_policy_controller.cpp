// ObservationBuilder layout and PolicyController: rate-mode output inside the limits, fallbacks.
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <string>

#include "racetick/control/map_gate_target.hpp"
#include "racetick/control/policy/policy_controller.hpp"
#include "racetick/core/command_guard.hpp"
#include "support/catch.hpp"

using namespace racetick;
using nlohmann::json;

namespace {

struct PolicyRig {
  Telemetry telemetry;
  FusedGate gate;
  std::optional<GateCorners> corners;
  Camera camera = Camera::ai_grand_prix();
  Command last{0.5, 0.1, -0.2, 0.3, CommandMode::rate};
  RaceState state = RaceState::approach;
  bool detected = true;
  DroneState drone;  // refreshed from the telemetry by input()
  ControlInput input() {
    drone = DroneState::from_telemetry(telemetry);
    return ControlInput{telemetry, drone, gate, corners, camera, last, state, detected, 0, 1.0 / 30};
  }
};

/// A random 2-layer policy for layout v1 (or v2 with `size` obs::size_v2).
MlpWeights random_policy_weights(std::mt19937& rng, double scale, std::size_t size = obs::size) {
  std::normal_distribution<double> n(0.0, scale);
  MlpWeights w;
  w.observation_layout = size == obs::size ? obs::layout_name : obs::layout_v2_name;
  w.observation_size = static_cast<int>(size);
  w.obs_mean = Eigen::VectorXd::Zero(w.observation_size);
  w.obs_var = Eigen::VectorXd::Ones(w.observation_size);
  const int sizes[] = {w.observation_size, 32, 4};
  for (int l = 0; l < 2; ++l) {
    MlpWeights::Layer layer;
    layer.weight = Eigen::MatrixXd::NullaryExpr(sizes[l + 1], sizes[l], [&]() { return n(rng); });
    layer.bias = Eigen::VectorXd::NullaryExpr(sizes[l + 1], [&]() { return n(rng); });
    layer.activation = l == 0 ? Activation::relu : Activation::identity;
    w.layers.push_back(layer);
  }
  return w;
}

}  // namespace

TEST_CASE("observation: layout indices match the documented blocks and the values land in them") {
  std::size_t next = 0;
  for (const auto& b : obs::blocks) {
    CHECK(b.offset == next);
    next = b.offset + b.length;
    if (std::string(b.name) == "state_one_hot") CHECK(next == obs::size);  // v1 ends here
  }
  CHECK(next == obs::size_v2);

  PolicyRig rig;
  rig.gate.valid = true;
  rig.gate.p_body_gate_m = {5.0, -1.0, 0.5};
  rig.gate.n_body_gate = {-1.0, 0.0, 0.0};  // pointing at the drone: the builder flips it
  rig.gate.v_body_mps = {3.0, 0.0, 0.0};
  rig.telemetry.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));  // rolled right
  rig.telemetry.omega_frd_radps = {1.0, 2.0, 3.0};
  // Corners of a gate straight ahead of the camera's optical axis: bearings equal the axis in body.
  GateCorners c;
  c.visible = {true, true, false, true};
  for (auto& px : c.px) px = Eigen::Vector2d(320.0, 180.0);
  rig.corners = c;
  rig.state = RaceState::transit;

  ObservationBuilder b;
  const obs::Vector& o = b.build(rig.input());
  CHECK(o[obs::gate_position + 0] == Approx(0.5));
  CHECK(o[obs::gate_position + 1] == Approx(-0.1));
  CHECK(o[obs::gate_axis + 0] == Approx(1.0));
  CHECK(o[obs::gate_valid] == 1.0);
  CHECK(o[obs::velocity + 0] == Approx(0.3));
  const Eigen::Vector3d axis = rig.camera.T_body_cam.linear() * Eigen::Vector3d::UnitZ();
  CHECK(o[obs::corner_bearings + 0] == Approx(axis.x()));
  CHECK(o[obs::corner_bearings + 2] == Approx(axis.z()));
  CHECK(o[obs::corner_bearings + 6] == 0.0);  // BR not visible
  CHECK(o[obs::corner_bearings + 9] == Approx(axis.x()));
  CHECK(o[obs::detected] == 1.0);
  // Rolled right by 0.3: gravity in body has +y component sin(0.3).
  CHECK(o[obs::gravity + 1] == Approx(std::sin(0.3)));
  CHECK(o[obs::gravity + 2] == Approx(std::cos(0.3)));
  CHECK(o[obs::omega + 2] == Approx(0.3));
  CHECK(o[obs::accel + 2] == Approx(-1.0));
  CHECK(o[obs::last_action + 3] == Approx(0.3));
  for (std::size_t s = 0; s < race_state_count; ++s) {
    CHECK(o[obs::state_one_hot + s] == (s == static_cast<std::size_t>(RaceState::transit) ? 1.0 : 0.0));
  }
}

TEST_CASE("observation: non-finite inputs become zero and are counted, then invalid gate zeroes its block") {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  PolicyRig rig;
  rig.gate.valid = false;
  rig.gate.p_body_gate_m = {5.0, 0.0, 0.0};
  rig.telemetry.omega_frd_radps = {nan, 0.0, 0.0};
  rig.last.yaw = std::numeric_limits<double>::infinity();
  ObservationBuilder b;
  const obs::Vector& o = b.build(rig.input());
  for (double v : o) CHECK(std::isfinite(v));
  CHECK(o[obs::gate_position] == 0.0);
  CHECK(o[obs::gate_valid] == 0.0);
  CHECK(b.non_finite_inputs() == 2);
}

TEST_CASE("undistort_normalised inverts Camera::project with distortion") {
  Camera cam = Camera::ai_grand_prix();
  cam.intrinsics.distortion = {-0.2, 0.05, 0.001, -0.001, 0.0};
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0.5, -0.3, 2.0), Eigen::Vector3d(-1.0, 0.4, 3.0)}) {
    const Eigen::Vector2d xn = undistort_normalised(cam, cam.project(p));
    CHECK(xn.x() == Approx(p.x() / p.z()).margin(1e-6));
    CHECK(xn.y() == Approx(p.y() / p.z()).margin(1e-6));
  }
}

TEST_CASE("policy_controller: rate-mode output stays inside the command limits under fuzz") {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  CommandGuard guard;
  for (int k = 0; k < 10; ++k) {
    PolicyController pc(MlpPolicy(random_policy_weights(rng, k < 5 ? 1.0 : 1e8)));
    PolicyRig rig;
    rig.gate.valid = true;
    for (int t = 0; t < 200; ++t) {
      const double big = t % 3 == 0 ? 1e12 : 10.0;
      rig.gate.p_body_gate_m = Eigen::Vector3d(u(rng), u(rng), u(rng)) * big;
      rig.gate.n_body_gate = Eigen::Vector3d(u(rng), u(rng), u(rng));
      rig.telemetry.omega_frd_radps = Eigen::Vector3d(u(rng), u(rng), u(rng)) * big;
      rig.telemetry.accel_frd_mps2 = Eigen::Vector3d(u(rng), u(rng), u(rng)) * big;
      rig.telemetry.q_wb = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng));
      const Command c = pc.compute(rig.input());
      CHECK(c.mode == CommandMode::rate);
      CHECK(c.throttle >= 0.0);
      CHECK(c.throttle <= 1.0);
      CHECK(std::abs(c.roll) <= 1.0);
      CHECK(std::abs(c.pitch) <= 1.0);
      CHECK(std::abs(c.yaw) <= 1.0);
      // The guard has nothing to clamp: the policy already respects the limits.
      const auto clamped_before = guard.stats().clamped;
      (void)guard.apply(c, 1.0 / 30);
      CHECK(guard.stats().clamped == clamped_before);
    }
  }
}

TEST_CASE("policy_controller: invalid estimate gives the level-off fallback in rate mode") {
  std::mt19937 rng(1);
  PolicyController pc(MlpPolicy(random_policy_weights(rng, 1.0)));
  PolicyRig rig;
  rig.gate.valid = false;
  rig.telemetry.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()));  // rolled right
  const Command c = pc.compute(rig.input());
  CHECK(c.mode == CommandMode::rate);
  CHECK(c.roll < 0.0);  // roll back left
  CHECK(c.yaw == 0.0);
  CHECK(c.throttle == Approx(0.45 / std::cos(0.2)));
  CHECK(pc.fallbacks() == 1);
}

TEST_CASE("policy_controller: a non-finite network output falls back to the level-off command") {
  std::mt19937 rng(2);
  MlpWeights w = random_policy_weights(rng, 1.0);
  w.layers.back().bias[2] = std::numeric_limits<double>::infinity();
  w.layers.back().weight(2, 0) = std::numeric_limits<double>::infinity();  // inf * 0 -> NaN
  PolicyController pc{MlpPolicy(w)};
  PolicyRig rig;
  rig.gate.valid = true;
  rig.gate.p_body_gate_m = {5.0, 0.0, 0.0};
  const Command c = pc.compute(rig.input());
  CHECK(c.mode == CommandMode::rate);
  CHECK(std::isfinite(c.pitch));
  CHECK(pc.non_finite_outputs() == 1);
}

TEST_CASE("policy_controller: a policy for another observation layout is refused at construction") {
  std::mt19937 rng(3);
  MlpWeights w = random_policy_weights(rng, 1.0);
  w.observation_layout = "someone.else.v3";
  CHECK_THROWS_WITH(PolicyController(MlpPolicy(w)),
                    "PolicyController: the policy's observation.layout is \"someone.else.v3\", expected "
                    "\"racetick.obs.v1\" or \"racetick.obs.v2\"");
  MlpWeights v2 = random_policy_weights(rng, 1.0);  // 42 inputs
  v2.observation_layout = "racetick.obs.v2";
  CHECK_THROWS_WITH(PolicyController(MlpPolicy(v2)),
                    "PolicyController: the policy's observation.size is 42, expected 49 (racetick.obs.v2)");
}

namespace {

TrackMap two_gate_track() {
  TrackMap t;
  t.name = "two";
  t.start_p_world_ned_m = {0.0, 0.0, -2.0};
  for (int i = 0; i < 2; ++i) {
    TrackGate g;
    g.id = i;
    g.p_world_ned_m = {10.0 * (i + 1), 3.0 * i, -2.0};
    t.gates.push_back(g);
  }
  return t;
}

}  // namespace

TEST_CASE("policy_controller: a map-source policy needs the map, and is refused without it") {
  std::mt19937 rng(4);
  MlpWeights w = random_policy_weights(rng, 1.0);
  w.observation_gate_source = "map";
  CHECK_THROWS_WITH(PolicyController(MlpPolicy(w)),
                    "PolicyController: the policy's observation.gate_source is \"map\": it needs the track "
                    "map (race_sim: without --no-map)");
  const PolicyController pc(MlpPolicy(w), {}, two_gate_track());
  CHECK(pc.map_gate_source());
}

TEST_CASE(
    "policy_controller: a map-source policy observes the map's target gate from the estimate, not the "
    "fused gate, and no corners") {
  std::mt19937 rng(5);
  MlpWeights w = random_policy_weights(rng, 1.0);
  w.observation_gate_source = "map";
  PolicyController pc(MlpPolicy(w), {}, two_gate_track());
  PolicyRig rig;
  rig.telemetry.q_wb = Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()));  // yawed right
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(4.0, 1.0, -2.5);
  rig.telemetry.v_world_ned_mps = Eigen::Vector3d(3.0, 0.0, 0.0);
  rig.gate.valid = true;
  rig.gate.p_body_gate_m = {30.0, -7.0, 2.0};  // perception's (wrong) gate: not what the policy sees
  GateCorners c;
  c.visible = {true, true, true, true};
  rig.corners = c;
  (void)pc.compute(rig.input());
  const obs::Vector& o = pc.observation_builder().observation();
  const Eigen::Matrix3d R_bw = rig.telemetry.q_wb->toRotationMatrix().transpose();
  const Eigen::Vector3d p = R_bw * (Eigen::Vector3d(10.0, 0.0, -2.0) - Eigen::Vector3d(4.0, 1.0, -2.5));
  const Eigen::Vector3d v = R_bw * Eigen::Vector3d(3.0, 0.0, 0.0);
  for (int k = 0; k < 3; ++k) {
    const auto i = static_cast<std::size_t>(k);
    CHECK(o[obs::gate_position + i] == Approx(p[k] / obs::position_scale_m).margin(1e-12));
    CHECK(o[obs::gate_axis + i] == Approx(R_bw(k, 0)).margin(1e-12));  // gate 0 faces +x (north)
    CHECK(o[obs::velocity + i] == Approx(v[k] / obs::velocity_scale_mps).margin(1e-12));
  }
  CHECK(o[obs::gate_valid] == 1.0);
  CHECK(o[obs::detected] == 0.0);
  for (std::size_t i = 0; i < 12; ++i) CHECK(o[obs::corner_bearings + i] == 0.0);
  CHECK(o[obs::next_gate_valid] == 0.0);  // a v1 policy: no gate after the target
  CHECK(pc.map_target() == 0);
  // Across gate 0's plane before the state machine counts it: the target moves on to gate 1.
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(10.3, 0.2, -2.0);
  (void)pc.compute(rig.input());
  CHECK(pc.map_target() == 1);
  // No position estimate (VQ1 telemetry without position): the fused gate, counted.
  rig.telemetry.p_world_ned_m.reset();
  (void)pc.compute(rig.input());
  CHECK(pc.map_fallbacks() == 1);
  CHECK(pc.observation_builder().observation()[obs::gate_position] == Approx(3.0));
  CHECK(pc.observation_builder().observation()[obs::detected] == 0.0);
}

TEST_CASE("policy_controller: a racetick.obs.v2 policy also sees the gate after its target, from the map") {
  std::mt19937 rng(6);
  MlpWeights w = random_policy_weights(rng, 1.0, obs::size_v2);
  w.observation_gate_source = "map";
  PolicyController pc(MlpPolicy(w), {}, two_gate_track());
  PolicyRig rig;
  rig.telemetry.q_wb = Eigen::Quaterniond::Identity();
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(4.0, 1.0, -2.5);
  rig.telemetry.v_world_ned_mps = Eigen::Vector3d(3.0, 0.0, 0.0);
  const Command c = pc.compute(rig.input());
  CHECK(std::isfinite(c.throttle));
  const obs::Vector& o = pc.observation_builder().observation();
  CHECK(o[obs::next_gate_valid] == 1.0);  // gate 1 at (20, 3, -2)
  CHECK(o[obs::next_gate_position + 0] == Approx(1.6));
  CHECK(o[obs::next_gate_position + 1] == Approx(0.2));
  CHECK(o[obs::next_gate_position + 2] == Approx(0.05));
  CHECK(o[obs::next_gate_axis + 0] == Approx(1.0));
  // Past gate 0's plane the target is gate 1, the last: no gate after it.
  rig.telemetry.p_world_ned_m = Eigen::Vector3d(10.3, 0.2, -2.0);
  (void)pc.compute(rig.input());
  CHECK(pc.map_target() == 1);
  CHECK(pc.observation_builder().observation()[obs::next_gate_valid] == 0.0);
  CHECK(pc.observation_builder().observation()[obs::gate_position] == Approx(0.97));
}
