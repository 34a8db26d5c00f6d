// lower_worker_priority: the logger's writer and encoder threads run as background work so they
// never take the CPU from the tick: SCHED_BATCH (waking them never preempts the thread that woke
// them) and a higher nice value.
#pragma once

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

namespace racetick::detail {

/// Called on the worker thread itself. Failures are ignored: the worker then runs at normal priority.
/// `nice_increment` 0 leaves the nice value unchanged.
inline void lower_worker_priority(bool sched_batch, int nice_increment) noexcept {
  if (sched_batch) {
    sched_param p{};
    p.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_BATCH, &p);
  }
  if (nice_increment != 0) {
    setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), getpriority(PRIO_PROCESS, 0) + nice_increment);
  }
}

}  // namespace racetick::detail
