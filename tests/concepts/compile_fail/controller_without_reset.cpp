// expect: the Controller policy needs `Command compute\(const ControlInput&\) noexcept` and `reset\(\)
// noexcept`
#include "compile_fail_policies.hpp"
#include "racetick/racetick.hpp"

#if defined(RACETICK_COMPILE_FAIL)
struct HostController {  // compute() is fine, reset() is missing
  racetick::Command compute(const racetick::ControlInput&) noexcept { return {}; }
};
#else
using HostController = cf::Controller;
#endif

int main() {
  racetick::RaceTick<cf::Detector, cf::Keypoints, cf::Solver, cf::Fuser, HostController> tick(
      racetick::RaceTickConfig{});
  return tick.gates_passed();
}
