#include <cmath>
#include <numbers>

#include "racetick/core/camera.hpp"
#include "support/catch.hpp"

using racetick::Camera;

TEST_CASE("default camera is the AI Grand Prix qualifier camera") {
  const Camera cam = Camera::ai_grand_prix();
  CHECK(cam.intrinsics.width_px == 640);
  CHECK(cam.intrinsics.height_px == 360);
  CHECK(cam.intrinsics.fx_px == 320.0);
  CHECK(cam.intrinsics.fy_px == 320.0);
  CHECK(cam.intrinsics.cx_px == 320.0);
  CHECK(cam.intrinsics.cy_px == 180.0);
  CHECK_FALSE(cam.intrinsics.has_distortion());
  CHECK(cam.rate_hz == 30.0);
}

TEST_CASE("camera mount maps optical axes onto FRD with a 20 degree up-tilt") {
  const Camera cam;
  const Eigen::Matrix3d R = cam.T_body_cam.linear();
  // Camera x (image right) is body right, whatever the tilt.
  CHECK((R * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm() < 1e-12);
  // The optical axis points forward and 20 deg up (negative body z is up in FRD).
  const Eigen::Vector3d axis = R * Eigen::Vector3d::UnitZ();
  const double tilt = 20.0 * std::numbers::pi / 180.0;
  CHECK(axis.x() == Approx(std::cos(tilt)));
  CHECK(axis.z() == Approx(-std::sin(tilt)));
  CHECK(R.determinant() == Approx(1.0));
}

TEST_CASE("a point straight ahead of the body images below the centre of an up-tilted camera") {
  const Camera cam;
  const Eigen::Vector3d p_body(10.0, 0.0, 0.0);
  const Eigen::Vector3d p_cam = cam.T_body_cam.inverse() * p_body;
  const Eigen::Vector2d px = cam.project(p_cam);
  CHECK(px.x() == Approx(320.0));
  CHECK(px.y() == Approx(180.0 + 320.0 * std::tan(20.0 * std::numbers::pi / 180.0)));
}

TEST_CASE("projection with zero distortion equals the pinhole, bearing inverts it") {
  const Camera cam;
  const Eigen::Vector3d p(1.3, -0.4, 7.5);
  const Eigen::Vector2d a = cam.project(p);
  const Eigen::Vector2d b = cam.project_pinhole(p);
  CHECK((a - b).norm() < 1e-12);
  CHECK((cam.bearing_pinhole(a) - p.normalized()).norm() < 1e-12);
}

TEST_CASE("barrel distortion pulls off-centre points towards the centre") {
  Camera cam;
  cam.intrinsics.distortion = {-0.2, 0.0, 0.0, 0.0, 0.0};
  const Eigen::Vector3d p(2.0, 1.0, 4.0);
  const Eigen::Vector2d d = cam.project(p);
  const Eigen::Vector2d u = cam.project_pinhole(p);
  const Eigen::Vector2d c(cam.intrinsics.cx_px, cam.intrinsics.cy_px);
  CHECK((d - c).norm() < (u - c).norm());
}
