// Draws the colour detector's boxes (green, with confidence) and the corner model's corners (TL red,
// TR yellow, BR cyan, BL magenta; the truth as small white crosses) on racetick::sim frames and
// writes PNGs: ./build/default/examples/perception_gallery <out_dir> [vq1|vq2]
#include <cstdio>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "../tests/perception/sim_frames.hpp"
#include "racetick/perception/color_gate_detector.hpp"
#include "racetick/perception/gate_corner_model.hpp"

using namespace racetick;

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : ".";
  sim::RenderConfig options;
  const bool vq2 = argc > 2 && std::string(argv[2]) == "vq2";
  if (vq2) options.look = sim::Look::vq2;
  const auto frames = test::sim_frames(options, 4, 21);
  ColorGateDetector detector;
  GateCornerModel corners;
  const cv::Scalar colours[4] = {{0, 0, 255}, {0, 255, 255}, {255, 255, 0}, {255, 0, 255}};
  int n = 0;
  for (std::size_t i = 0; i < frames.size(); i += 2) {
    cv::Mat img = frames[i].bgr.clone();
    const Detections d = detector.detect(frames[i].view());
    for (const auto& g : frames[i].truth.gates) {
      for (const auto& p : g.inner_corners_px)
        cv::drawMarker(img, cv::Point2d(p.x(), p.y()), {255, 255, 255}, cv::MARKER_CROSS, 6, 1);
    }
    for (const Detection& det : d) {
      const cv::Rect2d r((det.bbox.cx - 0.5 * det.bbox.w) * img.cols,
                         (det.bbox.cy - 0.5 * det.bbox.h) * img.rows, det.bbox.w * img.cols,
                         det.bbox.h * img.rows);
      cv::rectangle(img, r, {0, 255, 0}, 1);
      cv::putText(img, cv::format("%.2f", det.confidence), r.tl() + cv::Point2d(0, -3),
                  cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 255, 0}, 1);
      const auto c = corners.locate(frames[i].view(), det);
      if (!c) continue;
      for (std::size_t k = 0; k < 4; ++k) {
        cv::circle(img, cv::Point2d(c->px[k].x(), c->px[k].y()), 3, colours[k],
                   c->visible[k] ? 1 : cv::FILLED);
      }
    }
    const std::string path = out + "/perception_" + (vq2 ? "vq2_" : "vq1_") + std::to_string(n++) + ".png";
    cv::imwrite(path, img);
    std::printf("%s: %zu detections\n", path.c_str(), d.size());
  }
  return 0;
}
