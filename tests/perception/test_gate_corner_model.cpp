#include "racetick/perception/gate_corner_model.hpp"

#include <algorithm>
#include <random>
#include <vector>

#include "perception/synthetic_gates.hpp"
#include "support/catch.hpp"

using namespace racetick;
using racetick::test::SynthGateTruth;

namespace {

// The detector's job done by hand: the truth box of the opening, slightly off as a detector's is.
Detection target_of(const SynthGateTruth& t, int w = 640, int h = 360, double jitter_px = 1.0) {
  Detection d;
  const double x0 = std::max(0.0, t.x0) - jitter_px, x1 = std::min<double>(w, t.x1) + jitter_px;
  const double y0 = std::max(0.0, t.y0) + jitter_px, y1 = std::min<double>(h, t.y1) - jitter_px;
  d.bbox = BBoxNorm{0.5 * (x0 + x1) / w, 0.5 * (y0 + y1) / h, (x1 - x0) / w, (y1 - y0) / h};
  d.confidence = 0.9;
  return d;
}

struct CornerFrame {
  cv::Mat img = cv::Mat(360, 640, CV_8UC3);
  SynthGateTruth truth;
};

CornerFrame render(const Eigen::Isometry3d& T, std::uint64_t seed, double noise = 5.0) {
  CornerFrame f;
  std::mt19937_64 rng(seed);
  test::background(f.img, rng);
  f.truth = test::project_gate(Camera::ai_grand_prix(), T);
  test::draw_gate(f.img, f.truth);
  test::add_noise(f.img, noise, rng);
  return f;
}

// The synthetic gates are flat, anti-aliased and drawn on a bluish background: a score linear in
// coverage (r - b over [0, 255]) and no depth-parallax step. The defaults are tuned to the VQ1 look.
GateCornerModelConfig flat_config(CornerRefinement refinement = CornerRefinement::edge_lines) {
  GateCornerModelConfig cfg;
  cfg.color.score_wb = -1.0;
  cfg.color.score_lo = 0.0;
  cfg.color.score_hi = 255.0;
  cfg.compensate_parallax = false;
  cfg.refinement = refinement;
  return cfg;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double p95(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(0.95 * static_cast<double>(v.size() - 1))];
}

std::vector<double> errors_over_poses(CornerRefinement refinement, int n, std::size_t* misses) {
  GateCornerModel model(flat_config(refinement));
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> ur(4.0, 14.0), ux(-1.0, 1.0), ua(-0.6, 0.6), ul(-0.4, 0.4);
  std::vector<double> err;
  *misses = 0;
  for (int i = 0; i < n; ++i) {
    const double r = ur(rng);
    const CornerFrame f = render(test::gate_pose(ux(rng) * 0.25 * r, ux(rng) * 0.12 * r, r, ua(rng), ul(rng)),
                                 100 + static_cast<std::uint64_t>(i));
    const auto c = model.locate(view_of(f.img), target_of(f.truth));
    if (!c || !c->complete()) {
      ++*misses;
      continue;
    }
    for (std::size_t k = 0; k < 4; ++k) err.push_back((c->px[k] - f.truth.inner_px[k]).norm());
  }
  return err;
}

}  // namespace

TEST_CASE("the four corners of an upright gate come out TL TR BR BL at sub-pixel accuracy") {
  const CornerFrame f = render(test::gate_pose(0.4, -0.3, 7.0), 1);
  GateCornerModel model(flat_config());
  const auto c = model.locate(view_of(f.img), target_of(f.truth));
  REQUIRE(c.has_value());
  CHECK(c->complete());
  CHECK(c->confidence > 0.5);
  for (std::size_t k = 0; k < 4; ++k) {
    INFO("corner " << k << " at " << c->px[k].transpose() << " truth " << f.truth.inner_px[k].transpose());
    CHECK((c->px[k] - f.truth.inner_px[k]).norm() < 0.4);
  }
  // Image order: TL is left of TR and above BL.
  CHECK(c->px[0].x() < c->px[1].x());
  CHECK(c->px[0].y() < c->px[3].y());
}

TEST_CASE("rolled and yawed gates keep the GATE_3D corner order") {
  for (double roll : {-0.6, -0.3, 0.3, 0.6}) {
    const CornerFrame f = render(test::gate_pose(0.0, 0.0, 6.0, 0.5, roll), 2);
    GateCornerModel model(flat_config());
    const auto c = model.locate(view_of(f.img), target_of(f.truth));
    REQUIRE(c.has_value());
    for (std::size_t k = 0; k < 4; ++k) {
      INFO("roll " << roll << " corner " << k);
      CHECK((c->px[k] - f.truth.inner_px[k]).norm() < 0.6);
    }
  }
}

TEST_CASE("corner error over random poses: median <= 0.4 px, p95 <= 1.0 px (synthetic frames)") {
  std::size_t misses = 0;
  const std::vector<double> err = errors_over_poses(CornerRefinement::edge_lines, 60, &misses);
  CHECK(misses <= 2);
  REQUIRE(err.size() > 220);
  INFO("median " << median(err) << " p95 " << p95(err));
  CHECK(median(err) <= 0.4);
  CHECK(p95(err) <= 1.0);
}

TEST_CASE("the edge-line refinement beats the raw contour polygon") {
  std::size_t m1 = 0, m2 = 0, m3 = 0;
  const double lines = median(errors_over_poses(CornerRefinement::edge_lines, 20, &m1));
  const double raw = median(errors_over_poses(CornerRefinement::none, 20, &m2));
  const double subpix = median(errors_over_poses(CornerRefinement::corner_subpix, 20, &m3));
  WARN("median corner error px: edge_lines " << lines << ", cornerSubPix " << subpix << ", polygon " << raw);
  CHECK(lines < 0.6 * raw);  // cornerSubPix is reported for comparison (docs/perception.md)
}

TEST_CASE("a corner cut by the image border is extrapolated and flagged not visible") {
  // The gate's top-right corner is out of view (top and right sides partly visible).
  const CornerFrame f = render(test::gate_pose(0.9, -0.5, 2.4, 0.0, -0.35), 3);
  REQUIRE(f.truth.inner_px[1].y() < -5.0);
  for (std::size_t k : {0u, 2u, 3u}) REQUIRE(f.truth.inner_px[k].y() > 20.0);
  GateCornerModel model(flat_config());
  const auto c = model.locate(view_of(f.img), target_of(f.truth, 640, 360, 0.0));
  REQUIRE(c.has_value());
  CHECK_FALSE(c->complete());
  CHECK(c->visible[0]);
  CHECK_FALSE(c->visible[1]);
  CHECK(c->visible[2]);
  CHECK(c->visible[3]);
  INFO("TR found " << c->px[1].transpose() << " truth " << f.truth.inner_px[1].transpose());
  CHECK((c->px[1] - f.truth.inner_px[1]).norm() < 3.0);  // extrapolated from its two sides
  for (std::size_t k : {0u, 2u, 3u}) CHECK((c->px[k] - f.truth.inner_px[k]).norm() < 1.0);
  CHECK(c->confidence <= 0.6);
}

TEST_CASE("a whole side out of view gives no corners") {
  const CornerFrame f = render(test::gate_pose(-1.6, 0.0, 2.0), 4);  // left side beyond the border
  REQUIRE(f.truth.inner_px[0].x() < 0.0);
  REQUIRE(f.truth.inner_px[3].x() < 0.0);
  GateCornerModel model(flat_config());
  CHECK_FALSE(model.locate(view_of(f.img), target_of(f.truth, 640, 360, 0.0)).has_value());
}

TEST_CASE("a target box with no gate behind it gives no corners") {
  const CornerFrame f = render(test::gate_pose(-2.0, 0.0, 8.0), 5);
  GateCornerModel model(flat_config());
  Detection elsewhere;
  elsewhere.bbox = BBoxNorm{0.8, 0.5, 0.1, 0.15};
  CHECK_FALSE(model.locate(view_of(f.img), elsewhere).has_value());
  Detection degenerate;
  CHECK_FALSE(model.locate(view_of(f.img), degenerate).has_value());
  CHECK_FALSE(model.locate(ImageView{}, target_of(f.truth)).has_value());
  CHECK(model.failure_count() == 0);
}
