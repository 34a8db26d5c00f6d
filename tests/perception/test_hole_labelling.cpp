#include "racetick/perception/detail/hole_labelling.hpp"

#include <algorithm>
#include <array>
#include <random>
#include <tuple>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "perception/mask_rows.hpp"
#include "support/catch.hpp"

using racetick::detail::HoleLabelling;
using racetick::detail::HoleRun;

namespace {

using Box = std::tuple<int, int, int, int>;  // x0, y0, x1, y1 inclusive

// Labels `gate` (CV_8UC1, non-zero = gate colour) the way the corner model feeds its coarse mask.
void label(const cv::Mat& gate, HoleLabelling& holes) {
  holes.reserve(gate.cols, gate.rows);
  holes.clear();
  for (int y = 1; y < gate.rows - 1; ++y) {
    const std::uint8_t* row = gate.ptr<std::uint8_t>(y);
    holes.add_row(y, gate.cols, [&](int x) { return row[x] != 0; });
  }
  holes.finish();
}

std::vector<Box> root_boxes(const HoleLabelling& holes) {
  std::vector<Box> out;
  for (std::size_t i = 0; i < holes.runs().size(); ++i) {
    if (!holes.is_root(i)) continue;
    const HoleRun& r = holes.runs()[i];
    out.emplace_back(r.bx0, r.by0, r.bx1, r.by1);
  }
  std::sort(out.begin(), out.end());
  return out;
}

cv::Mat from_rows(const std::vector<const char*>& rows) {  // '#' = gate, '.' = not
  cv::Mat m(static_cast<int>(rows.size()), static_cast<int>(std::char_traits<char>::length(rows[0])),
            CV_8UC1);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      m.at<std::uint8_t>(y, x) = rows[static_cast<std::size_t>(y)][x] == '#' ? 255 : 0;
  return m;
}

}  // namespace

TEST_CASE("hole labelling: a U-shaped hole is one hole, diagonal neighbours are not joined") {
  const cv::Mat m = from_rows({
      "##########",  //
      "#.##.#####",  // a U: columns 1 and 4 joined by row 3
      "#.##.##.##",  // (7, 2): a hole of one pixel
      "#....####.",  // (9, 3) is on the mask's border column: counted as gate colour
      "#####.####",  // (5, 4) touches the U only diagonally: a hole of its own
      "##########",
  });
  HoleLabelling holes;
  label(m, holes);
  const std::vector<Box> expected{{1, 1, 4, 3}, {5, 4, 5, 4}, {7, 2, 7, 2}};
  CHECK(root_boxes(holes) == expected);
}

TEST_CASE("hole labelling: the holes' boxes are cv::connectedComponents' 4-connected ones") {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    cv::Mat gate(37 + trial, 53, CV_8UC1);
    // Blobs of non-gate colour on a gate background: random rectangles and single pixels.
    gate.setTo(255);
    std::uniform_int_distribution<int> ux(0, gate.cols - 1), uy(0, gate.rows - 1), us(1, 9);
    for (int k = 0; k < 40; ++k)
      cv::rectangle(gate, cv::Rect(ux(rng), uy(rng), us(rng), us(rng)), 0, cv::FILLED);
    for (int k = 0; k < 60; ++k) gate.at<std::uint8_t>(uy(rng), ux(rng)) = 255;
    HoleLabelling holes;
    label(gate, holes);

    cv::Mat hole_px = gate == 0;  // the labelling counts the outermost rows and columns as gate
    hole_px.row(0).setTo(0);
    hole_px.row(hole_px.rows - 1).setTo(0);
    hole_px.col(0).setTo(0);
    hole_px.col(hole_px.cols - 1).setTo(0);
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(hole_px, labels, stats, centroids, 4, CV_32S);
    std::vector<Box> expected;
    for (int c = 1; c < n; ++c) {
      const int x = stats.at<int>(c, cv::CC_STAT_LEFT), y = stats.at<int>(c, cv::CC_STAT_TOP);
      expected.emplace_back(x, y, x + stats.at<int>(c, cv::CC_STAT_WIDTH) - 1,
                            y + stats.at<int>(c, cv::CC_STAT_HEIGHT) - 1);
    }
    std::sort(expected.begin(), expected.end());
    REQUIRE(n > 3);
    CHECK(root_boxes(holes) == expected);
  }
}

TEST_CASE("hole labelling: the grown outline is each row's extent of the hole dilated by a cross") {
  cv::Mat gate(40, 50, CV_8UC1, cv::Scalar(255));
  const std::array<cv::Point, 4> quad{cv::Point(12, 6), cv::Point(40, 11), cv::Point(35, 33),
                                      cv::Point(9, 28)};
  cv::fillConvexPoly(gate, quad.data(), 4, 0);
  cv::rectangle(gate, cv::Rect(20, 15, 6, 3), 255, cv::FILLED);  // an island inside the hole
  cv::rectangle(gate, cv::Rect(2, 2, 3, 3), 0, cv::FILLED);      // another hole
  HoleLabelling holes;
  label(gate, holes);
  std::size_t root = holes.runs().size();
  for (std::size_t i = 0; i < holes.runs().size(); ++i) {
    if (holes.is_root(i) && holes.runs()[i].bx1 > 10) root = i;
  }
  REQUIRE(root < holes.runs().size());
  std::vector<cv::Point> pts;
  holes.grown_outline(root, gate.cols, pts);

  cv::Mat hole = cv::Mat::zeros(gate.size(), CV_8UC1);
  cv::fillConvexPoly(hole, quad.data(), 4, 255);
  hole.setTo(0, gate != 0);
  cv::Mat grown;
  cv::dilate(hole, grown, cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3)));
  const std::vector<cv::Point> expected = racetick::test::row_extents(grown);
  CHECK(pts == expected);
}
