// GateCornerModel: a racetick::KeypointModel for colour-highlighted gates. Inside the target box
// (full resolution) it finds the gate's inner opening, places sub-pixel edge points on each side
// of the opening along the side's normal (level crossing of a continuous colour score), fits one
// line per side and intersects neighbouring lines: the 4 inner corners, ordered TL TR BR BL. The frame
// is 0.26 m deep and GATE_3D lies on its mid-plane: each side's measured edge is then moved onto the
// mid-plane with the gate's 3D model at the pose the corners give (square PnP, twice).
//
// Labels follow the image: TL is the corner nearest the image's top-left diagonal. A gate seen from
// its back looks the same as from its front (the frame is symmetric), so its labels are the mirror
// of the gate frame's; the pose PnP then gives is the symmetric one (same opening, normal flipped).
//
// Partial views (the opening cut by the image border) give a defined result:
//  - all 4 corners found: visible = {1,1,1,1};
//  - one corner cut off (both of its sides partly seen): that corner is extrapolated from its two
//    side lines (it may lie outside the image), flagged visible = false, confidence x0.6;
//  - fewer than 3 corners seen (a whole side out of view): std::nullopt.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "racetick/concepts/keypoint_model.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/perception/gate_color.hpp"

namespace racetick {

enum class CornerRefinement : std::uint8_t {
  edge_lines,     ///< sub-pixel edge points along each side, a line per side, intersections (default)
  corner_subpix,  ///< cv::cornerSubPix on the colour score around the polygon corners
  none,           ///< the contour polygon's vertices (pixel accuracy; for comparison)
};

struct GateCornerModelConfig {
  GateColor color;
  /// The search region is the target box grown by this fraction of its larger side on each side
  /// (the ring is 0.4 opening sides wide), and by at least roi_margin_min_px.
  double roi_margin = 0.45;
  int roi_margin_min_px = 6;
  /// approxPolyDP tolerance as a fraction of the opening's perimeter.
  double approx_epsilon = 0.04;
  /// The coarse mask samples every n-th pixel, n = target box side / this (1..coarse_stride_max).
  double coarse_px_per_sample = 48.0;
  int coarse_stride_max = 6;
  /// The opening picked inside the region must overlap the target box by this IoU.
  double min_box_iou = 0.3;
  CornerRefinement refinement = CornerRefinement::edge_lines;
  /// Edge points per side (upper bound; fewer on short sides), in the final pass and in the first
  /// pass (which only has to get the sides to a pixel or so for the final one).
  int samples_per_side = 24;
  int first_pass_samples_per_side = 12;
  /// The final pass's profiles start this far inside the opening from the first pass's line (from
  /// further in where that is not in the opening: a side face's band).
  double refined_inside_px = 3.0;
  /// Move each side's measured edge onto the frame's mid-plane with the gate's 3D model (see
  /// correct_depth_parallax); needs the camera the frames come from and the gate's dimensions.
  bool compensate_parallax = true;
  Camera camera = Camera::ai_grand_prix();
  GateModel gate{};
  /// Shaded inner side face's score relative to the front face (GateColor puts it at 0.5): the area
  /// edge lands this far from the face's far edge towards its near edge.
  double side_face_score = 0.5;
  /// Confidence multiplier when a corner is extrapolated (cut by the border).
  double partial_confidence_factor = 0.6;
};

class GateCornerModel {
 public:
  explicit GateCornerModel(GateCornerModelConfig config = {}) : config_(config) {}

  [[nodiscard]] const GateCornerModelConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::size_t failure_count() const noexcept { return failures_; }
  /// RMS distance (px) of the edge points to their fitted lines on the last successful call.
  [[nodiscard]] double last_edge_rms_px() const noexcept { return last_rms_; }

  std::optional<GateCorners> locate(const ImageView& frame, const Detection& target) noexcept {
    if (frame.empty()) return std::nullopt;
    try {
      return run(frame, target);
    } catch (...) {  // cv::Exception or bad_alloc: no corners this frame
      ++failures_;
      return std::nullopt;
    }
  }

 private:
  struct Line {  // n . p = d, |n| = 1
    Eigen::Vector2d n = Eigen::Vector2d::UnitX();
    double d = 0.0;
  };
  struct Side {
    Eigen::Vector2d a, b;  // polygon vertices, full-resolution px
    Line line;
  };
  struct Run {  // non-gate pixels x0..x1 of coarse-mask row y; bx0..by1: its hole's box at the root
    int y, x0, x1;
    std::int32_t parent;
    int bx0, by0, bx1, by1;
  };

  std::optional<GateCorners> run(const ImageView& frame, const Detection& target) {
    const int W = frame.width_px;
    const int H = frame.height_px;
    // Target box in continuous pixel coordinates, then the search region around it.
    const double bx0 = (target.bbox.cx - 0.5 * target.bbox.w) * W;
    const double by0 = (target.bbox.cy - 0.5 * target.bbox.h) * H;
    const double bx1 = (target.bbox.cx + 0.5 * target.bbox.w) * W;
    const double by1 = (target.bbox.cy + 0.5 * target.bbox.h) * H;
    if (!(bx1 > bx0 && by1 > by0)) return std::nullopt;
    const double margin = std::max(static_cast<double>(config_.roi_margin_min_px),
                                   config_.roi_margin * std::max(bx1 - bx0, by1 - by0));
    const int rx0 = std::clamp(static_cast<int>(std::floor(bx0 - margin)), 0, W - 1);
    const int ry0 = std::clamp(static_cast<int>(std::floor(by0 - margin)), 0, H - 1);
    const int rx1 = std::clamp(static_cast<int>(std::ceil(bx1 + margin)), rx0 + 1, W);
    const int ry1 = std::clamp(static_cast<int>(std::ceil(by1 + margin)), ry0 + 1, H);
    const cv::Rect roi(rx0, ry0, rx1 - rx0, ry1 - ry0);
    if (roi.width < 6 || roi.height < 6) return std::nullopt;

    const cv::Mat src = as_mat(frame);
    // The coarse opening (holes of the colour mask, hull, polygon) needs pixel accuracy only: on
    // large targets the mask tests every `stride`-th pixel of every `stride`-th row (1..6: a 200 px
    // opening is traced on 1/16 of its pixels); the sub-pixel stage below samples the full frame.
    // Its cost is the frame's memory (each tested row is read from end to end): prefetched.
    const double box_side = std::max(bx1 - bx0, by1 - by0);
    const int stride = std::clamp(static_cast<int>(box_side / config_.coarse_px_per_sample), 1,
                                  std::max(1, config_.coarse_stride_max));
    const int mw = (roi.width + stride - 1) / stride;
    const int mh = (roi.height + stride - 1) / stride;
    if (mw < 6 || mh < 6) return std::nullopt;
    if (!coarse_polygon(frame, roi, stride, mw, mh, bx0, by0, bx1, by1)) return std::nullopt;
    const double st = stride;
    const auto full = [&](const cv::Point& p) { return Eigen::Vector2d(rx0 + st * p.x, ry0 + st * p.y); };
    const std::size_t m = poly_n_;
    if (m < 4 || m > 10) return std::nullopt;

    // Sides of the polygon; those along the region's border are not gate edges.
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    for (std::size_t k = 0; k < m; ++k) centroid += full(poly_[k]);
    centroid /= static_cast<double>(m);
    std::size_t real = 0;
    std::array<bool, 10> gap_before{};  // a border side precedes real side k
    bool pending_gap = false;
    std::size_t first_real = m;
    for (std::size_t k = 0; k < m; ++k) {
      if (border_side(k, mw, mh)) continue;
      first_real = k;
      break;
    }
    if (first_real == m) return std::nullopt;
    for (std::size_t j = 0; j < m; ++j) {
      const std::size_t k = (first_real + j) % m;
      if (border_side(k, mw, mh)) {
        pending_gap = true;
        continue;
      }
      if (real == 4) return std::nullopt;  // more than four gate edges: not a square opening
      const cv::Point& a = poly_[k];
      const cv::Point& b = poly_[(k + 1) % m];
      sides_[real].a = full(a);
      sides_[real].b = full(b);
      gap_before[real] = pending_gap;
      pending_gap = false;
      ++real;
    }
    gap_before[0] = gap_before[0] || pending_gap;  // wrap-around gap before the first real side
    if (real != 4) return std::nullopt;            // a whole side out of view: < 3 corners

    double rms_sum = 0.0;
    for (std::size_t k = 0; k < 4; ++k) sides_[k].line = line_through(sides_[k].a, sides_[k].b);
    if (config_.refinement == CornerRefinement::edge_lines) {
      // Two passes: the polygon's vertices are only pixel-accurate (and where the border cuts the
      // opening, several pixels off), so the second pass samples along the refined sides, between
      // the refined corners. The first pass only has to get the sides' directions and the corners
      // to a pixel or so: it uses few edge points.
      for (int pass = 0; pass < 2; ++pass) {
        if (pass == 1) resegment(gap_before);
        rms_sum = 0.0;
        for (std::size_t k = 0; k < 4; ++k) {
          double rms = 0.0;
          if (refine_side(frame, sides_[k], centroid, stride, pass == 1, rms)) rms_sum += rms;
        }
      }
    }

    // Corner k joins side k-1 and side k (the polygon's vertex shared by them).
    std::array<Eigen::Vector2d, 4> px;
    std::array<bool, 4> vis{};
    for (std::size_t k = 0; k < 4; ++k) {
      const Side& prev = sides_[(k + 3) % 4];
      const Side& cur = sides_[k];
      if (config_.refinement == CornerRefinement::none && !gap_before[k]) {
        px[k] = cur.a;
      } else if (!intersect(prev.line, cur.line, px[k])) {
        return std::nullopt;
      }
      vis[k] = !gap_before[k];
    }
    if (config_.refinement == CornerRefinement::corner_subpix) subpix(src, roi, px, vis);
    int visible = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      // A corner far outside the region is a bad intersection (nearly parallel sides).
      const double slack = 2.0 * (roi.width + roi.height);
      if (!(std::abs(px[k].x() - centroid.x()) < slack && std::abs(px[k].y() - centroid.y()) < slack)) {
        return std::nullopt;
      }
      if (vis[k] && (px[k].x() < -0.5 || px[k].y() < -0.5 || px[k].x() > W - 0.5 || px[k].y() > H - 0.5)) {
        vis[k] = false;
      }
      visible += vis[k] ? 1 : 0;
    }
    if (visible < 3) return std::nullopt;

    last_rms_ = rms_sum / 4.0;
    std::array<std::size_t, 4> label_src{};
    GateCorners out = order_corners(px, vis, label_src);
    if (config_.refinement == CornerRefinement::edge_lines && config_.compensate_parallax) {
      correct_depth_parallax(out, label_src);
    }
    const double fit = config_.refinement == CornerRefinement::edge_lines ? std::exp(-last_rms_ / 0.8) : 0.8;
    out.confidence = std::clamp(fit * (visible == 4 ? 1.0 : config_.partial_confidence_factor), 0.0, 1.0);
    return out;
  }

  // Moves each side's end points onto the refined lines: to the intersection with the neighbouring
  // side where the corner is seen, else the foot of the old end point (a border cut).
  void resegment(const std::array<bool, 10>& gap_before) noexcept {
    std::array<Eigen::Vector2d, 4> a, b;
    for (std::size_t k = 0; k < 4; ++k) {
      const Side& s = sides_[k];
      a[k] = s.a - s.line.n * (s.line.n.dot(s.a) - s.line.d);
      b[k] = s.b - s.line.n * (s.line.n.dot(s.b) - s.line.d);
    }
    for (std::size_t k = 0; k < 4; ++k) {
      Eigen::Vector2d p;
      const std::size_t prev = (k + 3) % 4;
      if (!gap_before[k] && intersect(sides_[prev].line, sides_[k].line, p)) {
        a[k] = p;
        b[prev] = p;
      }
    }
    for (std::size_t k = 0; k < 4; ++k) {
      sides_[k].a = a[k];
      sides_[k].b = b[k];
    }
  }

  // The coarse opening, allocation-free (cv::findContours copies the mask and allocates its contour
  // storage on every call). The coarse mask is the colour test at every stride-th pixel of the
  // region, its outermost rows and columns counted as gate colour (an opening cut by the region's
  // border stays a hole). Its holes are then the 4-connected components of non-gate pixels: run-length
  // labelling with union-find, one pass over the region. The hole whose box best matches the target
  // box (IoU >= min_box_iou) gives the polygon: the convex hull of its pixels grown by one pixel
  // (the gate pixels bordering it; a gate behind this one, seen through the opening and touching its
  // edge, notches the hole, the hull removes the notch), simplified with Douglas-Peucker at
  // approx_epsilon of the hull's perimeter. Result: poly_[0, poly_n_), mask px.
  bool coarse_polygon(const ImageView& f, const cv::Rect& roi, int stride, int mw, int mh, double bx0,
                      double by0, double bx1, double by1) {  // bad_alloc (first call) goes to locate()
    poly_n_ = 0;
    if (buffers_w_ != f.width_px || buffers_h_ != f.height_px) {  // once per frame size
      buffers_w_ = f.width_px;
      buffers_h_ = f.height_px;
      runs_.reserve(static_cast<std::size_t>(f.width_px / 2 + 1) * static_cast<std::size_t>(f.height_px));
      row_lo_.resize(static_cast<std::size_t>(f.height_px) + 2);
      row_hi_.resize(static_cast<std::size_t>(f.height_px) + 2);
      pts_yx_.reserve(2 * static_cast<std::size_t>(f.height_px) + 8);
      hull_.reserve(4 * static_cast<std::size_t>(f.height_px) + 16);
    }
    // Runs of non-gate pixels per mask row, joined to the overlapping runs of the row above.
    const detail::ColorTest test(config_.color);
    runs_.clear();
    std::size_t prev_begin = 0, prev_end = 0;
    const std::size_t step = 3 * static_cast<std::size_t>(stride);
    for (int y = 1; y < mh - 1; ++y) {
      const std::uint8_t* row = f.row(roi.y + y * stride) + 3 * static_cast<std::size_t>(roi.x);
      if (y + 1 < mh - 1) {  // the next sampled row is far from this one: ask for it early
        const std::uint8_t* next = row + f.stride_bytes * static_cast<std::size_t>(stride);
        for (std::size_t b = 0; b < 3 * static_cast<std::size_t>(roi.width); b += 64)
          __builtin_prefetch(next + b);
      }
      const std::size_t begin = runs_.size();
      int x = 1;
      while (x < mw - 1) {
        while (x < mw - 1) {
          const std::uint8_t* q = row + step * static_cast<std::size_t>(x);
          if (!test(q[0], q[1], q[2])) break;
          ++x;
        }
        if (x >= mw - 1) break;
        const int x0 = x;
        while (x < mw - 1) {
          const std::uint8_t* q = row + step * static_cast<std::size_t>(x);
          if (test(q[0], q[1], q[2])) break;
          ++x;
        }
        const auto id = static_cast<std::int32_t>(runs_.size());
        runs_.push_back(Run{y, x0, x - 1, id, x0, y, x - 1, y});  // within the reserved capacity
      }
      const std::size_t end = runs_.size();
      for (std::size_t i = prev_begin, j = begin; i < prev_end && j < end;) {
        if (runs_[i].x1 < runs_[j].x0) {
          ++i;
        } else if (runs_[j].x1 < runs_[i].x0) {
          ++j;
        } else {
          unite(i, j);
          if (runs_[i].x1 < runs_[j].x1) {
            ++i;
          } else {
            ++j;
          }
        }
      }
      prev_begin = begin;
      prev_end = end;
    }
    // Each hole's box (kept at its root, the hole's first run), then the best match.
    for (std::size_t i = 0; i < runs_.size(); ++i) {
      const std::size_t r = find(i);
      if (r == i) continue;
      Run& root = runs_[r];
      root.bx0 = std::min(root.bx0, runs_[i].x0);
      root.bx1 = std::max(root.bx1, runs_[i].x1);
      root.by1 = std::max(root.by1, runs_[i].y);
    }
    const double st = stride;
    std::size_t best = runs_.size();
    double best_iou = config_.min_box_iou;
    for (std::size_t i = 0; i < runs_.size(); ++i) {
      const Run& r = runs_[i];
      if (r.parent != static_cast<std::int32_t>(i)) continue;
      // The box of the gate pixels bordering the hole, from its first hole pixel on.
      const double x0 = roi.x + st * r.bx0, y0 = roi.y + st * r.by0;
      const double x1 = roi.x + st * (r.bx1 + 1.0), y1 = roi.y + st * (r.by1 + 1.0);
      const double ix = std::min(x1, bx1) - std::max(x0, bx0);
      const double iy = std::min(y1, by1) - std::max(y0, by0);
      if (ix <= 0.0 || iy <= 0.0) continue;
      const double inter = ix * iy;
      const double iou = inter / ((x1 - x0) * (y1 - y0) + (bx1 - bx0) * (by1 - by0) - inter);
      if (iou > best_iou) {
        best_iou = iou;
        best = i;
      }
    }
    if (best == runs_.size()) return false;
    // Row extents of the hole grown by one pixel (4-neighbours), rows by0 - 1 .. by1 + 1.
    const int ylo = runs_[best].by0 - 1, yhi = runs_[best].by1 + 1;
    for (int y = ylo; y <= yhi; ++y) {
      row_lo_[static_cast<std::size_t>(y)] = mw;
      row_hi_[static_cast<std::size_t>(y)] = -1;
    }
    const auto widen = [&](int y, int lo, int hi) {
      int& l = row_lo_[static_cast<std::size_t>(y)];
      int& h = row_hi_[static_cast<std::size_t>(y)];
      l = std::min(l, lo);
      h = std::max(h, hi);
    };
    for (std::size_t i = best; i < runs_.size() && runs_[i].y <= runs_[best].by1; ++i) {
      if (find(i) != best) continue;
      const Run& r = runs_[i];
      widen(r.y, r.x0 - 1, r.x1 + 1);
      widen(r.y - 1, r.x0, r.x1);
      widen(r.y + 1, r.x0, r.x1);
    }
    pts_yx_.clear();
    for (int y = ylo; y <= yhi; ++y) {
      const int l = row_lo_[static_cast<std::size_t>(y)], h = row_hi_[static_cast<std::size_t>(y)];
      if (h < l) continue;
      pts_yx_.emplace_back(l, y);
      if (h > l) pts_yx_.emplace_back(h, y);
    }
    if (pts_yx_.size() < 3) return false;
    // Monotone chain on the points sorted by (y, x): in swapped coordinates the usual algorithm.
    const auto turn = [](const cv::Point& o, const cv::Point& a, const cv::Point& b) {
      return static_cast<long>(a.y - o.y) * (b.x - o.x) - static_cast<long>(a.x - o.x) * (b.y - o.y);
    };
    hull_.resize(2 * pts_yx_.size());
    std::size_t k = 0;
    for (std::size_t i = 0; i < pts_yx_.size(); ++i) {
      while (k >= 2 && turn(hull_[k - 2], hull_[k - 1], pts_yx_[i]) <= 0) --k;
      hull_[k++] = pts_yx_[i];
    }
    for (std::size_t i = pts_yx_.size() - 1, lower = k + 1; i-- > 0;) {
      while (k >= lower && turn(hull_[k - 2], hull_[k - 1], pts_yx_[i]) <= 0) --k;
      hull_[k++] = pts_yx_[i];
    }
    const std::size_t n = k - 1;  // the last point repeats the first
    if (n < 3) return false;
    double perimeter = 0.0;
    for (std::size_t i = 0; i < n; ++i) perimeter += cv::norm(hull_[(i + 1) % n] - hull_[i]);
    const double eps = std::max(1.0, config_.approx_epsilon * perimeter);
    // Douglas-Peucker on the closed hull: split at two nearly opposite vertices.
    const auto far_from = [&](std::size_t a) {
      std::size_t arg = a;
      long d_best = -1;
      for (std::size_t i = 0; i < n; ++i) {
        const cv::Point d = hull_[i] - hull_[a];
        const long d2 = static_cast<long>(d.x) * d.x + static_cast<long>(d.y) * d.y;
        if (d2 > d_best) {
          d_best = d2;
          arg = i;
        }
      }
      return arg;
    };
    const std::size_t b = far_from(0);
    const std::size_t a = far_from(b);
    if (a == b) return false;
    bool ok = push_vertex(hull_[a]);
    ok = ok && simplify(a, b, n, eps);
    ok = ok && push_vertex(hull_[b]);
    ok = ok && simplify(b, a, n, eps);
    if (!ok) return false;
    // The split vertices a and b are kept by construction: drop any vertex (those included) within
    // eps / sqrt(2) of the line through its neighbours, as cv::approxPolyDP's second stage does.
    for (bool removed = true; removed && poly_n_ > 3;) {
      removed = false;
      for (std::size_t i = 0; i < poly_n_ && poly_n_ > 3; ++i) {
        const cv::Point2d p0(poly_[(i + poly_n_ - 1) % poly_n_]), p1(poly_[i]), p2(poly_[(i + 1) % poly_n_]);
        const cv::Point2d d = p2 - p0, v = p1 - p0;
        const double cross = d.x * v.y - d.y * v.x;
        if (cross * cross <= 0.5 * eps * eps * d.dot(d) && (p1 - p0).dot(p2 - p1) >= 0.0) {
          for (std::size_t j = i; j + 1 < poly_n_; ++j) poly_[j] = poly_[j + 1];
          --poly_n_;
          removed = true;
        }
      }
    }
    return true;
  }

  // Douglas-Peucker between hull vertices i and j (indices modulo n, walking forward), appending
  // the kept interior vertices in order. False when the polygon gets more than 10 vertices.
  bool simplify(std::size_t i, std::size_t j, std::size_t n, double eps) noexcept {
    const std::size_t span = (j + n - i) % n;
    if (span < 2) return true;
    const cv::Point2d p0(hull_[i]), d = cv::Point2d(hull_[j]) - p0;
    const double len = std::max(1e-9, std::hypot(d.x, d.y));
    std::size_t arg = i;
    double d_best = -1.0;
    for (std::size_t s = 1; s < span; ++s) {
      const std::size_t idx = (i + s) % n;
      const cv::Point2d v = cv::Point2d(hull_[idx]) - p0;
      const double dist = std::abs(d.x * v.y - d.y * v.x) / len;
      if (dist > d_best) {
        d_best = dist;
        arg = idx;
      }
    }
    if (d_best <= eps) return true;
    return simplify(i, arg, n, eps) && push_vertex(hull_[arg]) && simplify(arg, j, n, eps);
  }

  bool push_vertex(const cv::Point& p) noexcept {
    if (poly_n_ == poly_.size()) return false;
    poly_[poly_n_++] = p;
    return true;
  }

  std::size_t find(std::size_t i) noexcept {  // union-find root, path halving
    while (static_cast<std::size_t>(runs_[i].parent) != i) {
      const auto gp = runs_[static_cast<std::size_t>(runs_[i].parent)].parent;
      runs_[i].parent = gp;
      i = static_cast<std::size_t>(gp);
    }
    return i;
  }
  void unite(std::size_t a, std::size_t b) noexcept {  // the root is the set's first run
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) {
      runs_[b].parent = static_cast<std::int32_t>(a);
    } else {
      runs_[a].parent = static_cast<std::int32_t>(b);
    }
  }

  [[nodiscard]] bool border_side(std::size_t k, int w, int h) const noexcept {
    const cv::Point& a = poly_[k];
    const cv::Point& b = poly_[(k + 1) % poly_n_];
    // One pixel of tolerance: the contour trace cuts the region's corners diagonally.
    return (a.x <= 1 && b.x <= 1) || (a.y <= 1 && b.y <= 1) || (a.x >= w - 2 && b.x >= w - 2) ||
           (a.y >= h - 2 && b.y >= h - 2);
  }

  static Line line_through(const Eigen::Vector2d& a, const Eigen::Vector2d& b) noexcept {
    const Eigen::Vector2d t = (b - a).normalized();
    Line l;
    l.n = Eigen::Vector2d(-t.y(), t.x());
    l.d = l.n.dot(a);
    return l;
  }

  static bool intersect(const Line& l1, const Line& l2, Eigen::Vector2d& p) noexcept {
    const double det = l1.n.x() * l2.n.y() - l1.n.y() * l2.n.x();
    if (std::abs(det) < 1e-6) return false;
    p = Eigen::Vector2d((l1.d * l2.n.y() - l2.d * l1.n.y()) / det, (l1.n.x() * l2.d - l2.n.x() * l1.d) / det);
    return true;
  }

  // The colour score (GateColor) with its normalisation folded into the weights, in float.
  struct Score {
    float wb, wg, wr, w0;
    explicit Score(const GateColor& c) noexcept {
      const double inv = 1.0 / (c.score_hi - c.score_lo);
      wb = static_cast<float>(c.score_wb * inv);
      wg = static_cast<float>(c.score_wg * inv);
      wr = static_cast<float>(c.score_wr * inv);
      w0 = static_cast<float>(-c.score_lo * inv);
    }
    [[nodiscard]] float operator()(const std::uint8_t* p) const noexcept {
      const float v =
          wb * static_cast<float>(p[0]) + wg * static_cast<float>(p[1]) + wr * static_cast<float>(p[2]) + w0;
      return std::min(1.0f, std::max(0.0f, v));
    }
    // Bilinear at (x, y), pixel centres at integer coordinates; 0 <= x < width - 1, same for y.
    [[nodiscard]] float at(const ImageView& f, double x, double y) const noexcept {
      const int x0 = static_cast<int>(x);
      const int y0 = static_cast<int>(y);
      const auto ax = static_cast<float>(x - x0);
      const auto ay = static_cast<float>(y - y0);
      const std::uint8_t* p = f.row(y0) + 3 * static_cast<std::size_t>(x0);
      const std::uint8_t* q = p + f.stride_bytes;
      const float top = (*this)(p) + ax * ((*this)(p + 3) - (*this)(p));
      const float bottom = (*this)(q) + ax * ((*this)(q + 3) - (*this)(q));
      return top + ay * (bottom - top);
    }
  };

  // Moves side s onto the sub-pixel edge. Along normals through points of the coarse side, the
  // profile of the score runs from the opening (0) outward into the ring's front face (1); where the
  // frame's shaded inner side face is seen (off-axis views) there is a band at side_face_score in
  // between, up to a quarter of the side wide at close range. The profile therefore walks outward
  // until it has been on the front face for a few pixels (or gives up), and is normalised by that
  // face's measured level. The edge is where a perfect step with the same area would be; with the
  // band that is part-way across it (correct_depth_parallax models both cases). Then a total least
  // squares line with one pass of outlier rejection. Keeps the coarse line when too few points.
  // `refined`: s comes from the first pass (sub-pixel): the profiles start closer to it, and
  // further in only where that start is not in the opening (a side face's band).
  bool refine_side(const ImageView& f, Side& s, const Eigen::Vector2d& centroid, int stride, bool refined,
                   double& rms) noexcept {
    const Eigen::Vector2d ab = s.b - s.a;
    const double len = ab.norm();
    if (len < 3.0) return false;
    const Eigen::Vector2d t = ab / len;
    Eigen::Vector2d n(-t.y(), t.x());
    if (n.dot(0.5 * (s.a + s.b) - centroid) < 0.0) n = -n;  // from the opening into the ring
    // Start this far inside the opening (the coarse side is off by up to the mask's stride).
    const double inside_far = std::max(std::max(2.0, 1.5 * stride), std::min(0.1 * len, 8.0));
    double inside = refined ? std::min(inside_far, config_.refined_inside_px) : inside_far;
    const double reach = std::clamp(0.35 * len, 4.0, 90.0);  // the band is at most ~0.25 * len
    const double step = len > 160.0 ? 1.0 : 0.5;
    const int plateau = std::max(3, static_cast<int>(std::lround(1.5 / step)));  // samples on the face
    const int count_cap =
        std::clamp(static_cast<int>(len / 1.5), 3, std::clamp(config_.samples_per_side, 3, 48));
    int count = refined ? count_cap : std::min(count_cap, std::max(3, config_.first_pass_samples_per_side));
    const Score score(config_.color);
    const double x_max = f.width_px - 1.001, y_max = f.height_px - 1.001;
    std::size_t np = 0;
    double walked = inside + 4.0;  // length of the last profile, px
    for (int i = 0; i < count; ++i) {
      if (i == count - 1 && !refined && count < count_cap &&
          4 * (np + 1) < 3 * static_cast<std::size_t>(count)) {
        // Many profiles rejected (something touches the edge): the few points left are not enough
        // for the final pass's directions; sample the side as densely as the final pass does.
        count = count_cap;
        np = 0;
        i = -1;
        continue;
      }
      const double u = 0.12 + 0.76 * (i + 0.5) / count;  // stay clear of the corners
      if (i + 1 < count) {
        // Each sample of a profile across a horizontal side is on another row of the frame, a cache
        // miss when the frame is cold: ask for the next profile's pixels (as long as the last one
        // walked) while this one is read.
        const double u_next = 0.12 + 0.76 * (i + 1.5) / count;
        const Eigen::Vector2d c_next = s.a + u_next * ab - inside * n;
        for (double d = 0.0; d <= walked + 2.0; d += 1.0) {
          const double qx = c_next.x() + n.x() * d, qy = c_next.y() + n.y() * d;
          if (!(qx >= 0.0 && qy >= 0.0 && qx <= x_max && qy <= y_max)) break;
          const std::uint8_t* p = f.row(static_cast<int>(qy)) + 3 * static_cast<std::size_t>(qx);
          __builtin_prefetch(p);
          __builtin_prefetch(p + f.stride_bytes);
        }
      }
      Eigen::Vector2d c;
      int ns = 0;
      int run = 0;  // consecutive samples on the front face
      bool in_image = true;
      bool in_opening = true;
      for (;;) {
        const int max_samples =
            std::min(static_cast<int>((inside + reach) / step) + 1, static_cast<int>(prof_.size()));
        c = s.a + u * ab - inside * n;
        ns = 0;
        run = 0;
        in_image = true;
        in_opening = true;
        for (; ns < max_samples && run < plateau; ++ns) {
          const double qx = c.x() + n.x() * (ns * step);
          const double qy = c.y() + n.y() * (ns * step);
          // A profile leaving the image (a side cut by the border) reads no edge.
          if (!(qx >= 0.0 && qy >= 0.0 && qx <= x_max && qy <= y_max)) {
            in_image = false;
            break;
          }
          const float v = score.at(f, qx, qy);
          prof_[static_cast<std::size_t>(ns)] = v;
          // The profile must start in the opening.
          if (ns < 2 && v > 0.2f) {
            in_opening = false;
            break;
          }
          run = v >= 0.8f ? run + 1 : 0;
        }
        if (in_opening || inside >= inside_far) break;
        inside = inside_far;  // started on a side face's band: from further in, for the whole side
      }
      walked = ns * step;
      // The profile must end on the front face.
      if (!in_image || !in_opening || run < plateau) continue;
      double level = 0.0;  // the front face's level in this profile (noise is clipped at 1)
      for (int j = ns - plateau; j < ns; ++j) level += prof_[static_cast<std::size_t>(j)];
      level /= plateau;
      double area = 0.0;  // integral of (1 - score / level), trapezoids
      for (int j = 0; j + 1 < ns; ++j) {
        const double v0 = std::min(1.0, prof_[static_cast<std::size_t>(j)] / level);
        const double v1 = std::min(1.0, prof_[static_cast<std::size_t>(j + 1)] / level);
        area += step * (1.0 - 0.5 * (v0 + v1));
      }
      edge_pts_[np++] = c + n * area;
    }
    if (np < 3) return false;
    Line l;
    if (!fit_line(np, nullptr, l, rms)) return false;
    // One pass of outlier rejection (noise spikes, a gate behind this one touching the edge).
    std::size_t kept = 0;
    const double cut = std::max(0.75, 2.5 * rms);
    for (std::size_t i = 0; i < np; ++i) {
      keep_[i] = std::abs(l.n.dot(edge_pts_[i]) - l.d) <= cut;
      if (keep_[i]) ++kept;
    }
    if (kept >= 3 && kept < np) fit_line(np, &keep_, l, rms);
    s.line = l;
    return true;
  }

  // Depth parallax. GATE_3D lies on the frame's mid-plane; the frame is depth_m deep. Per side, the
  // area edge measured by refine_side is the near (camera-side) face's inner edge when the frame's
  // inner side face is hidden, and part-way across that face (side_face_score) between its far and
  // near edges when it is seen. At the pose the corners give, project the near, far and mid-plane
  // edges at two points of each side, predict what refine_side measured, and move the measured line
  // by the difference to the mid-plane. Twice (the pose from the corrected corners is better); always
  // from the measured lines, so nothing accumulates. A side-view error in the pose (IPPE's other
  // branch) only changes this second-order term.
  void correct_depth_parallax(GateCorners& out, const std::array<std::size_t, 4>& src) noexcept {
    std::array<Line, 4> measured;
    for (std::size_t j = 0; j < 4; ++j) {  // labelled side j joins corners j and j + 1
      const std::size_t a = src[j], b = src[(j + 1) % 4];
      if (b == (a + 1) % 4) {
        measured[j] = sides_[a].line;  // original corner k joins sides k - 1 and k
      } else if (a == (b + 1) % 4) {
        measured[j] = sides_[b].line;
      } else {
        return;
      }
    }
    const std::array<Eigen::Vector3d, corner_count> model = config_.gate.inner_corners_gate();
    const double half_depth = 0.5 * config_.gate.depth_m;
    GateCorners cur = out;
    for (bool& v : cur.visible) v = true;  // extrapolated corners are as good for the pose
    for (int iteration = 0; iteration < 2; ++iteration) {
      const PoseQuery query{cur, config_.camera, config_.gate, no_previous_, 0.0};
      const std::optional<GatePose> pose = pnp_.solve(query);
      if (!pose) return;
      const Eigen::Matrix3d& R = pose->R_cam_gate;
      const Eigen::Vector3d& p = pose->p_cam_gate_m;
      const Eigen::Vector3d cam_gate = -R.transpose() * p;  // camera centre, gate frame
      const Eigen::Vector3d near_offset(0.0, 0.0, cam_gate.z() >= 0.0 ? half_depth : -half_depth);
      Eigen::Vector2d centre = Eigen::Vector2d::Zero();
      for (const auto& c : cur.px) centre += 0.25 * c;
      std::array<Line, 4> corrected;
      for (std::size_t j = 0; j < 4; ++j) {
        const Eigen::Vector3d& A = model[j];
        const Eigen::Vector3d& B = model[(j + 1) % 4];
        const Eigen::Vector3d inward = -(A + B).normalized();  // the inner face's normal
        const bool face_seen = inward.dot(cam_gate - A) > 0.0;
        const Line& l = measured[j];
        std::array<Eigen::Vector2d, 2> q;
        for (std::size_t k = 0; k < 2; ++k) {
          const double s = k == 0 ? 0.25 : 0.75;
          const Eigen::Vector3d mid = (1.0 - s) * A + s * B;
          const Eigen::Vector3d m_cam = R * mid + p;
          const Eigen::Vector3d n_cam = R * (mid + near_offset) + p;
          const Eigen::Vector3d f_cam = R * (mid - near_offset) + p;
          if (m_cam.z() < 0.05 || n_cam.z() < 0.05 || f_cam.z() < 0.05) return;
          const Eigen::Vector2d um = config_.camera.project(m_cam);
          const Eigen::Vector2d un = config_.camera.project(n_cam);
          const Eigen::Vector2d uf = config_.camera.project(f_cam);
          const Eigen::Vector2d foot = um - l.n * (l.n.dot(um) - l.d);  // on the measured line
          const Eigen::Vector2d out_n = l.n.dot(foot - centre) >= 0.0 ? l.n : Eigen::Vector2d(-l.n);
          const double pos_near = out_n.dot(un), pos_far = out_n.dot(uf);
          const double predicted =
              face_seen ? pos_far + (1.0 - config_.side_face_score) * (pos_near - pos_far) : pos_near;
          q[k] = foot + out_n * (out_n.dot(um) - predicted);
        }
        corrected[j] = line_through(q[0], q[1]);
      }
      for (std::size_t j = 0; j < 4; ++j) {
        Eigen::Vector2d c;
        if (!intersect(corrected[(j + 3) % 4], corrected[j], c)) return;
        cur.px[j] = c;
      }
    }
    out.px = cur.px;
  }

  bool fit_line(std::size_t np, const std::array<bool, 48>* keep, Line& l, double& rms) const noexcept {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    double cnt = 0.0;
    for (std::size_t i = 0; i < np; ++i) {
      if (keep && !(*keep)[i]) continue;
      mean += edge_pts_[i];
      cnt += 1.0;
    }
    if (cnt < 3.0) return false;
    mean /= cnt;
    double sxx = 0.0, sxy = 0.0, syy = 0.0;
    for (std::size_t i = 0; i < np; ++i) {
      if (keep && !(*keep)[i]) continue;
      const Eigen::Vector2d d = edge_pts_[i] - mean;
      sxx += d.x() * d.x();
      sxy += d.x() * d.y();
      syy += d.y() * d.y();
    }
    // Direction = principal axis of the scatter; normal is perpendicular.
    const double theta = 0.5 * std::atan2(2.0 * sxy, sxx - syy);
    l.n = Eigen::Vector2d(-std::sin(theta), std::cos(theta));
    l.d = l.n.dot(mean);
    double ss = 0.0;
    for (std::size_t i = 0; i < np; ++i) {
      if (keep && !(*keep)[i]) continue;
      const double r = l.n.dot(edge_pts_[i]) - l.d;
      ss += r * r;
    }
    rms = std::sqrt(ss / cnt);
    return true;
  }

  // cv::cornerSubPix on the colour score around the visible corners (comparison method).
  void subpix(const cv::Mat& src, const cv::Rect& roi, std::array<Eigen::Vector2d, 4>& px,
              const std::array<bool, 4>& vis) {
    if (score_buf_.rows < src.rows || score_buf_.cols < src.cols)
      score_buf_.create(src.rows, src.cols, CV_8UC1);
    cv::Mat score = score_buf_(cv::Rect(0, 0, roi.width, roi.height));
    const cv::Mat in = src(roi);
    for (int y = 0; y < roi.height; ++y) {
      const std::uint8_t* p = in.ptr<std::uint8_t>(y);
      std::uint8_t* q = score.ptr<std::uint8_t>(y);
      for (int x = 0; x < roi.width; ++x) {
        q[x] = cv::saturate_cast<std::uint8_t>(
            255.0 * gate_score(p[3 * x], p[3 * x + 1], p[3 * x + 2], config_.color));
      }
    }
    pts_.clear();
    for (std::size_t k = 0; k < 4; ++k) {
      if (vis[k])
        pts_.emplace_back(static_cast<float>(px[k].x() - roi.x), static_cast<float>(px[k].y() - roi.y));
    }
    const int win = std::clamp(static_cast<int>(0.08 * std::min(roi.width, roi.height)), 2, 5);
    bool inside = true;
    for (const cv::Point2f& p : pts_) {
      const double x = p.x, y = p.y;
      inside = inside && x > win + 1 && y > win + 1 && x < roi.width - win - 2 && y < roi.height - win - 2;
    }
    if (!inside || pts_.empty()) return;
    cv::cornerSubPix(score, pts_, cv::Size(win, win), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 20, 0.01));
    std::size_t j = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      if (!vis[k]) continue;
      px[k] = Eigen::Vector2d(static_cast<double>(pts_[j].x) + roi.x, static_cast<double>(pts_[j].y) + roi.y);
      ++j;
    }
  }

  // TL TR BR BL: clockwise on screen (increasing atan2 with y down) starting from the corner whose
  // direction from the centre is closest to the image's top-left diagonal. For an upright gate
  // this is the gate frame's (-0.75, -0.75) corner of GATE_3D; a rolled view keeps the same rule.
  // `src[j]` = the index in `px` of label j.
  static GateCorners order_corners(const std::array<Eigen::Vector2d, 4>& px, const std::array<bool, 4>& vis,
                                   std::array<std::size_t, 4>& src) noexcept {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& p : px) c += p;
    c /= 4.0;
    std::array<double, 4> ang{};
    std::array<std::size_t, 4> idx{0, 1, 2, 3};
    for (std::size_t k = 0; k < 4; ++k) ang[k] = std::atan2(px[k].y() - c.y(), px[k].x() - c.x());
    std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return ang[a] < ang[b]; });
    constexpr double tl = -0.75 * 3.14159265358979323846;
    std::size_t start = 0;
    double best = 1e9;
    for (std::size_t k = 0; k < 4; ++k) {
      const double d = std::abs(std::remainder(ang[idx[k]] - tl, 2.0 * 3.14159265358979323846));
      if (d < best) {
        best = d;
        start = k;
      }
    }
    GateCorners out;
    for (std::size_t k = 0; k < 4; ++k) {
      src[k] = idx[(start + k) % 4];
      out.px[k] = px[src[k]];
      out.visible[k] = vis[src[k]];
    }
    return out;
  }

  static SquarePnpConfig pnp_config() noexcept {
    SquarePnpConfig c;
    c.image_margin_px = 1e4;  // an extrapolated corner may lie well outside the image
    return c;
  }

  GateCornerModelConfig config_;
  cv::Mat score_buf_;  // corner_subpix only
  // Coarse stage buffers, sized for the whole frame on the first call with that frame size.
  std::vector<Run> runs_;
  std::vector<int> row_lo_, row_hi_;  // the chosen hole's row extents, grown by one pixel
  std::vector<cv::Point> pts_yx_;     // its outline points, sorted by row then column
  std::vector<cv::Point> hull_;
  std::array<cv::Point, 10> poly_{};
  std::size_t poly_n_ = 0;
  int buffers_w_ = 0, buffers_h_ = 0;
  std::vector<cv::Point2f> pts_;
  std::array<Side, 4> sides_{};
  std::array<Eigen::Vector2d, 48> edge_pts_{};
  std::array<bool, 48> keep_{};
  std::array<float, 256> prof_{};
  SquarePnpSolver pnp_{pnp_config()};  // the pose for the parallax model
  std::optional<GatePose> no_previous_;
  std::size_t failures_ = 0;
  double last_rms_ = 0.0;
};

static_assert(KeypointModel<GateCornerModel>);

}  // namespace racetick
