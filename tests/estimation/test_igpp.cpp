#include "racetick/estimation/igpp.hpp"

#include <cstdio>
#include <random>
#include <vector>

#include "estimation/gate_scenario.hpp"
#include "racetick/estimation/samd.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

constexpr double imu_hz = 120.0;
constexpr int imu_per_frame = 4;  // 30 Hz camera

struct Truth {
  Eigen::Vector3d p_body;  ///< gate relative to the drone, body FRD
  double range;
  double closing;  ///< -d|p|/dt
};

Truth truth_at(const test::Flight& f, const Eigen::Vector3d& gate_ned, double t) {
  const Eigen::Vector3d d = gate_ned - f.position(t);
  const Eigen::Matrix3d R_wb = f.attitude(t).toRotationMatrix();
  return {R_wb.transpose() * d, d.norm(), d.dot(f.velocity(t)) / d.norm()};
}

struct Run {
  double max_dropout_error_m = 0.0;  ///< over every IMU sample of the dropout
  double max_closing_error_mps = 0.0;
  double closing_at_dropout_end = 0.0;
  bool covariance_grew_monotonically = true;
  double sigma_before = 0.0;
  double sigma_after = 0.0;
  double range_at_dropout_start = 0.0;
  int vision_updates = 0;
  int rejections = 0;
};

struct Scenario {
  unsigned seed = 1;
  double gate_north_m = 45.0;
  int dropout_first_frame = 75;  ///< 10 frames without vision from here
  int dropout_frames = 10;
  bool hold_attitude_between_frames = false;  ///< a host with attitude only at frame time
  double corner_noise_px = 0.5;
  bool samd = true;  ///< refine ranges with SAMD, as the tick does
};

// A 10 m/s flight towards a gate; vision from the tick's chain (projected corners + noise ->
// SquarePnpSolver -> SamdDepthRefiner); 10 frames without vision; errors measured against the
// analytic truth.
Run fly(const Scenario& sc) {
  const Camera cam;
  const GateModel gate;
  const test::Flight flight;
  const test::ImuModel imu;
  const Eigen::Vector3d gate_ned(sc.gate_north_m, 0.5, -2.4);
  std::mt19937 rng(sc.seed);
  IgppFuser fuser;
  SamdDepthRefiner refiner;
  SquarePnpSolver solver;
  std::optional<GatePose> previous;
  Run run;
  const int last_frame = sc.dropout_first_frame + sc.dropout_frames;
  Eigen::Quaterniond held = flight.attitude(0.0);
  double prev_trace = 0.0;
  for (int k = 0; k <= last_frame * imu_per_frame; ++k) {
    const double t = k / imu_hz;
    ImuSample s = imu.sample(flight, t, rng);
    if (sc.hold_attitude_between_frames) {
      if (k % imu_per_frame == 0) held = *s.q_wb;
      s.q_wb = held;
    }
    fuser.propagate(s);
    const int frame = k / imu_per_frame;
    const bool frame_time = k % imu_per_frame == 0;
    const bool in_dropout = frame >= sc.dropout_first_frame && frame < last_frame;
    if (frame_time && !in_dropout && frame < last_frame) {
      const GatePose truth = test::gate_in_camera(cam, gate_ned, 0.0, flight.position(t), flight.attitude(t));
      const GateCorners c = test::project_corners(cam, gate, truth, sc.corner_noise_px, rng);
      if (c.complete()) {
        const auto pose = solver.solve(PoseQuery{c, cam, gate, previous, t});
        if (pose) {
          GatePose used = *pose;
          bool refined = false;
          if (sc.samd) {
            Telemetry tel;
            tel.t_s = t;
            tel.q_wb = s.q_wb;
            refiner.observe(DepthObservation{c, *pose, cam, gate, tel, DroneState::from_telemetry(tel),
                                             fuser.estimate(t), t});
            refined = refiner.has_estimate();
            if (refined) used.p_cam_gate_m = refiner.estimate();
          }
          previous = used;
          fuser.vision_update(VisionMeasurement{used, cam.T_body_cam, 0.9, refined, t});
          ++run.vision_updates;
          if (fuser.last_update().result == IgppUpdateInfo::Result::rejected) ++run.rejections;
        }
      }
    }
    const bool dropout_sample = (frame >= sc.dropout_first_frame && !frame_time) ||
                                (frame > sc.dropout_first_frame && frame <= last_frame);
    if (frame == sc.dropout_first_frame && frame_time) {
      const FusedGate g = fuser.estimate(t);
      run.sigma_before = g.position_sigma_m();
      run.range_at_dropout_start = truth_at(flight, gate_ned, t).range;
      prev_trace = g.P_position_m2.trace();
    }
    if (dropout_sample) {
      const FusedGate g = fuser.estimate(t);
      const Truth tr = truth_at(flight, gate_ned, t);
      REQUIRE(g.valid);
      run.max_dropout_error_m = std::max(run.max_dropout_error_m, (g.p_body_gate_m - tr.p_body).norm());
      run.max_closing_error_mps =
          std::max(run.max_closing_error_mps, std::abs(g.closing_rate_mps - tr.closing));
      const double trace = g.P_position_m2.trace();
      if (trace < prev_trace - 1e-12) run.covariance_grew_monotonically = false;
      prev_trace = trace;
      run.sigma_after = g.position_sigma_m();
      run.closing_at_dropout_end = g.closing_rate_mps;
    }
  }
  return run;
}

}  // namespace

TEST_CASE("through a 10-frame dropout at 10 m/s the predicted gate stays within 0.5 m of the truth") {
  for (int dropout_at : {75, 95}) {  // ~20 and ~13 m from the gate, 2.5 s after a cold start
    double worst = 0.0;
    for (unsigned seed = 1; seed <= 6; ++seed) {
      Scenario sc;
      sc.seed = seed;
      sc.dropout_first_frame = dropout_at;
      const Run run = fly(sc);
      INFO("dropout at frame " << dropout_at << " seed " << seed);
      CHECK(run.vision_updates >= dropout_at - 2);
      CHECK(run.max_dropout_error_m < 0.5);
      CHECK(run.covariance_grew_monotonically);
      CHECK(run.sigma_after > run.sigma_before);
      CHECK(run.max_closing_error_mps < 0.5);
      CHECK(std::abs(run.closing_at_dropout_end - 10.0) < 1.0);
      worst = std::max(worst, run.max_dropout_error_m);
      if (seed == 1) {
        std::printf(
            "IGPP dropout from %.1f m: max error %.3f m, closing error %.3f m/s, sigma %.3f -> %.3f m, "
            "%d rejected of %d\n",
            run.range_at_dropout_start, run.max_dropout_error_m, run.max_closing_error_mps, run.sigma_before,
            run.sigma_after, run.rejections, run.vision_updates);
      }
    }
    std::printf("IGPP dropout at frame %d: worst over 6 seeds %.3f m\n", dropout_at, worst);
  }
}

TEST_CASE("a host that gives attitude only at frame time gets its gyro integrated") {
  Scenario sc;
  sc.hold_attitude_between_frames = true;
  const Run run = fly(sc);
  CHECK(run.max_dropout_error_m < 0.5);
  CHECK(run.max_closing_error_mps < 0.5);
}

TEST_CASE("the prediction carries through the close-range blind spot and past the gate") {
  const Camera cam;
  const GateModel gate;
  const test::Flight flight;
  const test::ImuModel imu;
  const Eigen::Vector3d gate_ned(30.0, 0.5, -2.4);
  std::mt19937 rng(11);
  IgppFuser fuser;
  SquarePnpSolver solver;
  std::optional<GatePose> previous;
  double worst = 0.0;
  double last_vision_range = 0.0;
  bool saw_receding = false;
  for (int k = 0; k <= static_cast<int>(3.2 * imu_hz); ++k) {
    const double t = k / imu_hz;
    fuser.propagate(imu.sample(flight, t, rng));
    const Truth tr = truth_at(flight, gate_ned, t);
    const bool blind = tr.range < 3.0 || flight.position(t).x() > gate_ned.x();
    if (k % imu_per_frame == 0 && !blind) {
      const GatePose truth = test::gate_in_camera(cam, gate_ned, 0.0, flight.position(t), flight.attitude(t));
      const GateCorners c = test::project_corners(cam, gate, truth, 0.5, rng);
      if (c.complete()) {
        if (auto pose = solver.solve(PoseQuery{c, cam, gate, previous, t})) {
          previous = pose;
          fuser.vision_update(VisionMeasurement{*pose, cam.T_body_cam, 0.9, false, t});
          last_vision_range = tr.range;
        }
      }
    }
    if (blind) {
      const FusedGate g = fuser.estimate(t);
      REQUIRE(g.valid);
      worst = std::max(worst, (g.p_body_gate_m - tr.p_body).norm());
      if (flight.position(t).x() > gate_ned.x() + 0.5) {
        CHECK(g.p_body_gate_m.x() < 0.0);  // the gate is behind
        if (g.closing_rate_mps < 0.0) saw_receding = true;
      }
    }
  }
  std::printf("IGPP blind spot: last vision at %.2f m, max error until 2 m past the gate %.3f m\n",
              last_vision_range, worst);
  CHECK(last_vision_range < 3.5);
  CHECK(worst < 0.5);
  CHECK(saw_receding);  // distance increasing: what tells the state machine the gate is passed
}

namespace {
// A converged fuser 15 m from a gate, hovering-ish (slow drift), for the update tests.
IgppFuser converged(double& t, const Camera& cam, Eigen::Vector3d& p_cam_true) {
  IgppFuser fuser;
  p_cam_true = Eigen::Vector3d(0.5, -0.3, 15.0);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 0.05);
  for (int k = 0; k < 300; ++k) {
    t = k / imu_hz;
    ImuSample s;
    s.t_s = t;
    s.accel_frd_mps2 = Eigen::Vector3d(0.0, 0.0, -gravity_mps2);
    fuser.propagate(s);
    if (k % imu_per_frame == 0) {
      GatePose p;
      p.p_cam_gate_m = p_cam_true + Eigen::Vector3d(n(rng), n(rng), 4.0 * n(rng));
      fuser.vision_update(VisionMeasurement{p, cam.T_body_cam, 0.9, false, t});
    }
  }
  return fuser;
}
}  // namespace

TEST_CASE("an outlier measurement is gated out, then a persistent one re-initialises the track") {
  const Camera cam;
  double t = 0.0;
  Eigen::Vector3d p_cam;
  IgppFuser fuser = converged(t, cam, p_cam);
  const Eigen::Vector3d before = fuser.estimate(t).p_body_gate_m;
  CHECK((before - cam.T_body_cam * p_cam).norm() < 0.15);

  GatePose wrong;
  wrong.p_cam_gate_m = p_cam + Eigen::Vector3d(3.0, 0.0, 0.0);  // another gate, 3 m to the side
  fuser.vision_update(VisionMeasurement{wrong, cam.T_body_cam, 0.9, false, t});
  CHECK(fuser.last_update().result == IgppUpdateInfo::Result::rejected);
  CHECK(fuser.last_update().mahalanobis2 > fuser.config().gate_chi2);
  CHECK((fuser.estimate(t).p_body_gate_m - before).norm() < 1e-9);

  // An ordinary measurement is accepted.
  GatePose right;
  right.p_cam_gate_m = p_cam + Eigen::Vector3d(0.03, 0.0, 0.1);
  fuser.vision_update(VisionMeasurement{right, cam.T_body_cam, 0.9, false, t});
  CHECK(fuser.last_update().result == IgppUpdateInfo::Result::accepted);

  // The same "outlier" four frames running is the gate now: the track restarts on it.
  for (int i = 0; i < fuser.config().max_rejections; ++i) {
    fuser.vision_update(VisionMeasurement{wrong, cam.T_body_cam, 0.9, false, t});
  }
  CHECK(fuser.last_update().result == IgppUpdateInfo::Result::reinitialised);
  CHECK((fuser.estimate(t).p_body_gate_m - cam.T_body_cam * wrong.p_cam_gate_m).norm() < 1e-9);
}

TEST_CASE("vision weight falls with confidence and with range") {
  const Camera cam;
  double t = 0.0;
  Eigen::Vector3d p_cam;
  const IgppFuser base = converged(t, cam, p_cam);
  const Eigen::Vector3d before = base.estimate(t).p_body_gate_m;
  GatePose off;
  off.p_cam_gate_m = p_cam + Eigen::Vector3d(0.06, 0.0, 0.0);
  const auto moved = [&](double conf) {
    IgppFuser f = base;
    f.vision_update(VisionMeasurement{off, cam.T_body_cam, conf, false, t});
    REQUIRE(f.last_update().result == IgppUpdateInfo::Result::accepted);
    return (f.estimate(t).p_body_gate_m - before).norm();
  };
  CHECK(moved(0.3) < 0.5 * moved(1.0));

  // The range component is trusted less than the lateral one: same offset, smaller pull.
  GatePose deeper;
  deeper.p_cam_gate_m = p_cam + 0.06 * p_cam.normalized();
  IgppFuser f = base;
  f.vision_update(VisionMeasurement{deeper, cam.T_body_cam, 1.0, false, t});
  CHECK((f.estimate(t).p_body_gate_m - before).norm() < 0.5 * moved(1.0));
}

TEST_CASE("a new target keeps the drone's velocity, then estimates before any vision are invalid") {
  IgppFuser fuser;
  CHECK_FALSE(fuser.estimate(0.0).valid);
  const Camera cam;
  double t = 0.0;
  Eigen::Vector3d p_cam;
  // VQ1: the host's velocity sets the (still unknown) velocity state.
  fuser.velocity_update_world(Eigen::Vector3d(8.0, 1.0, 0.0), 0.05);
  CHECK((fuser.v_world_mps() - Eigen::Vector3d(8.0, 1.0, 0.0)).norm() < 0.01);
  fuser = converged(t, cam, p_cam);
  REQUIRE(fuser.estimate(t).valid);
  const Eigen::Vector3d v = fuser.v_world_mps();
  fuser.reset();
  CHECK_FALSE(fuser.estimate(t).valid);
  CHECK((fuser.v_world_mps() - v).norm() < 1e-12);
  // After max_prediction_s without vision the estimate is no longer valid.
  IgppFuser g = converged(t, cam, p_cam);
  ImuSample s;
  s.t_s = t + g.config().max_prediction_s + 0.1;
  s.accel_frd_mps2 = Eigen::Vector3d(0.0, 0.0, -gravity_mps2);
  g.propagate(s);
  CHECK_FALSE(g.estimate(s.t_s).valid);
}

TEST_CASE("non-finite inputs are ignored") {
  const Camera cam;
  double t = 0.0;
  Eigen::Vector3d p_cam;
  IgppFuser fuser = converged(t, cam, p_cam);
  const FusedGate before = fuser.estimate(t);
  ImuSample bad;
  bad.t_s = t + 0.01;
  bad.accel_frd_mps2.x() = std::numeric_limits<double>::quiet_NaN();
  fuser.propagate(bad);
  GatePose nan_pose;
  nan_pose.p_cam_gate_m = Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0.0, 5.0);
  fuser.vision_update(VisionMeasurement{nan_pose, cam.T_body_cam, 0.9, false, t});
  CHECK(fuser.last_update().result == IgppUpdateInfo::Result::invalid);
  const FusedGate after = fuser.estimate(t);
  CHECK(after.p_body_gate_m.allFinite());
  CHECK((after.p_body_gate_m - before.p_body_gate_m).norm() < 1e-12);
}

TEST_CASE("absurd but finite IMU samples are ignored, and an overflowing gap restarts the filter") {
  // Found by tests/runtime/test_hostile_inputs.cpp: a 1e300 m/s^2 sample (finite) drove the state to
  // ~1e296 m, whose range overflowed to inf in a still "valid" estimate; a 1e300 s gap overflowed the
  // covariance, and every later estimate stayed NaN: the fuser was lost for the rest of the run.
  const Camera cam;
  double t = 0.0;
  Eigen::Vector3d p_cam;
  IgppFuser fuser = converged(t, cam, p_cam);
  const FusedGate before = fuser.estimate(t);
  for (int k = 1; k <= 8; ++k) {
    ImuSample absurd;
    absurd.t_s = t + k * 0.001;
    absurd.accel_frd_mps2 = Eigen::Vector3d(1e300, -1e300, 1e300);
    if (k % 2 == 0) absurd.accel_frd_mps2 = Eigen::Vector3d(0.0, 0.0, -gravity_mps2);
    if (k % 2 == 0) absurd.omega_frd_radps = Eigen::Vector3d(1e200, 0.0, 0.0);
    fuser.propagate(absurd);
  }
  const FusedGate after = fuser.estimate(t);
  REQUIRE(after.valid);
  CHECK((after.p_body_gate_m - before.p_body_gate_m).norm() < 1e-12);

  ImuSample s;
  s.t_s = t + 1e300;  // a gap no covariance survives
  s.accel_frd_mps2 = Eigen::Vector3d(0.0, 0.0, -gravity_mps2);
  fuser.propagate(s);
  CHECK(fuser.non_finite_restarts() == 1);
  CHECK_FALSE(fuser.estimate(s.t_s).valid);
  s.t_s += 0.01;
  fuser.propagate(s);
  GatePose p;
  p.p_cam_gate_m = p_cam;
  fuser.vision_update(VisionMeasurement{p, cam.T_body_cam, 0.9, false, s.t_s});
  const FusedGate g = fuser.estimate(s.t_s);
  REQUIRE(g.valid);
  CHECK((g.p_body_gate_m - cam.T_body_cam * p_cam).norm() < 1e-6);
  CHECK(fuser.v_world_mps().allFinite());
  CHECK(fuser.covariance().allFinite());
}

TEST_CASE(
    "a map-seeded target is valid before vision, keeps through another gate's fixes, then vision refines "
    "it") {
  const Camera cam;
  IgppFuser fuser;
  const Eigen::Quaterniond level = Eigen::Quaterniond::Identity();
  fuser.propagate(ImuSample{0.0, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, -gravity_mps2), level});
  fuser.velocity_update_world(Eigen::Vector3d::Zero(), 0.05);  // at rest on the start pad
  const Eigen::Vector3d p_rel(10.0, 0.0, -0.5);                // gate 10 m north, 0.5 m up
  fuser.seed_target(p_rel, Eigen::Matrix3d::Identity() * 0.25, Eigen::Vector3d::UnitX(), 0.0);
  CHECK(fuser.last_update().result == IgppUpdateInfo::Result::seeded);
  CHECK(fuser.prior_only());
  FusedGate g = fuser.estimate(0.0);
  REQUIRE(g.valid);
  CHECK((g.p_body_gate_m - p_rel).norm() < 1e-9);
  CHECK(g.n_body_gate.x() == Approx(1.0));

  // A gate 10 m further on (seen through this one) is another gate: gated out, and while the prior
  // is fresh it never replaces it, however often it comes.
  GatePose far;
  far.p_cam_gate_m = cam.T_body_cam.inverse() * Eigen::Vector3d(20.0, 0.0, 0.1);
  for (int i = 0; i < 3 * fuser.config().max_rejections; ++i) {
    fuser.vision_update(VisionMeasurement{far, cam.T_body_cam, 0.9, false, 0.0});
    CHECK(fuser.last_update().result == IgppUpdateInfo::Result::rejected);
  }
  CHECK(fuser.prior_only());
  CHECK((fuser.estimate(0.0).p_body_gate_m - p_rel).norm() < 1e-9);

  // The gate itself, seen 0.4 m off the map: accepted, pulls the estimate, ends prior-only.
  GatePose seen;
  seen.p_cam_gate_m = cam.T_body_cam.inverse() * Eigen::Vector3d(10.0, 0.4, -0.5);
  fuser.vision_update(VisionMeasurement{seen, cam.T_body_cam, 0.9, false, 0.0});
  CHECK(fuser.last_update().result == IgppUpdateInfo::Result::accepted);
  CHECK_FALSE(fuser.prior_only());
  g = fuser.estimate(0.0);
  CHECK(g.p_body_gate_m.y() > 0.3);  // at 10 m, vision (sigma ~0.05 m) outweighs the map (0.5 m)
}

TEST_CASE("a map prior that is never confirmed expires, and then vision may start the track again") {
  const Camera cam;
  IgppFuser fuser;
  const Eigen::Quaterniond level = Eigen::Quaterniond::Identity();
  const Eigen::Vector3d hover_accel(0, 0, -gravity_mps2);
  fuser.propagate(ImuSample{0.0, Eigen::Vector3d::Zero(), hover_accel, level});
  fuser.velocity_update_world(Eigen::Vector3d::Zero(), 0.05);
  fuser.seed_target(Eigen::Vector3d(10.0, 0.0, 0.0), Eigen::Matrix3d::Identity() * 0.25,
                    Eigen::Vector3d::UnitX(), 0.0);
  const double t_old = fuser.config().max_prior_prediction_s + 0.1;
  for (double t = 0.0; t <= t_old + 1e-9; t += 1.0 / imu_hz) {
    fuser.propagate(ImuSample{t, Eigen::Vector3d::Zero(), hover_accel, level});
  }
  CHECK_FALSE(fuser.estimate(t_old).valid);
  GatePose other;
  other.p_cam_gate_m = cam.T_body_cam.inverse() * Eigen::Vector3d(6.0, 5.0, 0.0);
  for (int i = 0; i < fuser.config().max_rejections; ++i) {
    fuser.vision_update(VisionMeasurement{other, cam.T_body_cam, 0.9, false, t_old});
  }
  // Accepted (the stale prior's covariance has grown) or re-initialised: either way vision owns the
  // track now.
  CHECK(fuser.last_update().result != IgppUpdateInfo::Result::rejected);
  CHECK_FALSE(fuser.prior_only());
  REQUIRE(fuser.estimate(t_old).valid);
  CHECK((fuser.estimate(t_old).p_body_gate_m - Eigen::Vector3d(6.0, 5.0, 0.0)).norm() < 0.3);
}
