#include "racetick/geometry/square_pnp.hpp"

#include <cstdio>
#include <random>
#include <vector>

#include "estimation/gate_scenario.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::deg;

namespace {

std::optional<GatePose> solve(SquarePnpSolver& s, const GateCorners& c, const Camera& cam,
                              const std::optional<GatePose>& prev = std::nullopt) {
  const GateModel gate;
  return s.solve(PoseQuery{c, cam, gate, prev, 0.0});
}

GateCorners exact(const Camera& cam, const GatePose& truth) {
  std::mt19937 rng(1);
  return test::project_corners(cam, GateModel{}, truth, 0.0, rng);
}

Camera distorted_camera() {
  Camera cam;
  cam.intrinsics.distortion = {-0.28, 0.09, 0.0012, -0.0008, -0.012};
  return cam;
}

}  // namespace

TEST_CASE("exact corners give the exact pose, in the TL TR BR BL / gate-y-down convention") {
  const Camera cam;
  SquarePnpSolver solver;
  // A gate right ahead, facing the camera: R_cam_gate = I, TL is up-left in the image.
  const GatePose ahead = test::gate_pose(6.0, 0.0, 0.0, 0.0, 0.0);
  const GateCorners c = exact(cam, ahead);
  REQUIRE(c.px[0].x() < c.px[1].x());  // TL left of TR
  REQUIRE(c.px[0].y() < c.px[3].y());  // TL above BL
  auto pose = solve(solver, c, cam);
  REQUIRE(pose);
  CHECK((pose->p_cam_gate_m - ahead.p_cam_gate_m).norm() < 1e-6);
  CHECK((pose->R_cam_gate - Eigen::Matrix3d::Identity()).norm() < 1e-6);
  CHECK(pose->reprojection_error_px < 1e-6);

  // Oblique poses, all methods.
  for (PnpMethod m :
       {PnpMethod::ippe_square_eigen, PnpMethod::ippe_square, PnpMethod::iterative, PnpMethod::sqpnp}) {
    SquarePnpSolver s(SquarePnpConfig{m});
    for (double yaw : {-50.0, -20.0, 35.0}) {
      for (double pitch : {-20.0, 15.0}) {
        const GatePose truth = test::gate_pose(8.0, deg(10.0), deg(-6.0), deg(yaw), deg(pitch));
        auto p = solve(s, exact(cam, truth), cam, truth);
        INFO(to_string(m) << " yaw " << yaw << " pitch " << pitch);
        REQUIRE(p);
        CHECK((p->p_cam_gate_m - truth.p_cam_gate_m).norm() < 1e-5);
        CHECK((p->R_cam_gate - truth.R_cam_gate).norm() < 1e-5);
      }
    }
  }
}

TEST_CASE("distorted corners are undistorted with the camera's model") {
  const Camera cam = distorted_camera();
  SquarePnpSolver solver;
  const GatePose truth = test::gate_pose(5.0, deg(25.0), deg(12.0), deg(30.0), deg(-10.0));
  const GateCorners c = exact(cam, truth);
  REQUIRE(c.complete());
  // The undistortion inverts Camera::project.
  const Eigen::Vector3d p = truth.p_cam_gate_m;
  const Eigen::Vector2d n = SquarePnpSolver::undistort_normalized(cam, cam.project(p));
  CHECK(std::abs(n.x() - p.x() / p.z()) < 1e-9);
  CHECK(std::abs(n.y() - p.y() / p.z()) < 1e-9);
  auto pose = solve(solver, c, cam, truth);
  REQUIRE(pose);
  CHECK((pose->p_cam_gate_m - truth.p_cam_gate_m).norm() < 1e-5);
  CHECK(pose->reprojection_error_px < 1e-4);
  // Ignoring the distortion would put the gate somewhere else.
  Camera pinhole = cam;
  pinhole.intrinsics.distortion = {0, 0, 0, 0, 0};
  SquarePnpSolver naive;
  auto wrong = solve(naive, c, pinhole, truth);
  REQUIRE(wrong);
  CHECK((wrong->p_cam_gate_m - truth.p_cam_gate_m).norm() > 0.1);
}

TEST_CASE("position error stays within 3% of range up to 15 m with 0.4 px corner noise") {
  const Camera cam;
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (PnpMethod m : {PnpMethod::ippe_square_eigen, PnpMethod::ippe_square, PnpMethod::sqpnp}) {
    SquarePnpSolver solver(SquarePnpConfig{m});
    std::vector<double> rel;
    int solved = 0;
    int trials = 0;
    for (double range = 2.0; range <= 15.0; range += 0.5) {
      for (int k = 0; k < 60; ++k) {
        const GatePose truth = test::gate_pose(range, deg(25.0) * u(rng), deg(12.0) * u(rng),
                                               deg(40.0) * u(rng), deg(15.0) * u(rng));
        const GateCorners c = test::project_corners(cam, GateModel{}, truth, 0.4, rng);
        if (!c.complete()) continue;
        ++trials;
        // The previous pose is last frame's truth: what the tick gives once the track is held.
        auto p = solve(solver, c, cam, truth);
        if (!p) continue;
        ++solved;
        rel.push_back((p->p_cam_gate_m - truth.p_cam_gate_m).norm() / range);
      }
    }
    const double p50 = test::percentile(rel, 0.5);
    const double p95 = test::percentile(rel, 0.95);
    const double worst = test::percentile(rel, 1.0);
    std::printf("PnP %s 2-15 m, 0.4 px: rel. position error p50 %.4f p95 %.4f max %.4f (%d/%d solved)\n",
                to_string(m), p50, p95, worst, solved, trials);
    INFO(to_string(m));
    CHECK(solved == trials);
    CHECK(p95 <= 0.03);
    CHECK(p50 <= 0.01);
  }
}

TEST_CASE("the ambiguity of a near-fronto-parallel gate is resolved by the previous pose") {
  const Camera cam;
  std::mt19937 rng(7);
  SquarePnpSolver solver;
  int right_with_prev = 0;
  int right_without = 0;
  int decided_by_prev = 0;
  const int n = 400;
  for (int k = 0; k < n; ++k) {
    // 12 m away, turned 12 deg: at this size (40 px) the mirrored solution fits the noisy corners
    // about as well as the true one.
    const GatePose truth = test::gate_pose(12.0, deg(5.0), deg(-3.0), deg(12.0), deg(4.0));
    const GateCorners c = test::project_corners(cam, GateModel{}, truth, 0.5, rng);
    // Previous pose: the truth a frame ago, seen with a couple of degrees of error.
    GatePose prev = truth;
    prev.R_cam_gate =
        Eigen::AngleAxisd(deg(3.0), Eigen::Vector3d(0.3, 1.0, 0.1).normalized()) * truth.R_cam_gate;
    // Right = the chosen branch is the one whose normal is nearer the truth's.
    const Eigen::Vector3d n_true = truth.R_cam_gate.col(2);
    const auto right_branch = [&](const GatePose& chosen) {
      const auto& d = solver.diagnostics();
      REQUIRE(d.solutions == 2);
      const GatePose& other = d.candidates[static_cast<std::size_t>(1 - d.chosen)];
      return test::angle_between(chosen.R_cam_gate.col(2), n_true) <
             test::angle_between(other.R_cam_gate.col(2), n_true);
    };
    auto with = solve(solver, c, cam, prev);
    REQUIRE(with);
    if (solver.diagnostics().decided_by_previous) ++decided_by_prev;
    if (right_branch(*with)) ++right_with_prev;
    auto without = solve(solver, c, cam);
    REQUIRE(without);
    if (right_branch(*without)) ++right_without;
  }
  std::printf(
      "ambiguity at 12 m, 12 deg: right branch %d/%d with previous, %d/%d by error alone (%d flips)\n",
      right_with_prev, n, right_without, n, decided_by_prev);
  CHECK(right_with_prev >= n * 97 / 100);
  CHECK(right_without < right_with_prev);  // the previous pose is what made the difference
  CHECK(decided_by_prev > 0);
}

TEST_CASE("a clearly better solution wins over a misleading previous pose") {
  const Camera cam;
  SquarePnpSolver solver;
  // Close and strongly turned: the mirrored solution reprojects badly.
  const GatePose truth = test::gate_pose(3.0, deg(5.0), 0.0, deg(45.0), 0.0);
  const GateCorners c = exact(cam, truth);
  GatePose misleading = truth;
  misleading.R_cam_gate = Eigen::AngleAxisd(deg(-45.0), Eigen::Vector3d::UnitY()).toRotationMatrix();
  auto p = solve(solver, c, cam, misleading);
  REQUIRE(p);
  CHECK(test::angle_between(p->R_cam_gate.col(2), truth.R_cam_gate.col(2)) < deg(1.0));
  CHECK_FALSE(solver.diagnostics().decided_by_previous);
  REQUIRE(solver.diagnostics().solutions == 2);
  CHECK(solver.diagnostics().reprojection_px[1 - solver.diagnostics().chosen] > 1.0);
}

TEST_CASE("degenerate corner sets are rejected") {
  using O = SquarePnpDiagnostics::Outcome;
  const Camera cam;
  SquarePnpSolver solver;
  const GateCorners good = exact(cam, test::gate_pose(6.0, 0.0, 0.0, deg(10.0), 0.0));
  REQUIRE(solve(solver, good, cam));

  GateCorners partial = good;
  partial.visible[2] = false;
  CHECK_FALSE(solve(solver, partial, cam));
  CHECK(solver.diagnostics().outcome == O::not_complete);

  GateCorners nan = good;
  nan.px[1].x() = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(solve(solver, nan, cam));
  CHECK(solver.diagnostics().outcome == O::not_finite);

  GateCorners outside = good;
  outside.px[1].x() = 650.0;
  CHECK_FALSE(solve(solver, outside, cam));
  CHECK(solver.diagnostics().outcome == O::out_of_image);

  GateCorners tiny = exact(cam, test::gate_pose(150.0, 0.0, 0.0, 0.0, 0.0));  // 3 px wide
  CHECK_FALSE(solve(solver, tiny, cam));
  CHECK(solver.diagnostics().outcome == O::too_small);

  GateCorners collinear = good;
  collinear.px = {Eigen::Vector2d(100, 100), Eigen::Vector2d(150, 101), Eigen::Vector2d(200, 102),
                  Eigen::Vector2d(250, 103)};
  CHECK_FALSE(solve(solver, collinear, cam));
  CHECK(solver.diagnostics().outcome == O::degenerate);

  GateCorners crossed = good;  // TR and BR swapped: a bow tie
  std::swap(crossed.px[1], crossed.px[2]);
  CHECK_FALSE(solve(solver, crossed, cam));
  CHECK(solver.diagnostics().outcome == O::self_intersecting);

  GateCorners mirrored = good;  // TR TL BL BR: the wrong winding
  std::swap(mirrored.px[0], mirrored.px[1]);
  std::swap(mirrored.px[2], mirrored.px[3]);
  CHECK_FALSE(solve(solver, mirrored, cam));
  CHECK(solver.diagnostics().outcome == O::self_intersecting);

  GateCorners not_square = good;  // a convex quad no square gate can project to
  not_square.px = {Eigen::Vector2d(300, 170), Eigen::Vector2d(340, 172), Eigen::Vector2d(420, 260),
                   Eigen::Vector2d(250, 190)};
  CHECK_FALSE(solve(solver, not_square, cam));
}

TEST_CASE("the Eigen IPPE gives OpenCV's IPPE_SQUARE solutions, both branches") {
  const Camera cam = distorted_camera();
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  SquarePnpSolver eigen_ippe(SquarePnpConfig{PnpMethod::ippe_square_eigen});
  SquarePnpSolver cv_ippe(SquarePnpConfig{PnpMethod::ippe_square});
  int compared = 0;
  double worst_t = 0.0;
  double worst_r = 0.0;
  for (int k = 0; k < 300; ++k) {
    const GatePose truth = test::gate_pose(2.0 + 28.0 * 0.5 * (u(rng) + 1.0), deg(25.0) * u(rng),
                                           deg(12.0) * u(rng), deg(50.0) * u(rng), deg(20.0) * u(rng));
    const GateCorners c = test::project_corners(cam, GateModel{}, truth, 0.5, rng);
    if (!c.complete()) continue;
    const auto a = solve(eigen_ippe, c, cam);
    const auto b = solve(cv_ippe, c, cam);
    REQUIRE(a.has_value() == b.has_value());
    if (!a) continue;
    ++compared;
    const auto& da = eigen_ippe.diagnostics();
    const auto& db = cv_ippe.diagnostics();
    REQUIRE(da.solutions == 2);
    REQUIRE(db.solutions == 2);
    // Same two solutions (in either order), so the same choice.
    for (std::size_t i = 0; i < 2; ++i) {
      double best_t = 1e9;
      double best_r = 1e9;
      for (std::size_t j = 0; j < 2; ++j) {
        const double dt = (da.candidates[i].p_cam_gate_m - db.candidates[j].p_cam_gate_m).norm();
        if (dt < best_t) {
          best_t = dt;
          best_r = (da.candidates[i].R_cam_gate - db.candidates[j].R_cam_gate).norm();
        }
      }
      worst_t = std::max(worst_t, best_t / truth.range_m());
      worst_r = std::max(worst_r, best_r);
    }
    CHECK((a->p_cam_gate_m - b->p_cam_gate_m).norm() < 1e-6 * truth.range_m());
  }
  std::printf(
      "Eigen vs OpenCV IPPE_SQUARE over %d noisy poses: max rel. translation diff %.2e, max |dR| %.2e\n",
      compared, worst_t, worst_r);
  CHECK(compared > 250);
  CHECK(worst_t < 1e-7);
  CHECK(worst_r < 1e-7);
}
