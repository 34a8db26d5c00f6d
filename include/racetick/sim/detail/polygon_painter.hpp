// Fills scene polygons into a BGR frame through the camera model: near-plane and guard-rectangle
// clipping, edges subdivided under lens distortion (straight scene edges are curves in the image),
// the half-pixel inset for object faces, and the pixel box of a projected quad (ground truth).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "racetick/core/camera.hpp"
#include "racetick/sim/detail/polygon_clip.hpp"
#include "racetick/sim/detail/polygon_inset.hpp"

namespace racetick::sim::detail {

/// The region of normalised image coordinates whose projection covers the frame: the image plus a
/// 2 px margin (so the clipped fill covers the border pixels), or under distortion the bounding box
/// of the undistorted image border plus 6 % (inside it the distortion polynomial is well behaved).
inline ClipRect guard_rect_for(const Camera& camera) {
  const auto& in = camera.intrinsics;
  const int width = in.width_px, height = in.height_px;
  ClipRect g;
  if (!in.has_distortion()) {
    const double m = 2.0;
    g.x0 = (-m - in.cx_px) / in.fx_px;
    g.x1 = (width + m - in.cx_px) / in.fx_px;
    g.y0 = (-m - in.cy_px) / in.fy_px;
    g.y1 = (height + m - in.cy_px) / in.fy_px;
    return g;
  }
  constexpr int border_steps = 40;  // samples per image side
  std::vector<cv::Point2d> border;
  for (int k = 0; k <= border_steps; ++k) {
    const double a = static_cast<double>(k) / border_steps;
    border.emplace_back(a * width, 0.0);
    border.emplace_back(a * width, height);
    border.emplace_back(0.0, a * height);
    border.emplace_back(width, a * height);
  }
  cv::Matx33d K(in.fx_px, 0, in.cx_px, 0, in.fy_px, in.cy_px, 0, 0, 1);
  std::vector<double> dist(in.distortion.begin(), in.distortion.end());
  std::vector<cv::Point2d> und;
  cv::undistortPoints(border, und, K, dist);
  g.x0 = g.y0 = std::numeric_limits<double>::infinity();
  g.x1 = g.y1 = -std::numeric_limits<double>::infinity();
  for (const auto& p : und) {
    g.x0 = std::min(g.x0, p.x);
    g.x1 = std::max(g.x1, p.x);
    g.y0 = std::min(g.y0, p.y);
    g.y1 = std::max(g.y1, p.y);
  }
  const double mx = 0.06 * (g.x1 - g.x0), my = 0.06 * (g.y1 - g.y0);
  g.x0 -= mx;
  g.x1 += mx;
  g.y0 -= my;
  g.y1 += my;
  return g;
}

/// A pixel bounding box (x0, y0) - (x1, y1).
struct PixelBox {
  double x0 = 0.0, y0 = 0.0, x1 = 0.0, y1 = 0.0;
};

class PolygonPainter {
 public:
  PolygonPainter(const Camera& camera, double near_plane_m)
      : camera_(camera),
        near_plane_m_(near_plane_m),
        distorted_(camera.intrinsics.has_distortion()),
        guard_(guard_rect_for(camera)) {}

  [[nodiscard]] const ClipRect& guard() const noexcept { return guard_; }

  [[nodiscard]] Eigen::Vector2d normalised_to_px(const Eigen::Vector2d& q) const noexcept {
    return camera_.project(Eigen::Vector3d(q.x(), q.y(), 1.0));
  }

  /// Near-clips the camera-frame polygon v[0..n) into normalised image coordinates.
  void clip_and_normalise(const Eigen::Vector3d* v, int n, std::vector<Eigen::Vector2d>& out) {
    clip_near(v, n, near_plane_m_, clip3_);
    to_normalised(clip3_, out);
  }

  /// Fills the directions d = (x, y, 1) of the guard rectangle with c_lo <= n.d < c_hi (sky and
  /// ground bands).
  void fill_band(cv::Mat& img, const Eigen::Vector3d& n, double c_lo, double c_hi, const cv::Scalar& colour) {
    band_a_.assign(
        {{guard_.x0, guard_.y0}, {guard_.x1, guard_.y0}, {guard_.x1, guard_.y1}, {guard_.x0, guard_.y1}});
    clip_half_plane(band_a_, band_b_, n.x(), n.y(), n.z() - c_lo);
    clip_half_plane(band_b_, band_a_, -n.x(), -n.y(), c_hi - n.z());
    fill_normalised(img, band_a_, colour, /*already_guarded=*/true);
  }

  /// Fills a camera-frame polygon (near-clipped, guarded).
  void fill_polygon3d(cv::Mat& img, const Eigen::Vector3d* v, int n, const cv::Scalar& colour) {
    clip_and_normalise(v, n, poly_d_);
    fill_normalised(img, poly_d_, colour, false);
  }

  /// Fills a polygon in normalised image coordinates. `inset`: the faces of objects (gates,
  /// distractors) are inset by half a pixel; the sky and ground bands and tiles are not, they tile
  /// the image without gaps.
  void fill_normalised(cv::Mat& img, std::vector<Eigen::Vector2d>& poly, const cv::Scalar& colour,
                       bool already_guarded, bool inset = false) {
    if (poly.size() < 3) return;
    if (!already_guarded) {
      poly_c_ = poly;
      clip_to_rect(poly_c_, poly_b_, guard_);
      if (poly_c_.size() < 3) return;
      subdivide_and_project(poly_c_, px_);
    } else {
      subdivide_and_project(poly, px_);
    }
    if (inset && !inset_half_pixel(px_, inset_)) return;
    constexpr int shift = 3;
    constexpr double scale = 1 << shift;
    ipts_.clear();
    // OpenCV convention (also the camera model's): pixel centres at integer coordinates.
    for (const auto& p : px_) {
      ipts_.emplace_back(static_cast<int>(std::lround(p.x() * scale)),
                         static_cast<int>(std::lround(p.y() * scale)));
    }
    if (distorted_) {
      fill_curved(img, colour, shift);
    } else {
      cv::fillConvexPoly(img, ipts_.data(), static_cast<int>(ipts_.size()), colour, cv::LINE_8, shift);
    }
  }

  /// Pixel bounding box of a near-clipped, guarded camera-frame quad; false when nothing is left.
  bool projected_box(const Eigen::Vector3d* v, PixelBox& box) {
    clip_and_normalise(v, 4, poly_a_);
    if (poly_a_.size() < 3) return false;
    clip_to_rect(poly_a_, poly_b_, guard_);
    if (poly_a_.size() < 3) return false;
    subdivide_and_project(poly_a_, px_);
    if (px_.empty()) return false;
    box.x0 = box.y0 = 1e18;
    box.x1 = box.y1 = -1e18;
    for (const auto& p : px_) {
      box.x0 = std::min(box.x0, p.x());
      box.y0 = std::min(box.y0, p.y());
      box.x1 = std::max(box.x1, p.x());
      box.y1 = std::max(box.y1, p.y());
    }
    return true;
  }

 private:
  void subdivide_and_project(const std::vector<Eigen::Vector2d>& poly,
                             std::vector<Eigen::Vector2d>& px) const {
    px.clear();
    const std::size_t n = poly.size();
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Vector2d& a = poly[k];
      if (!distorted_) {
        px.push_back(normalised_to_px(a));
        continue;
      }
      // Straight edges in the scene are curves in a distorted image: subdivide (~8 px steps at f=320).
      const Eigen::Vector2d& b = poly[(k + 1) % n];
      const int steps = std::clamp(static_cast<int>(std::ceil((b - a).norm() / 0.025)), 1, 64);
      for (int s = 0; s < steps; ++s)
        px.push_back(normalised_to_px(a + (b - a) * (static_cast<double>(s) / steps)));
    }
  }

  // A face under distortion (ipts_, its sides curved). cv::fillPoly leaves out boundary pixels on
  // slanted edges that cv::fillConvexPoly fills (the half-pixel inset is made for the latter): with it
  // the colour corner median rose from 0.20 to 0.35 px as soon as any distortion was set. So: one
  // convex fill when the polygon is convex (a barrel lens bulges the sides outwards); else a fan of
  // convex fills from the vertices' mean when the polygon is star-shaped from it (a pincushion bows
  // them in a little); else fillPoly.
  void fill_curved(cv::Mat& img, const cv::Scalar& colour, int shift) {
    const std::size_t n = ipts_.size();
    auto cross = [](const cv::Point& o, const cv::Point& a, const cv::Point& b) {
      return static_cast<double>(a.x - o.x) * (b.y - o.y) - static_cast<double>(a.y - o.y) * (b.x - o.x);
    };
    double area2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) area2 += cross(cv::Point(0, 0), ipts_[i], ipts_[(i + 1) % n]);
    const double sign = area2 >= 0.0 ? 1.0 : -1.0;
    // Convex up to the fixed-point rounding: no vertex more than 1/16 px inside the chord of its two
    // neighbours (a side subdivided along a nearly straight curve has vertices dented by the rounding).
    bool convex = true;
    for (std::size_t i = 0; i < n && convex; ++i) {
      const cv::Point& a = ipts_[i];
      const cv::Point& c = ipts_[(i + 2) % n];
      const double chord = std::hypot(static_cast<double>(c.x - a.x), static_cast<double>(c.y - a.y));
      convex = sign * cross(a, ipts_[(i + 1) % n], c) >= -0.0625 * (1 << shift) * std::max(chord, 1.0);
    }
    if (convex) {
      cv::fillConvexPoly(img, ipts_.data(), static_cast<int>(n), colour, cv::LINE_8, shift);
      return;
    }
    double mx = 0.0, my = 0.0;
    for (const cv::Point& p : ipts_) mx += p.x, my += p.y;
    const cv::Point c(static_cast<int>(std::lround(mx / static_cast<double>(n))),
                      static_cast<int>(std::lround(my / static_cast<double>(n))));
    bool star = true;
    for (std::size_t i = 0; i < n && star; ++i) star = sign * cross(c, ipts_[i], ipts_[(i + 1) % n]) >= 0.0;
    if (star) {
      for (std::size_t i = 0; i < n; ++i) {
        const std::array<cv::Point, 3> tri{c, ipts_[i], ipts_[(i + 1) % n]};
        cv::fillConvexPoly(img, tri.data(), 3, colour, cv::LINE_8, shift);
      }
      return;
    }
    const cv::Point* pts = ipts_.data();
    const int npts = static_cast<int>(n);
    cv::fillPoly(img, &pts, &npts, 1, colour, cv::LINE_8, shift);
  }

  Camera camera_;
  double near_plane_m_;
  bool distorted_;
  ClipRect guard_;
  // Scratch (reused: no allocation after warm-up).
  std::vector<Eigen::Vector3d> clip3_;
  std::vector<Eigen::Vector2d> poly_a_, poly_b_, poly_c_, poly_d_, band_a_, band_b_, px_, inset_;
  std::vector<cv::Point> ipts_;
};

}  // namespace racetick::sim::detail
