// ContinuitySelector: the default TargetSelector.
// - Keeps the current target across frames: the candidate nearest to where the fused estimate
//   projects (or to last frame's target box) wins, inside a gate that scales with the box size.
// - Never re-targets the gate just passed: detections carrying its id are skipped, and for a few
//   frames after a pass a box that is still huge (the passed gate's frame at the image border)
//   is not taken as the new target.
// - A new target is the next gate in sequence when detections carry ids, else the most
//   prominent candidate (largest box weighted by confidence): in a race the next gate is the
//   nearest one ahead.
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
  int frames_after_pass = 8;         ///< window in which large boxes are not taken
  double max_box_after_pass = 0.55;  ///< normalised box side above which they are skipped
};

class ContinuitySelector {
 public:
  explicit ContinuitySelector(ContinuitySelectorConfig config = {}) noexcept : config_(config) {}

  std::optional<std::size_t> select(const Detections& detections, const SelectionContext& context) noexcept {
    ++frames_since_pass_;
    std::optional<BBoxNorm> predicted = predicted_box(context);
    if (!predicted && previous_) predicted = previous_;

    std::optional<std::size_t> best;
    double best_score = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < detections.size(); ++i) {
      const Detection& d = detections[i];
      if (!eligible(d, context)) continue;
      double score = 0.0;
      if (predicted) {
        const double scale = std::max({predicted->w, predicted->h, d.bbox.w, d.bbox.h, 0.02});
        const double dist = std::hypot(d.bbox.cx - predicted->cx, d.bbox.cy - predicted->cy) / scale;
        if (dist > config_.continuity_gate_boxes) continue;
        score = -dist + 0.1 * d.confidence;
      } else {
        score = std::sqrt(d.bbox.w * d.bbox.h) * d.confidence;
        if (d.gate_id >= 0 && context.prev_gate_id >= 0 && d.gate_id == context.prev_gate_id + 1) {
          score += 10.0;  // the next gate in sequence, when ids are known
        }
      }
      if (score > best_score) {
        best_score = score;
        best = i;
      }
    }
    // Without a fused track, a lost box is not worth keeping: re-acquire as a new target.
    if (best) {
      previous_ = detections[*best].bbox;
    } else if (!context.fused.valid) {
      previous_.reset();
    }
    return best;
  }

  void on_gate_passed() noexcept {
    previous_.reset();
    frames_since_pass_ = 0;
  }
  void reset() noexcept {
    previous_.reset();
    frames_since_pass_ = std::numeric_limits<int>::max() / 2;
  }

 private:
  [[nodiscard]] bool eligible(const Detection& d, const SelectionContext& context) const noexcept {
    if (!(d.confidence >= config_.min_confidence)) return false;
    if (d.gate_id >= 0 && context.prev_gate_id >= 0 && d.gate_id == context.prev_gate_id) return false;
    if (frames_since_pass_ <= config_.frames_after_pass &&
        std::max(d.bbox.w, d.bbox.h) > config_.max_box_after_pass) {
      return false;
    }
    return true;
  }

  // Where the fused estimate says the target is in the image, with its expected size.
  [[nodiscard]] static std::optional<BBoxNorm> predicted_box(const SelectionContext& c) noexcept {
    if (!c.fused.valid) return std::nullopt;
    const Eigen::Vector3d p_cam = c.camera.T_body_cam.inverse() * c.fused.p_body_gate_m;
    if (p_cam.z() < 0.5) return std::nullopt;
    const Eigen::Vector2d px = c.camera.project_pinhole(p_cam);
    const auto& in = c.camera.intrinsics;
    const double side_px = in.fx_px * 1.5 / p_cam.z();
    return BBoxNorm{px.x() / in.width_px, px.y() / in.height_px, side_px / in.width_px,
                    side_px / in.height_px};
  }

  ContinuitySelectorConfig config_;
  std::optional<BBoxNorm> previous_;
  int frames_since_pass_ = std::numeric_limits<int>::max() / 2;
};

static_assert(TargetSelector<ContinuitySelector>);

}  // namespace racetick
