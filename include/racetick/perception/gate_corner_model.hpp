// GateCornerModel: a racetick::KeypointModel for colour-highlighted gates. Inside the target box it
// finds the gate's inner opening, places sub-pixel edge points across each of its sides (area under a
// continuous colour score), fits one line per side and intersects neighbouring lines: the 4 inner
// corners, TL TR BR BL. Each side's edge is then moved onto the 0.26 m deep frame's mid-plane, where
// GATE_3D lies, with the gate's 3D model at the pose the corners give (square PnP, twice). Through a
// lens with distortion (config camera) a straight side is a curve in the image: the lines are fitted
// to the edge points undistorted, intersected there and the corners distorted back.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "racetick/concepts/keypoint_model.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/perception/detail/coarse_opening.hpp"
#include "racetick/perception/detail/corner_order.hpp"
#include "racetick/perception/detail/corner_subpix.hpp"
#include "racetick/perception/detail/edge_profiles.hpp"
#include "racetick/perception/detail/line_fit.hpp"
#include "racetick/perception/detail/opening_sides.hpp"
#include "racetick/perception/detail/parallax_correction.hpp"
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
  /// Douglas-Peucker tolerance for the opening's polygon, as a fraction of its hull's perimeter.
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
  /// detail::correct_depth_parallax); needs the camera the frames come from and the gate's dimensions.
  bool compensate_parallax = true;
  /// The camera the frames come from (RaceTickConfig::camera): its distortion is undone before the
  /// side lines are fitted (edge_lines), and the parallax model projects with it.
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
  explicit GateCornerModel(GateCornerModelConfig config = {})
      : config_(config),
        pinhole_(config.camera.pinhole()),
        distorted_(config.camera.intrinsics.has_distortion()) {}

  [[nodiscard]] const GateCornerModelConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::size_t failure_count() const noexcept { return failures_; }
  /// RMS distance (px) of the edge points to their fitted lines on the last successful call.
  [[nodiscard]] double last_edge_rms_px() const noexcept { return last_rms_; }

  /// The target's inner corners. Labels follow the image: TL is the corner nearest the image's
  /// top-left diagonal; a gate seen from its back (it looks the same, the frame is symmetric) gets
  /// the mirror of its frame's labels, and PnP then gives the symmetric pose (normal flipped).
  /// Partial views: all 4 corners found, visible = {1,1,1,1}; one corner cut off by the image border
  /// (both of its sides partly seen): extrapolated from its two side lines (it may lie outside the
  /// image), visible = false, confidence x partial_confidence_factor; fewer than 3 corners: nullopt.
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
  using Corners = std::array<Eigen::Vector2d, corner_count>;

  std::optional<GateCorners> run(const ImageView& frame, const Detection& target) {
    const int W = frame.width_px;
    const int H = frame.height_px;
    // Target box in continuous pixel coordinates, then the search region around it.
    const detail::BoxPx box{
        (target.bbox.cx - 0.5 * target.bbox.w) * W, (target.bbox.cy - 0.5 * target.bbox.h) * H,
        (target.bbox.cx + 0.5 * target.bbox.w) * W, (target.bbox.cy + 0.5 * target.bbox.h) * H};
    if (!(box.x1 > box.x0 && box.y1 > box.y0)) return std::nullopt;
    const double box_side = std::max(box.x1 - box.x0, box.y1 - box.y0);
    const double margin =
        std::max(static_cast<double>(config_.roi_margin_min_px), config_.roi_margin * box_side);
    const int rx0 = std::clamp(static_cast<int>(std::floor(box.x0 - margin)), 0, W - 1);
    const int ry0 = std::clamp(static_cast<int>(std::floor(box.y0 - margin)), 0, H - 1);
    const int rx1 = std::clamp(static_cast<int>(std::ceil(box.x1 + margin)), rx0 + 1, W);
    const int ry1 = std::clamp(static_cast<int>(std::ceil(box.y1 + margin)), ry0 + 1, H);
    const cv::Rect roi(rx0, ry0, rx1 - rx0, ry1 - ry0);
    if (roi.width < 6 || roi.height < 6) return std::nullopt;

    // The coarse opening needs pixel accuracy only: on large targets the mask tests every
    // `stride`-th pixel of every `stride`-th row (a 200 px opening is traced on 1/16 of its
    // pixels); the sub-pixel stage below samples the full frame.
    const int stride = std::clamp(static_cast<int>(box_side / config_.coarse_px_per_sample), 1,
                                  std::max(1, config_.coarse_stride_max));
    const int mw = (roi.width + stride - 1) / stride;
    const int mh = (roi.height + stride - 1) / stride;
    if (mw < 6 || mh < 6) return std::nullopt;
    if (!coarse_.find(frame, roi, stride, mw, mh, box, config_.color, config_.min_box_iou,
                      config_.approx_epsilon))
      return std::nullopt;
    if (!detail::opening_sides(coarse_.polygon(), mw, mh, rx0, ry0, stride, sides_)) return std::nullopt;
    const Eigen::Vector2d& centroid = sides_.centroid;

    double rms_sum = 0.0;
    const bool undistort = distorted_ && config_.refinement == CornerRefinement::edge_lines;
    ideal_fitted_ = {};
    if (config_.refinement == CornerRefinement::edge_lines) {
      // Two passes: the polygon's vertices are only pixel-accurate (and where the border cuts the
      // opening, several pixels off), so the second pass samples along the refined sides, between
      // the refined corners. The first pass only has to get the sides' directions and the corners
      // to a pixel or so: it uses few edge points.
      for (int pass = 0; pass < 2; ++pass) {
        if (pass == 1) detail::resegment(sides_);
        rms_sum = 0.0;
        for (std::size_t j = 0; j < corner_count; ++j) {
          double rms = 0.0;
          if (refine_side(frame, j, centroid, stride, pass == 1, rms)) rms_sum += rms;
        }
      }
    }

    // Corner k joins side k-1 and side k (the polygon's vertex shared by them). Through a lens, in
    // undistorted pixels (ideal), then distorted back.
    if (undistort && !ideal_side_lines()) return std::nullopt;
    Corners px, ideal;
    std::array<bool, corner_count> vis{};
    for (std::size_t k = 0; k < 4; ++k) {
      const detail::OpeningSide& prev = sides_.side[(k + 3) % 4];
      const detail::OpeningSide& cur = sides_.side[k];
      vis[k] = !sides_.gap_before[k];
      if (config_.refinement == CornerRefinement::none && !sides_.gap_before[k]) {
        px[k] = cur.a;
      } else if (undistort) {
        if (!detail::intersect(ideal_lines_[(k + 3) % 4], ideal_lines_[k], ideal[k])) return std::nullopt;
        px[k] = config_.camera.image_px(ideal[k]);
        // Far outside the image the lens polynomial may fold back: such a corner is not seen.
        if (!((config_.camera.ideal_px(px[k]) - ideal[k]).norm() < 0.5)) vis[k] = false;
      } else if (!detail::intersect(prev.line, cur.line, px[k])) {
        return std::nullopt;
      }
    }
    if (config_.refinement == CornerRefinement::corner_subpix)
      subpix_.refine(as_mat(frame), roi, config_.color, px, vis);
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
    std::array<std::size_t, corner_count> label_src{};
    GateCorners out = detail::order_corners(px, vis, label_src);
    if (config_.refinement == CornerRefinement::edge_lines && config_.compensate_parallax) {
      if (const auto side_of = detail::labelled_sides(label_src)) {
        std::array<detail::Line2, corner_count> measured;
        for (std::size_t j = 0; j < 4; ++j)
          measured[j] = undistort ? ideal_lines_[(*side_of)[j]] : sides_.side[(*side_of)[j]].line;
        // Through a lens the model runs on the undistorted corners with the pinhole camera.
        GateCorners in_model = out;
        if (undistort)
          for (std::size_t j = 0; j < 4; ++j) in_model.px[j] = ideal[label_src[j]];
        detail::correct_depth_parallax(
            in_model, measured,
            {undistort ? pinhole_ : config_.camera, config_.gate, config_.side_face_score}, pnp_);
        for (std::size_t j = 0; j < 4; ++j)
          out.px[j] = undistort ? config_.camera.image_px(in_model.px[j]) : in_model.px[j];
      }
    }
    const double fit = config_.refinement == CornerRefinement::edge_lines ? std::exp(-last_rms_ / 0.8) : 0.8;
    out.confidence = std::clamp(fit * (visible == 4 ? 1.0 : config_.partial_confidence_factor), 0.0, 1.0);
    return out;
  }

  // Moves side j onto the sub-pixel edge (detail::sample_edge_points): a total least squares line
  // with one pass of outlier rejection (noise spikes, a gate behind this one touching the edge).
  // Keeps the coarse line when too few points. Through a lens, the final pass also fits the side's
  // line to the points undistorted (ideal_lines_), where the side is straight; the image line (a
  // chord of the curved edge) still guides where the next profiles are sampled.
  bool refine_side(const ImageView& f, std::size_t j, const Eigen::Vector2d& centroid, int stride,
                   bool refined, double& rms) noexcept {
    detail::OpeningSide& s = sides_.side[j];
    const detail::EdgeProfileSettings settings{config_.samples_per_side, config_.first_pass_samples_per_side,
                                               config_.refined_inside_px};
    const std::size_t np = detail::sample_edge_points(f, s.a, s.b, centroid, stride, refined, config_.color,
                                                      settings, profiles_);
    if (np < 3) return false;
    detail::Line2 l;
    if (!detail::fit_line_rejecting_outliers(profiles_.points.data(), np, keep_.data(), l, rms)) return false;
    s.line = l;
    if (distorted_ && refined) {
      for (std::size_t i = 0; i < np; ++i) ideal_points_[i] = config_.camera.ideal_px(profiles_.points[i]);
      double ideal_rms = 0.0;
      ideal_fitted_[j] = detail::fit_line_rejecting_outliers(ideal_points_.data(), np, keep_.data(),
                                                             ideal_lines_[j], ideal_rms);
      if (ideal_fitted_[j]) rms = ideal_rms;
    }
    return true;
  }

  // The undistorted line of every side: the final pass's fit, else the image line's chord between
  // the side's ends undistorted. False when a side has no length.
  bool ideal_side_lines() noexcept {
    for (std::size_t j = 0; j < corner_count; ++j) {
      if (ideal_fitted_[j]) continue;
      const detail::OpeningSide& s = sides_.side[j];
      const Eigen::Vector2d a = config_.camera.ideal_px(detail::foot_on(s.line, s.a));
      const Eigen::Vector2d b = config_.camera.ideal_px(detail::foot_on(s.line, s.b));
      if (!((b - a).norm() > 1e-6)) return false;
      ideal_lines_[j] = detail::line_through(a, b);
    }
    return true;
  }

  static SquarePnpConfig pnp_config() noexcept {
    SquarePnpConfig c;
    c.image_margin_px = 1e4;  // an extrapolated corner may lie well outside the image
    return c;
  }

  GateCornerModelConfig config_;
  Camera pinhole_;  // config_.camera without its distortion: the parallax model on undistorted pixels
  bool distorted_ = false;
  std::array<detail::Line2, corner_count> ideal_lines_{};  // through a lens: the sides, undistorted
  std::array<bool, corner_count> ideal_fitted_{};
  std::array<Eigen::Vector2d, detail::max_edge_points> ideal_points_{};
  detail::CoarseOpening coarse_;  // buffers sized for the whole frame on the first call with that size
  detail::OpeningSides sides_;
  detail::EdgeProfileBuffers profiles_;
  std::array<bool, detail::max_edge_points> keep_{};
  detail::CornerSubpix subpix_;        // corner_subpix only
  SquarePnpSolver pnp_{pnp_config()};  // the pose for the parallax model
  std::size_t failures_ = 0;
  double last_rms_ = 0.0;
};

static_assert(KeypointModel<GateCornerModel>);

}  // namespace racetick
