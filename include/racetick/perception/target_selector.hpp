// ContinuitySelector: the default TargetSelector. Keeps the current target across frames, never
// re-targets the gate just passed, takes the next gate in sequence (or the most prominent candidate)
// as a new target, and checks candidates against the fused track's position and size.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>

#include "racetick/concepts/target_selector.hpp"

namespace racetick {

struct ContinuitySelectorConfig {
  double min_confidence = 0.3;
  /// Continuity gate: a candidate within this many box sizes of the prediction keeps the target.
  double continuity_gate_boxes = 1.5;
  int frames_after_pass = 8;         ///< window in which large or border-cut boxes are not taken
  double max_box_after_pass = 0.55;  ///< normalised box side above which they are skipped
  /// In that window, take such a box anyway when the fused track expects the new target there: it
  /// overlaps the predicted box (clipped to the image) by at least after_pass_min_iou and has the
  /// size the track's range allows. On a short leg the next gate is large or border-cut from the
  /// pass on: at 12 m/s the 8 frames are the whole of a 3 m leg, its closest views. The passed
  /// gate's remnant (at the border, beside where the next gate is) does not overlap the prediction.
  /// False: the seed's rule alone (docs/estimation.md, "Target selection", for what each flies).
  bool track_vouches_after_pass = true;
  double after_pass_min_iou = 0.3;
  double border_margin = 0.01;  ///< a box edge this close (normalised) to the border is "cut"
  double gate_size_m = 1.5;     ///< the opening's side, for the predicted box size
  /// Frames the target may go undetected (without a fused track) before any candidate may become
  /// the new target; the last box is the continuity reference meanwhile.
  int max_missed_frames = 3;
  /// Box size check against the fused track: the candidate's larger side must lie within the side
  /// expected at range r -+ range_sigmas * sigma, widened by these factors. A view at an angle
  /// shrinks one side only; a rolled view (the box of a square turned by 45 deg) grows it by up to
  /// sqrt(2), and the near edge of an oblique gate is larger than its centre's.
  double size_tolerance_small = 1.25;
  double size_tolerance_large = 1.6;
  double range_sigmas = 3.0;
  /// The fused target counts as out of view when its centre projects this far (normalised) outside.
  double out_of_view_margin = 0.05;
};

/// - Keeps the current target across frames: the candidate nearest to where the fused estimate
///   projects (or to last frame's target box) wins, inside a gate that scales with the box size;
///   with gate ids, the current target's id wins outright.
/// - Never re-targets the gate just passed: detections carrying its id are skipped, and for a few
///   frames after a pass a box that is still huge or cut by the image border (the passed gate's
///   frame beside the drone) is not taken as the new target, unless the fused track expects the
///   next gate just there (a short leg).
/// - A new target is the next gate in sequence when detections carry ids, else the most
///   prominent candidate (largest box weighted by confidence): in a race the next gate is the
///   nearest one ahead.
/// - While the fused track (vision or a map prior) says where the target is, a candidate must also
///   have the size the track expects (within its range uncertainty), and when the track puts the
///   target out of view nothing is taken: another gate in view is not the target.
class ContinuitySelector {
 public:
  explicit ContinuitySelector(ContinuitySelectorConfig config = {}) noexcept : config_(config) {}

  std::optional<std::size_t> select(const Detections& detections, const SelectionContext& context) noexcept {
    if (frames_since_pass_ < std::numeric_limits<int>::max() / 2) ++frames_since_pass_;
    if (!context.fused.valid && missed_ >= config_.max_missed_frames) {
      // Without a fused track a box lost for this long is not worth keeping: re-acquire.
      previous_.reset();
      target_id_ = -1;
    }
    const Prediction prediction = predict(context);
    if (prediction.out_of_view) {
      ++missed_;
      return std::nullopt;  // the track says the target is elsewhere: nothing in view is it
    }
    std::optional<BBoxNorm> predicted;
    if (prediction.in_view) predicted = prediction.box;
    if (!predicted && previous_) predicted = previous_;
    const int expected_id = context.prev_gate_id >= 0 ? context.prev_gate_id + 1 : context.gates_passed;

    std::optional<std::size_t> best;
    double best_score = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < detections.size(); ++i) {
      const Detection& d = detections[i];
      if (!eligible(d, context, prediction)) continue;
      double score = 0.0;
      if (target_id_ >= 0 && d.gate_id >= 0) {
        // Ids known: identity is continuity; otherwise the next gate in sequence.
        if (d.gate_id == target_id_) {
          score = 100.0;
        } else if (d.gate_id == expected_id) {
          score = 50.0;
        } else {
          score = prominence(d);
        }
      } else if (predicted) {
        const double scale = std::max({predicted->w, predicted->h, d.bbox.w, d.bbox.h, 0.02});
        const double dist = std::hypot(d.bbox.cx - predicted->cx, d.bbox.cy - predicted->cy) / scale;
        if (dist > config_.continuity_gate_boxes) continue;
        if (prediction.in_view && !size_consistent(d.bbox, prediction, context.camera)) continue;
        score = -dist + 0.1 * d.confidence;
      } else {
        score = prominence(d);
        if (d.gate_id >= 0 && d.gate_id == expected_id) score += 10.0;  // next in sequence
      }
      if (score > best_score) {
        best_score = score;
        best = i;
      }
    }
    if (best) {
      previous_ = detections[*best].bbox;
      target_id_ = detections[*best].gate_id;
      missed_ = 0;
    } else {
      ++missed_;
    }
    return best;
  }

  void on_gate_passed() noexcept {
    previous_.reset();
    target_id_ = -1;
    missed_ = 0;
    frames_since_pass_ = 0;
  }
  void reset() noexcept {
    previous_.reset();
    target_id_ = -1;
    missed_ = 0;
    frames_since_pass_ = std::numeric_limits<int>::max() / 2;
  }

  /// Id of the current target (-1 when unknown).
  [[nodiscard]] int target_id() const noexcept { return target_id_; }

 private:
  struct Prediction {
    bool in_view = false;      ///< the fused target projects into the image: box is its expected box
    bool out_of_view = false;  ///< the fused target is in front but outside the image
    BBoxNorm box;
    double side_min_px = 0.0;  ///< expected opening side at the far end of the range uncertainty
    double side_max_px = 0.0;  ///< ... and at the near end
  };

  [[nodiscard]] static double prominence(const Detection& d) noexcept {
    return std::sqrt(std::max(0.0, d.bbox.w * d.bbox.h)) * d.confidence;
  }

  [[nodiscard]] bool eligible(const Detection& d, const SelectionContext& context,
                              const Prediction& prediction) const noexcept {
    if (!(d.confidence >= config_.min_confidence)) return false;
    if (!std::isfinite(d.bbox.cx) || !std::isfinite(d.bbox.cy) || !std::isfinite(d.bbox.w) ||
        !std::isfinite(d.bbox.h)) {
      return false;
    }
    if (d.gate_id >= 0 && context.prev_gate_id >= 0 && d.gate_id == context.prev_gate_id) return false;
    if (frames_since_pass_ <= config_.frames_after_pass) {
      // Right after a pass the passed gate is beside or behind: what is left of it in view is
      // huge or cut by the border. A gate id that says otherwise is believed.
      const bool known_other = d.gate_id >= 0 && context.prev_gate_id >= 0;
      if (!known_other &&
          (std::max(d.bbox.w, d.bbox.h) > config_.max_box_after_pass || touches_border(d.bbox)) &&
          !(config_.track_vouches_after_pass && track_expects(d.bbox, prediction, context.camera))) {
        return false;
      }
    }
    return true;
  }

  [[nodiscard]] bool touches_border(const BBoxNorm& b) const noexcept {
    const double m = config_.border_margin;
    return b.cx - 0.5 * b.w < m || b.cy - 0.5 * b.h < m || b.cx + 0.5 * b.w > 1.0 - m ||
           b.cy + 0.5 * b.h > 1.0 - m;
  }

  // Where the fused estimate says the target is in the image, with its expected size. Behind or
  // very close (the blind spot of a pass) there is no prediction and no veto.
  [[nodiscard]] Prediction predict(const SelectionContext& c) const noexcept {
    Prediction out;
    if (!c.fused.valid || !c.fused.p_body_gate_m.allFinite()) return out;
    const Eigen::Vector3d p_cam = c.camera.T_body_cam.inverse() * c.fused.p_body_gate_m;
    if (p_cam.z() < 0.5) return out;
    const Eigen::Vector2d px = c.camera.project_pinhole(p_cam);
    const auto& in = c.camera.intrinsics;
    const double u = px.x() / in.width_px;
    const double v = px.y() / in.height_px;
    const double m = config_.out_of_view_margin;
    if (!std::isfinite(u) || !std::isfinite(v)) return out;
    if (u < -m || u > 1.0 + m || v < -m || v > 1.0 + m) {
      out.out_of_view = true;
      return out;
    }
    const double side_px = in.fx_px * config_.gate_size_m / p_cam.z();
    out.in_view = true;
    out.box = BBoxNorm{u, v, side_px / in.width_px, side_px / in.height_px};
    const double r = c.fused.p_body_gate_m.norm();
    // Range uncertainty: the position covariance along the line of sight.
    const Eigen::Vector3d los = c.fused.p_body_gate_m / std::max(r, 1e-6);
    const double var_r = los.dot(c.fused.P_position_m2 * los);
    const double sigma = std::isfinite(var_r) && var_r >= 0.0 ? std::sqrt(var_r) : r;
    const double r_far = r + config_.range_sigmas * sigma;
    const double r_near = std::max(0.3, r - config_.range_sigmas * sigma);
    out.side_min_px = side_px * (r / r_far) / config_.size_tolerance_small;
    out.side_max_px = side_px * (r / r_near) * config_.size_tolerance_large;
    return out;
  }

  // The fused track expects the target at `b`: its prediction is in view, overlaps `b` (clipped to
  // the image, as the detector's boxes are) and allows its size.
  [[nodiscard]] bool track_expects(const BBoxNorm& b, const Prediction& p,
                                   const Camera& camera) const noexcept {
    if (!p.in_view) return false;
    const double x0 = std::max(0.0, p.box.cx - 0.5 * p.box.w), x1 = std::min(1.0, p.box.cx + 0.5 * p.box.w);
    const double y0 = std::max(0.0, p.box.cy - 0.5 * p.box.h), y1 = std::min(1.0, p.box.cy + 0.5 * p.box.h);
    if (x1 <= x0 || y1 <= y0) return false;
    const BBoxNorm clipped{0.5 * (x0 + x1), 0.5 * (y0 + y1), x1 - x0, y1 - y0};
    return box_iou(b, clipped) >= config_.after_pass_min_iou && size_consistent(b, p, camera);
  }

  // A box cut by the border may be smaller than expected, never larger.
  [[nodiscard]] bool size_consistent(const BBoxNorm& b, const Prediction& p,
                                     const Camera& camera) const noexcept {
    const auto& in = camera.intrinsics;
    const double side_px = std::max(b.w * in.width_px, b.h * in.height_px);
    if (side_px > p.side_max_px) return false;
    return side_px >= p.side_min_px || touches_border(b);
  }

  ContinuitySelectorConfig config_;
  std::optional<BBoxNorm> previous_;
  int target_id_ = -1;
  int missed_ = 0;
  int frames_since_pass_ = std::numeric_limits<int>::max() / 2;
};

static_assert(TargetSelector<ContinuitySelector>);

}  // namespace racetick
