#include "racetick/perception/detail/line_fit.hpp"

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "support/catch.hpp"

using racetick::detail::fit_line;
using racetick::detail::fit_line_rejecting_outliers;
using racetick::detail::foot_on;
using racetick::detail::intersect;
using racetick::detail::Line2;
using racetick::detail::line_through;

TEST_CASE("line_through: the normal is the direction turned by +90 deg, d its offset") {
  const Line2 l = line_through(Eigen::Vector2d(1.0, 2.0), Eigen::Vector2d(5.0, 2.0));  // y = 2, left to right
  CHECK(l.n.x() == Approx(0.0).margin(1e-15));
  CHECK(l.n.y() == Approx(1.0));
  CHECK(l.d == Approx(2.0));
  const Line2 m = line_through(Eigen::Vector2d(0.0, 0.0), Eigen::Vector2d(3.0, 4.0));
  CHECK(m.n.x() == Approx(-0.8));
  CHECK(m.n.y() == Approx(0.6));
  CHECK(m.d == Approx(0.0).margin(1e-15));
}

TEST_CASE("intersect and foot_on: hand-computed points; parallel lines do not meet") {
  const Line2 vertical = line_through(Eigen::Vector2d(2.0, 0.0), Eigen::Vector2d(2.0, 1.0));  // x = 2
  const Line2 diagonal = line_through(Eigen::Vector2d(0.0, 1.0), Eigen::Vector2d(1.0, 2.0));  // y = x + 1
  Eigen::Vector2d p;
  REQUIRE(intersect(vertical, diagonal, p));
  CHECK(p.x() == Approx(2.0));
  CHECK(p.y() == Approx(3.0));
  const Line2 parallel = line_through(Eigen::Vector2d(5.0, 1.0), Eigen::Vector2d(6.0, 2.0));  // y = x - 4
  CHECK_FALSE(intersect(diagonal, parallel, p));
  const Eigen::Vector2d f = foot_on(diagonal, Eigen::Vector2d(3.0, 0.0));  // foot of (3, 0) on y = x + 1
  CHECK(f.x() == Approx(1.0));
  CHECK(f.y() == Approx(2.0));
}

TEST_CASE("fit_line: points on y = 0.5 x + 2 give that line with zero residual") {
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 7; ++i) pts.emplace_back(i * 1.5 - 3.0, 0.5 * (i * 1.5 - 3.0) + 2.0);
  Line2 l;
  double rms = -1.0;
  REQUIRE(fit_line(pts.data(), pts.size(), nullptr, l, rms));
  CHECK(rms == Approx(0.0).margin(1e-12));
  // n . (x, 0.5 x + 2) = d for all x: n is +-(0.5, -1) / |.|, d = n.y * 2.
  CHECK(std::abs(l.n.x() * 1.0 + l.n.y() * 0.5) == Approx(0.0).margin(1e-12));
  CHECK(l.d == Approx(2.0 * l.n.y()));
  CHECK(l.n.norm() == Approx(1.0));
  CHECK_FALSE(fit_line(pts.data(), 2, nullptr, l, rms));  // fewer than 3 points
}

TEST_CASE("fit_line agrees with cv::fitLine (DIST_L2) on noisy points") {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.4);
  std::uniform_real_distribution<double> ut(-40.0, 40.0);
  for (int trial = 0; trial < 10; ++trial) {
    const double angle = 0.3 * trial;
    const Eigen::Vector2d dir(std::cos(angle), std::sin(angle)), nrm(-dir.y(), dir.x()), p0(100.0, 60.0);
    std::vector<Eigen::Vector2d> pts;
    std::vector<cv::Point2f> cv_pts;
    for (int i = 0; i < 30; ++i) {
      const Eigen::Vector2d p = p0 + ut(rng) * dir + noise(rng) * nrm;
      pts.push_back(p);
      cv_pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
    Line2 l;
    double rms = 0.0;
    REQUIRE(fit_line(pts.data(), pts.size(), nullptr, l, rms));
    cv::Vec4f ref;
    cv::fitLine(cv_pts, ref, cv::DIST_L2, 0, 0.01, 0.01);
    // Same direction (the normal is perpendicular to cv's direction) through the same point.
    CHECK(std::abs(l.n.x() * ref[0] + l.n.y() * ref[1]) < 1e-5);
    CHECK(std::abs(l.n.x() * ref[2] + l.n.y() * ref[3] - l.d) < 1e-3);
    CHECK(rms == Approx(0.4).margin(0.15));
  }
}

TEST_CASE("fit_line_rejecting_outliers drops points far off the line and refits without them") {
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 20; ++i) pts.emplace_back(i, 10.0 + ((i % 2 == 0) ? 0.05 : -0.05));  // y = 10 +- 0.05
  pts[5].y() = 16.0;                                                                       // a spike
  pts[12].y() = 4.0;  // another, on the other side
  std::array<bool, 20> keep{};
  Line2 l;
  double rms = 0.0;
  REQUIRE(fit_line_rejecting_outliers(pts.data(), pts.size(), keep.data(), l, rms));
  for (std::size_t i = 0; i < pts.size(); ++i) CHECK(keep[i] == (i != 5 && i != 12));
  // The line cv::fitLine puts through the 18 points left.
  std::vector<cv::Point2f> clean;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (i != 5 && i != 12) clean.emplace_back(static_cast<float>(pts[i].x()), static_cast<float>(pts[i].y()));
  }
  cv::Vec4f ref;
  cv::fitLine(clean, ref, cv::DIST_L2, 0, 0.01, 0.01);
  CHECK(std::abs(l.n.x() * ref[0] + l.n.y() * ref[1]) < 1e-5);
  CHECK(std::abs(l.n.x() * ref[2] + l.n.y() * ref[3] - l.d) < 1e-4);
  CHECK(std::abs(l.n.y()) == Approx(1.0).margin(1e-4));
  CHECK(rms == Approx(0.05).margin(2e-3));
}
