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
  /// The coarse mask samples every n-th pixel, n = target box side / this (1..4).
  double coarse_px_per_sample = 48.0;
  /// The opening picked inside the region must overlap the target box by this IoU.
  double min_box_iou = 0.3;
  CornerRefinement refinement = CornerRefinement::edge_lines;
  /// Edge points per side (upper bound; fewer on short sides).
  int samples_per_side = 24;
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
  explicit GateCornerModel(GateCornerModelConfig config = {}) : config_(config) {
    contours_.reserve(256);
    hierarchy_.reserve(256);
    poly_.reserve(32);
    hull_.reserve(512);
  }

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
    // The coarse opening (contours, hull, polygon) needs pixel accuracy only: on large targets the
    // mask tests every `stride`-th pixel of every `stride`-th row (1..4: a 200 px opening is traced on
    // 1/16 of its pixels); the sub-pixel stage below samples the full-resolution frame.
    const double box_side = std::max(bx1 - bx0, by1 - by0);
    const int stride = std::clamp(static_cast<int>(box_side / config_.coarse_px_per_sample), 1, 4);
    const int mw = (roi.width + stride - 1) / stride;
    const int mh = (roi.height + stride - 1) / stride;
    if (mw < 6 || mh < 6) return std::nullopt;
    if (mask_buf_.rows < H || mask_buf_.cols < W) mask_buf_.create(H, W, CV_8UC1);  // once per size
    cv::Mat mask = mask_buf_(cv::Rect(0, 0, mw, mh));
    gate_color_mask(src(roi), mask, config_.color, stride);
    // Close the region's border with gate colour so an opening cut by it stays a hole.
    mask.row(0).setTo(255);
    mask.row(mh - 1).setTo(255);
    mask.col(0).setTo(255);
    mask.col(mw - 1).setTo(255);
    cv::findContours(mask, contours_, hierarchy_, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);
    const double st = stride;
    const auto full = [&](const cv::Point& p) { return Eigen::Vector2d(rx0 + st * p.x, ry0 + st * p.y); };

    // The hole that best matches the target box.
    int best = -1;
    double best_iou = config_.min_box_iou;
    for (std::size_t i = 0; i < contours_.size(); ++i) {
      if (hierarchy_[i][3] < 0) continue;
      const cv::Rect r = cv::boundingRect(contours_[i]);
      const double x0 = rx0 + st * (r.x + 1.0), y0 = ry0 + st * (r.y + 1.0);
      const double x1 = rx0 + st * (r.x + r.width - 1.0), y1 = ry0 + st * (r.y + r.height - 1.0);
      const double ix = std::min(x1, bx1) - std::max(x0, bx0);
      const double iy = std::min(y1, by1) - std::max(y0, by0);
      if (ix <= 0.0 || iy <= 0.0) continue;
      const double inter = ix * iy;
      const double iou = inter / ((x1 - x0) * (y1 - y0) + (bx1 - bx0) * (by1 - by0) - inter);
      if (iou > best_iou) {
        best_iou = iou;
        best = static_cast<int>(i);
      }
    }
    if (best < 0) return std::nullopt;
    // The convex hull: a gate behind this one, seen through the opening and touching its edge,
    // notches the hole; the opening itself is convex.
    cv::convexHull(contours_[static_cast<std::size_t>(best)], hull_);
    const double eps = std::max(1.0, config_.approx_epsilon * cv::arcLength(hull_, true));
    cv::approxPolyDP(hull_, poly_, eps, true);
    const std::size_t m = poly_.size();
    if (m < 4 || m > 10 || !cv::isContourConvex(poly_)) return std::nullopt;

    // Sides of the polygon; those along the region's border are not gate edges.
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    for (const cv::Point& p : poly_) centroid += full(p);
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
      // the refined corners.
      for (int pass = 0; pass < 2; ++pass) {
        if (pass == 1) resegment(gap_before);
        rms_sum = 0.0;
        for (std::size_t k = 0; k < 4; ++k) {
          double rms = 0.0;
          if (refine_side(frame, sides_[k], centroid, stride, rms)) rms_sum += rms;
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

  [[nodiscard]] bool border_side(std::size_t k, int w, int h) const noexcept {
    const cv::Point& a = poly_[k];
    const cv::Point& b = poly_[(k + 1) % poly_.size()];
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

  // Colour score at a sub-pixel position (bilinear), pixel centres at integer coordinates.
  [[nodiscard]] double score_at(const ImageView& f, double x, double y) const noexcept {
    x = std::clamp(x, 0.0, f.width_px - 1.001);
    y = std::clamp(y, 0.0, f.height_px - 1.001);
    const int x0 = static_cast<int>(x);
    const int y0 = static_cast<int>(y);
    const double ax = x - x0;
    const double ay = y - y0;
    const auto px = [&](int xx, int yy) {
      const std::uint8_t* p = f.row(yy) + 3 * xx;
      return gate_score(p[0], p[1], p[2], config_.color);
    };
    return (1.0 - ay) * ((1.0 - ax) * px(x0, y0) + ax * px(x0 + 1, y0)) +
           ay * ((1.0 - ax) * px(x0, y0 + 1) + ax * px(x0 + 1, y0 + 1));
  }

  // Moves side s onto the sub-pixel edge. Along normals through points of the coarse side, the
  // profile of the score runs from the opening (0) outward into the ring's front face (1); where the
  // frame's shaded inner side face is seen (off-axis views) there is a band at side_face_score in
  // between, up to a quarter of the side wide at close range. The profile therefore walks outward
  // until it has been on the front face for a few pixels (or gives up), and is normalised by that
  // face's measured level. The edge is where a perfect step with the same area would be; with the
  // band that is part-way across it (correct_depth_parallax models both cases). Then a total least
  // squares line with one pass of outlier rejection. Keeps the coarse line when too few points.
  bool refine_side(const ImageView& f, Side& s, const Eigen::Vector2d& centroid, int stride,
                   double& rms) noexcept {
    const Eigen::Vector2d ab = s.b - s.a;
    const double len = ab.norm();
    if (len < 3.0) return false;
    const Eigen::Vector2d t = ab / len;
    Eigen::Vector2d n(-t.y(), t.x());
    if (n.dot(0.5 * (s.a + s.b) - centroid) < 0.0) n = -n;  // from the opening into the ring
    // Start this far inside the opening (the coarse side is off by up to the mask's stride).
    const double inside = std::clamp(0.1 * len, std::max(2.0, 1.5 * stride), 8.0);
    const double reach = std::clamp(0.35 * len, 4.0, 90.0);  // the band is at most ~0.25 * len
    const double step = len > 160.0 ? 1.0 : 0.5;
    const int plateau = std::max(3, static_cast<int>(std::lround(1.5 / step)));  // samples on the face
    const int max_samples =
        std::min(static_cast<int>((inside + reach) / step) + 1, static_cast<int>(prof_.size()));
    const int count = std::clamp(static_cast<int>(len / 1.5), 3, std::min(config_.samples_per_side, 48));
    std::size_t np = 0;
    for (int i = 0; i < count; ++i) {
      const double u = 0.12 + 0.76 * (i + 0.5) / count;  // stay clear of the corners
      const Eigen::Vector2d c = s.a + u * ab - inside * n;
      int ns = 0;
      int run = 0;  // consecutive samples on the front face
      bool in_image = true;
      for (; ns < max_samples && run < plateau; ++ns) {
        const Eigen::Vector2d q = c + n * (ns * step);
        // A profile leaving the image (a side cut by the border) reads no edge: score_at clamps.
        if (q.x() < 0.0 || q.y() < 0.0 || q.x() > f.width_px - 1.0 || q.y() > f.height_px - 1.0) {
          in_image = false;
          break;
        }
        const double v = score_at(f, q.x(), q.y());
        prof_[static_cast<std::size_t>(ns)] = v;
        run = v >= 0.8 ? run + 1 : 0;
      }
      // The profile must start in the opening and end on the front face.
      if (!in_image || run < plateau || prof_[0] > 0.2 || prof_[1] > 0.2) continue;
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
  cv::Mat mask_buf_;   // full-frame sized once; the region uses its top-left corner
  cv::Mat score_buf_;  // corner_subpix only
  std::vector<std::vector<cv::Point>> contours_;
  std::vector<cv::Vec4i> hierarchy_;
  std::vector<cv::Point> poly_;
  std::vector<cv::Point> hull_;
  std::vector<cv::Point2f> pts_;
  std::array<Side, 4> sides_{};
  std::array<Eigen::Vector2d, 48> edge_pts_{};
  std::array<bool, 48> keep_{};
  std::array<double, 256> prof_{};
  SquarePnpSolver pnp_{pnp_config()};  // the pose for the parallax model
  std::optional<GatePose> no_previous_;
  std::size_t failures_ = 0;
  double last_rms_ = 0.0;
};

static_assert(KeypointModel<GateCornerModel>);

}  // namespace racetick
