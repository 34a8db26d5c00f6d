// AsyncLogger: the race log off the control path. submit() copies the tick record and frame into
// preallocated slots and returns (no lock, no allocation, no syscall); a writer thread writes
// ticks.jsonl, a pool of encoder threads writes frames/NNNNNN.png. Bounded memory, an explicit
// overflow policy and exact drop counters (docs/logging.md), explicit flush()/shutdown().
// Threading: one producer (the tick) calls submit(), lease_frame(), flush() and shutdown();
// counters() and backlog() may be called from anywhere.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string_view>

#include "racetick/core/image_view.hpp"
#include "racetick/core/tick_record.hpp"
#include "racetick/log/frame_lease.hpp"
#include "racetick/log/log_counters.hpp"
#include "racetick/log/run_files.hpp"

namespace racetick {

/// What to do with frames when the PNG encoders fall behind (the memory bound applies either way).
enum class FrameOverflow : std::uint8_t {
  spool_raw,  ///< write raw PPM while the backlog is high, convert to PNG later (default)
  drop,       ///< keep encoding PNG; only drop (and record) when the frame memory is exhausted
};

/// Test and diagnostics hooks, called on the logger's own threads (never on the tick's).
struct AsyncLoggerHooks {
  std::function<void(std::uint64_t seq)> before_line;       ///< writer, before each tick line
  std::function<void(std::int64_t frame_id)> before_frame;  ///< encoder, before each frame
};

struct AsyncLoggerConfig {
  std::filesystem::path run_dir;     ///< created if missing
  RunMeta meta;                      ///< written to meta.json at construction
  std::size_t queue_capacity = 512;  ///< tick records in flight (about 6 KiB each); full: a tick dropout
  int max_frame_width_px = 640;      ///< frame buffers are preallocated for this size
  int max_frame_height_px = 360;
  /// Memory bound for frames waiting to be encoded (buffers preallocated and touched up front);
  /// exhausted, a tick is accepted without its frame ("frame_error": "frame_pool_full").
  std::size_t frame_memory_bytes = std::size_t{128} << 20;
  int encoder_threads = 2;
  PngConfig png;
  FrameOverflow frame_overflow = FrameOverflow::spool_raw;
  double spool_above = 0.25;      ///< fraction of frame buffers in use above which frames are spooled raw
  bool convert_spool = true;      ///< convert spooled PPM to PNG when idle and at shutdown
  double fsync_interval_s = 0.0;  ///< > 0: fdatasync ticks.jsonl at most this often (power-loss safety)
  std::size_t extra_capacity_bytes = 4096;  ///< per-tick room for the host's extra JSON
  /// The writer and encoder threads run as background work so they never take the CPU from the
  /// tick: SCHED_BATCH (no wake-up preemption of the thread that woke them) and this nice increment
  /// (0: unchanged).
  bool workers_sched_batch = true;
  int workers_nice = 5;
  /// An idle worker sleeps and then looks for work again: first idle_poll_s / 16, doubling up to
  /// idle_poll_s while nothing comes. It bounds how late a line or frame is picked up after submit
  /// and how long flush()/shutdown() wait for an idle logger to notice; the cost is timer wake-ups
  /// while idle. In (0, 1] s.
  double idle_poll_s = 0.001;
  /// The frame buffers are one arena with transparent huge pages (madvise(MADV_HUGEPAGE)): a 640x360
  /// frame then spans one or two pages instead of 169 of 4 KiB.
  bool frame_pool_huge_pages = true;
  /// A run_dir that already holds a log (ticks.jsonl, meta.json, summary.json or frames/) is refused:
  /// the constructor throws, naming the file. ExistingRun::overwrite removes that run's files first.
  ExistingRun existing_run = ExistingRun::refuse;
  AsyncLoggerHooks hooks;
};

namespace detail {
class AsyncLoggerCore;
}

class AsyncLogger {
 public:
  using FrameLease = racetick::FrameLease;

  /// Creates the run directory, writes meta.json and starts the threads. Throws std::runtime_error
  /// (naming the path or setting) when that fails.
  explicit AsyncLogger(AsyncLoggerConfig config);
  AsyncLogger(AsyncLogger&&) noexcept;
  AsyncLogger& operator=(AsyncLogger&& o) noexcept;
  AsyncLogger(const AsyncLogger&) = delete;
  AsyncLogger& operator=(const AsyncLogger&) = delete;
  /// Shuts down (below): nothing accepted is lost.
  ~AsyncLogger();

  /// The Logger concept. Never blocks, never allocates; false when the tick was not accepted.
  bool submit(const TickRecord& record, const ImageView& frame) noexcept { return submit(record, frame, {}); }
  /// As above, plus a JSON object whose members are added to the tick's line (e.g. {"truth":{...}}).
  bool submit(const TickRecord& record, const ImageView& frame, std::string_view extra_json) noexcept;

  /// Zero-copy hand-over: one of the logger's frame buffers (BGR, max_frame_width_px x
  /// max_frame_height_px) lent to the host to capture or render the next frame into. submit() with a
  /// view from FrameLease::view() hands the buffer over without copying the pixels (the copy is most
  /// of submit's cost); release_frame() returns an unused one. Empty when no buffer is free: then
  /// capture into the host's own memory as usual. Tick thread only.
  [[nodiscard]] FrameLease lease_frame() noexcept;
  void release_frame(FrameLease& lease) noexcept;

  /// Waits until every accepted tick is written (lines and frames handed to the kernel); with
  /// `sync_to_disk` also fdatasyncs ticks.jsonl. Blocks the caller: not for the tick thread mid-race.
  void flush(bool sync_to_disk = false);
  /// Writes everything accepted, converts the spool (if configured), stops the threads and writes
  /// summary.json. Idempotent; later submits are rejected and counted.
  void shutdown() noexcept;

  [[nodiscard]] LogCounters counters() const noexcept;

  /// What is waiting right now: records not yet written and frame buffers not yet encoded. For a
  /// host that owns time (a simulator) to let the logger catch up between ticks; any thread.
  struct Backlog {
    std::size_t records_waiting = 0;
    std::size_t record_capacity = 0;
    std::size_t frames_waiting = 0;
    std::size_t frame_buffers = 0;
  };
  [[nodiscard]] Backlog backlog() const noexcept;
  [[nodiscard]] const std::filesystem::path& run_dir() const noexcept { return config().run_dir; }
  [[nodiscard]] const AsyncLoggerConfig& config() const noexcept;

 private:
  std::unique_ptr<detail::AsyncLoggerCore> core_;
};

}  // namespace racetick

// The definitions (spdlog's header-only "-inl" shape): the core and AsyncLogger's members.
#include "racetick/log/detail/async_logger_core.hpp"
