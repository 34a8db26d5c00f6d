// Test support: scores a detector + keypoint model on one rendered frame against the renderer's truth,
// the figures of docs/perception.md (recall, precision, corner error, square PnP error). Shared by the
// colour accuracy study, the learned model's held-out targets and the perception-at-speed study.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "perception/sim_frames.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/geometry/rolling_shutter.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/perception/detail/corner_order.hpp"
#include "racetick/sim/frame_truth.hpp"
#include "racetick/sim/gate_dataset.hpp"

namespace racetick::test {

struct FrameScores {
  int eligible = 0, found = 0;  ///< gates fully visible with an opening >= 20 px wide; of those, detected
  int detections = 0, false_dets = 0;  ///< all boxes; boxes on no gate (partial views count as gates)
  int corners_missing = 0;             ///< found, but no complete corners
  std::vector<double> corner_err;      ///< px, all four corners of the found eligible gates
  std::vector<double> pnp_rel_err;     ///< |p - p_true| / range, found gates within 15 m (failed solve: 1)
  /// The square PnP's error per axis (camera x and y, camera z) per metre of range, and the angle
  /// between the solved and the true gate plane normals (what EskfConfig::fix models), any range.
  std::vector<double> lateral_per_m, depth_per_m, normal_err_rad;

  [[nodiscard]] double recall() const { return eligible > 0 ? static_cast<double>(found) / eligible : 0.0; }
  [[nodiscard]] double precision() const {
    return detections > 0 ? 1.0 - static_cast<double>(false_dets) / detections : 0.0;
  }
};

/// The q-quantile of v (nearest rank below); a huge value for no samples, so a target fails.
inline double score_quantile(std::vector<double> v, double q) {
  if (v.empty()) return 1e9;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

/// A study's row: recall, precision, corner median and p95, corners missing, PnP range error p95.
inline std::string describe(const FrameScores& s) {
  std::ostringstream o;
  o << "recall " << s.recall() << " (" << s.found << "/" << s.eligible << "), precision " << s.precision()
    << ", corner median " << score_quantile(s.corner_err, 0.5) << " px, p95 "
    << score_quantile(s.corner_err, 0.95) << " px, corners missing " << s.corners_missing
    << ", PnP range error p95 (<= 15 m) " << 100.0 * score_quantile(s.pnp_rel_err, 0.95) << " %";
  return o.str();
}

/// Which truth labels a keypoint model's corners are compared with.
enum class CornerLabels {
  mirrored,  ///< the gate frame's TL TR BR BL, mirrored for a gate seen from its back (colour model)
  keypoint_convention,  ///< clockwise from the corner nearest the image's top-left (learned models)
};

/// The detection overlapping the gate's box most, above `min_iou`; nullptr when none does.
inline const Detection* best_match(const Detections& d, const sim::GateTruth& g, double min_iou = 0.5) {
  const Detection* best = nullptr;
  double best_iou = min_iou;
  for (const Detection& det : d) {
    const double u = box_iou(det.bbox, g.bbox);
    if (u > best_iou) best_iou = u, best = &det;
  }
  return best;
}

/// The gate's inner corners labelled as a learned keypoint model labels them: clockwise on screen
/// from the corner nearest the image's top-left diagonal (perception/detail/corner_order.hpp).
inline std::array<Eigen::Vector2d, corner_count> keypoint_convention_corners(const sim::GateTruth& g) {
  const sim::ImageCorners frame_c = sim::image_ordered(g);
  std::array<std::size_t, corner_count> src{};
  return detail::order_corners(frame_c.px, frame_c.visible, src).px;
}

/// With `rolling` (the camera's motion over the frame) and a camera with a rolling readout, the corners
/// are moved to the frame's time (geometry/rolling_shutter.hpp, as RaceTick does) before they are
/// scored and the pose is solved again from them.
template <class DetectorT, class KeypointsT>
void score_frame(const ImageView& view, const sim::FrameTruth& truth, DetectorT& detector,
                 KeypointsT& keypoints, SquarePnpSolver& pnp, CornerLabels labels, FrameScores& s,
                 const Camera& camera = Camera::ai_grand_prix(), const CameraMotion* rolling = nullptr) {
  const Detections d = detector.detect(view);
  s.detections += static_cast<int>(d.size());
  for (const Detection& det : d) {
    bool matches_gate = false;
    for (const sim::GateTruth& g : truth.gates)
      matches_gate = matches_gate || box_iou(det.bbox, g.bbox) > 0.3;
    if (!matches_gate) ++s.false_dets;
  }
  for (const sim::GateTruth& g : truth.gates) {
    if (!g.fully_visible || g.inner_width_px < 20.0) continue;
    ++s.eligible;
    const Detection* best = best_match(d, g);
    if (best == nullptr) continue;
    ++s.found;
    std::optional<GateCorners> c = keypoints.locate(view, *best);
    if (!c || !c->complete()) {
      ++s.corners_missing;
      continue;
    }
    const std::optional<GatePose> none;
    if (rolling != nullptr && camera.rolling_readout_s > 0.0) {
      if (const auto first = pnp.solve(PoseQuery{*c, camera, GateModel{}, none, 0.0}))
        c = to_reference_time(*c, camera, GateModel{}, *first, *rolling);
    }
    const std::array<Eigen::Vector2d, corner_count> truth_px = labels == CornerLabels::keypoint_convention
                                                                   ? keypoint_convention_corners(g)
                                                                   : image_ordered_corners(g);
    for (std::size_t k = 0; k < corner_count; ++k) s.corner_err.push_back((c->px[k] - truth_px[k]).norm());
    const double range_m = g.p_cam_gate_m.norm();
    const auto pose = pnp.solve(PoseQuery{*c, camera, GateModel{}, none, 0.0});
    const Eigen::Vector3d e =
        pose ? Eigen::Vector3d(pose->p_cam_gate_m - g.p_cam_gate_m) : Eigen::Vector3d::Zero();
    if (pose) {
      s.lateral_per_m.push_back(std::abs(e.x()) / range_m);
      s.lateral_per_m.push_back(std::abs(e.y()) / range_m);
      s.depth_per_m.push_back(std::abs(e.z()) / range_m);
      const double cos_n = std::abs(pose->R_cam_gate.col(2).dot(g.R_cam_gate.col(2)));
      s.normal_err_rad.push_back(std::acos(std::min(1.0, cos_n)));
    }
    if (range_m > 15.0) continue;
    s.pnp_rel_err.push_back(pose ? e.norm() / range_m : 1.0);
  }
}

}  // namespace racetick::test
