// IdleBackoff: how an idle logger worker waits. It sleeps max / 16, doubling up to max while
// nothing comes, and starts again at max / 16 once work is found. Polling instead of being
// notified keeps every syscall (a futex wake) off the tick thread.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <thread>

namespace racetick::detail {

class IdleBackoff {
 public:
  /// First sleep = max / first_sleep_divisor.
  static constexpr int first_sleep_divisor = 16;

  explicit IdleBackoff(double max_s)
      : max_(std::chrono::nanoseconds(static_cast<std::int64_t>(max_s * 1e9))),
        next_(max_ / first_sleep_divisor) {}

  /// Work was found: the next sleep is the shortest again.
  void reset() noexcept { next_ = max_ / first_sleep_divisor; }
  /// Sleeps the current interval and doubles it (up to max).
  void sleep() {
    std::this_thread::sleep_for(next_);
    next_ = std::min(max_, next_ * 2);
  }
  [[nodiscard]] std::chrono::nanoseconds next_sleep() const noexcept { return next_; }
  [[nodiscard]] std::chrono::nanoseconds max_sleep() const noexcept { return max_; }

 private:
  std::chrono::nanoseconds max_;
  std::chrono::nanoseconds next_;
};

}  // namespace racetick::detail
