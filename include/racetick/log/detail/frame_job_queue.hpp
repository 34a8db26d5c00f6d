// FrameJobQueue: the positions of records that carry a frame, claimed by the logger's pool of
// encoder threads: one producer, any number of consumers, each job claimed exactly once. No locks.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

namespace racetick::detail {

/// The caller's contract: job n + capacity is pushed only after job n has been claimed and read
/// (its slot is reused). A count of handled jobs is not enough: consumers finish out of order. The
/// logger keeps it because its record ring frees records in order, and a record with a frame is
/// freed only after the encoder that claimed its job has handled it.
class FrameJobQueue {
 public:
  explicit FrameJobQueue(std::size_t capacity)
      : capacity_(capacity), jobs_(std::make_unique<std::uint64_t[]>(capacity)) {}

  /// Producer.
  void push(std::uint64_t job) noexcept {
    jobs_[head_local_ % capacity_] = job;
    ++head_local_;
    head_.store(head_local_, std::memory_order_release);
  }

  enum class Claim : std::uint8_t {
    empty,  ///< nothing published beyond what is claimed
    lost,   ///< another consumer claimed the job first: look again
    won,    ///< `job` is this consumer's
  };
  /// Consumer: tries to claim the oldest unclaimed job.
  Claim try_claim(std::uint64_t& job) noexcept {
    std::uint64_t k = cursor_.load(std::memory_order_relaxed);
    if (k >= head_.load(std::memory_order_acquire)) return Claim::empty;
    if (!cursor_.compare_exchange_weak(k, k + 1, std::memory_order_acq_rel)) return Claim::lost;
    job = jobs_[k % capacity_];
    return Claim::won;
  }
  /// Every published job is claimed.
  [[nodiscard]] bool all_claimed() const noexcept {
    return cursor_.load(std::memory_order_acquire) >= head_.load(std::memory_order_acquire);
  }

 private:
  std::size_t capacity_;
  std::unique_ptr<std::uint64_t[]> jobs_;
  std::uint64_t head_local_ = 0;  // producer's copy of head_
  std::atomic<std::uint64_t> head_{0};
  std::atomic<std::uint64_t> cursor_{0};
};

}  // namespace racetick::detail
