// Rolling-shutter correction (geometry/rolling_shutter.hpp): corners a rolling shutter sees, each at
// its own row's time, moved back to the frame's time from the camera's motion and a first pose.
#include "racetick/geometry/rolling_shutter.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include "estimation/gate_scenario.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

// A gate `range_m` ahead of the camera, turned 25 deg about its vertical axis, 0.4 m right and 0.3 m up.
GatePose gate_ahead(double range_m) {
  GatePose p;
  p.p_cam_gate_m = Eigen::Vector3d(0.4, -0.3, range_m);
  p.R_cam_gate =
      Eigen::AngleAxisd(25.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return p;
}

// Where a rolling shutter sees each inner corner: at the time of the row it lands on (a fixed point:
// the row depends on the time, the time on the row), the camera turned by omega tau and moved by v tau.
GateCorners rolling_view(const Camera& camera, const GatePose& at_frame_time, const CameraMotion& m) {
  GateCorners c;
  const auto model = GateModel{}.inner_corners_gate();
  for (std::size_t k = 0; k < corner_count; ++k) {
    const Eigen::Vector3d p_ref = at_frame_time.p_cam_gate_m + at_frame_time.R_cam_gate * model[k];
    double tau = 0.0;
    Eigen::Vector2d px = camera.project(p_ref);
    for (int it = 0; it < 30; ++it) {
      const Eigen::Matrix3d R = racetick::detail::exp_so3(m.omega_cam_radps * tau);
      px = camera.project(R.transpose() * (p_ref - m.v_cam_mps * tau));
      tau = rolling_row_time_s(camera, px.y());
    }
    c.px[k] = px;
    c.visible[k] = true;
  }
  return c;
}

double max_error_px(const GateCorners& a, const GateCorners& b) {
  double e = 0.0;
  for (std::size_t k = 0; k < corner_count; ++k) e = std::max(e, (a.px[k] - b.px[k]).norm());
  return e;
}

// The corners at the frame's time: exact projections (no noise).
GateCorners projected(const Camera& camera, const GatePose& pose) {
  std::mt19937 rng(1);
  return test::project_corners(camera, GateModel{}, pose, 0.0, rng);
}

}  // namespace

TEST_CASE("rolling shutter: row times run from -readout/2 at the top row to +readout/2 at the bottom") {
  Camera camera;
  camera.rolling_readout_s = 0.016;
  CHECK(rolling_row_time_s(camera, 0.0) == Approx(-0.008));
  CHECK(rolling_row_time_s(camera, camera.intrinsics.height_px - 1.0) == Approx(0.008));
  CHECK(rolling_row_time_s(camera, 0.5 * (camera.intrinsics.height_px - 1.0)) == Approx(0.0).margin(1e-12));
  camera.rolling_readout_s = 0.0;
  CHECK(rolling_row_time_s(camera, 0.0) == 0.0);
}

TEST_CASE("rolling shutter: corners moved to the frame's time from the motion and a first PnP") {
  Camera camera;
  camera.intrinsics.distortion = {-0.12, 0.03, 0.0005, -0.0004, 0.0};
  camera.rolling_readout_s = 0.016;
  SquarePnpSolver pnp;
  const GateModel gate;
  struct Case {
    const char* name;
    double range_m;
    CameraMotion motion;
  };
  for (const Case& c : {Case{"yaw and roll 2 rad/s, hover, 6 m", 6.0, {{0.0, 2.0, 2.0}, {0.0, 0.0, 0.0}}},
                        Case{"25 m/s towards the gate, 4 m", 4.0, {{0.0, 0.0, 0.0}, {0.0, 0.0, 25.0}}},
                        Case{"25 m/s across and 3 rad/s, 8 m", 8.0, {{3.0, -1.0, 0.5}, {20.0, 2.0, 15.0}}}}) {
    INFO(c.name);
    const GatePose truth = gate_ahead(c.range_m);
    const GateCorners at_frame_time = projected(camera, truth);
    const GateCorners seen = rolling_view(camera, truth, c.motion);
    const double raw_px = max_error_px(seen, at_frame_time);
    const auto first = pnp.solve(PoseQuery{seen, camera, gate, std::nullopt, 0.0});
    REQUIRE(first);
    const GateCorners corrected = to_reference_time(seen, camera, gate, *first, c.motion);
    const double corrected_px = max_error_px(corrected, at_frame_time);
    const auto second = pnp.solve(PoseQuery{corrected, camera, gate, std::nullopt, 0.0});
    REQUIRE(second);
    const double raw_range_err = (first->p_cam_gate_m - truth.p_cam_gate_m).norm() / c.range_m;
    const double corrected_range_err = (second->p_cam_gate_m - truth.p_cam_gate_m).norm() / c.range_m;
    WARN(c.name << ": corners off by " << raw_px << " px raw, " << corrected_px << " px corrected; PnP "
                << 100.0 * raw_range_err << " % -> " << 100.0 * corrected_range_err << " % of range");
    CHECK(raw_px > 1.5);                 // the shutter matters here
    CHECK(corrected_px < 0.1 * raw_px);  // and the correction removes it
    CHECK(corrected_range_err < 0.5 * raw_range_err + 0.002);
  }
}

TEST_CASE(
    "rolling shutter: no readout or no motion leaves the corners as seen, and a corner behind the camera is "
    "kept") {
  Camera camera;
  const GatePose truth = gate_ahead(5.0);
  const GateCorners seen = projected(camera, truth);
  const CameraMotion moving{{0.0, 2.0, 0.0}, {0.0, 0.0, 20.0}};
  CHECK(max_error_px(to_reference_time(seen, camera, GateModel{}, truth, moving), seen) == 0.0);
  camera.rolling_readout_s = 0.016;
  CHECK(max_error_px(to_reference_time(seen, camera, GateModel{}, truth, CameraMotion{}), seen) < 1e-9);
  GatePose behind = truth;
  behind.p_cam_gate_m.z() = -5.0;
  CHECK(max_error_px(to_reference_time(seen, camera, GateModel{}, behind, moving), seen) == 0.0);
}

TEST_CASE("rolling shutter: the camera's motion from the gyro and the drone state, in the camera frame") {
  Camera camera;  // the default mount: camera z forward and 20 deg up, x right, y down
  DroneState drone;
  drone.attitude_valid = drone.velocity_valid = true;
  drone.v_world_ned_mps = Eigen::Vector3d(10.0, 0.0, 0.0);  // north, the nose's direction
  const CameraMotion m = camera_motion(camera, Eigen::Vector3d(0.0, 0.0, 1.0), drone);  // yawing right
  // Yaw right about body z (down) is a turn about the camera's y (down) axis, tilted 20 deg.
  CHECK(m.omega_cam_radps.y() == Approx(std::cos(20.0 * std::numbers::pi / 180.0)));
  // Flying along the nose moves the camera forward (+z) and, tilted up, down in its frame (+y).
  CHECK(m.v_cam_mps.z() == Approx(10.0 * std::cos(20.0 * std::numbers::pi / 180.0)));
  CHECK(m.v_cam_mps.y() == Approx(10.0 * std::sin(20.0 * std::numbers::pi / 180.0)));
  drone.velocity_valid = false;
  CHECK(camera_motion(camera, Eigen::Vector3d::Zero(), drone).v_cam_mps.isZero());
}
