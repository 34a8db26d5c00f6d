// expect: the Detector policy needs `Detections detect\(const ImageView&\) noexcept`
#include "compile_fail_policies.hpp"
#include "racetick/racetick.hpp"

#if defined(RACETICK_COMPILE_FAIL)
struct HostDetector {  // forgot detect(); has a misspelt detects()
  racetick::Detections detects(const racetick::ImageView&) noexcept { return {}; }
};
#else
using HostDetector = cf::Detector;
#endif

int main() {
  racetick::RaceTick<HostDetector, cf::Keypoints, cf::Solver, cf::Fuser, cf::Controller> tick(
      racetick::RaceTickConfig{});
  return tick.gates_passed();
}
