// Domain randomisation (sim/domain_randomisation.hpp) and the dataset labels (sim/gate_dataset.hpp):
// randomised frames are deterministic per (seed, frame), vary from frame to frame, keep the exact
// geometric truth of the unrandomised renderer, and the label line follows the YOLO pose layout in the
// image's corner order (mirrored for a gate seen from its back).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "racetick/sim/gate_dataset.hpp"
#include "racetick/sim/lens_distortion.hpp"
#include "racetick/sim/renderer.hpp"
#include "support/catch.hpp"

using namespace racetick;
using namespace racetick::sim;

namespace {

Track dr_track() {
  Track t;
  t.name = "dr";
  t.gates.push_back(GateSpec{0, Eigen::Vector3d(10.0, 0.0, -2.0), 0.0, 0.0, 0.0});
  t.gates.push_back(GateSpec{1, Eigen::Vector3d(22.0, 3.0, -2.5), 0.3, 0.0, 0.0});
  return t;
}

Eigen::Isometry3d dr_pose(double north, double east, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(-20.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitY()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(north, east, -2.0);
  return T;
}

RenderConfig dr_config(bool randomise) {
  RenderConfig c;
  c.look = Look::vq2;
  c.randomise.enabled = randomise;
  return c;
}

std::vector<double> split_numbers(const std::string& line) {
  std::istringstream ss(line);
  std::vector<double> v;
  for (double x; ss >> x;) v.push_back(x);
  return v;
}

}  // namespace

TEST_CASE("domain randomisation: deterministic per frame, different from frame to frame") {
  Renderer a(Camera::ai_grand_prix(), GateModel{}, dr_config(true), 5);
  Renderer b(Camera::ai_grand_prix(), GateModel{}, dr_config(true), 5);
  const Track t = dr_track();
  cv::Mat fa, fb, fc;
  a.render(t, dr_pose(0, 0, 0), 3, fa);
  b.render(t, dr_pose(0, 0, 0), 3, fb);
  CHECK(cv::norm(fa, fb, cv::NORM_INF) == 0.0);
  b.render(t, dr_pose(0, 0, 0), 4, fc);  // another frame index: another style
  CHECK(cv::norm(fa, fc, cv::NORM_L1) / static_cast<double>(fa.total()) > 5.0);
  // The gate-like distractors are placed beside the look's own.
  CHECK(a.distractors().size() > static_cast<std::size_t>(Renderer::vq2_distractors));
}

TEST_CASE("domain randomisation: the gates' geometric truth is the unrandomised renderer's") {
  Renderer plain(Camera::ai_grand_prix(), GateModel{}, dr_config(false), 9);
  Renderer dr(Camera::ai_grand_prix(), GateModel{}, dr_config(true), 9);
  const Track t = dr_track();
  cv::Mat f0, f1;
  int compared = 0;
  for (std::uint64_t k = 0; k < 12; ++k) {
    const Eigen::Isometry3d T = dr_pose(-2.0 + 0.5 * static_cast<double>(k), 0.3 * static_cast<double>(k % 3),
                                        0.02 * static_cast<double>(k));
    const FrameTruth a = plain.render(t, T, k, f0);
    const FrameTruth b = dr.render(t, T, k, f1);
    REQUIRE(a.gates.size() == b.gates.size());
    for (std::size_t i = 0; i < a.gates.size(); ++i) {
      CHECK(a.gates[i].gate_id == b.gates[i].gate_id);
      for (std::size_t c = 0; c < 4; ++c)
        CHECK((a.gates[i].inner_corners_px[c] - b.gates[i].inner_corners_px[c]).norm() == 0.0);
      CHECK(a.gates[i].bbox.cx == b.gates[i].bbox.cx);
      CHECK(a.gates[i].bbox.w == b.gates[i].bbox.w);
      ++compared;
    }
  }
  CHECK(compared >= 12);
}

TEST_CASE("domain randomisation: per-corner visibility, fully visible = all four visible") {
  Renderer r(Camera::ai_grand_prix(), GateModel{}, dr_config(false), 2);
  cv::Mat f;
  const FrameTruth truth = r.render(dr_track(), dr_pose(0, 0, 0), 0, f);
  REQUIRE_FALSE(truth.gates.empty());
  for (const GateTruth& g : truth.gates) {
    bool all = g.in_front;
    for (std::size_t c = 0; c < 4; ++c) {
      CHECK((!g.corner_visible[c] || g.corner_in_image[c]));
      all = all && g.corner_visible[c];
    }
    CHECK(all == g.fully_visible);
  }
}

TEST_CASE("dataset labels: YOLO pose line, TL TR BR BL as the image shows them, mirrored from the back") {
  GateTruth g;
  g.in_front = true;
  g.bbox = BBoxNorm{0.5, 0.5, 0.25, 0.5};
  g.inner_corners_px = {Eigen::Vector2d(240, 90), Eigen::Vector2d(400, 90), Eigen::Vector2d(400, 270),
                        Eigen::Vector2d(240, 270)};
  g.corner_in_image = {true, true, true, true};
  g.corner_visible = {true, true, false, true};
  g.p_cam_gate_m = Eigen::Vector3d(0, 0, 5);  // camera on the gate's -z side: its front
  const auto v = split_numbers(yolo_pose_label(g, 640, 360));
  REQUIRE(v.size() == 17);
  CHECK(v[0] == 0);
  CHECK(v[3] == Approx(0.25));
  CHECK(v[5] == Approx(240.0 / 640));  // TL x
  CHECK(v[7] == 2);                    // TL visible
  CHECK(v[13] == 1);                   // BR in the image, occluded
  CHECK(clockwise_on_screen(g.inner_corners_px));
  // From the back (the gate turned around): the gate frame's TR is the image's TL.
  g.R_cam_gate = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitY()).toRotationMatrix();
  g.inner_corners_px = {Eigen::Vector2d(400, 90), Eigen::Vector2d(240, 90), Eigen::Vector2d(240, 270),
                        Eigen::Vector2d(400, 270)};
  CHECK_FALSE(clockwise_on_screen(g.inner_corners_px));
  const auto m = split_numbers(yolo_pose_label(g, 640, 360));
  CHECK(m[5] == Approx(240.0 / 640));   // image TL = the gate frame's TR
  CHECK(m[11] == Approx(400.0 / 640));  // image BR = the gate frame's BL
  CHECK(m[13] == 2);
  CHECK(m[16] == 1);  // the occluded gate-frame BR is the image's BL
}

TEST_CASE("dataset poses: racing attitudes roll about the body's x axis, off by default draw for draw") {
  const Track track = dr_track();
  // Off: the same poses as a generator without the option (same draws from the same seed).
  Rng a(7), b(7);
  for (int i = 0; i < 50; ++i)
    CHECK(dataset_pose(track, a).matrix().isApprox(dataset_pose(track, b, RacingRoll{}).matrix(), 0.0));
  // On for every pose: the nose keeps the base pose's direction, the bank spreads to +-100 deg.
  constexpr double max_roll = 100.0 * std::numbers::pi / 180.0;
  int past_45 = 0, total = 0;
  double widest = 0.0;
  for (int i = 0; i < 400; ++i) {
    Rng base_rng(1000 + static_cast<std::uint64_t>(i)), rolled_rng(1000 + static_cast<std::uint64_t>(i));
    const Eigen::Isometry3d base = dataset_pose(track, base_rng);
    const Eigen::Isometry3d rolled = dataset_pose(track, rolled_rng, RacingRoll{1.0, max_roll});
    CHECK((rolled.translation() - base.translation()).norm() == Approx(0.0).margin(1e-12));
    CHECK((rolled.linear().col(0) - base.linear().col(0)).norm() == Approx(0.0).margin(1e-12));
    // The extra roll: the angle between the two body y axes, about the shared x axis.
    const Eigen::Vector3d yb = base.linear().col(1), yr = rolled.linear().col(1);
    const double extra = std::atan2(yb.cross(yr).dot(base.linear().col(0)), yb.dot(yr));
    CHECK(std::abs(extra) <= max_roll + 1e-9);
    widest = std::max(widest, std::abs(extra));
    past_45 += std::abs(extra) > 0.25 * std::numbers::pi ? 1 : 0;
    ++total;
  }
  CHECK(widest > 0.95 * max_roll);
  CHECK(past_45 > total / 2);  // uniform in +-100 deg: 55 % past 45 deg
}

TEST_CASE("random lenses: seeded, inside the spread, barrel and pincushion, never folding over the image") {
  const CameraIntrinsics in = Camera::ai_grand_prix().intrinsics;
  CameraIntrinsics folding = in;
  folding.distortion = {-0.5, 0.0, 0.0, 0.0, 0.0};  // slope 1 - 1.5 r^2: zero at r 0.82, inside the image
  CHECK_FALSE(radial_map_monotone(folding));
  CHECK(radial_map_monotone(in));
  const LensDistortionSpread spread;
  Rng a(7), b(7), c(8);
  CHECK(random_lens_distortion(in, a) == random_lens_distortion(in, b));
  CHECK(random_lens_distortion(in, a) != random_lens_distortion(in, c));
  int barrel = 0, pincushion = 0;
  for (int i = 0; i < 200; ++i) {
    CameraIntrinsics drawn = in;
    drawn.distortion = random_lens_distortion(in, a);
    INFO("draw " << i << ": k1 " << drawn.distortion[0] << ", k2 " << drawn.distortion[1]);
    REQUIRE(drawn.has_distortion());
    CHECK(radial_map_monotone(drawn));
    CHECK(drawn.distortion[0] >= spread.k1_min);
    CHECK(drawn.distortion[0] <= spread.k1_max);
    CHECK(std::abs(drawn.distortion[2]) <= spread.tangential_max);
    CHECK(drawn.distortion[4] == 0.0);
    // The image's corner undistorted and seen through the lens again: the library's fixed-point
    // undistortion (20 iterations) inverts it (within 0.0013 px for the strongest of these draws).
    Camera cam = Camera::ai_grand_prix();
    cam.intrinsics = drawn;
    const Eigen::Vector2d corner_px(0.0, 0.0);
    const Eigen::Vector2d n = cam.undistort_normalized(corner_px);
    CHECK((cam.project(Eigen::Vector3d(n.x(), n.y(), 1.0)) - corner_px).norm() < 0.01);
    (drawn.distortion[0] < 0.0 ? barrel : pincushion) += 1;
  }
  CHECK(barrel > 100);
  CHECK(pincushion > 10);
}
