// expect: the Fuser policy needs `propagate\(const ImuSample&\)`.*all noexcept
#include "compile_fail_policies.hpp"
#include "racetick/racetick.hpp"

#if defined(RACETICK_COMPILE_FAIL)
struct HostFuser {  // vision_update may throw
  void propagate(const racetick::ImuSample&) noexcept {}
  void vision_update(const racetick::VisionMeasurement&) {}
  racetick::FusedGate estimate(double) const noexcept { return {}; }
  void reset() noexcept {}
};
#else
using HostFuser = cf::Fuser;
#endif

int main() {
  racetick::RaceTick<cf::Detector, cf::Keypoints, cf::Solver, HostFuser, cf::Controller> tick(
      racetick::RaceTickConfig{});
  return tick.gates_passed();
}
