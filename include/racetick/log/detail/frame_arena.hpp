// FrameArena: the logger's frame buffers, one preallocated block (transparent huge pages when asked),
// every page touched at construction so the tick never faults one in. The producer takes the lowest
// free buffer: at a rate the encoders keep up with, the same two or three buffers are reused and stay
// in cache (and the TLB). Buffers can be lent to the host (FrameLease) and handed back in a submit.
#pragma once

#include <sys/mman.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>

namespace racetick::detail {

class FrameArena {
 public:
  /// Alignment (and allocation granule) of an arena with huge pages: one 2 MiB page.
  static constexpr std::size_t huge_page_bytes = std::size_t{2} << 20;
  /// Alignment otherwise (a cache line).
  static constexpr std::size_t plain_alignment_bytes = 64;

  /// Throws std::bad_alloc when the block cannot be allocated.
  FrameArena(std::size_t frame_bytes, std::size_t buffer_count, bool huge_pages)
      : frame_bytes_(frame_bytes),
        buffer_count_(buffer_count),
        in_use_flags_(std::make_unique<std::atomic<bool>[]>(buffer_count)),
        leased_(std::make_unique<bool[]>(buffer_count)) {  // value-initialised: false
    const std::size_t align = huge_pages ? huge_page_bytes : plain_alignment_bytes;
    const std::size_t bytes = (frame_bytes_ * buffer_count_ + align - 1) / align * align;
    block_.reset(static_cast<std::uint8_t*>(std::aligned_alloc(align, bytes)));
    if (!block_) throw std::bad_alloc();
    if (huge_pages) ::madvise(block_.get(), bytes, MADV_HUGEPAGE);  // a hint only
    std::memset(block_.get(), 0, bytes);  // every page touched now, never faulted in by submit
    for (std::size_t i = 0; i < buffer_count_; ++i) in_use_flags_[i].store(false, std::memory_order_relaxed);
  }
  FrameArena(const FrameArena&) = delete;
  FrameArena& operator=(const FrameArena&) = delete;

  [[nodiscard]] std::size_t frame_bytes() const noexcept { return frame_bytes_; }
  [[nodiscard]] std::size_t buffer_count() const noexcept { return buffer_count_; }
  [[nodiscard]] std::uint8_t* data(std::size_t i) const noexcept { return block_.get() + i * frame_bytes_; }

  // ---- producer (the tick thread) ----
  /// The lowest free buffer, now in use; -1 when every buffer is in use.
  int acquire() noexcept {
    for (std::size_t i = 0; i < buffer_count_; ++i) {
      // Acquire pairs with release(): the encoder's reads of the buffer are done.
      if (!in_use_flags_[i].load(std::memory_order_acquire)) {
        in_use_flags_[i].store(true, std::memory_order_relaxed);
        const std::size_t n = in_use_.fetch_add(1, std::memory_order_relaxed) + 1;
        if (n > high_water_.load(std::memory_order_relaxed)) high_water_.store(n, std::memory_order_relaxed);
        return static_cast<int>(i);
      }
    }
    return -1;
  }
  /// A free buffer lent to the host (-1: none free).
  int lease() noexcept {
    const int b = acquire();
    if (b < 0) return -1;
    leased_[static_cast<std::size_t>(b)] = true;
    ++leases_out_;
    return b;
  }
  /// The leased buffer that starts at `p` (-1: not the start of a leased buffer).
  [[nodiscard]] int leased_buffer_at(const void* p) const noexcept {
    if (leases_out_ == 0 || p == nullptr) return -1;
    const auto base = reinterpret_cast<std::uintptr_t>(block_.get());
    const auto at = reinterpret_cast<std::uintptr_t>(p);
    if (at < base || (at - base) % frame_bytes_ != 0) return -1;
    const std::size_t i = (at - base) / frame_bytes_;
    return i < buffer_count_ && leased_[i] ? static_cast<int>(i) : -1;
  }
  /// A leased buffer comes back in a submit: still in use, no longer the host's.
  void end_lease(int b) noexcept {
    leased_[static_cast<std::size_t>(b)] = false;
    --leases_out_;
  }
  /// A leased buffer the host did not submit: free again. False when `b` is not leased.
  bool return_lease(int b) noexcept {
    if (b < 0 || static_cast<std::size_t>(b) >= buffer_count_ || !leased_[static_cast<std::size_t>(b)]) {
      return false;
    }
    end_lease(b);
    release(static_cast<std::size_t>(b));
    return true;
  }

  // ---- any thread ----
  /// The buffer is free again (its reads are done): an encoder after the frame is written.
  void release(std::size_t i) noexcept {
    in_use_flags_[i].store(false, std::memory_order_release);
    in_use_.fetch_sub(1, std::memory_order_relaxed);
  }
  [[nodiscard]] std::size_t in_use() const noexcept { return in_use_.load(std::memory_order_relaxed); }
  /// Most buffers in use at once.
  [[nodiscard]] std::uint64_t high_water() const noexcept {
    return high_water_.load(std::memory_order_relaxed);
  }

 private:
  struct FreeDeleter {
    void operator()(std::uint8_t* p) const noexcept { std::free(p); }
  };
  std::size_t frame_bytes_;
  std::size_t buffer_count_;
  std::unique_ptr<std::uint8_t, FreeDeleter> block_;  // buffer_count_ buffers, back to back
  std::unique_ptr<std::atomic<bool>[]> in_use_flags_;
  std::atomic<std::size_t> in_use_{0};
  std::atomic<std::uint64_t> high_water_{0};  // written by the producer only
  std::unique_ptr<bool[]> leased_;            // producer only: lent to the host, not yet submitted
  std::size_t leases_out_ = 0;
};

}  // namespace racetick::detail
