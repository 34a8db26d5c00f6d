// Running a benchmark the way a flight computer runs its race loop: pinned to one CPU and at
// SCHED_FIFO priority (root or CAP_SYS_NICE), so the other processes of a shared machine do not
// preempt the timed calls. Linux only; elsewhere asking for either throws.
#pragma once

#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

#ifdef __linux__
#include <pthread.h>
#include <sched.h>
#endif

namespace racetick::bench {

/// The SCHED_FIFO priority the benchmarks and the real-time host use.
inline constexpr int realtime_priority = 10;

/// Pins the calling process to CPU `cpu` (throws `program: cannot pin to cpu N`).
inline void pin_to_cpu(const std::string& program, int cpu) {
#ifdef __linux__
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof(set), &set) == 0) return;
#endif
  throw std::runtime_error(program + ": cannot pin to cpu " + std::to_string(cpu));
}

/// Switches the process (`whole_process`: threads created later inherit it) or only the calling
/// thread to SCHED_FIFO at realtime_priority; throws naming `program` when that is not allowed.
inline void use_sched_fifo(const std::string& program, bool whole_process = true) {
#ifdef __linux__
  sched_param sp{};
  sp.sched_priority = realtime_priority;
  const bool ok = whole_process ? sched_setscheduler(0, SCHED_FIFO, &sp) == 0
                                : pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
  if (ok) return;
  throw std::runtime_error(program + ": --rt: cannot switch to SCHED_FIFO (needs root or CAP_SYS_NICE)");
#else
  (void)whole_process;
  throw std::runtime_error(program + ": --rt is only available on Linux");
#endif
}

/// Under SCHED_FIFO the kernel lets real-time tasks run 950 ms per second (sched_rt_runtime_us) and
/// then stalls them for 50 ms, which would show up as 50 ms maxima. breathe(), called between runs
/// (never inside a timed call), sleeps 60 ms once 300 ms of work have passed, so the throttle never
/// triggers. It does nothing unless enabled.
class RtThrottleGuard {
 public:
  void enable() { enabled_ = true; }
  void breathe() {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_rest_ < std::chrono::milliseconds(300)) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    last_rest_ = std::chrono::steady_clock::now();
  }

 private:
  bool enabled_ = false;
  std::chrono::steady_clock::time_point last_rest_ = std::chrono::steady_clock::now();
};

}  // namespace racetick::bench
