// Accuracy of the colour detector and the corner model on frames rendered by racetick::sim (noise on),
// poses sampled along the three shipped tracks (seeded). Corners are compared in the image's label
// convention (a gate seen from its back is mirrored). Figures and the perception targets:
// docs/perception.md.
#include <algorithm>
#include <numbers>
#include <optional>
#include <vector>

#include "perception/frame_scores.hpp"
#include "perception/sim_frames.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/perception/color_gate_detector.hpp"
#include "racetick/perception/gate_corner_model.hpp"
#include "support/catch.hpp"

using namespace racetick;

namespace {

using Scores = test::FrameScores;

void evaluate(const sim::RenderConfig& options, int per_track, std::uint64_t seed, Scores& s) {
  ColorGateDetector detector;
  GateCornerModel corners;
  SquarePnpSolver pnp;
  for (const test::SimFrame& f : test::sim_frames(options, per_track, seed))
    test::score_frame(f.view(), f.truth, detector, corners, pnp, test::CornerLabels::mirrored, s);
}

double quantile(const std::vector<double>& v, double q) {
  return test::score_quantile(v, q);
}

// One frame of a one-gate track (gate 0 at N 10 m, 2 m up, facing north), seen from body pose T_wb.
test::SimFrame render_one_gate(const Eigen::Isometry3d& T_wb, std::uint64_t seed) {
  sim::Track track;
  track.name = "one";
  track.gates.push_back(sim::GateSpec{0, Eigen::Vector3d(10.0, 0.0, -2.0), 0.0, 0.0, 0.0});
  sim::RenderConfig options;
  options.noise_sigma = 2.0;
  sim::Renderer renderer(Camera::ai_grand_prix(), GateModel{}, options, seed);
  test::SimFrame f;
  f.truth = renderer.render(track, T_wb, 0, f.bgr);
  return f;
}

}  // namespace

TEST_CASE("vq1 look, shipped tracks, distractors in view: detector recall, precision and corner error") {
  sim::RenderConfig options;  // vq1, sensor noise sigma 2, plus the vq2 look's 12 distractors per track
  options.noise_sigma = 2.0;
  options.distractors = 12;
  Scores s;
  for (const std::uint64_t seed : {7u, 3u, 11u}) evaluate(options, 60, seed, s);  // 540 frames
  const double recall = static_cast<double>(s.found) / s.eligible;
  const double precision = 1.0 - static_cast<double>(s.false_dets) / std::max(1, s.detections);
  const double median = quantile(s.corner_err, 0.5);
  const double p95 = quantile(s.corner_err, 0.95);
  WARN("vq1: eligible " << s.eligible << " recall " << recall << " precision " << precision << " ("
                        << s.false_dets << " of " << s.detections << ") corner median " << median
                        << " px p95 " << p95 << " px, corners missing " << s.corners_missing);
  REQUIRE(s.eligible > 600);
  // The perception targets (docs/perception.md), asserted: recall >= 0.98, precision >= 0.99, corner median
  // <= 0.5 px, p95
  // <= 1.5 px (measured 0.983, 0.993, 0.20 px, 0.83 px; docs/perception.md).
  CHECK(recall >= 0.98);
  CHECK(precision >= 0.99);
  CHECK(median <= 0.5);
  CHECK(p95 <= 1.5);
  // Square PnP on those corners (target: position error <= 3 % of range up to 15 m): p95 over the
  // gates within 15 m (a failed solve counts as 100 %).
  const double pnp_p50 = quantile(s.pnp_rel_err, 0.5), pnp_p95 = quantile(s.pnp_rel_err, 0.95);
  WARN("PnP on these corners, " << s.pnp_rel_err.size()
                                << " gates within 15 m: position error / range median " << 100.0 * pnp_p50
                                << " %, p95 " << 100.0 * pnp_p95 << " %");
  REQUIRE(s.pnp_rel_err.size() > 400);
  CHECK(pnp_p95 <= 0.03);
  CHECK(static_cast<double>(s.corners_missing) <=
        0.03 * s.found);  // measured 2.2 %: far gates seen through near ones
}

TEST_CASE("vq2 frames: gate-coloured distractor boxes and poles are not taken for gates") {
  sim::RenderConfig options;
  options.look = sim::Look::vq2;  // 12 distractors, 70 % gate-orange; the gates themselves are grey
  Scores s;
  evaluate(options, 60, 11, s);
  WARN("vq2: " << s.detections << " detections, " << s.false_dets << " not on a gate, over 180 frames");
  // The grey gates are not highlighted, so the colour detector sees only distractors here: at
  // most one false box per 100 frames.
  CHECK(s.false_dets <= 2);
}

TEST_CASE("corner model on close, off-axis gates: the depth-parallax model puts the corners on GATE_3D") {
  // Within 6 m, the frame's 0.26 m depth shifts the edge the image shows by several pixels from the
  // mid-plane where GATE_3D's corners are. With the 3D model the error stays sub-pixel.
  sim::RenderConfig options;
  options.noise_sigma = 2.0;
  ColorGateDetector detector;
  GateCornerModelConfig flat;
  flat.compensate_parallax = false;
  GateCornerModel with_model, without_model(flat);
  std::vector<double> err_with, err_without;
  for (const test::SimFrame& f : test::sim_frames(options, 60, 7)) {
    const Detections d = detector.detect(f.view());
    for (const sim::GateTruth& g : f.truth.gates) {
      if (!g.fully_visible || g.p_cam_gate_m.norm() > 6.0) continue;
      const Detection* best = nullptr;
      for (const Detection& det : d) {
        if (box_iou(det.bbox, g.bbox) > 0.5) best = &det;
      }
      if (best == nullptr) continue;
      const auto a = with_model.locate(f.view(), *best);
      const auto b = without_model.locate(f.view(), *best);
      if (!a || !b || !a->complete() || !b->complete()) continue;
      const auto truth = test::image_ordered_corners(g);
      for (std::size_t k = 0; k < 4; ++k) {
        err_with.push_back((a->px[k] - truth[k]).norm());
        err_without.push_back((b->px[k] - truth[k]).norm());
      }
    }
  }
  REQUIRE(err_with.size() >= 4 * 40);
  const double median_with = quantile(err_with, 0.5), median_without = quantile(err_without, 0.5);
  const double p95_with = quantile(err_with, 0.95), p95_without = quantile(err_without, 0.95);
  WARN("gates within 6 m (" << err_with.size() / 4 << "): corner median " << median_with
                            << " px (without the model " << median_without << "), p95 " << p95_with << " px ("
                            << p95_without << ")");
  CHECK(median_with <= 0.5);
  CHECK(p95_with <= 1.5);
  CHECK(p95_without >= 2.0 * p95_with);
}

TEST_CASE("a gate seen from its back: corners labelled as the image shows them, PnP gives its position") {
  // Behind gate 0 of a one-gate track, looking back at it: the frame looks like its front mirrored.
  Eigen::Isometry3d T_wb = Eigen::Isometry3d::Identity();
  T_wb.linear() = (Eigen::AngleAxisd(std::numbers::pi - 0.15, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(-0.30, Eigen::Vector3d::UnitY()))
                      .toRotationMatrix();
  T_wb.translation() = Eigen::Vector3d(17.0, 0.8, -2.3);
  const test::SimFrame f = render_one_gate(T_wb, 3);
  REQUIRE(f.truth.gates.size() == 1);
  const sim::GateTruth& g = f.truth.gates[0];
  REQUIRE(g.fully_visible);
  const Eigen::Vector3d camera_in_gate = -g.R_cam_gate.transpose() * g.p_cam_gate_m;
  REQUIRE(camera_in_gate.z() > 0.0);  // behind the gate's plane

  ColorGateDetector detector;
  GateCornerModel corners;
  const Detections d = detector.detect(f.view());
  REQUIRE(d.size() == 1);
  const auto c = corners.locate(f.view(), d[0]);
  REQUIRE(c);
  REQUIRE(c->complete());
  const auto mirrored = test::image_ordered_corners(g);
  for (std::size_t k = 0; k < 4; ++k) {
    INFO("corner " << k << " at " << c->px[k].transpose() << ", truth (mirrored) "
                   << mirrored[k].transpose());
    CHECK((c->px[k] - mirrored[k]).norm() < 1.0);
    CHECK((c->px[k] - g.inner_corners_px[k]).norm() > 10.0);  // the gate frame's labels are not the image's
  }
  // The symmetric pose: same opening, so the same position.
  SquarePnpSolver pnp;
  const std::optional<GatePose> no_previous;
  const auto pose = pnp.solve(PoseQuery{*c, Camera::ai_grand_prix(), GateModel{}, no_previous, 0.0});
  REQUIRE(pose);
  CHECK((pose->p_cam_gate_m - g.p_cam_gate_m).norm() < 0.02 * g.p_cam_gate_m.norm());
}

TEST_CASE(
    "an oblique gate: the box is the mid-plane opening, not the narrower hole the frame's depth leaves") {
  // Gate 0 of a one-gate track seen 6 m away, 55 deg off its axis: the inner side face nearer the
  // view's centre hides part of the opening.
  const double off_axis = 55.0 * std::numbers::pi / 180.0, range_m = 6.0;
  Eigen::Isometry3d T_wb = Eigen::Isometry3d::Identity();
  T_wb.translation() =
      Eigen::Vector3d(10.0 - range_m * std::cos(off_axis), range_m * std::sin(off_axis), -2.0);
  T_wb.linear() = (Eigen::AngleAxisd(-off_axis, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(-0.35, Eigen::Vector3d::UnitY()))
                      .toRotationMatrix();
  const test::SimFrame f = render_one_gate(T_wb, 5);
  REQUIRE(f.truth.gates.size() == 1);
  const sim::GateTruth& g = f.truth.gates[0];
  REQUIRE(g.fully_visible);

  ColorGateDetector detector;
  const Detections d = detector.detect(f.view());
  REQUIRE(d.size() == 1);
  ColorGateDetectorConfig flat;
  flat.depth_over_hole = 0.0;  // as if the frame had no depth
  const Detections d_flat = ColorGateDetector(flat).detect(f.view());
  REQUIRE(d_flat.size() == 1);
  const double iou = box_iou(d[0].bbox, g.bbox), iou_flat = box_iou(d_flat[0].bbox, g.bbox);
  INFO("box IoU with the mid-plane opening " << iou << ", without the depth model " << iou_flat);
  CHECK(iou >= 0.8);
  CHECK(iou_flat <= iou - 0.1);
  // And the corner model finds the four corners from that box.
  GateCornerModel corners;
  const auto c = corners.locate(f.view(), d[0]);
  REQUIRE(c);
  REQUIRE(c->complete());
  const auto truth = test::image_ordered_corners(g);
  for (std::size_t k = 0; k < 4; ++k) CHECK((c->px[k] - truth[k]).norm() < 1.5);
}
