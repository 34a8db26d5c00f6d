// ColorGateDetector: a racetick::Detector for highlighted (VQ1) gates. Thresholds the gate colour on
// a downscaled frame, finds the square frame's inner opening as a hole of the ring (contours with
// hierarchy), keeps quadrilateral holes with a gate-like ring around them and returns the opening's
// normalised YOLO-style box with a confidence from the shape fit. Openings cut by the image border,
// and openings split in two by a pole seen through them, are still found. After the first frame of
// a size, a frame allocates nothing and runs on the calling thread (detail/contour_tracing,
// contour_hull and a fused 2x2-mean colour mask replace findContours, convexHull and resize, result
// for result).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "racetick/concepts/detector.hpp"
#include "racetick/perception/detail/contour_hull.hpp"
#include "racetick/perception/detail/contour_tracing.hpp"
#include "racetick/perception/detail/gate_candidates.hpp"
#include "racetick/perception/detail/opening_box.hpp"
#include "racetick/perception/detail/polygon_border.hpp"
#include "racetick/perception/detail/quad_shape.hpp"
#include "racetick/perception/detail/ring_crossing.hpp"
#include "racetick/perception/gate_color.hpp"

namespace racetick {

/// The detector's colour: the gate colour including its paler glow (saturation >= 0.45), so the
/// glow the VQ1 look paints around and on the frame joins the ring instead of cutting holes in it.
inline GateColor detector_gate_color() noexcept {
  GateColor c;
  c.saturation_min = 0.45;
  return c;
}

struct ColorGateDetectorConfig {
  /// Detection runs on the frame resized by this factor (0 < scale <= 1). 0.5 quarters the work per
  /// pixel stage and still finds 20 px openings (10 px at half scale).
  double scale = 0.5;
  GateColor color = detector_gate_color();
  /// Openings whose longer side is below this (full-resolution px, ~40 m for the default camera) are
  /// ignored: below it the hole is a few pixels at detection scale, and slivers between rings of far
  /// gates look like one.
  double min_opening_px = 14.0;
  /// approxPolyDP tolerance as a fraction of the hole's perimeter.
  double approx_epsilon = 0.045;
  /// Hole area / fitted quadrilateral area must lie in [min_quad_fill, 1 / min_quad_fill].
  double min_quad_fill = 0.82;
  /// Hole area / its convex hull's area: below this the hole is not an opening (a notch from a
  /// gate seen through the opening and touching its edge stays above it).
  double min_solidity = 0.25;
  /// Interior angles of the opening's quadrilateral (perspective of a square) within this range.
  double min_corner_angle_deg = 35.0;
  /// Area of the ring's outer contour over the hole's area when both are seen whole: 3.24 head-on for
  /// a 2.7 m / 1.5 m frame, 5.0 with the VQ1 glow in the mask (0.22 m beyond the frame, 5 cm into the
  /// opening: (3.14 / 1.4)^2); both score 1. Off-axis the frame's depth adds its side faces to the
  /// ring and takes them from the hole, which then narrows across the view: the upper bound grows with
  /// the hole's elongation (long / short side), ring_ratio_max_square x elongation, up to
  /// ring_ratio_max (about 60 deg off-axis). A square hole in a fat ring is no gate.
  double ring_ratio_nominal_lo = 3.0;
  double ring_ratio_nominal_hi = 6.0;
  double ring_ratio_min = 2.0;
  double ring_ratio_max_square = 6.5;
  double ring_ratio_max = 14.0;
  /// Size of the opening over the size of the hole the mask leaves. The VQ1 glow the mask includes
  /// reaches 5 cm into the 1.5 m opening, so the hole is 1.4 / 1.5 of it: the box is grown about its
  /// centre by this factor (and clipped to the image). 1.0 for a mask without a glow.
  double opening_over_hole = 1.5 / 1.4;
  /// Frame depth over the hole's side (0.26 m / 1.4 m). Off-axis the frame's inner side faces hide
  /// part of the opening across the view: the hole is narrower than the mid-plane opening the box
  /// stands for (GATE_3D). From the hole's elongation the view angle is solved and the box's narrow
  /// side grown to the mid-plane width. 0 for flat gates.
  double depth_over_hole = 0.26 / 1.4;
  /// Two holes of one ring split by a thin bar are merged when the union's bounding box is at most
  /// this over the sum of theirs and the holes fill at least merge_min_fill of the union's hull.
  bool merge_split_openings = true;
  double merge_max_rect_growth = 1.3;
  double merge_min_fill = 0.75;
  /// Drop a cut opening whose ring side is the bar of another, better opening (the background beside
  /// a close gate, closed by the image border: a ring's bar bounds one opening).
  bool drop_background_beside_rings = true;
  /// Confidence multiplier for openings cut by the image border (corners out of view).
  double border_confidence_factor = 0.6;
  /// Candidates below this confidence are dropped.
  double min_confidence = 0.2;
  /// Bounds the work on pathological frames (thousands of speckles): holes beyond it are ignored.
  std::size_t max_holes = 512;
  /// Largest mask (detection-scale pixels) the detector sizes its buffers for, ~25 bytes each: a 4K
  /// frame at scale 0.5 fits. A larger frame is not searched (counted in failure_count()).
  double max_mask_pixels = 1920.0 * 1080.0;
};

class ColorGateDetector {
 public:
  explicit ColorGateDetector(ColorGateDetectorConfig config = {}) : config_(config) { poly_.reserve(64); }

  [[nodiscard]] const ColorGateDetectorConfig& config() const noexcept { return config_; }
  /// Frames on which OpenCV threw or the mask had more borders than the tracer holds (the frame then
  /// yields no detections).
  [[nodiscard]] std::size_t failure_count() const noexcept { return failures_; }
  /// Holes examined on the last frame (diagnostics).
  [[nodiscard]] std::size_t last_hole_count() const noexcept { return last_holes_; }
  /// The binary gate mask of the last frame, at detection scale (for pictures and debugging).
  [[nodiscard]] const cv::Mat& last_mask() const noexcept { return mask_; }

  Detections detect(const ImageView& frame) noexcept {
    Detections out;
    if (frame.empty()) return out;
    try {
      run(frame, out);
    } catch (...) {  // cv::Exception, std::bad_alloc: degrade to "nothing seen"
      ++failures_;
      out.clear();
    }
    return out;
  }

 private:
  using Candidate = detail::GateCandidate;
  using Points = std::span<const cv::Point>;

  // A header over points the tracer or the hull owns, for OpenCV's geometry functions (no copy).
  static cv::Mat points_mat(Points pts) noexcept {
    return cv::Mat(static_cast<int>(pts.size()), 1, CV_32SC2,
                   const_cast<cv::Point*>(pts.data()));  // NOLINT: read-only use
  }

  // Sizes the tracer and the hull for a mask of w x h (the first frame of a size allocates): room
  // for half a corner point and a sixteenth of a border per pixel, ~25 bytes per mask pixel (a
  // frame of the races has ~15 borders and ~600 points at 320 x 180; more is a degraded frame).
  void reserve_for(int w, int h) {
    if (w <= reserved_w_ && h <= reserved_h_) return;
    const std::size_t pixels = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    const std::size_t max_points = pixels / 2 + 4096;
    tracer_.reserve(w, h, max_points, pixels / 16 + 256);
    hull_.reserve(max_points);
    merged_.resize(max_points);
    reserved_w_ = w;
    reserved_h_ = h;
  }

  // A polygon side along the painted image frame. The hole's trace runs one pixel inside the painted
  // frame, and the polygon fitted to its hull leaves the frame's corners diagonally, a pixel or two
  // further in: three pixels of tolerance (a side counted as real there would make the background
  // beside a gate look like a cut opening with two ring sides).
  static constexpr int frame_tolerance_px = 3;

  void run(const ImageView& frame, Detections& out) {
    const cv::Mat src = as_mat(frame);
    const double scale = std::clamp(config_.scale, 0.05, 1.0);
    int w = frame.width_px;
    int h = frame.height_px;
    if (scale < 1.0) {
      w = std::max(8, static_cast<int>(std::lround(frame.width_px * scale)));
      h = std::max(8, static_cast<int>(std::lround(frame.height_px * scale)));
    }
    const double sx = static_cast<double>(frame.width_px) / w;  // full px per detection px
    const double sy = static_cast<double>(frame.height_px) / h;
    if (static_cast<double>(w) * h > config_.max_mask_pixels) {  // beyond what the buffers are sized for
      ++failures_;
      return;
    }
    mask_.create(h, w, CV_8UC1);
    if (w == frame.width_px && h == frame.height_px) {
      gate_color_mask(src, mask_, config_.color);
    } else if (2 * w == frame.width_px && 2 * h == frame.height_px) {
      gate_color_mask_halved(src, mask_, config_.color);  // the default: one pass
    } else {  // other scales: OpenCV's area resize (it allocates and may use OpenCV's threads)
      cv::resize(src, small_, cv::Size(w, h), 0.0, 0.0, cv::INTER_AREA);
      gate_color_mask(small_, mask_, config_.color);
    }
    // A one-pixel gate-coloured frame around the mask: an opening cut by the image border then
    // stays a hole of the ring (closed by the frame) instead of leaking into the background.
    for (int y = 0; y < h; ++y) {
      std::uint8_t* row = mask_.ptr<std::uint8_t>(y);
      if (y == 0 || y == h - 1) {
        std::fill(row, row + w, std::uint8_t{255});
      } else {
        row[0] = row[w - 1] = 255;
      }
    }
    reserve_for(w, h);
    if (!tracer_.trace(mask_)) {  // more borders than the pools hold: a degraded frame
      ++failures_;
      return;
    }

    std::size_t n = 0;
    n_holes_ = 0;
    last_holes_ = 0;
    const double min_side = config_.min_opening_px / std::max(sx, sy);
    for (std::size_t i = 0; i < tracer_.size(); ++i) {
      const int parent = tracer_.hierarchy(i)[3];
      if (parent < 0) continue;  // an outer boundary, not a hole
      if (++last_holes_ > config_.max_holes) break;
      const Points hole = tracer_.contour(i);
      const cv::Rect r = cv::boundingRect(points_mat(hole));
      if (std::max(r.width, r.height) - 1 < min_side || std::min(r.width, r.height) < 5) continue;
      if (n_holes_ < holes_.size())
        holes_[n_holes_++] = detail::HoleRef{static_cast<int>(i), parent, r, false};
      Candidate c;
      c.hole = static_cast<int>(i);
      if (!evaluate(hole, cv::contourArea(points_mat(hole)), static_cast<int>(i), r, w, h, c)) continue;
      add_candidate(c, r, frame, w, h, n);
    }
    if (config_.merge_split_openings) n = merge_split_openings(frame, w, h, n);
    if (config_.drop_background_beside_rings) n = drop_background_beside_rings(n);
    std::sort(candidates_.begin(), candidates_.begin() + static_cast<std::ptrdiff_t>(n),
              [](const Candidate& a, const Candidate& b) { return a.confidence > b.confidence; });
    for (std::size_t k = 0; k < n; ++k) {
      out.push_back(Detection{candidates_[k].bbox, candidates_[k].confidence, 0, -1});
    }
  }

  // Sets the candidate's box from the hole's bounding box `r` (detection px) and keeps it among
  // the best candidates_.size().
  void add_candidate(Candidate& c, const cv::Rect& r, const ImageView& frame, int w, int h, std::size_t& n) {
    c.hole_extent = std::max(r.width, r.height);
    const double grow_x = config_.opening_over_hole * (c.narrow_x ? c.narrow_growth : 1.0);
    const double grow_y = config_.opening_over_hole * (c.narrow_x ? 1.0 : c.narrow_growth);
    c.bbox = detail::opening_box(r, w, h, frame.width_px, frame.height_px, grow_x, grow_y);
    if (c.confidence < config_.min_confidence) return;
    detail::keep_best(candidates_, n, c);
  }

  // A pole or a bar (a distractor, a far gate's side) seen through an opening and touching two of
  // its edges splits the opening into two holes of the same ring, each a poor or a wrong gate. Two
  // neighbouring holes of one ring whose union is a good opening (their hull a quadrilateral they
  // fill to merge_min_fill, the rest being the bar) replace their own candidates by the union's.
  std::size_t merge_split_openings(const ImageView& frame, int w, int h, std::size_t n) {
    for (std::size_t a = 0; a < n_holes_; ++a) {
      for (std::size_t b = a + 1; b < n_holes_; ++b) {
        detail::HoleRef& ha = holes_[a];
        detail::HoleRef& hb = holes_[b];
        if (ha.merged || hb.merged || ha.parent != hb.parent) continue;
        const cv::Rect u = ha.rect | hb.rect;
        // Only whole openings: the background between gates, closed by the image border, is
        // split into many holes of the border's ring.
        if (u.x <= 0 || u.y <= 0 || u.x + u.width >= w || u.y + u.height >= h) continue;
        // Side by side, not one inside the other (a far gate seen through an opening, its ring
        // touching the opening's edge, is a hole inside the opening's box).
        const double overlap = static_cast<double>((ha.rect & hb.rect).area());
        if (overlap > 0.5 * std::min(ha.rect.area(), hb.rect.area())) continue;
        const double rect_sum = static_cast<double>(ha.rect.area() + hb.rect.area());
        if (static_cast<double>(u.area()) > config_.merge_max_rect_growth * rect_sum) continue;
        const Points ca = tracer_.contour(static_cast<std::size_t>(ha.contour));
        const Points cb = tracer_.contour(static_cast<std::size_t>(hb.contour));
        if (ca.size() + cb.size() > merged_.size()) continue;
        std::copy(ca.begin(), ca.end(), merged_.begin());
        std::copy(cb.begin(), cb.end(), merged_.begin() + static_cast<std::ptrdiff_t>(ca.size()));
        const Points both(merged_.data(), ca.size() + cb.size());
        const double area = cv::contourArea(points_mat(ca)) + cv::contourArea(points_mat(cb));
        Candidate c;
        c.hole = ha.contour;
        c.hole2 = hb.contour;
        // evaluate() measures solidity against the union's hull: the bar must be thin.
        if (!evaluate(both, area, -1, u, w, h, c) || c.solidity < config_.merge_min_fill) continue;
        std::size_t kept = 0;  // the halves' own candidates give way to the union
        for (std::size_t k = 0; k < n; ++k) {
          const int hk = candidates_[k].hole;
          if (hk != ha.contour && hk != hb.contour) candidates_[kept++] = candidates_[k];
        }
        n = kept;
        add_candidate(c, u, frame, w, h, n);
        ha.merged = hb.merged = true;  // a hole is merged once (a second bar: left as it is)
      }
    }
    return n;
  }

  // Shape tests on hole contour `i`. Fills the confidence; false when it is not a gate opening.
  // `hole`: its points (a contour, or two merged); `i`: its contour index, -1 when merged (the ring
  // around it is then not tested).
  bool evaluate(Points hole, double hole_area, int i, const cv::Rect& r, int w, int h, Candidate& c) {
    const bool on_border = r.x <= 0 || r.y <= 0 || r.x + r.width >= w || r.y + r.height >= h;
    if (hole_area < 4.0) return false;
    // The polygon is fitted to the hole's convex hull: a gate further away, seen through this
    // opening and touching its edge, notches the hole, but the opening itself is convex. The
    // hull must be a good quadrilateral (a round hole is not); the notch costs confidence.
    const Points hull = hull_.compute(hole);
    if (hull.size() < 3) return false;
    const cv::Mat hull_mat = points_mat(hull);
    const double hull_area = cv::contourArea(hull_mat);
    if (hull_area < 4.0) return false;
    const double solidity = hole_area / hull_area;
    if (solidity < config_.min_solidity) return false;
    c.solidity = solidity;
    const double hull_perimeter = cv::arcLength(hull_mat, true);
    if (on_border) {
      cv::approxPolyDP(hull_mat, poly_, std::max(0.8, config_.approx_epsilon * hull_perimeter), true);
    } else {
      // The smallest tolerance that leaves a quadrilateral: on small holes a fixed one may cut
      // away a whole corner.
      for (const double f : {0.015, 0.025, 0.035, 0.045, 0.06, 0.08}) {
        cv::approxPolyDP(hull_mat, poly_, std::max(0.5, f * hull_perimeter), true);
        if (poly_.size() <= 4) break;
      }
    }
    if (poly_.size() < 3 || !cv::isContourConvex(poly_)) return false;
    const double poly_area = cv::contourArea(poly_);
    if (poly_area <= 0.0) return false;
    const double fill = hull_area / poly_area;
    // Digitisation: on a hole of a few pixels the quadrilateral misses a larger share of the hull.
    const double min_fill = config_.min_quad_fill - 2.0 / std::sqrt(hull_area);
    if (fill < min_fill || fill > 1.0 / min_fill) return false;
    const double quad_score =
        std::clamp(1.0 - 3.0 * std::abs(1.0 - fill), 0.0, 1.0) *
        std::clamp(0.4 + 0.6 * (solidity - config_.min_solidity) / (1.0 - config_.min_solidity), 0.0, 1.0);
    const double cos_max = detail::cos_deg(config_.min_corner_angle_deg);
    if (on_border) return evaluate_cut(w, h, cos_max, quad_score, c);

    if (poly_.size() != 4 || !detail::quad_angles_within(poly_, cos_max)) return false;
    const double elongation = detail::quad_elongation(poly_);
    c.narrow_x = r.width < r.height;
    c.narrow_growth = detail::oblique_growth(elongation, config_.depth_over_hole);
    // The ring around the opening: when the parent component holds only this hole and is seen
    // whole, its outer area over the hole's area must be frame-like. Distractor frames with a
    // thin or huge border fail here; solid blobs never have a hole at all. Two merged holes: the
    // pole between them is part of the ring, no ratio test.
    double ring_score = 0.75;  // unknown (ring merged with the border or another gate)
    if (i >= 0) {
      const int parent = tracer_.hierarchy(static_cast<std::size_t>(i))[3];
      const cv::Mat outer = points_mat(tracer_.contour(static_cast<std::size_t>(parent)));
      const cv::Rect pr = cv::boundingRect(outer);
      const bool parent_whole = pr.x > 0 && pr.y > 0 && pr.x + pr.width < w && pr.y + pr.height < h;
      const bool single_hole = tracer_.hierarchy(static_cast<std::size_t>(parent))[2] == i &&
                               tracer_.hierarchy(static_cast<std::size_t>(i))[0] < 0;
      if (parent_whole && single_hole) {
        const double ratio = cv::contourArea(outer) / hole_area;
        const double ratio_max = std::min(config_.ring_ratio_max, config_.ring_ratio_max_square * elongation);
        if (ratio < config_.ring_ratio_min || ratio > ratio_max) return false;
        const double nominal =
            std::clamp(ratio, config_.ring_ratio_nominal_lo, config_.ring_ratio_nominal_hi);
        const double d = std::log(ratio / nominal) / 0.35;
        ring_score = std::exp(-0.5 * d * d);
      }
    }
    c.confidence = std::clamp(0.3 + 0.7 * quad_score * (0.4 + 0.6 * ring_score), 0.0, 1.0);
    return true;
  }

  // An opening cut by the border (poly_ fitted): the polygon's sides along the image border are
  // not gate edges. A cut opening is convex with at least two real (ring) sides; the background
  // outside a gate is either not convex (a ring corner pokes into it) or bounded by a single ring
  // side. At least one corner of the opening must be seen.
  bool evaluate_cut(int w, int h, double cos_max, double quad_score, Candidate& c) const {
    int real_sides = 0;
    double real_len = 0.0;
    double perimeter = 0.0;
    const std::size_t m = poly_.size();
    if (m > detail::max_cut_polygon_vertices) return false;
    cv::Point2d centroid(0.0, 0.0);
    for (std::size_t k = 0; k < m; ++k) {
      const cv::Point& a = poly_[k];
      const cv::Point& b = poly_[(k + 1) % m];
      centroid += cv::Point2d(a) / static_cast<double>(m);
      const double len = std::hypot(a.x - b.x, a.y - b.y);
      perimeter += len;
      if (detail::side_on_border(a, b, w, h, frame_tolerance_px)) continue;
      c.side_a[static_cast<std::size_t>(real_sides)] = a;
      c.side_b[static_cast<std::size_t>(real_sides)] = b;
      ++real_sides;
      real_len += len;
    }
    if (real_sides < 2 || real_sides > 4 || real_len < 0.4 * perimeter) return false;
    c.ring_sides = static_cast<std::uint8_t>(real_sides);
    c.centroid = centroid;
    if (!detail::seen_corner(poly_, w, h, frame_tolerance_px, cos_max)) return false;
    c.confidence = std::clamp((0.3 + 0.7 * quad_score * 0.85) * config_.border_confidence_factor, 0.0, 1.0);
    return true;
  }

  // A bar of the ring bounds one opening. The background beside a close gate, closed by the image
  // border, looks like a cut opening whose ring is that gate's bar, but across the bar lies the
  // gate's own opening. A cut candidate is dropped when, crossing the mask outward from the middle
  // of one of its ring sides, the first background beyond the bar is inside an opening that is
  // whole (or cut and more confident), and the bar is no wider than that opening (a near ring
  // crossed into a small far gate's hole is wider). Returns the number of candidates kept.
  std::size_t drop_background_beside_rings(std::size_t n) {
    std::size_t kept = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const Candidate& c = candidates_[k];
      if (c.ring_sides == 0 || !beside_other_opening(c, n)) candidates_[kept++] = candidates_[k];
    }
    return kept;
  }

  [[nodiscard]] bool beside_other_opening(const Candidate& c, std::size_t n) const {
    for (std::size_t s = 0; s < c.ring_sides; ++s) {
      const cv::Point2d a(c.side_a[s]), b(c.side_b[s]);
      const cv::Point2d mid = 0.5 * (a + b);
      cv::Point2d nrm(b.y - a.y, a.x - b.x);
      const double len = std::hypot(nrm.x, nrm.y);
      if (len < 4.0) continue;
      nrm /= len;
      if (nrm.dot(mid - c.centroid) < 0.0) nrm = -nrm;  // outward, into the ring
      int ring_px = 0;
      const cv::Point q = detail::first_background_beyond_ring(mask_, mid, nrm, ring_px);
      if (q.x < 0) continue;
      for (std::size_t j = 0; j < n; ++j) {
        const Candidate& o = candidates_[j];
        if (o.hole == c.hole || o.hole2 == c.hole || (o.ring_sides > 0 && o.confidence <= c.confidence))
          continue;
        if (ring_px > o.hole_extent) continue;
        const cv::Point2f qf(static_cast<float>(q.x), static_cast<float>(q.y));
        for (const int hole : {o.hole, o.hole2}) {
          if (hole >= 0 && cv::pointPolygonTest(points_mat(tracer_.contour(static_cast<std::size_t>(hole))),
                                                qf, false) >= 0.0)
            return true;
        }
      }
    }
    return false;
  }

  ColorGateDetectorConfig config_;
  cv::Mat small_;                 // downscaled frame at scales other than 0.5 and 1, reused
  cv::Mat mask_;                  // gate-colour mask at detection scale, reused
  detail::ContourTracer tracer_;  // the mask's borders (holes are the openings), reused
  detail::ContourHull hull_;      // a hole's convex hull, reused
  int reserved_w_ = 0, reserved_h_ = 0;
  std::vector<cv::Point> poly_;
  detail::GateCandidates candidates_{};
  std::array<detail::HoleRef, detail::max_tracked_holes>
      holes_{};  // holes of the last frame that passed the size filter
  std::size_t n_holes_ = 0;
  std::vector<cv::Point> merged_;  // two split holes' points (sized once per mask size)
  std::size_t failures_ = 0;
  std::size_t last_holes_ = 0;
};

static_assert(Detector<ColorGateDetector>);

}  // namespace racetick
