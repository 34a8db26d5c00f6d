// Shared pieces of the learned-model adapters (OpenCV dnn, ONNX, Ultralytics YOLOv8 layouts):
// loading with validation, the letterbox (resize keeping the aspect, pad with grey 114, like
// Ultralytics' export pre-processing) and undoing it, and the network forward into reused buffers.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "racetick/core/image_view.hpp"
#include "racetick/perception/gate_color.hpp"

namespace racetick::dnn {

/// Letterbox geometry: net pixel = original pixel * scale + pad.
struct Letterbox {
  double scale = 1.0;
  double pad_x = 0.0;
  double pad_y = 0.0;
  [[nodiscard]] double to_image_x(double x_net) const noexcept { return (x_net - pad_x) / scale; }
  [[nodiscard]] double to_image_y(double y_net) const noexcept { return (y_net - pad_y) / scale; }
};

/// An ONNX network with a fixed input size and a [1, channels, N] output, validated at load time.
class YoloNet {
 public:
  /// Loads `path` and checks, with one forward pass on a blank input, that the output is
  /// [1, expected_channels, N]. Throws std::runtime_error naming the file and what was expected.
  YoloNet(const std::string& path, int input_width, int input_height, int expected_channels,
          const std::string& layout_name)
      : path_(path), in_w_(input_width), in_h_(input_height) {
    if (input_width <= 0 || input_height <= 0) {
      throw std::runtime_error("model '" + path + "': input_width/input_height must be > 0");
    }
    if (!std::ifstream(path, std::ios::binary))
      throw std::runtime_error("model '" + path + "': cannot open file");
    try {
      net_ = cv::dnn::readNetFromONNX(path);
    } catch (const cv::Exception& e) {
      throw std::runtime_error("model '" + path + "': not a readable ONNX model (" + e.what() + ")");
    }
    if (net_.empty())
      throw std::runtime_error("model '" + path + "': not a readable ONNX model (empty network)");
    net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    net_.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    letterboxed_.create(in_h_, in_w_, CV_8UC3);
    letterboxed_.setTo(cv::Scalar::all(114));
    try {
      forward_letterboxed();
    } catch (const cv::Exception& e) {
      throw std::runtime_error("model '" + path + "': forward pass on a [1, 3, " + std::to_string(in_h_) +
                               ", " + std::to_string(in_w_) + "] input failed (" + e.what() + ")");
    }
    const bool ok = out_.dims == 3 && out_.size[0] == 1 && out_.size[1] == expected_channels &&
                    out_.size[2] > 0 && out_.type() == CV_32F;
    if (!ok) {
      std::string shape = "[";
      for (int i = 0; i < out_.dims; ++i) shape += (i ? ", " : "") + std::to_string(out_.size[i]);
      shape += "]";
      throw std::runtime_error("model '" + path + "': output shape " + shape + " is not the " + layout_name +
                               " layout [1, " + std::to_string(expected_channels) + ", N] (float)");
    }
  }

  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] int anchors() const noexcept { return out_.size[2]; }

  /// Letterboxes the frame into the input buffer, runs the net; the output stays in output().
  /// Throws cv::Exception (the adapters catch it).
  Letterbox run(const ImageView& frame) {
    const cv::Mat src = as_mat(frame);
    Letterbox lb;
    lb.scale =
        std::min(static_cast<double>(in_w_) / frame.width_px, static_cast<double>(in_h_) / frame.height_px);
    const int nw = std::clamp(static_cast<int>(std::lround(frame.width_px * lb.scale)), 1, in_w_);
    const int nh = std::clamp(static_cast<int>(std::lround(frame.height_px * lb.scale)), 1, in_h_);
    const int px = (in_w_ - nw) / 2;
    const int py = (in_h_ - nh) / 2;
    lb.pad_x = px;
    lb.pad_y = py;
    letterboxed_.setTo(cv::Scalar::all(114));
    cv::Mat roi = letterboxed_(cv::Rect(px, py, nw, nh));
    cv::resize(src, roi, roi.size(), 0.0, 0.0, cv::INTER_LINEAR);
    forward_letterboxed();
    return lb;
  }
  [[nodiscard]] const cv::Mat& output() const noexcept { return out_; }

 private:
  void forward_letterboxed() {
    // BGR -> RGB, [0, 1], NCHW: the pre-processing of Ultralytics' exported models.
    cv::dnn::blobFromImage(letterboxed_, blob_, 1.0 / 255.0, cv::Size(), cv::Scalar(), true, false, CV_32F);
    net_.setInput(blob_);
    net_.forward(outs_);
    out_ = outs_.empty() ? cv::Mat() : outs_[0];
  }

  std::string path_;
  int in_w_;
  int in_h_;
  cv::dnn::Net net_;
  cv::Mat letterboxed_;
  cv::Mat blob_;
  std::vector<cv::Mat> outs_;
  cv::Mat out_;
};

}  // namespace racetick::dnn
