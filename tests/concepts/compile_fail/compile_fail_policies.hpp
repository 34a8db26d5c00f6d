// Minimal well-formed policies for the compile-fail checks: each check swaps one of them for a
// broken host policy, so the only error is the one the check expects.
#pragma once

#include "racetick/racetick.hpp"

namespace cf {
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
}  // namespace cf
