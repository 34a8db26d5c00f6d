// The logger's counters, split by who writes them: the tick thread's (single writer: load + store,
// no locked read-modify-write) and the workers' (several encoders: fetch_add), each on its own cache
// line so the workers' updates never bounce the tick's line. counters() reads both from any thread.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "racetick/log/log_counters.hpp"

namespace racetick::detail {

/// Alignment that keeps the two counter groups on separate cache lines.
inline constexpr std::size_t counter_line_bytes = 64;

struct alignas(counter_line_bytes) ProducerCounters {
  std::atomic<std::uint64_t> ticks_submitted{0}, ticks_accepted{0}, ticks_dropped{0},
      ticks_rejected_closed{0}, frames_submitted{0}, frames_dropped{0}, extras_dropped{0},
      queue_high_water{0};

  /// +1 by the only writer.
  static void bump(std::atomic<std::uint64_t>& a) noexcept {
    a.store(a.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  /// Raises the queue high-water mark to `in_flight` (only writer).
  void note_in_flight(std::uint64_t in_flight) noexcept {
    if (in_flight > queue_high_water.load(std::memory_order_relaxed)) {
      queue_high_water.store(in_flight, std::memory_order_relaxed);
    }
  }
};

struct alignas(counter_line_bytes) WorkerCounters {
  std::atomic<std::uint64_t> lines_written{0}, line_write_errors{0}, dropout_records{0}, frames_png{0},
      frames_spooled{0}, frames_converted{0}, frames_dropped{0};

  /// +1 by one of several writers.
  static void add(std::atomic<std::uint64_t>& a) noexcept { a.fetch_add(1, std::memory_order_relaxed); }
};

/// The counters as one snapshot; the frame buffer figures come from the arena.
inline LogCounters snapshot(const ProducerCounters& pc, const WorkerCounters& wc, std::size_t frame_buffers,
                            std::uint64_t frame_buffers_high_water) noexcept {
  constexpr auto relaxed = std::memory_order_relaxed;
  LogCounters o;
  o.ticks_submitted = pc.ticks_submitted.load(relaxed);
  o.ticks_accepted = pc.ticks_accepted.load(relaxed);
  o.ticks_dropped = pc.ticks_dropped.load(relaxed);
  o.ticks_rejected_closed = pc.ticks_rejected_closed.load(relaxed);
  o.lines_written = wc.lines_written.load(relaxed);
  o.line_write_errors = wc.line_write_errors.load(relaxed);
  o.dropout_records = wc.dropout_records.load(relaxed);
  o.frames_submitted = pc.frames_submitted.load(relaxed);
  o.frames_png = wc.frames_png.load(relaxed);
  o.frames_spooled = wc.frames_spooled.load(relaxed);
  o.frames_converted = wc.frames_converted.load(relaxed);
  o.frames_dropped = pc.frames_dropped.load(relaxed) + wc.frames_dropped.load(relaxed);
  o.extras_dropped = pc.extras_dropped.load(relaxed);
  o.queue_high_water = pc.queue_high_water.load(relaxed);
  o.frame_buffers = frame_buffers;
  o.frame_buffers_high_water = frame_buffers_high_water;
  return o;
}

}  // namespace racetick::detail
