// ColorGateDetector: a racetick::Detector for highlighted (VQ1) gates. Thresholds the gate colour
// on a downscaled frame, finds the square frame's inner opening as a hole of the ring (contours with
// hierarchy), keeps quadrilateral holes with a gate-like ring around them and returns the opening's
// normalised YOLO-style box with a confidence from the shape fit. Openings cut by the image border
// (what the camera sees in TRANSIT) are still found, with a lower confidence.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "racetick/concepts/detector.hpp"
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
  /// Detection runs on the frame resized by this factor (0 < scale <= 1). 0.5 halves the work per
  /// pixel stage by 4 and still finds 20 px openings (10 px at half scale) reliably.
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
  /// Confidence multiplier for openings cut by the image border (corners out of view).
  double border_confidence_factor = 0.6;
  /// Candidates below this confidence are dropped.
  double min_confidence = 0.2;
  /// Bounds the work on pathological frames (thousands of speckles): holes beyond it are ignored.
  std::size_t max_holes = 512;
};

class ColorGateDetector {
 public:
  explicit ColorGateDetector(ColorGateDetectorConfig config = {}) : config_(config) {
    contours_.reserve(1024);
    hierarchy_.reserve(1024);
    poly_.reserve(64);
    hull_.reserve(1024);
  }

  [[nodiscard]] const ColorGateDetectorConfig& config() const noexcept { return config_; }
  /// Frames on which OpenCV threw (the frame then yields no detections).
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
  struct Candidate {
    BBoxNorm bbox;
    double confidence = 0.0;
  };

  void run(const ImageView& frame, Detections& out) {
    const cv::Mat src = as_mat(frame);
    const double scale = std::clamp(config_.scale, 0.05, 1.0);
    const cv::Mat* work = &src;
    if (scale < 1.0) {
      const cv::Size small(std::max(8, static_cast<int>(std::lround(frame.width_px * scale))),
                           std::max(8, static_cast<int>(std::lround(frame.height_px * scale))));
      cv::resize(src, small_, small, 0.0, 0.0, cv::INTER_AREA);
      work = &small_;
    }
    const int w = work->cols;
    const int h = work->rows;
    const double sx = static_cast<double>(frame.width_px) / w;  // full px per detection px
    const double sy = static_cast<double>(frame.height_px) / h;
    mask_.create(h, w, CV_8UC1);
    gate_color_mask(*work, mask_, config_.color);
    // A one-pixel gate-coloured frame around the mask: an opening cut by the image border then
    // stays a hole of the ring (closed by the frame) instead of leaking into the background.
    mask_.row(0).setTo(255);
    mask_.row(h - 1).setTo(255);
    mask_.col(0).setTo(255);
    mask_.col(w - 1).setTo(255);

    cv::findContours(mask_, contours_, hierarchy_, cv::RETR_CCOMP, cv::CHAIN_APPROX_SIMPLE);

    std::size_t n = 0;
    last_holes_ = 0;
    const double min_side = config_.min_opening_px / std::max(sx, sy);
    for (std::size_t i = 0; i < contours_.size(); ++i) {
      const int parent = hierarchy_[i][3];
      if (parent < 0) continue;  // an outer boundary, not a hole
      if (++last_holes_ > config_.max_holes) break;
      const std::vector<cv::Point>& hole = contours_[i];
      const cv::Rect r = cv::boundingRect(hole);
      if (std::max(r.width, r.height) - 1 < min_side || std::min(r.width, r.height) < 5) continue;
      Candidate c;
      if (!evaluate(static_cast<int>(i), r, w, h, c)) continue;
      // Box of the opening in continuous full-resolution coordinates: the hole contour runs on the
      // ring pixels bordering the opening, so the opening starts one pixel inside it (except where
      // the image border closes it).
      const double x0 = (r.x <= 0 ? 0.0 : r.x + 1.0) * sx;
      const double y0 = (r.y <= 0 ? 0.0 : r.y + 1.0) * sy;
      const double x1 = (r.x + r.width >= w ? w : r.x + r.width - 1.0) * sx;
      const double y1 = (r.y + r.height >= h ? h : r.y + r.height - 1.0) * sy;
      // Grown about the hole's centre to the opening; a side closed by the image border stays there.
      const double gx = 0.5 * (config_.opening_over_hole - 1.0) * (x1 - x0);
      const double gy = 0.5 * (config_.opening_over_hole - 1.0) * (y1 - y0);
      const double ox0 = r.x <= 0 ? x0 : std::max(0.0, x0 - gx);
      const double oy0 = r.y <= 0 ? y0 : std::max(0.0, y0 - gy);
      const double ox1 = r.x + r.width >= w ? x1 : std::min(static_cast<double>(frame.width_px), x1 + gx);
      const double oy1 = r.y + r.height >= h ? y1 : std::min(static_cast<double>(frame.height_px), y1 + gy);
      c.bbox = BBoxNorm{0.5 * (ox0 + ox1) / frame.width_px, 0.5 * (oy0 + oy1) / frame.height_px,
                        (ox1 - ox0) / frame.width_px, (oy1 - oy0) / frame.height_px};
      if (c.confidence < config_.min_confidence) continue;
      if (n < candidates_.size()) {
        candidates_[n++] = c;
      } else {  // keep the best: replace the weakest when a better one comes
        auto weakest = std::min_element(
            candidates_.begin(), candidates_.end(),
            [](const Candidate& a, const Candidate& b) { return a.confidence < b.confidence; });
        if (c.confidence > weakest->confidence) *weakest = c;
      }
    }
    std::sort(candidates_.begin(), candidates_.begin() + static_cast<std::ptrdiff_t>(n),
              [](const Candidate& a, const Candidate& b) { return a.confidence > b.confidence; });
    for (std::size_t k = 0; k < n; ++k) {
      out.push_back(Detection{candidates_[k].bbox, candidates_[k].confidence, 0, -1});
    }
  }

  // Shape tests on hole contour `i`. Fills the confidence; false when it is not a gate opening.
  bool evaluate(int i, const cv::Rect& r, int w, int h, Candidate& c) {
    const std::vector<cv::Point>& hole = contours_[static_cast<std::size_t>(i)];
    const bool on_border = r.x <= 0 || r.y <= 0 || r.x + r.width >= w || r.y + r.height >= h;
    const double hole_area = cv::contourArea(hole);
    if (hole_area < 4.0) return false;
    // The polygon is fitted to the hole's convex hull: a gate further away, seen through this
    // opening and touching its edge, notches the hole, but the opening itself is convex. The
    // hull must be a good quadrilateral (a round hole is not); the notch costs confidence.
    cv::convexHull(hole, hull_);
    const double hull_area = cv::contourArea(hull_);
    if (hull_area < 4.0) return false;
    const double solidity = hole_area / hull_area;
    if (solidity < config_.min_solidity) return false;
    const double hull_perimeter = cv::arcLength(hull_, true);
    if (on_border) {
      cv::approxPolyDP(hull_, poly_, std::max(0.8, config_.approx_epsilon * hull_perimeter), true);
    } else {
      // The smallest tolerance that leaves a quadrilateral: on small holes a fixed one may cut
      // away a whole corner.
      for (const double f : {0.015, 0.025, 0.035, 0.045, 0.06, 0.08}) {
        cv::approxPolyDP(hull_, poly_, std::max(0.5, f * hull_perimeter), true);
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

    if (!on_border) {
      if (poly_.size() != 4) return false;
      if (!angles_ok()) return false;
      // The ring around the opening: when the parent component holds only this hole and is seen
      // whole, its outer area over the hole's area must be frame-like. Distractor frames with a
      // thin or huge border fail here; solid blobs never have a hole at all.
      const int parent = hierarchy_[static_cast<std::size_t>(i)][3];
      double ring_score = 0.75;  // unknown (ring merged with the border or another gate)
      const std::vector<cv::Point>& outer = contours_[static_cast<std::size_t>(parent)];
      const cv::Rect pr = cv::boundingRect(outer);
      const bool parent_whole = pr.x > 0 && pr.y > 0 && pr.x + pr.width < w && pr.y + pr.height < h;
      const bool single_hole = hierarchy_[static_cast<std::size_t>(parent)][2] == i &&
                               hierarchy_[static_cast<std::size_t>(i)][0] < 0;
      if (parent_whole && single_hole) {
        const double ratio = cv::contourArea(outer) / hole_area;
        const double ratio_max =
            std::min(config_.ring_ratio_max, config_.ring_ratio_max_square * quad_elongation());
        if (ratio < config_.ring_ratio_min || ratio > ratio_max) return false;
        const double nominal =
            std::clamp(ratio, config_.ring_ratio_nominal_lo, config_.ring_ratio_nominal_hi);
        const double d = std::log(ratio / nominal) / 0.35;
        ring_score = std::exp(-0.5 * d * d);
      }
      c.confidence = std::clamp(0.3 + 0.7 * quad_score * (0.4 + 0.6 * ring_score), 0.0, 1.0);
      return true;
    }
    // Cut by the border: the polygon's sides along the image border are not gate edges. A cut
    // opening is convex with at least two real (ring) sides; the background outside a gate is
    // either not convex (a ring corner pokes into it) or bounded by a single ring side.
    int real_sides = 0;
    double real_len = 0.0;
    double perimeter = 0.0;
    const std::size_t m = poly_.size();
    for (std::size_t k = 0; k < m; ++k) {
      const cv::Point& a = poly_[k];
      const cv::Point& b = poly_[(k + 1) % m];
      const double len = std::hypot(a.x - b.x, a.y - b.y);
      perimeter += len;
      if (on_frame(a, b, w, h)) continue;
      ++real_sides;
      real_len += len;
    }
    if (real_sides < 2 || real_sides > 4 || m > 8 || real_len < 0.4 * perimeter) return false;
    // At least one seen corner of the opening: two consecutive ring sides meeting at a square-ish
    // angle (two nearly collinear pieces of one outer edge are not a corner).
    bool corner_seen = false;
    const double cos_max = std::cos(config_.min_corner_angle_deg * 3.14159265358979323846 / 180.0);
    for (std::size_t k = 0; k < m && !corner_seen; ++k) {
      const cv::Point& p0 = poly_[(k + m - 1) % m];
      const cv::Point& p1 = poly_[k];
      const cv::Point& p2 = poly_[(k + 1) % m];
      if (on_frame(p0, p1, w, h) || on_frame(p1, p2, w, h)) continue;
      const cv::Point2d u = cv::Point2d(p0 - p1), v = cv::Point2d(p2 - p1);
      const double cos_angle = u.dot(v) / (std::hypot(u.x, u.y) * std::hypot(v.x, v.y) + 1e-12);
      corner_seen = std::abs(cos_angle) <= cos_max;
    }
    if (!corner_seen) return false;
    c.confidence = std::clamp((0.3 + 0.7 * quad_score * 0.85) * config_.border_confidence_factor, 0.0, 1.0);
    return true;
  }

  // A polygon side along the painted image frame. The hole's trace runs one pixel inside the painted
  // frame, and the polygon fitted to its hull leaves the frame's corners diagonally, a pixel or two
  // further in: three pixels of tolerance (a side counted as real there would make the background
  // beside a gate look like a cut opening with two ring sides).
  static bool on_frame(const cv::Point& a, const cv::Point& b, int w, int h) noexcept {
    return (a.x <= 3 && b.x <= 3) || (a.y <= 3 && b.y <= 3) || (a.x >= w - 4 && b.x >= w - 4) ||
           (a.y >= h - 4 && b.y >= h - 4);
  }

  // Long over short extent of the fitted quadrilateral (poly_, 4 vertices): mean of opposite sides.
  [[nodiscard]] double quad_elongation() const noexcept {
    std::array<double, 4> len{};
    for (std::size_t k = 0; k < 4; ++k) {
      const cv::Point d = poly_[(k + 1) % 4] - poly_[k];
      len[k] = std::hypot(d.x, d.y);
    }
    const double a = len[0] + len[2], b = len[1] + len[3];
    return std::max(a, b) / std::max(1e-9, std::min(a, b));
  }

  [[nodiscard]] bool angles_ok() const noexcept {
    const double cos_max = std::cos(config_.min_corner_angle_deg * 3.14159265358979323846 / 180.0);
    for (std::size_t k = 0; k < 4; ++k) {
      const cv::Point2d p(poly_[k]);
      const cv::Point2d a = cv::Point2d(poly_[(k + 3) % 4]) - p;
      const cv::Point2d b = cv::Point2d(poly_[(k + 1) % 4]) - p;
      const double na = std::hypot(a.x, a.y);
      const double nb = std::hypot(b.x, b.y);
      if (na <= 0.0 || nb <= 0.0) return false;
      // An angle outside [min, 180 - min] has |cos| above cos(min).
      if (std::abs(a.dot(b) / (na * nb)) > cos_max) return false;
    }
    return true;
  }

  ColorGateDetectorConfig config_;
  cv::Mat small_;  // downscaled frame, reused
  cv::Mat mask_;   // gate-colour mask at detection scale, reused
  std::vector<std::vector<cv::Point>> contours_;
  std::vector<cv::Vec4i> hierarchy_;
  std::vector<cv::Point> poly_;
  std::vector<cv::Point> hull_;
  std::array<Candidate, 32> candidates_{};
  std::size_t failures_ = 0;
  std::size_t last_holes_ = 0;
};

static_assert(Detector<ColorGateDetector>);

}  // namespace racetick
