// The one gate projection (sim/gate_projection.hpp) behind the renderer's ground truth and the truth
// stages, against hand-computed pixels on the default pinhole camera (f = 320 px, centre 320, 180):
// per-corner depth rule, image bounds, facing.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <numbers>

#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/sim/gate_projection.hpp"
#include "support/catch.hpp"

using racetick::Camera;
using racetick::GateModel;
using racetick::sim::GateProjection;
using racetick::sim::project_gate;

namespace {
// Gate at t_cam (camera frame), turned by `angle_rad` about the camera's y axis.
Eigen::Isometry3d gate_pose(const Eigen::Vector3d& t_cam, double angle_rad = 0.0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = t_cam;
  return T;
}
}  // namespace

TEST_CASE("a gate 5 m straight ahead: corners 320 +- 48, 180 +- 48 px, all in front and in the image") {
  // Inner half-size 0.75 m at 5 m: 320 * 0.75 / 5 = 48 px from the centre.
  const GateProjection p = project_gate(Camera::ai_grand_prix(), GateModel{}, gate_pose({0, 0, 5}), 0.3);
  const std::array<Eigen::Vector2d, racetick::corner_count> want{
      // TL TR BR BL
      Eigen::Vector2d(272, 132), Eigen::Vector2d(368, 132), Eigen::Vector2d(368, 228),
      Eigen::Vector2d(272, 228)};
  for (std::size_t k = 0; k < want.size(); ++k) {
    INFO("corner " << k);
    CHECK(p.corners_px[k].x() == Approx(want[k].x()));
    CHECK(p.corners_px[k].y() == Approx(want[k].y()));
    CHECK(p.corners_cam_m[k].z() == Approx(5.0));
    CHECK(p.in_front[k]);
    CHECK(p.in_image[k]);
  }
  CHECK(p.all_in_front);
  CHECK(p.corners_in_image() == 4);
  CHECK(p.facing);
}

TEST_CASE("the depth limit is the caller's: a corner at exactly the limit is in front, beyond it not") {
  const GateProjection at = project_gate(Camera::ai_grand_prix(), GateModel{}, gate_pose({0, 0, 5}), 5.0);
  CHECK(at.all_in_front);
  const GateProjection beyond = project_gate(Camera::ai_grand_prix(), GateModel{}, gate_pose({0, 0, 5}), 5.1);
  CHECK_FALSE(beyond.all_in_front);
  CHECK(beyond.corners_in_image() == 0);
}

TEST_CASE("a gate turned 60 deg at 1 m: near corners at 0.35 m depth leave the image, far ones stay") {
  // Turned about camera y by 60 deg: a corner at gate x = +-0.75 lies at depth 1 -+ 0.75 sin 60
  // (0.3505 m right, 1.6495 m left) and camera x = +-0.75 cos 60 = +-0.375 m.
  const double s60 = std::sin(std::numbers::pi / 3.0);
  const GateProjection p =
      project_gate(Camera::ai_grand_prix(), GateModel{}, gate_pose({0, 0, 1}, std::numbers::pi / 3.0), 0.3);
  CHECK(p.corners_cam_m[0].z() == Approx(1.0 + 0.75 * s60));  // TL
  CHECK(p.corners_cam_m[1].z() == Approx(1.0 - 0.75 * s60));  // TR
  CHECK(p.all_in_front);
  // TL: x = 320 - 320 * 0.375 / 1.6495 = 247.25, y = 180 - 320 * 0.75 / 1.6495 = 34.50 px.
  CHECK(p.corners_px[0].x() == Approx(320.0 - 320.0 * 0.375 / (1.0 + 0.75 * s60)));
  CHECK(p.corners_px[0].y() == Approx(180.0 - 320.0 * 0.75 / (1.0 + 0.75 * s60)));
  CHECK(p.in_image[0]);
  CHECK_FALSE(p.in_image[1]);  // TR: x = 320 + 342 px, beyond the right border
  CHECK_FALSE(p.in_image[2]);
  CHECK(p.in_image[3]);
  CHECK(p.corners_in_image() == 2);
  CHECK(p.facing);

  // With a 0.4 m limit the near corners are behind it.
  const GateProjection q =
      project_gate(Camera::ai_grand_prix(), GateModel{}, gate_pose({0, 0, 1}, std::numbers::pi / 3.0), 0.4);
  CHECK_FALSE(q.all_in_front);
  CHECK(q.in_front[0]);
  CHECK_FALSE(q.in_front[1]);
  CHECK_FALSE(q.in_front[2]);
  CHECK(q.in_front[3]);
}

TEST_CASE("a gate seen from behind does not face the camera") {
  const GateProjection p =
      project_gate(Camera::ai_grand_prix(), GateModel{}, gate_pose({0, 0, 5}, std::numbers::pi), 0.3);
  CHECK_FALSE(p.facing);
  CHECK(p.corners_in_image() == 4);  // still in the image: facing is the caller's rule
}
