#include "racetick/perception/detail/convex_hull.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "perception/mask_rows.hpp"
#include "racetick/perception/detail/douglas_peucker.hpp"
#include "support/catch.hpp"

using racetick::detail::convex_hull_sorted_yx;
using racetick::detail::douglas_peucker_closed;
using racetick::detail::max_polygon_vertices;
using racetick::detail::SmallPolygon;

namespace {

bool by_yx(const cv::Point& a, const cv::Point& b) {
  return a.y != b.y ? a.y < b.y : a.x < b.x;
}

std::vector<cv::Point> sorted_unique_yx(std::vector<cv::Point> pts) {
  std::sort(pts.begin(), pts.end(), by_yx);
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  return pts;
}

std::vector<cv::Point> hull_of(const std::vector<cv::Point>& pts_yx) {
  std::vector<cv::Point> hull;
  const std::size_t n = convex_hull_sorted_yx(pts_yx, hull);
  hull.resize(n);
  return hull;
}

// The grown outline of a hole shaped like `polygon`, as the corner model feeds the hull.
std::vector<cv::Point> filled_outline(const std::vector<cv::Point>& polygon, cv::Size size) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  cv::fillConvexPoly(m, polygon.data(), static_cast<int>(polygon.size()), 255);
  return racetick::test::row_extents(m);
}

}  // namespace

TEST_CASE("convex hull of a square with interior and edge points: its 4 corners, collinear points dropped") {
  std::vector<cv::Point> pts;
  for (int y = 0; y <= 4; ++y)
    for (int x = 0; x <= 4; ++x) pts.emplace_back(x + 10, y + 20);
  const std::vector<cv::Point> hull = hull_of(pts);  // already sorted by (y, x)
  std::vector<cv::Point> got = hull;
  std::sort(got.begin(), got.end(), by_yx);
  const std::vector<cv::Point> expected{{10, 20}, {14, 20}, {10, 24}, {14, 24}};
  CHECK(got == expected);
  // One closed walk: consecutive vertices are neighbours on the square (no diagonal).
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const cv::Point d = hull[(i + 1) % hull.size()] - hull[i];
    CHECK((d.x == 0) != (d.y == 0));
  }
}

TEST_CASE("convex hull: collinear or too few points give fewer than 3 vertices") {
  CHECK(hull_of({{3, 1}}).size() < 3);
  CHECK(hull_of({{0, 1}, {1, 2}, {2, 3}, {3, 4}}).size() < 3);
}

TEST_CASE("convex hull agrees with cv::convexHull on random point sets") {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> u(0, 60);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<cv::Point> raw;
    for (int i = 0; i < 5 + trial; ++i) raw.emplace_back(u(rng), u(rng));
    const std::vector<cv::Point> pts = sorted_unique_yx(raw);
    std::vector<cv::Point> got = hull_of(pts);
    std::vector<cv::Point> ref;
    cv::convexHull(pts, ref);
    CHECK(cv::contourArea(got) == Approx(cv::contourArea(ref)));
    std::sort(got.begin(), got.end(), by_yx);
    std::sort(ref.begin(), ref.end(), by_yx);
    CHECK(got == ref);
  }
}

TEST_CASE("Douglas-Peucker on the hull of a rasterised quadrilateral: its 4 corners, as cv::approxPolyDP") {
  const std::vector<cv::Point> quad{{20, 8}, {83, 19}, {74, 77}, {13, 66}};
  const std::vector<cv::Point> hull = hull_of(filled_outline(quad, cv::Size(100, 90)));
  const double eps = 0.04 * cv::arcLength(hull, true);
  SmallPolygon poly;
  REQUIRE(douglas_peucker_closed(hull.data(), hull.size(), eps, poly));
  REQUIRE(poly.n == 4);
  for (const cv::Point& corner : quad) {
    double nearest = 1e9;
    for (std::size_t k = 0; k < poly.n; ++k) nearest = std::min(nearest, cv::norm(poly[k] - corner));
    CHECK(nearest <= 1.5);
  }
  std::vector<cv::Point> ref;
  cv::approxPolyDP(hull, ref, eps, true);
  CHECK(ref.size() == poly.n);
}

TEST_CASE("Douglas-Peucker keeps a corner cut off by more than the tolerance, drops one cut by less") {
  // A 40 px square whose top-right corner is cut by a 10 px diagonal; and the same cut of 2 px.
  const std::vector<cv::Point> cut{{0, 0}, {30, 0}, {40, 10}, {40, 40}, {0, 40}};
  SmallPolygon poly;
  REQUIRE(douglas_peucker_closed(cut.data(), cut.size(), 3.0, poly));
  CHECK(poly.n == 5);
  const std::vector<cv::Point> nick{{0, 0}, {38, 0}, {40, 2}, {40, 40}, {0, 40}};
  REQUIRE(douglas_peucker_closed(nick.data(), nick.size(), 3.0, poly));
  CHECK(poly.n == 4);
}

TEST_CASE("Douglas-Peucker fails when the polygon needs more than max_polygon_vertices vertices") {
  static_assert(max_polygon_vertices < 24);
  std::vector<cv::Point> circle;  // a 24-gon of radius 100: each vertex 3.4 px off its neighbours' chord
  for (int k = 0; k < 24; ++k) {
    const double a = 2.0 * std::numbers::pi * k / 24.0;
    circle.emplace_back(static_cast<int>(std::lround(100.0 * std::cos(a))),
                        static_cast<int>(std::lround(100.0 * std::sin(a))));
  }
  SmallPolygon poly;
  CHECK_FALSE(douglas_peucker_closed(circle.data(), circle.size(), 1.0, poly));
  REQUIRE(douglas_peucker_closed(circle.data(), circle.size(), 40.0, poly));
  CHECK(poly.n == 4);  // a square: its vertices are 100 px off their neighbours' chord (the diameter)
}
