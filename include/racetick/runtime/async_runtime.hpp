// AsyncRuntime: the race loop on its own thread. The host's camera thread pushes frames into a
// latest-only mailbox (stale frames are dropped and counted), its IMU thread pushes samples into
// an SPSC queue; a worker thread drains the IMU samples, runs RaceTick::tick on the newest frame and
// publishes the command with its timestamps (seqlock). The host's control loop (250-500 Hz) calls
// command_at(t): the latest command, or the failsafe when it is stale. Reports end-to-end latency
// (frame capture to command publish) against the seed's 50 ms sensorimotor budget.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <thread>
#include <utility>

#include "racetick/core/image_view.hpp"
#include "racetick/core/telemetry.hpp"
#include "racetick/core/tick_record.hpp"
#include "racetick/runtime/budget_monitor.hpp"
#include "racetick/runtime/command_failsafe.hpp"
#include "racetick/runtime/frame_mailbox.hpp"
#include "racetick/runtime/race_tick.hpp"
#include "racetick/runtime/runtime_clock.hpp"
#include "racetick/runtime/seqlock.hpp"
#include "racetick/runtime/spsc_queue.hpp"

namespace racetick {

struct AsyncRuntimeConfig {
  int max_width_px = 640;  ///< mailbox buffers are allocated for frames up to this size
  int max_height_px = 360;
  FailsafeConfig failsafe;
  double end_to_end_budget_s = 0.05;  ///< seed: frame capture to command out < 50 ms
  /// The worker sleeps on a condition variable between frames; this bounds one sleep (it is woken
  /// by every push, so it only matters if a host publishes through write_slot() without notify).
  double idle_wait_s = 0.005;
};

/// A snapshot of the runtime's figures, safe to take from any thread at any time.
struct RuntimeStats {
  std::uint64_t ticks = 0;
  FrameMailboxCounters frames;
  /// Frames the worker dropped because they repeated the last ticked one (same frame_id or capture
  /// time, as a camera that delivers a frame twice); their IMU samples go with the next frame.
  std::uint64_t frames_repeated = 0;
  std::uint64_t imu_pushed = 0;
  std::uint64_t imu_overflows = 0;  ///< IMU samples refused because the queue was full
  std::uint64_t failsafe_engagements = 0;
  std::uint64_t failsafe_releases = 0;
  double end_to_end_budget_s = 0.05;
  std::uint64_t end_to_end_overruns = 0;
  LatencyHistogram end_to_end;  ///< frame capture -> command published
  LatencyHistogram frame_wait;  ///< frame capture -> tick start (mailbox + wake-up)
  LatencyHistogram tick;        ///< tick start -> command published
  BudgetMonitor budget;         ///< RaceTick's per-stage monitor, as of the last tick
};

template <class RaceTickT, RuntimeClock ClockT = SteadyClock>
class AsyncRuntime {
 public:
  /// IMU samples waiting for the worker: 1 s at 1 kHz.
  static constexpr std::size_t imu_capacity = 1024;

  explicit AsyncRuntime(RaceTickT race_tick, AsyncRuntimeConfig config = {}, ClockT clock = ClockT())
      : config_(config),
        clock_(std::move(clock)),
        race_tick_(std::move(race_tick)),
        mailbox_(config.max_width_px, config.max_height_px),
        failsafe_(config.failsafe),
        imu_queue_(std::make_unique<ImuQueue>()),
        imu_pending_(std::make_unique<ImuBuffer>()) {
    snapshot_.end_to_end_budget_s = config_.end_to_end_budget_s;
  }
  AsyncRuntime(const AsyncRuntime&) = delete;
  AsyncRuntime& operator=(const AsyncRuntime&) = delete;
  ~AsyncRuntime() { stop(); }

  // ---- lifecycle ----

  /// Starts the worker thread; does nothing if it runs. Throws std::system_error if the thread
  /// cannot be created.
  void start() {
    std::lock_guard<std::mutex> life(lifecycle_mutex_);
    if (worker_.joinable()) return;
    stop_requested_.store(false, std::memory_order_release);
    running_.store(true, std::memory_order_release);
    try {
      worker_ = std::thread([this] { run(); });
    } catch (...) {
      running_.store(false, std::memory_order_release);
      throw;
    }
  }

  /// Stops and joins the worker (it finishes the tick in progress). Idempotent; safe from any
  /// thread but the worker; the destructor calls it. Frames pushed meanwhile stay in the mailbox.
  void stop() noexcept {
    std::lock_guard<std::mutex> life(lifecycle_mutex_);
    if (!worker_.joinable()) return;
    stop_requested_.store(true, std::memory_order_release);
    wake_worker();
    worker_.join();
    running_.store(false, std::memory_order_release);
  }

  [[nodiscard]] bool running() const noexcept { return running_.load(std::memory_order_acquire); }

  /// Without the worker thread (hosts that tick themselves, deterministic tests): runs one tick on
  /// the calling thread if a frame is waiting. Returns false when none was, or the worker runs.
  bool step_once() noexcept {
    if (running()) return false;
    return process_one();
  }

  // ---- producers (host threads) ----

  /// Camera thread (one). Copies the frame into the mailbox; drops the previous one if the worker
  /// has not taken it. `telemetry`: the host's estimate at capture time; without it the worker
  /// uses the latest IMU sample. False (counted as rejected) if the frame is empty or too large.
  bool push_frame(const ImageView& frame, const Telemetry* telemetry = nullptr) noexcept {
    const bool ok = mailbox_.push(frame, telemetry);
    if (ok) wake_worker();
    return ok;
  }
  bool push_frame(const ImageView& frame, const Telemetry& telemetry) noexcept {
    return push_frame(frame, &telemetry);
  }

  /// Zero-copy alternative: render into mailbox().write_slot(), then call publish_frame().
  FrameMailbox& mailbox() noexcept { return mailbox_; }
  void publish_frame() noexcept {
    mailbox_.publish();
    wake_worker();
  }

  /// IMU thread (one). False when the queue is full (the sample is dropped and counted).
  bool push_imu(const ImuSample& sample) noexcept { return imu_queue_->push(sample); }

  // ---- the host's control loop ----

  /// The command to fly at t_s (the runtime clock): the latest published command, or the
  /// failsafe when it is older than the timeout. Wait-free apart from seqlock retries while the
  /// worker is mid-publish (a few stores). Meant for one control-loop thread (engagement counting
  /// assumes one caller).
  HostCommand command_at(double t_s) noexcept {
    HostCommand out = failsafe_.evaluate(latest_.load(), t_s);
    const bool engaged = is_failsafe(out.source);
    const bool was = in_failsafe_.exchange(engaged, std::memory_order_relaxed);
    if (engaged && !was) failsafe_engagements_.fetch_add(1, std::memory_order_relaxed);
    if (!engaged && was) failsafe_releases_.fetch_add(1, std::memory_order_relaxed);
    return out;
  }
  HostCommand command_now() noexcept { return command_at(clock_.now_s()); }

  [[nodiscard]] PublishedCommand latest_command() const noexcept { return latest_.load(); }
  [[nodiscard]] double now_s() const noexcept { return clock_.now_s(); }
  [[nodiscard]] const ClockT& clock() const noexcept { return clock_; }
  [[nodiscard]] const AsyncRuntimeConfig& config() const noexcept { return config_; }
  [[nodiscard]] const CommandFailsafe& failsafe() const noexcept { return failsafe_; }

  /// A consistent copy of the figures; any thread, any time (takes a mutex the worker holds for a
  /// ~10 KB copy once per tick).
  [[nodiscard]] RuntimeStats stats() const {
    RuntimeStats s;
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      s = snapshot_;
    }
    s.frames = mailbox_.counters();
    s.imu_pushed = imu_queue_->pushed();
    s.imu_overflows = imu_queue_->overflows();
    s.failsafe_engagements = failsafe_engagements_.load(std::memory_order_relaxed);
    s.failsafe_releases = failsafe_releases_.load(std::memory_order_relaxed);
    return s;
  }

  /// The RaceTick itself. Only while stopped: the worker owns it while running.
  RaceTickT& race_tick() noexcept { return race_tick_; }

 private:
  using ImuQueue = SpscQueue<ImuSample, imu_capacity>;
  using ImuBuffer = std::array<ImuSample, imu_capacity>;

  void wake_worker() noexcept {
    // Taking the mutex orders this notify after a concurrent predicate check, so no wake-up is lost.
    { std::lock_guard<std::mutex> lock(wake_mutex_); }
    wake_cv_.notify_one();
  }

  void run() noexcept {
    const auto idle = std::chrono::duration<double>(config_.idle_wait_s > 0.0 ? config_.idle_wait_s : 0.005);
    while (!stop_requested_.load(std::memory_order_acquire)) {
      if (process_one()) continue;
      std::unique_lock<std::mutex> lock(wake_mutex_);
      wake_cv_.wait_for(lock, idle, [this] {
        return stop_requested_.load(std::memory_order_acquire) || mailbox_.has_fresh();
      });
    }
  }

  /// One frame -> one tick -> one published command. Worker thread (or step_once).
  bool process_one() noexcept {
    const FrameSlot* slot = mailbox_.take();
    if (slot == nullptr) return false;
    const double t_start = clock_.now_s();
    const double t_capture = slot->t_capture_s;
    if (ticked_any_ && (slot->frame_id == last_frame_id_ || t_capture == last_t_capture_s_)) {
      ++worker_stats_.frames_repeated;
      std::lock_guard<std::mutex> lock(stats_mutex_);
      snapshot_.frames_repeated = worker_stats_.frames_repeated;
      return true;
    }
    ticked_any_ = true;
    last_frame_id_ = slot->frame_id;
    last_t_capture_s_ = t_capture;

    // IMU samples up to the frame go with it; later ones wait for the next frame.
    ImuBuffer& pending = *imu_pending_;
    while (imu_count_ < pending.size() && imu_queue_->pop(pending[imu_count_])) ++imu_count_;
    std::size_t now_count = 0;
    while (now_count < imu_count_ && pending[now_count].t_s <= t_capture) ++now_count;
    if (imu_count_ == pending.size() && now_count == 0) now_count = imu_count_;  // full: flush
    if (imu_count_ > 0) last_imu_ = pending[(now_count > 0 ? now_count : imu_count_) - 1];

    TickInput in;
    in.frame = slot->view();
    if (slot->has_telemetry) {
      in.telemetry = slot->telemetry;
    } else {
      in.telemetry.t_s = t_capture;
      in.telemetry.q_wb = last_imu_.q_wb;
      in.telemetry.omega_frd_radps = last_imu_.omega_frd_radps;
      in.telemetry.accel_frd_mps2 = last_imu_.accel_frd_mps2;
    }
    in.imu_since_last_frame = std::span<const ImuSample>(pending.data(), now_count);
    const TickRecord rec = race_tick_.tick(in);
    std::copy(pending.begin() + static_cast<std::ptrdiff_t>(now_count),
              pending.begin() + static_cast<std::ptrdiff_t>(imu_count_), pending.begin());
    imu_count_ -= now_count;

    const double t_publish = clock_.now_s();
    ++published_;
    latest_.store(PublishedCommand{rec.command, t_capture, t_publish, slot->frame_id, published_, rec.state,
                                   rec.transition.gates_passed});

    const double e2e = t_publish - t_capture;
    worker_stats_.ticks = published_;
    worker_stats_.end_to_end.record(e2e);
    worker_stats_.frame_wait.record(t_start - t_capture);
    worker_stats_.tick.record(t_publish - t_start);
    if (e2e > config_.end_to_end_budget_s) ++worker_stats_.end_to_end_overruns;
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      snapshot_.ticks = worker_stats_.ticks;
      snapshot_.end_to_end = worker_stats_.end_to_end;
      snapshot_.frame_wait = worker_stats_.frame_wait;
      snapshot_.tick = worker_stats_.tick;
      snapshot_.end_to_end_overruns = worker_stats_.end_to_end_overruns;
      snapshot_.budget = budget_of(race_tick_);
    }
    return true;
  }

  /// RaceTick's monitor if it has one (any RaceTick-like type works without).
  static BudgetMonitor budget_of(const RaceTickT& rt) noexcept {
    if constexpr (requires { rt.budget_monitor(); }) {
      return rt.budget_monitor();
    } else {
      return BudgetMonitor{};
    }
  }

  AsyncRuntimeConfig config_;
  ClockT clock_;
  RaceTickT race_tick_;
  FrameMailbox mailbox_;
  CommandFailsafe failsafe_;
  std::unique_ptr<ImuQueue> imu_queue_;
  std::unique_ptr<ImuBuffer> imu_pending_;  ///< worker-owned
  std::size_t imu_count_ = 0;               ///< worker-owned
  ImuSample last_imu_{};                    ///< worker-owned
  std::uint64_t published_ = 0;             ///< worker-owned
  RuntimeStats worker_stats_{};             ///< worker-owned
  bool ticked_any_ = false;                 ///< worker-owned: the last ticked frame, for repeats
  std::int64_t last_frame_id_ = -1;
  double last_t_capture_s_ = 0.0;

  SeqLock<PublishedCommand> latest_{};
  std::atomic<bool> in_failsafe_{false};
  std::atomic<std::uint64_t> failsafe_engagements_{0};
  std::atomic<std::uint64_t> failsafe_releases_{0};

  mutable std::mutex stats_mutex_;
  RuntimeStats snapshot_{};

  std::mutex lifecycle_mutex_;
  std::mutex wake_mutex_;
  std::condition_variable wake_cv_;
  std::atomic<bool> stop_requested_{false};
  std::atomic<bool> running_{false};
  std::thread worker_;
};

}  // namespace racetick
