// Clocks for the async runtime, injected as a type parameter (no std::function): SteadyClock for
// flight, ManualClock for deterministic tests and replays. A clock is anything with
// `double now_s() const noexcept` (seconds, monotonic).
#pragma once

#include <atomic>
#include <chrono>
#include <concepts>
#include <memory>

namespace racetick {

template <class C>
concept RuntimeClock = requires(const C& clock) {
  { clock.now_s() }
  noexcept->std::convertible_to<double>;
};

/// std::chrono::steady_clock in seconds.
struct SteadyClock {
  [[nodiscard]] double now_s() const noexcept {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  }
};

/// A clock that only moves when told to. Copies share the same time, so a test keeps one copy
/// and hands another to the runtime; safe to read and set from any thread.
class ManualClock {
 public:
  explicit ManualClock(double t0_s = 0.0) : t_s_(std::make_shared<std::atomic<double>>(t0_s)) {}
  [[nodiscard]] double now_s() const noexcept { return t_s_->load(std::memory_order_acquire); }
  void set(double t_s) noexcept { t_s_->store(t_s, std::memory_order_release); }
  void advance(double dt_s) noexcept {
    double t = t_s_->load(std::memory_order_relaxed);
    while (!t_s_->compare_exchange_weak(t, t + dt_s, std::memory_order_acq_rel)) {
    }
  }

 private:
  std::shared_ptr<std::atomic<double>> t_s_;
};

static_assert(RuntimeClock<SteadyClock>);
static_assert(RuntimeClock<ManualClock>);

}  // namespace racetick
