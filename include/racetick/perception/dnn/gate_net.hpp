// GateNet: racetick's learned gate perception (tools/train_gate_net, data/models/gate_net.onnx): ONE
// ONNX network whose output has the Ultralytics YOLOv8 pose layout [1, 5 + 4*3, N] (cx, cy, w, h,
// score, then x, y, visibility of the inner corners TL TR BR BL, letterboxed input pixels). One forward
// pass per frame serves both stages: GateNetDetector runs it (confidence filter, NMS, boxes) and keeps
// each kept candidate's corners; GateNetKeypoints, handed the same frame, returns the corners of the
// candidate matching the target box (it runs the net itself for a frame the detector did not see).
// OpenCV dnn runs on the calling thread's OpenCV pool: call cv::setNumThreads(1) for one core.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/dnn.hpp>

#include "racetick/concepts/detector.hpp"
#include "racetick/concepts/keypoint_model.hpp"
#include "racetick/core/camera.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/geometry/square_pnp.hpp"
#include "racetick/perception/detail/line_fit.hpp"
#include "racetick/perception/detail/parallax_correction.hpp"
#include "racetick/perception/dnn/detail/quad_refine.hpp"
#include "racetick/perception/dnn/yolo_common.hpp"

namespace racetick::dnn {

struct GateNetConfig {
  std::string model_path;
  int input_width = 320;  ///< the export's input size (the shipped model: 320 x 192)
  int input_height = 192;
  float confidence_threshold = 0.4f;
  /// Boxes whose longer side is below this (frame pixels) are dropped; 0: none. The shipped model's
  /// false boxes are mostly small (median 14 px against 32 px for true ones), so 20 px, the recall
  /// target's smallest opening, raises held-out precision from 0.65 to 0.80 at the same recall; off
  /// by default because no operating point flew the vq2 look better (docs/perception.md, "Operating
  /// points").
  double min_box_px = 0.0;
  float nms_iou_threshold = 0.45f;
  /// After NMS, drop a box that overlaps a more confident kept box at all when their sizes (square
  /// root of the area ratio) are within this factor; 0: off. NMS keeps such a pair whenever its IoU
  /// is under nms_iou_threshold, which for the 6-30 px boxes of a far gate is most misplaced
  /// duplicates (a 4 px offset on a 12 px box is IoU 0.3). At 1.5: held-out precision 0.78 -> 0.83
  /// (level) and 0.85 -> 0.90 (banked) at the same recall. Off by default: no flight got better
  /// (docs/perception.md, "Overlapping duplicates").
  double duplicate_size_ratio = 0.0;
  float keypoint_visibility_threshold = 0.5f;
  double min_box_iou = 0.3;  ///< keypoints: the candidate's box against the target's
  /// Move the network's corners onto colour edges near its sides (detail/quad_refine.hpp, `refine`).
  /// A side without enough edge points keeps the network's line; with fewer than four sides refined
  /// the corners are not moved to the mid-plane (the refined ones then sit on the near face's edges).
  bool refine_corners = true;
  /// The front face's inner edges (the same edge whether the frame's inner side face is seen or
  /// not), searched up to 12 % of a side's length (40 px) from the network's (whose corners are off
  /// by 5-30 px on a gate 100-300 px wide).
  detail::QuadRefineConfig refine{.search_fraction = 0.12,
                                  .max_search_px = 40.0,
                                  .max_move_px = 30.0,
                                  .edge = detail::QuadEdge::front_face,
                                  .face_offset_fraction = 0.15,
                                  .face_tolerance = 20.0};
  /// The refined edges are the near face's; the corners' labels (and the square PnP's gate model) lie
  /// on the frame's mid-plane, depth_m / 2 behind it. When all four sides were refined, move them
  /// there (perception/detail/parallax_correction.hpp, as the colour corner model does) with `camera`
  /// and `gate`, which must be the camera the frames come from and the gate flown (race_sim sets both
  /// from its RaceTickConfig).
  bool correct_parallax = true;
  /// Where a refined edge lands across an inner side face the camera sees: 0 at its near edge (the
  /// front_face search), 1 at its far edge (the opening's visible boundary).
  double side_face_score = 0.0;
  Camera camera = Camera::ai_grand_prix();
  GateModel gate{};
};

/// `config` with the corner refinement GateNet had before 2026-12-25: the strongest colour edge near
/// each side (QuadRefineConfig's defaults), the corners left on it (no mid-plane correction). For a
/// replay of a run flown with it, and comparisons.
inline GateNetConfig with_strongest_edge_refinement(GateNetConfig config) {
  config.refine = detail::QuadRefineConfig{};
  config.correct_parallax = false;
  return config;
}

/// The network and the candidates of the last frame it ran on (shared by the two stages).
class GateNet {
 public:
  static constexpr int keypoints = 4;
  static constexpr int channels = 5 + 3 * keypoints;

  explicit GateNet(GateNetConfig config)
      : config_(std::move(config)),
        net_(config_.model_path, config_.input_width, config_.input_height, channels,
             "GateNet / YOLOv8 pose (4 keypoints TL TR BR BL)") {
    const auto n = static_cast<std::size_t>(net_.anchors());
    boxes_.reserve(n);
    scores_.reserve(n);
    index_.reserve(n);
    keep_.reserve(n);
  }

  [[nodiscard]] const GateNetConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::size_t failure_count() const noexcept { return failures_; }
  [[nodiscard]] std::size_t forward_count() const noexcept { return forwards_; }

  /// Runs the net on `frame` unless `reuse` and it is the frame of the last run (same data pointer,
  /// frame_id and capture time); false when OpenCV failed.
  bool run(const ImageView& frame, bool reuse) noexcept {
    if (reuse && has_frame_ && frame.data == frame_data_ && frame.frame_id == frame_id_ &&
        frame.t_capture_s == frame_t_s_)
      return true;
    has_frame_ = false;
    count_ = 0;
    try {
      decode(frame, net_.run(frame));
      ++forwards_;
    } catch (...) {
      ++failures_;
      count_ = 0;
      return false;
    }
    has_frame_ = true;
    frame_data_ = frame.data;
    frame_id_ = frame.frame_id;
    frame_t_s_ = frame.t_capture_s;
    return true;
  }

  /// The last run's candidates, most confident first (at most Detections::capacity).
  [[nodiscard]] Detections detections() const noexcept {
    Detections out;
    for (std::size_t k = 0; k < count_; ++k) out.push_back(candidates_[k].detection);
    return out;
  }

  /// Corners of the last run's candidate overlapping `target` best (IoU >= min_box_iou).
  [[nodiscard]] std::optional<GateCorners> corners_for(const Detection& target) const noexcept {
    int best = -1;
    double best_iou = config_.min_box_iou;
    for (std::size_t k = 0; k < count_; ++k) {
      const double u = box_iou(candidates_[k].detection.bbox, target.bbox);
      if (u > best_iou) best_iou = u, best = static_cast<int>(k);
    }
    if (best < 0) return std::nullopt;
    const GateCorners& c = candidates_[static_cast<std::size_t>(best)].corners;
    int visible = 0;
    for (bool v : c.visible) visible += v ? 1 : 0;
    if (visible < 3) return std::nullopt;
    return c;
  }

 private:
  struct Candidate {
    Detection detection;
    GateCorners corners;
  };

  void decode(const ImageView& frame, const Letterbox& lb) {
    const cv::Mat& o = net_.output();
    const auto n = static_cast<std::size_t>(o.size[2]);
    const float* p = o.ptr<float>();
    const auto at = [&](std::size_t row, std::size_t i) { return static_cast<double>(p[row * n + i]); };
    boxes_.clear();
    scores_.clear();
    index_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const float s = p[4 * n + i];
      if (!(s >= config_.confidence_threshold)) continue;
      const double cx = lb.to_image_x(at(0, i)), cy = lb.to_image_y(at(1, i));
      const double w = at(2, i) / lb.scale, h = at(3, i) / lb.scale;
      boxes_.emplace_back(cx - 0.5 * w, cy - 0.5 * h, w, h);
      scores_.push_back(s);
      index_.push_back(i);
    }
    cv::dnn::NMSBoxes(boxes_, scores_, config_.confidence_threshold, config_.nms_iou_threshold, keep_);
    const double W = frame.width_px, H = frame.height_px;
    for (int k : keep_) {
      if (count_ == candidates_.size()) break;
      const auto kk = static_cast<std::size_t>(k);
      const cv::Rect2d& b = boxes_[kk];
      const double x0 = std::clamp(b.x, 0.0, W), x1 = std::clamp(b.x + b.width, 0.0, W);
      const double y0 = std::clamp(b.y, 0.0, H), y1 = std::clamp(b.y + b.height, 0.0, H);
      if (x1 <= x0 || y1 <= y0 || std::max(b.width, b.height) < config_.min_box_px) continue;
      const BBoxNorm box{0.5 * (x0 + x1) / W, 0.5 * (y0 + y1) / H, (x1 - x0) / W, (y1 - y0) / H};
      if (duplicates_kept_box(box)) continue;
      Candidate& c = candidates_[count_];
      c.detection = Detection{};
      c.detection.bbox = box;
      c.detection.confidence = scores_[kk];
      const std::size_t i = index_[kk];
      int visible = 0;
      for (std::size_t q = 0; q < static_cast<std::size_t>(keypoints); ++q) {
        c.corners.px[q] = Eigen::Vector2d(lb.to_image_x(at(5 + 3 * q, i)), lb.to_image_y(at(6 + 3 * q, i)));
        const bool in_image = c.corners.px[q].x() >= 0.0 && c.corners.px[q].y() >= 0.0 &&
                              c.corners.px[q].x() < W && c.corners.px[q].y() < H;
        c.corners.visible[q] = at(7 + 3 * q, i) >= config_.keypoint_visibility_threshold && in_image;
        visible += c.corners.visible[q] ? 1 : 0;
      }
      c.corners.confidence =
          std::clamp(static_cast<double>(scores_[kk]), 0.0, 1.0) * (visible == 4 ? 1.0 : 0.6);
      ++count_;
    }
  }

  // True when `box` overlaps one of the candidates kept so far (all more confident: NMS returns
  // them in that order) whose size is within config_.duplicate_size_ratio of its own. The area
  // ratio is the same in normalised units as in pixels.
  [[nodiscard]] bool duplicates_kept_box(const BBoxNorm& box) const noexcept {
    const double ratio = config_.duplicate_size_ratio;
    if (!(ratio > 1.0)) return false;
    const double area = box.w * box.h;
    for (std::size_t k = 0; k < count_; ++k) {
      const BBoxNorm& kept = candidates_[k].detection.bbox;
      if (!(box_intersection(box, kept) > 0.0)) continue;
      const double kept_area = kept.w * kept.h;
      if (std::max(area, kept_area) < ratio * ratio * std::min(area, kept_area)) return true;
    }
    return false;
  }

  GateNetConfig config_;
  YoloNet net_;
  std::vector<cv::Rect2d> boxes_;
  std::vector<float> scores_;
  std::vector<std::size_t> index_;
  std::vector<int> keep_;
  std::array<Candidate, Detections::capacity> candidates_{};
  std::size_t count_ = 0;
  bool has_frame_ = false;
  const std::uint8_t* frame_data_ = nullptr;
  std::int64_t frame_id_ = -1;
  double frame_t_s_ = 0.0;
  std::size_t failures_ = 0;
  std::size_t forwards_ = 0;
};

/// racetick::Detector: the GateNet's boxes (a forward pass on every call: each call is a new frame).
class GateNetDetector {
 public:
  explicit GateNetDetector(std::shared_ptr<GateNet> net) : net_(std::move(net)) {}
  Detections detect(const ImageView& frame) noexcept {
    if (frame.empty() || !net_->run(frame, false)) return {};
    return net_->detections();
  }
  [[nodiscard]] const GateNet& net() const noexcept { return *net_; }

 private:
  std::shared_ptr<GateNet> net_;
};

/// racetick::KeypointModel: the GateNet's corners of the target, from the detector's forward pass when
/// it ran on this frame (same data pointer, frame_id and capture time), else from its own.
class GateNetKeypoints {
 public:
  explicit GateNetKeypoints(std::shared_ptr<GateNet> net) : net_(std::move(net)) {}
  std::optional<GateCorners> locate(const ImageView& frame, const Detection& target) noexcept {
    if (frame.empty() || !net_->run(frame, true)) return std::nullopt;
    std::optional<GateCorners> c = net_->corners_for(target);
    const GateNetConfig& cfg = net_->config();
    if (c && cfg.refine_corners && detail::refine_quad(frame, *c, cfg.refine) == 4 && cfg.correct_parallax)
      to_mid_plane(*c);
    return c;
  }
  [[nodiscard]] const GateNet& net() const noexcept { return *net_; }

 private:
  // Through a lens the correction runs on the undistorted corners with the pinhole camera (straight
  // edges stay straight there), and the result is distorted back.
  void to_mid_plane(GateCorners& c) noexcept {
    const GateNetConfig& cfg = net_->config();
    const bool lens = cfg.camera.intrinsics.has_distortion();
    GateCorners ideal = c;
    if (lens)
      for (Eigen::Vector2d& px : ideal.px) px = cfg.camera.ideal_px(px);
    std::array<racetick::detail::Line2, corner_count> measured;
    for (std::size_t j = 0; j < corner_count; ++j)
      measured[j] = racetick::detail::line_through(ideal.px[j], ideal.px[(j + 1) % corner_count]);
    racetick::detail::correct_depth_parallax(ideal, measured, {pinhole_, cfg.gate, cfg.side_face_score},
                                             pnp_);
    for (std::size_t k = 0; k < corner_count; ++k)
      c.px[k] = lens ? cfg.camera.image_px(ideal.px[k]) : ideal.px[k];
  }

  std::shared_ptr<GateNet> net_;
  Camera pinhole_ = net_->config().camera.pinhole();
  SquarePnpSolver pnp_;
};

/// The two stages over one loaded network (throws like YoloNet when the file is not a GateNet).
inline std::pair<GateNetDetector, GateNetKeypoints> make_gate_net(GateNetConfig config) {
  auto net = std::make_shared<GateNet>(std::move(config));
  return {GateNetDetector(net), GateNetKeypoints(net)};
}

static_assert(Detector<GateNetDetector>);
static_assert(KeypointModel<GateNetKeypoints>);

}  // namespace racetick::dnn
