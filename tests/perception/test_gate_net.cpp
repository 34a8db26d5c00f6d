// The learned gate perception (perception/dnn/gate_net.hpp): the adapter's decode path on a constant
// ONNX model (boxes, NMS, the corners of the target from the detector's forward pass).
#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "racetick/geometry/square_pnp.hpp"
#include "racetick/perception/dnn/gate_net.hpp"
#include "racetick/sim/gate_dataset.hpp"
#include "racetick/sim/renderer.hpp"
#include "support/catch.hpp"
#include "support/onnx_writer.hpp"

using namespace racetick;

namespace {

// A 320x192 GateNet-layout model [1, 17, 3] whose output is `rows` (17 rows of 3 anchors).
std::string write_gate_net_model(const std::string& name, const std::vector<std::vector<float>>& rows) {
  const std::string path = std::string(RACETICK_TEST_OUTPUT_DIR) + "/" + name;
  std::vector<float> flat;
  for (const auto& r : rows) flat.insert(flat.end(), r.begin(), r.end());
  test::onnx::write_file(path, test::onnx::constant_output_model(
                                   192, 320, {1, static_cast<std::int64_t>(rows.size()), 3}, flat));
  return path;
}

ImageView gate_net_view(const cv::Mat& img, std::int64_t frame_id) {
  ImageView v;
  v.data = img.data;
  v.width_px = img.cols;
  v.height_px = img.rows;
  v.stride_bytes = img.step[0];
  v.frame_id = frame_id;
  return v;
}

}  // namespace

TEST_CASE("gate net layout: boxes in frame pixels, NMS, the target's corners from the same forward pass") {
  // 640x360 letterboxed into 320x192: scale 0.5, 6 px of padding above and below.
  // Anchors: 0 a gate (box 40x40 net px at (160, 96)), 1 its duplicate, 2 below the threshold.
  const std::vector<std::vector<float>> rows{
      {160, 161, 60},     {96, 97, 40},   {40, 40, 20},       {40, 40, 20},
      {0.9f, 0.8f, 0.1f}, {140, 141, 50}, {76, 77, 30},       {0.9f, 0.9f, 0.9f},  // TL
      {180, 181, 70},     {76, 77, 30},   {0.9f, 0.9f, 0.9f},                      // TR
      {180, 181, 70},     {116, 117, 50}, {0.2f, 0.9f, 0.9f},                      // BR: not visible
      {140, 141, 50},     {116, 117, 50}, {0.9f, 0.9f, 0.9f}};                     // BL
  auto [detector, keypoints] =
      dnn::make_gate_net({.model_path = write_gate_net_model("gate_net_const.onnx", rows)});
  const cv::Mat img(360, 640, CV_8UC3, cv::Scalar(60, 90, 120));
  const ImageView view = gate_net_view(img, 7);
  const Detections d = detector.detect(view);
  REQUIRE(d.size() == 1);
  CHECK(d[0].bbox.cx == Approx(320.0 / 640.0).margin(1e-6));
  CHECK(d[0].bbox.cy == Approx(180.0 / 360.0).margin(1e-6));
  CHECK(d[0].bbox.w == Approx(80.0 / 640.0).margin(1e-6));
  CHECK(d[0].bbox.h == Approx(80.0 / 360.0).margin(1e-6));
  CHECK(d[0].confidence == Approx(0.9).margin(1e-6));
  const auto c = keypoints.locate(view, d[0]);
  REQUIRE(c);
  CHECK(detector.net().forward_count() == 1);  // the detector's pass reused
  CHECK(c->px[0].x() == Approx(280.0).margin(1e-4));
  CHECK(c->px[0].y() == Approx(140.0).margin(1e-4));
  CHECK(c->px[2].x() == Approx(360.0).margin(1e-4));
  CHECK(c->px[2].y() == Approx(220.0).margin(1e-4));
  CHECK(c->visible[0]);
  CHECK_FALSE(c->visible[2]);
  CHECK_FALSE(c->complete());
  // Another frame: the keypoint stage runs the net itself.
  CHECK(keypoints.locate(gate_net_view(img, 8), d[0]));
  CHECK(detector.net().forward_count() == 2);
  // No candidate on a box elsewhere.
  Detection elsewhere = d[0];
  elsewhere.bbox.cx = 0.1;
  CHECK_FALSE(keypoints.locate(gate_net_view(img, 8), elsewhere));
}

TEST_CASE("gate net layout: a model of another layout is rejected at load time") {
  const std::vector<std::vector<float>> five(5, std::vector<float>{1.0f, 2.0f, 3.0f});
  const std::string path = write_gate_net_model("gate_net_detect_layout.onnx", five);
  try {
    dnn::GateNet net({.model_path = path});
    FAIL("a [1, 5, N] model loaded as a GateNet");
  } catch (const std::runtime_error& e) {
    CHECK_THAT(e.what(), Catch::Matchers::Contains("[1, 5, 3]") && Catch::Matchers::Contains("[1, 17, N]"));
  }
}
