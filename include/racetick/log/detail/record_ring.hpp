// RecordRing: the logger's bounded single-producer, single-consumer ring of preallocated slots.
// The producer fills the slot at the head and publishes it; the consumer handles the slot at the
// tail and frees it. Positions are 64-bit sequence numbers (they never wrap); a slot is the one at
// position % capacity. No locks, no allocation after construction.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <thread>

namespace racetick::detail {

template <class Slot>
class RecordRing {
 public:
  /// How often the blocking waits (wait_for_room, wait_until_consumed) look again.
  static constexpr std::chrono::microseconds wait_poll{200};

  explicit RecordRing(std::size_t capacity)
      : capacity_(capacity), slots_(std::make_unique<Slot[]>(capacity)) {}

  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  /// The slot of a position (the producer's, the consumer's, or one a third thread was handed).
  [[nodiscard]] Slot& at(std::uint64_t position) noexcept { return slots_[position % capacity_]; }

  // ---- producer ----
  /// The position the next published slot gets.
  [[nodiscard]] std::uint64_t head() const noexcept { return head_local_; }
  /// Published slots the consumer has not freed yet (capacity: full).
  [[nodiscard]] std::uint64_t in_flight() const noexcept {
    return head_local_ - tail_.load(std::memory_order_acquire);
  }
  /// The slot to fill next (only when in_flight() < capacity()).
  [[nodiscard]] Slot& next() noexcept { return at(head_local_); }
  /// Hands the filled slot to the consumer.
  void publish() noexcept {
    ++head_local_;
    head_.store(head_local_, std::memory_order_release);
  }
  /// Blocks (polling) until a slot is free.
  void wait_for_room() const {
    while (in_flight() >= capacity_) std::this_thread::sleep_for(wait_poll);
  }
  /// Blocks (polling) until the consumer has freed every slot before `position`.
  void wait_until_consumed(std::uint64_t position) const {
    while (tail_.load(std::memory_order_acquire) < position) std::this_thread::sleep_for(wait_poll);
  }

  // ---- consumer ----
  /// The oldest published slot not yet freed, or nullptr when there is none.
  [[nodiscard]] Slot* front() noexcept {
    return tail_local_ < head_.load(std::memory_order_acquire) ? &at(tail_local_) : nullptr;
  }
  /// Frees the front slot: the producer may fill it again.
  void pop() noexcept {
    ++tail_local_;
    tail_.store(tail_local_, std::memory_order_release);
  }

  // ---- any thread ----
  /// Published slots not yet freed, as seen now (tail read first, so never negative).
  [[nodiscard]] std::size_t waiting() const noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_acquire);
    const std::uint64_t head = head_.load(std::memory_order_acquire);
    return static_cast<std::size_t>(head - tail);
  }

 private:
  std::size_t capacity_;
  std::unique_ptr<Slot[]> slots_;
  std::uint64_t head_local_ = 0;  // producer's copy of head_
  std::uint64_t tail_local_ = 0;  // consumer's copy of tail_
  std::atomic<std::uint64_t> head_{0};
  std::atomic<std::uint64_t> tail_{0};
};
}  // namespace racetick::detail
