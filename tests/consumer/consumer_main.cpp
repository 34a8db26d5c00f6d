// A host project's view of racetick: it includes the umbrella header, composes a RaceTick from its
// own policies and reaches OpenCV and nlohmann_json through racetick's target alone.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <racetick/racetick.hpp>

namespace host {
struct Detector {
  racetick::Detections detect(const racetick::ImageView&) noexcept { return {}; }
};
struct Keypoints {
  std::optional<racetick::GateCorners> locate(const racetick::ImageView&,
                                              const racetick::Detection&) noexcept {
    return std::nullopt;
  }
};
struct Solver {
  std::optional<racetick::GatePose> solve(const racetick::PoseQuery&) noexcept { return std::nullopt; }
};
struct Fuser {
  void propagate(const racetick::ImuSample&) noexcept {}
  void vision_update(const racetick::VisionMeasurement&) noexcept {}
  racetick::FusedGate estimate(double) const noexcept { return {}; }
  void reset() noexcept {}
};
struct Controller {
  racetick::Command compute(const racetick::ControlInput&) noexcept { return {}; }
  void reset() noexcept {}
};
}  // namespace host

int main() {
  racetick::RaceTick<host::Detector, host::Keypoints, host::Solver, host::Fuser, host::Controller> tick(
      racetick::RaceTickConfig{});
  cv::Mat frame(360, 640, CV_8UC3, cv::Scalar(40, 80, 120));
  racetick::TickInput in;
  in.frame = racetick::ImageView{frame.data, frame.cols, frame.rows, frame.step[0], 0, 0.0};
  const racetick::TickRecord r = tick.tick(in);
  const nlohmann::json j = {{"state", racetick::to_string(r.state)},
                            {"throttle", r.command.throttle},
                            {"version", racetick::version_string}};
  std::printf("%s\n", j.dump().c_str());
  return (r.state == racetick::RaceState::idle && r.command.throttle == 0.0) ? 0 : 1;
}
