// YoloDetector: a racetick::Detector running an ONNX model with the Ultralytics YOLOv8 detect output
// layout [1, 4 + nc, N] (rows cx, cy, w, h in letterboxed input pixels, then one score per class) on
// OpenCV's dnn module (CPU). Letterbox, confidence filter, NMS, undo the letterbox, normalise.
// Load-time validation throws; detect() is noexcept (OpenCV errors give no detections, counted).
#pragma once

#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

#include <opencv2/dnn.hpp>

#include "racetick/concepts/detector.hpp"
#include "racetick/perception/dnn/yolo_common.hpp"

namespace racetick::dnn {

struct YoloDetectorConfig {
  std::string model_path;
  int input_width = 640;  ///< the export's imgsz
  int input_height = 640;
  int num_classes = 1;  ///< nc of the trained model
  /// Class to report (-1: every class; the class id goes to Detection::class_id).
  int gate_class = -1;
  /// When the model has one class per gate (class k = gate id k), Detection::gate_id = class id.
  bool classes_are_gate_ids = false;
  float confidence_threshold = 0.25f;
  float nms_iou_threshold = 0.45f;
};

class YoloDetector {
 public:
  explicit YoloDetector(YoloDetectorConfig config)
      : config_(std::move(config)),
        net_(config_.model_path, config_.input_width, config_.input_height, 4 + config_.num_classes,
             "YOLOv8 detect (nc = " + std::to_string(config_.num_classes) + ")") {
    const auto n = static_cast<std::size_t>(net_.anchors());
    boxes_.reserve(n);
    scores_.reserve(n);
    classes_.reserve(n);
    keep_.reserve(n);
  }

  [[nodiscard]] std::size_t failure_count() const noexcept { return failures_; }

  Detections detect(const ImageView& frame) noexcept {
    Detections out;
    if (frame.empty()) return out;
    try {
      decode(frame, net_.run(frame), out);
    } catch (...) {
      ++failures_;
      out.clear();
    }
    return out;
  }

 private:
  void decode(const ImageView& frame, const Letterbox& lb, Detections& out) {
    const cv::Mat& o = net_.output();
    const int n = o.size[2];
    const float* p = o.ptr<float>();
    boxes_.clear();
    scores_.clear();
    classes_.clear();
    for (int i = 0; i < n; ++i) {
      int best = -1;
      float best_score = config_.confidence_threshold;
      for (int c = 0; c < config_.num_classes; ++c) {
        if (config_.gate_class >= 0 && c != config_.gate_class) continue;
        const float s =
            p[static_cast<std::size_t>(4 + c) * static_cast<std::size_t>(n) + static_cast<std::size_t>(i)];
        if (s >= best_score) best_score = s, best = c;
      }
      if (best < 0) continue;
      const auto at = [&](int row) {
        return static_cast<double>(
            p[static_cast<std::size_t>(row) * static_cast<std::size_t>(n) + static_cast<std::size_t>(i)]);
      };
      const double cx = lb.to_image_x(at(0)), cy = lb.to_image_y(at(1));
      const double w = at(2) / lb.scale, h = at(3) / lb.scale;
      boxes_.emplace_back(cx - 0.5 * w, cy - 0.5 * h, w, h);
      scores_.push_back(best_score);
      classes_.push_back(best);
    }
    cv::dnn::NMSBoxes(boxes_, scores_, config_.confidence_threshold, config_.nms_iou_threshold, keep_);
    // Most confident first (NMSBoxes returns them in that order).
    const double W = frame.width_px, H = frame.height_px;
    for (int k : keep_) {
      const cv::Rect2d& b = boxes_[static_cast<std::size_t>(k)];
      const double x0 = std::clamp(b.x, 0.0, W), x1 = std::clamp(b.x + b.width, 0.0, W);
      const double y0 = std::clamp(b.y, 0.0, H), y1 = std::clamp(b.y + b.height, 0.0, H);
      if (x1 <= x0 || y1 <= y0) continue;
      Detection d;
      d.bbox = BBoxNorm{0.5 * (x0 + x1) / W, 0.5 * (y0 + y1) / H, (x1 - x0) / W, (y1 - y0) / H};
      d.confidence = scores_[static_cast<std::size_t>(k)];
      d.class_id = classes_[static_cast<std::size_t>(k)];
      d.gate_id = config_.classes_are_gate_ids ? d.class_id : -1;
      out.push_back(d);
    }
  }

  YoloDetectorConfig config_;
  YoloNet net_;
  std::vector<cv::Rect2d> boxes_;
  std::vector<float> scores_;
  std::vector<int> classes_;
  std::vector<int> keep_;
  std::size_t failures_ = 0;
};

static_assert(Detector<YoloDetector>);

}  // namespace racetick::dnn
