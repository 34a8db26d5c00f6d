// The shipped null policies and the test doubles model the stage concepts; near-misses do not.
#include "support/catch.hpp"
#include "support/fake_policies.hpp"

using namespace racetick;

static_assert(Detector<test::FakeDetector>);
static_assert(KeypointModel<test::FakeKeypoints>);
static_assert(PoseSolver<test::FakeSolver>);
static_assert(Fuser<test::FakeFuser>);
static_assert(Controller<test::FakeController>);
static_assert(DepthRefiner<test::FakeRefiner>);
static_assert(DepthRefiner<NullDepthRefiner>);
static_assert(Logger<NullLogger>);
static_assert(Logger<test::RecordingLogger>);
static_assert(TargetSelector<ContinuitySelector>);

namespace {
struct ThrowingDetector {  // detect() may throw: not allowed on the hot path
  Detections detect(const ImageView&) { return {}; }
};
struct WrongReturnDetector {
  int detect(const ImageView&) noexcept { return 0; }
};
struct ControllerWithoutReset {
  Command compute(const ControlInput&) noexcept { return {}; }
};
struct FuserWithMutableEstimate {  // estimate() must be callable on a const fuser
  void propagate(const ImuSample&) noexcept {}
  void vision_update(const VisionMeasurement&) noexcept {}
  FusedGate estimate(double) noexcept { return {}; }
  void reset() noexcept {}
};
}  // namespace

static_assert(!Detector<ThrowingDetector>);
static_assert(!Detector<WrongReturnDetector>);
static_assert(!Controller<ControllerWithoutReset>);
static_assert(!Fuser<FuserWithMutableEstimate>);

TEST_CASE("concept checks hold at compile time") {
  // The static_asserts above are the test; this case records that the file compiled.
  CHECK(Detector<test::FakeDetector>);
  CHECK_FALSE(Detector<ThrowingDetector>);
}
