// Truth-fed stages: what perfect perception and a perfect fuser would deliver, read from the
// simulator's current true state through a shared TruthSource (no rendering needed). They plug into
// RaceTick like the real detector, keypoint model and fuser, to tune and test the controllers and
// the state machine without perception.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <optional>

#include "racetick/concepts/detector.hpp"
#include "racetick/concepts/fuser.hpp"
#include "racetick/concepts/keypoint_model.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/detection.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/sim/gate_projection.hpp"
#include "racetick/sim/simulator.hpp"

namespace racetick::harness {

struct TruthSource {
  const sim::Simulator* sim = nullptr;
  /// The truth stages' visibility rule: a corner closer than this to the camera (camera-frame
  /// depth) counts as not visible.
  double min_depth_m = 0.3;
};

namespace detail {
struct TruthGate {
  GateCorners corners;
  BBoxNorm bbox;
  bool visible = false;
};

/// Gate `gate_index` as the truth stages see it. Gates facing away (seen from behind) are not
/// targets. A gate counts as detected with at least two inner corners in the image (as a colour
/// detector finds a gate cut by the image border); the corners then carry per-corner visibility and
/// PnP runs only on complete sets. The box spans the corners in front, clamped to the image.
inline TruthGate truth_gate(const sim::Simulator& sim, std::size_t gate_index, double min_depth_m) {
  TruthGate out;
  const Camera& cam = sim.config().camera;
  const Eigen::Isometry3d T_cam_world = (sim.state().T_world_body() * cam.T_body_cam).inverse();
  const sim::GateProjection p = sim::project_gate(
      cam, sim.config().gate, T_cam_world * sim.track().T_world_gate(gate_index), min_depth_m);
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (std::size_t i = 0; i < p.corners_px.size(); ++i) {
    if (!p.in_front[i]) continue;
    const Eigen::Vector2d& px = p.corners_px[i];
    out.corners.px[i] = px;
    out.corners.visible[i] = p.in_image[i];
    u0 = std::min(u0, px.x());
    v0 = std::min(v0, px.y());
    u1 = std::max(u1, px.x());
    v1 = std::max(v1, px.y());
  }
  out.visible = p.all_in_front && p.facing && p.corners_in_image() >= 2;
  out.corners.confidence = out.visible ? 1.0 : 0.0;
  const double w = cam.intrinsics.width_px, h = cam.intrinsics.height_px;
  u0 = std::clamp(u0, 0.0, w);
  u1 = std::clamp(u1, 0.0, w);
  v0 = std::clamp(v0, 0.0, h);
  v1 = std::clamp(v1, 0.0, h);
  out.bbox = BBoxNorm{0.5 * (u0 + u1) / w, 0.5 * (v0 + v1) / h, (u1 - u0) / w, (v1 - v0) / h};
  return out;
}
}  // namespace detail

/// Detections of every gate with at least two inner corners in the image that faces the camera.
/// Like the colour detector they carry no gate id (-1): target selection works as in flight.
class TruthDetector {
 public:
  explicit TruthDetector(const TruthSource* source = nullptr) noexcept : source_(source) {}
  Detections detect(const ImageView&) noexcept {
    Detections d;
    if (source_ == nullptr || source_->sim == nullptr) return d;
    const sim::Simulator& sim = *source_->sim;
    for (std::size_t g = 0; g < sim.track().gates.size(); ++g) {
      const detail::TruthGate pg = detail::truth_gate(sim, g, source_->min_depth_m);
      if (pg.visible) d.push_back(Detection{pg.bbox, 0.95, 0, -1});
    }
    return d;
  }

 private:
  const TruthSource* source_;
};

/// Exact corners of the detected gate (the visible gate whose box matches the detection's).
class TruthKeypoints {
 public:
  explicit TruthKeypoints(const TruthSource* source = nullptr) noexcept : source_(source) {}
  std::optional<GateCorners> locate(const ImageView&, const Detection& det) noexcept {
    if (source_ == nullptr || source_->sim == nullptr) return std::nullopt;
    const sim::Simulator& sim = *source_->sim;
    std::optional<GateCorners> best;
    double best_d = 1e-6;  // boxes come from the same projection: a match is exact
    for (std::size_t g = 0; g < sim.track().gates.size(); ++g) {
      const detail::TruthGate pg = detail::truth_gate(sim, g, source_->min_depth_m);
      if (!pg.visible) continue;
      const double d = std::abs(pg.bbox.cx - det.bbox.cx) + std::abs(pg.bbox.cy - det.bbox.cy) +
                       std::abs(pg.bbox.w - det.bbox.w) + std::abs(pg.bbox.h - det.bbox.h);
      if (d < best_d) {
        best_d = d;
        best = pg.corners;
      }
    }
    return best;
  }

 private:
  const TruthSource* source_;
};

/// Exact relative pose of the current target from the simulator's state. The target is the gate
/// after the ones RaceTick has counted (it resets the fuser on each pass); the estimate becomes
/// valid at the first vision update after a reset, like a real fuser.
class TruthFuser {
 public:
  explicit TruthFuser(const TruthSource* source = nullptr) noexcept : source_(source) {}
  void propagate(const ImuSample&) noexcept {}
  void vision_update(const VisionMeasurement& m) noexcept {
    valid_ = true;
    prior_only_ = false;
    last_vision_t_s_ = m.t_s;
  }
  /// Map prior (RaceTick with a TrackMap): the truth is known at once; like IGPP the target counts
  /// as prior-only until vision has seen it.
  void seed_target(const Eigen::Vector3d&, const Eigen::Matrix3d&, const Eigen::Vector3d&,
                   double t_s) noexcept {
    valid_ = true;
    prior_only_ = true;
    last_vision_t_s_ = t_s;
  }
  [[nodiscard]] bool prior_only() const noexcept { return valid_ && prior_only_; }
  [[nodiscard]] FusedGate estimate(double t_s) const noexcept {
    FusedGate f;
    if (!valid_ || source_ == nullptr || source_->sim == nullptr) return f;
    const sim::Simulator& sim = *source_->sim;
    const auto n = sim.track().gates.size();
    const std::size_t gi = static_cast<std::size_t>(passes_) % n;
    const sim::QuadState& s = sim.state();
    const Eigen::Matrix3d R_bw = s.q_wb.toRotationMatrix().transpose();
    const Eigen::Isometry3d T_wg = sim.track().T_world_gate(gi);
    const Eigen::Vector3d d_world = T_wg.translation() - s.p_world_ned_m;
    f.valid = true;
    f.p_body_gate_m = R_bw * d_world;
    f.v_body_mps = R_bw * s.v_world_ned_mps;
    f.n_body_gate = R_bw * T_wg.linear().col(2);
    f.P_position_m2 = Eigen::Matrix3d::Identity() * 1e-4;
    const double r = d_world.norm();
    f.closing_rate_mps = r > 1e-9 ? d_world.dot(s.v_world_ned_mps) / r : 0.0;
    f.t_s = t_s;
    f.age_s = t_s - last_vision_t_s_;
    return f;
  }
  void reset() noexcept {
    ++passes_;
    valid_ = false;
    prior_only_ = false;
  }

 private:
  const TruthSource* source_;
  bool valid_ = false;
  bool prior_only_ = false;
  int passes_ = 0;
  double last_vision_t_s_ = 0.0;
};

static_assert(Detector<TruthDetector>);
static_assert(KeypointModel<TruthKeypoints>);
static_assert(Fuser<TruthFuser>);
static_assert(MapSeededFuser<TruthFuser>);

}  // namespace racetick::harness
