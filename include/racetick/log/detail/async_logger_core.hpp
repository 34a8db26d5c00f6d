// AsyncLoggerCore: what AsyncLogger runs: the submit path on the tick thread, the writer thread
// (tick lines in order, each after its frame) and the encoder threads (frames, then the spool),
// over the record ring, the frame arena and the job queue. Also AsyncLogger's member definitions.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <new>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "racetick/log/async_logger.hpp"
#include "racetick/log/detail/frame_arena.hpp"
#include "racetick/log/detail/frame_encoder.hpp"
#include "racetick/log/detail/frame_job_queue.hpp"
#include "racetick/log/detail/frame_spool.hpp"
#include "racetick/log/detail/idle_backoff.hpp"
#include "racetick/log/detail/logger_counters.hpp"
#include "racetick/log/detail/posix_files.hpp"
#include "racetick/log/detail/record_ring.hpp"
#include "racetick/log/detail/tick_slot.hpp"
#include "racetick/log/detail/worker_priority.hpp"
#include "racetick/log/run_files.hpp"
#include "racetick/log/tick_json.hpp"

namespace racetick::detail {

class AsyncLoggerCore {
 public:
  explicit AsyncLoggerCore(AsyncLoggerConfig cfg)
      : config_(checked(std::move(cfg))),
        frames_dir_(config_.run_dir / frames_dir_name),
        ring_(config_.queue_capacity),
        jobs_(config_.queue_capacity),
        arena_(make_arena(config_)) {
    for (std::size_t i = 0; i < ring_.capacity(); ++i) ring_.at(i).extra.resize(config_.extra_capacity_bytes);
    const nlohmann::json meta = meta_to_json(config_.meta, settings_json());
    if (!write_file_atomic(config_.run_dir, meta_file_name, meta.dump(2) + "\n", true)) {
      throw std::runtime_error("racetick AsyncLogger: cannot write " +
                               (config_.run_dir / meta_file_name).string());
    }
    lines_.open(config_.run_dir / ticks_file_name);
  }
  AsyncLoggerCore(const AsyncLoggerCore&) = delete;
  AsyncLoggerCore& operator=(const AsyncLoggerCore&) = delete;

  void start() {
    warm_up_codecs(config_.png);  // on this thread, before any worker exists
    writer_ = std::thread([this] {
      lower_worker_priority(config_.workers_sched_batch, config_.workers_nice);
      writer_loop();
    });
    for (int i = 0; i < config_.encoder_threads; ++i) {
      encoders_.emplace_back([this] {
        lower_worker_priority(config_.workers_sched_batch, config_.workers_nice);
        encoder_loop();
      });
    }
  }

  [[nodiscard]] const AsyncLoggerConfig& config() const noexcept { return config_; }

  // ---- the tick thread ----------------------------------------------------------------------

  bool submit(const TickRecord& rec, const ImageView& frame, std::string_view extra) noexcept {
    ProducerCounters::bump(pc_.ticks_submitted);
    if (closed_) {
      ProducerCounters::bump(pc_.ticks_rejected_closed);
      return false;
    }
    const std::uint64_t in_flight = ring_.in_flight();
    if (in_flight >= ring_.capacity()) {
      // Record queue full: not accepted; the next accepted line is preceded by a dropout record.
      pending_drops_.add(rec.sequence, rec.frame_id);
      ProducerCounters::bump(pc_.ticks_dropped);
      return false;
    }
    pc_.note_in_flight(in_flight + 1);
    const std::uint64_t position = ring_.head();
    TickSlot& s = ring_.next();
    s.record = rec;
    s.marker = false;
    take_pending_drops(s);
    if (!s.copy_extra(extra)) ProducerCounters::bump(pc_.extras_dropped);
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
      job = take_frame(s, frame);
    }
    ProducerCounters::bump(pc_.ticks_accepted);
    ring_.publish();
    if (job) jobs_.push(position);
    // No wake-up: the workers poll (IdleBackoff). That keeps submit free of syscalls.
    return true;
  }

  FrameLease lease_frame() noexcept {
    if (closed_) return {};
    const int b = arena_.lease();
    if (b < 0) return {};
    return FrameLease{arena_.data(static_cast<std::size_t>(b)), config_.max_frame_width_px,
                      config_.max_frame_height_px, b};
  }

  void release_frame(FrameLease& l) noexcept {
    arena_.return_lease(l.buffer);
    l = FrameLease{};
  }

  void flush(bool sync_to_disk) {
    if (closed_) return;
    enqueue_pending_marker();
    ring_.wait_until_consumed(ring_.head());
    if (sync_to_disk) lines_.sync();
  }

  void shutdown() noexcept {
    if (closed_) return;
    try {
      enqueue_pending_marker();
    } catch (...) {
    }
    closed_ = true;
    stopping_.store(true, std::memory_order_release);  // seen by the workers at their next poll
    if (writer_.joinable()) writer_.join();
    for (auto& t : encoders_) {
      if (t.joinable()) t.join();
    }
    lines_.sync();
    lines_.close();
    try {
      nlohmann::json j = log_counters_to_json(counters());
      j["end_time_utc"] = utc_now_iso8601();
      write_file_atomic(config_.run_dir, summary_file_name, j.dump(2) + "\n", true);
    } catch (...) {
    }
  }

  // ---- any thread ---------------------------------------------------------------------------

  [[nodiscard]] LogCounters counters() const noexcept {
    return snapshot(pc_, wc_, arena_.buffer_count(), arena_.high_water());
  }

  [[nodiscard]] AsyncLogger::Backlog backlog() const noexcept {
    return {ring_.waiting(), ring_.capacity(), arena_.in_use(), arena_.buffer_count()};
  }

 private:
  static AsyncLoggerConfig checked(AsyncLoggerConfig config) {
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
    return config;
  }

  static FrameArena make_arena(const AsyncLoggerConfig& config) {
    const std::size_t frame_bytes = static_cast<std::size_t>(config.max_frame_width_px) *
                                    static_cast<std::size_t>(config.max_frame_height_px) *
                                    ImageView::channels;
    try {
      return FrameArena(frame_bytes, std::max<std::size_t>(1, config.frame_memory_bytes / frame_bytes),
                        config.frame_pool_huge_pages);
    } catch (const std::bad_alloc&) {
      throw std::runtime_error(
          "racetick AsyncLogger: cannot allocate the frame pool (config.frame_memory_bytes = " +
          std::to_string(config.frame_memory_bytes) + ")");
    }
  }

  [[nodiscard]] nlohmann::json settings_json() const {
    return {{"kind", "async"},
            {"queue_capacity", config_.queue_capacity},
            {"frame_memory_bytes", config_.frame_memory_bytes},
            {"frame_buffers", arena_.buffer_count()},
            {"encoder_threads", config_.encoder_threads},
            {"png_compression", config_.png.compression},
            {"png_strategy", png_strategy_name(config_.png.strategy)},
            {"frame_overflow", config_.frame_overflow == FrameOverflow::spool_raw ? "spool_raw" : "drop"},
            {"spool_above", config_.spool_above},
            {"workers_sched_batch", config_.workers_sched_batch},
            {"workers_nice", config_.workers_nice},
            {"fsync_interval_s", config_.fsync_interval_s}};
  }

  // Puts the submitted frame into the slot: a leased buffer as it is, or a copy into a free one.
  // True when an encoder job is needed; otherwise the slot records why the frame is missing.
  bool take_frame(TickSlot& s, const ImageView& frame) noexcept {
    ProducerCounters::bump(pc_.frames_submitted);
    const bool fits =
        frame.width_px <= config_.max_frame_width_px && frame.height_px <= config_.max_frame_height_px;
    int b = arena_.leased_buffer_at(frame.data);
    if (b >= 0 && fits &&
        frame.stride_bytes == static_cast<std::size_t>(frame.width_px) * ImageView::channels) {
      arena_.end_lease(b);  // zero-copy: the host captured into the logger's buffer
    } else if (!fits) {
      return frame_missing(s, "frame_too_large");
    } else if (b = arena_.acquire(); b < 0) {
      return frame_missing(s, "frame_pool_full");  // the memory bound: the line records the missing frame
    } else {
      copy_frame(frame, arena_.data(static_cast<std::size_t>(b)));
    }
    s.buffer = b;
    s.frame_error = "";
    s.frame_state.store(frame_pending, std::memory_order_relaxed);
    return true;
  }
  bool frame_missing(TickSlot& s, const char* error) noexcept {
    s.frame_error = error;
    s.frame_state.store(frame_none, std::memory_order_relaxed);
    ProducerCounters::bump(pc_.frames_dropped);
    return false;
  }

  static void copy_frame(const ImageView& f, std::uint8_t* dst) noexcept {
    const std::size_t row = static_cast<std::size_t>(f.width_px) * ImageView::channels;
    if (f.stride_bytes == row) {
      std::memcpy(dst, f.data, row * static_cast<std::size_t>(f.height_px));
      return;
    }
    for (int y = 0; y < f.height_px; ++y) std::memcpy(dst + row * static_cast<std::size_t>(y), f.row(y), row);
  }

  void take_pending_drops(TickSlot& s) noexcept {
    s.dropped_before = pending_drops_;
    pending_drops_.count = 0;
  }

  // Queues a record that only carries the pending dropouts (waits for room: flush/shutdown only).
  void enqueue_pending_marker() {
    if (pending_drops_.count == 0) return;
    ring_.wait_for_room();
    TickSlot& s = ring_.next();
    s.marker = true;
    s.buffer = -1;
    s.frame_state.store(frame_none, std::memory_order_relaxed);
    take_pending_drops(s);
    ring_.publish();
  }

  // ---- the writer thread --------------------------------------------------------------------

  bool write_line(const std::string& line) { return lines_.append(line); }
  bool write_dropout(const Dropout& d) {
    if (!write_line(dropout_to_line(d))) return false;
    WorkerCounters::add(wc_.dropout_records);
    return true;
  }

  // Ticks whose line (or "tick" dropout record) could not be written, e.g. on a full disk: one
  // "write_failed" dropout record covers them before the next line that can be written, and at
  // shutdown, so the log itself says what it lost (the counters say it too).
  void note_unwritten(std::uint64_t count, std::uint64_t seq_first, std::uint64_t seq_last,
                      std::int64_t frame_id_first, std::int64_t frame_id_last) {
    if (unwritten_.count == 0) {
      unwritten_.seq_first = seq_first;
      unwritten_.frame_id_first = frame_id_first;
    }
    unwritten_.count += count;
    unwritten_.seq_last = seq_last;
    unwritten_.frame_id_last = frame_id_last;
  }
  bool write_unwritten() {
    if (unwritten_.count == 0) return true;
    if (!write_dropout(unwritten_)) return false;
    unwritten_.count = 0;
    return true;
  }
  void lost_line(const TickRecord& r) {
    WorkerCounters::add(wc_.line_write_errors);
    note_unwritten(1, r.sequence, r.sequence, r.frame_id, r.frame_id);
  }

  void write_slot(const TickSlot& s) {
    if (s.dropped_before.count > 0) {
      const Dropout d = s.dropped_before.dropout();
      if (!(write_unwritten() && write_dropout(d)))
        note_unwritten(d.count, d.seq_first, d.seq_last, d.frame_id_first, d.frame_id_last);
    }
    if (s.marker) return;
    const TickRecord& r = s.record;
    const std::string path = slot_frame_path(s);
    if (config_.hooks.before_line) config_.hooks.before_line(r.sequence);
    const CameraIntrinsics& camera = config_.meta.camera.intrinsics;
    if (write_unwritten() && write_line(slot_tick_line(s, path, camera.width_px, camera.height_px))) {
      WorkerCounters::add(wc_.lines_written);
    } else {
      lost_line(r);
    }
    if (path.empty() && std::strcmp(s.frame_error, "no_frame") != 0) {
      // When this record cannot be written either, the tick's line (if written) still says
      // "frame": null with its frame_error.
      (void)write_dropout(Dropout{"frame", s.frame_error, 1, r.sequence, r.sequence, r.frame_id, r.frame_id});
    }
  }

  void writer_loop() {
    using clock = std::chrono::steady_clock;
    auto last_sync = clock::now();
    IdleBackoff idle(config_.idle_poll_s);
    for (;;) {
      if (TickSlot* s = ring_.front()) {
        idle.reset();
        for (std::uint32_t st = s->frame_state.load(std::memory_order_acquire); st == frame_pending;
             st = s->frame_state.load(std::memory_order_acquire)) {
          s->frame_state.wait(frame_pending, std::memory_order_acquire);
        }
        try {
          write_slot(*s);
        } catch (...) {
          if (!s->marker) lost_line(s->record);
        }
        ring_.pop();  // the producer may reuse the slot now
        if (config_.fsync_interval_s > 0.0 &&
            std::chrono::duration<double>(clock::now() - last_sync).count() >= config_.fsync_interval_s) {
          lines_.sync();
          last_sync = clock::now();
        }
        continue;
      }
      // The producer publishes its last record before it sets `stopping_`: seen stopping, head is final.
      if (stopping_.load(std::memory_order_acquire)) {
        if (ring_.front() == nullptr) {
          try {
            (void)write_unwritten();  // last chance for the record of lines lost
          } catch (...) {
          }
          break;
        }
        continue;
      }
      idle.sleep();
    }
  }

  // ---- the encoder threads ------------------------------------------------------------------

  void encode_job(std::uint64_t position) {
    TickSlot& s = ring_.at(position);
    const std::size_t b = static_cast<std::size_t>(s.buffer);
    const std::string stem = frame_stem(s.record.frame_id, s.record.sequence);
    if (config_.hooks.before_frame) config_.hooks.before_frame(s.record.frame_id);
    const bool spool = config_.frame_overflow == FrameOverflow::spool_raw &&
                       static_cast<double>(arena_.in_use()) >
                           config_.spool_above * static_cast<double>(arena_.buffer_count());
    const EncodedFrame out =
        write_frame_file(frames_dir_, stem, arena_.data(b), s.width_px, s.height_px, spool, config_.png);
    // Buffer first, then the state: after frame_done the writer may recycle the slot.
    arena_.release(b);
    if (out.result == FrameResult::png) WorkerCounters::add(wc_.frames_png);
    if (out.result == FrameResult::ppm) {
      WorkerCounters::add(wc_.frames_spooled);
      if (config_.convert_spool) spool_.push(stem);
    }
    if (out.result == FrameResult::failed) {
      WorkerCounters::add(wc_.frames_dropped);
      s.frame_error = out.error;
    }
    s.result = out.result;
    s.frame_state.store(frame_done, std::memory_order_release);
    s.frame_state.notify_all();
  }

  void encoder_loop() {
    IdleBackoff idle(config_.idle_poll_s);
    for (;;) {
      std::uint64_t position = 0;
      if (const auto claim = jobs_.try_claim(position); claim != FrameJobQueue::Claim::empty) {
        idle.reset();
        if (claim == FrameJobQueue::Claim::won) encode_job(position);
        continue;
      }
      const bool stop = stopping_.load(std::memory_order_acquire);
      // Idle: convert the spool (new frames always come first; a frame is checked between
      // conversions). At shutdown the spool is drained before the thread ends.
      if (config_.convert_spool) {
        const FrameSpool::Step step = spool_.convert_one(frames_dir_, config_.png);
        if (step == FrameSpool::Step::converted) WorkerCounters::add(wc_.frames_converted);
        if (step != FrameSpool::Step::empty) continue;
      }
      if (stop) {
        if (jobs_.all_claimed()) break;
        continue;
      }
      idle.sleep();
    }
  }

  AsyncLoggerConfig config_;
  std::filesystem::path frames_dir_;
  LineFile lines_;
  Dropout unwritten_{"tick", "write_failed", 0, 0, 0, -1, -1};  ///< writer thread only
  RecordRing<TickSlot> ring_;
  FrameJobQueue jobs_;
  FrameArena arena_;
  FrameSpool spool_;
  std::atomic<bool> stopping_{false};

  // The tick thread's own state.
  DropRun pending_drops_;  // ticks not accepted since the last accepted one
  bool closed_ = false;

  ProducerCounters pc_;
  WorkerCounters wc_;

  std::thread writer_;
  std::vector<std::thread> encoders_;
};

}  // namespace racetick::detail

namespace racetick {

inline AsyncLogger::AsyncLogger(AsyncLoggerConfig config)
    : core_(std::make_unique<detail::AsyncLoggerCore>(std::move(config))) {
  core_->start();
}
inline AsyncLogger::AsyncLogger(AsyncLogger&&) noexcept = default;
inline AsyncLogger& AsyncLogger::operator=(AsyncLogger&& o) noexcept {
  if (this != &o) {
    shutdown();
    core_ = std::move(o.core_);
  }
  return *this;
}
inline AsyncLogger::~AsyncLogger() {
  shutdown();
}

inline bool AsyncLogger::submit(const TickRecord& record, const ImageView& frame,
                                std::string_view extra_json) noexcept {
  return core_ ? core_->submit(record, frame, extra_json) : false;
}
inline AsyncLogger::FrameLease AsyncLogger::lease_frame() noexcept {
  return core_ ? core_->lease_frame() : FrameLease{};
}
inline void AsyncLogger::release_frame(FrameLease& lease) noexcept {
  if (core_) core_->release_frame(lease);
}
inline void AsyncLogger::flush(bool sync_to_disk) {
  if (core_) core_->flush(sync_to_disk);
}
inline void AsyncLogger::shutdown() noexcept {
  if (core_) core_->shutdown();
}
inline LogCounters AsyncLogger::counters() const noexcept {
  return core_ ? core_->counters() : LogCounters{};
}
inline AsyncLogger::Backlog AsyncLogger::backlog() const noexcept {
  return core_ ? core_->backlog() : Backlog{};
}
inline const AsyncLoggerConfig& AsyncLogger::config() const noexcept {
  return core_->config();
}

}  // namespace racetick
