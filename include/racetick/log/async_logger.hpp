// AsyncLogger: the race log off the control path (spdlog's shape). submit() copies the tick record
// and frame into preallocated slots and returns; a writer thread writes ticks.jsonl, a small pool
// of encoder threads writes frames/NNNNNN.png. Bounded memory, an explicit overflow policy, exact
// drop counters, explicit flush()/shutdown(); the destructor shuts down without losing the tail.
// The tick side is plain stores and atomics: no lock, no allocation, no syscall. The workers are
// never woken by submit (a futex wake costs the tick up to milliseconds on a VM); idle, they sleep
// and look again (`idle_poll_s`).
//
// Overflow policy (docs/logging.md):
//  1. Record queue full (the writer is stalled): the tick is not accepted (submit returns false);
//     the next accepted tick's line is preceded by a dropout record {"what":"tick","count":n,...}.
//  2. Encoders lagging (more than `spool_above` of the frame buffers waiting): frames are spooled
//     as raw PPM (lossless, ~20x cheaper than PNG) and converted to PNG when the encoders are idle.
//  3. Frame memory exhausted (every frame buffer waiting): the tick is accepted without its frame,
//     its line says "frame": null, "frame_error": "frame_pool_full", and a dropout record follows.
// Threading: one producer (the tick). submit(), flush() and shutdown() are called from that thread
// (or after it has stopped submitting); counters() from anywhere.
#pragma once

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "racetick/core/image_view.hpp"
#include "racetick/core/tick_record.hpp"
#include "racetick/log/run_files.hpp"
#include "racetick/log/tick_json.hpp"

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
  std::size_t queue_capacity = 512;  ///< tick records in flight (about 6 KiB each)
  int max_frame_width_px = 640;      ///< frame buffers are preallocated for this size
  int max_frame_height_px = 360;
  /// Memory bound for frames waiting to be encoded (buffers preallocated and touched up front).
  std::size_t frame_memory_bytes = std::size_t{128} << 20;
  int encoder_threads = 2;
  PngSettings png;
  FrameOverflow frame_overflow = FrameOverflow::spool_raw;
  double spool_above = 0.25;      ///< fraction of frame buffers in use above which frames are spooled raw
  bool convert_spool = true;      ///< convert spooled PPM to PNG when idle and at shutdown
  double fsync_interval_s = 0.0;  ///< > 0: fdatasync ticks.jsonl at most this often (power-loss safety)
  std::size_t extra_capacity_bytes = 4096;  ///< per-tick room for the host's extra JSON
  /// The writer and encoder threads run as background work so they never take the CPU from the
  /// tick: SCHED_BATCH (no wake-up preemption of the thread that woke them) and this nice value
  /// (0: unchanged). Measured in docs/logging.md.
  bool workers_sched_batch = true;
  int workers_nice = 5;
  /// An idle worker sleeps and then looks for work again: first idle_poll_s / 16, doubling up to
  /// idle_poll_s while nothing comes. It bounds how late a line or frame is picked up after submit
  /// and how long flush()/shutdown() wait for an idle logger to notice; the cost is a few hundred
  /// timer wake-ups per second and thread while idle (docs/logging.md).
  double idle_poll_s = 0.001;
  /// The frame buffers are one arena with transparent huge pages (madvise(MADV_HUGEPAGE)): a 640x360
  /// copy then touches one or two pages instead of 169. A standalone copy test here ran faster with
  /// it; in bench_log's sustained run the difference was inside the noise (docs/logging.md).
  bool frame_pool_huge_pages = true;
  /// A run_dir that already holds a log (ticks.jsonl, meta.json, summary.json or frames/) is refused:
  /// the constructor throws, naming the file. ExistingRun::overwrite removes that run's files first.
  ExistingRun existing_run = ExistingRun::refuse;
  AsyncLoggerHooks hooks;
};

/// A snapshot of the logger's counters. After shutdown():
///   ticks_accepted == lines_written + line_write_errors,
///   frames_submitted == frames_png + frames_spooled + frames_dropped,
///   ticks_dropped == sum of "tick" dropout counts in the log, frames_dropped == "frame" dropouts.
struct LogCounters {
  std::uint64_t ticks_submitted = 0;
  std::uint64_t ticks_accepted = 0;
  std::uint64_t ticks_dropped = 0;          ///< queue full: no line, covered by a dropout record
  std::uint64_t ticks_rejected_closed = 0;  ///< submitted after shutdown (nothing to write them to)
  std::uint64_t lines_written = 0;          ///< tick lines (dropout records not included)
  std::uint64_t line_write_errors = 0;
  std::uint64_t dropout_records = 0;
  std::uint64_t frames_submitted = 0;  ///< accepted ticks that came with a frame
  std::uint64_t frames_png = 0;        ///< written as PNG by the encoders
  std::uint64_t frames_spooled = 0;    ///< written as raw PPM (lossless) under backlog
  std::uint64_t frames_converted = 0;  ///< spooled frames later converted to PNG
  std::uint64_t frames_dropped = 0;    ///< not written: "frame": null + a dropout record
  std::uint64_t extras_dropped = 0;    ///< extra JSON longer than extra_capacity_bytes
  std::uint64_t queue_high_water = 0;  ///< most records in flight at once
  std::uint64_t frame_buffers = 0;     ///< preallocated frame buffers
  std::uint64_t frame_buffers_high_water = 0;
};

class AsyncLogger {
 public:
  /// Creates the run directory, writes meta.json and starts the threads. Throws std::runtime_error
  /// (naming the path or setting) when that fails.
  explicit AsyncLogger(AsyncLoggerConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {
    impl_->start();
  }
  AsyncLogger(AsyncLogger&&) noexcept = default;
  AsyncLogger& operator=(AsyncLogger&& o) noexcept {
    if (this != &o) {
      shutdown();
      impl_ = std::move(o.impl_);
    }
    return *this;
  }
  AsyncLogger(const AsyncLogger&) = delete;
  AsyncLogger& operator=(const AsyncLogger&) = delete;
  ~AsyncLogger() { shutdown(); }

  /// The Logger concept. Never blocks, never allocates; false when the tick was not accepted.
  bool submit(const TickRecord& record, const ImageView& frame) noexcept { return submit(record, frame, {}); }
  /// As above, plus a JSON object whose members are added to the tick's line (e.g. {"truth":{...}}).
  bool submit(const TickRecord& record, const ImageView& frame, std::string_view extra_json) noexcept {
    return impl_ ? impl_->submit(record, frame, extra_json) : false;
  }

  /// Zero-copy hand-over: one of the logger's frame buffers (BGR, max_frame_width_px x
  /// max_frame_height_px) lent to the host to capture or render the next frame into. submit() with a
  /// view from FrameLease::view() hands the buffer over without copying the pixels (the copy of a
  /// 640x360 frame is most of submit's cost: docs/logging.md); release_frame() returns an unused one.
  /// Empty when no buffer is free: then capture into the host's own memory as usual. Tick thread only.
  struct FrameLease {
    std::uint8_t* data = nullptr;
    int max_width_px = 0;
    int max_height_px = 0;
    int buffer = -1;
    [[nodiscard]] bool valid() const noexcept { return data != nullptr; }
    /// The frame in the lease, packed rows (stride = 3 * width_px), width/height up to the maximum.
    [[nodiscard]] ImageView view(int width_px, int height_px, std::int64_t frame_id,
                                 double t_capture_s) const noexcept {
      return ImageView{data,     width_px,   height_px, static_cast<std::size_t>(width_px) * 3,
                       frame_id, t_capture_s};
    }
  };
  [[nodiscard]] FrameLease lease_frame() noexcept { return impl_ ? impl_->lease_frame() : FrameLease{}; }
  void release_frame(FrameLease& lease) noexcept {
    if (impl_) impl_->release_frame(lease);
  }

  /// Waits until every accepted tick is written (lines and frames handed to the kernel); with
  /// `sync_to_disk` also fdatasyncs ticks.jsonl. Blocks the caller: not for the tick thread mid-race.
  void flush(bool sync_to_disk = false) {
    if (impl_) impl_->flush(sync_to_disk);
  }
  /// Writes everything accepted, converts the spool (if configured), stops the threads and writes
  /// summary.json. Idempotent; later submits are rejected and counted.
  void shutdown() noexcept {
    if (impl_) impl_->shutdown();
  }

  [[nodiscard]] LogCounters counters() const noexcept { return impl_ ? impl_->counters() : LogCounters{}; }

  /// What is waiting right now: records not yet written and frame buffers not yet encoded. For a
  /// host that owns time (a simulator) to let the logger catch up between ticks; any thread.
  struct Backlog {
    std::size_t records_waiting = 0;
    std::size_t record_capacity = 0;
    std::size_t frames_waiting = 0;
    std::size_t frame_buffers = 0;
  };
  [[nodiscard]] Backlog backlog() const noexcept {
    if (!impl_) return {};
    const std::uint64_t tail = impl_->tail.load(std::memory_order_acquire);  // first: tail <= head
    const std::uint64_t head = impl_->head.load(std::memory_order_acquire);
    return {static_cast<std::size_t>(head - tail), impl_->capacity,
            impl_->frames_in_use.load(std::memory_order_relaxed), impl_->buffer_count};
  }
  [[nodiscard]] const std::filesystem::path& run_dir() const noexcept { return impl_->config.run_dir; }
  [[nodiscard]] const AsyncLoggerConfig& config() const noexcept { return impl_->config; }

 private:
  static constexpr std::uint32_t frame_none = 0;     // no frame to encode (or decided at submit)
  static constexpr std::uint32_t frame_pending = 1;  // waiting for an encoder
  static constexpr std::uint32_t frame_done = 2;     // encoder finished (see result)

  enum class FrameResult : std::uint8_t { none, png, ppm, failed };

  struct Slot {
    TickRecord record;
    std::vector<char> extra;  // capacity preallocated
    std::size_t extra_size = 0;
    std::size_t extra_dropped_bytes = 0;
    bool marker = false;  // carries only pending dropouts (flush/shutdown)
    int width_px = 0;
    int height_px = 0;
    double t_capture_s = std::numeric_limits<double>::quiet_NaN();
    int buffer = -1;
    const char* frame_error = "no_frame";  // static strings only
    FrameResult result = FrameResult::none;
    std::atomic<std::uint32_t> frame_state{frame_none};
    // Ticks not accepted just before this one (queue full).
    std::uint64_t dropped_before = 0;
    std::uint64_t drop_seq_first = 0, drop_seq_last = 0;
    std::int64_t drop_fid_first = -1, drop_fid_last = -1;
  };

  struct Impl {
    AsyncLoggerConfig config;
    std::filesystem::path frames_dir;
    LineFile lines;
    std::size_t capacity;
    std::unique_ptr<Slot[]> slots;
    std::unique_ptr<std::uint64_t[]> jobs;  // frame jobs: sequence numbers of slots with a frame
    std::size_t frame_bytes;
    std::size_t buffer_count;
    struct FreeDeleter {
      void operator()(std::uint8_t* p) const noexcept { std::free(p); }
    };
    std::unique_ptr<std::uint8_t, FreeDeleter> arena;  // buffer_count frame buffers, back to back
    std::unique_ptr<std::atomic<bool>[]> buffer_in_use;

    // Producer-owned (the tick thread).
    std::uint64_t head_local = 0;
    std::uint64_t job_head_local = 0;
    std::uint64_t pending_drops = 0;
    std::uint64_t pend_seq_first = 0, pend_seq_last = 0;
    std::int64_t pend_fid_first = -1, pend_fid_last = -1;
    bool closed = false;
    std::unique_ptr<bool[]> leased;  // buffers lent to the host (FrameLease), not yet submitted
    std::size_t leases_out = 0;

    // Shared.
    std::atomic<std::uint64_t> head{0};        // records published
    std::atomic<std::uint64_t> tail{0};        // records written (slot free again)
    std::atomic<std::uint64_t> job_head{0};    // frame jobs published
    std::atomic<std::uint64_t> job_cursor{0};  // frame jobs claimed by encoders
    std::atomic<bool> stopping{false};
    std::atomic<std::size_t> frames_in_use{0};
    std::mutex spool_mutex;
    std::deque<std::string> spool_stems;  // stems of spooled PPM frames awaiting conversion

    // Counters the tick alone writes (load + store, no locked read-modify-write), on their own
    // cache line so the workers' counters never bounce it.
    struct alignas(64) ProducerCounters {
      std::atomic<std::uint64_t> ticks_submitted{0}, ticks_accepted{0}, ticks_dropped{0},
          ticks_rejected_closed{0}, frames_submitted{0}, frames_dropped{0}, extras_dropped{0},
          queue_high_water{0}, frame_buffers_high_water{0};
    } pc;
    // Counters the workers write (several encoders: read-modify-write).
    struct alignas(64) WorkerCounters {
      std::atomic<std::uint64_t> lines_written{0}, line_write_errors{0}, dropout_records{0}, frames_png{0},
          frames_spooled{0}, frames_converted{0}, frames_dropped{0};
    } c;
    static void bump(std::atomic<std::uint64_t>& a) noexcept {  // single writer
      a.store(a.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    }

    std::thread writer;
    std::vector<std::thread> encoders;

    explicit Impl(AsyncLoggerConfig cfg) : config(std::move(cfg)) {
      if (config.run_dir.empty()) throw std::runtime_error("racetick AsyncLogger: config.run_dir is empty");
      if (config.queue_capacity < 2) {
        throw std::runtime_error("racetick AsyncLogger: config.queue_capacity must be >= 2");
      }
      if (config.encoder_threads < 1) {
        throw std::runtime_error("racetick AsyncLogger: config.encoder_threads must be >= 1");
      }
      if (config.max_frame_width_px <= 0 || config.max_frame_height_px <= 0) {
        throw std::runtime_error("racetick AsyncLogger: config.max_frame_width_px/height_px must be > 0");
      }
      if (!(config.idle_poll_s > 0.0 && config.idle_poll_s <= 1.0)) {
        throw std::runtime_error("racetick AsyncLogger: config.idle_poll_s must be in (0, 1] s");
      }
      prepare_run_dir(config.run_dir, config.existing_run, "racetick AsyncLogger");
      create_run_dir(config.run_dir);
      frames_dir = config.run_dir / frames_dir_name;
      capacity = config.queue_capacity;
      slots = std::make_unique<Slot[]>(capacity);
      for (std::size_t i = 0; i < capacity; ++i) slots[i].extra.resize(config.extra_capacity_bytes);
      jobs = std::make_unique<std::uint64_t[]>(capacity);
      frame_bytes = static_cast<std::size_t>(config.max_frame_width_px) *
                    static_cast<std::size_t>(config.max_frame_height_px) * 3;
      buffer_count = std::max<std::size_t>(1, config.frame_memory_bytes / frame_bytes);
      allocate_arena();
      leased = std::make_unique<bool[]>(buffer_count);  // value-initialised: false
      buffer_in_use = std::make_unique<std::atomic<bool>[]>(buffer_count);
      for (std::size_t i = 0; i < buffer_count; ++i) buffer_in_use[i].store(false, std::memory_order_relaxed);

      const nlohmann::json meta = meta_to_json(config.meta, settings_json());
      if (!write_file_atomic(config.run_dir, meta_file_name, meta.dump(2) + "\n", true)) {
        throw std::runtime_error("racetick AsyncLogger: cannot write " +
                                 (config.run_dir / meta_file_name).string());
      }
      lines.open(config.run_dir / ticks_file_name);
    }

    nlohmann::json settings_json() const {
      return {{"kind", "async"},
              {"queue_capacity", config.queue_capacity},
              {"frame_memory_bytes", config.frame_memory_bytes},
              {"frame_buffers", buffer_count},
              {"encoder_threads", config.encoder_threads},
              {"png_compression", config.png.compression},
              {"png_strategy", png_strategy_name(config.png.strategy)},
              {"frame_overflow", config.frame_overflow == FrameOverflow::spool_raw ? "spool_raw" : "drop"},
              {"spool_above", config.spool_above},
              {"workers_sched_batch", config.workers_sched_batch},
              {"workers_nice", config.workers_nice},
              {"fsync_interval_s", config.fsync_interval_s}};
    }

    void allocate_arena() {
      constexpr std::size_t huge_page = std::size_t{2} << 20;
      const std::size_t align = config.frame_pool_huge_pages ? huge_page : std::size_t{64};
      const std::size_t bytes = (frame_bytes * buffer_count + align - 1) / align * align;
      arena.reset(static_cast<std::uint8_t*>(std::aligned_alloc(align, bytes)));
      if (!arena) {
        throw std::runtime_error(
            "racetick AsyncLogger: cannot allocate the frame pool (config.frame_memory_bytes = " +
            std::to_string(config.frame_memory_bytes) + ")");
      }
      if (config.frame_pool_huge_pages) ::madvise(arena.get(), bytes, MADV_HUGEPAGE);  // a hint only
      std::memset(arena.get(), 0, bytes);  // every page touched now, never faulted in by submit
    }
    std::uint8_t* buffer_data(std::size_t i) const noexcept { return arena.get() + i * frame_bytes; }

    void start() {
      // Warm-up on this thread, before any worker exists: OpenCV's codec registry (and the GDAL
      // plugin it initialises) is set up lazily by the first imencode; doing it here keeps that
      // one-time work (and its locks) out of the encoder threads.
      {
        const cv::Mat probe(8, 8, CV_8UC3, cv::Scalar(1, 2, 3));
        std::vector<uchar> bytes;
        cv::imencode(".png", probe, bytes, config.png.params());
        cv::imencode(".ppm", probe, bytes);
      }
      writer = std::thread([this] {
        lower_priority();
        writer_loop();
      });
      for (int i = 0; i < config.encoder_threads; ++i) {
        encoders.emplace_back([this] {
          lower_priority();
          encoder_loop();
        });
      }
    }

    // On the worker thread itself. Failures are ignored: the logger then runs at normal priority.
    void lower_priority() const noexcept {
      if (config.workers_sched_batch) {
        sched_param p{};
        p.sched_priority = 0;
        pthread_setschedparam(pthread_self(), SCHED_BATCH, &p);
      }
      if (config.workers_nice != 0) {
        setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()),
                    getpriority(PRIO_PROCESS, 0) + config.workers_nice);
      }
    }

    // How an idle worker waits: sleeps of idle_poll_s / 16, doubling up to idle_poll_s, until
    // reset() (work found). Polling instead of being notified keeps every syscall off the tick.
    struct IdleBackoff {
      std::chrono::nanoseconds max;
      std::chrono::nanoseconds next;
      explicit IdleBackoff(double max_s)
          : max(std::chrono::nanoseconds(static_cast<std::int64_t>(max_s * 1e9))), next(max / 16) {}
      void reset() noexcept { next = max / 16; }
      void sleep() {
        std::this_thread::sleep_for(next);
        next = std::min(max, next * 2);
      }
    };

    static void max_into(std::atomic<std::uint64_t>& a, std::uint64_t v) noexcept {
      if (v > a.load(std::memory_order_relaxed)) a.store(v, std::memory_order_relaxed);  // one writer
    }

    // The lowest free buffer: at a rate the encoders keep up with, the same two or three buffers
    // are reused and stay in cache (and the TLB) instead of cycling through the whole pool.
    int acquire_buffer() noexcept {
      for (std::size_t i = 0; i < buffer_count; ++i) {
        // Acquire pairs with the encoder's release: its reads of the buffer are done.
        if (!buffer_in_use[i].load(std::memory_order_acquire)) {
          buffer_in_use[i].store(true, std::memory_order_relaxed);
          const std::size_t n = frames_in_use.fetch_add(1, std::memory_order_relaxed) + 1;
          max_into(pc.frame_buffers_high_water, n);
          return static_cast<int>(i);
        }
      }
      return -1;
    }

    FrameLease lease_frame() noexcept {
      if (closed) return {};
      const int b = acquire_buffer();
      if (b < 0) return {};
      leased[static_cast<std::size_t>(b)] = true;
      ++leases_out;
      return FrameLease{buffer_data(static_cast<std::size_t>(b)), config.max_frame_width_px,
                        config.max_frame_height_px, b};
    }

    void release_frame(FrameLease& l) noexcept {
      if (l.buffer >= 0 && static_cast<std::size_t>(l.buffer) < buffer_count &&
          leased[static_cast<std::size_t>(l.buffer)]) {
        leased[static_cast<std::size_t>(l.buffer)] = false;
        --leases_out;
        buffer_in_use[static_cast<std::size_t>(l.buffer)].store(false, std::memory_order_release);
        frames_in_use.fetch_sub(1, std::memory_order_relaxed);
      }
      l = FrameLease{};
    }

    // The leased buffer a frame view lives in (-1: the host's own memory).
    int leased_buffer_of(const ImageView& f) const noexcept {
      if (leases_out == 0 || f.data == nullptr) return -1;
      const auto base = reinterpret_cast<std::uintptr_t>(arena.get());
      const auto at = reinterpret_cast<std::uintptr_t>(f.data);
      if (at < base || (at - base) % frame_bytes != 0) return -1;
      const std::size_t i = (at - base) / frame_bytes;
      return i < buffer_count && leased[i] ? static_cast<int>(i) : -1;
    }

    bool submit(const TickRecord& rec, const ImageView& frame, std::string_view extra) noexcept {
      bump(pc.ticks_submitted);
      if (closed) {
        bump(pc.ticks_rejected_closed);
        return false;
      }
      const std::uint64_t h = head_local;
      const std::uint64_t in_flight = h - tail.load(std::memory_order_acquire);
      if (in_flight >= capacity) {
        // Overflow policy 1: not accepted; the next accepted line is preceded by a dropout record.
        if (pending_drops == 0) {
          pend_seq_first = rec.sequence;
          pend_fid_first = rec.frame_id;
        }
        pend_seq_last = rec.sequence;
        pend_fid_last = rec.frame_id;
        ++pending_drops;
        bump(pc.ticks_dropped);
        return false;
      }
      max_into(pc.queue_high_water, in_flight + 1);
      Slot& s = slots[h % capacity];
      s.record = rec;
      s.marker = false;
      take_pending_drops(s);
      if (extra.size() <= s.extra.size()) {
        if (!extra.empty()) std::memcpy(s.extra.data(), extra.data(), extra.size());
        s.extra_size = extra.size();
        s.extra_dropped_bytes = 0;
      } else {
        s.extra_size = 0;
        s.extra_dropped_bytes = extra.size();
        bump(pc.extras_dropped);
      }
      s.buffer = -1;
      s.result = FrameResult::none;
      s.width_px = frame.width_px;
      s.height_px = frame.height_px;
      s.t_capture_s = frame.empty() ? std::numeric_limits<double>::quiet_NaN() : frame.t_capture_s;
      bool job = false;
      if (frame.empty()) {
        s.frame_error = "no_frame";
        s.frame_state.store(frame_none, std::memory_order_relaxed);
      } else {
        bump(pc.frames_submitted);
        if (const int lb = leased_buffer_of(frame);
            lb >= 0 && frame.stride_bytes == static_cast<std::size_t>(frame.width_px) * 3 &&
            frame.width_px <= config.max_frame_width_px && frame.height_px <= config.max_frame_height_px) {
          // Zero-copy: the host captured into the logger's buffer; it is handed over as it is.
          leased[static_cast<std::size_t>(lb)] = false;
          --leases_out;
          s.buffer = lb;
          s.frame_error = "";
          s.frame_state.store(frame_pending, std::memory_order_relaxed);
          job = true;
        } else if (frame.width_px > config.max_frame_width_px ||
                   frame.height_px > config.max_frame_height_px) {
          s.frame_error = "frame_too_large";
          s.frame_state.store(frame_none, std::memory_order_relaxed);
          bump(pc.frames_dropped);
        } else if (const int b = acquire_buffer(); b < 0) {
          // Overflow policy 3: memory bound reached; the line records the missing frame.
          s.frame_error = "frame_pool_full";
          s.frame_state.store(frame_none, std::memory_order_relaxed);
          bump(pc.frames_dropped);
        } else {
          copy_frame(frame, buffer_data(static_cast<std::size_t>(b)));
          s.buffer = b;
          s.frame_error = "";
          s.frame_state.store(frame_pending, std::memory_order_relaxed);
          job = true;
        }
      }
      bump(pc.ticks_accepted);
      head_local = h + 1;
      head.store(head_local, std::memory_order_release);
      if (job) {
        jobs[job_head_local % capacity] = h;
        ++job_head_local;
        job_head.store(job_head_local, std::memory_order_release);
      }
      // No wake-up: the workers poll (IdleBackoff). That keeps submit free of syscalls.
      return true;
    }

    void take_pending_drops(Slot& s) noexcept {
      s.dropped_before = pending_drops;
      s.drop_seq_first = pend_seq_first;
      s.drop_seq_last = pend_seq_last;
      s.drop_fid_first = pend_fid_first;
      s.drop_fid_last = pend_fid_last;
      pending_drops = 0;
    }

    static void copy_frame(const ImageView& f, std::uint8_t* dst) noexcept {
      const std::size_t row = static_cast<std::size_t>(f.width_px) * 3;
      if (f.stride_bytes == row) {
        std::memcpy(dst, f.data, row * static_cast<std::size_t>(f.height_px));
        return;
      }
      for (int y = 0; y < f.height_px; ++y)
        std::memcpy(dst + row * static_cast<std::size_t>(y), f.row(y), row);
    }

    // Queues a record that only carries the pending dropouts (waits for room: flush/shutdown only).
    void enqueue_pending_marker() {
      if (pending_drops == 0) return;
      while (head_local - tail.load(std::memory_order_acquire) >= capacity) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      Slot& s = slots[head_local % capacity];
      s.marker = true;
      s.buffer = -1;
      s.frame_state.store(frame_none, std::memory_order_relaxed);
      take_pending_drops(s);
      ++head_local;
      head.store(head_local, std::memory_order_release);
    }

    void flush(bool sync_to_disk) {
      if (closed) return;
      enqueue_pending_marker();
      const std::uint64_t target = head_local;
      while (tail.load(std::memory_order_acquire) < target) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      if (sync_to_disk) lines.sync();
    }

    void shutdown() noexcept {
      if (closed) return;
      try {
        enqueue_pending_marker();
      } catch (...) {
      }
      closed = true;
      stopping.store(true, std::memory_order_release);  // seen by the workers at their next poll
      if (writer.joinable()) writer.join();
      for (auto& t : encoders) {
        if (t.joinable()) t.join();
      }
      lines.sync();
      lines.close();
      try {
        nlohmann::json j = counters_json(counters());
        j["end_time_utc"] = utc_now_iso8601();
        write_file_atomic(config.run_dir, summary_file_name, j.dump(2) + "\n", true);
      } catch (...) {
      }
    }

    LogCounters counters() const noexcept {
      LogCounters o;
      o.ticks_submitted = pc.ticks_submitted.load(std::memory_order_relaxed);
      o.ticks_accepted = pc.ticks_accepted.load(std::memory_order_relaxed);
      o.ticks_dropped = pc.ticks_dropped.load(std::memory_order_relaxed);
      o.ticks_rejected_closed = pc.ticks_rejected_closed.load(std::memory_order_relaxed);
      o.lines_written = c.lines_written.load(std::memory_order_relaxed);
      o.line_write_errors = c.line_write_errors.load(std::memory_order_relaxed);
      o.dropout_records = c.dropout_records.load(std::memory_order_relaxed);
      o.frames_submitted = pc.frames_submitted.load(std::memory_order_relaxed);
      o.frames_png = c.frames_png.load(std::memory_order_relaxed);
      o.frames_spooled = c.frames_spooled.load(std::memory_order_relaxed);
      o.frames_converted = c.frames_converted.load(std::memory_order_relaxed);
      o.frames_dropped = pc.frames_dropped.load(std::memory_order_relaxed) +
                         c.frames_dropped.load(std::memory_order_relaxed);
      o.extras_dropped = pc.extras_dropped.load(std::memory_order_relaxed);
      o.queue_high_water = pc.queue_high_water.load(std::memory_order_relaxed);
      o.frame_buffers = buffer_count;
      o.frame_buffers_high_water = pc.frame_buffers_high_water.load(std::memory_order_relaxed);
      return o;
    }

    static nlohmann::json counters_json(const LogCounters& k) {
      return {{"ticks_submitted", k.ticks_submitted},
              {"ticks_accepted", k.ticks_accepted},
              {"ticks_dropped", k.ticks_dropped},
              {"ticks_rejected_closed", k.ticks_rejected_closed},
              {"lines_written", k.lines_written},
              {"line_write_errors", k.line_write_errors},
              {"dropout_records", k.dropout_records},
              {"frames_submitted", k.frames_submitted},
              {"frames_png", k.frames_png},
              {"frames_spooled", k.frames_spooled},
              {"frames_converted", k.frames_converted},
              {"frames_dropped", k.frames_dropped},
              {"extras_dropped", k.extras_dropped},
              {"queue_high_water", k.queue_high_water},
              {"frame_buffers", k.frame_buffers},
              {"frame_buffers_high_water", k.frame_buffers_high_water}};
    }

    // ---- writer thread ----------------------------------------------------------------------

    bool write_line(const std::string& line) {
      if (lines.append(line)) return true;
      c.line_write_errors.fetch_add(1, std::memory_order_relaxed);
      return false;
    }

    void write_dropout(const Dropout& d) {
      if (write_line(dropout_to_line(d))) c.dropout_records.fetch_add(1, std::memory_order_relaxed);
    }

    void write_slot(Slot& s) {
      if (s.dropped_before > 0) {
        write_dropout(Dropout{"tick", "queue_full", s.dropped_before, s.drop_seq_first, s.drop_seq_last,
                              s.drop_fid_first, s.drop_fid_last});
      }
      if (s.marker) return;
      const TickRecord& r = s.record;
      std::string path;
      const char* error = s.frame_error;
      if (s.result == FrameResult::png) {
        path = frame_rel_path(r.frame_id, r.sequence, ".png");
      } else if (s.result == FrameResult::ppm) {
        path = frame_rel_path(r.frame_id, r.sequence, ".ppm");
      }
      std::string extra_text;
      std::string_view extra(s.extra.data(), s.extra_size);
      if (s.extra_dropped_bytes > 0) {
        extra_text = "{\"extra_dropped_bytes\":" + std::to_string(s.extra_dropped_bytes) + "}";
        extra = extra_text;
      }
      TickLineContext ctx;
      ctx.image_width_px = s.width_px > 0 ? s.width_px : config.meta.camera.intrinsics.width_px;
      ctx.image_height_px = s.height_px > 0 ? s.height_px : config.meta.camera.intrinsics.height_px;
      ctx.frame_path = path;
      ctx.frame_error = path.empty() ? std::string_view(error) : std::string_view();
      ctx.t_capture_s = s.t_capture_s;
      ctx.extra_json = extra;
      if (config.hooks.before_line) config.hooks.before_line(r.sequence);
      std::string line;
      try {
        line = tick_to_line(r, ctx);
      } catch (...) {
        ctx.extra_json = {};  // the record itself always serialises; only the extra can be bad
        line = tick_to_line(r, ctx);
      }
      if (write_line(line)) c.lines_written.fetch_add(1, std::memory_order_relaxed);
      const bool frame_missing = path.empty() && std::strcmp(error, "no_frame") != 0;
      if (frame_missing) {
        write_dropout(Dropout{"frame", error, 1, r.sequence, r.sequence, r.frame_id, r.frame_id});
      }
    }

    void writer_loop() {
      using clock = std::chrono::steady_clock;
      auto last_sync = clock::now();
      std::uint64_t t = tail.load(std::memory_order_relaxed);
      IdleBackoff idle(config.idle_poll_s);
      for (;;) {
        if (t < head.load(std::memory_order_acquire)) {
          idle.reset();
          Slot& s = slots[t % capacity];
          for (std::uint32_t st = s.frame_state.load(std::memory_order_acquire); st == frame_pending;
               st = s.frame_state.load(std::memory_order_acquire)) {
            s.frame_state.wait(frame_pending, std::memory_order_acquire);
          }
          try {
            write_slot(s);
          } catch (...) {
            c.line_write_errors.fetch_add(1, std::memory_order_relaxed);
          }
          ++t;
          tail.store(t, std::memory_order_release);  // the producer may reuse the slot now
          if (config.fsync_interval_s > 0.0 &&
              std::chrono::duration<double>(clock::now() - last_sync).count() >= config.fsync_interval_s) {
            lines.sync();
            last_sync = clock::now();
          }
          continue;
        }
        // The producer publishes its last record before it sets `stopping`: seen stopping, head is final.
        if (stopping.load(std::memory_order_acquire)) {
          if (t >= head.load(std::memory_order_acquire)) break;
          continue;
        }
        idle.sleep();
      }
    }

    // ---- encoder threads --------------------------------------------------------------------

    void encode_job(std::uint64_t seq) {
      Slot& s = slots[seq % capacity];
      const std::size_t b = static_cast<std::size_t>(s.buffer);
      const std::string stem = frame_stem(s.record.frame_id, s.record.sequence);
      if (config.hooks.before_frame) config.hooks.before_frame(s.record.frame_id);
      const bool spool = config.frame_overflow == FrameOverflow::spool_raw &&
                         static_cast<double>(frames_in_use.load(std::memory_order_relaxed)) >
                             config.spool_above * static_cast<double>(buffer_count);
      FrameResult result = FrameResult::failed;
      const char* error = "encode_failed";
      try {
        const cv::Mat img =
            bgr_mat(buffer_data(b), s.width_px, s.height_px, static_cast<std::size_t>(s.width_px) * 3);
        thread_local std::vector<uchar> bytes;  // keeps its capacity across frames
        bytes.clear();
        const bool ok =
            spool ? cv::imencode(".ppm", img, bytes) : cv::imencode(".png", img, bytes, config.png.params());
        if (ok) {
          if (write_file_atomic(frames_dir, stem + (spool ? ".ppm" : ".png"), bytes.data(), bytes.size())) {
            result = spool ? FrameResult::ppm : FrameResult::png;
          } else {
            error = "write_failed";
          }
        }
      } catch (...) {
      }
      // Buffer first, then the state: after frame_done the writer may recycle the slot.
      buffer_in_use[b].store(false, std::memory_order_release);
      frames_in_use.fetch_sub(1, std::memory_order_relaxed);
      if (result == FrameResult::png) c.frames_png.fetch_add(1, std::memory_order_relaxed);
      if (result == FrameResult::ppm) {
        c.frames_spooled.fetch_add(1, std::memory_order_relaxed);
        if (config.convert_spool) {
          std::lock_guard<std::mutex> lock(spool_mutex);
          spool_stems.push_back(stem);
        }
      }
      if (result == FrameResult::failed) {
        c.frames_dropped.fetch_add(1, std::memory_order_relaxed);
        s.frame_error = error;
      }
      s.result = result;
      s.frame_state.store(frame_done, std::memory_order_release);
      s.frame_state.notify_all();
    }

    // Converts one spooled PPM to PNG (tmp + rename, then the PPM goes). False when none is left.
    bool convert_one() {
      std::string stem;
      {
        std::lock_guard<std::mutex> lock(spool_mutex);
        if (spool_stems.empty()) return false;
        stem = std::move(spool_stems.front());
        spool_stems.pop_front();
      }
      try {
        const std::filesystem::path ppm = frames_dir / (stem + ".ppm");
        const cv::Mat img = read_ppm(ppm);  // not cv::imread: see read_ppm
        thread_local std::vector<uchar> bytes;
        bytes.clear();
        if (!img.empty() && cv::imencode(".png", img, bytes, config.png.params()) &&
            write_file_atomic(frames_dir, stem + ".png", bytes.data(), bytes.size())) {
          ::unlink(ppm.c_str());
          c.frames_converted.fetch_add(1, std::memory_order_relaxed);
        }
      } catch (...) {
        // The PPM stays: it is lossless and the reader resolves it.
      }
      return true;
    }

    void encoder_loop() {
      IdleBackoff idle(config.idle_poll_s);
      for (;;) {
        std::uint64_t k = job_cursor.load(std::memory_order_relaxed);
        if (k < job_head.load(std::memory_order_acquire)) {
          idle.reset();
          if (job_cursor.compare_exchange_weak(k, k + 1, std::memory_order_acq_rel))
            encode_job(jobs[k % capacity]);
          continue;
        }
        const bool stop = stopping.load(std::memory_order_acquire);
        // Idle: convert the spool (new frames always come first; a frame is checked between
        // conversions). At shutdown the spool is drained before the thread ends.
        if (config.convert_spool && convert_one()) continue;
        if (stop) {
          if (job_cursor.load(std::memory_order_acquire) >= job_head.load(std::memory_order_acquire)) break;
          continue;
        }
        idle.sleep();
      }
    }
  };

  std::unique_ptr<Impl> impl_;
};

}  // namespace racetick
