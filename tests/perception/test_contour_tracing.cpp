// The colour detector's allocation-free replacements for cv::findContours (RETR_CCOMP,
// CHAIN_APPROX_SIMPLE), cv::convexHull and cv::resize (INTER_AREA, half size, fused with the colour
// mask) give OpenCV's results exactly: the same points in the same order, the same hierarchy, the
// same pixels. The detector's decisions depend on that order (polygon fits start at the hull's
// first vertex).
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "racetick/perception/color_gate_detector.hpp"
#include "racetick/perception/detail/contour_hull.hpp"
#include "racetick/perception/detail/contour_tracing.hpp"
#include "racetick/perception/gate_color.hpp"
#include "support/catch.hpp"

using racetick::detail::ContourHull;
using racetick::detail::ContourTracer;

namespace {

// Random filled polygons (gate-like rings when `rings`), holes punched into some, speckle noise.
cv::Mat random_shapes_mask(std::mt19937& rng, int w, int h, int kind) {
  cv::Mat m(h, w, CV_8UC1, cv::Scalar(0));
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (kind == 0) {  // noise of a random density: thousands of borders, labels past 127
    const double density = u(rng);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) m.at<std::uint8_t>(y, x) = u(rng) < density ? 255 : 0;
    return m;
  }
  const int shapes = 1 + static_cast<int>(rng() % 20);
  for (int k = 0; k < shapes; ++k) {
    const cv::Point c(static_cast<int>(rng() % static_cast<unsigned>(w)),
                      static_cast<int>(rng() % static_cast<unsigned>(h)));
    const double r = 2.0 + 60.0 * u(rng);
    std::vector<cv::Point> poly;
    const int nv = 3 + static_cast<int>(rng() % 6);
    for (int v = 0; v < nv; ++v) {
      const double a = 2.0 * std::numbers::pi * v / nv + 0.5 * u(rng);
      const double rr = r * (0.5 + u(rng));
      poly.emplace_back(c.x + static_cast<int>(rr * std::cos(a)), c.y + static_cast<int>(rr * std::sin(a)));
    }
    const bool erase = kind == 3 && k % 2 == 1;
    cv::fillPoly(m, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(erase ? 0 : 255));
    if (kind == 2) {  // a ring: an opening in the middle, sometimes a pole across it
      const int s = static_cast<int>(r / 2.0) + 1;
      cv::rectangle(m, cv::Rect(c.x - s / 2, c.y - s / 2, s, s), cv::Scalar(0), -1);
      if (k % 3 == 0) cv::line(m, cv::Point(c.x, c.y - s), cv::Point(c.x, c.y + s), cv::Scalar(255), 1);
    }
  }
  if (kind == 3) {
    for (int k = 0; k < 200; ++k)
      m.at<std::uint8_t>(static_cast<int>(rng() % static_cast<unsigned>(h)),
                         static_cast<int>(rng() % static_cast<unsigned>(w))) ^= 255;
  }
  return m;
}

// The tracer's result against cv::findContours on a copy (findContours may modify its input).
void check_same_as_find_contours(ContourTracer& tracer, const cv::Mat& mask, const std::string& what) {
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::Mat copy = mask.clone();
  cv::findContours(copy, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);
  INFO(what << ": " << mask.cols << "x" << mask.rows << ", " << contours.size() << " contours");
  REQUIRE(tracer.trace(mask));
  REQUIRE(tracer.size() == contours.size());
  for (std::size_t i = 0; i < contours.size(); ++i) {
    INFO("contour " << i);
    const auto traced = tracer.contour(i);
    REQUIRE(traced.size() == contours[i].size());
    CHECK(std::equal(traced.begin(), traced.end(), contours[i].begin()));
    CHECK(tracer.hierarchy(i) == hierarchy[i]);
  }
}

// gate_color_mask_halved(src) equals cv::resize INTER_AREA to half size, then gate_color_mask, and
// some pixels pass.
void check_halved_mask_as_resize(const cv::Mat& src, const racetick::GateColor& c) {
  const int w = src.cols / 2, h = src.rows / 2;
  cv::Mat halved;
  cv::resize(src, halved, cv::Size(w, h), 0.0, 0.0, cv::INTER_AREA);
  cv::Mat expected(h, w, CV_8UC1), got(h, w, CV_8UC1);
  racetick::gate_color_mask(halved, expected, c);
  racetick::gate_color_mask_halved(src, got, c);
  CHECK(cv::countNonZero(expected) > 0);
  CHECK(cv::norm(expected, got, cv::NORM_INF) == 0.0);
}

}  // namespace

TEST_CASE("contour_tracing: the tracer gives cv::findContours's contours, order and hierarchy (RETR_CCOMP)") {
  std::mt19937 rng(20261218);
  ContourTracer tracer;
  tracer.reserve(320, 180, ContourTracer::worst_case_points(320, 180),
                 ContourTracer::worst_case_contours(320, 180));
  for (int it = 0; it < 240; ++it) {
    const int w = 8 + static_cast<int>(rng() % 313);
    const int h = 8 + static_cast<int>(rng() % 173);
    cv::Mat mask = random_shapes_mask(rng, w, h, it % 4);
    if (it % 5 == 0) {  // the detector paints a one-pixel frame round its mask
      mask.row(0).setTo(255);
      mask.row(h - 1).setTo(255);
      mask.col(0).setTo(255);
      mask.col(w - 1).setTo(255);
    }
    check_same_as_find_contours(tracer, mask, "random mask " + std::to_string(it));
  }
}

TEST_CASE("contour_tracing: edge cases (empty, full, one pixel, lines, nested rings, the reserved size)") {
  ContourTracer tracer;
  tracer.reserve(64, 48, ContourTracer::worst_case_points(64, 48),
                 ContourTracer::worst_case_contours(64, 48));
  cv::Mat black(48, 64, CV_8UC1, cv::Scalar(0));
  check_same_as_find_contours(tracer, black, "all black");
  CHECK(tracer.size() == 0);
  cv::Mat white(48, 64, CV_8UC1, cv::Scalar(255));
  check_same_as_find_contours(tracer, white, "all white");
  cv::Mat dot = black.clone();
  dot.at<std::uint8_t>(10, 20) = 1;  // any non-zero value is foreground
  check_same_as_find_contours(tracer, dot, "one pixel");
  cv::Mat lines = black.clone();
  cv::line(lines, {2, 2}, {60, 40}, cv::Scalar(255), 1);
  cv::line(lines, {5, 40}, {60, 3}, cv::Scalar(255), 1);
  check_same_as_find_contours(tracer, lines, "crossing lines");
  cv::Mat nested = black.clone();
  cv::rectangle(nested, cv::Rect(2, 2, 60, 44), cv::Scalar(255), 4);
  cv::rectangle(nested, cv::Rect(12, 10, 40, 28), cv::Scalar(255), 3);
  cv::rectangle(nested, cv::Rect(24, 20, 6, 6), cv::Scalar(255), -1);
  check_same_as_find_contours(tracer, nested, "rings in rings");
  cv::Mat row(1, 64, CV_8UC1, cv::Scalar(255));
  check_same_as_find_contours(tracer, row, "one row");
  // More borders or points than reserved: refused whole, not truncated or overrun.
  {
    ContourTracer small;
    small.reserve(64, 48, 200, 10);
    cv::Mat dots = black.clone();
    for (int y = 2; y < 46; y += 3)
      for (int x = 2; x < 62; x += 3) dots.at<std::uint8_t>(y, x) = 255;  // 300 one-pixel borders
    CHECK_FALSE(small.trace(dots));
    CHECK(small.size() == 0);
    CHECK(small.trace(nested));  // a mask that fits is traced again
    CHECK(small.size() > 0);
  }
  // Larger than reserved, or not 8-bit single channel: refused, not overrun.
  CHECK_FALSE(tracer.trace(cv::Mat(49, 64, CV_8UC1, cv::Scalar(0))));
  CHECK_FALSE(tracer.trace(cv::Mat(10, 10, CV_8UC3, cv::Scalar(0))));
  CHECK(tracer.size() == 0);
}

TEST_CASE("contour_tracing: the contour hull gives cv::convexHull's vertices in its order") {
  std::mt19937 rng(7);
  ContourTracer tracer;
  tracer.reserve(320, 180, ContourTracer::worst_case_points(320, 180),
                 ContourTracer::worst_case_contours(320, 180));
  ContourHull hull;
  hull.reserve(4 * 322 * 182);
  std::size_t hulls = 0;
  for (int it = 0; it < 120; ++it) {
    const cv::Mat mask = random_shapes_mask(rng, 320, 180, 1 + it % 3);
    REQUIRE(tracer.trace(mask));
    for (std::size_t i = 0; i < tracer.size(); ++i) {
      const auto pts = tracer.contour(i);
      const std::vector<cv::Point> contour(pts.begin(), pts.end());
      std::vector<cv::Point> expected;
      cv::convexHull(contour, expected);
      const auto got = hull.compute(pts);
      INFO("mask " << it << " contour " << i << " (" << pts.size() << " points)");
      REQUIRE(got.size() == expected.size());
      CHECK(std::equal(got.begin(), got.end(), expected.begin()));
      ++hulls;
    }
  }
  CHECK(hulls > 1000);
  // Repeated and collinear points.
  const std::vector<cv::Point> collinear{{0, 0}, {1, 1}, {2, 2}, {1, 1}, {3, 3}, {2, 2}};
  std::vector<cv::Point> expected;
  cv::convexHull(collinear, expected);
  const auto got = hull.compute(collinear);
  REQUIRE(got.size() == expected.size());
  CHECK(std::equal(got.begin(), got.end(), expected.begin()));
  CHECK(hull.compute({}).empty());
}

TEST_CASE(
    "contour_tracing: the halved colour mask equals cv::resize INTER_AREA then the colour mask, on a ROI "
    "too") {
  std::mt19937 rng(3);
  const racetick::GateColor color;  // the detector's own is paler; both are tested
  for (int it = 0; it < 40; ++it) {
    const int w = 2 * (4 + static_cast<int>(rng() % 330));
    const int h = 2 * (4 + static_cast<int>(rng() % 190));
    cv::Mat big(h + 7, w + 5, CV_8UC3);
    // Colours around the gate's orange, so that the test passes and fails all over the frame.
    cv::randu(big, cv::Scalar(0, 30, 80), cv::Scalar(140, 220, 256));
    const cv::Mat src = it % 2 == 0 ? big(cv::Rect(0, 0, w, h)) : big(cv::Rect(3, 5, w, h));  // strided
    for (const racetick::GateColor& c : {color, racetick::detector_gate_color()}) {
      check_halved_mask_as_resize(src, c);
    }
  }
}

TEST_CASE(
    "contour_tracing: the halved colour mask's block pre-test skips only blocks that cannot pass (sky, "
    "ground, means at the red-over-blue bound)") {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> byte(0, 255);
  for (const racetick::GateColor& c : {racetick::GateColor{}, racetick::detector_gate_color()}) {
    const racetick::detail::ColorTest test(c);
    const int bound = racetick::detail::min_red_over_blue(test);
    // Hand-computed: ceil(saturation x 256 x value_min / 256) with the integer saturation.
    CHECK(bound == (c.saturation_min > 0.5 ? 74 : 41));
    for (int it = 0; it < 30; ++it) {
      const int w = 2 * (24 + static_cast<int>(rng() % 300)), h = 2 * (4 + static_cast<int>(rng() % 60));
      cv::Mat src(h, w, CV_8UC3);
      // A sky band (b > r: every block skipped), a dim band (r near value_min, r - b around the
      // bound) with uniform patches exactly at the bound (they pass; a pre-test one level stricter
      // drops them), a bright reddish-grey band (too pale) and orange specks of one pixel.
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          const int r = y < h / 2 ? c.value_min - 2 + byte(rng) % 5 : 150 + byte(rng) % 100;
          const int d = bound - 2 + byte(rng) % 4;  // r - b in [bound - 2, bound + 1]
          cv::Vec3b p(static_cast<uchar>(std::max(0, r - d)), static_cast<uchar>(r - d / 2),
                      static_cast<uchar>(r));
          if (y >= h / 4 && y < h / 2 && y % 8 < 2 && x % 64 < 40)  // passes exactly at the bound
            p = cv::Vec3b(static_cast<uchar>(c.value_min - bound),
                          static_cast<uchar>(c.value_min - bound / 2), static_cast<uchar>(c.value_min));
          if (y < h / 4) p = cv::Vec3b(200, 120, 60);
          if (byte(rng) < 2) p = cv::Vec3b(0, 140, 255);
          src.at<cv::Vec3b>(y, x) = p;
        }
      }
      check_halved_mask_as_resize(src, c);
    }
  }
}
