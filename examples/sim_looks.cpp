// Renders one frame of the simulator in each look (vq1: clean colours; vq2: the harder sensor look)
// from one pose with racetick::sim::Renderer, and prints what the frame's ground truth holds. These
// are docs/simulator.md's figures:
//   build/default/examples/sim_looks docs/images   (writes sim_vq1.png and sim_vq2.png)
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "racetick/sim/renderer.hpp"
#include "racetick/sim/track.hpp"

using namespace racetick::sim;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR   (writes OUT_DIR/sim_vq1.png and OUT_DIR/sim_vq2.png)\n",
                 argv[0]);
    return 2;
  }
  const std::string out_dir = argv[1];
  // height_turns, just after gate 0, banking towards gate 1 (gates 1-3 in view).
  const Track track = racetick::load_track_map(std::string(RACETICK_DATA_DIR) + "/tracks/height_turns.json");
  const Eigen::Vector3d p(11.5, 0.6, -2.4);
  const Eigen::Vector3d to = track.gates[1].p_world_ned_m - p;
  Eigen::Isometry3d T_world_body = Eigen::Isometry3d::Identity();
  T_world_body.linear() =
      (Eigen::AngleAxisd(std::atan2(to.y(), to.x()) + 0.12, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(-0.15, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(0.18, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  T_world_body.translation() = p;
  std::filesystem::create_directories(out_dir);
  for (Look look : {Look::vq1, Look::vq2}) {
    RenderConfig options;
    options.look = look;
    Renderer renderer(racetick::Camera::ai_grand_prix(), racetick::GateModel{}, options, 7);
    cv::Mat img;
    const FrameTruth truth = renderer.render(track, T_world_body, 42, img);
    const std::string file = out_dir + (look == Look::vq1 ? "/sim_vq1.png" : "/sim_vq2.png");
    cv::imwrite(file, img);
    const auto fully_visible = std::count_if(truth.gates.begin(), truth.gates.end(),
                                             [](const GateTruth& g) { return g.fully_visible; });
    std::printf("%s: %zu gates in truth (%zu fully visible), %zu distractors\n", file.c_str(),
                truth.gates.size(), static_cast<std::size_t>(fully_visible), truth.distractors.size());
  }
  return 0;
}
