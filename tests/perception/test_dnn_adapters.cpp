// The DNN adapters' decode path through a real cv::dnn::Net: tiny ONNX models written by the test
// (tests/support/onnx_writer.hpp) output constant tensors in the YOLOv8 detect / pose layouts, so the
// expected boxes and keypoints after undoing the letterbox are known exactly.
#include <string>
#include <vector>

#include "racetick/core/image_view_mat.hpp"
#include "racetick/perception/dnn/yolo_detector.hpp"
#include "racetick/perception/dnn/yolo_pose_keypoints.hpp"
#include "support/catch.hpp"
#include "support/onnx_writer.hpp"

using namespace racetick;

namespace {

const std::string dir = RACETICK_TEST_OUTPUT_DIR;

// [1, rows, n] from rows given one after the other.
std::vector<float> flatten(const std::vector<std::vector<float>>& rows) {
  std::vector<float> v;
  for (const auto& r : rows) v.insert(v.end(), r.begin(), r.end());
  return v;
}

std::string write_model(const std::string& name, const std::vector<std::vector<float>>& rows) {
  const std::string path = dir + "/" + name;
  const auto n = static_cast<std::int64_t>(rows[0].size());
  test::onnx::write_file(path, test::onnx::constant_output_model(
                                   320, 320, {1, static_cast<std::int64_t>(rows.size()), n}, flatten(rows)));
  return path;
}

struct DnnFrame {
  cv::Mat img = cv::Mat(360, 640, CV_8UC3, cv::Scalar(40, 80, 120));
  [[nodiscard]] ImageView view() const { return view_of(img); }
};

// 640x360 letterboxed into 320x320: scale 0.5, 70 px of padding above and below.
// Anchors (net px): 0 a gate, 1 its duplicate, 2 a low score, 3 another gate.
const std::vector<std::vector<float>> detect_rows{{160, 162, 60, 250},        // cx
                                                  {160, 161, 100, 120},       // cy
                                                  {40, 40, 20, 30},           // w
                                                  {40, 40, 30, 30},           // h
                                                  {0.9f, 0.8f, 0.1f, 0.7f}};  // score, class 0

}  // namespace

TEST_CASE("yolo detect layout: boxes come back in frame coordinates, duplicates and low scores removed") {
  dnn::YoloDetectorConfig cfg;
  cfg.model_path = write_model("detect_ok.onnx", detect_rows);
  cfg.input_width = cfg.input_height = 320;
  dnn::YoloDetector det(cfg);
  DnnFrame f;
  const Detections d = det.detect(f.view());
  REQUIRE(d.size() == 2);
  CHECK(d[0].confidence == Approx(0.9));
  CHECK(d[0].bbox.cx == Approx(320.0 / 640.0));
  CHECK(d[0].bbox.cy == Approx(180.0 / 360.0));
  CHECK(d[0].bbox.w == Approx(80.0 / 640.0));
  CHECK(d[0].bbox.h == Approx(80.0 / 360.0));
  CHECK(d[1].confidence == Approx(0.7));
  CHECK(d[1].bbox.cx == Approx(500.0 / 640.0));
  CHECK(d[1].bbox.cy == Approx(100.0 / 360.0));
  CHECK(d[1].bbox.w == Approx(60.0 / 640.0));
  CHECK(d[0].gate_id == -1);
  CHECK(det.failure_count() == 0);
  CHECK(det.detect(ImageView{}).empty());
}

TEST_CASE("yolo detect layout: class filter and per-gate classes") {
  // nc = 2: anchor 0 scores for class 1, anchor 1 for class 0.
  const std::vector<std::vector<float>> rows{{100, 250}, {160, 160},   {40, 40},
                                             {40, 40},   {0.1f, 0.8f}, {0.9f, 0.2f}};
  dnn::YoloDetectorConfig cfg;
  cfg.model_path = write_model("detect_nc2.onnx", rows);
  cfg.input_width = cfg.input_height = 320;
  cfg.num_classes = 2;
  cfg.classes_are_gate_ids = true;
  dnn::YoloDetector all(cfg);
  const Detections d = all.detect(DnnFrame{}.view());
  REQUIRE(d.size() == 2);
  CHECK(d[0].class_id == 1);
  CHECK(d[0].gate_id == 1);
  CHECK(d[0].bbox.cx == Approx(200.0 / 640.0));
  CHECK(d[1].class_id == 0);
  cfg.gate_class = 0;
  dnn::YoloDetector only0(cfg);
  const Detections d0 = only0.detect(DnnFrame{}.view());
  REQUIRE(d0.size() == 1);
  CHECK(d0[0].bbox.cx == Approx(500.0 / 640.0));
}

TEST_CASE("yolo pose layout: the target's corners, TL TR BR BL, low-visibility corner flagged") {
  // Anchor 0 on the target with BL at low visibility; anchor 1 elsewhere.
  const std::vector<std::vector<float>> rows{{160, 250}, {160, 120},   {40, 30},
                                             {40, 30},   {0.9f, 0.8f},                 // box, score
                                             {140, 240}, {140, 110},   {0.9f, 0.9f},   // TL x y v
                                             {180, 260}, {140, 110},   {0.9f, 0.9f},   // TR
                                             {180, 260}, {180, 130},   {0.9f, 0.9f},   // BR
                                             {140, 240}, {180, 130},   {0.2f, 0.9f}};  // BL
  dnn::YoloPoseConfig cfg;
  cfg.model_path = write_model("pose_ok.onnx", rows);
  cfg.input_width = cfg.input_height = 320;
  dnn::YoloPoseKeypoints kp(cfg);
  Detection target;
  target.bbox = BBoxNorm{0.5, 0.5, 0.125, 80.0 / 360.0};
  const auto c = kp.locate(DnnFrame{}.view(), target);
  REQUIRE(c.has_value());
  CHECK(c->px[0].x() == Approx(280.0));
  CHECK(c->px[0].y() == Approx(140.0));
  CHECK(c->px[1].x() == Approx(360.0));
  CHECK(c->px[2].y() == Approx(220.0));
  CHECK(c->visible[0]);
  CHECK(c->visible[2]);
  CHECK_FALSE(c->visible[3]);
  CHECK(c->confidence == Approx(0.9 * 0.6));
  Detection elsewhere;
  elsewhere.bbox = BBoxNorm{0.1, 0.9, 0.05, 0.05};
  CHECK_FALSE(kp.locate(DnnFrame{}.view(), elsewhere).has_value());
}

TEST_CASE("malformed models are rejected at load time with the file and what was expected") {
  dnn::YoloDetectorConfig cfg;
  cfg.input_width = cfg.input_height = 320;
  cfg.model_path = dir + "/does_not_exist.onnx";
  try {
    dnn::YoloDetector d(cfg);
    FAIL("no exception for a missing file");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()).find("does_not_exist.onnx") != std::string::npos);
    CHECK(std::string(e.what()).find("cannot open") != std::string::npos);
  }
  cfg.model_path = dir + "/garbage.onnx";
  test::onnx::write_file(cfg.model_path, "this is not a protobuf");
  try {
    dnn::YoloDetector d(cfg);
    FAIL("no exception for a corrupt file");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()).find("garbage.onnx") != std::string::npos);
    CHECK(std::string(e.what()).find("not a readable ONNX model") != std::string::npos);
  }
  // A detect model with 5 rows loaded as nc = 3 (expects 7 rows).
  cfg.model_path = write_model("detect_wrong_nc.onnx", detect_rows);
  cfg.num_classes = 3;
  try {
    dnn::YoloDetector d(cfg);
    FAIL("no exception for a wrong output shape");
  } catch (const std::runtime_error& e) {
    INFO(e.what());
    CHECK(std::string(e.what()).find("detect_wrong_nc.onnx") != std::string::npos);
    CHECK(std::string(e.what()).find("[1, 5, 4]") != std::string::npos);
    CHECK(std::string(e.what()).find("[1, 7, N]") != std::string::npos);
  }
  // The detect model is not a pose model (17 rows expected).
  dnn::YoloPoseConfig pcfg;
  pcfg.model_path = write_model("detect_as_pose.onnx", detect_rows);
  pcfg.input_width = pcfg.input_height = 320;
  try {
    dnn::YoloPoseKeypoints kp(pcfg);
    FAIL("no exception for a detect model loaded as a pose model");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()).find("[1, 17, N]") != std::string::npos);
  }
}
