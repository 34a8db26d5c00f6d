// FrameMailbox: a latest-only, single-producer single-consumer hand-off of camera frames.
// Three preallocated buffers (triple buffering): the camera writes one, one waits ready, the worker
// reads one. Publishing over a ready frame the worker has not taken drops that stale frame and
// counts it; frames are never queued. Wait-free on both sides, no allocation after construction.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "racetick/core/image_view.hpp"
#include "racetick/core/telemetry.hpp"

namespace racetick {

/// One preallocated frame: pixels (tightly packed BGR8) plus the telemetry the host had at capture.
struct FrameSlot {
  std::vector<std::uint8_t> pixels;  ///< sized once, at the mailbox's capacity
  int width_px = 0;
  int height_px = 0;
  std::int64_t frame_id = -1;
  double t_capture_s = 0.0;
  Telemetry telemetry;
  bool has_telemetry = false;  ///< false: the runtime builds telemetry from the latest IMU sample

  [[nodiscard]] ImageView view() const noexcept {
    return ImageView{pixels.data(), width_px,   height_px, static_cast<std::size_t>(width_px) * 3,
                     frame_id,      t_capture_s};
  }
};

struct FrameMailboxCounters {
  std::uint64_t published = 0;  ///< frames the producer published
  std::uint64_t consumed = 0;   ///< frames the consumer took
  std::uint64_t dropped = 0;    ///< published frames overwritten before the consumer took them
  std::uint64_t rejected = 0;   ///< pushes refused (empty view, or larger than the capacity)
};

/// Invariant (once both sides are quiet): published == consumed + dropped + (has_fresh() ? 1 : 0).
/// One producer thread and one consumer thread; the counters may be read from any thread.
class FrameMailbox {
 public:
  /// Buffers for frames up to max_width_px x max_height_px (BGR8), allocated here, once.
  FrameMailbox(int max_width_px, int max_height_px)
      : max_width_px_(std::max(0, max_width_px)), max_height_px_(std::max(0, max_height_px)) {
    const std::size_t bytes =
        static_cast<std::size_t>(max_width_px_) * static_cast<std::size_t>(max_height_px_) * 3;
    for (auto& s : slots_) s.pixels.assign(bytes, 0);
  }
  FrameMailbox(const FrameMailbox&) = delete;
  FrameMailbox& operator=(const FrameMailbox&) = delete;

  [[nodiscard]] int max_width_px() const noexcept { return max_width_px_; }
  [[nodiscard]] int max_height_px() const noexcept { return max_height_px_; }

  // ---- producer side ----

  /// Copies `frame` (any stride) into the write buffer and publishes it with its telemetry.
  /// Returns false (and counts a rejection) when the view is empty or larger than the capacity.
  bool push(const ImageView& frame, const Telemetry* telemetry = nullptr) noexcept {
    if (frame.empty() || frame.width_px > max_width_px_ || frame.height_px > max_height_px_) {
      rejected_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    FrameSlot& slot = write_slot();
    const std::size_t row_bytes = static_cast<std::size_t>(frame.width_px) * 3;
    for (int y = 0; y < frame.height_px; ++y) {
      std::memcpy(slot.pixels.data() + static_cast<std::size_t>(y) * row_bytes, frame.row(y), row_bytes);
    }
    slot.width_px = frame.width_px;
    slot.height_px = frame.height_px;
    slot.frame_id = frame.frame_id;
    slot.t_capture_s = frame.t_capture_s;
    slot.has_telemetry = telemetry != nullptr;
    if (telemetry != nullptr) slot.telemetry = *telemetry;
    publish();
    return true;
  }

  /// Zero-copy path: the producer renders straight into this slot (pixels hold max_width_px x
  /// max_height_px x 3 bytes; set width/height/id/time/telemetry), then calls publish().
  [[nodiscard]] FrameSlot& write_slot() noexcept { return slots_[write_index_]; }

  /// Publishes the write slot. A ready frame the consumer has not taken is dropped and counted.
  void publish() noexcept {
    // acq_rel: release our writes to the slot; acquire the consumer's reads of the slot we get back.
    const std::uint8_t previous =
        ready_.exchange(static_cast<std::uint8_t>(write_index_ | fresh_bit), std::memory_order_acq_rel);
    if (previous & fresh_bit) dropped_.fetch_add(1, std::memory_order_relaxed);
    write_index_ = static_cast<std::uint8_t>(previous & index_mask);
    published_.fetch_add(1, std::memory_order_relaxed);
  }

  // ---- consumer side ----

  /// True when a frame is waiting (any thread may ask).
  [[nodiscard]] bool has_fresh() const noexcept {
    return (ready_.load(std::memory_order_acquire) & fresh_bit) != 0;
  }

  /// Takes the newest frame if there is one. The returned slot stays valid and unchanged until the
  /// next successful take(); nullptr when nothing new was published.
  [[nodiscard]] const FrameSlot* take() noexcept {
    if (!has_fresh()) return nullptr;
    // Only the consumer clears the fresh bit, so the exchange always returns a fresh slot.
    const std::uint8_t previous = ready_.exchange(read_index_, std::memory_order_acq_rel);
    read_index_ = static_cast<std::uint8_t>(previous & index_mask);
    consumed_.fetch_add(1, std::memory_order_relaxed);
    return &slots_[read_index_];
  }

  [[nodiscard]] FrameMailboxCounters counters() const noexcept {
    return FrameMailboxCounters{
        published_.load(std::memory_order_relaxed), consumed_.load(std::memory_order_relaxed),
        dropped_.load(std::memory_order_relaxed), rejected_.load(std::memory_order_relaxed)};
  }

 private:
  static constexpr std::uint8_t index_mask = 0x3;
  static constexpr std::uint8_t fresh_bit = 0x4;

  int max_width_px_;
  int max_height_px_;
  std::array<FrameSlot, 3> slots_;
  std::uint8_t write_index_ = 0;        ///< producer-owned
  std::atomic<std::uint8_t> ready_{1};  ///< index of the ready slot | fresh_bit
  std::uint8_t read_index_ = 2;         ///< consumer-owned
  std::atomic<std::uint64_t> published_{0};
  std::atomic<std::uint64_t> consumed_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> rejected_{0};
};

}  // namespace racetick
