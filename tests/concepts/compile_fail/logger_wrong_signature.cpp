// expect: the Logger policy needs `bool submit\(const TickRecord&, const ImageView&\) noexcept`
#include "compile_fail_policies.hpp"
#include "racetick/racetick.hpp"

#if defined(RACETICK_COMPILE_FAIL)
struct HostLogger {  // takes only the record
  bool submit(const racetick::TickRecord&) noexcept { return true; }
};
#else
using HostLogger = racetick::NullLogger;
#endif

int main() {
  racetick::RaceTick<cf::Detector, cf::Keypoints, cf::Solver, cf::Fuser, cf::Controller,
                     racetick::NullDepthRefiner, HostLogger>
      tick(racetick::RaceTickConfig{});
  return tick.gates_passed();
}
