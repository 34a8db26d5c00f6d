#include "racetick/estimation/samd.hpp"

#include <cstdio>
#include <random>
#include <vector>

#include "estimation/gate_scenario.hpp"
#include "racetick/estimation/igpp.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::deg;

namespace {

struct ApproachStats {
  std::vector<double> pnp_err;   ///< raw PnP range error, frames at 15-30 m
  std::vector<double> samd_err;  ///< SAMD range error on the same frames (PnP where SAMD had none)
  std::vector<double> pnp_near;  ///< 5-15 m
  std::vector<double> samd_near;
  int frames_far = 0;
  int refined_far = 0;
};

// The tick's estimation chain on an analytic 10 m/s approach: IMU (120 Hz, noise + bias) -> IGPP;
// corners (noise) -> square PnP -> SAMD (with IGPP's prior) -> IGPP vision update, as RaceTick does.
void approach(unsigned seed, double gate_yaw, const SamdConfig& config, bool velocity_telemetry,
              double noise_px, ApproachStats& st) {
  const Camera cam;
  const GateModel gate;
  test::Flight flight;
  flight.weave_amp_m = 0.8;
  const test::ImuModel imu;
  const Eigen::Vector3d gate_ned(48.0, 1.0, -2.5);
  std::mt19937 rng(seed);
  IgppFuser fuser;
  SamdDepthRefiner samd(config);
  SquarePnpSolver solver;
  std::optional<GatePose> previous;
  std::normal_distribution<double> vel_noise(0.0, 0.1);
  const int frames = 130;  // 48 m -> ~5 m
  for (int k = 0; k <= frames * 4; ++k) {
    const double t = k / 120.0;
    const ImuSample s = imu.sample(flight, t, rng);
    fuser.propagate(s);
    if (k % 4 != 0) continue;
    const GatePose truth =
        test::gate_in_camera(cam, gate_ned, gate_yaw, flight.position(t), flight.attitude(t));
    const GateCorners c = test::project_corners(cam, gate, truth, noise_px, rng);
    if (!c.complete()) continue;
    const auto pose = solver.solve(PoseQuery{c, cam, gate, previous, t});
    if (!pose) continue;
    Telemetry tel;
    tel.t_s = t;
    tel.q_wb = s.q_wb;
    if (velocity_telemetry) {  // VQ1: the host's velocity, 0.1 m/s noise
      tel.v_world_ned_mps =
          flight.velocity(t) + Eigen::Vector3d(vel_noise(rng), vel_noise(rng), vel_noise(rng));
    }
    const FusedGate prior = fuser.estimate(t);
    samd.observe(DepthObservation{c, *pose, cam, gate, tel, DroneState::from_telemetry(tel), prior, t});
    GatePose used = *pose;
    const bool refined = samd.has_estimate();
    if (refined) used.p_cam_gate_m = samd.estimate();
    previous = used;
    fuser.vision_update(VisionMeasurement{used, cam.T_body_cam, 0.9, refined, t});

    const double r = truth.range_m();
    const double e_pnp = pose->range_m() - r;
    const double e_samd = used.range_m() - r;
    if (r >= 15.0 && r <= 30.0) {
      ++st.frames_far;
      if (refined) ++st.refined_far;
      st.pnp_err.push_back(e_pnp);
      st.samd_err.push_back(e_samd);
      // The refined position's direction is the current frame's bearing: check it too.
      CHECK(test::angle_between(used.p_cam_gate_m.normalized(), truth.p_cam_gate_m.normalized()) < deg(0.5));
    } else if (r >= 5.0 && r < 15.0) {
      st.pnp_near.push_back(e_pnp);
      st.samd_near.push_back(e_samd);
    }
  }
}

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

}  // namespace

TEST_CASE("the size cue recovers the range of exactly projected gates") {
  const Camera cam;
  const GateModel gate;
  std::mt19937 rng(1);
  for (double range : {5.0, 12.0, 25.0, 40.0}) {
    for (double yaw : {0.0, 25.0, -40.0}) {
      const GatePose truth = test::gate_pose(range, deg(15.0), deg(-8.0), deg(yaw), deg(10.0));
      const GateCorners c = test::project_corners(cam, gate, truth, 0.0, rng);
      std::array<Eigen::Vector2d, 4> x;
      for (std::size_t i = 0; i < 4; ++i) x[i] = SquarePnpSolver::undistort_normalized(cam, c.px[i]);
      double a2 = 0.0;
      for (std::size_t i = 0; i < 4; ++i) a2 += x[i].x() * x[(i + 1) % 4].y() - x[(i + 1) % 4].x() * x[i].y();
      const double r = SamdDepthRefiner::size_range(0.5 * std::abs(a2), truth.p_cam_gate_m.normalized(),
                                                    truth.R_cam_gate.col(2), gate.inner_size_m);
      INFO("range " << range << " yaw " << yaw);
      CHECK(std::abs(r - range) / range < 2e-3);
    }
  }
}

TEST_CASE("SAMD range RMSE at 15-30 m is at least 30% lower than raw PnP on a 10 m/s approach") {
  ApproachStats st;
  for (unsigned seed = 1; seed <= 4; ++seed) {
    for (double yaw : {0.0, deg(20.0), deg(-35.0)}) approach(seed, yaw, SamdConfig{}, false, 0.5, st);
  }
  const double pnp = test::rms(st.pnp_err);
  const double samd = test::rms(st.samd_err);
  std::printf(
      "SAMD 15-30 m (12 runs, 0.5 px): range RMSE PnP %.3f m (bias %+.3f), SAMD %.3f m (bias %+.3f), "
      "ratio %.2f, refined %d/%d frames\n",
      pnp, mean(st.pnp_err), samd, mean(st.samd_err), samd / pnp, st.refined_far, st.frames_far);
  std::printf("SAMD 5-15 m: range RMSE PnP %.3f m, SAMD %.3f m\n", test::rms(st.pnp_near),
              test::rms(st.samd_near));
  CHECK(st.frames_far > 400);
  CHECK(st.refined_far >= st.frames_far * 9 / 10);
  CHECK(samd <= 0.7 * pnp);
  CHECK(std::abs(mean(st.samd_err)) < std::abs(mean(st.pnp_err)));  // PnP's long-range bias is gone
  CHECK(test::rms(st.samd_near) <= 1.1 * test::rms(st.pnp_near));   // and closer in it does no harm
}

TEST_CASE("velocity telemetry (VQ1) tightens SAMD's motion compensation") {
  ApproachStats plain;
  ApproachStats with_velocity;
  ApproachStats fuser_rate;
  SamdConfig loop;
  loop.use_fuser_rate = true;
  for (unsigned seed = 11; seed <= 14; ++seed) {
    for (double yaw : {deg(10.0), deg(-25.0)}) {
      approach(seed, yaw, SamdConfig{}, false, 0.5, plain);
      approach(seed, yaw, SamdConfig{}, true, 0.5, with_velocity);
      approach(seed, yaw, loop, false, 0.5, fuser_rate);
    }
  }
  const double pnp = test::rms(plain.pnp_err);
  std::printf(
      "SAMD 15-30 m: RMSE PnP %.3f m; SAMD window-only %.3f, + velocity telemetry %.3f, + fuser rate %.3f\n",
      pnp, test::rms(plain.samd_err), test::rms(with_velocity.samd_err), test::rms(fuser_rate.samd_err));
  CHECK(test::rms(plain.samd_err) <= 0.7 * pnp);
  CHECK(test::rms(with_velocity.samd_err) < test::rms(plain.samd_err));
}

namespace {
// Feeds `n` frames of a static gate at `range` (exact corners, `noise` px), 30 Hz.
void feed(SamdDepthRefiner& samd, double range, int n, double& t, double noise, std::mt19937& rng) {
  const Camera cam;
  const GateModel gate;
  SquarePnpSolver solver;
  const GatePose truth = test::gate_pose(range, deg(5.0), 0.0, deg(10.0), 0.0);
  for (int i = 0; i < n; ++i) {
    t += 1.0 / 30.0;
    const GateCorners c = test::project_corners(cam, gate, truth, noise, rng);
    const auto pose = solver.solve(PoseQuery{c, cam, gate, std::optional<GatePose>(truth), t});
    REQUIRE(pose);
    Telemetry tel;
    tel.q_wb = Eigen::Quaterniond::Identity();  // level
    const FusedGate none;
    samd.observe(DepthObservation{c, *pose, cam, gate, tel, DroneState::from_telemetry(tel), none, t});
  }
}
}  // namespace

TEST_CASE("SAMD needs enough consistent samples, and restarts after a range jump") {
  SamdDepthRefiner samd;
  std::mt19937 rng(5);
  double t = 0.0;
  feed(samd, 20.0, static_cast<int>(samd.config().min_samples) - 1, t, 0.3, rng);
  CHECK_FALSE(samd.has_estimate());
  feed(samd, 20.0, 1, t, 0.3, rng);
  REQUIRE(samd.has_estimate());
  CHECK(std::abs(samd.estimate().norm() - 20.0) < 0.4);
  feed(samd, 20.0, 10, t, 0.3, rng);
  REQUIRE(samd.has_estimate());
  CHECK(std::abs(samd.estimate().norm() - 20.0) < 0.25);

  // One frame of another gate (12 m) is an outlier: the estimate stays at 20 m.
  feed(samd, 12.0, 1, t, 0.3, rng);
  REQUIRE(samd.has_estimate());
  CHECK(std::abs(samd.estimate().norm() - 20.0) < 0.3);
  // It persists: the window flushes and follows the new range within a few frames.
  feed(samd, 12.0, 10, t, 0.3, rng);
  REQUIRE(samd.has_estimate());
  CHECK(std::abs(samd.estimate().norm() - 12.0) < 0.2);

  samd.reset();
  CHECK_FALSE(samd.has_estimate());
  feed(samd, 12.0, 1, t, 0.3, rng);
  CHECK_FALSE(samd.has_estimate());

  // A gap longer than the window's age limit empties it.
  feed(samd, 12.0, 10, t, 0.3, rng);
  REQUIRE(samd.has_estimate());
  t += 1.0;
  feed(samd, 12.0, 1, t, 0.3, rng);
  CHECK_FALSE(samd.has_estimate());
}

TEST_CASE("SAMD leaves close range to PnP") {
  SamdDepthRefiner samd;
  std::mt19937 rng(6);
  double t = 0.0;
  feed(samd, 3.0, 12, t, 0.3, rng);
  CHECK_FALSE(samd.has_estimate());
  CHECK(samd.info().range_m > 2.5);  // it did compute one; it just does not claim it
}
