#include <cmath>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <set>
#include <string>

#include "racetick/sim/renderer.hpp"
#include "support/catch.hpp"

using racetick::Camera;
using racetick::GateModel;
using namespace racetick::sim;

namespace {
Track one_gate_track(double north = 8.0, double down = -2.0, double yaw = 0.0) {
  Track t;
  t.name = "one";
  t.gates.push_back(GateSpec{3, Eigen::Vector3d(north, 0.0, down), yaw, 0.0, 0.0});
  t.start_p_world_ned_m = Eigen::Vector3d(0, 0, -2);
  return t;
}

// Body pose at p, yaw, pitch (FRD: + nose up).
Eigen::Isometry3d body_pose(const Eigen::Vector3d& p, double yaw, double pitch = 0.0, double roll = 0.0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() =
      (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  T.translation() = p;
  return T;
}

bool is_orange(const cv::Vec3b& c) {
  return c[2] > 190 && c[1] > 90 && c[1] < 200 && c[0] < 90;
}

double orange_fraction(const cv::Mat& img, const cv::Rect& roi) {
  int n = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y) {
    for (int x = roi.x; x < roi.x + roi.width; ++x) n += is_orange(img.at<cv::Vec3b>(y, x)) ? 1 : 0;
  }
  return static_cast<double>(n) / roi.area();
}

RenderConfig quiet(Look look = Look::vq1) {
  RenderConfig o;
  o.look = look;
  o.noise_sigma = 0.0;
  return o;
}
}  // namespace

TEST_CASE("ground-truth corners match cv::projectPoints, with and without distortion") {
  for (bool distort : {false, true}) {
    INFO("distortion " << distort);
    Camera cam = Camera::ai_grand_prix();
    if (distort) cam.intrinsics.distortion = {-0.18, 0.04, 0.001, -0.0015, -0.002};
    Renderer r(cam, GateModel{}, quiet(), 1);
    const Track t = one_gate_track(7.0, -2.6, 0.25);
    const Eigen::Isometry3d T_wb = body_pose(Eigen::Vector3d(0.4, -0.8, -1.9), 0.1, -0.2, 0.15);
    cv::Mat img;
    const FrameTruth truth = r.render(t, T_wb, 0, img);
    REQUIRE(truth.gates.size() == 1);
    const GateTruth& g = truth.gates[0];
    CHECK(g.gate_id == 3);
    CHECK(g.in_front);
    CHECK(g.fully_visible);

    // Independent projection: world -> camera by hand, then OpenCV.
    const Eigen::Isometry3d T_cam_world = (T_wb * cam.T_body_cam).inverse();
    const Eigen::Isometry3d T_cam_gate = T_cam_world * t.T_world_gate(0);
    CHECK((T_cam_gate.translation() - g.p_cam_gate_m).norm() < 1e-9);
    CHECK((T_cam_gate.linear() - g.R_cam_gate).norm() < 1e-9);
    std::vector<cv::Point3d> obj;
    for (const auto& c : racetick::GATE_3D) {
      const Eigen::Vector3d p = T_cam_gate * c;
      obj.emplace_back(p.x(), p.y(), p.z());
    }
    const auto& in = cam.intrinsics;
    const cv::Matx33d K(in.fx_px, 0, in.cx_px, 0, in.fy_px, in.cy_px, 0, 0, 1);
    std::vector<double> dist(in.distortion.begin(), in.distortion.end());
    std::vector<cv::Point2d> px;
    cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, dist, px);
    for (std::size_t k = 0; k < 4; ++k) {
      CHECK(std::abs(px[k].x - g.inner_corners_px[k].x()) < 0.5);
      CHECK(std::abs(px[k].y - g.inner_corners_px[k].y()) < 0.5);
      CHECK(g.corner_in_image[k]);
    }
    // TL is up-left of BR.
    CHECK(g.inner_corners_px[0].x() < g.inner_corners_px[2].x());
    CHECK(g.inner_corners_px[0].y() < g.inner_corners_px[2].y());
    // The bbox is the corners' box.
    double x0 = 1e9, x1 = -1e9;
    for (const auto& p : px) {
      x0 = std::min(x0, p.x);
      x1 = std::max(x1, p.x);
    }
    CHECK(std::abs(g.bbox.w * in.width_px - (x1 - x0)) < 1.5);
    CHECK(std::abs(g.bbox.cx * in.width_px - 0.5 * (x0 + x1)) < 1.0);
  }
}

TEST_CASE("vq1 gate pixels are orange where the truth says the bar is, and the opening is not") {
  Renderer r(Camera::ai_grand_prix(), GateModel{}, quiet(Look::vq1), 5);
  const Track t = one_gate_track(6.0, -2.0);
  // Camera looks level (body pitched down by the mount's 20 deg).
  const Eigen::Isometry3d T_wb = body_pose(Eigen::Vector3d(0, 0, -2), 0.0, -20.0 * std::numbers::pi / 180.0);
  cv::Mat img;
  const FrameTruth truth = r.render(t, T_wb, 0, img);
  REQUIRE(truth.gates.size() == 1);
  const GateTruth& g = truth.gates[0];
  REQUIRE(g.fully_visible);
  const Camera cam = Camera::ai_grand_prix();
  const Eigen::Isometry3d T_cam_gate = Eigen::Translation3d(g.p_cam_gate_m) * Eigen::Isometry3d(g.R_cam_gate);
  // Points on the near face (gate z = -depth/2) in the middle of each bar.
  const double mid = 0.5 * (0.75 + 1.35);
  for (const Eigen::Vector3d& p_gate : {Eigen::Vector3d(0, -mid, -0.13), Eigen::Vector3d(0, mid, -0.13),
                                        Eigen::Vector3d(-mid, 0, -0.13), Eigen::Vector3d(mid, 0, -0.13)}) {
    const Eigen::Vector2d px = cam.project(T_cam_gate * p_gate);
    const cv::Vec3b c =
        img.at<cv::Vec3b>(static_cast<int>(std::lround(px.y())), static_cast<int>(std::lround(px.x())));
    INFO("px " << px.transpose() << " bgr " << int(c[0]) << " " << int(c[1]) << " " << int(c[2]));
    CHECK(is_orange(c));
  }
  const Eigen::Vector2d centre = cam.project(g.p_cam_gate_m);
  CHECK_FALSE(is_orange(img.at<cv::Vec3b>(static_cast<int>(centre.y()), static_cast<int>(centre.x()))));
  // Far from the gate, no orange.
  CHECK(orange_fraction(img, cv::Rect(0, 0, 120, 360)) == 0.0);
}

TEST_CASE("polygons cover their projected area: the opening of a head-on gate has its analytic size") {
  // cv::fillConvexPoly fills every pixel the boundary touches (+1 px on a width); the renderer insets
  // each polygon by half a pixel so coverage matches the geometry the truth projects. Head-on at
  // 10 m, the visible opening is bounded by the glow's inner edge (1.4 m in the gate plane): a
  // 44.8 px square, 2007 px. Without the inset it would be ~1919 px.
  Renderer r(Camera::ai_grand_prix(), GateModel{}, quiet(Look::vq1), 5);
  const Track t = one_gate_track(10.0, -2.0);
  const Eigen::Isometry3d T_wb = body_pose(Eigen::Vector3d(0, 0, -2), 0.0, -20.0 * std::numbers::pi / 180.0);
  for (const double east : {0.0, 0.013, 0.031}) {  // sub-pixel shifts of the gate in the image
    INFO("east offset " << east);
    Eigen::Isometry3d T = T_wb;
    T.translation().y() += east;
    cv::Mat img;
    const FrameTruth truth = r.render(t, T, 0, img);
    REQUIRE(truth.gates.size() == 1);
    const Eigen::Vector2d c = Camera::ai_grand_prix().project(truth.gates[0].p_cam_gate_m);
    const cv::Rect roi(static_cast<int>(c.x()) - 30, static_cast<int>(c.y()) - 30, 61, 61);
    const double side_px = 320.0 * 1.4 / 10.0;
    const double background_px = (1.0 - orange_fraction(img, roi)) * roi.area();
    CHECK(std::abs(background_px - side_px * side_px) < 30.0);
  }
}

TEST_CASE("a gate straddling the camera plane renders its visible side only, and is not fully visible") {
  Renderer r(Camera::ai_grand_prix(), GateModel{}, quiet(Look::vq1), 9);
  const Track t = one_gate_track(0.0, -2.0, 0.0);  // gate at the origin, facing north, bars along east-west
  // Drone 0.5 m south of the gate plane, heading east, camera level: the gate plane runs along the
  // camera's left, the gate's west half is behind the camera.
  const Eigen::Isometry3d T_wb =
      body_pose(Eigen::Vector3d(-0.5, -0.2, -2.0), std::numbers::pi / 2, -20.0 * std::numbers::pi / 180.0);
  cv::Mat img;
  const FrameTruth truth = r.render(t, T_wb, 0, img);
  REQUIRE(img.rows == 360);
  REQUIRE(truth.gates.size() == 1);
  const GateTruth& g = truth.gates[0];
  CHECK_FALSE(g.in_front);
  CHECK_FALSE(g.fully_visible);
  CHECK_FALSE(g.corner_in_image[0]);  // TL (west) is behind
  CHECK_FALSE(g.corner_in_image[3]);
  // The visible (east) bars are on the left of the image; nothing leaks into the right half (a
  // polygon projected without near-plane clipping would flip behind-camera corners over there).
  CHECK(orange_fraction(img, cv::Rect(0, 0, 320, 360)) > 0.05);
  CHECK(orange_fraction(img, cv::Rect(330, 0, 310, 360)) == 0.0);
  // The gate's right bar (east end, 1.05 m ahead) is drawn where it projects.
  const Eigen::Isometry3d T_cam_gate = Eigen::Translation3d(g.p_cam_gate_m) * Eigen::Isometry3d(g.R_cam_gate);
  const Eigen::Vector3d p_cam = T_cam_gate * Eigen::Vector3d(1.05, 0.0, -0.13);
  REQUIRE(p_cam.z() > 0.5);
  const Eigen::Vector2d px = Camera::ai_grand_prix().project(p_cam);
  CHECK(is_orange(img.at<cv::Vec3b>(static_cast<int>(px.y()), static_cast<int>(px.x()))));
  // The bbox is clipped to the image and finite.
  CHECK(std::isfinite(g.bbox.cx));
  CHECK(g.bbox.cx - 0.5 * g.bbox.w >= -1e-9);
  CHECK(g.bbox.cx + 0.5 * g.bbox.w <= 1.0 + 1e-9);
}

TEST_CASE("a camera inside the gate opening at many attitudes renders without garbage") {
  Renderer r(Camera::ai_grand_prix(), GateModel{}, quiet(Look::vq1), 2);
  const Track t = one_gate_track(0.0, -2.0, 0.0);
  cv::Mat img;
  for (int k = 0; k < 36; ++k) {
    const double yaw = k * 10.0 * std::numbers::pi / 180.0;
    const FrameTruth truth = r.render(t, body_pose(Eigen::Vector3d(0.0, 0.1, -2.1), yaw, -0.3), 0, img);
    for (const auto& g : truth.gates) {
      CHECK_FALSE(g.fully_visible);  // inside the opening, never all four corners in view
      CHECK(std::isfinite(g.bbox.w));
    }
  }
}

TEST_CASE("frames are bitwise deterministic for a seed and differ for another seed or frame") {
  const Track t = racetick::load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/circuit.json");
  RenderConfig o;
  o.look = Look::vq2;
  o.exposure_jitter = 0.1;
  o.motion_blur = true;
  const Eigen::Isometry3d T_wb = body_pose(Eigen::Vector3d(2, 0.5, -2), 0.1, -0.3);
  const Eigen::Vector3d omega(0.5, 2.0, 1.0);
  cv::Mat a, b, c, d;
  Renderer r1(Camera::ai_grand_prix(), GateModel{}, o, 42);
  Renderer r2(Camera::ai_grand_prix(), GateModel{}, o, 42);
  Renderer r3(Camera::ai_grand_prix(), GateModel{}, o, 43);
  (void)r1.render(t, T_wb, 10, a, omega);
  (void)r2.render(t, T_wb, 10, b, omega);
  (void)r3.render(t, T_wb, 10, c, omega);
  (void)r2.render(t, T_wb, 11, d, omega);
  CHECK(cv::norm(a, b, cv::NORM_INF) == 0.0);
  CHECK(cv::norm(a, c, cv::NORM_INF) > 0.0);
  CHECK(cv::norm(a, d, cv::NORM_INF) > 0.0);
  // Same renderer, same frame again: identical (no hidden state).
  (void)r1.render(t, T_wb, 11, c, omega);
  CHECK(cv::norm(c, d, cv::NORM_INF) == 0.0);
}

TEST_CASE("vq2 distractors appear in the truth only as boxes, never as gates") {
  const Track t = racetick::load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/height_turns.json");
  std::set<int> ids;
  for (const auto& g : t.gates) ids.insert(g.id);
  RenderConfig o = quiet(Look::vq2);
  Renderer r(Camera::ai_grand_prix(), GateModel{}, o, 11);
  cv::Mat img;
  std::size_t distractor_boxes = 0;
  for (int k = 0; k < 24; ++k) {
    const double yaw = k * 15.0 * std::numbers::pi / 180.0;
    const FrameTruth truth = r.render(t, body_pose(Eigen::Vector3d(5, 8, -3), yaw, -0.25), 0, img);
    distractor_boxes += truth.distractors.size();
    std::set<int> seen;
    for (const auto& g : truth.gates) {
      CHECK(ids.count(g.gate_id) == 1);
      CHECK(seen.insert(g.gate_id).second);  // each gate once
    }
    CHECK(truth.gates.size() <= t.gates.size());
  }
  REQUIRE(r.distractors().size() == 12);
  CHECK(distractor_boxes > 10);
  // Distractors keep clear of the gates (a detector trained on this truth must not learn them as gates).
  for (const auto& d : r.distractors()) {
    for (const auto& g : t.gates) CHECK((d.centre_world_ned_m - g.p_world_ned_m).head<2>().norm() > 3.0);
  }
}

TEST_CASE("a nearer gate hiding a corner makes the farther gate not fully visible") {
  Track t;
  t.gates.push_back(GateSpec{0, Eigen::Vector3d(10.0, 0.0, -2.0), 0.0, 0.0, 0.0});
  // A nearer gate shifted so that its frame covers the far gate's top-left corner.
  t.gates.push_back(GateSpec{1, Eigen::Vector3d(5.0, -0.55, -2.55), 0.0, 0.0, 0.0});
  Renderer r(Camera::ai_grand_prix(), GateModel{}, quiet(), 3);
  cv::Mat img;
  const FrameTruth truth =
      r.render(t, body_pose(Eigen::Vector3d(0, 0, -2), 0.0, -20.0 * std::numbers::pi / 180.0), 0, img);
  REQUIRE(truth.gates.size() == 2);
  CHECK(truth.gates[0].in_front);
  CHECK(truth.gates[0].corner_in_image[0]);
  CHECK_FALSE(truth.gates[0].fully_visible);
  CHECK(truth.gates[1].fully_visible);
}

namespace {
// A drone 6 m before a head-on gate, the camera level, moving east (across the view) and yawing.
struct MovingView {
  Track track = one_gate_track(6.0, -2.0);
  Eigen::Isometry3d T_wb = body_pose(Eigen::Vector3d(0, 0, -2), 0.0, -20.0 * std::numbers::pi / 180.0);
  Eigen::Vector3d v_world{0.0, 25.0, 0.0};
  Eigen::Vector3d omega{0.0, 0.0, 1.5};
};

RenderConfig sub_frames(int samples, double exposure_s, double readout_s, Look look = Look::vq1) {
  RenderConfig o = quiet(look);
  o.exposure_samples = samples;
  o.exposure_time_s = exposure_s;
  o.rolling_readout_s = readout_s;
  return o;
}
}  // namespace

TEST_CASE("exposure sub-frames: a still drone renders the single-pose frame and its truth") {
  const MovingView m;
  Renderer one(Camera::ai_grand_prix(), GateModel{}, quiet(), 3);
  Renderer many(Camera::ai_grand_prix(), GateModel{}, sub_frames(7, 0.006, 0.015), 3);
  cv::Mat a, b;
  const FrameTruth ta = one.render(m.track, m.T_wb, 4, a);
  const FrameTruth tb = many.render(m.track, m.T_wb, 4, b);
  CHECK(cv::norm(a, b, cv::NORM_INF) <= 1.0);  // the weights' float sum
  REQUIRE(ta.gates.size() == 1);
  REQUIRE(tb.gates.size() == 1);
  for (std::size_t k = 0; k < 4; ++k)
    CHECK(ta.gates[0].inner_corners_px[k] == tb.gates[0].inner_corners_px[k]);
}

TEST_CASE(
    "rolling shutter: with no exposure each row is the scene at that row's time, the truth at the middle "
    "row's") {
  const MovingView m;
  const double readout = 0.02;
  const int samples = 13;
  Renderer rolling(Camera::ai_grand_prix(), GateModel{}, sub_frames(samples, 0.0, readout), 3);
  Renderer still(Camera::ai_grand_prix(), GateModel{}, quiet(), 3);
  cv::Mat img, at;
  const FrameTruth truth = rolling.render(m.track, m.T_wb, 2, img, m.omega, m.v_world);
  const racetick::sim::detail::ExposureTimes times{samples, 0.0, readout};
  const int rows = img.rows;
  int rows_checked = 0;
  for (const int y : {0, 40, 120, 179, 180, 250, 359}) {
    // The sub-frame nearest the row's time.
    int nearest = 0;
    for (int i = 1; i < samples; ++i)
      if (std::abs(times.sample_time_s(i) - times.row_centre_s(y, rows)) <
          std::abs(times.sample_time_s(nearest) - times.row_centre_s(y, rows)))
        nearest = i;
    const FrameTruth t_i = still.render(
        m.track,
        racetick::sim::detail::constant_motion_pose(m.T_wb, m.v_world, m.omega, times.sample_time_s(nearest)),
        2, at);
    (void)t_i;
    INFO("row " << y << " sub-frame " << nearest);
    CHECK(cv::norm(img.row(y), at.row(y), cv::NORM_INF) == 0.0);
    ++rows_checked;
  }
  CHECK(rows_checked == 7);
  // Rows across the gate's side bars above and below the middle see it moved (3.3 ms, 8 cm, 4 px).
  const FrameTruth t0 = still.render(m.track, m.T_wb, 2, at);
  CHECK(cv::norm(img.row(120), at.row(120), cv::NORM_INF) > 0.0);
  CHECK(cv::norm(img.row(240), at.row(240), cv::NORM_INF) > 0.0);
  // The truth is the middle row's time: the pose given.
  REQUIRE(truth.gates.size() == 1);
  REQUIRE(t0.gates.size() == 1);
  for (std::size_t k = 0; k < 4; ++k)
    CHECK(truth.gates[0].inner_corners_px[k] == t0.gates[0].inner_corners_px[k]);
}

TEST_CASE(
    "global shutter: moving across the view smears an edge over the distance it moves in the exposure") {
  // At 25 m/s across a gate 6 m ahead a 6 ms exposure moves the image 0.15 m * 320 px / 6 m = 8 px,
  // and the yaw rate 1.5 rad/s * 6 ms * 320 px = 2.9 px more: the scene moves left both as the drone
  // moves right and as it yaws right. A linear ramp of L px has 0.8 L px between 10 % and 90 %.
  const MovingView m;
  const double exposure = 0.006;
  Renderer blurred(Camera::ai_grand_prix(), GateModel{}, sub_frames(17, exposure, 0.0), 3);
  Renderer still(Camera::ai_grand_prix(), GateModel{}, quiet(), 3);
  cv::Mat img, sharp, at;
  const FrameTruth truth = blurred.render(m.track, m.T_wb, 2, img, m.omega, m.v_world);
  (void)still.render(m.track, m.T_wb, 2, sharp);
  REQUIRE(truth.gates.size() == 1);
  // How far the gate's left inner corner moves in the image over the exposure.
  const FrameTruth a = still.render(
      m.track, racetick::sim::detail::constant_motion_pose(m.T_wb, m.v_world, m.omega, -0.5 * exposure), 2,
      at);
  const FrameTruth b = still.render(
      m.track, racetick::sim::detail::constant_motion_pose(m.T_wb, m.v_world, m.omega, 0.5 * exposure), 2,
      at);
  REQUIRE(a.gates.size() == 1);
  REQUIRE(b.gates.size() == 1);
  const double moved_px = std::abs(b.gates[0].inner_corners_px[0].x() - a.gates[0].inner_corners_px[0].x());
  INFO("moved " << moved_px << " px");
  REQUIRE(moved_px > 6.0);
  // Across the left bar's inner edge on the opening's middle row: pixels between the bar's and the
  // opening's red (the channel the orange bar lifts most), neither fully one nor the other.
  const GateTruth& g = truth.gates[0];
  const int y = static_cast<int>(std::lround(0.5 * (g.inner_corners_px[0].y() + g.inner_corners_px[3].y())));
  const int x_edge =
      static_cast<int>(std::lround(0.5 * (g.inner_corners_px[0].x() + g.inner_corners_px[3].x())));
  auto mixed = [&](const cv::Mat& im) {
    const int bar = im.at<cv::Vec3b>(y, x_edge - 12)[2], open = im.at<cv::Vec3b>(y, x_edge + 12)[2];
    int n = 0;
    for (int x = x_edge - 11; x <= x_edge + 11; ++x) {
      const double f = (im.at<cv::Vec3b>(y, x)[2] - open) / static_cast<double>(bar - open);
      n += f > 0.1 && f < 0.9 ? 1 : 0;
    }
    return n;
  };
  INFO("mixed pixels: blurred " << mixed(img) << ", sharp " << mixed(sharp));
  CHECK(mixed(sharp) <= 2);
  CHECK(mixed(img) >= moved_px * 0.8 - 2.0);
  CHECK(mixed(img) <= moved_px + 2.0);
}

TEST_CASE("exposure settings out of range are refused, naming the field") {
  auto refused = [](RenderConfig o) {
    try {
      Renderer r(Camera::ai_grand_prix(), GateModel{}, o, 1);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(refused(sub_frames(65, 0.006, 0.0)).find("exposure_samples") != std::string::npos);
  CHECK(refused(sub_frames(-1, 0.006, 0.0)).find("exposure_samples") != std::string::npos);
  CHECK(refused(sub_frames(5, -0.001, 0.0)).find("exposure_time_s") != std::string::npos);
  CHECK(refused(sub_frames(5, 0.006, std::nan(""))).find("rolling_readout_s") != std::string::npos);
  CHECK(refused(sub_frames(9, 0.004, 0.016)).empty());
}

TEST_CASE("exposure sub-frames: the truth is the pose given's, occlusion by a nearer gate included") {
  Track t;
  t.gates.push_back(GateSpec{0, Eigen::Vector3d(10.0, 0.0, -2.0), 0.0, 0.0, 0.0});
  // A nearer gate covering the far gate's top-left corner.
  t.gates.push_back(GateSpec{1, Eigen::Vector3d(5.0, -0.55, -2.55), 0.0, 0.0, 0.0});
  const Eigen::Isometry3d T_wb = body_pose(Eigen::Vector3d(0, 0, -2), 0.0, -20.0 * std::numbers::pi / 180.0);
  Renderer still(Camera::ai_grand_prix(), GateModel{}, quiet(), 3);
  cv::Mat img;
  const FrameTruth expected = still.render(t, T_wb, 0, img);
  REQUIRE(expected.gates.size() == 2);
  REQUIRE_FALSE(expected.gates[0].fully_visible);
  // Fast across the view with a long readout: the sub-frames 27 ms either side see the near gate
  // 22 px away, and the truth must not take its occlusion from any of them.
  Renderer moving(Camera::ai_grand_prix(), GateModel{}, sub_frames(9, 0.004, 0.05), 3);
  for (const Eigen::Vector3d& v :
       {Eigen::Vector3d(0, 25, 0), Eigen::Vector3d(0, -25, 0), Eigen::Vector3d(0, 0, 25),
        Eigen::Vector3d(0, 0, -25), Eigen::Vector3d(0, 25, 25)}) {
    INFO("v " << v.transpose());
    const FrameTruth truth = moving.render(t, T_wb, 0, img, Eigen::Vector3d::Zero(), v);
    REQUIRE(truth.gates.size() == 2);
    for (std::size_t g = 0; g < 2; ++g) {
      CHECK(truth.gates[g].fully_visible == expected.gates[g].fully_visible);
      CHECK(truth.gates[g].bbox.cx == expected.gates[g].bbox.cx);
      CHECK(truth.gates[g].bbox.w == expected.gates[g].bbox.w);
    }
  }
}
