// Catching adapters for stages that may throw. RaceTick's policies are noexcept; a Detector,
// KeypointModel or Controller whose detect / locate / compute can throw (third-party code, a model
// runtime) is wrapped here so that an exception ends at the policy edge: the stage reports nothing
// this frame (no detections, no corners, a non-finite command that the CommandGuard replaces by its
// safe command and counts), the exception is counted, and the loop degrades instead of terminating.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <utility>

#include "racetick/concepts/controller.hpp"
#include "racetick/concepts/detector.hpp"
#include "racetick/concepts/keypoint_model.hpp"
#include "racetick/core/command.hpp"
#include "racetick/core/detection.hpp"
#include "racetick/core/gate.hpp"
#include "racetick/core/image_view.hpp"

namespace racetick {

namespace detail {
/// `f()`, or `fallback` when it throws (counted in `exceptions`).
template <class R, class F>
R call_or(std::uint64_t& exceptions, R fallback, F&& f) noexcept {
  try {
    return f();
  } catch (...) {
    ++exceptions;
    return fallback;
  }
}
}  // namespace detail

/// A Detector over `Inner::detect`, which may throw: an exception gives no detections this frame.
template <class Inner>
class CatchingDetector {
 public:
  explicit CatchingDetector(Inner inner = Inner()) : inner_(std::move(inner)) {}
  Detections detect(const ImageView& frame) noexcept {
    return detail::call_or(exceptions_, Detections{}, [&] { return inner_.detect(frame); });
  }
  [[nodiscard]] std::uint64_t exceptions() const noexcept { return exceptions_; }
  Inner& inner() noexcept { return inner_; }

 private:
  Inner inner_;
  std::uint64_t exceptions_ = 0;
};

/// A KeypointModel over `Inner::locate`, which may throw: an exception gives no corners this frame.
template <class Inner>
class CatchingKeypoints {
 public:
  explicit CatchingKeypoints(Inner inner = Inner()) : inner_(std::move(inner)) {}
  std::optional<GateCorners> locate(const ImageView& frame, const Detection& target) noexcept {
    return detail::call_or(exceptions_, std::optional<GateCorners>{},
                           [&] { return inner_.locate(frame, target); });
  }
  [[nodiscard]] std::uint64_t exceptions() const noexcept { return exceptions_; }
  Inner& inner() noexcept { return inner_; }

 private:
  Inner inner_;
  std::uint64_t exceptions_ = 0;
};

/// A Controller over `Inner::compute` / `reset`, which may throw: an exception gives a NaN command,
/// which the guard replaces by the safe command (level, hover throttle) and counts as non-finite.
template <class Inner>
class CatchingController {
 public:
  explicit CatchingController(Inner inner = Inner()) : inner_(std::move(inner)) {}
  Command compute(const ControlInput& in) noexcept {
    try {
      return inner_.compute(in);
    } catch (...) {
      ++exceptions_;
      constexpr double nan = std::numeric_limits<double>::quiet_NaN();
      return Command{nan, nan, nan, nan, CommandMode::angle};
    }
  }
  void reset() noexcept {
    try {
      inner_.reset();
    } catch (...) {
      ++exceptions_;
    }
  }
  [[nodiscard]] std::uint64_t exceptions() const noexcept { return exceptions_; }
  Inner& inner() noexcept { return inner_; }

 private:
  Inner inner_;
  std::uint64_t exceptions_ = 0;
};

}  // namespace racetick
