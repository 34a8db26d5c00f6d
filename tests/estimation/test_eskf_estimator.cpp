// EskfEstimator against ground truth: IMU propagation along an analytic flight, gate fixes that
// pull a wrong pose back, the Mahalanobis association (a far gate seen through a near one), bias
// estimation, the start from the map with tilt from the accelerometer, position-only fixes and
// the square gate's eight labellings.
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "gate_scenario.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/track_map.hpp"
#include "racetick/estimation/eskf_estimator.hpp"
#include "racetick/io/config_json.hpp"
#include "racetick/io/json_fields.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::deg;

namespace {

constexpr double pi = std::numbers::pi;

double angle_error(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.normalized().angularDistance(b.normalized());
}

TrackGate gate_at(int id, const Eigen::Vector3d& p, double yaw) {
  TrackGate g;
  g.id = id;
  g.p_world_ned_m = p;
  g.yaw_rad = yaw;
  return g;
}

/// The square-PnP pose an exact camera would measure of `g` from the body pose (q_wb, p).
GatePose seen(const Camera& cam, const TrackGate& g, const Eigen::Quaterniond& q_wb,
              const Eigen::Vector3d& p) {
  const Eigen::Isometry3d T_wc = Eigen::Translation3d(p) * q_wb * cam.T_body_cam;
  const Eigen::Isometry3d T_cg = T_wc.inverse() * g.T_world_gate();
  GatePose pose;
  pose.p_cam_gate_m = T_cg.translation();
  pose.R_cam_gate = T_cg.linear();
  return pose;
}

/// Exact IMU reading at rest with attitude q and the given biases.
ImuSample at_rest(double t, const Eigen::Quaterniond& q, const Eigen::Vector3d& bg,
                  const Eigen::Vector3d& ba) {
  ImuSample s;
  s.t_s = t;
  s.omega_frd_radps = bg;
  s.accel_frd_mps2 = q.conjugate() * Eigen::Vector3d(0.0, 0.0, -gravity_mps2) + ba;
  return s;
}

/// A filter started at (q0, p0) at rest, taking `fixes` frames of `meas` at 30 Hz with exact IMU at
/// rest (level, no bias) between them.
EskfEstimator fixed_at_rest(const EskfConfig& config, const TrackMap& map, const Camera& cam,
                            const Eigen::Quaterniond& q0, const Eigen::Vector3d& p0, const GatePose& meas,
                            int fixes) {
  EskfEstimator est(config, map);
  est.initialise_at(0.0, q0, p0, Eigen::Vector3d::Zero());
  for (int k = 1; k <= fixes; ++k) {
    const double t = k / 30.0;
    est.propagate(
        at_rest(t, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
    est.gate_update(GateFix{meas, cam.T_body_cam, 0, 0.9, FusedGate{}, t});
  }
  return est;
}

}  // namespace

TEST_CASE("ESKF: exact IMU along an analytic flight is integrated to centimetres") {
  const test::Flight flight;
  EskfConfig cfg;
  cfg.drag_sigma_mps2 = 0.0;  // the analytic flight does not follow the drag model
  EskfEstimator est(cfg);
  est.initialise_at(0.0, flight.attitude(0.0), flight.position(0.0), flight.velocity(0.0));
  const double rate_hz = 200.0;
  for (int k = 0; k <= static_cast<int>(2.0 * rate_hz); ++k) {
    const double t = k / rate_hz;
    ImuSample s;
    s.t_s = t;
    s.omega_frd_radps = flight.omega_body(t);
    s.accel_frd_mps2 = flight.specific_force_body(t);
    est.propagate(s);
  }
  const DroneState st = est.state();
  CHECK(st.t_s == Approx(2.0));
  CHECK(st.estimated);
  CHECK((st.p_world_ned_m - flight.position(2.0)).norm() < 0.03);  // 20 m flown
  CHECK((st.v_world_ned_mps - flight.velocity(2.0)).norm() < 0.03);
  CHECK(angle_error(st.q_wb, flight.attitude(2.0)) < deg(0.1));
  // The covariance grew from the initial one: nothing corrected it.
  CHECK(st.position_sigma_m > est.config().init_position_sigma_m);
}

TEST_CASE("ESKF: gate fixes pull a wrong position and heading back to the truth") {
  const Camera cam = Camera::ai_grand_prix();
  TrackMap map;
  map.gates = {gate_at(0, {12.0, 0.0, -2.0}, 0.0)};
  EskfEstimator est(EskfConfig{}, map);
  const Eigen::Quaterniond q_true(Eigen::AngleAxisd(0.0, Eigen::Vector3d::UnitZ()));
  const Eigen::Vector3d p_true(0.0, 0.0, -2.0);
  // Start 0.4 m off to the side and 0.2 m high, heading 2 degrees off.
  est.initialise_at(0.0, Eigen::Quaterniond(Eigen::AngleAxisd(deg(2.0), Eigen::Vector3d::UnitZ())),
                    p_true + Eigen::Vector3d(0.0, 0.4, -0.2), Eigen::Vector3d::Zero());
  const double err0 = (est.state().p_world_ned_m - p_true).norm();
  const double sigma0 = est.state().position_sigma_m;
  const GatePose meas = seen(cam, map.gates[0], q_true, p_true);
  for (int k = 1; k <= 30; ++k) {
    const double t = k / 30.0;
    est.propagate(at_rest(t, q_true, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
    est.gate_update(GateFix{meas, cam.T_body_cam, 0, 0.9, FusedGate{}, t});
    REQUIRE(est.last_fix().result == GateFixInfo::Result::accepted);
    CHECK(est.last_fix().gate == 0);
  }
  const DroneState st = est.state();
  CHECK(err0 == Approx(std::hypot(0.4, 0.2)));
  // From one gate 12 m ahead a sideways offset and a heading error look alike (0.4 m is 1.9 deg);
  // the fix's rotation (sigma ~7 deg at 12 m) separates them slowly: 30 fixes cut the error 3x.
  const double err = (st.p_world_ned_m - p_true).norm();
  CHECK(err < err0 / 2.5);
  CHECK(err < 3.0 * std::sqrt(3.0) * st.position_sigma_m);  // consistent with the filter's own sigma
  CHECK(angle_error(st.q_wb, q_true) < deg(1.0));
  CHECK(st.position_sigma_m < 0.7 * sigma0);
  CHECK(st.fixes_accepted == 30);
  CHECK(st.last_fix_gate == 0);
}

TEST_CASE("ESKF: a far gate seen through a near one is associated with the far gate, or rejected") {
  const Camera cam = Camera::ai_grand_prix();
  const Eigen::Quaterniond q(Eigen::Quaterniond::Identity());
  const Eigen::Vector3d p(0.0, 0.0, -2.0);
  const TrackGate near_gate = gate_at(0, {8.0, 0.0, -2.0}, 0.0);
  const TrackGate far_gate = gate_at(1, {28.0, 0.3, -2.0}, 0.0);  // in line, behind the near one
  const GatePose far_seen = seen(cam, far_gate, q, p);

  SECTION("both in the map: the far one is taken") {
    TrackMap map;
    map.gates = {near_gate, far_gate};
    EskfEstimator est(EskfConfig{}, map);
    est.initialise_at(0.0, q, p, Eigen::Vector3d::Zero());
    est.gate_update(GateFix{far_seen, cam.T_body_cam, 0, 0.9, FusedGate{}, 0.0});
    CHECK(est.last_fix().result == GateFixInfo::Result::accepted);
    CHECK(est.last_fix().gate == 1);  // although the race expects gate 0
    CHECK(est.last_fix().mahalanobis2 < 1e-6);
  }
  SECTION("only the near one in the map: the fix is rejected and the state unchanged") {
    TrackMap map;
    map.gates = {near_gate};
    EskfEstimator est(EskfConfig{}, map);
    est.initialise_at(0.0, q, p, Eigen::Vector3d::Zero());
    est.gate_update(GateFix{far_seen, cam.T_body_cam, 0, 0.9, FusedGate{}, 0.0});
    CHECK(est.last_fix().result == GateFixInfo::Result::rejected);
    CHECK(est.last_fix().gate == 0);
    CHECK(est.last_fix().mahalanobis2 > 100.0);
    CHECK((est.state().p_world_ned_m - p).norm() == 0.0);
    CHECK(est.state().fixes_rejected == 1);
  }
}

TEST_CASE("ESKF: a far gate's outer frame boxed as an opening is dropped, not taken for the near gate") {
  // What the learned detector does at a race start (circuit, vq2 look): gate 1's outer frame, seen
  // through gate 0's opening, boxed and cornered as an opening. Its square PnP puts "an opening" at
  // 1.5 / 2.7 of gate 1's range, near gate 0, and with the learned model's fix noise gate 0 takes it.
  const Camera cam = Camera::ai_grand_prix();
  const Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  const Eigen::Vector3d p(0.0, 0.0, -2.0);
  TrackMap map;
  map.gates = {gate_at(0, {10.0, 0.0, -2.0}, 0.0), gate_at(1, {20.0, 0.0, -2.0}, 0.0)};
  EskfConfig learned;  // the learned model's fix noise, as race_sim reads it beside the model
  const std::string sidecar = std::string(RACETICK_DATA_DIR) + "/models/gate_net.eskf.json";
  config_from_json(json_fields::load_file(sidecar), json_fields::Source(sidecar), "", learned,
                   /*strict=*/true);
  REQUIRE(learned.fix.depth_sigma_per_m > 3.0 * EskfConfig{}.fix.depth_sigma_per_m);  // why gate 0 takes it
  GatePose outer_seen = seen(cam, map.gates[1], q, p);
  outer_seen.p_cam_gate_m /= GateModel{}.outer_size_m / GateModel{}.inner_size_m;  // at 11.1 m
  auto fly = [&](const EskfConfig& config, const GatePose& m, int fixes) {
    return fixed_at_rest(config, map, cam, q, p, m, fixes);
  };

  SECTION("without the outer-frame hypothesis gate 0 takes it and the position moves ~1 m back") {
    EskfConfig off = learned;
    off.outer_frame_ratio = 0.0;
    const EskfEstimator est = fly(off, outer_seen, 10);
    CHECK(est.last_fix().result == GateFixInfo::Result::accepted);
    CHECK(est.last_fix().gate == 0);
    CHECK(est.state().p_world_ned_m.x() < p.x() - 0.5);
  }
  SECTION("with it (the default) the fix is dropped as gate 1's outer frame, the state unchanged") {
    const EskfEstimator est = fly(learned, outer_seen, 10);
    CHECK(est.last_fix().result == GateFixInfo::Result::outer_frame);
    CHECK(est.last_fix().gate == 1);
    CHECK(est.last_fix().mahalanobis2 < 1e-6);
    CHECK(est.outer_frame_fixes() == 10);
    CHECK(est.state().fixes_accepted == 0);
    CHECK(est.state().fixes_rejected == 0);
    CHECK((est.state().p_world_ned_m - p).norm() < 1e-3);
  }
  SECTION("its rotation flipped by the planar ambiguity, its centre alone still says outer frame") {
    GatePose flipped = outer_seen;
    flipped.R_cam_gate =
        flipped.R_cam_gate * Eigen::AngleAxisd(deg(50.0), Eigen::Vector3d::UnitX()).toRotationMatrix();
    EskfConfig sharp = learned;  // rotation trusted as the colour pipeline's: 50 deg fails the gate
    sharp.fix.rotation_sigma_per_m = 0.006;
    EskfConfig off = sharp;
    off.outer_frame_ratio = 0.0;
    CHECK(fly(off, flipped, 1).last_fix().result == GateFixInfo::Result::accepted_position);
    const EskfEstimator est = fly(sharp, flipped, 10);
    CHECK(est.last_fix().result == GateFixInfo::Result::outer_frame);
    CHECK(est.last_fix().gate == 1);
    CHECK((est.state().p_world_ned_m - p).norm() < 1e-3);
  }
  SECTION("gate 0's own opening, the estimate a metre ahead, is taken for gate 0") {
    const Eigen::Vector3d p_ahead = p + Eigen::Vector3d(1.0, 0.0, 0.0);
    const GatePose near_seen = seen(cam, map.gates[0], q, p);
    TrackMap apart = map;  // gate 1 at 30 m: nowhere near 1.8 x 10 m
    apart.gates[1].p_world_ned_m.x() = 30.0;
    const EskfEstimator est = fixed_at_rest(learned, apart, cam, q, p_ahead, near_seen, 10);
    CHECK(est.last_fix().result == GateFixInfo::Result::accepted);
    CHECK(est.last_fix().gate == 0);
    CHECK(est.outer_frame_fixes() == 0);
    CHECK(est.state().p_world_ned_m.x() < p_ahead.x() - 0.5);
    // The price (EskfConfig::outer_frame_penalty): with gate 1 at 20 m, the opening as an outer
    // frame is a gate at 18 m, a metre from where the estimate puts gate 1 (19 m): as near as the
    // opening is to gate 0, with a range noise 1.8 times as wide, so the likelier explanation, and
    // the fix is dropped. A penalty of 4 keeps it.
    CHECK(fixed_at_rest(learned, map, cam, q, p_ahead, near_seen, 1).last_fix().result ==
          GateFixInfo::Result::outer_frame);
    EskfConfig penalised = learned;
    penalised.outer_frame_penalty = 4.0;
    const EskfEstimator kept = fixed_at_rest(penalised, map, cam, q, p_ahead, near_seen, 10);
    CHECK(kept.last_fix().result == GateFixInfo::Result::accepted);
    CHECK(kept.last_fix().gate == 0);
    CHECK(kept.state().p_world_ned_m.x() < p_ahead.x() - 0.5);
  }
}

TEST_CASE("ESKF: gyro and accelerometer biases converge at rest with gate fixes") {
  const Camera cam = Camera::ai_grand_prix();
  TrackMap map;
  map.gates = {gate_at(0, {8.0, 0.0, -2.0}, 0.0)};
  map.start_p_world_ned_m = {0.0, 0.0, -2.0};
  EskfEstimator est(EskfConfig{}, map);
  // Hovering level (a hovering quadrotor's thrust is vertical), heading 20 degrees.
  const Eigen::Quaterniond q(Eigen::AngleAxisd(deg(20.0), Eigen::Vector3d::UnitZ()));
  const Eigen::Vector3d p = map.start_p_world_ned_m;
  const Eigen::Vector3d bg(0.008, -0.006, 0.004);
  const Eigen::Vector3d ba(0.12, -0.08, 0.0);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  const GatePose meas = seen(cam, map.gates[0], q, p);
  const double rate_hz = 55.0;
  for (int k = 0; k <= static_cast<int>(30.0 * rate_hz); ++k) {
    const double t = k / rate_hz;
    ImuSample s = at_rest(t, q, bg, ba);
    s.omega_frd_radps += 0.01 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    s.accel_frd_mps2 += 0.08 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    est.propagate(s);
    if (k % 2 == 0) est.gate_update(GateFix{meas, cam.T_body_cam, 0, 0.9, FusedGate{}, t});
  }
  const DroneState st = est.state();
  CHECK((st.gyro_bias_radps - bg).norm() < 0.0015);
  CHECK(std::abs(st.accel_bias_mps2.x() - ba.x()) < 0.03);
  CHECK(std::abs(st.accel_bias_mps2.y() - ba.y()) < 0.03);
  CHECK(angle_error(st.q_wb, q) < deg(0.3));
  CHECK((st.p_world_ned_m - p).norm() < 0.05);
  CHECK(st.v_world_ned_mps.norm() < 0.05);
}

TEST_CASE("ESKF: starts at the map's start pose with the tilt of the first accelerometer sample") {
  TrackMap map;
  map.gates = {gate_at(0, {8.0, 0.0, -2.0}, 0.0)};
  map.start_p_world_ned_m = {1.0, 2.0, -0.5};
  map.start_yaw_rad = 0.5 * pi;  // east
  EskfEstimator est(EskfConfig{}, map);
  CHECK_FALSE(est.state().attitude_valid);
  CHECK_FALSE(est.state().position_valid);
  // Pitched 10 degrees nose up, rolled 5 degrees right, facing east.
  const Eigen::Quaterniond q_true(Eigen::AngleAxisd(0.5 * pi, Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(deg(10.0), Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(deg(5.0), Eigen::Vector3d::UnitX()));
  est.propagate(at_rest(0.0, q_true, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
  const DroneState st = est.state();
  CHECK(st.attitude_valid);
  CHECK(st.position_valid);
  CHECK(st.velocity_valid);
  CHECK(angle_error(st.q_wb, q_true) < 1e-9);
  CHECK((st.p_world_ned_m - map.start_p_world_ned_m).norm() == 0.0);
  CHECK(st.v_world_ned_mps.norm() == 0.0);

  // Without a map: attitude and velocity, but no position to report.
  EskfEstimator no_map;
  no_map.propagate(at_rest(0.0, q_true, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
  CHECK(no_map.state().attitude_valid);
  CHECK_FALSE(no_map.state().position_valid);
}

TEST_CASE("ESKF: rotor drag holds the velocity and corrects a tilt error between fixes") {
  // Level flight at a steady 8 m/s north: the thrust's forward tilt balances the drag, so the
  // specific force is that of rest, -R^T g, and its body x is the drag of the body velocity.
  EskfConfig cfg;
  const double v = 8.0;
  const auto drag = [&](double vb) {
    return -(cfg.drag_linear_per_s * vb + cfg.drag_cubic_s_per_m2 * vb * vb * vb);
  };
  double pitch = 0.0;
  for (int i = 0; i < 50; ++i) pitch = std::asin(drag(std::cos(pitch) * v) / gravity_mps2);
  REQUIRE(pitch < deg(-10.0));  // nose down
  const Eigen::Quaterniond q(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()));
  const Eigen::Vector3d v_world(v, 0.0, 0.0);
  const Eigen::Vector3d f = -(q.conjugate() * Eigen::Vector3d(0.0, 0.0, gravity_mps2));
  REQUIRE(f.x() == Approx(drag((q.conjugate() * v_world).x())));

  // Started with the right velocity but 2 degrees of pitch and 0.5 m/s of speed wrong.
  EskfEstimator est(cfg);
  est.initialise_at(0.0, Eigen::Quaterniond(Eigen::AngleAxisd(pitch + deg(2.0), Eigen::Vector3d::UnitY())),
                    Eigen::Vector3d::Zero(), v_world + Eigen::Vector3d(0.5, 0.0, 0.0));
  for (int k = 0; k <= 55 * 10; ++k) {
    ImuSample s;
    s.t_s = k / 55.0;
    s.accel_frd_mps2 = f;
    est.propagate(s);
  }
  const DroneState st = est.state();
  CHECK((st.v_world_ned_mps - v_world).norm() < 0.45);
  CHECK(angle_error(st.q_wb, q) < deg(1.0));

  // Without the drag update the same start drifts: 2 degrees of tilt is 0.34 m/s^2 for 10 s.
  EskfConfig no_drag = cfg;
  no_drag.drag_sigma_mps2 = 0.0;
  EskfEstimator blind(no_drag);
  blind.initialise_at(0.0, Eigen::Quaterniond(Eigen::AngleAxisd(pitch + deg(2.0), Eigen::Vector3d::UnitY())),
                      Eigen::Vector3d::Zero(), v_world + Eigen::Vector3d(0.5, 0.0, 0.0));
  for (int k = 0; k <= 55 * 10; ++k) {
    ImuSample s;
    s.t_s = k / 55.0;
    s.accel_frd_mps2 = f;
    blind.propagate(s);
  }
  CHECK((blind.state().v_world_ned_mps - v_world).norm() > 2.0);
}

TEST_CASE("ESKF: a gate no map gate explains still corrects the velocity (relative update)") {
  // Level flight at 8 m/s north (nose down against the drag) towards an object 30 m ahead that the
  // map does not hold (no map at all, or a map whose one gate stands 8 m away). The filter starts
  // 0.6 m/s wrong vertically, which neither the drag update nor the accelerometer observes, and
  // knows it (as after an outage): initial velocity sigma 0.5 m/s.
  EskfConfig cfg;
  cfg.init_velocity_sigma_mps = 0.5;
  const double v = 8.0;
  const auto drag = [&](double vb) {
    return -(cfg.drag_linear_per_s * vb + cfg.drag_cubic_s_per_m2 * vb * vb * vb);
  };
  double pitch = 0.0;
  for (int i = 0; i < 50; ++i) pitch = std::asin(drag(std::cos(pitch) * v) / gravity_mps2);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()));
  const Eigen::Vector3d v_world(v, 0.0, 0.0);
  const Eigen::Vector3d f = -(q.conjugate() * Eigen::Vector3d(0.0, 0.0, gravity_mps2));
  const Eigen::Vector3d p0(0.0, 0.0, -2.0);
  const TrackGate object = gate_at(7, {30.0, 0.5, -2.5}, 0.0);
  const Camera cam = Camera::ai_grand_prix();

  // Flies 3 s; PnP noise of `noise_m` per axis (0: exact). Returns the final velocity error.
  auto fly = [&](EskfEstimator& est, double noise_m) {
    std::mt19937 rng(3);
    std::normal_distribution<double> n(0.0, 1.0);
    est.initialise_at(0.0, q, p0, v_world + Eigen::Vector3d(0.0, 0.0, 0.6));
    double next_frame = 1.0 / 30.0;
    for (int k = 1; k <= 55 * 3; ++k) {
      const double t = k / 55.0;
      ImuSample s;
      s.t_s = t;
      s.accel_frd_mps2 = f;
      est.propagate(s);
      if (t < next_frame) continue;
      next_frame += 1.0 / 30.0;
      GatePose meas = seen(cam, object, q, p0 + v_world * t);
      meas.p_cam_gate_m += noise_m * Eigen::Vector3d(n(rng), n(rng), 2.0 * n(rng));
      est.gate_update(GateFix{meas, cam.T_body_cam, -1, 0.9, FusedGate{}, t});
    }
    return (est.state().v_world_ned_mps - v_world).norm();
  };

  EskfEstimator exact(cfg);
  const double err_exact = fly(exact, 0.0);
  CHECK(err_exact < 0.15);
  CHECK(exact.relative_updates() >= 5);
  CHECK_FALSE(exact.state().position_valid);  // no map: velocity, not position

  EskfEstimator noisy(cfg);
  const double err_noisy = fly(noisy, 0.05);
  CHECK(err_noisy < 0.3);

  TrackMap elsewhere;
  elsewhere.gates = {gate_at(0, {30.0, 8.5, -2.5}, 0.0)};
  EskfEstimator unmatched(cfg, elsewhere);
  const double err_unmatched = fly(unmatched, 0.05);
  CHECK(unmatched.state().fixes_accepted == 0);  // the map's gate is not the object seen
  CHECK(unmatched.relative_updates() >= 5);
  CHECK(err_unmatched < 0.3);

  EskfConfig off = cfg;
  off.relative_chi2 = 0.0;
  EskfEstimator blind(off);
  const double err_blind = fly(blind, 0.05);
  CHECK(blind.relative_updates() == 0);
  CHECK(err_blind > 0.5);  // without it the vertical error stays
  INFO("velocity error: exact " << err_exact << ", noisy " << err_noisy << ", unmatched " << err_unmatched
                                << ", off " << err_blind);
  CHECK(err_noisy < 0.5 * err_blind);
}

TEST_CASE("ESKF: a filter sure of a wrong position relocalises on the gate the race flies next") {
  // Hovering 12 m before a gate, the filter starts 3 m off sideways but sure of itself (position
  // sigma 0.2 m): every fix is rejected until the filter, lost, widens its uncertainty and retries.
  const Camera cam = Camera::ai_grand_prix();
  TrackMap map;
  map.gates = {gate_at(0, {12.0, 0.0, -2.0}, 0.0), gate_at(1, {12.0, 20.0, -2.0}, 0.0)};
  const Eigen::Quaterniond q_true = Eigen::Quaterniond::Identity();
  const Eigen::Vector3d p_true(0.0, 0.0, -2.0);
  const GatePose meas = seen(cam, map.gates[0], q_true, p_true);
  auto run = [&](EskfConfig cfg, int expected_gate) {
    EskfEstimator est(cfg, map);
    est.initialise_at(0.0, q_true, p_true + Eigen::Vector3d(0.0, 3.0, 0.0), Eigen::Vector3d::Zero());
    for (int k = 1; k <= 60; ++k) {
      const double t = k / 30.0;
      est.propagate(at_rest(t, q_true, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
      est.gate_update(GateFix{meas, cam.T_body_cam, expected_gate, 0.9, FusedGate{}, t});
    }
    return est;
  };
  const EskfEstimator lost_off = [&] {
    EskfConfig off;
    off.relocalise_after_rejections = 0;
    return run(off, 0);
  }();
  CHECK(lost_off.state().fixes_accepted == 0);
  CHECK((lost_off.state().p_world_ned_m - p_true).norm() > 2.5);

  const EskfEstimator found = run(EskfConfig{}, 0);
  CHECK(found.relocalisations() == 1);
  CHECK(found.state().fixes_rejected == 14);  // the 15th is retried wide and taken
  CHECK(found.state().fixes_accepted == 46);
  CHECK((found.state().p_world_ned_m - p_true).norm() < 0.3);

  // The wide retry must match the gate the race flies next: told gate 1, the fix stays rejected.
  const EskfEstimator wrong_hint = run(EskfConfig{}, 1);
  CHECK(wrong_hint.relocalisations() == 0);
  CHECK(wrong_hint.state().fixes_accepted == 0);
}

TEST_CASE("ESKF: the pruned gate association picks what trying every gate and labelling picks") {
  // Brute force: gate_residual + the dense Mahalanobis distance of every map gate in front of the
  // camera, both sides, four quarter turns each; against detail::associate_gate, which skips
  // candidates by a rotation bound.
  const Camera cam = Camera::ai_grand_prix();
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Matrix3d flip = Eigen::AngleAxisd(pi, Eigen::Vector3d::UnitY()).toRotationMatrix();
  int evaluated = 0, matched = 0, bounded = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::vector<TrackGate> gates;
    for (int i = 0; i < 8; ++i)
      gates.push_back(
          gate_at(i, Eigen::Vector3d(15.0 * u(rng), 15.0 * u(rng), -2.0 + 0.5 * u(rng)), pi * u(rng)));
    // Near twins of some: close competitors, where a too eager skip would pick the wrong one.
    for (int i = 0; i < 4; ++i) {
      const TrackGate& g = gates[static_cast<std::size_t>(i)];
      gates.push_back(gate_at(8 + i, g.p_world_ned_m + 0.3 * Eigen::Vector3d(u(rng), u(rng), u(rng)),
                              g.yaw_rad + 0.1 * u(rng)));
    }
    const Eigen::Quaterniond q_wb(Eigen::AngleAxisd(pi * u(rng), Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d::UnitY()));
    const Eigen::Vector3d p_wb(10.0 * u(rng), 10.0 * u(rng), -2.0);
    // Seen: a map gate moved and turned a little (a wrong map or estimate), often flipped, its
    // corners often labelled a quarter turn off.
    const TrackGate& truth = gates[static_cast<std::size_t>(trial) % gates.size()];
    GatePose meas = seen(cam, truth, q_wb, p_wb);
    meas.p_cam_gate_m += 0.3 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    meas.R_cam_gate = meas.R_cam_gate *
                      Eigen::AngleAxisd(0.2 * n(rng), Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized())
                          .toRotationMatrix() *
                      (trial % 3 == 0 ? flip : Eigen::Matrix3d::Identity()) *
                      Eigen::AngleAxisd(0.5 * pi * (trial % 4), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    // A covariance from confident to relocalisation-wide (attitude up to ~30 deg).
    Eigen::Matrix<double, detail::eskf_dim, detail::eskf_dim> A;
    for (int r = 0; r < A.rows(); ++r)
      for (int c = 0; c < A.cols(); ++c) A(r, c) = n(rng);
    const double scale = std::pow(10.0, -3.0 + 3.0 * (0.5 + 0.5 * u(rng)));
    detail::EskfMatrix P = scale * A * A.transpose() / detail::eskf_dim;
    P.block<3, 3>(0, 0) += 0.25 * scale * Eigen::Matrix3d::Identity();
    const GateFixNoise noise;
    const Eigen::Matrix3d R_wb = q_wb.toRotationMatrix();

    detail::GateFixCandidate brute, c;
    for (std::size_t i = 0; i < gates.size(); ++i) {
      const Eigen::Vector3d p_cam =
          cam.T_body_cam.inverse() * (R_wb.transpose() * (gates[i].p_world_ned_m - p_wb));
      if (!(p_cam.z() > 0.0)) continue;
      for (int side = 0; side < 2; ++side)
        for (int k = 0; k < 4; ++k) {
          const Eigen::Matrix3d R_wg =
              gates[i].R_world_gate() * (side == 0 ? Eigen::Matrix3d::Identity() : flip) *
              Eigen::AngleAxisd(0.5 * pi * k, Eigen::Vector3d::UnitZ()).toRotationMatrix();
          detail::gate_residual(R_wb, p_wb, cam.T_body_cam, R_wg, gates[i].p_world_ned_m, meas, noise, c);
          c.mahalanobis2 = detail::mahalanobis2<6>(P, c.r, c.H, c.Rn);
          c.gate = static_cast<int>(i);
          if (c.mahalanobis2 < brute.mahalanobis2) brute = c;
        }
    }
    const detail::GateFixCandidate pruned =
        detail::associate_gate(P, R_wb, p_wb, cam.T_body_cam, gates, meas, noise);
    ++evaluated;
    CHECK(pruned.gate == brute.gate);
    if (brute.gate >= 0) {
      CHECK(std::abs(pruned.mahalanobis2 - brute.mahalanobis2) <= 1e-9 * (1.0 + brute.mahalanobis2));
      CHECK((pruned.r - brute.r).norm() < 1e-12);
    }
    matched += pruned.gate == brute.gate ? 1 : 0;
    // The centre bound (detail::CentreBound, for the outer-frame association) only skips gates that
    // cannot be within its distance: whatever is within it is still found, by both associations.
    for (const double m2_max : {3.0, 22.5, 100.0}) {
      const detail::GateFixCandidate near =
          detail::associate_gate(P, R_wb, p_wb, cam.T_body_cam, gates, meas, noise, m2_max);
      if (brute.gate >= 0 && brute.mahalanobis2 < m2_max) {
        CHECK(near.gate == brute.gate);
        CHECK(std::abs(near.mahalanobis2 - brute.mahalanobis2) <= 1e-9 * (1.0 + brute.mahalanobis2));
        bounded += 1;
      }
      const detail::GatePositionCandidate all =
          detail::associate_gate_position(P, R_wb, p_wb, cam.T_body_cam, gates, meas, noise);
      const detail::GatePositionCandidate within =
          detail::associate_gate_position(P, R_wb, p_wb, cam.T_body_cam, gates, meas, noise, m2_max);
      if (all.gate >= 0 && all.mahalanobis2 < m2_max) {
        CHECK(within.gate == all.gate);
        CHECK(within.mahalanobis2 == all.mahalanobis2);
      }
    }
  }
  CHECK(matched == evaluated);
  CHECK(bounded >= 100);  // the bound was tested where it matters, not only on hopeless fixes
}

TEST_CASE("ESKF: a fix whose rotation the planar ambiguity flipped still gives the gate's centre") {
  // The learned corners' square PnP often returns the other IPPE solution: the gate tilted tens of
  // degrees about an axis in its plane, its centre right. The 6-dof fix fails the gate; its centre
  // alone passes and is taken (Result::accepted_position), the attitude left to the IMU.
  const Camera cam = Camera::ai_grand_prix();
  TrackMap map;
  map.gates = {gate_at(0, {12.0, 0.0, -2.0}, 0.0)};
  const Eigen::Quaterniond q_true = Eigen::Quaterniond::Identity();
  const Eigen::Vector3d p_true(0.0, 0.0, -2.0);
  // Mostly along the line of sight: sideways, a position error and a heading error look alike from
  // one gate's centre (the first test), and the filter rightly splits the correction between them.
  const Eigen::Vector3d p_start = p_true + Eigen::Vector3d(-0.6, 0.1, -0.1);
  GatePose meas = seen(cam, map.gates[0], q_true, p_true);
  meas.R_cam_gate =
      meas.R_cam_gate * Eigen::AngleAxisd(deg(50.0), Eigen::Vector3d::UnitX()).toRotationMatrix();
  auto fly = [&](const EskfConfig& config, const GatePose& m, int fixes) {
    return fixed_at_rest(config, map, cam, q_true, p_start, m, fixes);
  };

  SECTION("the centre is taken and pulls the position back") {
    const EskfEstimator est = fly(EskfConfig{}, meas, 10);
    CHECK(est.last_fix().result == GateFixInfo::Result::accepted_position);
    CHECK(est.last_fix().gate == 0);
    CHECK(est.position_fixes() == 10);
    const DroneState st = est.state();
    CHECK(st.fixes_accepted == 10);
    CHECK(st.fixes_rejected == 0);
    CHECK((st.p_world_ned_m - p_true).norm() < 0.5 * (p_start - p_true).norm());
    CHECK(angle_error(st.q_wb, q_true) < deg(1.0));  // the flipped rotation was not taken
  }
  SECTION("turned off (fix_position_chi2 0) the fix is rejected and the position kept") {
    EskfConfig config;
    config.fix_position_chi2 = 0.0;
    const EskfEstimator est = fly(config, meas, 10);
    CHECK(est.last_fix().result == GateFixInfo::Result::rejected);
    CHECK(est.position_fixes() == 0);
    CHECK(est.state().fixes_rejected == 10);
    CHECK((est.state().p_world_ned_m - p_start).norm() < 1e-3);
  }
  SECTION("a centre 2 m off is rejected too") {
    GatePose far = meas;
    far.p_cam_gate_m += Eigen::Vector3d(2.0, 0.0, 0.0);
    const EskfEstimator est = fly(EskfConfig{}, far, 1);
    CHECK(est.last_fix().result == GateFixInfo::Result::rejected);
    CHECK((est.state().p_world_ned_m - p_start).norm() < 1e-3);
  }
}

TEST_CASE("ESKF: corners labelled a quarter turn off (a roll past 45 deg) are the same square gate") {
  // The keypoint models label corners by their place in the image; rolled past 45 deg, TL is the
  // gate's TR and the PnP rotation is a quarter turn about the gate's normal. The square looks the
  // same: the fix is taken in full, and does what the correctly labelled fix does.
  const Camera cam = Camera::ai_grand_prix();
  TrackMap map;
  map.gates = {gate_at(0, {12.0, 0.0, -2.0}, 0.0)};
  const Eigen::Quaterniond q_true = Eigen::Quaterniond::Identity();
  const Eigen::Vector3d p_true(0.0, 0.0, -2.0);
  const GatePose meas = seen(cam, map.gates[0], q_true, p_true);
  auto fly = [&](const GatePose& m) {
    const EskfEstimator est = fixed_at_rest(
        EskfConfig{}, map, cam, Eigen::Quaterniond(Eigen::AngleAxisd(deg(2.0), Eigen::Vector3d::UnitZ())),
        p_true + Eigen::Vector3d(0.0, 0.4, -0.2), m, 20);
    // Every fix taken in full: 20 accepted, none for its centre alone.
    REQUIRE(est.last_fix().result == GateFixInfo::Result::accepted);
    REQUIRE(est.state().fixes_accepted == 20);
    REQUIRE(est.position_fixes() == 0);
    return est.state();
  };
  const DroneState labelled = fly(meas);
  for (int k = 1; k < 4; ++k) {
    GatePose turned = meas;
    turned.R_cam_gate =
        meas.R_cam_gate * Eigen::AngleAxisd(0.5 * pi * k, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const DroneState st = fly(turned);
    CHECK((st.p_world_ned_m - labelled.p_world_ned_m).norm() < 1e-9);
    CHECK(angle_error(st.q_wb, labelled.q_wb) < 1e-9);
    CHECK(st.fixes_accepted == 20);
  }
}

TEST_CASE("ESKF: a collision's accelerometer spike is integrated clamped and widens the uncertainty") {
  // At rest, level, 30 Hz IMU; one sample reads a contact spike of 150 m/s^2 forward (an IMU at its
  // 16 g range). The true velocity stays zero (a knock against a wall that stops the drone).
  const auto fly = [](const EskfConfig& config) {
    TrackMap map;
    map.gates = {gate_at(0, {8.0, 0.0, -2.0}, 0.0)};
    EskfEstimator est(config, map);
    const Eigen::Quaterniond level = Eigen::Quaterniond::Identity();
    for (int k = 0; k <= 30; ++k) {
      ImuSample s = at_rest(k / 30.0, level, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
      if (k == 15) s.accel_frd_mps2.x() = 150.0;
      est.propagate(s);
    }
    return est;
  };
  const EskfEstimator clamped = fly(EskfConfig{});
  EskfConfig off;
  off.impact_accel_mps2 = 0.0;
  const EskfEstimator raw = fly(off);
  // Raw: 150 m/s^2 over two trapezoid halves of 1/30 s = 5 m/s of velocity that never happened; the
  // drag updates of the remaining 0.5 s, sure of the wrong state, leave it 2.5 m/s off.
  INFO("raw " << raw.state().v_world_ned_mps.transpose() << ", clamped "
              << clamped.state().v_world_ned_mps.transpose());
  CHECK(raw.state().v_world_ned_mps.norm() > 2.0);
  CHECK(raw.impact_steps() == 0);
  // Clamped to 8 g (78 m/s^2), and the filter knows it may be 3 m/s off: the drag updates (and the
  // next gate fix) pull it back.
  CHECK(clamped.state().v_world_ned_mps.norm() < 0.5);
  CHECK(clamped.impact_steps() == 2);  // the two intervals that have the spike at one end
  // The vertical velocity sigma (which the drag update does not see): two impact steps of 3 m/s.
  CHECK(std::sqrt(clamped.covariance()(5, 5)) > 4.0);
  CHECK(std::sqrt(raw.covariance()(5, 5)) < 1.0);
}
