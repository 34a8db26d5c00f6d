// YoloPoseKeypoints: a racetick::KeypointModel running an ONNX model with the Ultralytics YOLOv8 pose
// output layout [1, 4 + 1 + K*3, N] (cx, cy, w, h, score, then x, y, visibility per keypoint, input
// pixels), K = 4 inner corners in the order TL TR BR BL. It runs on the whole frame (letterboxed like
// the detector, so a model trained on full frames works unchanged), keeps the candidate whose box best
// overlaps the target box, and returns its corners in frame pixels. Corners with visibility below the
// threshold are flagged not visible; fewer than 3 visible, or no candidate on the target: nullopt.
#pragma once

#include <algorithm>
#include <optional>
#include <string>

#include "racetick/concepts/keypoint_model.hpp"
#include "racetick/perception/dnn/yolo_common.hpp"

namespace racetick::dnn {

struct YoloPoseConfig {
  std::string model_path;
  int input_width = 640;
  int input_height = 640;
  float confidence_threshold = 0.25f;
  float keypoint_visibility_threshold = 0.5f;
  double min_box_iou = 0.3;  ///< candidate box vs the target's
};

class YoloPoseKeypoints {
 public:
  static constexpr int keypoints = 4;

  explicit YoloPoseKeypoints(YoloPoseConfig config)
      : config_(std::move(config)),
        net_(config_.model_path, config_.input_width, config_.input_height, 5 + 3 * keypoints,
             "YOLOv8 pose (4 keypoints TL TR BR BL)") {}

  [[nodiscard]] std::size_t failure_count() const noexcept { return failures_; }

  std::optional<GateCorners> locate(const ImageView& frame, const Detection& target) noexcept {
    if (frame.empty()) return std::nullopt;
    try {
      return decode(frame, target, net_.run(frame));
    } catch (...) {
      ++failures_;
      return std::nullopt;
    }
  }

 private:
  std::optional<GateCorners> decode(const ImageView& frame, const Detection& target,
                                    const Letterbox& lb) const {
    const cv::Mat& o = net_.output();
    const auto n = static_cast<std::size_t>(o.size[2]);
    const float* p = o.ptr<float>();
    const auto at = [&](std::size_t row, std::size_t i) { return static_cast<double>(p[row * n + i]); };
    const double W = frame.width_px, H = frame.height_px;
    const BBoxNorm& t = target.bbox;
    int best = -1;
    double best_iou = config_.min_box_iou;
    for (std::size_t i = 0; i < n; ++i) {
      if (at(4, i) < config_.confidence_threshold) continue;
      const double w = at(2, i) / lb.scale / W, h = at(3, i) / lb.scale / H;
      const double cx = lb.to_image_x(at(0, i)) / W, cy = lb.to_image_y(at(1, i)) / H;
      const double iou = box_iou(BBoxNorm{cx, cy, w, h}, t);
      if (iou > best_iou) best_iou = iou, best = static_cast<int>(i);
    }
    if (best < 0) return std::nullopt;
    const auto i = static_cast<std::size_t>(best);
    GateCorners c;
    int visible = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      c.px[k] = Eigen::Vector2d(lb.to_image_x(at(5 + 3 * k, i)), lb.to_image_y(at(6 + 3 * k, i)));
      const bool in_image = c.px[k].x() >= 0.0 && c.px[k].y() >= 0.0 && c.px[k].x() < W && c.px[k].y() < H;
      c.visible[k] = at(7 + 3 * k, i) >= config_.keypoint_visibility_threshold && in_image;
      visible += c.visible[k] ? 1 : 0;
    }
    if (visible < 3) return std::nullopt;
    c.confidence = std::clamp(at(4, i), 0.0, 1.0) * (visible == 4 ? 1.0 : 0.6);
    return c;
  }

  YoloPoseConfig config_;
  YoloNet net_;
  std::size_t failures_ = 0;
};

static_assert(KeypointModel<YoloPoseKeypoints>);

}  // namespace racetick::dnn
