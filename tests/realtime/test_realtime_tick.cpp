// RaceTick::tick allocates nothing and makes no system call after warm-up: 1000 ticks of the vq1
// vision race (rendered frames, colour detector, corner model, square PnP, SAMD, IGPP with the map
// prior, state machine, PID pilot), and of the same race on IMU-only telemetry with the ESKF, each
// tick run on a worker thread that is watched two ways:
// - a counting allocator: the whole malloc family is interposed (OpenCV allocates with malloc, not
//   operator new); only the worker counts, only inside tick();
// - a seccomp filter on the worker that reports every system call it makes to a supervisor thread
//   (SECCOMP_RET_USER_NOTIF), which lets it run and counts those made inside tick(): a lock that
//   waits, a wake-up of OpenCV's thread pool, a clock read that leaves the vDSO, a write.
// Not built under the sanitizers, which own malloc themselves. Linux only, as the library's host.
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "harness/race_checks.hpp"
#include "racetick/control/pid_pilot.hpp"
#include "racetick/harness/pipelines.hpp"
#include "racetick/harness/race_loop.hpp"
#include "racetick/sim/host_config.hpp"
#include "support/catch.hpp"

extern "C" {
void* __libc_malloc(std::size_t);  // NOLINT: glibc's own allocator, exported for interposers
void __libc_free(void*);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
}

namespace {

// Constant-initialised thread-local: readable from malloc before any constructor ran.
thread_local bool counting_allocations = false;
std::atomic<std::size_t> counted_allocations{0};
std::atomic<std::size_t> first_counted_size{0};

void note_allocation(std::size_t bytes) noexcept {
  if (!counting_allocations) return;
  if (counted_allocations.fetch_add(1) == 0) first_counted_size = bytes;
}

}  // namespace

extern "C" {
void* malloc(std::size_t n) {
  note_allocation(n);
  return __libc_malloc(n);
}
void free(void* p) {
  __libc_free(p);
}
void* calloc(std::size_t n, std::size_t size) {
  note_allocation(n * size);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  note_allocation(n);
  return __libc_realloc(p, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  note_allocation(n);
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) {
  note_allocation(n);
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) {
  note_allocation(n);
  void* p = __libc_memalign(alignment, n);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}

using namespace racetick;

namespace {

// Reports the system calls of the threads that install its filter to a supervisor thread, which
// lets each one run and counts those made while `window` is set (a watched thread sets it around
// the code under test; blocked in the call, it cannot clear it before the supervisor looks).
class SyscallWatch {
 public:
  SyscallWatch() : supervisor_([this] { supervise(); }) {}
  ~SyscallWatch() {
    stop_ = true;
    supervisor_.join();
    if (fd_ >= 0) ::close(fd_);
  }
  SyscallWatch(const SyscallWatch&) = delete;
  SyscallWatch& operator=(const SyscallWatch&) = delete;

  /// On the thread to watch (once): every later system call of this thread goes by the supervisor.
  /// False (with errno) when the kernel refuses the filter.
  bool watch_this_thread() {
    ::prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0);
    sock_filter filter[] = {BPF_STMT(BPF_RET | BPF_K, SECCOMP_RET_USER_NOTIF)};
    sock_fprog prog{static_cast<unsigned short>(sizeof(filter) / sizeof(filter[0])), filter};
    const long fd = ::syscall(SYS_seccomp, SECCOMP_SET_MODE_FILTER, SECCOMP_FILTER_FLAG_NEW_LISTENER, &prog);
    if (fd < 0) return false;
    fd_ = static_cast<int>(fd);  // the supervisor starts answering now
    return true;
  }

  std::atomic<bool> window{false};
  std::atomic<int> in_window{0};         // system calls made while the window was set
  std::atomic<int> first_in_window{-1};  // the first one's number (asm/unistd_64.h)
  std::atomic<int> outside{0};           // and outside it (the hand-over between threads): proof of life

 private:
  void supervise() {
    while (fd_ < 0 && !stop_) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    while (!stop_) {
      pollfd p{fd_.load(), POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      if ((p.revents & POLLIN) == 0) {
        if (p.revents & (POLLHUP | POLLERR)) break;  // every watched thread has ended
        continue;
      }
      seccomp_notif req{};
      if (::ioctl(fd_, SECCOMP_IOCTL_NOTIF_RECV, &req) != 0) continue;
      if (window.load()) {
        if (in_window.fetch_add(1) == 0) first_in_window = req.data.nr;
      } else {
        ++outside;
      }
      seccomp_notif_resp resp{};
      resp.id = req.id;
      resp.flags = SECCOMP_USER_NOTIF_FLAG_CONTINUE;  // run it as if unwatched
      ::ioctl(fd_, SECCOMP_IOCTL_NOTIF_SEND, &resp);
    }
  }

  std::atomic<int> fd_{-1};
  std::atomic<bool> stop_{false};
  std::thread supervisor_;
};

// Runs a RaceTick's ticks on a watched worker thread: ticks [first, first + count) are counted for
// allocations and system calls. The race loop calls tick() as on any RaceTick.
template <class TickT>
class WatchedTick {
 public:
  WatchedTick(TickT& tick, int first, int count) : tick_(tick), first_(first), count_(count) {
    worker_ = std::thread([this] { work(); });
  }
  ~WatchedTick() {
    {
      std::lock_guard<std::mutex> lock(m_);
      quit_ = true;
    }
    cv_.notify_all();
    worker_.join();
  }
  WatchedTick(const WatchedTick&) = delete;
  WatchedTick& operator=(const WatchedTick&) = delete;

  TickRecord tick(const TickInput& in) {
    std::unique_lock<std::mutex> lock(m_);
    input_ = &in;
    output_.reset();
    cv_.notify_all();
    cv_.wait(lock, [this] { return output_.has_value(); });
    return *output_;
  }
  [[nodiscard]] int gates_passed() const noexcept { return tick_.gates_passed(); }
  [[nodiscard]] const CommandGuard& guard() const noexcept { return tick_.guard(); }
  BudgetMonitor& budget_monitor() noexcept { return tick_.budget_monitor(); }

  SyscallWatch syscalls;
  bool watched = false;  // the worker's filter is installed
  int watch_errno = 0;
  int counted_ticks = 0;
  int allocating_ticks = 0;
  int first_allocating_tick = -1;

 private:
  void work() {
    watched = syscalls.watch_this_thread();
    if (!watched) watch_errno = errno;
    std::unique_lock<std::mutex> lock(m_);
    for (;;) {
      cv_.wait(lock, [this] { return quit_ || input_ != nullptr; });
      if (quit_) return;
      const TickInput& in = *input_;
      input_ = nullptr;
      ++ticks_;
      const bool counted = ticks_ > first_ && ticks_ <= first_ + count_;
      const std::size_t before = counted_allocations.load();
      // The window holds the tick alone: no lock, no wait, no print in it.
      counting_allocations = counted;
      syscalls.window = counted;
      TickRecord rec = tick_.tick(in);
      syscalls.window = false;
      counting_allocations = false;
      if (counted) {
        ++counted_ticks;
        if (counted_allocations.load() != before) {
          ++allocating_ticks;
          if (first_allocating_tick < 0) first_allocating_tick = ticks_;
        }
      }
      output_ = rec;
      cv_.notify_all();
    }
  }

  TickT& tick_;
  int first_, count_, ticks_ = 0;
  std::mutex m_;
  std::condition_variable cv_;
  const TickInput* input_ = nullptr;
  std::optional<TickRecord> output_;
  bool quit_ = false;
  std::thread worker_;
};

}  // namespace

namespace {

/// What the watchers saw over one race.
struct WatchedRace {
  harness::RaceResult race;
  int counted_ticks = 0, allocating_ticks = 0, first_allocating = -1, syscalls = 0, first_syscall = -1;
  int outside = 0;
  bool watched = false;
};

// Warm-up: the first ticks size the detector's and the corner model's buffers for the frame.
constexpr int warm_up_ticks = 30;
constexpr int counted_ticks = 1000;

template <class TickT>
WatchedRace fly_watched(sim::Simulator& simulator, TickT& inner, const harness::RaceRunOptions& opt = {}) {
  counted_allocations = 0;
  WatchedRace w;
  WatchedTick<TickT> tick(inner, warm_up_ticks, counted_ticks);
  w.race = harness::run_race(simulator, tick, opt);
  w.watched = tick.watched;
  w.counted_ticks = tick.counted_ticks;
  w.allocating_ticks = tick.allocating_ticks;
  w.first_allocating = tick.first_allocating_tick;
  w.syscalls = tick.syscalls.in_window.load();
  w.first_syscall = tick.syscalls.first_in_window.load();
  w.outside = tick.syscalls.outside.load();
  return w;
}

void check_quiet(const WatchedRace& w) {
  REQUIRE(w.watched);
  INFO("ticks counted " << w.counted_ticks << "; ticks that allocated " << w.allocating_ticks
                        << " (first: tick " << w.first_allocating << ", " << first_counted_size.load()
                        << " bytes), allocations " << counted_allocations.load() << "; system calls in ticks "
                        << w.syscalls << " (first: number " << w.first_syscall << "), outside " << w.outside);
  REQUIRE(w.race.frames >= warm_up_ticks + counted_ticks);  // the race is long enough to count 1000 ticks
  CHECK(w.counted_ticks == counted_ticks);
  CHECK(counted_allocations.load() == 0);
  CHECK(w.allocating_ticks == 0);
  CHECK(w.syscalls == 0);
  CHECK(w.outside > 0);   // the watch saw the hand-over's futex calls: it was listening
  CHECK(w.race.success);  // and the race was flown
}

// The simulated host of the shipped files: data/sim/vq1_default.json (everything exact) or
// vq2_qualifier.json (IMU only at 55 Hz, 5 % of frames delivered twice).
sim::SimConfig watched_race_config(sim::TelemetryProfile telemetry) {
  sim::SimConfig sc;
  sc.seed = 1;
  sc.render_frames = true;
  sc.render.look = sim::Look::vq1;
  const char* file = telemetry == sim::TelemetryProfile::vq2 ? "vq2_qualifier.json" : "vq1_default.json";
  sim::apply_host_config(sim::SimHostConfig::from_json(std::string(RACETICK_DATA_DIR) + "/sim/" + file), sc);
  return sc;
}

PidPilot watched_race_pilot(const sim::Simulator& simulator) {
  PidPilotConfig pilot = PidPilotConfig::from_json(std::string(RACETICK_DATA_DIR) + "/config/pid_pilot.json");
  pilot.hover_throttle = simulator.hover_throttle();
  return PidPilot(pilot);
}

}  // namespace

TEST_CASE("realtime_tick: 1000 ticks of the vq1 vision race allocate nothing and make no system call") {
  sim::Simulator simulator(watched_race_config(sim::TelemetryProfile::vq1),
                           load_track_map(racetick::test::track_file("circuit")));
  harness::VisionRaceTick<PidPilot> inner(harness::race_tick_config_for(simulator, true), ColorGateDetector(),
                                          GateCornerModel(), SquarePnpSolver(), IgppFuser(),
                                          watched_race_pilot(simulator), SamdDepthRefiner());
  check_quiet(fly_watched(simulator, inner));
}

TEST_CASE("realtime_tick: 1000 ticks of the IMU-only race with the ESKF allocate nothing, no system call") {
  // VQ2 telemetry: the estimator propagates every IMU sample and takes a gate fix per frame.
  sim::Simulator simulator(watched_race_config(sim::TelemetryProfile::vq2),
                           load_track_map(racetick::test::track_file("circuit")));
  const RaceTickConfig cfg = harness::race_tick_config_for(simulator, true);
  using Tick = harness::VisionRaceTick<PidPilot, NullLogger, EskfEstimator>;
  Tick inner(cfg, ColorGateDetector(), GateCornerModel(), SquarePnpSolver(), IgppFuser(),
             watched_race_pilot(simulator), SamdDepthRefiner(), NullLogger(), ContinuitySelector(),
             EskfEstimator(harness::eskf_config_for(simulator), cfg.track_map));
  harness::RaceRunOptions opt;
  opt.vq1_telemetry = false;
  const WatchedRace w = fly_watched(simulator, inner, opt);
  check_quiet(w);
  CHECK(w.race.frames_repeated > 0);                // the host repeated frames, the loop dropped them
  CHECK(inner.drone_state().fixes_accepted > 100);  // and the estimator was at work
}

TEST_CASE("realtime_tick: the counting allocator and the system-call watch see what is made in the window") {
  // The checks above are only worth something if the watchers see.
  counted_allocations = 0;
  counting_allocations = true;
  auto* p = new std::string(100, 'x');  // NOLINT: an allocation on purpose
  counting_allocations = false;
  delete p;
  CHECK(counted_allocations.load() >= 1);

  SyscallWatch watch;
  bool installed = false;
  std::thread t([&watch, &installed] {
    installed = watch.watch_this_thread();
    watch.window = true;
    (void)::syscall(SYS_getppid);
    watch.window = false;
  });
  t.join();
  REQUIRE(installed);
  CHECK(watch.in_window.load() == 1);
  CHECK(watch.first_in_window.load() == SYS_getppid);
}
