// Test support: synthetic frames of orange square gate rings (cv::fillPoly, sub-pixel vertices,
// anti-aliased) on a cluttered noisy background, with the projected inner corners as truth. Used by
// the unit tests that do not need the simulator; the accuracy tests use racetick::sim frames.
#pragma once

#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/image_view.hpp"
#include "racetick/core/image_view_mat.hpp"

namespace racetick::test {

struct SynthGateTruth {
  std::array<Eigen::Vector2d, 4> inner_px;  // TL TR BR BL
  std::array<Eigen::Vector2d, 4> outer_px;
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // tight box of the inner opening (continuous px)
};

inline const cv::Scalar gate_orange(0, 130, 255);

/// T_cam_gate: gate pose in the camera frame (p_cam = T * p_gate).
inline SynthGateTruth project_gate(const Camera& cam, const Eigen::Isometry3d& T_cam_gate,
                                   const GateModel& model = {}) {
  SynthGateTruth t;
  const auto inner = model.inner_corners_gate();
  const auto outer = model.outer_corners_gate();
  t.x0 = t.y0 = 1e9;
  t.x1 = t.y1 = -1e9;
  for (std::size_t k = 0; k < 4; ++k) {
    t.inner_px[k] = cam.project(T_cam_gate * inner[k]);
    t.outer_px[k] = cam.project(T_cam_gate * outer[k]);
    // continuous coordinates: pixel centre i covers [i - 0.5, i + 0.5) -> +0.5
    t.x0 = std::min(t.x0, t.inner_px[k].x() + 0.5);
    t.x1 = std::max(t.x1, t.inner_px[k].x() + 0.5);
    t.y0 = std::min(t.y0, t.inner_px[k].y() + 0.5);
    t.y1 = std::max(t.y1, t.inner_px[k].y() + 0.5);
  }
  return t;
}

/// A gate `range_m` ahead, displaced laterally and rolled/yawed.
inline Eigen::Isometry3d gate_pose(double x_m, double y_m, double range_m, double yaw_rad = 0.0,
                                   double roll_rad = 0.0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitY()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x_m, y_m, range_m);
  return T;
}

// Inside a convex quadrilateral (either winding)?
inline bool inside_quad(const std::array<Eigen::Vector2d, 4>& q, double x, double y) {
  int pos = 0, neg = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    const Eigen::Vector2d& a = q[k];
    const Eigen::Vector2d& b = q[(k + 1) % 4];
    const double c = (b.x() - a.x()) * (y - a.y()) - (b.y() - a.y()) * (x - a.x());
    (c >= 0.0 ? pos : neg) += 1;
  }
  return pos == 4 || neg == 4;
}

/// A cluttered background: vertical gradient (sky to ground), grey/green/blue boxes.
inline void background(cv::Mat& img, std::mt19937_64& rng) {
  for (int y = 0; y < img.rows; ++y) {
    const double f = static_cast<double>(y) / img.rows;
    img.row(y).setTo(cv::Scalar(200 - 120 * f, 170 - 80 * f, 140 - 60 * f));
  }
  std::uniform_int_distribution<int> ux(0, img.cols - 1), uy(0, img.rows - 1), us(5, 60), uc(30, 200);
  for (int i = 0; i < 12; ++i) {
    const int g = uc(rng);
    cv::rectangle(img, cv::Rect(ux(rng), uy(rng), us(rng), us(rng)), cv::Scalar(g + 20, g, g - 20),
                  cv::FILLED);
  }
}

/// Draws the ring with area coverage from 8x8 sub-samples per pixel (pixel centre at integer
/// coordinates, the convention of Camera::project): no rasteriser bias in the corner truth.
inline void draw_gate(cv::Mat& img, const SynthGateTruth& t, const cv::Scalar& color = gate_orange) {
  constexpr int ss = 8;
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const auto& p : t.outer_px) {
    x0 = std::min(x0, p.x()), y0 = std::min(y0, p.y()), x1 = std::max(x1, p.x()), y1 = std::max(y1, p.y());
  }
  const int xa = std::max(0, static_cast<int>(std::floor(x0)) - 1);
  const int ya = std::max(0, static_cast<int>(std::floor(y0)) - 1);
  const int xb = std::min(img.cols - 1, static_cast<int>(std::ceil(x1)) + 1);
  const int yb = std::min(img.rows - 1, static_cast<int>(std::ceil(y1)) + 1);
  for (int y = ya; y <= yb; ++y) {
    auto* p = img.ptr<std::uint8_t>(y);
    for (int x = xa; x <= xb; ++x) {
      // Pixels whose four corners agree are wholly in or out (the ring is much wider than a pixel).
      int corners_in = 0;
      for (const double dy : {-0.5, 0.5}) {
        for (const double dx : {-0.5, 0.5}) {
          corners_in += inside_quad(t.outer_px, x + dx, y + dy) && !inside_quad(t.inner_px, x + dx, y + dy);
        }
      }
      if (corners_in == 0) continue;
      int hits = corners_in == 4 ? ss * ss : 0;
      for (int i = 0; i < ss && corners_in != 4; ++i) {
        for (int j = 0; j < ss; ++j) {
          const double sx = x - 0.5 + (j + 0.5) / ss;
          const double sy = y - 0.5 + (i + 0.5) / ss;
          if (inside_quad(t.outer_px, sx, sy) && !inside_quad(t.inner_px, sx, sy)) ++hits;
        }
      }
      if (hits == 0) continue;
      const double f = hits / static_cast<double>(ss * ss);
      for (int c = 0; c < 3; ++c) {
        p[3 * x + c] = cv::saturate_cast<std::uint8_t>((1.0 - f) * p[3 * x + c] + f * color[c]);
      }
    }
  }
}

inline void add_noise(cv::Mat& img, double sigma, std::mt19937_64& rng) {
  cv::theRNG().state = rng();
  cv::Mat n(img.size(), CV_16SC3);
  cv::randn(n, cv::Scalar::all(0.0), cv::Scalar::all(sigma));
  cv::Mat sum;
  cv::add(img, n, sum, cv::noArray(), CV_16SC3);
  sum.convertTo(img, CV_8UC3);
}

}  // namespace racetick::test
