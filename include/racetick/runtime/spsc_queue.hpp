// SpscQueue: a bounded, lock-free single-producer single-consumer ring buffer (fixed capacity, no
// allocation). The async runtime uses it for IMU samples: the IMU thread pushes at IMU rate, the
// worker drains it before each tick, so the fuser is only ever touched by the worker.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace racetick {

/// Capacity is a power of two. When full, push() refuses the new element and counts it (the
/// producer cannot evict the oldest without racing the consumer).
template <class T, std::size_t Capacity>
class SpscQueue {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0,
                "racetick::SpscQueue: Capacity must be a power of two >= 2");
  // Eigen's fixed-size types do not declare noexcept assignment but never throw; ask for copyable.
  static_assert(std::is_copy_assignable_v<T>, "racetick::SpscQueue: T must be copy assignable");

 public:
  static constexpr std::size_t capacity = Capacity;

  /// Producer thread only. False when full (the element is dropped and counted).
  bool push(const T& value) noexcept {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= Capacity) {
      overflows_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    buffer_[head & (Capacity - 1)] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Consumer thread only. False when empty.
  bool pop(T& out) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = buffer_[tail & (Capacity - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Approximate when both sides are active; exact when they are quiet.
  [[nodiscard]] std::size_t size() const noexcept {
    return static_cast<std::size_t>(head_.load(std::memory_order_acquire) -
                                    tail_.load(std::memory_order_acquire));
  }
  [[nodiscard]] std::uint64_t pushed() const noexcept { return head_.load(std::memory_order_relaxed); }
  [[nodiscard]] std::uint64_t overflows() const noexcept {
    return overflows_.load(std::memory_order_relaxed);
  }

 private:
  // Separate cache lines: the producer writes head_, the consumer tail_.
  alignas(64) std::atomic<std::uint64_t> head_{0};
  alignas(64) std::atomic<std::uint64_t> tail_{0};
  alignas(64) std::atomic<std::uint64_t> overflows_{0};
  std::array<T, Capacity> buffer_{};
};

}  // namespace racetick
