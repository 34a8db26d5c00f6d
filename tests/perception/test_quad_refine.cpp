// The learned pipeline's corner refinement (perception/dnn/detail/quad_refine.hpp) on a drawn gate
// whose bottom bar shows its inner side face as a lit band (a camera above the gate's centre): the
// `strongest` edge search takes the band's far edge (the opening's visible boundary, where the
// contrast is largest), `front_face` the front face's inner edge, whatever the band.
#include "racetick/perception/dnn/detail/quad_refine.hpp"

#include <array>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "racetick/core/image_view_mat.hpp"
#include "support/catch.hpp"

using racetick::GateCorners;
using racetick::dnn::detail::QuadEdge;
using racetick::dnn::detail::QuadRefineConfig;
using racetick::dnn::detail::refine_quad;

namespace {

// Front face (grey 110) around the opening x 200..440, y 60..300 (its inner edges); through the
// opening a green background; rows 280..300 of the opening are the bottom bar's lit top face (170).
cv::Mat drawn_gate(bool checkered_face = false) {
  cv::Mat img(360, 640, CV_8UC3, cv::Scalar(200, 190, 180));
  cv::rectangle(img, cv::Rect(150, 10, 340, 340), cv::Scalar(110, 110, 110), cv::FILLED);
  if (checkered_face) {
    for (int y = 10; y < 350; y += 4)
      for (int x = 150 + (y / 4 % 2) * 4; x < 490; x += 8)
        cv::rectangle(img, cv::Rect(x, y, 4, 4), cv::Scalar(40, 40, 40), cv::FILLED);
  }
  cv::rectangle(img, cv::Rect(200, 60, 240, 240), cv::Scalar(60, 140, 60), cv::FILLED);
  cv::rectangle(img, cv::Rect(200, 280, 240, 20), cv::Scalar(170, 170, 170), cv::FILLED);
  return img;
}

// A network's estimate: a few pixels off, its bottom corners in the middle of the band.
GateCorners estimate() {
  GateCorners c;
  c.px = {Eigen::Vector2d(203.0, 63.0), Eigen::Vector2d(437.0, 64.0), Eigen::Vector2d(436.0, 290.0),
          Eigen::Vector2d(204.0, 291.0)};
  c.visible = {true, true, true, true};
  c.confidence = 0.9;
  return c;
}

// The search GateNetConfig ships (a refined corner may move up to 30 px), with either edge.
QuadRefineConfig search(QuadEdge edge) {
  QuadRefineConfig cfg;
  cfg.search_fraction = 0.12;
  cfg.max_search_px = 40.0;
  cfg.max_move_px = 30.0;
  cfg.edge = edge;
  return cfg;
}

// Pixel edges of the drawing lie between pixel centres: the opening's left edge at x = 199.5, etc.
constexpr double left_x = 199.5, right_x = 439.5, top_y = 59.5, front_bottom_y = 299.5, band_far_y = 279.5;

}  // namespace

TEST_CASE("quad refine: the strongest edge takes the seen band's far edge, front_face the front face's") {
  const cv::Mat img = drawn_gate();
  const racetick::ImageView view = racetick::view_of(img, 1);

  GateCorners strongest = estimate();
  REQUIRE(refine_quad(view, strongest, search(QuadEdge::strongest)) == 4);
  CHECK(strongest.px[2].y() == Approx(band_far_y).margin(0.5));
  CHECK(strongest.px[3].y() == Approx(band_far_y).margin(0.5));

  GateCorners face = estimate();
  REQUIRE(refine_quad(view, face, search(QuadEdge::front_face)) == 4);
  const std::array<Eigen::Vector2d, 4> expected{
      Eigen::Vector2d(left_x, top_y), Eigen::Vector2d(right_x, top_y),
      Eigen::Vector2d(right_x, front_bottom_y), Eigen::Vector2d(left_x, front_bottom_y)};
  for (std::size_t k = 0; k < 4; ++k) {
    INFO("corner " << k << ": " << face.px[k].transpose());
    CHECK((face.px[k] - expected[k]).norm() < 0.5);
  }
}

TEST_CASE("quad refine: front_face keeps the estimate where the bar is not of one colour") {
  const cv::Mat img = drawn_gate(/*checkered_face=*/true);
  GateCorners c = estimate();
  CHECK(refine_quad(racetick::view_of(img, 1), c, search(QuadEdge::front_face)) == 0);
  for (std::size_t k = 0; k < 4; ++k) CHECK(c.px[k] == estimate().px[k]);
}
