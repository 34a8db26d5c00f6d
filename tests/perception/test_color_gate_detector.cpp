#include "racetick/perception/color_gate_detector.hpp"

#include <algorithm>
#include <random>

#include "perception/synthetic_gates.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::SynthGateTruth;

namespace {

double iou(const BBoxNorm& b, const SynthGateTruth& t, int w, int h) {
  const double x0 = (b.cx - 0.5 * b.w) * w, x1 = (b.cx + 0.5 * b.w) * w;
  const double y0 = (b.cy - 0.5 * b.h) * h, y1 = (b.cy + 0.5 * b.h) * h;
  const double ix = std::max(0.0, std::min(x1, t.x1) - std::max(x0, t.x0));
  const double iy = std::max(0.0, std::min(y1, t.y1) - std::max(y0, t.y0));
  const double inter = ix * iy;
  return inter / ((x1 - x0) * (y1 - y0) + (t.x1 - t.x0) * (t.y1 - t.y0) - inter);
}

double best_iou(const Detections& d, const SynthGateTruth& t, int w, int h) {
  double best = 0.0;
  for (const Detection& x : d) best = std::max(best, iou(x.bbox, t, w, h));
  return best;
}

// The synthetic gates are flat frames without the VQ1 glow: the hole is the opening itself, also
// off-axis.
ColorGateDetectorConfig synthetic_config() {
  ColorGateDetectorConfig c;
  c.opening_over_hole = 1.0;
  c.depth_over_hole = 0.0;
  return c;
}

struct Scene {
  cv::Mat img = cv::Mat(360, 640, CV_8UC3);
  std::mt19937_64 rng;
  Camera cam = Camera::ai_grand_prix();
  explicit Scene(std::uint64_t seed) : rng(seed) { racetick::test::background(img, rng); }
  SynthGateTruth gate(const Eigen::Isometry3d& T) {
    const SynthGateTruth t = racetick::test::project_gate(cam, T);
    racetick::test::draw_gate(img, t);
    return t;
  }
};

}  // namespace

TEST_CASE("an upright gate ahead is found with a tight box of its inner opening") {
  Scene s(1);
  const SynthGateTruth t = s.gate(test::gate_pose(0.3, -0.2, 8.0));
  test::add_noise(s.img, 6.0, s.rng);
  ColorGateDetector det(synthetic_config());
  const Detections d = det.detect(view_of(s.img));
  REQUIRE(d.size() == 1);
  CHECK(iou(d[0].bbox, t, 640, 360) > 0.85);
  CHECK(d[0].confidence > 0.7);
  CHECK(d[0].gate_id == -1);
  CHECK(det.failure_count() == 0);
}

TEST_CASE("several gates in one frame are all found, rolled and yawed ones included") {
  Scene s(2);
  const SynthGateTruth a = s.gate(test::gate_pose(-4.0, 0.0, 12.0, 0.0, 0.3));
  const SynthGateTruth b = s.gate(test::gate_pose(3.0, 1.0, 9.0, 0.6, 0.0));
  const SynthGateTruth c = s.gate(test::gate_pose(0.0, -1.5, 20.0, -0.3, -0.2));
  test::add_noise(s.img, 6.0, s.rng);
  ColorGateDetector det(synthetic_config());
  const Detections d = det.detect(view_of(s.img));
  CHECK(d.size() == 3);
  CHECK(best_iou(d, a, 640, 360) > 0.8);
  CHECK(best_iou(d, b, 640, 360) > 0.8);
  CHECK(best_iou(d, c, 640, 360) > 0.7);
}

TEST_CASE("a distant gate with a 20 px opening is found at the default half scale") {
  Scene s(3);
  const SynthGateTruth t = s.gate(test::gate_pose(1.0, 0.0, 1.5 * 320.0 / 20.0));
  test::add_noise(s.img, 6.0, s.rng);
  REQUIRE(t.x1 - t.x0 == Approx(20.0).margin(1.0));
  ColorGateDetector det(synthetic_config());
  const Detections d = det.detect(view_of(s.img));
  REQUIRE(d.size() == 1);
  CHECK(iou(d[0].bbox, t, 640, 360) > 0.7);
}

TEST_CASE("gate-coloured blobs that are not square frames are rejected") {
  Scene s(4);
  const cv::Scalar o = test::gate_orange;
  cv::circle(s.img, {100, 100}, 40, o, cv::FILLED);                // solid disc
  cv::rectangle(s.img, cv::Rect(200, 40, 90, 60), o, cv::FILLED);  // solid box
  cv::circle(s.img, {420, 90}, 50, o, 22);                         // round ring
  cv::rectangle(s.img, cv::Rect(500, 30, 110, 110), o, 3);         // thin square frame
  cv::rectangle(s.img, cv::Rect(60, 190, 130, 130), o, 70);        // square hole far too small
  std::vector<cv::Point> l{{300, 200}, {380, 200}, {380, 330}, {250, 330}, {250, 300}, {300, 300}};
  cv::fillPoly(s.img, std::vector<std::vector<cv::Point>>{l}, o);  // L shape
  test::add_noise(s.img, 6.0, s.rng);
  ColorGateDetector det(synthetic_config());
  const Detections d = det.detect(view_of(s.img));
  CHECK(d.size() == 0);

  // The same clutter with a real gate in it: exactly the gate comes out.
  const SynthGateTruth t = s.gate(test::gate_pose(3.0, 0.5, 9.0));
  const Detections d2 = det.detect(view_of(s.img));
  REQUIRE(d2.size() == 1);
  CHECK(iou(d2[0].bbox, t, 640, 360) > 0.8);
}

TEST_CASE("an opening cut by the image border is still found, with a lower confidence") {
  Scene s(5);
  // Close and to the left: the left part of the opening is out of view (as in TRANSIT).
  const SynthGateTruth cut = s.gate(test::gate_pose(-1.4, 0.0, 2.0));
  const SynthGateTruth whole = s.gate(test::gate_pose(3.0, 0.0, 10.0));
  test::add_noise(s.img, 6.0, s.rng);
  REQUIRE(cut.x0 < 0.0);
  ColorGateDetector det(synthetic_config());
  const Detections d = det.detect(view_of(s.img));
  REQUIRE(d.size() == 2);
  // Sorted by confidence: the whole gate first.
  CHECK(iou(d[0].bbox, whole, 640, 360) > 0.8);
  CHECK(d[1].bbox.cx - 0.5 * d[1].bbox.w == Approx(0.0).margin(1e-9));  // clipped at the border
  CHECK(d[1].confidence < d[0].confidence);
  CHECK(d[1].confidence >= 0.3);  // still above the default selector's minimum
}

TEST_CASE("frames without gates give no detections, empty views are safe") {
  Scene s(6);
  test::add_noise(s.img, 10.0, s.rng);
  ColorGateDetector det(synthetic_config());
  CHECK(det.detect(view_of(s.img)).empty());
  CHECK(det.detect(ImageView{}).empty());
  // A gate of another colour (blue) is not a highlighted gate.
  const SynthGateTruth t = test::project_gate(s.cam, test::gate_pose(0.0, 0.0, 6.0));
  test::draw_gate(s.img, t, cv::Scalar(255, 60, 20));
  CHECK(det.detect(view_of(s.img)).empty());
  CHECK(det.failure_count() == 0);
}

TEST_CASE("a frame too big for the buffers, or too busy for them, is dropped and counted, not overrun") {
  // Gate-coloured speckle on every other pixel: tens of thousands of borders, far beyond the ~15
  // of a race frame and beyond the half border per pixel the detector reserves room for.
  cv::Mat busy(360, 640, CV_8UC3, cv::Scalar(40, 60, 40));
  for (int y = 0; y < busy.rows; y += 4)
    for (int x = (y / 4) % 2 * 2; x < busy.cols; x += 4)
      busy(cv::Rect(x, y, 2, 2)).setTo(cv::Scalar(0, 110, 255));
  ColorGateDetector det;
  CHECK(det.detect(view_of(busy)).empty());
  CHECK(det.failure_count() == 1);
  // After a dropped frame the next one is searched as usual.
  Scene s(8);
  s.gate(test::gate_pose(0.0, 0.0, 6.0));
  ColorGateDetector synth(synthetic_config());
  CHECK(synth.detect(view_of(busy)).empty());
  CHECK(synth.detect(view_of(s.img)).size() == 1);
  // A frame whose mask is larger than max_mask_pixels is not searched.
  ColorGateDetectorConfig small_cfg = synthetic_config();
  small_cfg.max_mask_pixels = 320.0 * 180.0 - 1.0;
  ColorGateDetector small(small_cfg);
  CHECK(small.detect(view_of(s.img)).empty());
  CHECK(small.failure_count() == 1);
}

TEST_CASE("full resolution and half scale agree on the box") {
  Scene s(7);
  const SynthGateTruth t = s.gate(test::gate_pose(-1.0, 0.4, 7.0, 0.4, 0.1));
  test::add_noise(s.img, 6.0, s.rng);
  ColorGateDetectorConfig full_cfg = synthetic_config();
  full_cfg.scale = 1.0;
  ColorGateDetector full(full_cfg), half(synthetic_config());
  const Detections a = full.detect(view_of(s.img));
  const Detections b = half.detect(view_of(s.img));
  REQUIRE(a.size() == 1);
  REQUIRE(b.size() == 1);
  CHECK(iou(a[0].bbox, t, 640, 360) > 0.9);
  CHECK(iou(b[0].bbox, t, 640, 360) > 0.85);
}

TEST_CASE("a strided view (a crop of a larger buffer) is read correctly") {
  cv::Mat big(400, 700, CV_8UC3, cv::Scalar(40, 60, 40));
  cv::Mat frame = big(cv::Rect(30, 20, 640, 360));
  const Camera cam;
  const SynthGateTruth t = test::project_gate(cam, test::gate_pose(0.0, 0.0, 6.0));
  test::draw_gate(frame, t);
  ColorGateDetector det(synthetic_config());
  const Detections d = det.detect(view_of(frame));
  REQUIRE(d.size() == 1);
  CHECK(iou(d[0].bbox, t, 640, 360) > 0.85);
}

TEST_CASE("the background beside a close gate, closed by the image border, is no cut opening") {
  Scene s(8);
  // A close gate on the right (its ring leaves the image at the top and bottom, the opening is
  // whole) and a gate-coloured block on the ground left of it, touching the ring: the background
  // above the block is bounded by the ring's outer edge, the block and the border: convex, two
  // "ring" sides meeting square, like an opening cut by the border. Across the ring's side lies
  // the gate's own opening, and a bar bounds one opening.
  const SynthGateTruth t = s.gate(test::gate_pose(0.6, 0.0, 2.0));
  REQUIRE(t.outer_px[0].y() < 0.0);
  REQUIRE(t.outer_px[3].y() > 360.0);
  const int ring_left_px = static_cast<int>(std::ceil(std::max(t.outer_px[0].x(), t.outer_px[3].x())));
  cv::rectangle(s.img, cv::Rect(0, 250, ring_left_px + 4, 110), test::gate_orange, cv::FILLED);
  test::add_noise(s.img, 6.0, s.rng);

  ColorGateDetectorConfig without = synthetic_config();
  without.drop_background_beside_rings = false;
  const Detections d_without = ColorGateDetector(without).detect(view_of(s.img));
  REQUIRE(d_without.size() == 2);  // the gate and the background region
  const auto background = std::find_if(d_without.begin(), d_without.end(),
                                       [&](const Detection& d) { return iou(d.bbox, t, 640, 360) < 0.1; });
  REQUIRE(background != d_without.end());
  CHECK(background->bbox.cx < 0.3);

  ColorGateDetector det(synthetic_config());
  const Detections d = det.detect(view_of(s.img));
  REQUIRE(d.size() == 1);
  CHECK(iou(d[0].bbox, t, 640, 360) > 0.85);
}

TEST_CASE("an opening split by a pole seen through it is one gate") {
  Scene s(9);
  const SynthGateTruth probe = test::project_gate(s.cam, test::gate_pose(0.5, 0.2, 8.0));
  // A gate-coloured pole behind the gate, seen through the opening from above it to below it.
  const int pole_x = static_cast<int>(std::lround(0.6 * probe.x0 + 0.4 * probe.x1));
  cv::rectangle(s.img, cv::Rect(pole_x, static_cast<int>(probe.y0) - 60, 6, 200), test::gate_orange,
                cv::FILLED);
  const SynthGateTruth t = s.gate(test::gate_pose(0.5, 0.2, 8.0));
  test::add_noise(s.img, 6.0, s.rng);

  ColorGateDetectorConfig without = synthetic_config();
  without.merge_split_openings = false;
  const Detections halves = ColorGateDetector(without).detect(view_of(s.img));
  REQUIRE_FALSE(halves.empty());
  for (const Detection& d : halves) CHECK(iou(d.bbox, t, 640, 360) < 0.7);  // each half: a poor box
  ColorGateDetector det(synthetic_config());
  const Detections d = det.detect(view_of(s.img));
  REQUIRE(d.size() == 1);
  CHECK(iou(d[0].bbox, t, 640, 360) > 0.85);
  CHECK(d[0].confidence >= 0.3);
}
