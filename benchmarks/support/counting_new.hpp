// Counts heap allocations made through operator new (the benchmarks report allocations per call).
// It replaces the global operator new / delete, so include it in exactly one translation unit of a
// benchmark program. OpenCV allocates with malloc and is not counted (tests/realtime counts malloc).
#pragma once

// GCC 12 mistakes the replaced pair for a mismatch when it inlines std::allocator
// (-Wmismatched-new-delete false positive).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace racetick::bench {
/// operator new calls since the program started.
inline std::atomic<long> heap_allocations{0};
}  // namespace racetick::bench

void* operator new(std::size_t n) {
  racetick::bench::heap_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
